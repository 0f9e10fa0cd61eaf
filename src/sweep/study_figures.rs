//! The figures of `study.html`, drawn into `DIR/plots_study/` as PNG and
//! SVG with [`crate::post::plot::line_plot`]:
//! - per model, the pressures overlaid: σ1/σ3, εv and r_m against εs, with
//!   the study's numbers drawn on them ((σ1/σ3)cs as dashed lines over the
//!   critical-state window, r_m at εs = 20 % as markers);
//! - per pressure, the models overlaid (the study's Figs. 5–6 and 12–13:
//!   circles and hexagons, both contact models): σ1/σ3 and εv against εs.
//!
//! The per-run figures (band map, rotation histograms) are each run's own
//! `runs/<name>/plots/`, which the page links.
use std::fmt::Write as _;
use std::path::Path;

use super::study::{Group, StudyRun};
use crate::post::analysis::{History, load_history};
use crate::post::plot::{Curve, line_plot};

/// The εs window over which the study's (σ1/σ3)cs is a mean (%).
const CS_WINDOW_PCT: [f64; 2] = [15.0, 20.0];
/// The εs at which the study reports r_m (%).
const RM_AT_PCT: f64 = 20.0;

/// One quantity drawn against εs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Plotted {
    StressRatio,
    Volumetric,
    Rotation,
}

impl Plotted {
    /// File-name stem prefix.
    pub fn stem(self) -> &'static str {
        match self {
            Plotted::StressRatio => "stress_ratio",
            Plotted::Volumetric => "volumetric_strain",
            Plotted::Rotation => "rm",
        }
    }
    /// What the figure shows, for titles and captions.
    pub fn what(self) -> &'static str {
        match self {
            Plotted::StressRatio => "σ1/σ3",
            Plotted::Volumetric => "volumetric strain εv",
            Plotted::Rotation => "r_m (all particles)",
        }
    }
    fn y_label(self) -> &'static str {
        match self {
            Plotted::StressRatio => "stress ratio σ1/σ3 (–)",
            Plotted::Volumetric => "volumetric strain εv (%, compression +)",
            Plotted::Rotation => "mean |rotation| r_m (°)",
        }
    }
    /// The curve of a history: εs (%) and the quantity.
    fn of(self, h: &History) -> Option<(Vec<f64>, Vec<f64>)> {
        let (x, y) = match self {
            Plotted::StressRatio => h.stress_ratio().and_then(|y| h.xy("deviatoric_strain", &y)),
            Plotted::Volumetric => h
                .xy_cols("deviatoric_strain", "volumetric_strain")
                .map(|(x, y)| (x, y.iter().map(|v| v * 100.0).collect())),
            Plotted::Rotation => h.xy_cols("deviatoric_strain", "rm_deg"),
        }?;
        Some((x.iter().map(|v| v * 100.0).collect(), y))
    }
    /// The study's numbers drawn on a model's figure.
    fn references(self, group: &Group) -> Vec<Curve> {
        let Some(r) = group.reference() else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (who, values) in [("experiment", r.experiment), ("study PFC", r.pfc)] {
            match self {
                Plotted::StressRatio => {
                    if let Some(v) = values[0] {
                        let mut c = Curve::line(
                            format!("{who} (σ1/σ3)cs = {v}"),
                            CS_WINDOW_PCT.to_vec(),
                            vec![v, v],
                        );
                        c.dashed = true;
                        out.push(c);
                    }
                }
                Plotted::Rotation => {
                    if let Some(v) = values[1] {
                        out.push(Curve::measured(
                            format!("{who} r_m = {v}° at εs = 20 %"),
                            vec![RM_AT_PCT],
                            vec![v],
                        ));
                    }
                }
                Plotted::Volumetric => {}
            }
        }
        out
    }
}

/// The history of a run, when it has one.
fn history(run: &StudyRun) -> Option<History> {
    let path = run.dir.join("history.csv");
    path.is_file().then(|| load_history(&path).ok())?
}

/// Whether the runs hold more than one seed.
fn several_seeds(runs: &[&StudyRun]) -> bool {
    let mut s: Vec<&str> = runs.iter().map(|r| r.seed.as_str()).collect();
    s.sort_unstable();
    s.dedup();
    s.len() > 1
}

/// A model's figure of `what` with its pressures (and seeds) overlaid;
/// returns the file stem, None when no run has the curve.
pub fn model_figure(
    dir: &Path,
    group: &Group,
    runs: &[&StudyRun],
    what: Plotted,
) -> Result<Option<String>, String> {
    let seeds = several_seeds(runs);
    let mut sorted: Vec<&&StudyRun> = runs.iter().collect();
    sorted.sort_by(|a, b| {
        let key = |r: &StudyRun| r.sigma3.unwrap_or(f64::INFINITY);
        key(a).total_cmp(&key(b)).then(a.seed.cmp(&b.seed))
    });
    let mut curves = Vec::new();
    for r in sorted {
        let Some((x, y)) = history(r).and_then(|h| what.of(&h)) else {
            continue;
        };
        let mut label = r
            .sigma3
            .map_or_else(|| r.name.clone(), |p| format!("σ3 = {} kPa", p / 1000.0));
        if seeds {
            let _ = write!(label, ", seed {}", r.seed);
        }
        curves.push(Curve::line(label, x, y));
    }
    if curves.is_empty() {
        return Ok(None);
    }
    curves.extend(what.references(group));
    let name = format!("{}_{}", what.stem(), file_key(&group.key()));
    line_plot(
        &dir.join("plots_study"),
        &name,
        &format!("{} during shear: {}", what.what(), group.label()),
        "deviatoric strain εs (%)",
        what.y_label(),
        &curves,
    )
    .map_err(String::from)?;
    Ok(Some(name))
}

/// The figure of `what` at one pressure with every study model overlaid
/// (one run per model: its first seed); None when fewer than one curve.
pub fn pressure_figure(
    dir: &Path,
    sigma3: f64,
    runs: &[StudyRun],
    what: Plotted,
) -> Result<Option<String>, String> {
    let mut curves = Vec::new();
    let mut groups: Vec<&Group> = runs
        .iter()
        .filter(|r| matches!(r.group, Group::Study(_)))
        .map(|r| &r.group)
        .collect();
    groups.sort();
    groups.dedup();
    for g in groups {
        let mut at: Vec<&StudyRun> = runs
            .iter()
            .filter(|r| &r.group == g && r.sigma3 == Some(sigma3))
            .collect();
        at.sort_by(|a, b| a.seed.cmp(&b.seed));
        let Some((x, y)) = at
            .first()
            .and_then(|r| history(r))
            .and_then(|h| what.of(&h))
        else {
            continue;
        };
        curves.push(Curve::line(g.label(), x, y));
    }
    if curves.is_empty() {
        return Ok(None);
    }
    let kpa = sigma3 / 1000.0;
    let name = format!("{}_{}kPa", what.stem(), file_key(&kpa.to_string()));
    line_plot(
        &dir.join("plots_study"),
        &name,
        &format!("{} at σ3 = {kpa} kPa: the study's models", what.what()),
        "deviatoric strain εs (%)",
        what.y_label(),
        &curves,
    )
    .map_err(String::from)?;
    Ok(Some(name))
}

/// A file-name-safe form of a key.
pub fn file_key(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .collect()
}
