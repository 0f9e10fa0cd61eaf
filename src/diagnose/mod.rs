//! Diagnosis of a model against measured data (`grainbox diagnose`): what the model gets
//! wrong, which candidate extension explains it, its calibrated parameters, and the gain.
//!
//! 1. [`dataset`]: load the measured dataset (or any run directory);
//! 2. [`observables`]: the same observables from the data and from model runs;
//! 3. [`misfit`]: z-scores per observable and the total χ²;
//! 4. [`extensions`]: candidate causes as scene transformations with bounded parameters;
//! 5. [`calibrate`]: a bounded optimiser needing few runs, same seed for every run;
//! 6. [`rank`]: rank by misfit explained with a penalty per parameter; ambiguity;
//!    [`numerics`]: a numerical candidate ranked first is not recommended: the model's
//!    convergence is checked instead and the best non-numerical candidate recommended;
//! 7. [`predict`]: the chosen extension, calibrated, applied unchanged to other models
//!    and scored against their own data (`--predict MODEL=DATA`);
//! 8. [`report`]: `diagnosis.json` and `report.html`.
//!
//! Candidates that do not apply to the model ([`Extension::applies`]) are skipped with the
//! reason, never run.
//!
//! Runs go to `OUT/runs/<candidate>/…` (each a full run directory), at most
//! [`DiagnoseOptions::jobs`] at a time, with progress on stderr.
pub mod calibrate;
mod context;
pub mod dataset;
pub mod error;
pub mod extensions;
pub mod misfit;
pub mod numerics;
pub mod observables;
pub mod predict;
pub mod rank;
pub mod report;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use serde::Serialize;

pub use calibrate::{Calibration, Evaluation, Score, minimise};
pub use context::par_map;
pub use dataset::{Dataset, Scalar, TestData, load_dataset};
pub use error::{DatasetError, DiagnoseError};
pub use extensions::{Extension, ExtensionRegistry, Kind, Param, SHAPE_OVERLAP};
pub use misfit::{Misfit, Mismatch, Uncertainties};
pub use numerics::{ConvergenceCheck, ConvergenceRun, NOT_CONVERGED, Recommendation, recommend};
pub use observables::{ObsMap, Spec, Value};
pub use predict::Prediction;
pub use rank::{Ambiguity, Cause};

use crate::registry::Registry;
use crate::scene::{self, LoadedScene, Protocol, Scene};
use context::{Ctx, Eval, TestObs, gain_part, restrict, sanitize, scalars_of};

/// Options of [`diagnose`].
#[derive(Clone)]
pub struct DiagnoseOptions {
    /// Candidate extensions by name (None: every registered one not marked slow).
    pub candidates: Option<Vec<String>>,
    /// With `candidates: None`, also try the slow ones (`particle_shape`, `inertial_number`,
    /// `time_step`).
    pub include_slow: bool,
    /// The extensions known (built-ins plus the user's).
    pub extensions: ExtensionRegistry,
    /// Contact laws, shapes and systems the runs are built with.
    pub registry: Registry,
    /// Calibration runs per free parameter of a candidate (one run for none).
    pub runs_per_parameter: usize,
    /// Sample realisations each evaluation runs on (the scene's seed, +1, …): misfits are
    /// means over them with a seed-to-seed standard error (systems_docs/diagnose.md §5).
    pub seeds: usize,
    /// The `grainbox` binary that runs the scenes (None: this one, or one beside it).
    pub exe: Option<PathBuf>,
    /// Where the runs go: child processes here or Slurm job arrays (the sweep's executors).
    pub executor: crate::sweep::exec::Executor,
    /// Upper bound on the number of simulations in total (None: no bound).
    pub max_runs: Option<usize>,
    /// Simulations at a time.
    pub jobs: usize,
    /// Penalty on the χ² per free parameter when ranking (2 = Akaike).
    pub penalty_per_parameter: f64,
    /// Causes whose scores differ by less than this fraction of the initial misfit are
    /// reported as indistinguishable …
    pub ambiguity: f64,
    /// … and so are those whose scores differ by less than this many standard noises of the
    /// score difference (the realisation scatter of the two χ², see
    /// [`rank::ambiguity_margin`]).
    pub ambiguity_sigmas: f64,
    /// A cause must explain at least this fraction of the misfit to be chosen.
    pub min_explained: f64,
    /// Tests calibrated on (indices into the dataset's tests); None: the one with the median
    /// confining stress, the others held out.
    pub calibration_tests: Option<Vec<usize>>,
    /// `--set` overrides applied to the model scene first.
    pub sets: Vec<String>,
    /// Step limit of one run.
    pub max_steps: u64,
    /// No progress on stderr.
    pub quiet: bool,
    /// Held-out predictions: (model scene, measured dataset) pairs the chosen extension, as
    /// calibrated, is applied to and scored against (`sets` apply to these models too).
    pub predict: Vec<(PathBuf, PathBuf)>,
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            candidates: None,
            include_slow: false,
            extensions: ExtensionRegistry::default(),
            registry: Registry::default(),
            runs_per_parameter: 10,
            seeds: 1,
            exe: None,
            executor: crate::sweep::exec::Executor::Local,
            max_runs: None,
            jobs: 2,
            penalty_per_parameter: 2.0,
            ambiguity: 0.1,
            ambiguity_sigmas: 2.0,
            min_explained: 0.2,
            calibration_tests: None,
            sets: Vec::new(),
            max_steps: 5_000_000,
            quiet: false,
            predict: Vec::new(),
        }
    }
}

/// Information on one test of the dataset.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct TestInfo {
    pub name: String,
    pub confining_stress: Option<f64>,
    pub calibration: bool,
    pub observables: Vec<String>,
    pub spec: Spec,
}

/// A candidate left out because it does not apply to the model.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Skipped {
    pub name: String,
    pub kind: Kind,
    /// One line: why it cannot change this model.
    pub reason: String,
}

/// Before/after on one observable.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ObservableGain {
    pub observable: String,
    pub test: String,
    pub data: f64,
    pub model: f64,
    pub extended: f64,
    pub z_before: f64,
    pub z_after: f64,
}

/// Misfit before and after over a set of tests.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct GainPart {
    pub tests: Vec<String>,
    pub before: f64,
    pub before_se: Option<f64>,
    pub after: f64,
    pub after_se: Option<f64>,
    /// 1 − after/before.
    pub reduction: f64,
    pub per_observable: Vec<ObservableGain>,
}

/// The gain of the chosen extension.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Gain {
    pub extension: String,
    pub params: BTreeMap<String, f64>,
    pub calibration: GainPart,
    /// On the tests not calibrated on (None with one test or when they have no data).
    pub held_out: Option<GainPart>,
    /// Every test and the dataset-level scalars.
    pub all: GainPart,
}

impl std::fmt::Debug for DiagnoseOptions {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DiagnoseOptions")
            .field("candidates", &self.candidates)
            .field("extensions", &self.extensions.names())
            .field("runs_per_parameter", &self.runs_per_parameter)
            .field("max_runs", &self.max_runs)
            .field("jobs", &self.jobs)
            .finish_non_exhaustive()
    }
}

/// Everything `diagnose` found (also written as `OUT/diagnosis.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Diagnosis {
    pub dataset: String,
    pub dataset_source: String,
    pub model: String,
    pub tests: Vec<TestInfo>,
    /// The model's misfit on the calibration tests (χ²) and every mismatch, worst first.
    pub misfit_before: f64,
    /// Its seed-to-seed standard error (None with one seed).
    pub misfit_before_se: Option<f64>,
    pub mismatches: Vec<Mismatch>,
    /// Plain sentences on the worst observables.
    pub summary: Vec<String>,
    pub causes: Vec<Cause>,
    /// Candidates that do not apply to the model, with the reason (never run).
    pub skipped: Vec<Skipped>,
    /// The recommended cause: the best-ranked one, or the best non-numerical one when a
    /// numerical candidate ranks first (see `convergence`).
    pub chosen: Option<String>,
    /// Made when a numerical candidate ranks first: the model with the inertial number and
    /// the damping halved, and the verdict [`NOT_CONVERGED`].
    pub convergence: Option<ConvergenceCheck>,
    pub ambiguities: Vec<Ambiguity>,
    pub gain: Option<Gain>,
    /// The chosen extension applied unchanged to the `predict` models.
    pub predictions: Vec<Prediction>,
    pub runs: usize,
    pub wall_seconds: f64,
    pub notes: Vec<String>,
    /// Run directories of the unmodified model, per test.
    pub baseline_runs: Vec<String>,
    /// Run directories of the chosen extension, per test.
    pub extended_runs: Vec<String>,
    #[serde(skip)]
    pub data: Dataset,
}

/// Diagnose the model scene `model` against the dataset `measured`; write
/// `out/diagnosis.json` and `out/report.html`.
pub fn diagnose(
    measured: &Path,
    model: &Path,
    out: &Path,
    opts: &DiagnoseOptions,
) -> Result<Diagnosis, DiagnoseError> {
    let t0 = Instant::now();
    let data = load_dataset(measured)?;
    let (loaded, model_max) = load_model(model, opts)?;
    std::fs::create_dir_all(out).map_err(|e| DiagnoseError::CreateDir {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let mut notes = Vec::new();
    let (specs, data_obs, global_obs) = data_observables(&data, model_max, measured, &mut notes)?;
    let split = split_tests(&data, opts)?;
    let tests = tests_info(&data, &split.calib, &data_obs, &specs);
    let ctx = Ctx::new(&loaded, &data, (specs, data_obs, global_obs), out, opts);
    ctx.say(&format!(
        "model {} against {} ({} test(s); calibrating on {})",
        loaded.scene.name,
        data.name,
        data.tests.len(),
        split.calib_names.join(", ")
    ));
    let targets = predict::load_targets(opts)?;
    let base = baseline(&ctx, &split.calib)?;
    let (cands, skipped) = select_candidates(opts, &ctx.base, &mut notes)?;
    for s in &skipped {
        ctx.say(&format!("{}: skipped: {}", s.name, s.reason));
    }
    let budgets = budgets(&ctx, &cands, &split, &mut notes);
    let mut causes = par_map(&(0..cands.len()).collect::<Vec<_>>(), opts.jobs, |&ci| {
        calibrate_candidate(&ctx, &cands[ci], budgets[ci], &split.calib, &base.calib)
    });
    let ambiguities = rank_causes(&ctx, &mut causes);
    let (chosen, convergence) = recommend_or_check(&ctx, &causes, &split, &base);
    let (gain, extended_runs) = match &chosen {
        Some(c) => extend(&ctx, &cands, c, &split, &base, &mut notes)?,
        None => {
            notes.push(format!(
                "no {}candidate explains at least {:.0} % of the misfit: no extension chosen",
                if convergence.is_some() {
                    "non-numerical "
                } else {
                    ""
                },
                100.0 * opts.min_explained
            ));
            (None, Vec::new())
        }
    };
    let (predictions, predict_runs) =
        predictions(&targets, &cands, chosen.as_ref(), out, opts, &mut notes);
    let runs = ctx.runs.load(Ordering::Relaxed) + predict_runs;
    let d = Diagnosis {
        dataset: data.name.clone(),
        dataset_source: data.source.clone(),
        model: loaded.scene.name.clone(),
        tests,
        misfit_before: base.calib.total,
        misfit_before_se: base.calib.se,
        mismatches: base.mismatches,
        summary: base.summary,
        causes,
        skipped,
        chosen: chosen.map(|c| c.name),
        convergence,
        ambiguities,
        gain,
        predictions,
        runs,
        wall_seconds: t0.elapsed().as_secs_f64(),
        notes,
        baseline_runs: base.eval.dirs,
        extended_runs,
        data: data.clone(),
    };
    report::write(out, &d)?;
    ctx.say(&format!(
        "{} runs in {:.1} s → {}",
        runs,
        d.wall_seconds,
        out.join("diagnosis.json").display()
    ));
    Ok(d)
}

/// The tests calibrated on and the tests held out (indices and names).
struct Split {
    calib: Vec<usize>,
    held: Vec<usize>,
    calib_names: Vec<String>,
    held_names: Vec<String>,
}

/// The unmodified model on every test.
struct Baseline {
    /// Every test.
    eval: Eval,
    /// The misfit on the calibration tests.
    calib: Misfit,
    /// Its mismatches, worst first.
    mismatches: Vec<Mismatch>,
    /// Sentences on the worst of them.
    summary: Vec<String>,
}

fn test_names(data: &Dataset, ix: &[usize]) -> Vec<String> {
    ix.iter().map(|&i| data.tests[i].name.clone()).collect()
}

/// Load the model scene with the `--set` overrides, validate it and check that its
/// protocol is biaxial; with the strain it shears to.
fn load_model(model: &Path, opts: &DiagnoseOptions) -> Result<(LoadedScene, f64), DiagnoseError> {
    let loaded = scene::load(model, &opts.sets).map_err(|e| DiagnoseError::Scene(e.to_string()))?;
    scene::validate::validate(&loaded.scene, &opts.registry)
        .map_err(|e| DiagnoseError::Scene(e.join("\n")))?;
    let Protocol::Biaxial(b) = &loaded.scene.protocol else {
        return Err(DiagnoseError::NotBiaxial(model.to_path_buf()));
    };
    let model_max = b.target_deviatoric_strain;
    Ok((loaded, model_max))
}

/// The observables of the data (per test and dataset-level) and the specs the model is
/// measured with; notes on data beyond the model's strain and on scalars no run gives.
#[allow(clippy::type_complexity)]
fn data_observables(
    data: &Dataset,
    model_max: f64,
    measured: &Path,
    notes: &mut Vec<String>,
) -> Result<(Vec<Spec>, Vec<ObsMap>, ObsMap), DiagnoseError> {
    let mut specs = Vec::new();
    let mut data_obs = Vec::new();
    for t in &data.tests {
        let spec = Spec::new(
            t.curves.as_ref().map(|c| c.max_strain()),
            model_max,
            observables::data_rotation_strain(t, &data.scalars),
        );
        if let Some(c) = &t.curves
            && c.max_strain() > model_max + 1e-3
        {
            notes.push(format!(
                "test `{}`: the data reach εs = {:.3} but the model shears to {:.3}; compared up to {:.3}",
                t.name,
                c.max_strain(),
                model_max,
                spec.end()
            ));
        }
        data_obs.push(observables::compute(t, &spec));
        specs.push(spec);
    }
    let global_obs: ObsMap = data
        .scalars
        .iter()
        .map(|(k, s)| (k.clone(), Value::Scalar(s.value)))
        .collect();
    if data_obs.iter().all(|o| o.is_empty()) && global_obs.is_empty() {
        return Err(DiagnoseError::NoObservable(measured.to_path_buf()));
    }
    for (k, _) in global_obs.iter().chain(data_obs.iter().flatten()) {
        if observables::OBSERVABLES.iter().all(|o| o.0 != k) {
            notes.push(format!(
                "scalar `{k}` is not an observable the model runs give; ignored"
            ));
        }
    }
    Ok((specs, data_obs, global_obs))
}

/// The tests calibrated on ([`calibration_tests`]) and the others, held out.
fn split_tests(data: &Dataset, opts: &DiagnoseOptions) -> Result<Split, DiagnoseError> {
    let calib = calibration_tests(data, opts)?;
    let held: Vec<usize> = (0..data.tests.len())
        .filter(|i| !calib.contains(i))
        .collect();
    Ok(Split {
        calib_names: test_names(data, &calib),
        held_names: test_names(data, &held),
        calib,
        held,
    })
}

/// The tests calibrated on: the ones asked for, or the one with the median confining stress.
fn calibration_tests(data: &Dataset, opts: &DiagnoseOptions) -> Result<Vec<usize>, DiagnoseError> {
    let n = data.tests.len();
    match &opts.calibration_tests {
        Some(v) => {
            if let Some(bad) = v.iter().find(|i| **i >= n) {
                return Err(DiagnoseError::CalibrationTest {
                    index: *bad,
                    tests: n,
                });
            }
            Ok(v.clone())
        }
        None => {
            let mut idx: Vec<usize> = (0..n).collect();
            idx.sort_by(|a, b| {
                data.tests[*a]
                    .confining_stress
                    .unwrap_or(0.0)
                    .total_cmp(&data.tests[*b].confining_stress.unwrap_or(0.0))
            });
            Ok(vec![idx[(n - 1) / 2]])
        }
    }
}

/// What the diagnosis reports of each test.
fn tests_info(
    data: &Dataset,
    calib: &[usize],
    data_obs: &[ObsMap],
    specs: &[Spec],
) -> Vec<TestInfo> {
    data.tests
        .iter()
        .enumerate()
        .map(|(i, t)| TestInfo {
            name: t.name.clone(),
            confining_stress: t.confining_stress,
            calibration: calib.contains(&i),
            observables: data_obs[i].keys().cloned().collect(),
            spec: specs[i].clone(),
        })
        .collect()
}

/// The model as it is, on every test: its misfit on the calibration tests, the
/// mismatches worst first and sentences on the worst five.
fn baseline(ctx: &Ctx, calib: &[usize]) -> Result<Baseline, DiagnoseError> {
    let all: Vec<usize> = (0..ctx.data.tests.len()).collect();
    let eval = ctx.evaluate(
        &ctx.base,
        &all,
        &ctx.out.join("runs").join("baseline"),
        true,
    )?;
    let calib_obs: Vec<TestObs> = calib.iter().map(|&t| eval.obs[t].clone()).collect();
    let before = ctx.score(calib, &calib_obs);
    ctx.say(&format!(
        "model misfit χ² = {:.1} on the calibration test(s)",
        before.total
    ));
    let mismatches = before.ranked();
    let summary: Vec<String> = mismatches
        .iter()
        .filter(|m| m.z.abs() >= 1.0)
        .take(5)
        .map(|m| format!("{} [{}]", m.sentence, m.test))
        .collect();
    Ok(Baseline {
        eval,
        calib: before,
        mismatches,
        summary,
    })
}

/// The candidate extensions (named, or the default ones with a note on those left out as
/// slow) that apply to the model `scene`, and those that do not, with the reason.
fn select_candidates(
    opts: &DiagnoseOptions,
    scene: &Scene,
    notes: &mut Vec<String>,
) -> Result<(Vec<Extension>, Vec<Skipped>), DiagnoseError> {
    let cands = opts
        .extensions
        .select(opts.candidates.as_deref(), opts.include_slow)?;
    let slow: Vec<&str> = opts
        .extensions
        .all()
        .iter()
        .filter(|e| e.slow)
        .map(|e| e.name.as_str())
        .collect();
    if opts.candidates.is_none() && !opts.include_slow && !slow.is_empty() {
        notes.push(format!(
            "candidates left out as slow (set include_slow or name them in candidates): {}",
            slow.join(", ")
        ));
    }
    let (mut keep, mut skipped) = (Vec::new(), Vec::new());
    for e in cands {
        match applicability(&e, scene, &opts.registry) {
            Ok(()) => keep.push(e),
            Err(reason) => skipped.push(Skipped {
                name: e.name.clone(),
                kind: e.kind,
                reason,
            }),
        }
    }
    Ok((keep, skipped))
}

/// Whether `ext` can change `scene`: its own condition, then a trial at the middle of its
/// bounds that must give a valid scene (so user extensions without a condition are skipped
/// too rather than failing every run).
fn applicability(ext: &Extension, scene: &Scene, registry: &Registry) -> Result<(), String> {
    ext.applies(scene)?;
    let mid: Vec<f64> = ext.params.iter().map(|p| p.at(0.5)).collect();
    let s = ext.apply(scene, &mid).map_err(|e| match e {
        DiagnoseError::Extension { message, .. } => message,
        e => e.to_string(),
    })?;
    scene::validate::validate(&s, registry)
        .map_err(|e| format!("the extended scene is not valid: {}", e.join("; ")))
}

/// The cause recommended ([`recommend`]) and, when a numerical candidate ranks first, the
/// convergence check of the model made instead of recommending it.
fn recommend_or_check(
    ctx: &Ctx,
    causes: &[Cause],
    split: &Split,
    base: &Baseline,
) -> (Option<Cause>, Option<ConvergenceCheck>) {
    let rec = recommend(causes, ctx.opts.min_explained);
    let convergence = rec.numerical_best.map(|i| {
        ctx.say(&format!(
            "{} (numerical) ranks first: checking the model's convergence",
            causes[i].name
        ));
        let calib_obs: Vec<TestObs> = split
            .calib
            .iter()
            .map(|&t| base.eval.obs[t].clone())
            .collect();
        numerics::check(ctx, &causes[i], &split.calib, base.calib.total, &calib_obs)
    });
    (rec.chosen.map(|i| causes[i].clone()), convergence)
}

/// The held-out predictions of the `chosen` cause on the `targets` and the runs they took
/// (none, with a note, when nothing is chosen).
fn predictions(
    targets: &[predict::Target],
    cands: &[Extension],
    chosen: Option<&Cause>,
    out: &Path,
    opts: &DiagnoseOptions,
    notes: &mut Vec<String>,
) -> (Vec<Prediction>, usize) {
    match chosen {
        Some(c) if !targets.is_empty() => {
            let (ext, values) = chosen_extension(cands, c);
            predict::predict(targets, ext, &values, out, opts)
        }
        _ => {
            if !targets.is_empty() {
                notes.push("no extension chosen: nothing to predict".into());
            }
            (Vec::new(), 0)
        }
    }
}

/// The extension of cause `c` among `cands` and its calibrated parameter values.
fn chosen_extension<'a>(cands: &'a [Extension], c: &Cause) -> (&'a Extension, Vec<f64>) {
    let ext = cands.iter().find(|e| e.name == c.name).expect("candidate");
    let values: Vec<f64> = ext.params.iter().map(|p| c.params[&p.name]).collect();
    (ext, values)
}

/// Calibration runs per candidate: `runs_per_parameter` per free parameter (one without),
/// cut evenly to fit `max_runs` with the runs made and the held-out runs still to come.
fn budgets(ctx: &Ctx, cands: &[Extension], split: &Split, notes: &mut Vec<String>) -> Vec<usize> {
    let opts = ctx.opts;
    let mut budgets: Vec<usize> = cands
        .iter()
        .map(|c| {
            if c.params.is_empty() {
                1
            } else {
                opts.runs_per_parameter.max(1) * c.params.len()
            }
        })
        .collect();
    if let Some(max) = opts.max_runs {
        let used = ctx.runs.load(Ordering::Relaxed) + split.held.len();
        let used = used + (opts.seeds.max(1) - 1) * split.held.len();
        let avail = max.saturating_sub(used) / (split.calib.len() * opts.seeds).max(1);
        let want: usize = budgets.iter().sum();
        if want > avail {
            let per = (avail / cands.len().max(1)).max(1);
            for b in &mut budgets {
                *b = (*b).min(per);
            }
            notes.push(format!(
                "run budget {max}: at most {per} calibration runs per candidate"
            ));
        }
    }
    budgets
}

/// Calibrate `ext` on the calibration tests with at most `budget` evaluations (each on
/// every seed; runs under `OUT/runs/<name>/eNN`); the cause with its accepted parameters,
/// or its error.
fn calibrate_candidate(
    ctx: &Ctx,
    ext: &Extension,
    budget: usize,
    calib: &[usize],
    before: &Misfit,
) -> Cause {
    let root = ctx.out.join("runs").join(sanitize(&ext.name));
    let mut evals: Vec<Option<Eval>> = Vec::new();
    let mut failures = Vec::new();
    let cal = minimise(&ext.params, budget, |v| {
        let k = evals.len() + 1;
        let pv: Vec<String> = ext
            .params
            .iter()
            .zip(v)
            .map(|(p, x)| format!("{} = {x:.4}", p.name))
            .collect();
        let e = ext
            .apply(&ctx.base, v)
            .and_then(|scene| ctx.evaluate(&scene, calib, &root.join(format!("e{k:02}")), true));
        let e = match e {
            Ok(e) => e,
            Err(err) => {
                // Counted as an infinite misfit; said and kept, not swallowed.
                let msg = format!("run {k} ({}): {err}", pv.join(", "));
                ctx.say(&format!("[{}] {msg}", ext.name));
                failures.push(msg);
                evals.push(None);
                return Err(err);
            }
        };
        let score = Score {
            mean: e.misfit.total,
            se: e.misfit.se,
        };
        ctx.say(&format!(
            "[{}] run {k}: {} → χ² = {:.1}{}",
            ext.name,
            pv.join(", "),
            score.mean,
            rank::pm(score.se)
        ));
        evals.push(Some(e));
        Ok(score)
    });
    let runs = evals.len();
    let best = cal
        .as_ref()
        .ok()
        .and_then(|c| evals.get_mut(c.best_index))
        .and_then(Option::take);
    let mut cause = cause_of(ext, cal, best, runs, failures, before.total);
    cause.misfit_before_se = before.se;
    cause
}

/// The cause of a calibration: its accepted parameters and runs, or its error.
fn cause_of(
    ext: &Extension,
    cal: Result<Calibration, DiagnoseError>,
    best: Option<Eval>,
    runs: usize,
    failures: Vec<String>,
    misfit_before: f64,
) -> Cause {
    let mut cause = Cause {
        rank: 0,
        name: ext.name.clone(),
        kind: ext.kind,
        description: ext.description.clone(),
        params: BTreeMap::new(),
        parameters: ext.params.len(),
        misfit_before,
        misfit_before_se: None,
        misfit_after: f64::INFINITY,
        misfit_after_se: None,
        explained_fraction: f64::NAN,
        score: f64::INFINITY,
        score_se: None,
        runs,
        evaluations: Vec::new(),
        error: None,
        failed_runs: failures,
        model_scalars: BTreeMap::new(),
        run_dirs: Vec::new(),
        mismatches_after: Vec::new(),
        obs: Vec::new(),
    };
    match (cal, best) {
        (Ok(c), Some(e)) => {
            cause.params = ext
                .params
                .iter()
                .map(|p| p.name.clone())
                .zip(c.best.iter().copied())
                .collect();
            cause.misfit_after = c.misfit;
            cause.misfit_after_se = c.misfit_se;
            cause.explained_fraction = 0.0;
            cause.score = 0.0;
            cause.runs = c.evaluations.len();
            cause.evaluations = c.evaluations;
            cause.model_scalars = e.obs.first().map(scalars_of).unwrap_or_default();
            cause.run_dirs = e.dirs;
            cause.mismatches_after = e.misfit.ranked();
            cause.obs = e.obs;
        }
        (r, _) => {
            cause.error = Some(
                r.err()
                    .map(|e| e.to_string())
                    .unwrap_or_else(|| "no successful run".into()),
            );
        }
    }
    cause
}

/// Rank the causes (said on stderr) and find the ambiguous pairs.
fn rank_causes(ctx: &Ctx, causes: &mut [Cause]) -> Vec<Ambiguity> {
    let opts = ctx.opts;
    rank::rank(causes, opts.penalty_per_parameter);
    for c in causes.iter() {
        match &c.error {
            None => ctx.say(&format!(
                "#{} {}: explains {:.0} % (χ² {:.1}{} → {:.1}{})",
                c.rank,
                c.name,
                100.0 * c.explained_fraction,
                c.misfit_before,
                rank::pm(c.misfit_before_se),
                c.misfit_after,
                rank::pm(c.misfit_after_se)
            )),
            Some(e) => ctx.say(&format!("{}: not evaluated: {e}", c.name)),
        }
    }
    let data_names: Vec<String> = ctx
        .data_obs
        .iter()
        .flat_map(|o| o.keys().cloned())
        .chain(ctx.global_obs.keys().cloned())
        .collect();
    let ambiguities = rank::ambiguities(causes, opts.ambiguity, opts.ambiguity_sigmas, &data_names);
    for a in &ambiguities {
        ctx.say(&a.sentence);
    }
    ambiguities
}

/// The chosen extension `c` at its calibrated parameters on the held-out tests (the
/// calibration tests were run already): its gain and the run directories per test.
fn extend(
    ctx: &Ctx,
    cands: &[Extension],
    c: &Cause,
    split: &Split,
    base: &Baseline,
    notes: &mut Vec<String>,
) -> Result<(Option<Gain>, Vec<String>), DiagnoseError> {
    let n = ctx.data.tests.len();
    let (calib, held) = (&split.calib, &split.held);
    let (ext, values) = chosen_extension(cands, c);
    let scene = ext.apply(&ctx.base, &values)?;
    let root = ctx
        .out
        .join("runs")
        .join(format!("{}_chosen", sanitize(&c.name)));
    let (held_obs, held_dirs) = ctx.run_tests(&scene, held, &root, true)?;
    let mut obs_all: Vec<TestObs> = vec![Vec::new(); n];
    let mut dirs_all: Vec<String> = vec![String::new(); n];
    for (k, &t) in calib.iter().enumerate() {
        obs_all[t] = c.obs[k].clone();
        dirs_all[t] = c.run_dirs[k].clone();
    }
    for (k, &t) in held.iter().enumerate() {
        obs_all[t] = held_obs[k].clone();
        dirs_all[t] = held_dirs[k].clone();
    }
    let all: Vec<usize> = (0..n).collect();
    let ext_eval = Eval {
        misfit: ctx.score(&all, &obs_all),
        obs: obs_all,
        dirs: dirs_all,
    };
    let after_cal = ctx.score(calib, &c.obs);
    let held_out = if held.is_empty() {
        None
    } else {
        let b = restrict(&base.eval.misfit, &split.held_names, false);
        let a = restrict(&ext_eval.misfit, &split.held_names, false);
        (!b.items.is_empty()).then(|| gain_part(split.held_names.clone(), &b, &a))
    };
    if held_out.is_none() && !held.is_empty() {
        notes.push("the held-out tests have no data of their own: no held-out gain".into());
    }
    let gain = Gain {
        extension: c.name.clone(),
        params: c.params.clone(),
        calibration: gain_part(split.calib_names.clone(), &base.calib, &after_cal),
        held_out,
        all: gain_part(
            test_names(ctx.data, &all),
            &base.eval.misfit,
            &ext_eval.misfit,
        ),
    };
    Ok((Some(gain), ext_eval.dirs))
}
