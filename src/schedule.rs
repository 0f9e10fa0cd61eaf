//! The stage graph (CONTRACT): one [`SimSet`] enum, chained, run once per
//! time step:
//!
//! 1. `Control`    — protocol phases, servo targets, user controls;
//! 2. `Detect`     — broad and narrow phase, contact entities;
//! 3. `ContactLaw` — contact forces from the interaction laws;
//! 4. `Walls`      — wall drives (fixed, velocity, stress servo) and motion;
//! 5. `Damping`    — Cundall local damping;
//! 6. `Integrate`  — leap-frog update, clock;
//! 7. `Measure`    — observables, guards, outputs.
//!
//! Each stage is a [`StagePlugin`]; a user's system is added into a stage
//! by name ([`SimSet::from_name`]).
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{MultiThreadedExecutor, SingleThreadedExecutor};
use serde::{Deserialize, Serialize};

/// The stages of one time step, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SimSet {
    Control,
    Detect,
    ContactLaw,
    Walls,
    Damping,
    Integrate,
    Measure,
}

impl SimSet {
    pub const ALL: [SimSet; 7] = [
        SimSet::Control,
        SimSet::Detect,
        SimSet::ContactLaw,
        SimSet::Walls,
        SimSet::Damping,
        SimSet::Integrate,
        SimSet::Measure,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SimSet::Control => "Control",
            SimSet::Detect => "Detect",
            SimSet::ContactLaw => "ContactLaw",
            SimSet::Walls => "Walls",
            SimSet::Damping => "Damping",
            SimSet::Integrate => "Integrate",
            SimSet::Measure => "Measure",
        }
    }

    /// Look a stage up by name; the error lists the known ones.
    pub fn from_name(name: &str) -> Result<SimSet, String> {
        SimSet::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                let known: Vec<_> = SimSet::ALL.iter().map(|s| s.name()).collect();
                format!("unknown stage `{name}`; known stages: {}", known.join(", "))
            })
    }
}

/// A stage's systems, added to the schedule.
pub trait StagePlugin {
    fn build(&self, schedule: &mut Schedule);
}

/// Which executor runs the schedule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Executor {
    /// One system after the other (about 0.3 µs per schedule run here).
    #[default]
    SingleThreaded,
    /// bevy's multi-threaded executor (about 25–50 µs per run on 2 cores).
    MultiThreaded,
}

/// Granule of the per-particle passes' task ranges, and the block of their
/// sums (damping energy: summed per block, the blocks in order), so that
/// sums do not depend on the thread count.
pub const PARTICLE_BLOCK: usize = 64;

/// Fewest particles per task of a per-particle pass: a task is a few ns
/// per particle, and a fork-join costs µs.
pub const MIN_PARTICLES_PER_TASK: usize = 512;

/// A rayon pool for the data-parallel parts of heavy systems. Results are
/// collected in input order, so the numbers do not depend on the thread
/// count.
#[derive(Resource)]
pub struct Workers {
    pool: std::sync::Arc<rayon::ThreadPool>,
}

impl Workers {
    pub fn new(threads: usize) -> Self {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .thread_name(|i| format!("grainbox-worker-{i}"))
            .build()
            .expect("thread pool");
        Self {
            pool: std::sync::Arc::new(pool),
        }
    }
    /// The pool itself, so that a whole schedule run can be made on one of
    /// its threads ([`crate::sim::Simulation::step`]).
    pub fn pool(&self) -> std::sync::Arc<rayon::ThreadPool> {
        self.pool.clone()
    }
    pub fn threads(&self) -> usize {
        self.pool.current_num_threads()
    }
    /// Items per task of a contact pass over `n` items: one contiguous
    /// range per thread (at least [`crate::detect::CHUNK`]), so that each
    /// thread works on the same rows in every pass of a step and of the
    /// next — the rows' data stay in its core's cache. (512-row tasks
    /// handed out by work stealing moved the data between the cores in
    /// every pass: 2 threads were barely faster than 1 on 2 676 disks.)
    pub fn rows_per_task(&self, n: usize) -> usize {
        n.div_ceil(self.threads()).max(crate::detect::CHUNK)
    }
    /// Particles per task of a per-particle pass over `n` particles
    /// (packing, contact loads, damping, leap-frog, the skin check, the
    /// force sum): one range per thread, in whole [`PARTICLE_BLOCK`]s, so
    /// each thread updates the same particles in every pass and step. When
    /// the particles are in cell order ([`crate::scene::cell_order`]) a
    /// range is a slab of the sample, and the thread's contact rows (in
    /// pair order) are mostly that slab's contacts: each core keeps its
    /// slab's data across the stages, as an MPI rank keeps its subdomain.
    /// Samples of fewer than [`MIN_PARTICLES_PER_TASK`] per thread run as
    /// one task.
    pub fn particles_per_task(&self, n: usize) -> usize {
        let t = self.threads().min(n / MIN_PARTICLES_PER_TASK).max(1);
        n.div_ceil(t).div_ceil(PARTICLE_BLOCK).max(1) * PARTICLE_BLOCK
    }
    pub fn install<R: Send>(&self, f: impl FnOnce() -> R + Send) -> R {
        self.pool.install(f)
    }
}

/// The empty stage graph: the seven sets chained, with the chosen executor.
pub fn stage_graph(executor: Executor) -> Schedule {
    let mut schedule = Schedule::default();
    schedule.configure_sets(
        (
            SimSet::Control,
            SimSet::Detect,
            SimSet::ContactLaw,
            SimSet::Walls,
            SimSet::Damping,
            SimSet::Integrate,
            SimSet::Measure,
        )
            .chain(),
    );
    match executor {
        Executor::SingleThreaded => {
            schedule.set_executor(SingleThreadedExecutor::new());
        }
        Executor::MultiThreaded => {
            bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
            schedule.set_executor(MultiThreadedExecutor::new());
        }
    }
    schedule
}

/// The built-in stages.
pub fn default_plugins() -> Vec<Box<dyn StagePlugin>> {
    vec![
        Box::new(crate::control::ControlPlugin),
        Box::new(crate::detect::DetectPlugin),
        Box::new(crate::forces::ContactLawPlugin),
        Box::new(crate::walls::WallsPlugin),
        Box::new(crate::damping::DampingPlugin),
        Box::new(crate::integrate::IntegratePlugin),
        Box::new(crate::measure::MeasurePlugin),
    ]
}
