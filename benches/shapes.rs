//! One time step of the study's full samples at the start of shear: 2708 disks vs the hexagon
//! sample (same box, σ3 = 39.2 kPa, Hertz–Mindlin, Table 1), to give the hexagon/disk cost
//! ratio (the aim: ≤ 3×).
//!
//! The scenes `benches/data/shear_start_{disks,hexagons}_hertz.ron` were written by
//! `benches/snapshot_scene.py` from frame 0 of the full biaxial runs' tracks.csv (positions,
//! orientations, shapes) and the walls' positions at the start of shear; the top wall moves down
//! at 5 mm/s, the other walls are fixed. Both samples are jammed (coordination ≈ 4), so the
//! contact counts are those the shear phase pays for.
//!
//! `cargo bench --bench shapes`; it prints per-particle and per-contact costs and the ratio.
//!
//! `SHAPES_STEPS=n cargo bench --bench shapes` skips criterion and times `n` steps of each scene
//! by process CPU time, in `SHAPES_ROUNDS` (5) alternated rounds, and prints the median ratio
//! (robust on a loaded machine; also a fixed workload for `perf stat` or callgrind instruction
//! counts); `SHAPES_ONLY=hexagons` keeps one scene; `SHAPES_SET=path=value,...` overrides
//! scene fields of both scenes in this mode (e.g. `schedule.separation_certificates=false`;
//! comma-separated, so a value cannot contain a comma).
//!
//! Criterion also times `shear_start_hexagons_hertz/no_certificates`: the hexagon sample with
//! every candidate pair's narrow phase run each step (`schedule.separation_certificates=false`),
//! and `shear_start_hexagons_hertz/scalar_narrow_phase`: every pair by the scalar narrow phase,
//! none in vector lanes (`schedule.contact_lanes=false`; `SHAPES_SET=schedule.contact_lanes=false`
//! does the same in the `SHAPES_STEPS` mode).

//! `SHAPES_SAMPLE=full` (the reference figure) takes both samples from the full biaxial
//! runs instead (`scenes/biaxial_{disks,hexagons}_hertz.ron`, 1000 steps into the shear phase,
//! with their velocities, contact histories and servo state): the first use runs both tests
//! that far (≈ 70 s of CPU) and keeps checkpoints in `target/bench-data/`, keyed by the scene
//! hash (delete the folder to remake them after a change of the physics). The snapshot scenes
//! start without velocities and rattle; the full hexagon sample
//! lies face on face (twice the snapshot's faces across faces), and costs ≈ 20 % more
//! instructions per step.

use std::hint::black_box;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use grainbox::protocol::Phase;
use grainbox::registry::Registry;
use grainbox::scene;
use grainbox::sim::Simulation;

/// The binary's allocator (huge pages for large blocks), so the benches time what `grainbox` runs.
#[cfg(feature = "huge-pages")]
#[global_allocator]
static ALLOC: grainbox::core::huge_pages::HugePageAlloc = grainbox::core::huge_pages::HugePageAlloc;

const WARMUP_STEPS: u64 = 200;

/// Steps into the shear phase of the full runs' checkpoints.
const FULL_SHEAR_STEPS: u64 = 1000;

/// The two samples (disks, hexagons) of `SHAPES_SAMPLE`: `snapshot` (the default) or `full`.
fn samples() -> [&'static str; 2] {
    match std::env::var("SHAPES_SAMPLE").as_deref() {
        Ok("full") => ["full_shear_disks_hertz", "full_shear_hexagons_hertz"],
        _ => ["shear_start_disks_hertz", "shear_start_hexagons_hertz"],
    }
}

/// A sample ready to step: a snapshot scene after `WARMUP_STEPS`, or (`full_shear_*`) the
/// full run's state 1000 steps into shear.
fn prepared(name: &str, sets: &[String]) -> Option<Simulation> {
    if let Some(shape) = name.strip_prefix("full_shear_") {
        return Some(full_shear(shape, sets));
    }
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("benches/data/{name}.ron"));
    if !path.exists() {
        eprintln!("note: {} is missing; skipped", path.display());
        return None;
    }
    let loaded = scene::load(&path, sets).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap_or_else(|e| panic!("{e}"));
    for _ in 0..WARMUP_STEPS {
        sim.step();
    }
    Some(sim)
}

/// `scenes/biaxial_{shape}.ron` (with `sets`) `FULL_SHEAR_STEPS` into its shear phase, from
/// the checkpoint in `target/bench-data/` (made on first use by running the test that far).
fn full_shear(shape: &str, sets: &[String]) -> Simulation {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let path = root.join(format!("scenes/biaxial_{shape}.ron"));
    let loaded = scene::load(&path, sets).unwrap_or_else(|e| panic!("{shape}: {e}"));
    let registry = Registry::default();
    let hash = grainbox::sim::checkpoint::scene_hash(&loaded.scene);
    let dir = root.join("target/bench-data");
    let file = dir.join(format!("full_shear_{shape}_{hash:016x}.ckpt"));
    if let Ok(bytes) = std::fs::read(&file)
        && let Ok(sim) = Simulation::from_checkpoint(&loaded, &registry, &bytes)
    {
        return sim;
    }
    eprintln!(
        "  making {} (the full {shape} test to {FULL_SHEAR_STEPS} steps into shear)",
        file.display()
    );
    let mut sim = Simulation::new(&loaded, &registry).unwrap_or_else(|e| panic!("{e}"));
    while sim.phase() != Phase::Shear {
        sim.step();
        assert!(sim.stop_reason().is_none(), "{shape}: stopped before shear");
    }
    sim.steps(FULL_SHEAR_STEPS);
    let bytes = sim.checkpoint_bytes().unwrap_or_else(|e| panic!("{e}"));
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let tmp = file.with_extension("tmp");
    std::fs::write(&tmp, &bytes).unwrap_or_else(|e| panic!("{}: {e}", tmp.display()));
    std::fs::rename(&tmp, &file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    sim
}

fn contacts(sim: &mut Simulation) -> usize {
    sim.world
        .query::<&grainbox::model::ContactPair>()
        .iter(&sim.world)
        .len()
}

/// `SHAPES_STEPS` mode: `SHAPES_ROUNDS` (5) rounds, each `n` steps of every scene (those
/// whose name contains `SHAPES_ONLY`) one after the other, so the host's drift hits both
/// alike; CPU time per step per round, the per-round ratios and their median.
fn cpu_time_steps(n: u64) {
    let only = std::env::var("SHAPES_ONLY").unwrap_or_default();
    let rounds: usize = std::env::var("SHAPES_ROUNDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let sets: Vec<String> = std::env::var("SHAPES_SET")
        .unwrap_or_default()
        .split(',')
        .filter(|s| !s.is_empty())
        .map(str::to_string)
        .collect();
    let mut sims: Vec<(&str, Simulation)> = samples()
        .into_iter()
        .filter(|name| name.contains(&only))
        .filter_map(|name| prepared(name, &sets).map(|sim| (name, sim)))
        .collect();
    let mut per_step = vec![Vec::new(); sims.len()];
    for _ in 0..rounds {
        for ((_, sim), times) in sims.iter_mut().zip(&mut per_step) {
            let t0 = grainbox::sim::cputime::process_cpu_seconds().unwrap_or(0.0);
            sim.steps(n);
            let t1 = grainbox::sim::cputime::process_cpu_seconds().unwrap_or(0.0);
            times.push((t1 - t0) / n as f64);
        }
    }
    let median = |v: &[f64]| {
        let mut v = v.to_vec();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for ((name, _), times) in sims.iter().zip(&per_step) {
        let us: Vec<String> = times.iter().map(|s| format!("{:.0}", s * 1e6)).collect();
        eprintln!(
            "  {name}: median {:.0} µs/step (CPU time, {rounds} rounds of {n} steps: {})",
            median(times) * 1e6,
            us.join(" ")
        );
    }
    if let [d, h] = &per_step[..] {
        let ratios: Vec<f64> = h.iter().zip(d).map(|(h, d)| h / d).collect();
        let r: Vec<String> = ratios.iter().map(|r| format!("{r:.2}")).collect();
        eprintln!(
            "  hexagon/disk step cost ratio (CPU time): median {:.2} (per round {})",
            median(&ratios),
            r.join(" ")
        );
    }
}

fn bench_shapes(c: &mut Criterion) {
    if let Some(n) = std::env::var("SHAPES_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
    {
        cpu_time_steps(n);
        return;
    }
    let mut group = c.benchmark_group("shape");
    group
        .sample_size(15)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5));
    let mut per_step = Vec::new();
    let [_, hexagons] = samples();
    for name in samples() {
        let Some(mut sim) = prepared(name, &[]) else {
            continue;
        };
        let n = sim.world.resource::<grainbox::model::Bodies>().len() as u64;
        let nc = contacts(&mut sim);
        group.throughput(Throughput::Elements(n));
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let t = Instant::now();
                black_box(&mut sim).steps(iters);
                t.elapsed()
            })
        });
        // A plain timing of 500 steps for the ratio line below.
        let t = Instant::now();
        sim.steps(500);
        let s = t.elapsed().as_secs_f64() / 500.0;
        eprintln!(
            "  {name}: {n} particles, {nc} contacts, {:.0} µs/step, {:.0} ns/particle, {:.0} ns/contact",
            s * 1e6,
            s * 1e9 / n as f64,
            s * 1e9 / nc.max(1) as f64
        );
        per_step.push(s);
    }
    if let [d, h] = per_step[..] {
        eprintln!("  hexagon/disk step cost ratio: {:.2}", h / d);
    }
    for (set, variant) in [
        ("schedule.separation_certificates=false", "no_certificates"),
        ("schedule.contact_lanes=false", "scalar_narrow_phase"),
    ] {
        if let Some(mut sim) = prepared(hexagons, &[set.to_string()]) {
            group.bench_function(format!("{hexagons}/{variant}"), |b| {
                b.iter_custom(|iters| {
                    let t = Instant::now();
                    black_box(&mut sim).steps(iters);
                    t.elapsed()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_shapes);
criterion_main!(benches);
