//! Run analysis and the HTML report of a run directory.
//!
//! [`analyse_run`] computes the shear band and rotation statistics from `tracks.csv`;
//! [`write_report`] reads whatever of `history.csv`, `tracks.csv`, `contacts.csv`,
//! `summary.json` and `scene.ron` exists, draws every plot the data allows into `DIR/plots/`,
//! writes `DIR/analysis.json`, a band snapshot `DIR/snapshots/analysis_band.vtp`, and
//! `DIR/report.html` (laid out by the `html` submodule: headline numbers beside the seed study's).
use crate::post::analysis::fabric::Fabric;
use crate::post::analysis::io::write_atomic;
use crate::post::analysis::{
    BandOptions, Frame, Histogram, History, RmHistory, ShearBand, fabric_tensor, load_contacts,
    load_history, load_tracks, rm_history, rm_sets, rose, rotation_histogram,
    shear_band_from_frames,
};
use crate::post::plot::{self, Curve};
use crate::post::{AnalysisError, ReportError};
use serde::Serialize;
use std::path::{Path, PathBuf};

mod html;

/// Headline numbers of the offline analysis, named like the `summary.json` keys.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct AnalysisSummary {
    /// Fraction of particles in the shear band (None without two frames).
    pub band_fraction: Option<f64>,
    /// r_m of all particles at the final band frame (degrees).
    pub rm_total_deg: Option<f64>,
    /// r_m inside the band (degrees).
    pub rm_inside_band_deg: Option<f64>,
    /// r_m outside the band (degrees).
    pub rm_outside_band_deg: Option<f64>,
    /// r_m of small particles (degrees).
    pub rm_small_deg: Option<f64>,
    /// r_m of big particles (degrees).
    pub rm_big_deg: Option<f64>,
    /// r_m small / r_m big.
    pub rotation_ratio_small_big: Option<f64>,
    /// εs of the frame the r_m values are taken at.
    pub rm_deviatoric_strain: Option<f64>,
    /// εs of the two frames used for the band.
    pub band_strains: Option<[f64; 2]>,
    /// Band threshold on the local deviatoric strain.
    pub band_threshold: f64,
    /// Number of tracked particles in that frame.
    pub particles: usize,
}

/// Options of the report.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    /// Shear band identification.
    pub band: BandOptions,
    /// Other run or measured-dataset directories whose history curves are overlaid
    /// (a directory with `dataset.ron` is drawn as measured markers).
    pub compare: Vec<PathBuf>,
    /// Rotation histogram half range and bin width (degrees).
    pub histogram_range_deg: f64,
    /// Rotation histogram bin width (degrees).
    pub histogram_bin_deg: f64,
    /// Rose diagram bins over [0, π).
    pub rose_bins: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            band: BandOptions::default(),
            compare: Vec::new(),
            histogram_range_deg: 90.0,
            histogram_bin_deg: 5.0,
            rose_bins: 18,
        }
    }
}

struct RunAnalysis {
    summary: AnalysisSummary,
    band: Option<ShearBand>,
    final_index: usize,
    history: RmHistory,
}

fn ratio(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(a), Some(b)) if b > 0.0 => Some(a / b),
        _ => None,
    }
}

fn analyse_frames(frames: &[Frame], opts: &BandOptions) -> Result<RunAnalysis, AnalysisError> {
    if frames.is_empty() {
        return Err(AnalysisError::NoFrame);
    }
    let band = if frames.len() >= 2 {
        Some(shear_band_from_frames(frames, opts)?)
    } else {
        None
    };
    let final_index = match &band {
        Some(b) => frames
            .iter()
            .position(|f| f.frame == b.frames[1])
            .unwrap_or(frames.len() - 1),
        None => frames.len() - 1,
    };
    let membership = band.as_ref().map(ShearBand::membership);
    let f = &frames[final_index];
    let s = rm_sets(f, membership.as_ref());
    let summary = AnalysisSummary {
        band_fraction: band.as_ref().map(|b| b.fraction),
        rm_total_deg: s.all,
        rm_inside_band_deg: s.inside,
        rm_outside_band_deg: s.outside,
        rm_small_deg: s.small,
        rm_big_deg: s.big,
        rotation_ratio_small_big: ratio(s.small, s.big),
        rm_deviatoric_strain: Some(f.deviatoric_strain),
        band_strains: band.as_ref().map(|b| b.strains),
        band_threshold: opts.threshold,
        particles: f.len(),
    };
    let history = rm_history(frames, membership.as_ref());
    Ok(RunAnalysis {
        summary,
        band,
        final_index,
        history,
    })
}

/// Band fraction and rotation statistics of a run directory (needs `DIR/tracks.csv`), with the
/// default [`BandOptions`], the study's: strain between the frames nearest εs = 16 % and 20 %,
/// YADE's plane-strain deviator norm on the later configuration, threshold 0.05.
pub fn analyse_run(dir: &Path) -> Result<AnalysisSummary, AnalysisError> {
    let frames = load_tracks(&dir.join("tracks.csv"))?;
    Ok(analyse_frames(&frames, &BandOptions::default())?.summary)
}

#[derive(Serialize)]
struct FabricEntry {
    frame: i64,
    deviatoric_strain: f64,
    fabric: Fabric,
}

#[derive(Serialize, Default)]
struct AnalysisJson<'a> {
    summary: Option<AnalysisSummary>,
    band: Option<BandJson>,
    rm_history: Option<&'a RmHistory>,
    rotation_histograms: Vec<(String, &'a Histogram)>,
    fabric: Vec<FabricEntry>,
    /// (εs, anisotropy, principal direction in rad) at every contact frame.
    fabric_history: Vec<(f64, f64, f64)>,
    plots: Vec<String>,
}

#[derive(Serialize)]
struct BandJson {
    fraction: f64,
    threshold: f64,
    convention: String,
    frames: [i64; 2],
    strains: [f64; 2],
    triangles: usize,
    triangles_kept: usize,
    particles: usize,
}

/// `DIR/history.csv`, when the directory has one.
fn dir_history(dir: &Path) -> Result<Option<History>, AnalysisError> {
    let p = dir.join("history.csv");
    if p.is_file() {
        load_history(&p).map(Some)
    } else {
        Ok(None)
    }
}

/// σ1/σ3 and εv against εs of a history, drawn as lines or as measured markers.
fn history_curves(h: &History, label: &str, measured: bool) -> (Option<Curve>, Option<Curve>) {
    let mk = |xy: Option<(Vec<f64>, Vec<f64>)>| {
        xy.map(|(x, y)| {
            if measured {
                Curve::measured(label, x, y)
            } else {
                Curve::line(label, x, y)
            }
        })
    };
    let sr = h.stress_ratio().and_then(|y| h.xy("deviatoric_strain", &y));
    let ev = h.xy_cols("deviatoric_strain", "volumetric_strain");
    (mk(sr), mk(ev))
}

fn label_of(dir: &Path) -> String {
    dir.canonicalize()
        .ok()
        .and_then(|p| p.file_name().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| dir.display().to_string())
}

/// Write the report of `dir` with default options; returns the path of `report.html`.
pub fn write_report(dir: &Path) -> Result<PathBuf, ReportError> {
    write_report_with(dir, &ReportOptions::default())
}

/// The figures a report has drawn (file stem, caption) and its notes, in order.
struct Figures {
    /// `DIR/plots`.
    dir: PathBuf,
    list: Vec<(String, String)>,
    notes: Vec<String>,
}

impl Figures {
    /// Keep the figure of a drawn plot (its files' stem) with `caption`.
    fn add(
        &mut self,
        paths: Result<Vec<PathBuf>, plot::PlotError>,
        caption: &str,
    ) -> Result<(), ReportError> {
        let paths = paths?;
        if let Some(stem) = paths
            .first()
            .and_then(|p| p.file_stem())
            .map(|s| s.to_string_lossy().into_owned())
        {
            self.list.push((stem, caption.to_string()));
        }
        Ok(())
    }
}

/// Write the report of `dir` with `opts` (see the module doc for what is written).
pub fn write_report_with(dir: &Path, opts: &ReportOptions) -> Result<PathBuf, ReportError> {
    if !dir.is_dir() {
        return Err(ReportError::NotADirectory(dir.to_path_buf()));
    }
    let mut fig = Figures {
        dir: dir.join("plots"),
        list: Vec::new(),
        notes: Vec::new(),
    };
    let me = label_of(dir);
    let history = dir_history(dir)?;
    history_plots(&mut fig, dir, history.as_ref(), opts, &me)?;
    if let Some(p) = super::stages::e_log_sigma_plot(dir, &fig.dir) {
        fig.add(
            p,
            "Void ratio e against σ1 at the end of each oedometer stage (stages.csv).",
        )?;
    }

    // Particle-scale analysis.
    let mut json = AnalysisJson::default();
    let tracks_path = dir.join("tracks.csv");
    let frames = if tracks_path.is_file() {
        Some(load_tracks(&tracks_path)?)
    } else {
        None
    };
    let run = match &frames {
        Some(fr) => Some(analyse_frames(fr, &opts.band)?),
        None => None,
    };
    let mut hists: Vec<(String, Histogram)> = Vec::new();
    if let (Some(frames), Some(run)) = (&frames, &run) {
        hists = particle_plots(&mut fig, dir, opts, &me, frames, run, &mut json)?;
    }
    let contacts_path = dir.join("contacts.csv");
    if contacts_path.is_file() {
        let final_strain = frames
            .as_ref()
            .zip(run.as_ref())
            .map(|(fr, r)| fr[r.final_index].deviatoric_strain);
        fabric_plots(&mut fig, &contacts_path, opts, final_strain, &mut json)?;
    }

    // analysis.json
    json.summary = run.as_ref().map(|r| r.summary.clone());
    json.rm_history = run.as_ref().map(|r| &r.history);
    json.rotation_histograms = hists.iter().map(|(n, h)| (n.clone(), h)).collect();
    json.plots = fig
        .list
        .iter()
        .map(|p| format!("plots/{}.png", p.0))
        .collect();
    let text = serde_json::to_string_pretty(&json).map_err(|e| AnalysisError::Encode {
        name: "analysis.json".into(),
        message: e.to_string(),
    })?;
    write_atomic(&dir.join("analysis.json"), text.as_bytes())?;

    let summary = read_summary(&dir.join("summary.json"))?;
    let (scene, scene_error) = read_scene(&dir.join("scene.ron"));
    let h = html::render(&html::Inputs {
        me: &me,
        summary: summary.as_ref(),
        scene: scene.as_ref(),
        scene_error,
        history: history.as_ref(),
        run: run.as_ref(),
        json: &json,
        fig: &fig,
    });
    let out = dir.join("report.html");
    write_atomic(&out, h.as_bytes())?;
    Ok(out)
}

/// Macroscopic curves (σ1/σ3 and εv against εs), this run first, then the comparisons.
fn history_plots(
    fig: &mut Figures,
    dir: &Path,
    mine: Option<&History>,
    opts: &ReportOptions,
    me: &str,
) -> Result<(), ReportError> {
    let mut sr = Vec::new();
    let mut ev = Vec::new();
    if let Some(h) = mine {
        let (a, b) = history_curves(h, me, dir.join("dataset.ron").is_file());
        sr.extend(a);
        ev.extend(b);
    }
    for other in &opts.compare {
        if let Some(h) = dir_history(other)? {
            let measured = other.join("dataset.ron").is_file();
            let (a, b) = history_curves(&h, &label_of(other), measured);
            sr.extend(a);
            ev.extend(b);
        }
    }
    if !sr.is_empty() {
        fig.add(
            plot::stress_ratio_plot(&fig.dir, "stress_ratio", &sr),
            "Stress ratio σ1/σ3 versus deviatoric strain εs.",
        )?;
    }
    if !ev.is_empty() {
        fig.add(
            plot::volumetric_plot(&fig.dir, "volumetric_strain", &ev),
            "Volumetric strain εv versus εs (compression positive).",
        )?;
    }
    if dir.join("history.csv").is_file() && sr.is_empty() && ev.is_empty() {
        fig.notes.push("history.csv has no deviatoric_strain with stress_ratio/sigma1,sigma3/volumetric_strain columns: no curve plotted.".into());
    }
    Ok(())
}

/// The plots of `tracks.csv` (r_m histories, rotation histograms, rotation and band maps),
/// the band in `analysis.json` and the band snapshot; returns the rotation histograms.
fn particle_plots(
    fig: &mut Figures,
    dir: &Path,
    opts: &ReportOptions,
    me: &str,
    frames: &[Frame],
    run: &RunAnalysis,
    json: &mut AnalysisJson,
) -> Result<Vec<(String, Histogram)>, ReportError> {
    let f = &frames[run.final_index];
    let eps = f.deviatoric_strain * 100.0;
    let membership = run.band.as_ref().map(ShearBand::membership);
    if frames.len() >= 2 {
        rm_plots(fig, &run.history)?;
    }
    let hists = rotation_histograms(fig, opts, me, f, eps)?;
    fig.add(
        plot::rotation_map(
            &fig.dir,
            "rotation_map",
            &format!("Cumulative rotation at εs = {eps:.1} %"),
            f,
        ),
        "Particles coloured by cumulative rotation (blue clockwise, red counter-clockwise).",
    )?;
    if let (Some(b), Some(m)) = (&run.band, &membership) {
        band_plot(fig, b, f, m)?;
        json.band = Some(BandJson {
            fraction: b.fraction,
            threshold: b.threshold,
            convention: format!("{:?}", b.convention),
            frames: b.frames,
            strains: b.strains,
            triangles: b.triangles[0],
            triangles_kept: b.triangles[1],
            particles: b.id.len(),
        });
    } else {
        fig.notes
            .push("tracks.csv has fewer than 2 frames: no shear band.".into());
    }
    crate::post::vtk::write_frame_vtp(
        &dir.join("snapshots").join("analysis_band.vtp"),
        f,
        membership.as_ref(),
    )?;
    Ok(hists)
}

/// r_m against εs: all, inside and outside the band; small and big particles.
fn rm_plots(fig: &mut Figures, history: &RmHistory) -> Result<(), ReportError> {
    fig.add(
        plot::rm_history_plot(
            &fig.dir,
            "rm_history",
            "Mean absolute cumulative rotation rm",
            history,
            plot::RM_BAND_SETS,
        ),
        "rm = Σ|θ|/N versus εs for all particles and inside/outside the shear band (membership from the final pair of frames).",
    )?;
    fig.add(
        plot::rm_history_plot(
            &fig.dir,
            "rm_history_size",
            "rm by particle size",
            history,
            plot::RM_SIZE_SETS,
        ),
        "rm versus εs for small and big particles.",
    )
}

/// Rotation histograms of frame `f` (all; small and big when both exist) and of the last
/// frame of each compared run; returns this run's histograms (all, small, big).
fn rotation_histograms(
    fig: &mut Figures,
    opts: &ReportOptions,
    me: &str,
    f: &Frame,
    eps: f64,
) -> Result<Vec<(String, Histogram)>, ReportError> {
    let (lo, hi, bw) = (
        -opts.histogram_range_deg,
        opts.histogram_range_deg,
        opts.histogram_bin_deg,
    );
    let sel = |pred: &dyn Fn(usize) -> bool| -> Vec<f64> {
        (0..f.len())
            .filter(|&i| pred(i))
            .map(|i| f.rotation[i])
            .collect()
    };
    let mut hists: Vec<(String, Histogram)> = Vec::new();
    hists.push(("all".into(), rotation_histogram(&f.rotation, lo, hi, bw)));
    let small = sel(&|i| f.size_class[i] == 0);
    let big = sel(&|i| f.size_class[i] == 1);
    fig.add(
        plot::histogram_plot(
            &fig.dir,
            "rotation_hist",
            &format!("Cumulative rotation at εs = {eps:.1} %"),
            "cumulative rotation θ (°)",
            &[("all".into(), &hists[0].1)],
        ),
        "Density histogram of cumulative particle rotation since the start of shear.",
    )?;
    compared_histograms(fig, opts, me, &hists[0].1)?;
    if !small.is_empty() && !big.is_empty() {
        hists.push(("small".into(), rotation_histogram(&small, lo, hi, bw)));
        hists.push(("big".into(), rotation_histogram(&big, lo, hi, bw)));
        fig.add(
            plot::histogram_plot(
                &fig.dir,
                "rotation_hist_size",
                &format!("Cumulative rotation by size at εs = {eps:.1} %"),
                "cumulative rotation θ (°)",
                &[("small".into(), &hists[1].1), ("big".into(), &hists[2].1)],
            ),
            "Size-wise density histograms of cumulative rotation.",
        )?;
    }
    Ok(hists)
}

/// One histogram per compared run (e.g. the three confining pressures) beside `mine`.
fn compared_histograms(
    fig: &mut Figures,
    opts: &ReportOptions,
    me: &str,
    mine: &Histogram,
) -> Result<(), ReportError> {
    let (lo, hi, bw) = (
        -opts.histogram_range_deg,
        opts.histogram_range_deg,
        opts.histogram_bin_deg,
    );
    let mut others: Vec<(String, Histogram)> = Vec::new();
    for other in &opts.compare {
        let p = other.join("tracks.csv");
        if p.is_file() {
            let fr = load_tracks(&p)?;
            if let Some(last) = fr.last() {
                others.push((
                    label_of(other),
                    rotation_histogram(&last.rotation, lo, hi, bw),
                ));
            }
        }
    }
    if others.is_empty() {
        return Ok(());
    }
    let mut series: Vec<(String, &Histogram)> = vec![(me.to_string(), mine)];
    series.extend(others.iter().map(|(n, h)| (n.clone(), h)));
    fig.add(
        plot::histogram_plot(
            &fig.dir,
            "rotation_hist_runs",
            "Cumulative rotation at the end of shear, by run",
            "cumulative rotation θ (°)",
            &series,
        ),
        "Density histograms of cumulative rotation of this run and the compared runs (e.g. per confining pressure).",
    )
}

/// The particles of frame `f` in (black) and out of the shear band `b`.
fn band_plot(
    fig: &mut Figures,
    b: &ShearBand,
    f: &Frame,
    m: &std::collections::HashMap<u64, bool>,
) -> Result<(), ReportError> {
    fig.add(
        plot::band_map(
            &fig.dir,
            "band_map",
            &format!(
                "Shear band (local εd > {} between εs = {:.1} % and {:.1} %)",
                b.threshold,
                b.strains[0] * 100.0,
                b.strains[1] * 100.0
            ),
            f,
            m,
        ),
        "Black particles are in the shear band (Delaunay micro-strain above the threshold).",
    )
}

/// Rose diagrams of the first contact frame and of the one nearest `final_strain` (else
/// the last), and the fabric anisotropy through the test; fabric into `analysis.json`.
fn fabric_plots(
    fig: &mut Figures,
    contacts_path: &Path,
    opts: &ReportOptions,
    final_strain: Option<f64>,
    json: &mut AnalysisJson,
) -> Result<(), ReportError> {
    let cf = load_contacts(contacts_path)?;
    let mut picks = vec![0usize, cf.len() - 1];
    if let Some(i) = final_strain.and_then(|e| nearest_frame_contacts(&cf, e)) {
        picks[1] = i;
    }
    picks.dedup();
    for (k, &i) in picks.iter().enumerate() {
        let c = &cf[i];
        if let Some(fab) = fabric_tensor(&c.normal) {
            let name = if k == 0 { "rose_initial" } else { "rose_final" };
            let eps = if c.deviatoric_strain.is_finite() {
                format!(" at εs = {:.1} %", c.deviatoric_strain * 100.0)
            } else {
                String::new()
            };
            let r = rose(&c.normal, Some(&c.force), opts.rose_bins);
            fig.add(
                plot::rose_plot(
                    &fig.dir,
                    name,
                    &format!("Contact normals, frame {}{eps}", c.frame),
                    &r,
                    Some(&fab),
                ),
                if k == 0 {
                    "Rose diagram of contact normals at the first contact frame (axial, drawn at θ and θ+π); red dashed: principal direction of the fabric tensor."
                } else {
                    "Rose diagram of contact normals at the frame of the final rotations (axial, drawn at θ and θ+π); red dashed: principal direction of the fabric tensor."
                },
            )?;
            json.fabric.push(FabricEntry {
                frame: c.frame,
                deviatoric_strain: c.deviatoric_strain,
                fabric: fab,
            });
        }
    }
    anisotropy_plot(fig, &cf, json)
}

/// Anisotropy through the test: every contact frame with a known εs.
fn anisotropy_plot(
    fig: &mut Figures,
    cf: &[crate::post::analysis::ContactFrame],
    json: &mut AnalysisJson,
) -> Result<(), ReportError> {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for c in cf {
        if let Some(fab) = fabric_tensor(&c.normal)
            && c.deviatoric_strain.is_finite()
        {
            xs.push(100.0 * c.deviatoric_strain);
            ys.push(fab.anisotropy);
            json.fabric_history
                .push((c.deviatoric_strain, fab.anisotropy, fab.direction));
        }
    }
    if xs.len() < 2 {
        return Ok(());
    }
    fig.add(
        plot::line_plot(
            &fig.dir,
            "fabric_anisotropy",
            "Contact-normal fabric anisotropy during shear",
            "deviatoric strain εs (%)",
            "anisotropy 2(λ1−λ2) (−)",
            &[plot::Curve::line("particle contacts", xs, ys)],
        ),
        "Anisotropy of the contact-normal fabric tensor at every tracks frame.",
    )
}

/// `summary.json`, when the file exists.
fn read_summary(path: &Path) -> Result<Option<serde_json::Value>, ReportError> {
    if !path.is_file() {
        return Ok(None);
    }
    let s = std::fs::read_to_string(path).map_err(|e| AnalysisError::io(path, e))?;
    serde_json::from_str(&s)
        .map(Some)
        .map_err(|e| ReportError::Json {
            path: path.to_path_buf(),
            line: e.line(),
            column: e.column(),
            message: e.to_string(),
        })
}

/// `scene.ron` of a run directory, or why it cannot be read (None, None without one).
fn read_scene(path: &Path) -> (Option<crate::scene::Scene>, Option<String>) {
    if !path.is_file() {
        return (None, None);
    }
    let parsed = std::fs::read_to_string(path)
        .map_err(|e| e.to_string())
        .and_then(|t| {
            crate::scene::parse(&t, &path.display().to_string()).map_err(|e| e.to_string())
        });
    match parsed {
        Ok(s) => (Some(s), None),
        Err(e) => (None, Some(format!("scene.ron not read: {e}"))),
    }
}

fn nearest_frame_contacts(cf: &[crate::post::analysis::ContactFrame], eps: f64) -> Option<usize> {
    cf.iter()
        .enumerate()
        .filter(|(_, c)| c.deviatoric_strain.is_finite())
        .min_by(|a, b| {
            (a.1.deviatoric_strain - eps)
                .abs()
                .total_cmp(&(b.1.deviatoric_strain - eps).abs())
        })
        .map(|(i, _)| i)
}
