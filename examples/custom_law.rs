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

use grainbox::law::params::{ParamReader, non_negative, positive};
use grainbox::law::rolling::{dashpot, tangential};
use grainbox::law::{ContactInput, ContactLaw, ContactOutput, LawParams};
use grainbox::model::{ContactForce, ContactGeometry, ContactHistory, Pose};
use grainbox::registry::Registry;
use grainbox::sim::Simulation;

/// Linear spring with constant cohesion. Parameters live in the law
/// instance (one per material pair); per-contact state in `ContactHistory`.
#[derive(Clone, Debug)]
struct CohesiveLinear {
    kn: f64,
    kratio: f64,
    friction: f64,
    cohesion: f64,
    damping: f64,
}

impl CohesiveLinear {
    fn from_params(p: &LawParams) -> Result<Self, String> {
        let name = "my_law";
        // ParamReader reports missing and unknown parameters by name.
        let mut r = ParamReader::new(name, p);
        let kn = positive(name, "kn", r.required("kn")?)?;
        let kratio = positive(name, "kratio", r.optional("kratio", 2.0))?;
        let friction = non_negative(name, "friction", r.optional("friction", 0.0))?;
        let cohesion = non_negative(name, "cohesion", r.optional("cohesion", 0.0))?;
        let damping = non_negative(name, "damping", r.optional("damping", 0.0))?;
        r.finish(&[])?;
        Ok(Self {
            kn,
            kratio,
            friction,
            cohesion,
            damping,
        })
    }
}

impl ContactLaw for CohesiveLinear {
    fn name(&self) -> &str {
        "my_law"
    }

    fn compute(&self, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
        let elastic = self.kn * input.overlap.max(0.0);
        let cn = dashpot(self.damping, input.effective_mass, self.kn);
        // Normal force on body b along +normal; negative = attraction.
        let normal = elastic - cn * input.normal_velocity - self.cohesion;
        // The built-in incremental shear spring with its Coulomb cap; the
        // shear force is kept in `history.shear` along perp(normal).
        let ks = self.kn / self.kratio;
        let (tangential, sliding) = tangential(input, history, ks, 0.0, self.friction, elastic);
        ContactOutput {
            normal,
            tangential,
            rolling: 0.0,
            // dFn/dδ, used by servo walls.
            stiffness: self.kn,
            sliding,
        }
    }

    fn stiffness_estimate(&self, _r_a: f64, _r_b: f64, _thickness: f64) -> (f64, f64) {
        (self.kn, self.kn / self.kratio)
    }

    fn friction(&self) -> f64 {
        self.friction
    }

    fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
    }
}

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
