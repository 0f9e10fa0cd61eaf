//! One time step of the dense 2676-disk peer packing (`scenes/bench_packing_2676_*.ron`,
//! the workload of `../shared/peers`), and the whole-schedule variants:
//!
//! * `hertz/baseline`             Hertz–Mindlin, single-threaded executor, 1 worker, skin 0.1
//! * `hertz/executor_multi`       `schedule.executor="MultiThreaded"`
//! * `hertz/threads_2`            `schedule.threads=2` (rayon workers: narrow phase and contact laws)
//! * `hertz/skin_1e-6`            `schedule.skin=1e-6`: the Verlet list is rebuilt nearly every step
//! * `hertz/unfused`              `schedule.fuse_contact_passes=false`: the laws in their own pass
//! * `hertz/unfused_threads_2`    the same with `schedule.threads=2`
//! * `rolling/baseline`           linear + rolling resistance
//! * `rolling/threads_2`          the same with `schedule.threads=2`
//!
//! Each iteration is one `Simulation::step` (the full stage graph). Throughput is reported as
//! elements/s with one element = one particle-step (N = 2676), the peers' particle-steps/s.
//! Every variant first runs `WARMUP_STEPS` steps so that contacts exist and the Verlet list is
//! built. The machine is shared: read the medians, and compare variants run back to back.
//!
//! `cargo bench --bench step` takes about a minute. Missing packing file: prints a note, skips.
use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grainbox::registry::Registry;
use grainbox::scene;
use grainbox::sim::Simulation;

/// The binary's allocator (huge pages for large blocks), so the benches time what `grainbox` runs.
#[cfg(feature = "huge-pages")]
#[global_allocator]
static ALLOC: grainbox::core::huge_pages::HugePageAlloc = grainbox::core::huge_pages::HugePageAlloc;

const WARMUP_STEPS: u64 = 300;
const PACKING: &str = "../shared/peers/packing_2676.csv";

fn scene_path(law: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scenes/bench_packing_2676_{law}.ron"))
}

/// Build the scene with `--set`-style overrides, then step past the start-up transient.
/// The protocol is made effectively endless so that no variant hits its stop.
fn prepared(law: &str, sets: &[&str]) -> Simulation {
    let mut all: Vec<String> = vec!["protocol.steps=1000000000".into()];
    all.extend(sets.iter().map(|s| s.to_string()));
    let loaded = scene::load(&scene_path(law), &all).unwrap_or_else(|e| panic!("{law}: {e}"));
    // `scene::load` already applies the overrides; check that they took
    // (and show that `overrides::apply` is the same path as `--set`).
    let mut check = loaded.scene.clone();
    for s in &all {
        check = scene::overrides::apply(&check, s).expect("override");
    }
    assert_eq!(check, loaded.scene);
    let mut sim =
        Simulation::new(&loaded, &Registry::default()).unwrap_or_else(|e| panic!("{law}: {e}"));
    for _ in 0..WARMUP_STEPS {
        sim.step();
    }
    sim
}

fn n_particles(sim: &Simulation) -> u64 {
    sim.world.resource::<grainbox::model::Bodies>().len() as u64
}

fn bench_step(c: &mut Criterion) {
    let packing = Path::new(env!("CARGO_MANIFEST_DIR")).join(PACKING);
    if !packing.exists() {
        eprintln!(
            "note: {} is missing; skipping the step benchmarks",
            packing.display()
        );
        return;
    }
    let variants: &[(&str, &str, &[&str])] = &[
        ("hertz", "baseline", &[]),
        (
            "hertz",
            "executor_multi",
            &["schedule.executor=\"MultiThreaded\""],
        ),
        ("hertz", "threads_2", &["schedule.threads=2"]),
        ("hertz", "skin_1e-6", &["schedule.skin=1e-6"]),
        ("hertz", "unfused", &["schedule.fuse_contact_passes=false"]),
        (
            "hertz",
            "unfused_threads_2",
            &["schedule.fuse_contact_passes=false", "schedule.threads=2"],
        ),
        ("rolling", "baseline", &[]),
        ("rolling", "threads_2", &["schedule.threads=2"]),
    ];
    for law in ["hertz", "rolling"] {
        let mut group = c.benchmark_group(law);
        group
            .sample_size(15)
            .warm_up_time(Duration::from_secs(1))
            .measurement_time(Duration::from_secs(4));
        for &(_, name, sets) in variants.iter().filter(|v| v.0 == law) {
            let mut sim = prepared(law, sets);
            let n = n_particles(&sim);
            group.throughput(Throughput::Elements(n));
            let rebuilds0 = sim
                .world
                .resource::<grainbox::stages::detect::BroadPhase>()
                .rebuilds;
            let step0 = sim.clock().step;
            // All the timed steps in one hand-off to the worker pool, as a run does.
            group.bench_function(name, |b| {
                b.iter_custom(|iters| {
                    let t = Instant::now();
                    black_box(&mut sim).steps(iters);
                    t.elapsed()
                })
            });
            let bp = sim.world.resource::<grainbox::stages::detect::BroadPhase>();
            let steps = sim.clock().step - step0;
            eprintln!(
                "  {law}/{name}: {n} particles, {} candidates, {} Verlet rebuilds in {steps} timed steps",
                bp.candidates.len(),
                bp.rebuilds - rebuilds0
            );
        }
        group.finish();
    }
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
