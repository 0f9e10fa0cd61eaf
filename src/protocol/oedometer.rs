//! The oedometer (K0) test: optionally an isotropic compression first
//! (right and top walls servo-controlled to `isotropic_stress`, so that
//! loading starts from a known low stress rather than from the state the
//! generation left); then left, right and bottom walls fixed, the top
//! wall servo-controlled to each σ1 of a list of stages in turn, each held
//! until equilibrium (top stress within tolerance of its target and the
//! unbalanced-force ratio below `equilibrium_ratio`, after `min_stage_steps`
//! steps). At the end of a stage it records σ1 (mean of top and bottom), σ3
//! (mean of left and right), K0 = σ3/σ1, porosity, void ratio and axial
//! strain into `stages.csv` and `summary.json`.
use std::fmt::Write as _;
use std::path::Path;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use super::biaxial::{SERVO_MAX_SPEED, box_size, box_walls};
use super::kind::{ProtocolKind, Transition};
use super::registry::{ParamReader, ProtocolParams};
use super::spec::{DEFAULT_SERVO_GAIN, StressSource};
use super::{Phase, ProtocolState, set_friction};
use crate::model::*;
use crate::stages::measure::Observables;

const LEFT: usize = 0;
const RIGHT: usize = 1;
const BOTTOM: usize = 2;
const TOP: usize = 3;

/// The parameters of `Named(name: "oedometer", params: {…})`.
#[derive(Clone, Debug, PartialEq)]
pub struct OedometerSpec {
    /// σ1 of each stage (Pa), in order.
    pub stages: Vec<f64>,
    /// Isotropic stress (Pa) of a first phase before the stages; none: the
    /// stages start from the state after settling.
    pub isotropic_stress: Option<f64>,
    pub generation_friction: f64,
    pub servo_gain: f64,
    /// Top wall speed cap (m/s).
    pub max_speed: f64,
    /// Relative tolerance on σ_top/σ1 − 1 for a stage's equilibrium.
    pub stress_tolerance: f64,
    pub equilibrium_ratio: f64,
    pub min_stage_steps: u64,
    /// A stage ends unsettled after this many steps.
    pub max_stage_steps: u64,
}

const KNOWN: &[&str] = &[
    "stages",
    "isotropic_stress",
    "generation_friction",
    "servo_gain",
    "max_speed",
    "stress_tolerance",
    "equilibrium_ratio",
    "min_stage_steps",
    "max_stage_steps",
];

/// The factory of the registry.
pub fn from_params(p: &ProtocolParams) -> Result<Arc<dyn ProtocolKind>, String> {
    Ok(Arc::new(Oedometer::new(parse(p)?)))
}

fn parse(p: &ProtocolParams) -> Result<OedometerSpec, String> {
    let r = ParamReader::new("oedometer", p, KNOWN)?;
    let spec = OedometerSpec {
        stages: r.list("stages")?,
        isotropic_stress: Some(r.number("isotropic_stress", 0.0)?).filter(|p| *p != 0.0),
        generation_friction: r.number("generation_friction", 0.0)?,
        servo_gain: r.number("servo_gain", DEFAULT_SERVO_GAIN)?,
        max_speed: r.number("max_speed", SERVO_MAX_SPEED)?,
        stress_tolerance: r.number("stress_tolerance", 0.01)?,
        equilibrium_ratio: r.number("equilibrium_ratio", 1e-3)?,
        min_stage_steps: count(&r, "min_stage_steps", 1000.0)?,
        max_stage_steps: count(&r, "max_stage_steps", 200_000.0)?,
    };
    let bad = |what: &str| Err(format!("protocol `oedometer`: {what}"));
    if spec.stages.is_empty() || spec.stages.len() > 200 {
        return bad("`stages` needs 1 to 200 values of σ1 (Pa)");
    }
    if spec.stages.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
        return bad("every stage's σ1 must be a positive number (Pa)");
    }
    if !(spec.servo_gain > 0.0 && spec.servo_gain <= 1.0) {
        return bad("`servo_gain` must be in (0, 1]");
    }
    let positive = [
        ("max_speed", spec.max_speed),
        ("stress_tolerance", spec.stress_tolerance),
        ("equilibrium_ratio", spec.equilibrium_ratio),
    ];
    for (name, v) in positive {
        if !(v.is_finite() && v > 0.0) {
            return bad(&format!("`{name}` must be a positive number"));
        }
    }
    if spec
        .isotropic_stress
        .is_some_and(|p| !(p.is_finite() && p > 0.0))
    {
        return bad("`isotropic_stress` must be a positive number (Pa)");
    }
    if spec.generation_friction.is_nan() || spec.generation_friction < 0.0 {
        return bad("`generation_friction` must be ≥ 0");
    }
    Ok(spec)
}

fn count(r: &ParamReader, key: &str, default: f64) -> Result<u64, String> {
    let v = r.number(key, default)?;
    if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 1e15 {
        Ok(v as u64)
    } else {
        Err(format!(
            "protocol `oedometer`: `{key}` must be a whole number of steps"
        ))
    }
}

/// One stage's result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StageRow {
    pub stage: usize,
    pub target: f64,
    pub step: u64,
    pub sigma1: f64,
    pub sigma3: f64,
    pub k0: f64,
    pub porosity: f64,
    pub void_ratio: f64,
    pub axial_strain: f64,
    /// Whether the stage reached equilibrium (else: its step limit).
    pub settled: bool,
}

/// The oedometer's state: the box at the start of loading and the stages
/// done.
#[derive(Resource, Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OedometerState {
    pub h0: f64,
    pub w0: f64,
    pub rows: Vec<StageRow>,
}

/// The oedometer protocol.
pub struct Oedometer {
    pub spec: OedometerSpec,
}

impl Oedometer {
    pub fn new(spec: OedometerSpec) -> Self {
        Self { spec }
    }

    /// The isotropic phase ends when the right and top walls carry `p`
    /// within tolerance at equilibrium.
    fn isotropic_step(&self, world: &World, p: f64) -> Transition {
        let step = world.resource::<Clock>().step;
        let steps = world.resource::<ProtocolState>().phase_steps(step);
        let obs = world.resource::<Observables>();
        let err = |k: usize| {
            let s = obs.walls.get(k).map(|r| r.normal_stress).unwrap_or(0.0);
            (s / p - 1.0).abs()
        };
        let (er, et, unb) = (err(RIGHT), err(TOP), obs.unbalanced_ratio);
        let tol = self.spec.stress_tolerance;
        let settled = steps > self.spec.min_stage_steps
            && er < tol
            && et < tol
            && unb < self.spec.equilibrium_ratio;
        if settled || steps > self.spec.max_stage_steps {
            Transition::Next(
                Phase::Custom(0),
                format!("σ_right/p − 1 = {er:.1e}, σ_top/p − 1 = {et:.1e}, unbalanced {unb:.1e}"),
            )
        } else {
            Transition::Stay
        }
    }

    fn stage_of(&self, phase: Phase) -> usize {
        match phase {
            Phase::Custom(k) => (k as usize).min(self.spec.stages.len() - 1),
            _ => 0,
        }
    }
}

/// The columns of `stages.csv`.
pub const STAGE_COLUMNS: &str =
    "stage,target_sigma1,step,sigma1,sigma3,k0,porosity,void_ratio,axial_strain,settled";

impl ProtocolKind for Oedometer {
    fn name(&self) -> &str {
        "oedometer"
    }
    fn phases(&self) -> Vec<Phase> {
        let iso = self.spec.isotropic_stress.map(|_| Phase::Isotropic);
        iso.into_iter()
            .chain((0..self.spec.stages.len()).map(|k| Phase::Custom(k as u8)))
            .collect()
    }
    fn phase_name(&self, phase: Phase) -> String {
        match phase {
            Phase::Custom(k) => format!("stage{}", k as usize + 1),
            p => p.name().to_string(),
        }
    }
    fn generation_friction(&self) -> f64 {
        self.spec.generation_friction
    }
    fn install(&self, world: &mut World) {
        world.insert_resource(OedometerState::default());
    }
    fn enter(&self, world: &mut World, phase: Phase) {
        let Some(walls) = box_walls(world) else {
            return;
        };
        if let (Phase::Isotropic, Some(p)) = (phase, self.spec.isotropic_stress) {
            let servo = WallDrive::Servo {
                stress: p,
                gain: self.spec.servo_gain,
                max_speed: self.spec.max_speed,
            };
            set_drive(world, walls[LEFT], WallDrive::Fixed);
            set_drive(world, walls[BOTTOM], WallDrive::Fixed);
            set_drive(world, walls[RIGHT], servo.clone());
            set_drive(world, walls[TOP], servo);
            return;
        }
        let k = self.stage_of(phase);
        if k == 0 {
            let (w, h) = box_size(world, &walls);
            let mut st = world.resource_mut::<OedometerState>();
            st.h0 = h;
            st.w0 = w;
            // Friction at its value from the first stage on.
            let mu = world.resource::<ProtocolState>().friction.clone();
            set_friction(world, &mu);
        }
        for side in [LEFT, RIGHT, BOTTOM] {
            set_drive(world, walls[side], WallDrive::Fixed);
        }
        let servo = WallDrive::Servo {
            stress: self.spec.stages[k],
            gain: self.spec.servo_gain,
            max_speed: self.spec.max_speed,
        };
        set_drive(world, walls[TOP], servo);
    }
    fn step(&self, world: &mut World, phase: Phase) -> Transition {
        if box_walls(world).is_none() {
            return Transition::Stay;
        }
        if let (Phase::Isotropic, Some(p)) = (phase, self.spec.isotropic_stress) {
            return self.isotropic_step(world, p);
        }
        let k = self.stage_of(phase);
        let target = self.spec.stages[k];
        let step = world.resource::<Clock>().step;
        let steps = world.resource::<ProtocolState>().phase_steps(step);
        let obs = world.resource::<Observables>();
        let top = obs.walls.get(TOP).map(|r| r.normal_stress).unwrap_or(0.0);
        let err = (top / target - 1.0).abs();
        let unb = obs.unbalanced_ratio;
        let settled = steps > self.spec.min_stage_steps
            && err < self.spec.stress_tolerance
            && unb < self.spec.equilibrium_ratio;
        if !settled && steps <= self.spec.max_stage_steps {
            return Transition::Stay;
        }
        let row = stage_row(obs, k, target, step, settled);
        let why = format!(
            "σ1 = {:.4e} Pa, σ3 = {:.4e} Pa, K0 = {:.4}, e = {:.4}, unbalanced {unb:.1e}{}",
            row.sigma1,
            row.sigma3,
            row.k0,
            row.void_ratio,
            if settled { "" } else { " (stage step limit)" }
        );
        world.resource_mut::<OedometerState>().rows.push(row);
        if k + 1 < self.spec.stages.len() {
            Transition::Next(Phase::Custom((k + 1) as u8), why)
        } else {
            Transition::Done(why)
        }
    }
    fn measure(&self, world: &mut World) {
        super::biaxial::measure(world, StressSource::AllWalls);
        let Some(walls) = world.resource::<ProtocolState>().biaxial.walls else {
            return;
        };
        let (_, h) = box_size(world, &walls);
        let h0 = world.resource::<OedometerState>().h0;
        if h0 > 0.0 {
            world.resource_mut::<Observables>().axial_strain = (h0 - h) / h0;
        }
    }
    fn summary(&self, world: &World) -> serde_json::Map<String, serde_json::Value> {
        let st = world.resource::<OedometerState>();
        let mut m = serde_json::Map::new();
        let rows = serde_json::to_value(&st.rows).unwrap_or_default();
        m.insert("oedometer_stages".into(), rows);
        if let Some(last) = st.rows.last() {
            m.insert("k0_final".into(), finite(last.k0));
            m.insert("void_ratio_final".into(), finite(last.void_ratio));
        }
        m
    }
    fn write_outputs(&self, world: &World, dir: &Path) -> Result<(), String> {
        let st = world.resource::<OedometerState>();
        let path = dir.join("stages.csv");
        std::fs::write(&path, stages_csv(&st.rows))
            .map_err(|e| format!("cannot write {}: {e}", path.display()))
    }
    fn save_state(&self, world: &World) -> Vec<u8> {
        let st = world.resource::<OedometerState>();
        postcard::to_allocvec(st).unwrap_or_default()
    }
    fn load_state(&self, world: &mut World, bytes: &[u8]) -> Result<(), String> {
        let st: OedometerState =
            postcard::from_bytes(bytes).map_err(|e| format!("the oedometer's saved state: {e}"))?;
        world.insert_resource(st);
        Ok(())
    }
}

fn finite(x: f64) -> serde_json::Value {
    if x.is_finite() {
        serde_json::json!(x)
    } else {
        serde_json::Value::Null
    }
}

fn set_drive(world: &mut World, e: Entity, d: WallDrive) {
    if let Some(mut drive) = world.get_mut::<WallDrive>(e) {
        *drive = d;
    }
}

fn stage_row(obs: &Observables, k: usize, target: f64, step: u64, settled: bool) -> StageRow {
    let n = obs.porosity;
    StageRow {
        stage: k + 1,
        target,
        step,
        sigma1: obs.sigma1,
        sigma3: obs.sigma3,
        k0: obs.sigma3 / obs.sigma1,
        porosity: n,
        void_ratio: n / (1.0 - n),
        axial_strain: obs.axial_strain,
        settled,
    }
}

/// `stages.csv`: a header and one row per stage done.
pub fn stages_csv(rows: &[StageRow]) -> String {
    let mut s = format!("{STAGE_COLUMNS}\n");
    for r in rows {
        let _ = writeln!(
            s,
            "{},{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{}",
            r.stage,
            r.target,
            r.step,
            r.sigma1,
            r.sigma3,
            r.k0,
            r.porosity,
            r.void_ratio,
            r.axial_strain,
            u8::from(r.settled)
        );
    }
    s
}
