//! Diagnosis of a model against measured data (`grainbox diagnose`): what the model gets
//! wrong, which candidate extension explains it, its calibrated parameters, and the gain.
//!
//! 1. [`dataset`]: load the measured dataset (or any run directory);
//! 2. [`observables`]: the same observables from the data and from model runs;
//! 3. [`misfit`]: z-scores per observable and the total χ²;
//! 4. [`extensions`]: candidate causes as scene transformations with bounded parameters;
//! 5. [`calibrate`]: a bounded optimiser needing few runs, same seed for every run;
//! 6. [`rank`]: rank by misfit explained with a penalty per parameter; ambiguity;
//! 7. [`report`]: `diagnosis.json` and `report.html`.
//!
//! Runs go to `OUT/runs/<candidate>/…` (each a full run directory), at most
//! [`DiagnoseOptions::jobs`] at a time, with progress on stderr.
pub mod calibrate;
pub mod dataset;
pub mod extensions;
pub mod misfit;
pub mod observables;
pub mod rank;
pub mod report;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use serde::Serialize;

pub use calibrate::{Calibration, Evaluation, minimise};
pub use dataset::{Dataset, Scalar, TestData, load_dataset};
pub use extensions::{Extension, ExtensionRegistry, Param, SHAPE_OVERLAP};
pub use misfit::{Misfit, Mismatch, Uncertainties};
pub use observables::{ObsMap, Spec, Value};
pub use rank::{Ambiguity, Cause};

use crate::registry::Registry;
use crate::scene::{self, LoadedScene, Protocol, Scene};
use crate::sim::Simulation;

/// Options of [`diagnose`].
#[derive(Clone)]
pub struct DiagnoseOptions {
    /// Candidate extensions by name (None: every registered one not marked slow).
    pub candidates: Option<Vec<String>>,
    /// With `candidates: None`, also try the slow ones (`particle_shape`).
    pub include_slow: bool,
    /// The extensions known (built-ins plus the user's).
    pub extensions: ExtensionRegistry,
    /// Contact laws, shapes and systems the runs are built with.
    pub registry: Registry,
    /// Calibration runs per free parameter of a candidate (one run for none).
    pub runs_per_parameter: usize,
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
}

impl Default for DiagnoseOptions {
    fn default() -> Self {
        DiagnoseOptions {
            candidates: None,
            include_slow: false,
            extensions: ExtensionRegistry::default(),
            registry: Registry::default(),
            runs_per_parameter: 6,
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
    pub after: f64,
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
    pub mismatches: Vec<Mismatch>,
    /// Plain sentences on the worst observables.
    pub summary: Vec<String>,
    pub causes: Vec<Cause>,
    pub chosen: Option<String>,
    pub ambiguities: Vec<Ambiguity>,
    pub gain: Option<Gain>,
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

struct Ctx<'a> {
    base: Scene,
    base_dir: PathBuf,
    out: &'a Path,
    opts: &'a DiagnoseOptions,
    data: &'a Dataset,
    specs: Vec<Spec>,
    data_obs: Vec<ObsMap>,
    global_obs: ObsMap,
    unc: Uncertainties,
    runs: AtomicUsize,
    log: Mutex<()>,
}

/// One model evaluation over some tests.
struct Eval {
    misfit: Misfit,
    obs: Vec<ObsMap>,
    dirs: Vec<String>,
}

impl Ctx<'_> {
    fn say(&self, msg: &str) {
        if !self.opts.quiet {
            let _g = self.log.lock();
            eprintln!("diagnose: {msg}");
        }
    }

    fn scene_for(&self, scene: &Scene, test: usize) -> Scene {
        let mut s = scene.clone();
        if let (Some(p), Protocol::Biaxial(b)) =
            (self.data.tests[test].confining_stress, &mut s.protocol)
        {
            b.confining_stress = p;
        }
        s
    }

    /// Run `scene` into `dir` and read it back as a test.
    fn run(&self, scene: &Scene, dir: &Path) -> Result<TestData, String> {
        let t = Instant::now();
        let _ = std::fs::remove_dir_all(dir);
        let loaded = LoadedScene {
            scene: scene.clone(),
            base_dir: self.base_dir.clone(),
        };
        let mut sim = Simulation::new(&loaded, &self.opts.registry)?;
        sim.attach_output(dir)?;
        let rep = sim.run(Some(self.opts.max_steps), |_| {});
        self.runs.fetch_add(1, Ordering::Relaxed);
        crate::sim::write_summary(dir, &rep.summary)?;
        if rep.failed || sim.phase() != crate::protocol::Phase::Done {
            return Err(format!(
                "run {} did not finish: {}",
                dir.display(),
                rep.stop
            ));
        }
        let td = dataset::load_run_test(dir)?;
        self.say(&format!(
            "  ran {} ({} steps, {:.1} s)",
            dir.strip_prefix(self.out).unwrap_or(dir).display(),
            rep.steps,
            t.elapsed().as_secs_f64()
        ));
        Ok(td)
    }

    /// Run `scene` on `tests` (in parallel when `parallel`), runs under `dir`; observables
    /// and run directories per test.
    fn run_tests(
        &self,
        scene: &Scene,
        tests: &[usize],
        dir: &Path,
        parallel: bool,
    ) -> Result<(Vec<ObsMap>, Vec<String>), String> {
        let job = |&t: &usize| -> Result<(ObsMap, String), String> {
            let d = dir.join(sanitize(&self.data.tests[t].name));
            let td = self.run(&self.scene_for(scene, t), &d)?;
            Ok((
                observables::compute(&td, &self.specs[t]),
                d.display().to_string(),
            ))
        };
        let res: Vec<Result<(ObsMap, String), String>> = if parallel {
            par_map(tests, self.opts.jobs, job)
        } else {
            tests.iter().map(job).collect()
        };
        let (mut obs, mut dirs) = (Vec::new(), Vec::new());
        for r in res {
            let (o, d) = r?;
            obs.push(o);
            dirs.push(d);
        }
        Ok((obs, dirs))
    }

    /// Misfit of model observables `obs` of `tests`; dataset-level scalars against the mean
    /// over these tests.
    fn score(&self, tests: &[usize], obs: &[ObsMap]) -> Misfit {
        let mut misfit = Misfit::default();
        for (k, o) in obs.iter().enumerate() {
            let t = tests[k];
            misfit.merge(misfit::compare(
                &self.data.tests[t].name,
                &self.data_obs[t],
                o,
                &self.unc,
                &scalar_unc(&self.data.tests[t].scalars),
            ));
        }
        let mut mean = ObsMap::new();
        for k in self.global_obs.keys() {
            let v: Vec<f64> = obs
                .iter()
                .filter_map(|o| o.get(k).and_then(Value::scalar))
                .collect();
            if v.len() == obs.len() && !v.is_empty() {
                mean.insert(
                    k.clone(),
                    Value::Scalar(v.iter().sum::<f64>() / v.len() as f64),
                );
            }
        }
        misfit.merge(misfit::compare(
            "all tests",
            &self.global_obs,
            &mean,
            &self.unc,
            &scalar_unc(&self.data.scalars),
        ));
        misfit
    }

    fn evaluate(
        &self,
        scene: &Scene,
        tests: &[usize],
        dir: &Path,
        parallel: bool,
    ) -> Result<Eval, String> {
        let (obs, dirs) = self.run_tests(scene, tests, dir, parallel)?;
        Ok(Eval {
            misfit: self.score(tests, &obs),
            obs,
            dirs,
        })
    }
}

fn scalar_unc(m: &BTreeMap<String, Scalar>) -> BTreeMap<String, f64> {
    m.iter()
        .filter_map(|(k, s)| s.uncertainty.map(|u| (k.clone(), u)))
        .collect()
}

fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Map `f` over `items` with at most `jobs` threads, keeping the order.
pub fn par_map<T: Sync, R: Send>(items: &[T], jobs: usize, f: impl Fn(&T) -> R + Sync) -> Vec<R> {
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Option<R>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, items.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= items.len() {
                        break;
                    }
                    let r = f(&items[i]);
                    out.lock().unwrap()[i] = Some(r);
                }
            });
        }
    });
    out.into_inner()
        .unwrap()
        .into_iter()
        .map(|r| r.expect("every item mapped"))
        .collect()
}

fn gain_part(tests: Vec<String>, before: &Misfit, after: &Misfit) -> GainPart {
    let mut per = Vec::new();
    for b in &before.items {
        if let Some(a) = after
            .items
            .iter()
            .find(|a| a.observable == b.observable && a.test == b.test)
        {
            per.push(ObservableGain {
                observable: b.observable.clone(),
                test: b.test.clone(),
                data: b.data,
                model: b.model,
                extended: a.model,
                z_before: b.z,
                z_after: a.z,
            });
        }
    }
    GainPart {
        tests,
        before: before.total,
        after: after.total,
        reduction: if before.total > 0.0 {
            1.0 - after.total / before.total
        } else {
            0.0
        },
        per_observable: per,
    }
}

/// Keep the items of `m` belonging to `tests` (by name; plus `all tests` when `global`).
fn restrict(m: &Misfit, tests: &[String], global: bool) -> Misfit {
    let items: Vec<Mismatch> = m
        .items
        .iter()
        .filter(|i| tests.contains(&i.test) || (global && i.test == "all tests"))
        .cloned()
        .collect();
    Misfit {
        total: items.iter().map(|i| i.z * i.z).sum(),
        items,
    }
}

/// Diagnose the model scene `model` against the dataset `measured`; write
/// `out/diagnosis.json` and `out/report.html`.
pub fn diagnose(
    measured: &Path,
    model: &Path,
    out: &Path,
    opts: &DiagnoseOptions,
) -> Result<Diagnosis, String> {
    let t0 = Instant::now();
    let data = load_dataset(measured)?;
    let loaded = scene::load(model, &opts.sets)?;
    scene::validate::validate(&loaded.scene, &opts.registry).map_err(|e| e.join("\n"))?;
    let Protocol::Biaxial(b) = &loaded.scene.protocol else {
        return Err(format!(
            "{}: diagnose needs a Biaxial protocol in the model scene",
            model.display()
        ));
    };
    let model_max = b.target_deviatoric_strain;
    std::fs::create_dir_all(out).map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    let mut notes = Vec::new();

    // Observables of the data, and the specs the model is measured with.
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
        return Err(format!(
            "dataset {}: no observable to compare",
            measured.display()
        ));
    }
    for (k, _) in global_obs.iter().chain(data_obs.iter().flatten()) {
        if observables::OBSERVABLES.iter().all(|o| o.0 != k) {
            notes.push(format!(
                "scalar `{k}` is not an observable the model runs give; ignored"
            ));
        }
    }
    let n = data.tests.len();
    let calib: Vec<usize> = match &opts.calibration_tests {
        Some(v) => {
            if let Some(bad) = v.iter().find(|i| **i >= n) {
                return Err(format!("calibration test {bad} out of range ({n} tests)"));
            }
            v.clone()
        }
        None => {
            let mut idx: Vec<usize> = (0..n).collect();
            idx.sort_by(|a, b| {
                data.tests[*a]
                    .confining_stress
                    .unwrap_or(0.0)
                    .total_cmp(&data.tests[*b].confining_stress.unwrap_or(0.0))
            });
            vec![idx[(n - 1) / 2]]
        }
    };
    let held: Vec<usize> = (0..n).filter(|i| !calib.contains(i)).collect();
    let tests_info: Vec<TestInfo> = data
        .tests
        .iter()
        .enumerate()
        .map(|(i, t)| TestInfo {
            name: t.name.clone(),
            confining_stress: t.confining_stress,
            calibration: calib.contains(&i),
            observables: data_obs[i].keys().cloned().collect(),
            spec: specs[i].clone(),
        })
        .collect();
    let mut unc = Uncertainties {
        overrides: data.uncertainties.clone(),
    };
    unc.overrides.retain(|_, v| *v > 0.0);
    let base_dir = loaded.base_dir.clone();
    let ctx = Ctx {
        base: loaded.scene.clone(),
        base_dir,
        out,
        opts,
        data: &data,
        specs,
        data_obs,
        global_obs,
        unc,
        runs: AtomicUsize::new(0),
        log: Mutex::new(()),
    };
    let names =
        |ix: &[usize]| -> Vec<String> { ix.iter().map(|&i| data.tests[i].name.clone()).collect() };
    let (calib_names, held_names) = (names(&calib), names(&held));

    // The model as it is, on every test.
    ctx.say(&format!(
        "model {} against {} ({} test(s); calibrating on {})",
        loaded.scene.name,
        data.name,
        n,
        calib_names.join(", ")
    ));
    let all: Vec<usize> = (0..n).collect();
    let base_eval = ctx.evaluate(&ctx.base, &all, &out.join("runs").join("baseline"), true)?;
    let calib_obs: Vec<ObsMap> = calib.iter().map(|&t| base_eval.obs[t].clone()).collect();
    let before_cal = ctx.score(&calib, &calib_obs);
    ctx.say(&format!(
        "model misfit χ² = {:.1} on the calibration test(s)",
        before_cal.total
    ));
    let mismatches = before_cal.ranked();
    let summary: Vec<String> = mismatches
        .iter()
        .filter(|m| m.z.abs() >= 1.0)
        .take(5)
        .map(|m| format!("{} [{}]", m.sentence, m.test))
        .collect();

    // Candidates.
    let cands = opts
        .extensions
        .select(opts.candidates.as_deref(), opts.include_slow)?;
    if opts.candidates.is_none()
        && !opts.include_slow
        && let Some(e) = opts.extensions.all().iter().find(|e| e.slow)
    {
        notes.push(format!(
            "candidate `{}` left out as slow (set include_slow or name it in candidates): {}",
            e.name, e.description
        ));
    }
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
        let used = ctx.runs.load(Ordering::Relaxed) + held.len();
        let avail = max.saturating_sub(used) / calib.len().max(1);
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
    let work: Vec<usize> = (0..cands.len()).collect();
    let results: Vec<Cause> = par_map(&work, opts.jobs, |&ci| {
        let ext = &cands[ci];
        let root = out.join("runs").join(sanitize(&ext.name));
        let mut k = 0usize;
        let best: Mutex<Option<(f64, Eval)>> = Mutex::new(None);
        let mut failures = Vec::new();
        let cal = minimise(&ext.params, budgets[ci], |v| {
            k += 1;
            let pv: Vec<String> = ext
                .params
                .iter()
                .zip(v)
                .map(|(p, x)| format!("{} = {x:.4}", p.name))
                .collect();
            let e = ext.apply(&ctx.base, v).and_then(|scene| {
                ctx.evaluate(&scene, &calib, &root.join(format!("e{k:02}")), false)
            });
            let e = match e {
                Ok(e) => e,
                Err(err) => {
                    // Counted as an infinite misfit; said and kept, not swallowed.
                    let msg = format!("run {k} ({}): {err}", pv.join(", "));
                    ctx.say(&format!("[{}] {msg}", ext.name));
                    failures.push(msg);
                    return Err(err);
                }
            };
            let m = e.misfit.total;
            ctx.say(&format!(
                "[{}] run {k}: {} → χ² = {m:.1}",
                ext.name,
                pv.join(", ")
            ));
            let mut b = best.lock().unwrap();
            if b.as_ref().is_none_or(|x| m < x.0) {
                *b = Some((m, e));
            }
            Ok(m)
        });
        let best = best.into_inner().unwrap();
        match (cal, best) {
            (Ok(c), Some((_, e))) => Cause {
                rank: 0,
                name: ext.name.clone(),
                description: ext.description.clone(),
                params: ext
                    .params
                    .iter()
                    .map(|p| p.name.clone())
                    .zip(c.best.iter().copied())
                    .collect(),
                parameters: ext.params.len(),
                misfit_before: before_cal.total,
                misfit_after: c.misfit,
                explained_fraction: 0.0,
                score: 0.0,
                runs: c.evaluations.len(),
                evaluations: c.evaluations,
                error: None,
                failed_runs: failures,
                model_scalars: e.obs.first().map(scalars_of).unwrap_or_default(),
                run_dirs: e.dirs,
                mismatches_after: e.misfit.ranked(),
                obs: e.obs,
            },
            (r, _) => Cause {
                rank: 0,
                name: ext.name.clone(),
                description: ext.description.clone(),
                params: BTreeMap::new(),
                parameters: ext.params.len(),
                misfit_before: before_cal.total,
                misfit_after: f64::INFINITY,
                explained_fraction: f64::NAN,
                score: f64::INFINITY,
                runs: k,
                evaluations: Vec::new(),
                error: Some(r.err().unwrap_or_else(|| "no successful run".into())),
                failed_runs: failures,
                model_scalars: BTreeMap::new(),
                run_dirs: Vec::new(),
                mismatches_after: Vec::new(),
                obs: Vec::new(),
            },
        }
    });
    let mut causes = results;
    rank::rank(&mut causes, opts.penalty_per_parameter);
    for c in &causes {
        match &c.error {
            None => ctx.say(&format!(
                "#{} {}: explains {:.0} % (χ² {:.1} → {:.1})",
                c.rank,
                c.name,
                100.0 * c.explained_fraction,
                c.misfit_before,
                c.misfit_after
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
    let ambiguities =
        rank::ambiguities(&causes, opts.ambiguity, opts.ambiguity_sigmas, &data_names);
    for a in &ambiguities {
        ctx.say(&a.sentence);
    }

    // The chosen extension and its gain.
    let chosen = causes
        .iter()
        .find(|c| c.rank == 1 && c.explained_fraction >= opts.min_explained)
        .cloned();
    let mut gain = None;
    let mut extended_runs = Vec::new();
    if let Some(c) = &chosen {
        let ext = cands.iter().find(|e| e.name == c.name).expect("candidate");
        let values: Vec<f64> = ext.params.iter().map(|p| c.params[&p.name]).collect();
        let scene = ext.apply(&ctx.base, &values)?;
        // The calibration tests were run at these parameters already; run the others.
        let root = out
            .join("runs")
            .join(format!("{}_chosen", sanitize(&c.name)));
        let (held_obs, held_dirs) = ctx.run_tests(&scene, &held, &root, true)?;
        let mut obs_all: Vec<ObsMap> = vec![ObsMap::new(); n];
        let mut dirs_all: Vec<String> = vec![String::new(); n];
        for (k, &t) in calib.iter().enumerate() {
            obs_all[t] = c.obs[k].clone();
            dirs_all[t] = c.run_dirs[k].clone();
        }
        for (k, &t) in held.iter().enumerate() {
            obs_all[t] = held_obs[k].clone();
            dirs_all[t] = held_dirs[k].clone();
        }
        let ext_eval = Eval {
            misfit: ctx.score(&all, &obs_all),
            obs: obs_all,
            dirs: dirs_all,
        };
        let after_cal = ctx.score(&calib, &c.obs);
        let held_out = if held.is_empty() {
            None
        } else {
            let b = restrict(&base_eval.misfit, &held_names, false);
            let a = restrict(&ext_eval.misfit, &held_names, false);
            (!b.items.is_empty()).then(|| gain_part(held_names.clone(), &b, &a))
        };
        if held_out.is_none() && !held.is_empty() {
            notes.push("the held-out tests have no data of their own: no held-out gain".into());
        }
        let all_names = names(&all);
        gain = Some(Gain {
            extension: c.name.clone(),
            params: c.params.clone(),
            calibration: gain_part(calib_names.clone(), &before_cal, &after_cal),
            held_out,
            all: gain_part(all_names, &base_eval.misfit, &ext_eval.misfit),
        });
        extended_runs = ext_eval.dirs;
    } else {
        notes.push(format!(
            "no candidate explains at least {:.0} % of the misfit: no extension chosen",
            100.0 * opts.min_explained
        ));
    }
    let runs = ctx.runs.load(Ordering::Relaxed);
    let d = Diagnosis {
        dataset: data.name.clone(),
        dataset_source: data.source.clone(),
        model: loaded.scene.name.clone(),
        tests: tests_info,
        misfit_before: before_cal.total,
        mismatches,
        summary,
        causes,
        chosen: chosen.map(|c| c.name),
        ambiguities,
        gain,
        runs,
        wall_seconds: t0.elapsed().as_secs_f64(),
        notes,
        baseline_runs: base_eval.dirs,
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

fn scalars_of(o: &ObsMap) -> BTreeMap<String, f64> {
    o.iter()
        .filter_map(|(k, v)| v.scalar().map(|x| (k.clone(), x)))
        .collect()
}
