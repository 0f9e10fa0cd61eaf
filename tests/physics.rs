//! Physics verification: every test drives the engine through a scene and
//! compares a measured number against a closed form (formula and source in
//! the comment next to the assertion).
use std::f64::consts::PI;
use std::path::PathBuf;

use bevy_ecs::prelude::*;
use grainbox::core::SimSet;
use grainbox::law::LawParams;
use grainbox::model::{
    Clock, ContactForce, ContactGeometry, ContactPair, Load, MassProps, Other, Particle, Pose,
    Velocity,
};
use grainbox::scene::{LoadedScene, parse};
use grainbox::{Registry, Simulation};

// ---------------------------------------------------------------- helpers

fn build(text: &str, registry: &Registry) -> Simulation {
    let scene = parse(text, "test").unwrap_or_else(|e| panic!("scene does not parse: {e}\n{text}"));
    let loaded = LoadedScene {
        scene,
        base_dir: PathBuf::from("."),
    };
    Simulation::new(&loaded, registry).unwrap_or_else(|e| panic!("scene does not build: {e}"))
}

/// (index, pose, velocity, mass props), sorted by index.
fn bodies(sim: &mut Simulation) -> Vec<(u32, Pose, Velocity, MassProps)> {
    let mut q = sim
        .world
        .query::<(&Particle, &Pose, &Velocity, &MassProps)>();
    let mut v: Vec<_> = q
        .iter(&sim.world)
        .map(|(p, x, v, m)| (p.index, *x, *v, *m))
        .collect();
    v.sort_by_key(|x| x.0);
    v
}

fn contacts(sim: &mut Simulation) -> Vec<(ContactPair, ContactGeometry, ContactForce)> {
    let mut q = sim
        .world
        .query::<(&ContactPair, &ContactGeometry, &ContactForce)>();
    q.iter(&sim.world).map(|(p, g, f)| (*p, *g, *f)).collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// A user system that applies a torque `tz` (N·m) to every particle,
/// ramped linearly from 0 over `ramp` seconds (to avoid an overshoot of the
/// rolling spring).
#[derive(Resource)]
struct AppliedTorque {
    tz: f64,
    ramp: f64,
}

fn add_torque(
    schedule: &mut Schedule,
    stage: SimSet,
    p: &LawParams,
    world: &mut World,
) -> Result<(), String> {
    let tz = *p.get("tz").ok_or("system `torque` needs `tz`")?;
    let ramp = p.get("ramp").copied().unwrap_or(0.0);
    world.insert_resource(AppliedTorque { tz, ramp });
    schedule.add_systems(apply_torque.in_set(stage));
    Ok(())
}

fn apply_torque(t: Res<AppliedTorque>, clock: Res<Clock>, mut q: Query<&mut Load>) {
    let f = if t.ramp > 0.0 {
        (clock.time / t.ramp).min(1.0)
    } else {
        1.0
    };
    for mut load in &mut q {
        load.torque += t.tz * f;
    }
}

fn registry_with_torque() -> Registry {
    let mut r = Registry::default();
    r.systems.register("torque", add_torque);
    r
}

/// Disk mass ρπR²t (t = 1 m).
fn disk_mass(rho: f64, r: f64) -> f64 {
    rho * PI * r * r
}

// ------------------------------------------------------ 1. Hertz impact

/// Central impact of two unequal disks under Fn = K·δ^1.5,
/// K = hn = 2G√(2R̂)/(3(1−ν)) = (4/3)E*√R*, E* = G/(1−ν), R* = R1R2/(R1+R2),
/// m* = m1m2/(m1+m2) (PFC hertz; Johnson, Contact Mechanics §11.4).
///
/// Energy: ½m*v² = (2/5)K·δmax^2.5 → δmax = (5m*v²/(4K))^(2/5)
/// = (15 m* v²/(16 E*√R*))^(2/5). Duration: t_c = 2∫₀^δmax dδ/δ̇ with
/// δ̇ = v√(1−(δ/δmax)^2.5), so t_c = 2·I·δmax/v with
/// I = ∫₀¹(1−x^{5/2})^{-1/2}dx = (2/5)·B(2/5, 1/2) = 1.471 64, i.e.
/// t_c = 2.943 28·δmax/v = 3.2181·(m*²/(K²v))^(1/5) = 2.8683·(m*²/(E*²R*v))^(1/5).
/// Peak force K·δmax^1.5. Also: an elastic impact restores the relative speed.
#[test]
fn hertz_central_impact_duration_and_peak_force() {
    for wall in [false, true] {
        hertz_impact(wall);
    }
}

/// `wall`: the disk of radius R1 hits a flat wall instead (PFC ball–wall
/// R̂ = 2R1, i.e. R* = R1, m* = m1: a sphere on a half-space).
fn hertz_impact(wall: bool) {
    let (g, nu, rho) = (1e8, 0.3, 2700.0);
    let (r1, r2) = (0.01, 0.006);
    let (v1, v2) = (0.06, -0.04);
    let v = v1 - v2;
    let (m1, m2) = (disk_mass(rho, r1), disk_mass(rho, r2));
    let (m_star, r_star) = if wall {
        (m1, r1)
    } else {
        (m1 * m2 / (m1 + m2), r1 * r2 / (r1 + r2))
    };
    let e_star = g / (1.0 - nu);
    let k = 4.0 / 3.0 * e_star * r_star.sqrt();
    let d_max = (15.0 * m_star * v * v / (16.0 * e_star * r_star.sqrt())).powf(0.4);
    let t_c = 2.0 * 1.471_64 * d_max / v;
    let f_peak = k * d_max.powf(1.5);
    // Cross-check the two forms of the closed form against each other.
    assert!(
        rel(
            t_c,
            2.8683 * (m_star * m_star / (e_star * e_star * r_star * v)).powf(0.2)
        ) < 1e-4
    );
    let dt = t_c / 2000.0;
    let gap = 20.0 * dt * v;
    let law =
        format!(r#"law: "hertz_mindlin", params: {{"shear_modulus": {g:?}, "poisson": {nu:?}}}"#);
    let (particles, walls) = if wall {
        (
            format!(r#"(pos: ({x:?}, 0.5), shape: Disk(radius: {r1:?}), material: "m", velocity: ({v:?}, 0.0))"#, x = 1.0 - r1 - gap),
            r#"List([(name: "right", center: (1.0, 0.5), normal: (-1.0, 0.0), length: 1.0, material: "wall")])"#.to_string(),
        )
    } else {
        (
            format!(
                r#"(pos: (0.5, 0.5), shape: Disk(radius: {r1:?}), material: "m", velocity: ({v1:?}, 0.0)),
                   (pos: ({x2:?}, 0.5), shape: Disk(radius: {r2:?}), material: "m", velocity: ({v2:?}, 0.0))"#,
                x2 = 0.5 + r1 + r2 + gap
            ),
            r#"Box((width: 1.0, height: 1.0, material: "wall"))"#.to_string(),
        )
    };
    let text = format!(
        r#"(
    name: "hertz_impact",
    materials: [(name: "m", density: {rho:?}), (name: "wall", density: {rho:?})],
    interactions: [
        (materials: ("m", "m"), {law}),
        (materials: ("m", "wall"), {law}),
    ],
    particles: List([{particles}]),
    walls: {walls},
    damping: (local: 0.0),
    time_step: Fixed({dt:?}),
    protocol: Run(steps: 100000000),
)"#
    );
    let mut sim = build(&text, &Registry::default());
    let (mut steps_in_contact, mut peak, mut touched) = (0u64, 0.0f64, false);
    for _ in 0..10_000 {
        sim.step();
        let c = contacts(&mut sim);
        assert!(
            c.iter()
                .all(|x| matches!(x.0.b, Other::Particle(_)) != wall),
            "unexpected contact kind"
        );
        if let Some(x) = c.first() {
            touched = true;
            steps_in_contact += 1;
            peak = peak.max(x.2.normal);
        } else if touched {
            break;
        }
    }
    let measured_tc = steps_in_contact as f64 * dt;
    let b = bodies(&mut sim);
    let v_after = if wall {
        -b[0].2.lin.x
    } else {
        b[1].2.lin.x - b[0].2.lin.x
    };
    eprintln!(
        "hertz impact {}: t_c measured {measured_tc:.6e} s vs closed form {t_c:.6e} s ({:+.3} %); \
         peak force {peak:.5} N vs {f_peak:.5} N ({:+.3} %); relative speed after {v_after:.6} (before {v})",
        if wall { "disk–wall" } else { "disk–disk" },
        100.0 * (measured_tc / t_c - 1.0),
        100.0 * (peak / f_peak - 1.0)
    );
    assert!(touched, "the bodies never touched");
    assert!(
        rel(measured_tc, t_c) < 0.02,
        "contact duration {measured_tc} vs {t_c}"
    );
    assert!(rel(peak, f_peak) < 0.02, "peak force {peak} vs {f_peak}");
    // Undamped Hertz is elastic: e = 1 (and momentum is conserved).
    assert!(
        rel(v_after, v) < 1e-3,
        "relative speed after impact {v_after} vs {v}"
    );
    if !wall {
        let p_after = m1 * b[0].2.lin.x + m2 * b[1].2.lin.x;
        assert!(
            (p_after - (m1 * v1 + m2 * v2)).abs() < 1e-9,
            "momentum {p_after}"
        );
    }
}

// ------------------------------------------- 2. linear dashpot restitution

/// Linear spring kn with a normal dashpot of damping ratio β (c = 2β√(m*kn)),
/// full mode (contact lasts while δ > 0, tensile force allowed at the end):
/// the damped oscillator m*δ̈ + cδ̇ + knδ = 0 returns to δ = 0 after half a
/// damped period π/ω_d with δ̇ scaled by e = exp(−πβ/√(1−β²))
/// (Tsuji et al. 1992; PFC linear model dashpot, mode 0).
/// Checked disk–disk (m* = m1m2/(m1+m2)) and disk–wall (m* = m).
#[test]
fn linear_dashpot_restitution() {
    let (rho, kn) = (2700.0, 1e6);
    let (r1, r2) = (0.01, 0.007);
    for beta in [0.1f64, 0.3] {
        let e_th = (-PI * beta / (1.0 - beta * beta).sqrt()).exp();
        for wall in [false, true] {
            let m_star = if wall {
                disk_mass(rho, r1)
            } else {
                let (m1, m2) = (disk_mass(rho, r1), disk_mass(rho, r2));
                m1 * m2 / (m1 + m2)
            };
            let t_c = PI / ((kn / m_star).sqrt() * (1.0 - beta * beta).sqrt());
            let dt = t_c / 2000.0;
            let v = 0.1;
            let gap = 10.0 * dt * v;
            let law =
                format!(r#"law: "linear", params: {{"kn": {kn:?}, "normal_damping": {beta:?}}}"#);
            let (particles, walls) = if wall {
                (
                    format!(r#"(pos: (0.5, {y:?}), shape: Disk(radius: {r1:?}), material: "m", velocity: (0.0, {vy:?}))"#, y = r1 + gap, vy = -v),
                    r#"List([(name: "floor", center: (0.5, 0.0), normal: (0.0, 1.0), length: 1.0, material: "wall")])"#.to_string(),
                )
            } else {
                (
                    format!(
                        r#"(pos: (0.4, 0.5), shape: Disk(radius: {r1:?}), material: "m", velocity: ({va:?}, 0.0)),
                           (pos: ({x2:?}, 0.5), shape: Disk(radius: {r2:?}), material: "m", velocity: ({vb:?}, 0.0))"#,
                        va = 0.5 * v,
                        vb = -0.5 * v,
                        x2 = 0.4 + r1 + r2 + gap
                    ),
                    r#"Box((width: 1.0, height: 1.0, material: "wall"))"#.to_string(),
                )
            };
            let text = format!(
                r#"(
    name: "restitution",
    materials: [(name: "m", density: {rho:?}), (name: "wall", density: {rho:?})],
    interactions: [(materials: ("m", "m"), {law}), (materials: ("m", "wall"), {law})],
    particles: List([{particles}]),
    walls: {walls},
    damping: (local: 0.0),
    time_step: Fixed({dt:?}),
    protocol: Run(steps: 100000000),
)"#
            );
            let mut sim = build(&text, &Registry::default());
            let mut touched = false;
            for _ in 0..20_000 {
                sim.step();
                let n = contacts(&mut sim).len();
                if n > 0 {
                    touched = true;
                } else if touched {
                    break;
                }
            }
            assert!(touched, "no contact");
            let b = bodies(&mut sim);
            let v_after = if wall {
                b[0].2.lin.y
            } else {
                b[1].2.lin.x - b[0].2.lin.x
            };
            let e = v_after / v;
            eprintln!(
                "restitution β={beta} {}: e measured {e:.6} vs exp(−πβ/√(1−β²)) = {e_th:.6} ({:+.3} %)",
                if wall { "disk–wall" } else { "disk–disk" },
                100.0 * (e / e_th - 1.0)
            );
            assert!(
                rel(e, e_th) < 0.01,
                "β={beta} wall={wall}: e = {e}, expected {e_th}"
            );
        }
    }
}

// ------------------------------------------ 3. resting disk: no creep

/// A disk resting on a floor under gravity. Linear law by the deformability
/// method: ball–wall kn = A·E*/L with A = 2Rt, L = R → kn = 2E*t (PFC
/// linear, PHYSICS.md), so at rest δ = m g/kn. Hertz (PFC hertz, ball–wall
/// R̂ = 2R): hn = 2G√(2R̂)/(3(1−ν)) = (4/3)·G/(1−ν)·√R, δ = (m g/hn)^(2/3),
/// tangent stiffness 1.5·hn·√δ. Over 10⁵ further steps neither the position
/// nor the angle may change (no creep from the incremental shear spring or
/// the local-damping velocity estimate).
#[test]
fn resting_disk_on_floor_does_not_creep() {
    let (rho, r, g) = (2700.0, 0.01, 9.81);
    let m = disk_mass(rho, r);
    let (emod, shear, nu) = (1e8, 1e8, 0.3);
    for hertz in [false, true] {
        let law = if hertz {
            format!(
                r#"law: "hertz_mindlin", params: {{"shear_modulus": {shear:?}, "poisson": {nu:?}, "friction": 0.5}}"#
            )
        } else {
            format!(
                r#"law: "linear", params: {{"emod": {emod:?}, "kratio": 2.0, "friction": 0.5}}"#
            )
        };
        let hn = 2.0 * shear * (2.0 * 2.0 * r).sqrt() / (3.0 * (1.0 - nu));
        let expected = if hertz {
            (m * g / hn).powf(2.0 / 3.0)
        } else {
            m * g / (2.0 * emod * 1.0)
        };
        let kn = if hertz {
            1.5 * hn * expected.sqrt()
        } else {
            2.0 * emod * 1.0
        };
        let text = format!(
            r#"(
    name: "resting",
    materials: [(name: "m", density: {rho:?}), (name: "wall", density: {rho:?})],
    interactions: [(materials: ("m", "m"), {law}), (materials: ("m", "wall"), {law})],
    particles: List([(pos: (0.5, {r:?}), shape: Disk(radius: {r:?}), material: "m")]),
    walls: List([(name: "floor", center: (0.5, 0.0), normal: (0.0, 1.0), length: 1.0, material: "wall")]),
    damping: (local: 0.2),
    time_step: Auto(safety: 0.2),
    protocol: Run(steps: 100000000),
    systems: [(name: "gravity", stage: "Control", params: {{"gy": {gy:?}}})],
)"#,
            gy = -g
        );
        let mut sim = build(&text, &Registry::default());
        for _ in 0..20_000 {
            sim.step();
        }
        let before = bodies(&mut sim)[0];
        for _ in 0..100_000 {
            sim.step();
        }
        let after = bodies(&mut sim)[0];
        let c = contacts(&mut sim);
        assert_eq!(c.len(), 1, "expected one wall contact");
        let overlap = r - after.1.pos.y;
        let (dx, dy, da) = (
            (after.1.pos.x - before.1.pos.x).abs(),
            (after.1.pos.y - before.1.pos.y).abs(),
            (after.1.angle - before.1.angle).abs(),
        );
        eprintln!(
            "resting disk ({}): overlap {overlap:.6e} m vs {expected:.6e} m ({:+.4} %); contact stiffness {:.6e} vs {kn:.6e} N/m; \
             drift over 1e5 steps dx {dx:.3e} m, dy {dy:.3e} m, dθ {da:.3e} rad",
            if hertz { "hertz" } else { "linear" },
            100.0 * (overlap / expected - 1.0),
            c[0].2.stiffness
        );
        assert!(
            rel(overlap, expected) < 0.01,
            "overlap {overlap} vs {expected}"
        );
        assert!(
            rel(c[0].2.stiffness, kn) < 0.01,
            "contact stiffness {} vs {kn}",
            c[0].2.stiffness
        );
        assert!(
            rel(c[0].2.normal, m * g) < 1e-6,
            "normal force {} vs mg = {}",
            c[0].2.normal,
            m * g
        );
        assert!(dx < 1e-9 && dy < 1e-9, "the disk moved by ({dx}, {dy}) m");
        assert!(da < 1e-9, "the disk turned by {da} rad");
    }
}

/// The harder creep case: a disk at rest on a 5° incline held by friction
/// (μ = 0.5 > tan 5°) and rolling resistance (μr = 0.3 > tan 5°, needed
/// because the friction force mg·sinθ exerts a moment mg·sinθ·R that only
/// the rolling spring can balance: μr·R̄·Fn with R̄ = R, Fn = mg·cosθ).
/// Statics: Fn = mg cosθ → δ = mg cosθ/kn; shear force = mg sinθ; rolling
/// moment = mg sinθ·R. Over 10⁵ steps the disk must not creep down-slope.
#[test]
fn disk_on_incline_with_rolling_resistance_does_not_creep() {
    let (rho, r, kn, g) = (2700.0, 0.01, 1e6, 9.81);
    let th = 5.0f64.to_radians();
    let m = disk_mass(rho, r);
    let law = format!(
        r#"law: "rolling_linear", params: {{"kn": {kn:?}, "kratio": 2.0, "friction": 0.5, "rolling_friction": 0.3}}"#
    );
    // Incline through the origin, inward normal (−sinθ, cosθ); the disk
    // touches it at the origin.
    let (nx, ny) = (-th.sin(), th.cos());
    let text = format!(
        r#"(
    name: "incline",
    materials: [(name: "m", density: {rho:?}), (name: "wall", density: {rho:?})],
    interactions: [(materials: ("m", "m"), {law}), (materials: ("m", "wall"), {law})],
    particles: List([(pos: ({px:?}, {py:?}), shape: Disk(radius: {r:?}), material: "m")]),
    walls: List([(name: "slope", center: (0.0, 0.0), normal: ({nx:?}, {ny:?}), length: 1.0, material: "wall")]),
    damping: (local: 0.2),
    time_step: Auto(safety: 0.2),
    protocol: Run(steps: 100000000),
    systems: [(name: "gravity", stage: "Control", params: {{"gy": {gy:?}}})],
)"#,
        px = r * nx,
        py = r * ny,
        gy = -g
    );
    let mut sim = build(&text, &Registry::default());
    for _ in 0..20_000 {
        sim.step();
    }
    let before = bodies(&mut sim)[0];
    for _ in 0..100_000 {
        sim.step();
    }
    let after = bodies(&mut sim)[0];
    let c = contacts(&mut sim);
    assert_eq!(c.len(), 1);
    let f = c[0].2;
    let (fn_th, ft_th, mr_th) = (m * g * th.cos(), m * g * th.sin(), m * g * th.sin() * r);
    let moved = after.1.pos.distance(before.1.pos);
    let turned = (after.1.angle - before.1.angle).abs();
    eprintln!(
        "incline: Fn {:.6} vs {fn_th:.6} N, |Ft| {:.6} vs {ft_th:.6} N, |Mr| {:.6e} vs {mr_th:.6e} N·m; creep over 1e5 steps {moved:.3e} m, {turned:.3e} rad",
        f.normal,
        f.tangential.abs(),
        f.rolling.abs()
    );
    assert!(rel(f.normal, fn_th) < 0.01);
    assert!(rel(f.tangential.abs(), ft_th) < 0.01);
    assert!(rel(f.rolling.abs(), mr_th) < 0.01);
    assert!(moved < 1e-9, "the disk crept by {moved} m");
    assert!(turned < 1e-9, "the disk turned by {turned} rad");
}

// ---------------------------------------- 4. sliding to rolling transition

/// A disk launched with speed v0 and no spin on a floor with friction μ:
/// while slipping, m·v̇ = −μmg and I·ω̇ = μmgR with I = mR²/2, so
/// v = v0 − μg t and |ω|R = 2μg t; rolling without slipping (v = |ω|R)
/// starts at t* = v0/(3μg) with v = 2v0/3 (standard result, e.g. Goldstein;
/// for a sphere t* = 2v0/(7μg)). Linear law, stiff springs, small dt.
#[test]
fn sliding_disk_starts_rolling_at_v0_over_3_mu_g() {
    let (rho, r, kn, g, mu, v0) = (2700.0, 0.01, 1e7, 9.81, 0.3, 1.0);
    let m = disk_mass(rho, r);
    let dt = 1e-5;
    let delta = m * g / kn;
    let law = format!(
        r#"law: "linear", params: {{"kn": {kn:?}, "kratio": 2.0, "friction": {mu:?}, "normal_damping": 0.5, "shear_damping": 0.3}}"#
    );
    let text = format!(
        r#"(
    name: "slide_roll",
    materials: [(name: "m", density: {rho:?}), (name: "wall", density: {rho:?})],
    interactions: [(materials: ("m", "m"), {law}), (materials: ("m", "wall"), {law})],
    particles: List([(pos: (0.1, {y:?}), shape: Disk(radius: {r:?}), material: "m", velocity: ({v0:?}, 0.0))]),
    walls: List([(name: "floor", center: (0.5, 0.0), normal: (0.0, 1.0), length: 2.0, material: "wall")]),
    damping: (local: 0.0),
    time_step: Fixed({dt:?}),
    protocol: Run(steps: 100000000),
    systems: [(name: "gravity", stage: "Control", params: {{"gy": {gy:?}}})],
)"#,
        y = r - delta,
        gy = -g
    );
    let mut sim = build(&text, &Registry::default());
    let t_star = v0 / (3.0 * mu * g);
    let mut t_roll = None;
    let n = (1.5 * t_star / dt) as usize;
    for k in 1..=n {
        sim.step();
        let b = bodies(&mut sim)[0];
        // Slip velocity of the contact point: v + ωR (ω < 0 when rolling to +x).
        let slip = b.2.lin.x + b.2.ang * r;
        if t_roll.is_none() && slip <= 0.0 {
            // Velocities lag positions by half a step.
            t_roll = Some((k as f64 - 0.5) * dt);
        }
    }
    let b = bodies(&mut sim)[0];
    let t_roll = t_roll.expect("the disk never stopped slipping");
    let v_end = b.2.lin.x;
    eprintln!(
        "slide→roll: t measured {t_roll:.6} s vs v0/(3μg) = {t_star:.6} s ({:+.3} %); final v {v_end:.6} vs 2v0/3 = {:.6} ({:+.3} %); ωR/v = {:.6}",
        100.0 * (t_roll / t_star - 1.0),
        2.0 * v0 / 3.0,
        100.0 * (v_end / (2.0 * v0 / 3.0) - 1.0),
        -b.2.ang * r / v_end
    );
    assert!(
        rel(t_roll, t_star) < 0.02,
        "rolling starts at {t_roll}, expected {t_star}"
    );
    assert!(rel(v_end, 2.0 * v0 / 3.0) < 0.02, "final speed {v_end}");
    assert!(
        rel(-b.2.ang * r, v_end) < 0.01,
        "not rolling without slip: ωR = {}, v = {v_end}",
        -b.2.ang * r
    );
}

// ------------------------------------------------ 5. rolling resistance

/// Rolling resistance (PFC rrlinear, Iwashita & Oda 1998): kr = ks·R̄²,
/// |Mr| ≤ μr·R̄·Fn with R̄ = R for a wall and Fn = mg on a floor.
/// Below the cap (τ = 0.8·μr·R·mg, ramped in) the disk stays: the rolling
/// spring alone balances τ, so it turns by exactly θ = τ/kr and then stops
/// (pure rolling by θ keeps the shear spring unloaded).
/// Above the cap (τ = 1.5·μr·R·mg) the disk rolls without slipping with
/// α = (τ − μr R mg)/(I + mR²) = (τ − μr R mg)/(1.5 m R²).
/// Checked with `rolling_linear` (ks = kn/kratio) and with `hertz_mindlin`,
/// whose ks = 2(G²·3(1−ν)R̂)^(1/3)/(2−ν)·Fn^(1/3) (PFC hertz; = 8G*a,
/// Mindlin 1949) with R̂ = 2R on a wall; so θ = τ/kr also checks the
/// Mindlin shear stiffness.
#[test]
fn rolling_resistance_threshold() {
    for hertz in [false, true] {
        rolling_resistance(hertz);
    }
}

fn rolling_resistance(hertz: bool) {
    let (rho, r, kn, kratio, g, mu_r) = (2700.0, 0.01, 1e6, 2.0, 9.81, 0.2);
    let (shear, nu) = (1e8, 0.3);
    let m = disk_mass(rho, r);
    let fn_ = m * g;
    let cap = mu_r * r * fn_;
    let r_hat = 2.0 * r;
    let hn = 2.0 * shear * (2.0 * r_hat).sqrt() / (3.0 * (1.0 - nu));
    let delta = if hertz {
        (fn_ / hn).powf(2.0 / 3.0)
    } else {
        fn_ / kn
    };
    let ks = if hertz {
        2.0 * (shear * shear * 3.0 * (1.0 - nu) * r_hat).cbrt() / (2.0 - nu) * fn_.cbrt()
    } else {
        kn / kratio
    };
    let kr = ks * r * r;
    let dt = 2e-5;
    let (ramp, hold) = (0.1, 0.1);
    let name = if hertz {
        "hertz_mindlin"
    } else {
        "rolling_linear"
    };
    let run = |tz: f64| {
        let law = if hertz {
            format!(
                r#"law: "hertz_mindlin", params: {{"shear_modulus": {shear:?}, "poisson": {nu:?}, "friction": 1.0, "rolling_friction": {mu_r:?}, "normal_damping": 0.5, "shear_damping": 0.3}}"#
            )
        } else {
            format!(
                r#"law: "rolling_linear", params: {{"kn": {kn:?}, "kratio": {kratio:?}, "friction": 1.0, "rolling_friction": {mu_r:?}, "normal_damping": 0.5, "shear_damping": 0.3}}"#
            )
        };
        let text = format!(
            r#"(
    name: "rolling_resistance",
    materials: [(name: "m", density: {rho:?}), (name: "wall", density: {rho:?})],
    interactions: [(materials: ("m", "m"), {law}), (materials: ("m", "wall"), {law})],
    particles: List([(pos: (0.5, {y:?}), shape: Disk(radius: {r:?}), material: "m")]),
    walls: List([(name: "floor", center: (0.5, 0.0), normal: (0.0, 1.0), length: 2.0, material: "wall")]),
    damping: (local: 0.0),
    time_step: Fixed({dt:?}),
    protocol: Run(steps: 100000000),
    systems: [
        (name: "gravity", stage: "Control", params: {{"gy": {gy:?}}}),
        (name: "torque", stage: "Control", params: {{"tz": {tz:?}, "ramp": {ramp:?}}}),
    ],
)"#,
            y = r - delta,
            gy = -g
        );
        let mut sim = build(&text, &registry_with_torque());
        let n_ramp = (ramp / dt) as usize;
        let n_hold = (hold / dt) as usize;
        for _ in 0..n_ramp {
            sim.step();
        }
        for _ in 0..n_hold / 2 {
            sim.step();
        }
        let half = bodies(&mut sim)[0];
        for _ in n_hold / 2..n_hold {
            sim.step();
        }
        let end = bodies(&mut sim)[0];
        (half, end, n_hold as f64 * dt)
    };

    // Below the threshold.
    let tz = 0.8 * cap;
    let (half, end, _) = run(tz);
    let theta = end.1.angle;
    let creep = (end.1.angle - half.1.angle).abs();
    eprintln!(
        "rolling resistance ({name}) below cap (τ = {tz:.4e} N·m): θ {theta:.6e} rad vs τ/kr = {:.6e} ({:+.3} %); θ change over last {} s {creep:.3e} rad; ω {:.3e} rad/s",
        tz / kr,
        100.0 * (theta / (tz / kr) - 1.0),
        0.5 * hold,
        end.2.ang
    );
    assert!(
        rel(theta, tz / kr) < 0.02,
        "{name}: elastic rolling rotation {theta} vs τ/kr = {}",
        tz / kr
    );
    // The undamped rolling spring keeps a small oscillation (≈0.1 % of θ);
    // rolling would turn the disk by ≥ 0.1 rad in this time (case below).
    assert!(
        creep < 1e-2 * tz / kr,
        "{name}: still turning below the cap: {creep} rad"
    );
    assert!(
        end.2.ang.abs() < 1e-3,
        "{name}: still spinning below the cap: ω = {}",
        end.2.ang
    );

    // Above the threshold.
    let tz = 1.5 * cap;
    let (half, end, t_hold) = run(tz);
    let alpha = (end.2.ang - half.2.ang) / (0.5 * t_hold);
    let alpha_th = (tz - cap) / (1.5 * m * r * r);
    eprintln!(
        "rolling resistance ({name}) above cap (τ = {tz:.4e} N·m): α {alpha:.5} rad/s² vs (τ−μr R mg)/(1.5 m R²) = {alpha_th:.5} ({:+.3} %); θ {:.4} rad; v/(ωR) {:.5}",
        100.0 * (alpha / alpha_th - 1.0),
        end.1.angle,
        end.2.lin.x / (-end.2.ang * r)
    );
    assert!(
        end.1.angle > 0.1,
        "{name}: the disk did not roll: θ = {}",
        end.1.angle
    );
    assert!(
        rel(alpha, alpha_th) < 0.02,
        "{name}: angular acceleration {alpha} vs {alpha_th}"
    );
}

// -------------------------------------------- 6. elastic gas energy

/// Deterministic pseudo-random numbers (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An undamped, frictionless gas of 30 disks of two sizes in a box, linear
/// law: energy is conserved, so the kinetic energy at every instant without
/// contacts equals the initial one (leap-frog is symplectic: no drift), and
/// KE + Σ½kδ² stays constant at all times up to the O(dt²) leap-frog offset.
#[test]
fn elastic_gas_conserves_energy() {
    // Leap-frog's energy error per collision is O(dt²) with random sign
    // (measured max |ΔKE|/KE0 over 1e5 steps: 4.4e-3 at safety 0.2, 8.4e-4 at
    // 0.1, 1.0e-4 at 0.05), so a small step is used for a 0.1 % bound.
    let safety = 0.05;
    let mut rng = Rng(7);
    let mut parts = Vec::new();
    for i in 0..6 {
        for j in 0..5 {
            let r = if (i + j) % 2 == 0 { 0.004 } else { 0.006 };
            let x = 0.02 + 0.032 * i as f64 + 0.005 * (rng.next() - 0.5);
            let y = 0.02 + 0.04 * j as f64 + 0.005 * (rng.next() - 0.5);
            let (vx, vy) = (rng.next() - 0.5, rng.next() - 0.5);
            parts.push(format!(
                r#"(pos: ({x:?}, {y:?}), shape: Disk(radius: {r:?}), material: "m", velocity: ({vx:?}, {vy:?}), spin: {w:?})"#,
                w = 20.0 * (rng.next() - 0.5)
            ));
        }
    }
    let law = r#"law: "linear", params: {"emod": 1e7, "kratio": 2.0, "friction": 0.0}"#;
    let text = format!(
        r#"(
    name: "gas",
    materials: [(name: "m", density: 2700.0), (name: "wall", density: 2700.0)],
    interactions: [(materials: ("m", "m"), {law}), (materials: ("m", "wall"), {law})],
    particles: List([{}]),
    walls: Box((width: 0.2, height: 0.2, material: "wall")),
    damping: (local: 0.0),
    time_step: Auto(safety: {safety:?}),
    protocol: Run(steps: 100000000),
)"#,
        parts.join(",\n")
    );
    let mut sim = build(&text, &Registry::default());
    let ke = |sim: &mut Simulation| -> f64 {
        bodies(sim)
            .iter()
            .map(|b| {
                0.5 * b.3.mass * b.2.lin.length_squared() + 0.5 * b.3.inertia * b.2.ang * b.2.ang
            })
            .sum()
    };
    let ke0 = ke(&mut sim);
    let mut ke_prev = ke0;
    let mut drift = Vec::new();
    let (mut max_free, mut max_total, mut free_samples, mut contact_steps, mut wall_hits) =
        (0.0f64, 0.0f64, 0u64, 0u64, 0u64);
    let mut q = sim
        .world
        .query::<(&ContactPair, &ContactGeometry, &ContactForce)>();
    for step in 0..100_000u64 {
        sim.step();
        let (mut elastic, mut n) = (0.0, 0usize);
        for (p, g, f) in q.iter(&sim.world) {
            elastic += 0.5 * f.stiffness * g.0.overlap * g.0.overlap;
            n += 1;
            if step % 10 == 0 && matches!(p.b, Other::Wall(_)) {
                wall_hits += 1;
            }
        }
        let k = ke(&mut sim);
        if n == 0 {
            free_samples += 1;
            max_free = max_free.max(rel(k, ke0));
            if drift.len() < (step / 10000 + 1) as usize {
                drift.push(format!("{:.2e}", k / ke0 - 1.0));
            }
        } else {
            contact_steps += 1;
        }
        // Leap-frog: the overlaps of this step belong to x_n, between the
        // velocities v_{n-1/2} (before) and v_{n+1/2} (after).
        max_total = max_total.max(rel(0.5 * (k + ke_prev) + elastic, ke0));
        ke_prev = k;
    }
    eprintln!(
        "elastic gas: max |ΔKE|/KE0 at contact-free steps {max_free:.3e} ({free_samples} samples); max |Δ(KE+½kδ²)|/KE0 {max_total:.3e}; {contact_steps} sampled steps with contacts, {wall_hits} sampled wall contacts; KE at contact-free steps every 10⁴ steps, relative {drift:?}"
    );
    assert!(
        free_samples > 1000 && contact_steps > 100 && wall_hits > 10,
        "too few collisions to test anything"
    );
    assert!(
        max_free < 1e-3,
        "kinetic energy changed by {max_free} between contact-free instants"
    );
    assert!(max_total < 1e-3, "total energy changed by {max_total}");
}

// ------------------------------------------------------ 7. determinism

fn packed_scene(threads: usize, executor: &str) -> String {
    format!(
        r#"(
    name: "determinism",
    seed: 11,
    materials: [(name: "m", density: 2700.0), (name: "wall", density: 2700.0)],
    interactions: [
        (materials: ("m", "m"), law: "linear", params: {{"emod": 2e7, "kratio": 2.0, "friction": 0.2}}),
        (materials: ("m", "wall"), law: "linear", params: {{"emod": 2e7, "kratio": 2.0, "friction": 0.2}}),
    ],
    particles: Generate((
        species: [
            (shape: Disk(radius: 0.002), material: "m", mass_fraction: 0.6),
            (shape: Disk(radius: 0.003), material: "m", mass_fraction: 0.4),
        ],
        porosity: 0.18,
        expand_steps: 1500,
        equilibrium_ratio: 0.5,
    )),
    walls: Box((width: 0.08, height: 0.08, material: "wall")),
    damping: (local: 0.2),
    protocol: Run(steps: 1000),
    output: (history_every: 50, report: false),
    schedule: (threads: {threads}, executor: {executor}),
    systems: [(name: "gravity", stage: "Control", params: {{"gy": -9.81}})],
)"#
    )
}

/// History rows as bits: (step, time, phase, values).
type RowBits = (u64, u64, String, Vec<u64>);

fn run_history(threads: usize, executor: &str) -> (Vec<RowBits>, Vec<u64>, usize) {
    let mut sim = build(&packed_scene(threads, executor), &Registry::default());
    let mut max_contacts = 0;
    for _ in 0..2500 {
        sim.step();
        max_contacts = max_contacts.max(
            sim.world
                .resource::<grainbox::stages::measure::Observables>()
                .contacts,
        );
    }
    let rows = sim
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
    let state = bodies(&mut sim)
        .iter()
        .flat_map(|b| {
            [
                b.1.pos.x.to_bits(),
                b.1.pos.y.to_bits(),
                b.1.angle.to_bits(),
                b.2.ang.to_bits(),
            ]
        })
        .collect();
    (rows, state, max_contacts)
}

/// The same scene gives bit-identical history rows and final state: run
/// twice, with 1 and 2 worker threads, and with the multi-threaded executor.
#[test]
fn determinism_across_runs_threads_and_executors() {
    let (a, sa, contacts) = run_history(1, "SingleThreaded");
    eprintln!(
        "determinism: {} rows, {} particles, up to {contacts} contacts",
        a.len(),
        sa.len() / 4
    );
    assert!(
        contacts >= 200,
        "too few contacts ({contacts}) for a meaningful test"
    );
    assert!(a.len() >= 40);
    for (threads, exec) in [
        (1, "SingleThreaded"),
        (2, "SingleThreaded"),
        (2, "MultiThreaded"),
    ] {
        let (b, sb, _) = run_history(threads, exec);
        assert_eq!(
            a.len(),
            b.len(),
            "row count differs with threads={threads} {exec}"
        );
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x, y, "history row differs with threads={threads} {exec}");
        }
        assert!(
            sa == sb,
            "final state differs with threads={threads} {exec}"
        );
    }
}
