//! A user-defined contact law, registered by name and used by a scene.
//!
//! `my_law` is a linear spring–dashpot with Coulomb friction and a constant
//! cohesive (tensile) pull `cohesion` (N) that acts while the bodies
//! overlap:
//!
//! ```text
//! Fn = kn·δ − cn·vn − Fc          cn = 2β√(m*·kn)
//! Fs ← Fs − ks·vt·dt,  |Fs| ≤ μ·kn·δ,  ks = kn/kratio
//! ```
//!
//! Two disks pressed together come to rest at the overlap where the spring
//! balances the pull, δ = Fc/kn; without cohesion (`--set`-style override
//! `interactions.0.params.cohesion=0`) they push each other apart. The
//! scene is `examples/scenes/cohesive_pair.ron` (`law: "my_law"`).
//!
//! Run with `cargo run --release --example custom_law`.
use std::path::Path;

use grainbox::model::{ContactForce, ContactGeometry, Pose};
use grainbox::registry::Registry;
use grainbox::sim::Simulation;

// The law itself (a struct with its parameters and the `ContactLaw`
// impl) is in `examples/common/cohesive_law.rs`, shared with `custom_cli.rs`.
#[path = "common/cohesive_law.rs"]
mod cohesive_law;
use cohesive_law::CohesiveLinear;

/// Run the scene; return (final centre distance, final contact overlap and
/// normal force if the disks still touch).
fn run(
    path: &Path,
    sets: &[String],
    registry: &Registry,
) -> Result<(f64, Option<(f64, f64)>), String> {
    let mut sim = Simulation::from_file(path, sets, registry)?;
    let report = sim.run(None, |_| {});
    if report.failed {
        return Err(report.stop);
    }
    let mut poses = sim.world.query::<&Pose>();
    let p: Vec<_> = poses.iter(&sim.world).map(|p| p.pos).collect();
    let distance = p[0].distance(p[1]);
    let mut contacts = sim.world.query::<(&ContactGeometry, &ContactForce)>();
    let contact = contacts
        .iter(&sim.world)
        .next()
        .map(|(g, f)| (g.0.overlap, f.normal));
    Ok((distance, contact))
}

fn main() -> Result<(), String> {
    let mut registry = Registry::default();
    registry
        .laws
        .register("my_law", |p| Ok(Box::new(CohesiveLinear::from_params(p)?)));

    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/scenes/cohesive_pair.ron");
    let sim = Simulation::from_file(&path, &[], &registry)?;
    let it = &sim.scene.interactions[0];
    let (kn, fc) = (it.params["kn"], it.params["cohesion"]);
    println!(
        "scene {}: law `{}` for ({}, {}), dt = {:.3e} s",
        path.display(),
        it.law,
        it.materials.0,
        it.materials.1,
        sim.clock().dt
    );
    drop(sim);

    let (d, contact) = run(&path, &[], &registry)?;
    match contact {
        Some((overlap, fn_)) => println!(
            "with cohesion {fc} N: the disks stay bonded, distance {d:.6e} m, overlap {overlap:.4e} m \
             (expected Fc/kn = {:.4e} m), net normal force {fn_:.2e} N",
            fc / kn
        ),
        None => println!("with cohesion {fc} N: the disks separated (distance {d:.6e} m)"),
    }
    let (d0, contact0) = run(
        &path,
        &["interactions.0.params.cohesion=0".to_string()],
        &registry,
    )?;
    match contact0 {
        Some((overlap, _)) => {
            println!("without cohesion: still touching (overlap {overlap:.3e} m)")
        }
        None => println!(
            "without cohesion: the disks pushed each other apart, gap {:.3e} m after the run",
            d0 - 0.01
        ),
    }
    Ok(())
}
