//! A simulation: the world built from a scene, the stage graph, and the
//! loop that runs it and writes the run directory.

pub mod checkpoint;
pub mod cputime;
pub mod error;
pub mod snapshot;
pub mod stage_timer;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use bevy_ecs::prelude::*;
use serde_json::json;

use crate::core::stage_graph;
use crate::law::Interactions;
use crate::model::*;
use crate::protocol::tracks::TracksWriter;
use crate::protocol::{Expansion, ExpansionPlan, Phase, ProtocolState};
use crate::registry::Registry;
use crate::scene::{self, LoadedScene, ParticleSource, Scene};
use crate::stages::default_plugins;
use crate::stages::measure::{HistoryWriter, Observables};
pub use error::SimError;

pub struct Simulation {
    pub world: World,
    pub schedule: Schedule,
    pub scene: Scene,
    /// The run directory once outputs are attached (checkpoints go there).
    pub out_dir: Option<PathBuf>,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct RunReport {
    pub stop: String,
    pub failed: bool,
    /// The signal (SIGINT/SIGTERM) that interrupted the run; a checkpoint
    /// was written before stopping if `checkpoint` is set.
    pub interrupted: Option<i32>,
    /// The last checkpoint written by this run.
    pub checkpoint: Option<PathBuf>,
    /// Checkpoints written and their total write time (s).
    pub checkpoints: u32,
    pub checkpoint_seconds: f64,
    pub steps: u64,
    pub wall_seconds: f64,
    pub summary: serde_json::Value,
}

impl Simulation {
    /// Validate `scene` and build its world and schedule.
    pub fn new(loaded: &LoadedScene, registry: &Registry) -> Result<Self, SimError> {
        Self::build(loaded, registry, None)
    }

    /// Continue from a checkpoint's bytes (see [`crate::sim::checkpoint`]):
    /// `loaded` must be the scene that wrote it. Outputs are not attached.
    pub fn from_checkpoint(
        loaded: &LoadedScene,
        registry: &Registry,
        bytes: &[u8],
    ) -> Result<Self, SimError> {
        let (header, payload) = checkpoint::parse(bytes)?;
        if header.scene_hash != checkpoint::scene_hash(&loaded.scene) {
            return Err(SimError::OtherScene {
                checkpoint_scene: header.scene_name.to_string(),
                scene: loaded.scene.name.clone(),
            });
        }
        let mut state = checkpoint::State::decode(payload)?;
        state.check(&loaded.scene)?;
        let particles = state.take_particles();
        let mut sim = Self::build(loaded, registry, Some(particles))?;
        state.apply(&mut sim.world)?;
        Ok(sim)
    }

    /// Continue the run in `dir` from `dir/checkpoint.bin` with the scene
    /// `dir/scene.ron`: outputs are cut back to the checkpoint and appended.
    pub fn resume(dir: &Path, registry: &Registry) -> Result<Self, SimError> {
        let scene_path = dir.join("scene.ron");
        if !scene_path.is_file() {
            return Err(SimError::NotARunDirectory {
                dir: dir.to_path_buf(),
            });
        }
        let loaded = scene::load(&scene_path, &[])?;
        let bytes = checkpoint::read(dir).map_err(|e| SimError::NoCheckpoint(e.to_string()))?;
        let ck = dir.join(checkpoint::FILE_NAME);
        let mut sim =
            Self::from_checkpoint(&loaded, registry, &bytes).map_err(|e| SimError::Resume {
                path: ck,
                source: Box::new(e),
            })?;
        sim.open_outputs(dir, true)?;
        Ok(sim)
    }

    fn writes_tracks(&self) -> bool {
        self.scene.output.tracks && self.protocol_name() == Some("biaxial")
    }

    /// The registered name of the protocol after settling (none for `Run`).
    pub fn protocol_name(&self) -> Option<&str> {
        self.world.resource::<ProtocolState>().kind_name()
    }

    /// The protocol's own files (e.g. `stages.csv`) into the run directory.
    fn write_protocol_outputs(&self) -> Result<(), SimError> {
        let (Some(dir), Some(k)) = (
            &self.out_dir,
            self.world.resource::<ProtocolState>().kind.clone(),
        ) else {
            return Ok(());
        };
        k.0.write_outputs(&self.world, dir)
            .map_err(SimError::Output)
    }

    /// The complete state as checkpoint file bytes.
    pub fn checkpoint_bytes(&mut self) -> Result<Vec<u8>, SimError> {
        let state = checkpoint::State::capture(&mut self.world)?;
        Ok(checkpoint::file_bytes(&self.scene, &state))
    }

    /// Hash of the complete state (see [`checkpoint::state_hash`]).
    pub fn state_hash(&mut self) -> Result<u64, SimError> {
        Ok(checkpoint::state_hash(&mut self.world)?)
    }

    /// Write `checkpoint.bin` into the run directory (atomically, after
    /// syncing the outputs it refers to).
    pub fn write_checkpoint(&mut self) -> Result<PathBuf, SimError> {
        let dir = self.out_dir.clone().ok_or(SimError::NoRunDirectory)?;
        self.world
            .resource_mut::<HistoryWriter>()
            .sync()
            .map_err(SimError::output)?;
        self.world
            .resource_mut::<TracksWriter>()
            .sync()
            .map_err(SimError::output)?;
        self.write_protocol_outputs()?;
        let bytes = self.checkpoint_bytes()?;
        Ok(checkpoint::write(&dir, &bytes)?)
    }

    fn build(
        loaded: &LoadedScene,
        registry: &Registry,
        restored: Option<Vec<ParticleBundle>>,
    ) -> Result<Self, SimError> {
        let scene = &loaded.scene;
        scene::validate::validate(scene, registry)?;
        let mut world =
            crate::setup::build::build_world_with(scene, &loaded.base_dir, registry, restored)?;
        let friction: Vec<f64> = world
            .resource::<Interactions>()
            .laws
            .iter()
            .map(|l| l.friction())
            .collect();
        let expansion = match &scene.particles {
            ParticleSource::Generate(g) => {
                let mats = world.resource::<Materials>().clone();
                let mut q = world.query::<(&Particle, &ShapeComp, &MaterialId)>();
                let mut full: Vec<(u32, crate::shape::Shape, f64)> = q
                    .iter(&world)
                    .map(|(p, s, m)| (p.index, s.0.clone(), mats.list[m.0 as usize].density))
                    .collect();
                full.sort_by_key(|x| x.0);
                Some(Expansion {
                    spec: ExpansionPlan {
                        initial_scale: g.initial_scale,
                        expand_steps: g.expand_steps,
                        equilibrium_ratio: g.equilibrium_ratio,
                    },
                    full: full.into_iter().map(|x| (x.1, x.2)).collect(),
                    scale: g.initial_scale,
                    steps_done: 0,
                })
            }
            _ => None,
        };
        let kind = registry.protocols.resolve(&scene.protocol)?;
        crate::protocol::install(
            &mut world,
            ProtocolState::new(scene.protocol.clone(), kind, expansion, friction),
        );
        world.insert_resource(Observables::default());
        world.insert_resource(HistoryWriter::new(scene.output.history_every));
        world.insert_resource(TracksWriter::new(scene.output.tracks));
        let mut schedule = stage_graph(scene.schedule.executor);
        for p in default_plugins() {
            p.build(&mut schedule);
        }
        for (i, s) in scene.systems.iter().enumerate() {
            let stage = scene::validate::stage_of(&format!("systems[{i}].stage"), &s.stage)?;
            registry
                .systems
                .add(&s.name, &mut schedule, stage, &s.params, &mut world)?;
        }
        Ok(Self {
            world,
            schedule,
            scene: scene.clone(),
            out_dir: None,
        })
    }

    /// Load, override, validate and build from a file.
    pub fn from_file(path: &Path, sets: &[String], registry: &Registry) -> Result<Self, SimError> {
        let loaded = scene::load(path, sets)?;
        Self::new(&loaded, registry)
    }

    /// Write outputs into `dir` from now on (`scene.ron`, `history.csv`, `tracks.csv`).
    pub fn attach_output(&mut self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|source| SimError::CreateDir {
            path: dir.to_path_buf(),
            source,
        })?;
        crate::core::output::write_atomic(
            &dir.join("scene.ron"),
            scene::to_ron(&self.scene).as_bytes(),
        )
        .map_err(SimError::output)?;
        self.open_outputs(dir, false)
    }

    /// Open history.csv (and tracks.csv) in `dir`, new or (`append`) for a
    /// resumed run, and make `dir` the run directory.
    fn open_outputs(&mut self, dir: &Path, append: bool) -> Result<(), SimError> {
        let history = dir.join("history.csv");
        let mut h = self.world.resource_mut::<HistoryWriter>();
        if append {
            h.open_append(&history).map_err(SimError::output)?;
        } else {
            h.open(&history).map_err(SimError::output)?;
        }
        if self.writes_tracks() {
            let tracks = dir.join("tracks.csv");
            let mut t = self.world.resource_mut::<TracksWriter>();
            if append {
                t.open_append(&tracks).map_err(SimError::output)?;
            } else {
                t.open(&tracks).map_err(SimError::output)?;
            }
            self.open_snapshot_series(dir);
        }
        self.out_dir = Some(dir.to_path_buf());
        Ok(())
    }

    /// One step: the whole stage graph once.
    ///
    /// The schedule runs *on* a thread of the worker pool
    /// ([`Simulation::on_workers`]), so the serial stages and the parallel
    /// chunks share the pool's threads. Run from outside, the calling thread
    /// would be one thread too many: while it does the serial stages, the
    /// pool's idle workers spin on the same cores (2 threads were slower
    /// than 1 on this 2-core machine). Called from a pool thread (as
    /// [`Simulation::run`] does) there is no hand-off at all; from outside,
    /// one per step (a few µs) — loop inside `on_workers` to avoid it.
    pub fn step(&mut self) {
        self.on_workers(|sim| sim.schedule.run(&mut sim.world));
    }

    /// `n` steps with one hand-off to the worker pool (benchmarks, tests):
    /// the same as calling [`Simulation::step`] `n` times.
    pub fn steps(&mut self, n: u64) {
        self.on_workers(|sim| {
            for _ in 0..n {
                sim.step();
            }
        });
    }

    /// Run `f` on a thread of the worker pool (inline when already on one):
    /// the parallel passes of the systems then need no hand-off, and with
    /// one thread they run serially on it.
    ///
    /// With more threads, the other workers are kept awake while `f` runs
    /// ([`keep_awake`]): a rayon worker that finds no work goes to sleep
    /// within tens of µs, and waking it costs about as long as a whole
    /// parallel pass of a 2 700-disk step on this VM (measured: the narrow
    /// phase took 55 µs on 1 thread and 50 µs on 2). Busy workers are what
    /// MPI ranks are between messages.
    pub fn on_workers<R: Send>(&mut self, f: impl FnOnce(&mut Simulation) -> R + Send) -> R {
        // bevy's multi-threaded executor runs the systems on its own
        // threads, which call into the pool: the schedule must not hold a
        // pool thread while it waits for them (with one worker, a deadlock).
        let multi = self.scene.schedule.executor == crate::core::Executor::MultiThreaded;
        let Some(pool) = self
            .world
            .get_resource::<crate::core::Workers>()
            .filter(|_| !multi)
            .map(|w| w.pool())
        else {
            return f(self);
        };
        let others = pool.current_num_threads() - 1;
        pool.install(|| {
            if others == 0 || AWAKE.get() {
                return f(self);
            }
            AWAKE.set(true);
            let done = AtomicBool::new(false);
            let here = rayon::current_thread_index();
            let r = rayon::scope(|s| {
                for _ in 0..others {
                    s.spawn(|_| keep_awake(&done, here));
                }
                let r = f(self);
                done.store(true, Ordering::Release);
                r
            });
            AWAKE.set(false);
            r
        })
    }

    /// Time each stage from now on ([`crate::sim::stage_timer`]); the run's
    /// summary then has `stage_timing` (µs per step of each stage).
    pub fn profile_stages(&mut self) {
        if !self
            .world
            .contains_resource::<crate::sim::stage_timer::StageTimes>()
        {
            crate::sim::stage_timer::add_stage_timers(&mut self.schedule, &mut self.world);
        }
    }

    pub fn clock(&self) -> Clock {
        *self.world.resource::<Clock>()
    }

    pub fn phase(&self) -> Phase {
        self.world.resource::<ProtocolState>().phase
    }

    /// The current phase's name as `history.csv` gives it.
    pub fn phase_name(&self) -> String {
        self.world.resource::<ProtocolState>().phase_name()
    }

    pub fn stop_reason(&self) -> Option<String> {
        self.world.resource::<RunControl>().stop.clone()
    }

    /// Run until the protocol ends, a guard stops it, `max_steps`, or a
    /// SIGINT/SIGTERM (see [`checkpoint::install_signal_handlers`]).
    /// `progress` is called every `every` steps. With a run directory
    /// attached, a checkpoint is written every `output.checkpoint_every`
    /// steps and on a signal; it is removed when the protocol finishes.
    pub fn run(
        &mut self,
        max_steps: Option<u64>,
        progress: impl FnMut(&Simulation) + Send,
    ) -> RunReport {
        self.on_workers(|sim| sim.run_here(max_steps, progress))
    }

    /// [`Simulation::run`] on the calling thread.
    fn run_here(
        &mut self,
        max_steps: Option<u64>,
        mut progress: impl FnMut(&Simulation),
    ) -> RunReport {
        let start = Instant::now();
        let cpu0 = crate::sim::cputime::process_cpu_seconds();
        let every = 500;
        let ck_every = self.scene.output.checkpoint_every;
        let (mut interrupted, mut last_ck) = (None, None);
        let (mut checkpoints, mut ck_seconds) = (0u32, 0.0);
        let mut warned = false;
        // After step `s`: the run stops at its step limit / a checkpoint is due.
        let at_limit = |s: u64| max_steps.is_some_and(|m| s >= m);
        let checkpoint_due = |s: u64| ck_every.is_some_and(|n| s.is_multiple_of(n));
        loop {
            // The last step and a checkpoint's step write the contact
            // records (crate::stages::contact_law::records).
            let next = self.clock().step + 1;
            if (at_limit(next) || checkpoint_due(next))
                && let Some(mut r) = self
                    .world
                    .get_resource_mut::<crate::stages::contact_law::records::ContactRecords>()
            {
                r.forced = true;
            }
            self.step();
            self.write_due_frame();
            let step = self.clock().step;
            if step.is_multiple_of(every) {
                progress(self);
            }
            if self.stop_reason().is_some() {
                break;
            }
            if at_limit(step) {
                self.world.resource_mut::<RunControl>().stop = Some(format!("step limit {step}"));
                break;
            }
            let signal = checkpoint::interrupt_requested();
            let due = checkpoint_due(step);
            if (due || signal.is_some()) && self.out_dir.is_some() {
                let t = Instant::now();
                match self.write_checkpoint() {
                    Ok(p) => {
                        checkpoints += 1;
                        ck_seconds += t.elapsed().as_secs_f64();
                        last_ck = Some(p);
                    }
                    Err(e) => {
                        if !warned || signal.is_some() {
                            eprintln!("warning: step {step}: checkpoint not written: {e}");
                        }
                        warned = true;
                        if signal.is_some() {
                            last_ck = None;
                        }
                    }
                }
            }
            if let Some(sig) = signal {
                interrupted = Some(sig);
                self.world.resource_mut::<RunControl>().stop = Some(format!(
                    "interrupted by {} after step {step}",
                    checkpoint::signal_name(sig)
                ));
                break;
            }
        }
        if self.phase() == Phase::Done
            && let Some(dir) = &self.out_dir
        {
            let _ = std::fs::remove_file(dir.join(checkpoint::FILE_NAME));
            last_ck = None;
        }
        progress(self);
        if let Err(e) = self.write_protocol_outputs() {
            eprintln!("warning: {e}");
        }
        let rc = self.world.resource::<RunControl>().clone();
        let wall_seconds = start.elapsed().as_secs_f64();
        let summary = self.run_summary(wall_seconds, cpu0);
        RunReport {
            stop: rc.stop.unwrap_or_default(),
            failed: rc.failed,
            interrupted,
            checkpoint: last_ck,
            checkpoints,
            checkpoint_seconds: ck_seconds,
            steps: self.clock().step,
            wall_seconds,
            summary,
        }
    }

    /// [`Simulation::summary`] with the run's CPU seconds since `cpu0` and
    /// the stage timing if stages are timed.
    fn run_summary(&mut self, wall_seconds: f64, cpu0: Option<f64>) -> serde_json::Value {
        let mut summary = self.summary(wall_seconds);
        if let (Some(a), Some(b)) = (cpu0, crate::sim::cputime::process_cpu_seconds()) {
            // CPU seconds of the stepping loop, all threads: the figure to
            // compare when other jobs share the machine.
            summary["cpu_seconds"] = json!(b - a);
        }
        if let Some(t) = self
            .world
            .get_resource::<crate::sim::stage_timer::StageTimes>()
        {
            summary["stage_timing"] = t.to_json();
        }
        summary
    }

    /// Headline observables and run facts.
    pub fn summary(&mut self, wall_seconds: f64) -> serde_json::Value {
        let n = self.world.query::<&Particle>().iter(&self.world).len();
        let clock = self.clock();
        let st = self.world.resource::<ProtocolState>().clone();
        let h = self.world.resource::<HistoryWriter>();
        let obs = self.world.resource::<Observables>().clone();
        let biaxial = st.kind_name() == Some("biaxial");
        let (col_es, col_r) = (h.column("deviatoric_strain"), h.column("stress_ratio"));
        let shear: Vec<(f64, f64)> = match (col_es, col_r) {
            (Some(a), Some(b)) => h
                .rows
                .iter()
                .filter(|r| r.phase == "shear" || (r.phase == "done" && biaxial))
                .map(|r| (r.values[a], r.values[b]))
                .collect(),
            _ => Vec::new(),
        };
        let peak = shear.iter().map(|x| x.1).fold(f64::NAN, f64::max);
        let cs: Vec<f64> = shear
            .iter()
            .filter(|x| x.0 >= 0.15 && x.0 <= 0.20 + 1e-9)
            .map(|x| x.1)
            .collect();
        let critical = if cs.is_empty() {
            f64::NAN
        } else {
            cs.iter().sum::<f64>() / cs.len() as f64
        };
        let tracks = self.world.resource::<TracksWriter>();
        let (mut small, mut big) = ((0.0, 0usize), (0.0, 0usize));
        if let Some(last) = tracks.rows.last().map(|r| r.frame) {
            for r in tracks.rows.iter().filter(|r| r.frame == last) {
                if r.size_class == 0 {
                    small.0 += r.rotation.abs();
                    small.1 += 1;
                } else {
                    big.0 += r.rotation.abs();
                    big.1 += 1;
                }
            }
        }
        let ratio_sb = if small.1 > 0 && big.1 > 0 && big.0 > 0.0 {
            (small.0 / small.1 as f64) / (big.0 / big.1 as f64)
        } else {
            f64::NAN
        };
        let num = |x: f64| {
            if x.is_finite() {
                json!(x)
            } else {
                serde_json::Value::Null
            }
        };
        let mut out = json!({
            "scene": self.scene.name,
            "critical_stress_ratio": num(critical),
            "critical_stress_ratio_definition": "mean of sigma1/sigma3 over history rows with 0.15 <= deviatoric_strain <= 0.20",
            "peak_stress_ratio": num(peak),
            "rm_total_deg": num(obs.rm_deg),
            "rotation_ratio_small_big": num(ratio_sb),
            "final_deviatoric_strain": num(obs.deviatoric_strain()),
            "final_volumetric_strain": num(obs.volumetric_strain()),
            "final_porosity": num(obs.porosity),
            "final_coordination": num(obs.coordination),
            "axial_strain_rate": num(st.biaxial.axial_rate),
            "particles": n,
            "steps": clock.step,
            "dt": clock.dt,
            "simulated_seconds": clock.time,
            "wall_seconds": wall_seconds,
            "verlet_rebuilds": self.world.get_resource::<crate::stages::detect::BroadPhase>().map(|b| b.rebuilds),
            "phase_log": st.log.iter().map(|(s, m)| json!({"step": s, "event": m})).collect::<Vec<_>>(),
        });
        if let (Some(k), Some(map)) = (&st.kind, out.as_object_mut()) {
            map.extend(k.0.summary(&self.world));
        }
        out
    }
}

/// Write `summary.json` into `dir` (atomically).
pub fn write_summary(dir: &Path, summary: &serde_json::Value) -> Result<PathBuf, SimError> {
    let p = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(SimError::output)?;
    crate::core::output::write_atomic(&p, text.as_bytes()).map_err(SimError::output)?;
    Ok(p)
}

thread_local! {
    /// Set while this pool thread runs a [`Simulation::on_workers`] region
    /// that keeps the other workers awake (nested regions add none).
    static AWAKE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Poll the pool for work until `done`: the worker runs the parallel
/// chunks as soon as they are split off, instead of sleeping between the
/// passes of a step. Returns at once on the thread that started the region
/// (`owner`), which may pick this job up itself while it waits: spinning
/// there would never let it finish the region.
fn keep_awake(done: &AtomicBool, owner: Option<usize>) {
    if rayon::current_thread_index() == owner {
        return;
    }
    while !done.load(Ordering::Acquire) {
        if rayon::yield_now() != Some(rayon::Yield::Executed) {
            std::hint::spin_loop();
        }
    }
}
