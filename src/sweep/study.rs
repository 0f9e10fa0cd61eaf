//! `grainbox study DIR`: a sweep's results beside the seed study's table.
//!
//! Reads `DIR/sweep.csv` (which points ran, their scene, seed, status and
//! σ3) and each finished point's `DIR/runs/<name>/summary.json`; groups the
//! runs by the study's model (from the scene name: `quick_`/`biaxial_` +
//! `disks`/`hexagons` + `hertz`/`linear`/`rolling`) and by σ3; writes
//! `DIR/study.csv` (one row per model and pressure, plus the mean over the
//! pressures) and, through [`super::study_html`], `DIR/study.html` with the
//! stress-ratio figures in `DIR/plots_study/`.
//!
//! Statistics: per pressure, the mean and sample standard deviation of the
//! runs (the seeds) at that pressure; for the mean row, the mean of the
//! per-pressure means, and the standard deviation over the seeds that ran
//! at every pressure of the model of each seed's mean over the pressures.
//! The study reports its numbers for the pressures together, so the
//! experiment and PFC columns (and grainbox's difference to the experiment)
//! are filled in the mean row only.
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::post::analysis::table::Table;
pub use crate::post::reference::{Model, QUANTITIES, Quantity, REFERENCES, Reference};

/// Which model a run is: one of the study's, one of the study's run with a
/// different setting than most of its runs (e.g. another inertial number),
/// or another scene (by name).
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Group {
    Study(Model),
    /// A study model with a setting of its own, as a short label (`I1e-4`).
    Variant(Model, String),
    Other(String),
}

impl Group {
    fn of_scene(scene: &str) -> Group {
        Model::of_scene(scene).map_or_else(|| Group::Other(scene.to_string()), Group::Study)
    }
    /// The `model` column (a study model's key, with a variant's label, or
    /// the scene name).
    pub fn key(&self) -> String {
        match self {
            Group::Study(m) => m.key().to_string(),
            Group::Variant(m, v) => format!("{}_{v}", m.key()),
            Group::Other(s) => s.clone(),
        }
    }
    /// Readable name.
    pub fn label(&self) -> String {
        match self {
            Group::Study(m) => m.label().to_string(),
            Group::Variant(m, v) => format!("{}, {}", m.label(), variant_text(v)),
            Group::Other(s) => format!("{s} (not a model of the study)"),
        }
    }
    /// The study's numbers, when the group is one of its models.
    pub fn reference(&self) -> Option<&'static Reference> {
        match self {
            Group::Study(m) | Group::Variant(m, _) => Some(m.reference()),
            Group::Other(_) => None,
        }
    }
}

/// A variant's label for people: `I1e-4` → `I = 1e-4`.
fn variant_text(v: &str) -> String {
    v.strip_prefix('I')
        .map_or_else(|| v.to_string(), |i| format!("I = {i}"))
}

/// The inertial-number label of a run whose I differs from the one most
/// runs of its model used (ties: the larger I is the main one).
fn mark_variants(runs: &mut [StudyRun]) {
    for m in Model::ALL {
        let mine: Vec<usize> = (0..runs.len())
            .filter(|&i| runs[i].group == Group::Study(m))
            .collect();
        let mut counts: Vec<(f64, usize)> = Vec::new();
        for &i in &mine {
            let Some(x) = runs[i].inertial else { continue };
            match counts.iter_mut().find(|(v, _)| *v == x) {
                Some(c) => c.1 += 1,
                None => counts.push((x, 1)),
            }
        }
        let Some(&(main, _)) = counts
            .iter()
            .max_by(|a, b| a.1.cmp(&b.1).then(a.0.total_cmp(&b.0)))
        else {
            continue;
        };
        for &i in &mine {
            if let Some(x) = runs[i].inertial.filter(|&x| x != main) {
                runs[i].group = Group::Variant(m, format!("I{x:e}"));
            }
        }
    }
}

/// One finished point of the sweep.
#[derive(Clone, Debug)]
pub struct StudyRun {
    /// The point's name (its folder under `DIR/runs/`).
    pub name: String,
    pub scene: String,
    pub group: Group,
    /// The seed as `sweep.csv` gives it.
    pub seed: String,
    /// σ3 (Pa), when known.
    pub sigma3: Option<f64>,
    /// The inertial number of the shear, when known.
    pub inertial: Option<f64>,
    /// The summary's values in [`QUANTITIES`] order.
    pub values: [Option<f64>; 5],
    /// The run directory.
    pub dir: PathBuf,
}

/// A table row's pressure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pressure {
    /// σ3 (Pa).
    At(f64),
    /// A run whose σ3 neither sweep.csv nor its scene.ron gives.
    Unknown,
    /// The mean over the pressures.
    Mean,
}

impl Pressure {
    /// The `sigma3_kpa` column.
    pub fn text(self) -> String {
        match self {
            Pressure::At(p) => format!("{}", p / 1000.0),
            Pressure::Unknown => "unknown".into(),
            Pressure::Mean => "mean".into(),
        }
    }
}

/// Mean and sample standard deviation (None for fewer than two values).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stat {
    pub mean: Option<f64>,
    pub sd: Option<f64>,
}

impl Stat {
    /// The statistic of the finite values.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Stat {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return Stat::default();
        }
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.len() > 1)
            .then(|| (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt());
        Stat {
            mean: Some(mean),
            sd,
        }
    }
}

/// One row of the table: a model at one pressure, or its mean row.
#[derive(Clone, Debug)]
pub struct StudyRow {
    pub group: Group,
    pub pressure: Pressure,
    /// Runs at this pressure; for the mean row, the seeds that ran at every pressure.
    pub seeds: usize,
    pub experiment: [Option<f64>; 5],
    pub pfc: [Option<f64>; 5],
    pub grainbox: [Stat; 5],
}

impl StudyRow {
    /// (grainbox − experiment) / experiment, in %, for quantity `q`.
    pub fn vs_experiment_pct(&self, q: usize) -> Option<f64> {
        let (g, e) = (self.grainbox[q].mean?, self.experiment[q]?);
        (e != 0.0).then(|| 100.0 * (g - e) / e)
    }
}

/// A sweep directory read for the study.
#[derive(Clone, Debug)]
pub struct Study {
    pub dir: PathBuf,
    pub runs: Vec<StudyRun>,
    pub rows: Vec<StudyRow>,
    /// What was left out and why.
    pub notes: Vec<String>,
}

/// What `write_study` wrote.
#[derive(Clone, Debug)]
pub struct StudyFiles {
    pub csv: PathBuf,
    pub html: PathBuf,
    pub notes: Vec<String>,
}

/// A number of `summary.json`, when present and numeric.
fn summary_value(v: &serde_json::Value, key: &str) -> Option<f64> {
    v.get(key)?.as_f64().filter(|x| x.is_finite())
}

/// A run's numbers in [`QUANTITIES`] order: the band and rotation numbers
/// recomputed from `tracks.csv` with the current band convention (the
/// same analysis as `grainbox report`), the rest from `summary.json`.
fn run_values(summary: &serde_json::Value, run_dir: &Path) -> [Option<f64>; 5] {
    let analysis = crate::post::report::analyse_run(run_dir)
        .ok()
        .and_then(|a| serde_json::to_value(a).ok());
    QUANTITIES.map(|q| {
        analysis
            .as_ref()
            .and_then(|a| summary_value(a, q.summary))
            .or_else(|| summary_value(summary, q.summary))
    })
}

/// σ3 and the inertial number of a run from its `scene.ron` (a biaxial
/// protocol's confining stress and shear rate).
fn biaxial_of_scene(run_dir: &Path) -> (Option<f64>, Option<f64>) {
    let path = run_dir.join("scene.ron");
    let Some(scene) = std::fs::read_to_string(&path)
        .ok()
        .and_then(|text| crate::scene::parse(&text, &path.display().to_string()).ok())
    else {
        return (None, None);
    };
    match scene.protocol {
        crate::scene::Protocol::Biaxial(b) => (Some(b.confining_stress), b.inertial_number),
        _ => (None, None),
    }
}

/// Read `DIR/sweep.csv` and the summaries of its finished points.
pub fn read_runs(dir: &Path) -> Result<(Vec<StudyRun>, Vec<String>), String> {
    if !dir.is_dir() {
        return Err(format!("{} is not a directory", dir.display()));
    }
    let csv = dir.join("sweep.csv");
    if !csv.is_file() {
        return Err(format!(
            "{} not found: {} is not a sweep directory (make one with `grainbox sweep SPEC --out DIR`)",
            csv.display(),
            dir.display()
        ));
    }
    let t = Table::read(&csv).map_err(|e| e.to_string())?;
    let (c_name, c_scene, c_status) = (
        t.require("name").map_err(|e| e.to_string())?,
        t.require("scene").map_err(|e| e.to_string())?,
        t.require("status").map_err(|e| e.to_string())?,
    );
    let (c_seed, c_sigma3, c_inertial) = (
        t.col("seed"),
        t.col("protocol.confining_stress"),
        t.col("protocol.inertial_number"),
    );
    let mut runs = Vec::new();
    let mut notes = Vec::new();
    for r in 0..t.rows.len() {
        let name = t.cell(r, c_name).to_string();
        let status = t.cell(r, c_status);
        if status != "done" {
            notes.push(format!("{name}: status {status:?}, left out"));
            continue;
        }
        let run_dir = dir.join("runs").join(&name);
        let summary_path = run_dir.join("summary.json");
        let summary = match std::fs::read_to_string(&summary_path)
            .map_err(|e| e.to_string())
            .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).map_err(|e| e.to_string()))
        {
            Ok(v) => v,
            Err(e) => {
                notes.push(format!("{name}: {}: {e}, left out", summary_path.display()));
                continue;
            }
        };
        let mut scene = t.cell(r, c_scene).to_string();
        if scene.is_empty() {
            scene = summary
                .get("scene")
                .and_then(|s| s.as_str())
                .unwrap_or(&name)
                .to_string();
        }
        let number = |c: Option<usize>| {
            c.and_then(|c| t.cell(r, c).parse::<f64>().ok())
                .filter(|p| p.is_finite())
        };
        let (scene_sigma3, scene_inertial) = biaxial_of_scene(&run_dir);
        let sigma3 = number(c_sigma3).or(scene_sigma3);
        let inertial = number(c_inertial).or(scene_inertial);
        runs.push(StudyRun {
            group: Group::of_scene(&scene),
            seed: c_seed.map_or(String::new(), |c| t.cell(r, c).to_string()),
            values: run_values(&summary, &run_dir),
            name,
            scene,
            sigma3,
            inertial,
            dir: run_dir,
        });
    }
    mark_variants(&mut runs);
    Ok((runs, notes))
}

/// The pressures of a group's runs, ascending (unknown last).
fn pressures_of(runs: &[&StudyRun]) -> Vec<Pressure> {
    let mut known: Vec<f64> = runs.iter().filter_map(|r| r.sigma3).collect();
    known.sort_by(f64::total_cmp);
    known.dedup();
    let mut out: Vec<Pressure> = known.into_iter().map(Pressure::At).collect();
    if runs.iter().any(|r| r.sigma3.is_none()) {
        out.push(Pressure::Unknown);
    }
    out
}

fn at(run: &StudyRun, p: Pressure) -> bool {
    match p {
        Pressure::At(x) => run.sigma3 == Some(x),
        Pressure::Unknown => run.sigma3.is_none(),
        Pressure::Mean => true,
    }
}

/// The mean row of a group: mean of the per-pressure means; sd over the
/// seeds that ran at every pressure, of each seed's mean over the pressures.
fn mean_row(group: &Group, runs: &[&StudyRun], rows: &[StudyRow]) -> StudyRow {
    let pressures: Vec<Pressure> = rows.iter().map(|r| r.pressure).collect();
    let mut seeds: Vec<&str> = runs.iter().map(|r| r.seed.as_str()).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let complete: Vec<Vec<&StudyRun>> = seeds
        .iter()
        .map(|s| {
            runs.iter()
                .copied()
                .filter(|r| r.seed == *s)
                .collect::<Vec<_>>()
        })
        .filter(|rs: &Vec<&StudyRun>| pressures.iter().all(|p| rs.iter().any(|r| at(r, *p))))
        .collect();
    let grainbox = std::array::from_fn(|q| {
        let mean = Stat::of(rows.iter().filter_map(|r| r.grainbox[q].mean)).mean;
        let per_seed = complete.iter().filter_map(|rs| {
            let means: Vec<f64> = pressures
                .iter()
                .filter_map(|p| {
                    Stat::of(rs.iter().filter(|r| at(r, *p)).filter_map(|r| r.values[q])).mean
                })
                .collect();
            (means.len() == pressures.len()).then(|| Stat::of(means).mean)?
        });
        Stat {
            mean,
            sd: Stat::of(per_seed).sd,
        }
    });
    let reference = group.reference();
    StudyRow {
        group: group.clone(),
        pressure: Pressure::Mean,
        seeds: complete.len(),
        experiment: reference.map_or([None; 5], |r| r.experiment),
        pfc: reference.map_or([None; 5], |r| r.pfc),
        grainbox,
    }
}

/// The table: per group (study models first, in the study's order), a row
/// per pressure and the mean row.
pub fn table(runs: &[StudyRun]) -> Vec<StudyRow> {
    let mut groups: Vec<Group> = runs.iter().map(|r| r.group.clone()).collect();
    groups.sort();
    groups.dedup();
    let mut rows = Vec::new();
    for g in groups {
        let mine: Vec<&StudyRun> = runs.iter().filter(|r| r.group == g).collect();
        let per: Vec<StudyRow> = pressures_of(&mine)
            .into_iter()
            .map(|p| {
                let at_p: Vec<&&StudyRun> = mine.iter().filter(|r| at(r, p)).collect();
                StudyRow {
                    group: g.clone(),
                    pressure: p,
                    seeds: at_p.len(),
                    experiment: [None; 5],
                    pfc: [None; 5],
                    grainbox: std::array::from_fn(|q| {
                        Stat::of(at_p.iter().filter_map(|r| r.values[q]))
                    }),
                }
            })
            .collect();
        let mean = mean_row(&g, &mine, &per);
        rows.extend(per);
        rows.push(mean);
    }
    rows
}

/// A cell: the number, or "—" when there is none.
fn cell(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x}"))
}

/// `study.csv`: `model,sigma3_kpa,seeds`, then per quantity
/// `_experiment,_pfc,_grainbox,_grainbox_sd,_vs_experiment_pct`; "—" where
/// there is no value.
pub fn render_csv(rows: &[StudyRow]) -> String {
    let mut s = String::from("model,sigma3_kpa,seeds");
    for q in QUANTITIES {
        for c in [
            "experiment",
            "pfc",
            "grainbox",
            "grainbox_sd",
            "vs_experiment_pct",
        ] {
            let _ = write!(s, ",{}_{c}", q.key);
        }
    }
    s.push('\n');
    for r in rows {
        let key = r.group.key();
        let key = if key.contains([',', '"', '\n']) {
            format!("\"{}\"", key.replace('"', "\"\""))
        } else {
            key.to_string()
        };
        let _ = write!(s, "{key},{},{}", r.pressure.text(), r.seeds);
        for q in 0..QUANTITIES.len() {
            let _ = write!(
                s,
                ",{},{},{},{},{}",
                cell(r.experiment[q]),
                cell(r.pfc[q]),
                cell(r.grainbox[q].mean),
                cell(r.grainbox[q].sd),
                cell(r.vs_experiment_pct(q))
            );
        }
        s.push('\n');
    }
    s
}

/// Read the sweep directory and build its table.
pub fn study(dir: &Path) -> Result<Study, String> {
    let (runs, notes) = read_runs(dir)?;
    if runs.is_empty() {
        return Err(format!(
            "{}: no finished point with a summary.json ({})",
            dir.join("sweep.csv").display(),
            if notes.is_empty() {
                "the table has no rows".to_string()
            } else {
                notes.join("; ")
            }
        ));
    }
    let rows = table(&runs);
    Ok(Study {
        dir: dir.to_path_buf(),
        runs,
        rows,
        notes,
    })
}

/// Write `DIR/study.csv`, `DIR/study.md` (the table in Markdown),
/// `DIR/study.html` and `DIR/plots_study/`.
pub fn write_study(dir: &Path) -> Result<StudyFiles, String> {
    let mut s = study(dir)?;
    let csv = dir.join("study.csv");
    let csv_text = render_csv(&s.rows);
    crate::core::output::write_atomic(&csv, csv_text.as_bytes())?;
    let md = super::study_markdown::markdown(&csv_text, &csv.display().to_string())?;
    crate::core::output::write_atomic(&dir.join("study.md"), md.as_bytes())?;
    let html = super::study_html::write_html(&mut s)?;
    Ok(StudyFiles {
        csv,
        html,
        notes: s.notes,
    })
}
