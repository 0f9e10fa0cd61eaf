//! The biaxial test (the seed study): isotropic compression with the right
//! and top walls servo-controlled to σ3 (left and bottom fixed), friction
//! set and re-equilibration, strains and rotations zeroed, then shear with
//! the top wall moving down at a constant axial strain rate while the right
//! wall holds σ3, until εs = ε1 − ε3 reaches the target.
//!
//! Strains are from wall displacements since the start of shear,
//! compression positive: ε1 = (H0 − H)/H0, ε3 = (W0 − W)/W0. Stresses follow
//! [`StressSource`] (default: as the apparatus — axial load the mean of top
//! and bottom walls, lateral load the right wall), over the current lengths.
use bevy_ecs::prelude::*;
use glam::DVec2;

use std::sync::Arc;

use super::kind::{ProtocolKind, Transition};
use super::registry::ProtocolParams;
use super::spec::{BiaxialSpec, StressSource};
use super::{Phase, ProtocolState, set_friction};
use crate::model::*;
use crate::stages::measure::Observables;

/// Walls by role and the reference state of shear.
#[derive(Clone, Debug, Default)]
pub struct BiaxialState {
    pub walls: Option<[Entity; 4]>,
    pub h0: f64,
    pub w0: f64,
    /// Axial strain rate ε̇1 (1/s) and top wall speed (m/s) during shear.
    pub axial_rate: f64,
    pub mean_diameter: f64,
    pub density: f64,
    /// (time, εs) at the previous history sample, for the inertial number.
    pub last: Option<(f64, f64)>,
    pub peak_ratio: f64,
}

const LEFT: usize = 0;
const RIGHT: usize = 1;
const BOTTOM: usize = 2;
const TOP: usize = 3;

/// The four box walls by role (left, right, bottom, top), from their names.
pub fn find_walls(world: &mut World) -> Option<[Entity; 4]> {
    let mut out = [Entity::PLACEHOLDER; 4];
    let mut found = 0;
    let mut q = world.query::<(Entity, &Wall)>();
    for (e, w) in q.iter(world) {
        let k = match w.name.as_str() {
            "left" => LEFT,
            "right" => RIGHT,
            "bottom" => BOTTOM,
            "top" => TOP,
            _ => continue,
        };
        out[k] = e;
        found += 1;
    }
    (found == 4).then_some(out)
}

/// Current width and height of the box (m).
pub fn box_size(world: &World, walls: &[Entity; 4]) -> (f64, f64) {
    let c = |k: usize| {
        world
            .get::<Wall>(walls[k])
            .map(|w| w.center)
            .unwrap_or(DVec2::ZERO)
    };
    (c(RIGHT).x - c(LEFT).x, c(TOP).y - c(BOTTOM).y)
}

/// Servo speed cap (m/s) of the isotropic phases.
pub const SERVO_MAX_SPEED: f64 = 0.05;

/// Speed cap of the lateral servo during shear: four times the lateral wall
/// speed ε̇1·W the test needs, and never below [`SERVO_MAX_SPEED`].
pub fn lateral_servo_cap(axial_rate: f64, width: f64) -> f64 {
    (4.0 * axial_rate * width).max(SERVO_MAX_SPEED)
}

fn set_drive(world: &mut World, e: Entity, d: WallDrive) {
    if let Some(mut drive) = world.get_mut::<WallDrive>(e) {
        *drive = d;
    }
}

/// The biaxial test as a protocol.
pub struct BiaxialProtocol {
    pub spec: BiaxialSpec,
}

impl BiaxialProtocol {
    pub fn new(spec: BiaxialSpec) -> Self {
        Self { spec }
    }
}

/// `Named(name: "biaxial", params: {…})`: the fields of `Biaxial((…))`
/// (`stress_source` as a word).
pub fn from_params(p: &ProtocolParams) -> Result<Arc<dyn ProtocolKind>, String> {
    let value = serde_json::to_value(p).map_err(|e| format!("protocol `biaxial`: {e}"))?;
    let spec: BiaxialSpec =
        serde_json::from_value(value).map_err(|e| format!("protocol `biaxial`: {e}"))?;
    Ok(Arc::new(BiaxialProtocol::new(spec)))
}

impl ProtocolKind for BiaxialProtocol {
    fn name(&self) -> &str {
        "biaxial"
    }
    fn phases(&self) -> Vec<Phase> {
        vec![Phase::Isotropic, Phase::Friction, Phase::Shear]
    }
    fn generation_friction(&self) -> f64 {
        self.spec.generation_friction
    }
    fn enter(&self, world: &mut World, phase: Phase) {
        let Some(walls) = box_walls(world) else {
            return;
        };
        if phase == Phase::Isotropic {
            let b = &self.spec;
            let servo = WallDrive::Servo {
                stress: b.confining_stress,
                gain: b.servo_gain,
                max_speed: SERVO_MAX_SPEED,
            };
            set_drive(world, walls[LEFT], WallDrive::Fixed);
            set_drive(world, walls[BOTTOM], WallDrive::Fixed);
            set_drive(world, walls[RIGHT], servo.clone());
            set_drive(world, walls[TOP], servo);
        }
    }
    fn step(&self, world: &mut World, phase: Phase) -> Transition {
        match box_walls(world) {
            Some(walls) => step(world, &self.spec, &walls, phase),
            None => Transition::Stay,
        }
    }
    fn measure(&self, world: &mut World) {
        measure(world, self.spec.stress_source);
    }
}

/// The box walls (found once, kept in the state), their loaded lengths set
/// to the box; none (and the run stopped) without four named walls.
pub fn box_walls(world: &mut World) -> Option<[Entity; 4]> {
    let walls = match world.resource::<ProtocolState>().biaxial.walls {
        Some(w) => w,
        None => match find_walls(world) {
            Some(w) => {
                world.resource_mut::<ProtocolState>().biaxial.walls = Some(w);
                w
            }
            None => {
                let mut c = world.resource_mut::<RunControl>();
                c.stop = Some("the protocol needs walls named left, right, bottom, top".into());
                c.failed = true;
                return None;
            }
        },
    };
    // Loaded lengths follow the box.
    let (w, h) = box_size(world, &walls);
    for (k, len) in [(LEFT, h), (RIGHT, h), (BOTTOM, w), (TOP, w)] {
        if let Some(mut l) = world.get_mut::<WallLoad>(walls[k]) {
            l.loaded_length = len;
        }
    }
    Some(walls)
}

/// A biaxial phase after its first step: whether it ends.
fn step(world: &mut World, b: &BiaxialSpec, walls: &[Entity; 4], phase: Phase) -> Transition {
    let step = world.resource::<Clock>().step;
    let steps = world.resource::<ProtocolState>().phase_steps(step);
    let obs = world.resource::<Observables>();
    let stress = |k: usize| obs.walls.get(k).map(|r| r.normal_stress).unwrap_or(0.0);
    let err_r = (stress(RIGHT) / b.confining_stress - 1.0).abs();
    let err_t = (stress(TOP) / b.confining_stress - 1.0).abs();
    let unb = obs.unbalanced_ratio;
    let settled = steps > 1000
        && err_r < b.stress_tolerance
        && err_t < b.stress_tolerance
        && unb < b.equilibrium_ratio;
    let timeout = steps > b.max_phase_steps;
    match phase {
        Phase::Isotropic if settled || timeout => {
            let why = format!(
                "σ_right/σ3 − 1 = {:.1e}, σ_top/σ3 − 1 = {:.1e}, unbalanced {unb:.1e}{}",
                err_r,
                err_t,
                if timeout { " (phase step limit)" } else { "" }
            );
            let mu = world.resource::<ProtocolState>().friction.clone();
            set_friction(world, &mu);
            Transition::Next(Phase::Friction, why)
        }
        Phase::Friction if settled || timeout => start_shear(world, b, walls, err_r, err_t, unb),
        Phase::Shear => {
            let es = world.resource::<Observables>().deviatoric_strain();
            if es >= b.target_deviatoric_strain {
                Transition::Done(format!("εs = {es:.4}"))
            } else {
                Transition::Stay
            }
        }
        _ => Transition::Stay,
    }
}

fn start_shear(
    world: &mut World,
    b: &BiaxialSpec,
    walls: &[Entity; 4],
    er: f64,
    et: f64,
    unb: f64,
) -> Transition {
    let (w, h) = box_size(world, walls);
    // Mean diameter (equivalent disks) and density for the inertial number.
    let thickness = world.resource::<Settings>().thickness;
    let mut q = world.query::<(&ShapeComp, &MassProps, &mut Rotation, &Pose)>();
    let (mut sum_d, mut sum_rho, mut n) = (0.0, 0.0, 0usize);
    for (s, m, mut rot, pose) in q.iter_mut(world) {
        sum_d += 2.0 * s.0.equivalent_radius();
        sum_rho += m.mass / (s.0.area() * thickness);
        n += 1;
        rot.cumulative = 0.0;
        rot.origin = pose.pos;
    }
    let d = sum_d / n.max(1) as f64;
    let rho = sum_rho / n.max(1) as f64;
    // ε̇s from the target inertial number I = ε̇s·d·√(ρ/p); at the critical
    // state ε̇3 ≈ −ε̇1, so ε̇1 = ε̇s/2.
    let axial_rate = match (b.strain_rate, b.inertial_number) {
        (Some(r), _) => r,
        (None, Some(i)) => 0.5 * i / (d * (rho / b.confining_stress).sqrt()),
        (None, None) => 0.01,
    };
    for e in walls {
        if let Some(mut m) = world.get_mut::<WallMotion>(*e) {
            m.displacement = DVec2::ZERO;
        }
    }
    set_drive(
        world,
        walls[TOP],
        WallDrive::Velocity(DVec2::new(0.0, -axial_rate * h)),
    );
    // The lateral servo must be able to follow the sample: at the critical
    // state the right wall moves out at about ε̇1·W (more while it dilates).
    // A cap below that saturates the servo and σ3 runs away (full box at
    // I = 1e-3: 0.1 m/s needed, σ3 reached 1.2 MPa with the 0.05 m/s cap).
    set_drive(
        world,
        walls[RIGHT],
        WallDrive::Servo {
            stress: b.confining_stress,
            gain: b.servo_gain,
            max_speed: lateral_servo_cap(axial_rate, w),
        },
    );
    let mut st = world.resource_mut::<ProtocolState>();
    st.biaxial.h0 = h;
    st.biaxial.w0 = w;
    st.biaxial.axial_rate = axial_rate;
    st.biaxial.mean_diameter = d;
    st.biaxial.density = rho;
    st.biaxial.last = None;
    Transition::Next(
        Phase::Shear,
        format!(
            "re-equilibrated with friction (σ errors {er:.1e}, {et:.1e}, unbalanced {unb:.1e}); ε̇1 = {axial_rate:.3e} 1/s, H0 = {h:.5} m, W0 = {w:.5} m"
        ),
    )
}

/// Exclusive `Measure` system: strains, principal stresses, r_m, porosity,
/// inertial number into [`Observables`]; σ1 and σ3 from `source`.
pub fn measure(world: &mut World, source: StressSource) {
    if world
        .get_resource::<ProtocolState>()
        .is_some_and(|s| s.biaxial.walls.is_none())
    {
        let found = find_walls(world);
        world.resource_mut::<ProtocolState>().biaxial.walls = found;
    }
    let Some(st) = world.get_resource::<ProtocolState>() else {
        return;
    };
    let phase = st.phase;
    let phase_name = st.phase_name();
    let Some(walls) = st.biaxial.walls else {
        world.resource_mut::<Observables>().phase = phase_name;
        return;
    };
    let bx = st.biaxial.clone();
    let (w, h) = box_size(world, &walls);
    let mut q = world.query::<(&ShapeComp, &Rotation)>();
    let (mut area, mut rot, mut n) = (0.0, 0.0, 0usize);
    for (s, r) in q.iter(world) {
        area += s.0.area();
        rot += r.cumulative.abs();
        n += 1;
    }
    let time = world.resource::<Clock>().time;
    let every = world
        .get_resource::<crate::stages::measure::HistoryWriter>()
        .map(|h| h.every)
        .unwrap_or(100);
    let sampled = world.resource::<Clock>().step.is_multiple_of(every);
    let mut obs = world.resource_mut::<Observables>();
    obs.phase = phase_name;
    let sn = |k: usize| obs.walls.get(k).map(|r| r.normal_stress).unwrap_or(0.0);
    let (axial, lateral) = match source {
        StressSource::Apparatus => (0.5 * (sn(TOP) + sn(BOTTOM)), sn(RIGHT)),
        StressSource::MovingWalls => (sn(TOP), sn(RIGHT)),
        StressSource::AllWalls => (0.5 * (sn(TOP) + sn(BOTTOM)), 0.5 * (sn(LEFT) + sn(RIGHT))),
    };
    obs.sigma1 = axial;
    obs.sigma3 = lateral;
    obs.porosity = 1.0 - area / (w * h);
    if (phase == Phase::Shear || phase == Phase::Done) && bx.h0 > 0.0 && bx.w0 > 0.0 {
        obs.axial_strain = (bx.h0 - h) / bx.h0;
        obs.lateral_strain = (bx.w0 - w) / bx.w0;
        obs.rm_deg = (rot / n.max(1) as f64).to_degrees();
        let es = obs.deviatoric_strain();
        if sampled {
            if let Some((t0, e0)) = bx.last
                && time > t0
            {
                let rate = (es - e0) / (time - t0);
                let p = 0.5 * (obs.sigma1 + obs.sigma3);
                if p > 0.0 {
                    obs.inertial_number = rate.abs() * bx.mean_diameter * (bx.density / p).sqrt();
                }
            }
            let ratio = obs.stress_ratio();
            let mut st = world.resource_mut::<ProtocolState>();
            st.biaxial.last = Some((time, es));
            st.biaxial.peak_ratio = st.biaxial.peak_ratio.max(ratio);
        }
    } else {
        obs.axial_strain = 0.0;
        obs.lateral_strain = 0.0;
        obs.rm_deg = 0.0;
    }
}
