//! Polygon (hexagon, 64-gon) mechanics through the whole engine: rest, tipping,
//! stacking, elastic collisions, 64-gon ≈ disk, determinism.
//!
//! Run with `cargo test --release --test polygons -- --nocapture` to see the
//! measured numbers.
use std::f64::consts::PI;
use std::path::PathBuf;

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::Schedule;
use glam::DVec2;
use grainbox::core::SimSet;
use grainbox::law::LawParams;
use grainbox::model::*;
use grainbox::scene::{self, LoadedScene, Scene};
use grainbox::{Registry, Simulation};

const RHO: f64 = 2710.0;
const G: f64 = 9.81;

fn build(scene: Scene, reg: &Registry) -> Simulation {
    let loaded = LoadedScene {
        scene,
        base_dir: PathBuf::from("."),
    };
    Simulation::new(&loaded, reg).expect("build simulation")
}

fn parse(text: &str) -> Scene {
    scene::parse(text, "test").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// A scene with the particles `parts` (RON list items), the walls `walls`
/// (RON `List([...])` content), one law for everything, local damping and
/// extra systems.
fn scene_text(
    law: &str,
    parts: &str,
    walls: &str,
    damping: f64,
    time_step: &str,
    systems: &str,
) -> String {
    format!(
        r#"(
    name: "polygons_test",
    materials: [(name: "al", density: {RHO}), (name: "wall", density: {RHO})],
    interactions: [
        (materials: ("al", "al"), {law}),
        (materials: ("al", "wall"), {law}),
    ],
    particles: List([{parts}]),
    walls: List([{walls}]),
    damping: (local: {damping}),
    time_step: {time_step},
    protocol: Run(steps: 100000000),
    output: (history_every: 100, tracks: false, report: false),
    systems: [{systems}],
)"#
    )
}

const FLOOR: &str =
    r#"(name: "floor", center: (0.0, 0.0), normal: (0.0, 1.0), length: 10.0, material: "wall")"#;
const GRAVITY: &str = r#"(name: "gravity", stage: "Control", params: {"gy": -9.81})"#;

/// The overlap measures of polygon contacts (`overlap:` in a scene) the
/// mechanics tests run with. `Mean` is only measured by the collision
/// battery and `tests/polygon_packing.rs` (it fails the 64-gon transition
/// time by 3.3 % and creeps by 2e-8 rad in the 0.35 s offset stack).
const MEASURES: [&str; 3] = ["Deepest", "Chord", "Winkler"];

/// Tilt a `Chord` contact leaves free. The area potential is a uniform line
/// load along the chord: a flat face pressed by δ (mean depth) has no
/// rotational stiffness until one end of the face lifts off, i.e. for
/// |θ| < 2δ/s; and under a torque T the contact shortens to the length ℓ
/// centred at T/Fn from the middle of the face, tilting the body by 2δ/ℓ.
fn tilt_allowance(overlap: &str, law_limit: f64) -> f64 {
    if overlap == "Chord" {
        law_limit * 10.0
    } else {
        law_limit
    }
}

fn hex_part(
    pos: (f64, f64),
    r: f64,
    angle: f64,
    vel: (f64, f64),
    spin: f64,
    overlap: &str,
) -> String {
    format!(
        "(pos: ({:e}, {:e}), shape: Regular(sides: 6, inscribed_radius: {r:e}, overlap: {overlap}), material: \"al\", angle: {angle:e}, velocity: ({:e}, {:e}), spin: {spin:e}),",
        pos.0, pos.1, vel.0, vel.1
    )
}

/// (index → (pose, velocity)) sorted by particle index.
fn states(sim: &mut Simulation) -> Vec<(Pose, Velocity)> {
    let mut v: Vec<(u32, Pose, Velocity)> = sim
        .world
        .query::<(&Particle, &Pose, &Velocity)>()
        .iter(&sim.world)
        .map(|(p, x, v)| (p.index, *x, *v))
        .collect();
    v.sort_by_key(|x| x.0);
    v.into_iter().map(|x| (x.1, x.2)).collect()
}

fn mass_props(sim: &mut Simulation) -> Vec<MassProps> {
    let mut v: Vec<(u32, MassProps)> = sim
        .world
        .query::<(&Particle, &MassProps)>()
        .iter(&sim.world)
        .map(|(p, m)| (p.index, *m))
        .collect();
    v.sort_by_key(|x| x.0);
    v.into_iter().map(|x| x.1).collect()
}

fn contacts(sim: &mut Simulation) -> Vec<(ContactPair, ContactGeometry, ContactForce)> {
    sim.world
        .query::<(&ContactPair, &ContactGeometry, &ContactForce)>()
        .iter(&sim.world)
        .map(|(a, b, c)| (*a, *b, *c))
        .collect()
}

fn steps(sim: &mut Simulation, n: u64) {
    for _ in 0..n {
        sim.step();
    }
}

fn hex_mass(r: f64) -> f64 {
    RHO * 2.0 * 3f64.sqrt() * r * r
}

const LINEAR_STICKY: &str =
    r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.8}"#;
const HERTZ: &str =
    r#"law: "hertz_mindlin", params: {"shear_modulus": 26e9, "poisson": 0.3, "friction": 0.5}"#;

// ---------------------------------------------------------------------------
// 1. A hexagon resting on a face stays at rest: no creep over 1e5 steps.

#[test]
fn hexagon_resting_on_face_does_not_creep() {
    let r = 0.005;
    for (overlap, (law_name, law)) in MEASURES
        .iter()
        .flat_map(|m| [(m, ("linear", LINEAR_STICKY)), (m, ("hertz", HERTZ))])
    {
        let name = format!("{law_name}, {overlap}");
        // Dropped from a slight tilt (0.01 rad) and a small gap: it must
        // land on a corner, rock down onto its face and then stay put.
        let s = 2.0 * r / 3f64.sqrt();
        let y = r * 0.01f64.cos() + 0.5 * s * 0.01f64.sin() + 2e-6; // lowest corner 2 µm up
        let parts = hex_part((0.0123, y), r, 0.01, (0.0, 0.0), 0.0, overlap);
        let text = scene_text(law, &parts, FLOOR, 0.2, "Auto(safety: 0.2)", GRAVITY);
        let mut sim = build(parse(&text), &Registry::default());
        steps(&mut sim, 30_000);
        let (p0, v0) = states(&mut sim)[0];
        steps(&mut sim, 100_000);
        let (p1, v1) = states(&mut sim)[0];
        let c = contacts(&mut sim);
        let dx = (p1.pos - p0.pos).length();
        let dth = (p1.angle - p0.angle).abs();
        let fn_sum: f64 = c.iter().map(|x| x.2.normal).sum();
        let mg = hex_mass(r) * G;
        println!(
            "rest[{name}]: after settling angle {:.3e} rad, |v| {:.2e} m/s, ω {:.2e}; over 1e5 steps (dt {:.2e}) drift |Δx| {:.3e} m, |Δθ| {:.3e} rad; final |v| {:.2e}, ω {:.2e}; Fn/mg {:.6}",
            p0.angle,
            v0.lin.length(),
            v0.ang,
            sim.clock().dt,
            dx,
            dth,
            v1.lin.length(),
            v1.ang,
            fn_sum / mg
        );
        // Settled flat on a face (not balanced on a corner).
        let off_face = (p1.angle / (PI / 3.0)).round() * (PI / 3.0) - p1.angle;
        assert!(
            off_face.abs() < tilt_allowance(overlap, 1e-4) && p1.angle.abs() < 0.5,
            "{name}: not flat: angle {}",
            p1.angle
        );
        assert!(
            dx < 1e-10,
            "{name}: position creeps by {dx:e} m over 1e5 steps"
        );
        assert!(
            dth < 1e-8,
            "{name}: angle creeps by {dth:e} rad over 1e5 steps"
        );
        assert!(
            v1.lin.length() < 1e-6 && v1.ang.abs() < 1e-4,
            "{name}: not at rest: {v1:?}"
        );
        assert!(
            (fn_sum / mg - 1.0).abs() < 1e-3,
            "{name}: floor carries {fn_sum} N, weight {mg} N"
        );
    }
}

// ---------------------------------------------------------------------------
// 2. Applied torque: below mg·s/2 the hexagon does not turn, above it tips.

#[derive(Resource)]
struct AppliedTorque {
    torque: f64,
    ramp: f64,
}

fn add_torque(
    schedule: &mut Schedule,
    stage: SimSet,
    p: &LawParams,
    world: &mut World,
) -> Result<(), String> {
    world.insert_resource(AppliedTorque {
        torque: p.get("torque").copied().ok_or("torque: need `torque`")?,
        ramp: p.get("ramp").copied().unwrap_or(0.0),
    });
    schedule.add_systems(apply_torque.in_set(stage));
    Ok(())
}

fn apply_torque(clock: Res<Clock>, t: Res<AppliedTorque>, mut q: Query<&mut Load, With<Particle>>) {
    let f = if t.ramp > 0.0 {
        (clock.time / t.ramp).min(1.0)
    } else {
        1.0
    };
    for mut l in &mut q {
        l.torque += t.torque * f;
    }
}

/// Ramp a torque of `factor`·mg·s/2 onto a hexagon resting on a face
/// (sticky friction) and run 0.3 s: (largest |angle|, largest slip of the
/// pivot corner while |angle| < 0.2).
fn tip(overlap: &str, factor: f64) -> (f64, f64) {
    let r = 0.005;
    let s = 2.0 * r / 3f64.sqrt();
    let m = hex_mass(r);
    let tc = m * G * s / 2.0;
    let mut reg = Registry::default();
    reg.systems.register("torque", add_torque);
    let parts = hex_part((0.0, r - m * G / 4e7), r, 0.0, (0.0, 0.0), 0.0, overlap);
    let sys = format!(
        r#"{GRAVITY}, (name: "torque", stage: "Control", params: {{"torque": {:e}, "ramp": 0.05}})"#,
        factor * tc
    );
    let text = scene_text(LINEAR_STICKY, &parts, FLOOR, 0.2, "Auto(safety: 0.2)", &sys);
    let mut sim = build(parse(&text), &reg);
    let n = (0.3 / sim.clock().dt) as u64;
    let mut max_slip: f64 = 0.0;
    let mut max_angle: f64 = 0.0;
    for k in 0..n {
        sim.step();
        if k % 100 == 0 {
            let (p, _) = states(&mut sim)[0];
            max_angle = max_angle.max(p.angle.abs());
            // slip of the pivot corner (the right bottom corner for a CCW torque)
            let corner = p.pos + DVec2::from_angle(p.angle).rotate(DVec2::new(s / 2.0, -r));
            if p.angle.abs() < 0.2 {
                max_slip = max_slip.max((corner.x - s / 2.0).abs());
            }
        }
    }
    let (p, v) = states(&mut sim)[0];
    println!(
        "[{overlap}] torque {factor:.2}·mg·s/2 = {:.4e} N·m: final angle {:.4e} rad (max {:.3e}), ω {:.3e}, corner slip {:.2e} m",
        factor * tc,
        p.angle,
        max_angle,
        v.ang,
        max_slip
    );
    (max_angle, max_slip)
}

#[test]
fn hexagon_tips_under_torque_above_mg_s_over_2() {
    let mut results = Vec::new();
    for (overlap, factor) in MEASURES
        .iter()
        .flat_map(|m| [0.5, 0.9, 0.97, 1.03, 1.1, 1.5].map(|f| (*m, f)))
    {
        let (max_angle, max_slip) = tip(overlap, factor);
        results.push((overlap, factor, max_angle, max_slip));
    }
    for (o, f, a, slip) in results {
        // Winkler: the bed under the pivot corner is a triangle of length
        // L at tipping, whose resultant sits L/3 inside the corner, so the
        // hexagon tips a little below mg·s/2 (measured: holds 0.9, tips
        // at 0.97 with this soft linear law).
        let holds = if o == "Winkler" { f < 0.95 } else { f < 1.0 };
        if holds {
            // Chord at 0.97: static tilt 2δ/ℓ with ℓ = 0.03 s (1.3e-3 rad).
            let limit = if o == "Deepest" { 1e-3 } else { 2e-3 };
            assert!(
                a < limit,
                "[{o}] torque {f}·mg·s/2 turned the hexagon by {a} rad"
            );
            assert!(
                slip < 1e-6,
                "[{o}] torque {f}·mg·s/2: the corner slid by {slip} m"
            );
        } else {
            assert!(
                a > 0.5,
                "[{o}] torque {f}·mg·s/2 did not tip the hexagon (max angle {a} rad)"
            );
        }
    }
}

/// The documented weakness of `Conservative` (systems_docs/shapes.md): its
/// corner contact is soft (F ∝ d³ for the linear law), so the pivot corner
/// sinks and the line of action stays inside the face: the hexagon tips
/// well below mg·s/2. It still holds half of it. If this fails, update the
/// note in `OverlapMeasure`.
#[test]
fn conservative_hexagon_tips_early() {
    let (held, slip) = tip("Conservative", 0.5);
    assert!(
        held < 2e-3 && slip < 1e-6,
        "0.5·mg·s/2 turned it by {held} rad, slip {slip} m"
    );
    let (tipped, _) = tip("Conservative", 0.9);
    assert!(
        tipped > 0.5,
        "0.9·mg·s/2 no longer tips it ({tipped} rad): the note on Conservative is stale"
    );
}

// ---------------------------------------------------------------------------
// 3. Two hexagons stacked face to face on a floor.

#[test]
fn stacked_hexagons_centred_contact_no_spurious_torque() {
    let r = 0.005;
    let s = 2.0 * r / 3f64.sqrt();
    let mg = hex_mass(r) * G;
    // Not Chord: it fails this test (offset stacks: the chord midpoint
    // sits 0.05 s off the upper centroid, the centred stack drifts at
    // round-off level; systems_docs/shapes.md).
    for (overlap, offset) in MEASURES
        .iter()
        .filter(|m| **m != "Chord")
        .flat_map(|m| [0.0, 0.1 * s, -0.2 * s, 0.35 * s].map(|o| (*m, o)))
    {
        let parts = format!(
            "{}{}",
            hex_part((0.0, r - 1e-7), r, 0.0, (0.0, 0.0), 0.0, overlap),
            hex_part((offset, 3.0 * r - 1e-7), r, 0.0, (0.0, 0.0), 0.0, overlap)
        );
        let text = scene_text(HERTZ, &parts, FLOOR, 0.2, "Auto(safety: 0.2)", GRAVITY);
        let mut sim = build(parse(&text), &Registry::default());
        // The Winkler stack rocks down to its tilted equilibrium slowly
        // (0.35 s offset: still 1e-6 rad per 2e4 steps after 4e4 steps).
        steps(
            &mut sim,
            if overlap == "Winkler" {
                150_000
            } else {
                40_000
            },
        );
        let before = states(&mut sim);
        steps(&mut sim, 20_000);
        let after = states(&mut sim);
        let c = contacts(&mut sim);
        let ab: Vec<_> = c
            .iter()
            .filter(|x| matches!(x.0.b, Other::Particle(_)))
            .collect();
        assert_eq!(
            ab.len(),
            1,
            "[{overlap}] offset {offset}: one contact between the hexagons, got {}",
            ab.len()
        );
        let (_, geom, force) = ab[0];
        let xb = after[1].0.pos.x;
        let point_off = geom.0.point.x - xb;
        let max_w = after.iter().map(|x| x.1.ang.abs()).fold(0.0, f64::max);
        let max_angle = after.iter().map(|x| x.0.angle.abs()).fold(0.0, f64::max);
        let max_dtheta = before
            .iter()
            .zip(&after)
            .map(|(b, a)| (a.0.angle - b.0.angle).abs())
            .fold(0.0, f64::max);
        let max_dx = before
            .iter()
            .zip(&after)
            .map(|(b, a)| (a.0.pos - b.0.pos).length())
            .fold(0.0, f64::max);
        println!(
            "[{overlap}] stack offset {:+.2}s: contact point − x_top = {:.3e} s (point − x_bottom {:.3e} s), Fn/mg {:.5}, normal {:?}, max |θ| {:.3e} rad, max |ω| {:.3e} rad/s, drift Δθ {:.2e} rad, Δx {:.2e} m",
            offset / s,
            point_off / s,
            (geom.0.point.x - after[0].0.pos.x) / s,
            force.normal / mg,
            geom.0.normal,
            max_angle,
            max_w,
            max_dtheta,
            max_dx
        );
        // The upper hexagon's weight acts through its centroid: the single
        // contact point must sit below it (for the centred stack: in the
        // middle of the face), else there is a spurious torque.
        assert!(
            point_off.abs() < 1e-3 * s,
            "[{overlap}] offset {offset}: contact point off by {point_off} m"
        );
        assert!(
            (force.normal / mg - 1.0).abs() < 1e-3,
            "[{overlap}] offset {offset}: Fn/mg = {}",
            force.normal / mg
        );
        assert!(
            max_w < 1e-4,
            "[{overlap}] offset {offset}: spinning at {max_w} rad/s"
        );
        assert!(
            max_dtheta < 1e-8 && max_dx < 1e-10,
            "[{overlap}] offset {offset}: creeping Δθ {max_dtheta}, Δx {max_dx}"
        );
        // Winkler: at 0.35 s the load sits 0.27 of the contact length off
        // its middle, outside the kern (1/6), so part of the bed lifts off
        // and the stack tilts by ~2δ/L (measured 1.7e-3 rad, Hertz).
        let tilt_limit = match (offset == 0.0, overlap) {
            (true, _) => 1e-9,
            (false, "Winkler") => 3e-3,
            _ => 1e-3,
        };
        assert!(
            max_angle < tilt_limit,
            "[{overlap}] offset {offset}: hexagons tilted by {max_angle} rad"
        );
    }
}

// ---------------------------------------------------------------------------
// 4. Elastic collisions gain no energy, including grazing corner–corner hits.

fn kinetic(st: &[(Pose, Velocity)], m: &[MassProps]) -> f64 {
    st.iter()
        .zip(m)
        .map(|((_, v), m)| 0.5 * m.mass * v.lin.length_squared() + 0.5 * m.inertia * v.ang * v.ang)
        .sum()
}

/// Two hexagons: A at rest at the origin, B at `x0` moving −x at `v`.
fn collision_scene(
    law: &str,
    r: f64,
    angles: (f64, f64),
    b_off: f64,
    spin_b: f64,
    safety: f64,
    overlap: &str,
) -> (Simulation, f64, f64) {
    let rc = r / (PI / 6.0).cos();
    let v = 0.5;
    let x0 = 2.0 * rc + 2e-4;
    let parts = format!(
        "{}{}",
        hex_part((0.0, 0.0), r, angles.0, (0.0, 0.0), 0.0, overlap),
        hex_part((x0, b_off), r, angles.1, (-v, 0.0), spin_b, overlap)
    );
    let far =
        r#"(name: "far", center: (0.0, -1.0), normal: (0.0, 1.0), length: 0.01, material: "wall")"#;
    let text = scene_text(
        law,
        &parts,
        far,
        0.0,
        &format!("Auto(safety: {safety})"),
        "",
    );
    (build(parse(&text), &Registry::default()), x0, v)
}

/// Collide B (moving −x) with A at rest; (KE after / KE before − 1), or None if they miss.
#[allow(clippy::too_many_arguments)]
fn collide(
    law: &str,
    r: f64,
    angle_a: f64,
    angle_b: f64,
    b_off: f64,
    spin_b: f64,
    safety: f64,
    overlap: &str,
) -> Option<f64> {
    let (mut sim, x0, v) =
        collision_scene(law, r, (angle_a, angle_b), b_off, spin_b, safety, overlap);
    let m = mass_props(&mut sim);
    let e0 = kinetic(&states(&mut sim), &m);
    let mut touched = false;
    for _ in 0..200_000 {
        sim.step();
        let n = contacts(&mut sim).len();
        if n > 0 {
            touched = true;
        } else if touched {
            steps(&mut sim, 5);
            let e1 = kinetic(&states(&mut sim), &m);
            return Some(e1 / e0 - 1.0);
        }
        if !touched && sim.clock().time > 2.0 * x0 / v {
            return None;
        }
    }
    panic!("collision did not end");
}

/// The elastic-collision battery with one overlap measure: (hits, largest
/// relative KE gain, its case, largest loss).
fn collision_battery(overlap: &str) -> (usize, f64, String, f64) {
    let r = 0.005;
    let rc = r / (PI / 6.0).cos();
    let linear = r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.0}"#;
    let (mut hits, mut worst_gain, mut worst_loss) = (0, f64::NEG_INFINITY, f64::INFINITY);
    let mut worst_case = String::new();
    // Corners along ±x at angle 0: (0, 0, 0) is a head-on corner–corner hit;
    // large offsets are grazing corner–corner hits; π/6 turns a face.
    for &(aa, ab) in &[
        (0.0, 0.0),
        (0.0, PI / 6.0),
        (PI / 6.0, PI / 6.0),
        (0.2, 0.45),
        (0.05, -0.05),
    ] {
        for &frac in &[0.0, 0.02, 0.3, 0.8, 1.3, 1.6, 1.75, 1.85, 1.95] {
            for &spin in &[0.0, 40.0] {
                let Some(de) = collide(linear, r, aa, ab, frac * rc, spin, 0.1, overlap) else {
                    continue;
                };
                hits += 1;
                if de > worst_gain {
                    worst_gain = de;
                    worst_case =
                        format!("angles ({aa:.3}, {ab:.3}), offset {frac}·Rc, spin {spin}");
                }
                worst_loss = worst_loss.min(de);
            }
        }
    }
    println!(
        "elastic collisions [{overlap}]: {hits} hits, largest relative KE gain {worst_gain:.3e} ({worst_case}), largest loss {:.3e}",
        -worst_loss
    );
    assert!(hits >= 60, "[{overlap}] only {hits} collisions happened");
    (hits, worst_gain, worst_case, worst_loss)
}

#[test]
fn elastic_hexagon_collisions_gain_no_energy() {
    let (_, gain, case, _) = collision_battery("Deepest");
    assert!(
        gain < 0.01,
        "[Deepest] a collision gained {gain:.3e} of its kinetic energy ({case})"
    );
}

#[test]
fn elastic_hexagon_collisions_gain_no_energy_chord() {
    // The goal is < 1 %; A/L is not a function of the area alone, so the
    // chord normal and point alone do not make the force conservative
    // (measured: +2.1 %, −16 %). A regression guard, see shapes.md.
    let (_, gain, case, _) = collision_battery("Chord");
    assert!(
        gain < 0.03,
        "[Chord] a collision gained {gain:.3e} of its kinetic energy ({case})"
    );
}

#[test]
fn elastic_hexagon_collisions_potential_contacts_conserve_energy() {
    // The exact gradient of a potential: only the integration error is left.
    for m in ["Winkler", "Conservative"] {
        let (_, gain, case, loss) = collision_battery(m);
        assert!(
            gain < 0.01 && -loss < 0.01,
            "[{m}] a collision gained {gain:.3e} / lost {:.3e} of its kinetic energy ({case})",
            -loss
        );
    }
}

/// The documented weakness of `Mean` (systems_docs/shapes.md): it does gain
/// energy in corner–corner hits. If this fails, update the note.
#[test]
fn elastic_hexagon_collisions_mean_depth_gains_energy() {
    let (_, gain, case, _) = collision_battery("Mean");
    assert!(
        gain > 0.02,
        "[Mean] largest gain only {gain:.3e} ({case}): the note on Mean is stale"
    );
}

/// Total angular momentum about the origin, Σ m x × v + I ω.
fn angular_momentum(st: &[(Pose, Velocity)], m: &[MassProps]) -> f64 {
    st.iter()
        .zip(m)
        .map(|((p, v), m)| m.mass * p.pos.perp_dot(v.lin) + m.inertia * v.ang)
        .sum()
}

#[test]
fn chord_collision_conserves_angular_momentum() {
    // Grazing and off-centre hits with spin and friction (sticking and
    // sliding): the force acts at one point on both bodies, so the total
    // angular momentum is conserved to round-off by the leap-frog.
    let r = 0.005;
    let rc = r / (PI / 6.0).cos();
    let law = r#"law: "linear", params: {"emod": 2e7, "kratio": 2.0, "friction": 0.3}"#;
    let mut worst: f64 = 0.0;
    let mut n = 0;
    for (angles, frac, spin) in [
        ((0.0, 0.0), 1.3, 40.0),
        ((0.2, 0.45), 0.8, -25.0),
        ((0.0, PI / 6.0), 1.75, 0.0),
        ((0.05, -0.05), 0.3, 60.0),
    ] {
        let (mut sim, _, _) = collision_scene(law, r, angles, frac * rc, spin, 0.1, "Chord");
        let m = mass_props(&mut sim);
        let l0 = angular_momentum(&states(&mut sim), &m);
        // scale: |m x × v| of the incoming body
        let scale = m[1].mass * 2.0 * rc * 0.5;
        let mut touched = 0;
        for _ in 0..200_000 {
            sim.step();
            let c = contacts(&mut sim).len();
            if c > 0 {
                touched += 1;
                let l = angular_momentum(&states(&mut sim), &m);
                worst = worst.max((l - l0).abs() / scale);
            } else if touched > 0 {
                break;
            }
        }
        let l1 = angular_momentum(&states(&mut sim), &m);
        worst = worst.max((l1 - l0).abs() / scale);
        assert!(touched > 10, "no collision for {angles:?}, {frac}");
        n += 1;
    }
    println!("angular momentum over {n} Chord collisions: largest |ΔL|/(m·2Rc·v) = {worst:.2e}");
    assert!(worst < 1e-12, "angular momentum changed by {worst:e}");
}

// ---------------------------------------------------------------------------
// 5. A 64-gon rolls like a disk.

/// Slide-to-roll on a floor: (transition time, mean velocity over [2t*, 3t*]).
fn slide_to_roll(shape: &str, r_eff: f64, v0: f64, mu: f64) -> (f64, f64) {
    let law = format!(r#"law: "linear", params: {{"emod": 2e7, "kratio": 2.0, "friction": {mu}}}"#);
    let mass = RHO * PI * r_eff * r_eff;
    let y = r_eff - mass * G / 4e7;
    let parts =
        format!("(pos: (0.0, {y:e}), shape: {shape}, material: \"al\", velocity: ({v0:e}, 0.0)),");
    let text = scene_text(&law, &parts, FLOOR, 0.0, "Auto(safety: 0.2)", GRAVITY);
    let mut sim = build(parse(&text), &Registry::default());
    let t_star = v0 / (3.0 * mu * G);
    let mut t_roll = f64::NAN;
    let (mut vsum, mut nv) = (0.0, 0);
    while sim.clock().time < 3.0 * t_star {
        sim.step();
        let (_, v) = states(&mut sim)[0];
        let slip = v.lin.x + v.ang * r_eff;
        if t_roll.is_nan() && slip < 0.01 * v0 {
            t_roll = sim.clock().time;
        }
        if sim.clock().time > 2.0 * t_star {
            vsum += v.lin.x;
            nv += 1;
        }
    }
    (t_roll, vsum / nv as f64)
}

#[test]
fn sixty_four_gon_rolls_like_a_disk() {
    let (v0, mu) = (0.2, 0.3);
    let r = 0.005;
    let t_star = v0 / (3.0 * mu * G);
    // 64-gon of the disk's area.
    let f = (PI / (64.0 * (PI / 64.0).tan())).sqrt();
    let (td, vd) = slide_to_roll(&format!("Disk(radius: {r:e})"), r, v0, mu);
    // 64-gon's own inertia: v_f = v0 / (1 + I/(m R²)).
    let poly = grainbox::shape::ConvexPolygon::regular(64, r * f).unwrap();
    let k = poly.inertia_per_mass() / (r * r);
    for overlap in MEASURES.iter().chain(&["Conservative"]) {
        let gon = format!(
            "Regular(sides: 64, inscribed_radius: {:e}, overlap: {overlap})",
            r * f
        );
        let (tg, vg) = slide_to_roll(&gon, r, v0, mu);
        println!(
            "rolling [{overlap}]: theory t* = {t_star:.5} s, v_f = {:.5}; disk t = {td:.5} s, v = {vd:.5}; 64-gon t = {tg:.5} s, v = {vg:.5} (own-inertia theory v_f = {:.5}, I/(mR²) = {k:.5}); t ratio {:.4}, v ratio {:.4}",
            2.0 * v0 / 3.0,
            v0 / (1.0 + k),
            tg / td,
            vg / vd
        );
        assert!(
            (td / t_star - 1.0).abs() < 0.02,
            "disk: transition at {td} s, theory {t_star} s"
        );
        assert!(
            (vd / (2.0 * v0 / 3.0) - 1.0).abs() < 0.01,
            "disk: rolls at {vd}, theory {}",
            2.0 * v0 / 3.0
        );
        // Winkler: a facet (0.1 R) flat on the floor carries its load
        // anywhere along it, a small rolling resistance (≈ Fn·ℓ/4) that
        // delays the end of slip: 4.3 % measured.
        let t_tol = if *overlap == "Winkler" { 0.05 } else { 0.03 };
        assert!(
            (tg / td - 1.0).abs() < t_tol,
            "[{overlap}] 64-gon: transition {tg} s vs disk {td} s"
        );
        assert!(
            (vg / vd - 1.0).abs() < 0.02,
            "[{overlap}] 64-gon: rolls at {vg} vs disk {vd}"
        );
    }
}

// ---------------------------------------------------------------------------
// 6. Determinism of a small hexagon scene.

fn hexagon_pile(overlap: &str) -> String {
    let mut parts = String::new();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..6 {
        for j in 0..6 {
            let r = if (i + j) % 3 == 0 { 0.005 } else { 0.003 };
            let pos = (
                0.008 + 0.0125 * i as f64 + 0.002 * rnd(),
                0.008 + 0.0125 * j as f64,
            );
            parts += &hex_part(
                pos,
                r,
                rnd() * 2.0 * PI,
                (0.2 * (rnd() - 0.5), 0.0),
                0.0,
                overlap,
            );
        }
    }
    let text = scene_text(
        r#"law: "hertz_mindlin", params: {"shear_modulus": 26e9, "poisson": 0.3, "friction": 0.2}"#,
        &parts,
        "",
        0.2,
        "Auto(safety: 0.2)",
        GRAVITY,
    );
    text.replace(
        "walls: List([])",
        r#"walls: Box((width: 0.08, height: 0.1, material: "wall"))"#,
    )
    .replace("Run(steps: 100000000)", "Run(steps: 40000)")
}

#[test]
fn hexagon_scene_is_deterministic() {
    for overlap in ["Deepest", "Chord"] {
        hexagon_scene_is_deterministic_with(overlap);
    }
}

fn hexagon_scene_is_deterministic_with(overlap: &str) {
    let run = || {
        let mut sim = build(parse(&hexagon_pile(overlap)), &Registry::default());
        let rep = sim.run(None, |_| {});
        let rows: Vec<(u64, u64, String, Vec<u64>)> = sim
            .world
            .resource::<grainbox::stages::measure::HistoryWriter>()
            .rows
            .iter()
            .map(|r| {
                (
                    r.step,
                    r.time.to_bits(),
                    r.phase.clone(),
                    r.values.iter().map(|v| v.to_bits()).collect(),
                )
            })
            .collect();
        let poses: Vec<(u64, u64, u64)> = states(&mut sim)
            .iter()
            .map(|(p, _)| (p.pos.x.to_bits(), p.pos.y.to_bits(), p.angle.to_bits()))
            .collect();
        let contacts = contacts(&mut sim).len();
        (rep.steps, rows, poses, contacts)
    };
    let a = run();
    let b = run();
    println!(
        "determinism [{overlap}]: {} steps, {} history rows, {} particles, {} contacts at the end",
        a.0,
        a.1.len(),
        a.2.len(),
        a.3
    );
    assert!(
        a.1.len() >= 100 && a.3 > 20,
        "the pile did not run or did not settle into contact"
    );
    assert_eq!(a.1.len(), b.1.len());
    let first_diff = a.1.iter().zip(&b.1).position(|(x, y)| x != y);
    assert!(
        first_diff.is_none(),
        "history rows differ from row {first_diff:?}"
    );
    assert!(a.2 == b.2, "final poses differ");
}

// ---------------------------------------------------------------------------
// 7. A frictionless hexagon pile under gravity with local damping comes to rest.

#[test]
fn frictionless_hexagon_pile_comes_to_rest() {
    for overlap in ["Deepest", "Chord"] {
        frictionless_hexagon_pile_comes_to_rest_with(overlap);
    }
}

fn frictionless_hexagon_pile_comes_to_rest_with(overlap: &str) {
    let text = hexagon_pile(overlap)
        .replace(r#""friction": 0.2"#, r#""friction": 0.0"#)
        .replace("Run(steps: 40000)", "Run(steps: 150000)");
    let mut sim = build(parse(&text), &Registry::default());
    let m = mass_props(&mut sim);
    let mut ke = Vec::new();
    for _ in 0..30 {
        steps(&mut sim, 5000);
        ke.push(kinetic(&states(&mut sim), &m));
    }
    let pe_scale: f64 = m.iter().map(|x| x.mass * G * 0.003).sum(); // everyone lifted by a small radius
    println!(
        "frictionless pile KE every 5000 steps: {:?}",
        ke.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>()
    );
    let mut tail: Vec<f64> = ke[20..].to_vec();
    tail.sort_by(f64::total_cmp);
    let median = tail[tail.len() / 2];
    println!(
        "[{overlap}] median KE of the last 10 samples {median:.3e} J = {:.2e} of m·g·3mm",
        median / pe_scale
    );
    assert!(ke[0] > 1e-2 * pe_scale, "the pile never moved");
    // The frictionless pile creeps and re-settles in small avalanches, so
    // the tail's KE depends on the realisation: over five seeds of the pile
    // and two last-bit variants of the polygon rotations, the
    // median of the last 10 samples ranged over 1e-5..6e-4 of the scale
    // (from ≈ 1 at the first sample). A pile that does not dissipate stays
    // near 1e-1.
    assert!(
        median < 2e-3 * pe_scale,
        "KE {median:.3e} J at the end (scale {pe_scale:.3e} J)"
    );
}

// ---------------------------------------------------------------------------
// 8. The quick biaxial scene with 64-gons gives the disks' (σ1/σ3)cs.

/// (σ1/σ3)cs of the quick scenes over seeds 1–30, 64-gons (`overlap: Winkler`)
/// against disks. One quick sample is far too small for a 5 % comparison:
/// the disk scene alone scatters by ±17 % between seeds, and even the same
/// seed scatters by ±0.3 between builds (round-off changes the trajectory),
/// so the means of thirty seeds are compared, within 5 %, and the standard
/// errors printed (at 0d6be51: 64-gons 2.342 ± 0.051, disks 2.446 ± 0.059,
/// ratio 0.958 ± 0.031). About 30 minutes of CPU (a 64-gon step costs ~50
/// disk steps), hence ignored in the suite; systems_docs/shapes.md.
#[test]
#[ignore = "about 30 minutes of CPU (30 seeds × 64-gons); run with --ignored"]
fn quick_biaxial_64gon_matches_disks() {
    let run = |file: &str, seed: u64| {
        let loaded = scene::load(std::path::Path::new(file), &[format!("seed={seed}")]).unwrap();
        let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
        let rep = sim.run(None, |_| {});
        assert!(!rep.failed, "{file} seed {seed}: {}", rep.stop);
        rep.summary["critical_stress_ratio"]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    let seeds = 1..=30u64;
    let disk: Vec<f64> = seeds
        .clone()
        .map(|s| run("scenes/quick_disks_hertz.ron", s))
        .collect();
    let gon: Vec<f64> = seeds
        .map(|s| run("scenes/quick_disks_64gon.ron", s))
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (md, mg) = (mean(&disk), mean(&gon));
    println!(
        "(σ1/σ3)cs: disks {disk:.3?} mean {md:.4}; 64-gons {gon:.3?} mean {mg:.4}; ratio {:.4}",
        mg / md
    );
    assert!(
        (mg / md - 1.0).abs() < 0.05,
        "64-gon mean {mg} vs disk mean {md}"
    );
}

/// A scene that names no overlap measure gets `Winkler` (regular and
/// vertex-list polygons); the Rust constructors keep `Deepest`.
#[test]
fn scenes_default_to_the_winkler_contact() {
    let parts = r#"(pos: (0.0, 0.01), shape: Regular(sides: 6, inscribed_radius: 0.005), material: "al"),
        (pos: (0.03, 0.01), shape: Vertices([(-0.004, -0.004), (0.004, -0.004), (0.0, 0.004)]), material: "al"),"#;
    let text = scene_text(LINEAR_STICKY, parts, FLOOR, 0.2, "Auto(safety: 0.2)", "");
    let mut sim = build(parse(&text), &Registry::default());
    let mut q = sim.world.query::<&ShapeComp>();
    let measures: Vec<_> = q
        .iter(&sim.world)
        .map(|s| match &s.0 {
            grainbox::shape::Shape::Polygon(p) => p.overlap,
            grainbox::shape::Shape::Disk { .. } => panic!("a disk"),
        })
        .collect();
    assert_eq!(measures.len(), 2);
    assert!(
        measures
            .iter()
            .all(|m| *m == grainbox::shape::OverlapMeasure::Winkler),
        "{measures:?}"
    );
    let r = grainbox::shape::ConvexPolygon::regular(6, 0.005).unwrap();
    assert_eq!(r.overlap, grainbox::shape::OverlapMeasure::Deepest);
}
