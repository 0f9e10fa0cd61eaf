//! A downstream `grainbox` binary with its own protocol: cyclic biaxial
//! loading. Every subcommand (`run`, `run --resume`, `check`, `list`,
//! `report`, `diagnose`, `sweep`) knows `cyclic_biaxial`.
//!
//! After generation and settling the sample is compressed isotropically to
//! `confining_stress` (right and top walls servo-controlled, left and bottom
//! fixed); then the top wall moves down at `strain_rate`·H0 until the axial
//! strain reaches `amplitude`, back up until it is zero again, `cycles`
//! times, while the right wall holds σ3.
//!
//! ```text
//! cargo run --release --example custom_protocol -- list
//! cargo run --release --example custom_protocol -- run examples/scenes/cyclic_biaxial.ron --out runs/cyclic
//! ```
use std::process::ExitCode;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use glam::DVec2;
use serde::{Deserialize, Serialize};

use grainbox::model::{Clock, WallDrive};
use grainbox::protocol::biaxial::{SERVO_MAX_SPEED, box_size, box_walls, measure};
use grainbox::protocol::registry::ParamReader;
use grainbox::protocol::{
    Phase, ProtocolKind, ProtocolParams, ProtocolState, StressSource, Transition,
};
use grainbox::registry::Registry;
use grainbox::stages::measure::Observables;

/// Cyclic biaxial loading.
struct CyclicBiaxial {
    confining_stress: f64,
    amplitude: f64,
    strain_rate: f64,
    cycles: u64,
}

/// Its state: H0 at the start of cycling and the half-cycles done.
#[derive(Resource, Default, Serialize, Deserialize)]
struct CyclicState {
    h0: f64,
    half_cycles: u64,
}

const ISOTROPIC: Phase = Phase::Custom(0);
const LOADING: Phase = Phase::Custom(1);
const UNLOADING: Phase = Phase::Custom(2);

fn set_drive(world: &mut World, e: Entity, d: WallDrive) {
    if let Some(mut drive) = world.get_mut::<WallDrive>(e) {
        *drive = d;
    }
}

impl ProtocolKind for CyclicBiaxial {
    fn name(&self) -> &str {
        "cyclic_biaxial"
    }
    fn phases(&self) -> Vec<Phase> {
        vec![ISOTROPIC, LOADING, UNLOADING]
    }
    fn phase_name(&self, phase: Phase) -> String {
        match phase {
            ISOTROPIC => "isotropic".into(),
            LOADING => "loading".into(),
            UNLOADING => "unloading".into(),
            p => p.name().into(),
        }
    }
    fn install(&self, world: &mut World) {
        world.insert_resource(CyclicState::default());
    }
    fn enter(&self, world: &mut World, phase: Phase) {
        let Some([left, right, bottom, top]) = box_walls(world) else {
            return;
        };
        let servo = WallDrive::Servo {
            stress: self.confining_stress,
            gain: 0.5,
            max_speed: SERVO_MAX_SPEED,
        };
        let (_, h) = box_size(world, &[left, right, bottom, top]);
        let mut st = world.resource_mut::<CyclicState>();
        if phase == LOADING && st.half_cycles == 0 {
            st.h0 = h;
        }
        let v = self.strain_rate * st.h0;
        set_drive(world, left, WallDrive::Fixed);
        set_drive(world, bottom, WallDrive::Fixed);
        set_drive(world, right, servo.clone());
        let top_drive = match phase {
            LOADING => WallDrive::Velocity(DVec2::new(0.0, -v)),
            UNLOADING => WallDrive::Velocity(DVec2::new(0.0, v)),
            _ => servo,
        };
        set_drive(world, top, top_drive);
    }
    fn step(&self, world: &mut World, phase: Phase) -> Transition {
        let step = world.resource::<Clock>().step;
        let steps = world.resource::<ProtocolState>().phase_steps(step);
        let obs = world.resource::<Observables>();
        let e1 = obs.axial_strain;
        let (sr, unb) = (obs.sigma3 / self.confining_stress, obs.unbalanced_ratio);
        let mut st = world.resource_mut::<CyclicState>();
        match phase {
            ISOTROPIC if steps > 1000 && (sr - 1.0).abs() < 0.01 && unb < 1e-3 => {
                Transition::Next(LOADING, format!("isotropic at σ3 (unbalanced {unb:.1e})"))
            }
            LOADING if e1 >= self.amplitude => {
                st.half_cycles += 1;
                Transition::Next(UNLOADING, format!("ε1 = {e1:.4}"))
            }
            UNLOADING if e1 <= 0.0 => {
                st.half_cycles += 1;
                if st.half_cycles >= 2 * self.cycles {
                    Transition::Done(format!("{} cycles", self.cycles))
                } else {
                    Transition::Next(LOADING, format!("ε1 = {e1:.4}"))
                }
            }
            _ => Transition::Stay,
        }
    }
    fn measure(&self, world: &mut World) {
        measure(world, StressSource::Apparatus);
        let Some(walls) = world.resource::<ProtocolState>().biaxial.walls else {
            return;
        };
        let (_, h) = box_size(world, &walls);
        let h0 = world.resource::<CyclicState>().h0;
        if h0 > 0.0 {
            world.resource_mut::<Observables>().axial_strain = (h0 - h) / h0;
        }
    }
    fn summary(&self, world: &World) -> serde_json::Map<String, serde_json::Value> {
        let st = world.resource::<CyclicState>();
        let mut m = serde_json::Map::new();
        m.insert("half_cycles".into(), st.half_cycles.into());
        m
    }
    fn save_state(&self, world: &World) -> Vec<u8> {
        postcard::to_allocvec(world.resource::<CyclicState>()).unwrap_or_default()
    }
    fn load_state(&self, world: &mut World, bytes: &[u8]) -> Result<(), String> {
        let st: CyclicState = postcard::from_bytes(bytes).map_err(|e| e.to_string())?;
        world.insert_resource(st);
        Ok(())
    }
}

fn cyclic(p: &ProtocolParams) -> Result<Arc<dyn ProtocolKind>, String> {
    let known = ["confining_stress", "amplitude", "strain_rate", "cycles"];
    let r = ParamReader::new("cyclic_biaxial", p, &known)?;
    let c = CyclicBiaxial {
        confining_stress: r.required("confining_stress")?,
        amplitude: r.number("amplitude", 0.01)?,
        strain_rate: r.number("strain_rate", 0.5)?,
        cycles: r.number("cycles", 2.0)? as u64,
    };
    let ok = |x: f64| x.is_finite() && x > 0.0;
    if !(ok(c.confining_stress) && ok(c.amplitude) && ok(c.strain_rate)) || c.cycles == 0 {
        return Err("protocol `cyclic_biaxial`: confining_stress, amplitude, strain_rate and cycles must be positive".into());
    }
    Ok(Arc::new(c))
}

fn main() -> ExitCode {
    let mut registry = Registry::default();
    registry.protocols.register("cyclic_biaxial", cyclic);
    grainbox::cli::main_with(registry)
}
