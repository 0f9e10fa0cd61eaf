//! The shared state of a diagnosis ([`Ctx`]): model runs on the dataset's tests and seeds,
//! their observables and their misfit.
//!
//! Every run goes through the sweep executor ([`crate::sweep::exec::execute`]): the scene of
//! each run is written as `<dir>/<run>.ron` beside its run directory `<dir>/<run>/`, and the
//! runs of one evaluation (tests × seeds) are that executor's points, each a child
//! `grainbox run`. So a run directory that holds a finished run of the same scene is not run
//! again (a diagnosis run again in the same folder resumes), a failed run leaves its
//! `sweep_point.json`, and another executor of the sweep module serves diagnose too.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Condvar, Mutex};

use super::dataset::{self, Dataset, Scalar, TestData};
use super::error::DiagnoseError;
use super::misfit::{self, Misfit, Mismatch, Uncertainties};
use super::observables::{self, ObsMap, Spec, Value};
use super::{DiagnoseOptions, GainPart, ObservableGain};
use crate::scene::{LoadedScene, ParticleSource, Protocol, Scene};
use crate::sweep::exec::{self, Event, ExecOptions, Status};
use crate::sweep::points::Point;

/// The observables of one test, one map per seed run.
pub(super) type TestObs = Vec<ObsMap>;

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
    /// Child processes that may still start (at most `opts.jobs` over every caller).
    slots: (Mutex<usize>, Condvar),
}

/// One model evaluation over some tests and seeds.
pub(super) struct Eval {
    /// Mean over the seeds, with its standard error.
    pub(super) misfit: Misfit,
    /// Per test, per seed.
    pub(super) obs: Vec<TestObs>,
    /// Per test, the run directory of the first seed.
    pub(super) dirs: Vec<String>,
}

/// Never set: a diagnosis is not stopped by a signal through the executor.
static NO_STOP: AtomicBool = AtomicBool::new(false);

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
            slots: (Mutex::new(opts.jobs.max(1)), Condvar::new()),
        }
    }

    /// A line of progress on stderr (unless quiet).
    pub(super) fn say(&self, msg: &str) {
        if !self.opts.quiet {
            let _g = self.log.lock();
            eprintln!("diagnose: {msg}");
        }
    }

    /// The seeds every scene is run with: the scene's seed, +1, … (`opts.seeds` of them).
    pub(super) fn seeds(&self, scene: &Scene) -> Vec<u64> {
        (0..self.opts.seeds.max(1) as u64)
            .map(|k| scene.seed.wrapping_add(k))
            .collect()
    }

    /// `scene` at the confining stress of test `test`, with `seed`, its packing file (if
    /// any) made absolute so that the scene can be written elsewhere.
    fn scene_for(&self, scene: &Scene, test: usize, seed: u64) -> Scene {
        let mut s = scene.clone();
        if let (Some(p), Protocol::Biaxial(b)) =
            (self.data.tests[test].confining_stress, &mut s.protocol)
        {
            b.confining_stress = p;
        }
        if let ParticleSource::Packing { file, .. } = &mut s.particles
            && Path::new(file.as_str()).is_relative()
        {
            let abs = std::path::absolute(self.base_dir.join(&*file))
                .unwrap_or_else(|_| self.base_dir.join(&*file));
            *file = abs.display().to_string();
        }
        s.seed = seed;
        s
    }

    /// Wait for a free child-process slot and take up to `want` of them.
    fn take_slots(&self, want: usize) -> usize {
        let (m, cv) = &self.slots;
        let mut free = m.lock().unwrap_or_else(|e| e.into_inner());
        while *free == 0 {
            free = cv.wait(free).unwrap_or_else(|e| e.into_inner());
        }
        let n = want.clamp(1, *free);
        *free -= n;
        n
    }

    fn give_slots(&self, n: usize) {
        let (m, cv) = &self.slots;
        *m.lock().unwrap_or_else(|e| e.into_inner()) += n;
        cv.notify_all();
    }

    /// Run `runs` (name, scene) into `dir/<name>/` through the sweep executor, up to `want`
    /// at a time (as the free slots allow); each run's
    /// test read back, or why not. A scene file that differs from the one an earlier
    /// diagnosis wrote clears its run directory first (so only runs of the same scene are
    /// reused). Reads and writes `dir`.
    fn run_scenes(
        &self,
        dir: &Path,
        runs: &[(String, Scene)],
        want: usize,
    ) -> Vec<Result<TestData, DiagnoseError>> {
        let mut points = Vec::new();
        let mut errors: Vec<Option<DiagnoseError>> = Vec::new();
        for (name, scene) in runs {
            let (point, err) = self.prepare(dir, name, scene);
            points.push(point);
            errors.push(err);
        }
        let exe = match grainbox_exe(self.opts) {
            Ok(e) => e,
            Err(e) => {
                return runs
                    .iter()
                    .map(|_| Err(DiagnoseError::Run(e.clone())))
                    .collect();
            }
        };
        let jobs = self.take_slots(want.min(points.len()));
        let opts = ExecOptions {
            exe,
            jobs,
            executor: self.opts.executor.clone(),
        };
        let mut started = vec![false; points.len()];
        let outcomes = exec::execute(&points, dir, &opts, None, &NO_STOP, |ev, _| match ev {
            Event::Started(i, _) => {
                started[i] = true;
                self.runs.fetch_add(1, Ordering::Relaxed);
            }
            Event::Finished(i, p, o) => {
                let cpu = o
                    .cpu_seconds
                    .map_or(String::new(), |c| format!(", {c:.1} s CPU"));
                let shown = dir.join(&p.name);
                let shown = shown.strip_prefix(self.out).unwrap_or(&shown);
                let verb = if started[i] { "ran" } else { "kept" };
                self.say(&format!(
                    "  {verb} {} ({}{cpu})",
                    shown.display(),
                    o.status.word()
                ));
            }
        });
        self.give_slots(jobs);
        points
            .iter()
            .zip(outcomes)
            .zip(errors)
            .map(|((p, o), err)| {
                if let Some(e) = err {
                    return Err(e);
                }
                let d = dir.join(&p.name);
                match o.status {
                    Status::Done => Ok(dataset::load_run_test(&d)?),
                    s => Err(DiagnoseError::Unfinished {
                        dir: d,
                        stop: match s.error() {
                            e if e.is_empty() => s.word().to_string(),
                            e => e,
                        },
                    }),
                }
            })
            .collect()
    }

    /// The executor's point of run `name` of `scene` under `dir`: the scene written to
    /// `dir/<name>.ron` (a different earlier one clears `dir/<name>/`).
    fn prepare(&self, dir: &Path, name: &str, scene: &Scene) -> (Point, Option<DiagnoseError>) {
        let file = dir.join(format!("{name}.ron"));
        let text = crate::scene::to_ron(scene);
        let mut err = None;
        if std::fs::read_to_string(&file).ok().as_deref() != Some(text.as_str()) {
            let _ = std::fs::remove_dir_all(dir.join(name));
            let written = std::fs::create_dir_all(dir)
                .map_err(|e| e.to_string())
                .and_then(|_| crate::core::output::write_atomic(&file, text.as_bytes()));
            if let Err(e) = written {
                err = Some(DiagnoseError::Run(format!(
                    "cannot write {}: {e}",
                    file.display()
                )));
            }
        }
        let point = Point {
            name: name.to_string(),
            scene: file,
            scene_name: scene.name.clone(),
            sets: Vec::new(),
            seed: scene.seed,
            seed_set: false,
        };
        (point, err)
    }

    /// Run `scene` on `tests` and every seed (as many at a time as the free slots allow
    /// when `parallel`, else one at a time), runs under `dir` (`dir/<test>/`, or `dir/<test>_s<seed>/`
    /// with several seeds); observables per test and seed, and the run directory of the
    /// first seed per test.
    pub(super) fn run_tests(
        &self,
        scene: &Scene,
        tests: &[usize],
        dir: &Path,
        parallel: bool,
    ) -> Result<(Vec<TestObs>, Vec<String>), DiagnoseError> {
        let seeds = self.seeds(scene);
        let name = |t: usize, seed: u64| {
            let n = sanitize(&self.data.tests[t].name);
            if seeds.len() > 1 {
                format!("{n}_s{seed}")
            } else {
                n
            }
        };
        let mut runs = Vec::new();
        for &t in tests {
            for &seed in &seeds {
                runs.push((name(t, seed), self.scene_for(scene, t, seed)));
            }
        }
        let want = if parallel { runs.len() } else { 1 };
        let mut res = self.run_scenes(dir, &runs, want).into_iter();
        let (mut obs, mut dirs) = (Vec::new(), Vec::new());
        for &t in tests {
            let mut per_seed = Vec::new();
            for _ in &seeds {
                let td = res.next().ok_or(DiagnoseError::NoEvaluation)??;
                per_seed.push(observables::compute(&td, &self.specs[t]));
            }
            obs.push(per_seed);
            dirs.push(dir.join(name(t, seeds[0])).display().to_string());
        }
        Ok((obs, dirs))
    }

    /// Misfit of model observables `obs` (per test, per seed) of `tests`: on each seed,
    /// the tests' observables and the dataset-level scalars against the mean over these
    /// tests; then the mean over the seeds with its standard error.
    pub(super) fn score(&self, tests: &[usize], obs: &[TestObs]) -> Misfit {
        let k = obs.iter().map(Vec::len).min().unwrap_or(0).max(1);
        let per_seed: Vec<Misfit> = (0..k)
            .map(|s| {
                let o: Vec<ObsMap> = obs
                    .iter()
                    .map(|t| t.get(s).cloned().unwrap_or_default())
                    .collect();
                self.score_one(tests, &o)
            })
            .collect();
        misfit::mean_over_seeds(per_seed)
    }

    /// [`Ctx::score`] of one seed: `obs` per test.
    fn score_one(&self, tests: &[usize], obs: &[ObsMap]) -> Misfit {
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

/// The `grainbox` binary the runs are made with: `opts.exe`, else this process's own
/// executable when it is `grainbox`, else a `grainbox` beside it or one folder up (a test
/// binary in `target/<profile>/deps/`).
fn grainbox_exe(opts: &DiagnoseOptions) -> Result<PathBuf, String> {
    if let Some(e) = &opts.exe {
        return Ok(e.clone());
    }
    let me =
        std::env::current_exe().map_err(|e| format!("cannot find the grainbox binary: {e}"))?;
    let name = format!("grainbox{}", std::env::consts::EXE_SUFFIX);
    if me.file_name().is_some_and(|n| n == name.as_str()) {
        return Ok(me);
    }
    me.ancestors()
        .skip(1)
        .take(2)
        .map(|d| d.join(&name))
        .find(|p| p.is_file())
        .ok_or_else(|| {
            format!(
                "no grainbox binary beside {} to run the scenes with: set DiagnoseOptions::exe",
                me.display()
            )
        })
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
        before_se: before.se,
        after: after.total,
        after_se: after.se,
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
    Misfit::from_items(items)
}

/// The scalar observables of one test: the mean over its seeds of those every seed has.
pub(super) fn scalars_of(o: &TestObs) -> BTreeMap<String, f64> {
    let Some(first) = o.first() else {
        return BTreeMap::new();
    };
    first
        .keys()
        .filter_map(|k| {
            let v: Vec<f64> = o
                .iter()
                .filter_map(|m| m.get(k).and_then(Value::scalar))
                .collect();
            (v.len() == o.len()).then(|| (k.clone(), v.iter().sum::<f64>() / v.len() as f64))
        })
        .collect()
}
