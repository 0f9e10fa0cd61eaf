//! A user-defined system added to the stage graph by name.
//!
//! The system `drag` applies a viscous drag field F = −c·m·v to every
//! particle (c in 1/s). It is registered with
//! `registry.systems.register("drag", add_drag)`; the scene
//! `examples/scenes/drag_gas.ron` asks for it with
//!
//! ```ron
//! systems: [(name: "drag", stage: "Control", params: {"c": 5.0})],
//! ```
//!
//! The scene is a frictionless, undamped gas of disks, so without drag the
//! kinetic energy is conserved; with drag it decays as exp(−2·c·t). The
//! example runs the scene twice (with the drag, and with `systems=[]` as a
//! `--set`-style override) and prints the kinetic energy side by side.
//!
//! Run with `cargo run --release --example custom_system`.
use std::path::Path;

use bevy_ecs::prelude::*;
use grainbox::core::SimSet;
use grainbox::law::LawParams;
use grainbox::model::{Load, MassProps, Velocity};
use grainbox::registry::Registry;
use grainbox::sim::Simulation;

/// The drag coefficient c (1/s), read from the scene's `params`.
#[derive(Resource, Clone, Copy, Debug)]
struct Drag {
    c: f64,
}

/// Reads [`Drag`], `Velocity`, `MassProps`; adds −c·m·v to `Load::force`
/// and −c·I·ω to `Load::torque`.
///
/// Any system that runs before `Damping` may add to `Load` (it is cleared
/// by `Integrate` after the update). `Velocity` is the leap-frog mid-step
/// velocity, so per step v ← v·(1 − c·dt), i.e. exp(−c·t) for c·dt ≪ 1.
fn apply_drag(drag: Res<Drag>, mut q: Query<(&Velocity, &MassProps, &mut Load)>) {
    for (v, m, mut load) in &mut q {
        load.force -= v.lin * (drag.c * m.mass);
        load.torque -= v.ang * drag.c * m.inertia;
    }
}

/// The factory the registry calls when a scene names `drag`: check the
/// parameters and the stage, store the parameter as a resource, and add
/// the system to the requested stage (see `add_gravity` in
/// `src/registry.rs`).
fn add_drag(
    schedule: &mut Schedule,
    stage: SimSet,
    p: &LawParams,
    world: &mut World,
) -> Result<(), String> {
    for k in p.keys() {
        if k != "c" {
            return Err(format!(
                "system `drag` has no parameter `{k}`; known parameters: c"
            ));
        }
    }
    let c = p
        .get("c")
        .copied()
        .ok_or("system `drag` needs parameter `c` (1/s)")?;
    if !(c.is_finite() && c >= 0.0) {
        return Err(format!("system `drag`: `c` must be ≥ 0, got {c}"));
    }
    if matches!(stage, SimSet::Integrate | SimSet::Measure) {
        return Err(format!(
            "system `drag` adds to Load and must run before Damping, not in {}",
            stage.name()
        ));
    }
    world.insert_resource(Drag { c });
    schedule.add_systems(apply_drag.in_set(stage));
    Ok(())
}

/// Kinetic energy (J) from the components (translation + rotation).
fn kinetic_energy(sim: &mut Simulation) -> f64 {
    let mut q = sim.world.query::<(&Velocity, &MassProps)>();
    q.iter(&sim.world)
        .map(|(v, m)| 0.5 * m.mass * v.lin.length_squared() + 0.5 * m.inertia * v.ang * v.ang)
        .sum()
}

/// Run the scene and sample (time, kinetic energy) every `every` steps.
fn run(
    path: &Path,
    sets: &[String],
    registry: &Registry,
    every: u64,
) -> Result<Vec<(f64, f64)>, String> {
    let mut sim = Simulation::from_file(path, sets, registry)?;
    let mut samples = vec![(0.0, kinetic_energy(&mut sim))];
    while sim.stop_reason().is_none() {
        sim.step();
        if sim.clock().step % every == 0 {
            let t = sim.clock().time;
            samples.push((t, kinetic_energy(&mut sim)));
        }
    }
    Ok(samples)
}

fn main() -> Result<(), String> {
    let mut registry = Registry::default();
    registry.systems.register("drag", add_drag);

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/drag_gas.ron");
    let probe = Simulation::from_file(&path, &[], &registry)?;
    let dt = probe.clock().dt;
    let c = probe.world.resource::<Drag>().c;
    drop(probe);
    // About ten samples over the run.
    let every = ((0.05 / dt).round() as u64).max(1);

    let with_drag = run(&path, &[], &registry, every)?;
    let without = run(&path, &["systems=[]".to_string()], &registry, every)?;

    println!(
        "scene {}: dt = {dt:.3e} s, drag c = {c} 1/s",
        path.display()
    );
    println!(
        "{:>8} {:>14} {:>14} {:>12} {:>12}",
        "t (s)", "KE drag (J)", "KE none (J)", "ratio", "exp(-2ct)"
    );
    let e0 = with_drag[0].1;
    for ((t, ke_d), (_, ke_n)) in with_drag.iter().zip(&without) {
        println!(
            "{t:8.3} {ke_d:14.6e} {ke_n:14.6e} {:12.4e} {:12.4e}",
            ke_d / e0,
            (-2.0 * c * t).exp()
        );
    }
    let (t_end, ke_end) = *with_drag.last().unwrap();
    let ke_free = without.last().unwrap().1;
    println!(
        "after {t_end:.3} s: KE with drag / initial = {:.3e} (exp(-2ct) = {:.3e}); without drag / initial = {:.6}",
        ke_end / e0,
        (-2.0 * c * t_end).exp(),
        ke_free / without[0].1
    );
    Ok(())
}
