//! The shared state of a diagnosis ([`Ctx`]): model runs on the dataset's tests, their
//! observables and their misfit.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use super::dataset::{self, Dataset, Scalar, TestData};
use super::error::DiagnoseError;
use super::misfit::{self, Misfit, Mismatch, Uncertainties};
use super::observables::{self, ObsMap, Spec, Value};
use super::{DiagnoseOptions, GainPart, ObservableGain};
use crate::scene::{LoadedScene, Protocol, Scene};
use crate::sim::Simulation;

/// What every step of a diagnosis shares: the model, the data and its observables,
/// the options, and the count of runs so far.
pub(super) struct Ctx<'a> {
    pub(super) base: Scene,
    pub(super) base_dir: PathBuf,
    pub(super) out: &'a Path,
    pub(super) opts: &'a DiagnoseOptions,
    pub(super) data: &'a Dataset,
    pub(super) specs: Vec<Spec>,
    pub(super) data_obs: Vec<ObsMap>,
    pub(super) global_obs: ObsMap,
    pub(super) unc: Uncertainties,
    pub(super) runs: AtomicUsize,
    pub(super) log: Mutex<()>,
}

/// One model evaluation over some tests.
pub(super) struct Eval {
    pub(super) misfit: Misfit,
    pub(super) obs: Vec<ObsMap>,
    pub(super) dirs: Vec<String>,
}

impl<'a> Ctx<'a> {
    /// The context of a diagnosis of `loaded` against `data` with the data's
    /// observables (specs, per test, dataset-level); no run made yet.
    pub(super) fn new(
        loaded: &LoadedScene,
        data: &'a Dataset,
        (specs, data_obs, global_obs): (Vec<Spec>, Vec<ObsMap>, ObsMap),
        out: &'a Path,
        opts: &'a DiagnoseOptions,
    ) -> Self {
        let mut unc = Uncertainties {
            overrides: data.uncertainties.clone(),
        };
        unc.overrides.retain(|_, v| *v > 0.0);
        Ctx {
            base: loaded.scene.clone(),
            base_dir: loaded.base_dir.clone(),
            out,
            opts,
            data,
            specs,
            data_obs,
            global_obs,
            unc,
            runs: AtomicUsize::new(0),
            log: Mutex::new(()),
        }
    }

    /// A line of progress on stderr (unless quiet).
    pub(super) fn say(&self, msg: &str) {
        if !self.opts.quiet {
            let _g = self.log.lock();
            eprintln!("diagnose: {msg}");
        }
    }

    /// `scene` at the confining stress of test `test`.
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
    fn run(&self, scene: &Scene, dir: &Path) -> Result<TestData, DiagnoseError> {
        let t = Instant::now();
        let _ = std::fs::remove_dir_all(dir);
        let loaded = LoadedScene {
            scene: scene.clone(),
            base_dir: self.base_dir.clone(),
        };
        let run_error = |e: String| DiagnoseError::Run(e);
        let mut sim =
            Simulation::new(&loaded, &self.opts.registry).map_err(|e| run_error(e.to_string()))?;
        sim.attach_output(dir)
            .map_err(|e| run_error(e.to_string()))?;
        let rep = sim.run(Some(self.opts.max_steps), |_| {});
        self.runs.fetch_add(1, Ordering::Relaxed);
        crate::sim::write_summary(dir, &rep.summary).map_err(|e| run_error(e.to_string()))?;
        if rep.failed || sim.phase() != crate::protocol::Phase::Done {
            return Err(DiagnoseError::Unfinished {
                dir: dir.to_path_buf(),
                stop: rep.stop,
            });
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
    pub(super) fn run_tests(
        &self,
        scene: &Scene,
        tests: &[usize],
        dir: &Path,
        parallel: bool,
    ) -> Result<(Vec<ObsMap>, Vec<String>), DiagnoseError> {
        let job = |&t: &usize| -> Result<(ObsMap, String), DiagnoseError> {
            let d = dir.join(sanitize(&self.data.tests[t].name));
            let td = self.run(&self.scene_for(scene, t), &d)?;
            Ok((
                observables::compute(&td, &self.specs[t]),
                d.display().to_string(),
            ))
        };
        let res: Vec<Result<(ObsMap, String), DiagnoseError>> = if parallel {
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
    pub(super) fn score(&self, tests: &[usize], obs: &[ObsMap]) -> Misfit {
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

    /// Run `scene` on `tests` under `dir` and score it.
    pub(super) fn evaluate(
        &self,
        scene: &Scene,
        tests: &[usize],
        dir: &Path,
        parallel: bool,
    ) -> Result<Eval, DiagnoseError> {
        let (obs, dirs) = self.run_tests(scene, tests, dir, parallel)?;
        Ok(Eval {
            misfit: self.score(tests, &obs),
            obs,
            dirs,
        })
    }
}

/// The uncertainties given with the scalars.
fn scalar_unc(m: &BTreeMap<String, Scalar>) -> BTreeMap<String, f64> {
    m.iter()
        .filter_map(|(k, s)| s.uncertainty.map(|u| (k.clone(), u)))
        .collect()
}

/// `s` as a folder name (ASCII letters, digits, `-` and `.`; `_` for the rest).
pub(super) fn sanitize(s: &str) -> String {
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

/// Before/after per observable over `tests`.
pub(super) fn gain_part(tests: Vec<String>, before: &Misfit, after: &Misfit) -> GainPart {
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
pub(super) fn restrict(m: &Misfit, tests: &[String], global: bool) -> Misfit {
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

/// The scalar observables of `o`.
pub(super) fn scalars_of(o: &ObsMap) -> BTreeMap<String, f64> {
    o.iter()
        .filter_map(|(k, v)| v.scalar().map(|x| (k.clone(), x)))
        .collect()
}
