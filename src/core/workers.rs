//! Parallel chunking: the rayon pool of the data-parallel passes and the
//! ranges each thread works on, chosen so that results do not depend on the
//! thread count.
use bevy_ecs::prelude::*;

/// Fewest items per parallel task of the narrow phase and the contact laws.
pub const CHUNK: usize = 512;

/// Granule of the per-particle passes' task ranges, and the block of their
/// sums (damping energy: summed per block, the blocks in order), so that
/// sums do not depend on the thread count.
pub const PARTICLE_BLOCK: usize = 64;

/// Fewest particles per task of a per-particle pass: a task is a few ns
/// per particle, and a fork-join costs µs.
pub const MIN_PARTICLES_PER_TASK: usize = 512;

/// Worker threads for a sample of `particles` particles when the scene
/// does not say: every core, but no more than the per-particle passes can
/// split the sample into ([`MIN_PARTICLES_PER_TASK`] each), since a worker
/// without a task of its own only polls the pool.
pub fn default_threads(particles: usize) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    cores.min(particles / MIN_PARTICLES_PER_TASK).max(1)
}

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
    /// range per thread (at least [`CHUNK`]), so that each
    /// thread works on the same rows in every pass of a step and of the
    /// next — the rows' data stay in its core's cache. (512-row tasks
    /// handed out by work stealing moved the data between the cores in
    /// every pass: 2 threads were barely faster than 1 on 2 676 disks.)
    pub fn rows_per_task(&self, n: usize) -> usize {
        n.div_ceil(self.threads()).max(CHUNK)
    }
    /// Particles per task of a per-particle pass over `n` particles
    /// (packing, contact loads, damping, leap-frog, the skin check, the
    /// force sum): one range per thread, in whole [`PARTICLE_BLOCK`]s, so
    /// each thread updates the same particles in every pass and step. When
    /// the particles are in cell order ([`crate::setup::cell_order`]) a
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
