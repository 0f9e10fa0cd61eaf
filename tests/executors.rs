//! Both schedule executors, on 1 and 2 worker threads, give the same state.
//!
//! bevy's multi-threaded executor runs the systems on its own threads, which
//! call into the worker pool; the single-threaded one runs the schedule on a
//! pool thread (`Simulation::on_workers`). Holding the pool's only thread
//! while bevy's executor waits for systems that call into it deadlocked
//! `cargo bench --bench step` (variant `executor_multi`); this test did not
//! reproduce that hang with the fix removed, but each run has a deadline so
//! that a hang fails instead of stalling the suite.
use std::path::Path;
use std::sync::mpsc;
use std::time::Duration;

use grainbox::registry::Registry;
use grainbox::scene;
use grainbox::sim::Simulation;

/// Full-state hash after `steps` steps of the 2676-disk bench packing, or
/// `None` when the run does not finish within two minutes.
fn hash_after(steps: u64, executor: &str, threads: usize) -> Option<u64> {
    let sets = vec![
        format!("schedule.executor=\"{executor}\""),
        format!("schedule.threads={threads}"),
    ];
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let path =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/bench_packing_2676_hertz.ron");
        let loaded = scene::load(&path, &sets).unwrap();
        let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
        sim.steps(steps);
        sim.run(Some(steps + 10), |_| {});
        let _ = tx.send(sim.state_hash().unwrap());
    });
    rx.recv_timeout(Duration::from_secs(120)).ok()
}

#[test]
fn executors_and_thread_counts_agree() {
    let reference = hash_after(100, "SingleThreaded", 1).expect("single-threaded, 1 thread");
    for (executor, threads) in [
        ("SingleThreaded", 2),
        ("MultiThreaded", 1),
        ("MultiThreaded", 2),
    ] {
        let h = hash_after(100, executor, threads).unwrap_or_else(|| {
            panic!("{executor} on {threads} threads did not finish (deadlock?)")
        });
        assert_eq!(h, reference, "{executor} on {threads} threads");
    }
}
