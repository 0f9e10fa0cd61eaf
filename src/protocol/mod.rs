//! Protocols: what a run does, as phases of a state machine run in the
//! `Control` stage. Generation (radius expansion, then settling) and `Run`
//! (a number of steps or a duration) are built in; after settling, a
//! [`kind::ProtocolKind`] takes over: the biaxial test (isotropic →
//! friction → shear), the oedometer, or one a user registers in
//! [`registry::ProtocolRegistry`].

pub mod biaxial;
pub mod kind;
pub mod oedometer;
pub mod registry;
pub mod rng;
pub mod spec;
pub mod tracks;

use bevy_ecs::prelude::*;

use crate::law::Interactions;
use crate::model::*;
use crate::shape::Shape;
use crate::stages::control::{ActiveControl, ControlDriver};
pub use kind::{ProtocolHandle, ProtocolKind, Transition};
pub use registry::{ParamValue, ProtocolParams, ProtocolRegistry};
pub use spec::{BiaxialSpec, Protocol, StressSource};

/// A protocol phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Radius expansion (walls fixed, friction at its generation value).
    Generate,
    /// Cycling after expansion until equilibrium.
    Settle,
    /// Servo walls to σ1 = σ3 = target.
    Isotropic,
    /// Friction set to its value, re-equilibration under the servo.
    Friction,
    /// Strain-controlled shear.
    Shear,
    /// A plain run.
    Run,
    Done,
    /// The k-th own phase of a registered protocol (named by it).
    Custom(u8),
}

impl Phase {
    pub fn name(self) -> &'static str {
        match self {
            Phase::Generate => "generate",
            Phase::Settle => "settle",
            Phase::Isotropic => "isotropic",
            Phase::Friction => "friction",
            Phase::Shear => "shear",
            Phase::Run => "run",
            Phase::Done => "done",
            Phase::Custom(_) => "custom",
        }
    }
}

/// Below this coordination (contacts per particle, walls included) the
/// settle phase ends at once: the sample is not jammed.
pub const LOOSE_COORDINATION: f64 = 1.0;

/// How radii grow during generation (from the scene's generation spec).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpansionPlan {
    /// Radii at placement, as a fraction of the final ones.
    pub initial_scale: f64,
    /// Steps over which radii grow to full size.
    pub expand_steps: u64,
    /// Equilibrium when the unbalanced-force ratio is below this.
    pub equilibrium_ratio: f64,
}

/// Radius expansion progress.
#[derive(Clone, Debug)]
pub struct Expansion {
    pub spec: ExpansionPlan,
    /// Full-size shape and density of each particle, by index.
    pub full: Vec<(Shape, f64)>,
    pub scale: f64,
    pub steps_done: u64,
}

/// State of the protocol.
#[derive(Resource, Clone, Debug)]
pub struct ProtocolState {
    pub protocol: Protocol,
    /// The experiment after settling (none for `Run`).
    pub kind: Option<ProtocolHandle>,
    pub phase: Phase,
    pub phase_start: u64,
    pub expansion: Option<Expansion>,
    /// Friction of each law as the scene gives it (restored after
    /// generation).
    pub friction: Vec<f64>,
    pub biaxial: biaxial::BiaxialState,
    /// Whether the current phase's entry actions have run.
    pub entered: bool,
    /// Messages of phase changes (step, text), for the log and the summary.
    pub log: Vec<(u64, String)>,
}

impl ProtocolState {
    pub fn new(
        protocol: Protocol,
        kind: Option<ProtocolHandle>,
        expansion: Option<Expansion>,
        friction: Vec<f64>,
    ) -> Self {
        let phase = if expansion.is_some() {
            Phase::Generate
        } else {
            first_phase(&kind)
        };
        Self {
            protocol,
            kind,
            phase,
            phase_start: 0,
            expansion,
            friction,
            biaxial: Default::default(),
            entered: false,
            log: Vec::new(),
        }
    }

    /// The name of `phase` (a protocol names its own phases).
    pub fn name_of(&self, phase: Phase) -> String {
        match (&self.kind, phase) {
            (Some(k), Phase::Custom(_)) => k.0.phase_name(phase),
            _ => phase.name().to_string(),
        }
    }

    /// The name of the current phase.
    pub fn phase_name(&self) -> String {
        self.name_of(self.phase)
    }

    /// The registered name of the protocol after settling, if any.
    pub fn kind_name(&self) -> Option<&str> {
        self.kind.as_ref().map(|k| k.0.name())
    }

    pub fn set_phase(&mut self, phase: Phase, step: u64, why: String) {
        let text = format!(
            "{} → {}: {why}",
            self.name_of(self.phase),
            self.name_of(phase)
        );
        self.log.push((step, text));
        self.phase = phase;
        self.phase_start = step;
        self.entered = false;
    }

    pub fn phase_steps(&self, step: u64) -> u64 {
        step - self.phase_start
    }
}

/// The phase after settling: the protocol's first, or `Run`.
fn first_phase(kind: &Option<ProtocolHandle>) -> Phase {
    kind.as_ref()
        .and_then(|k| k.0.phases().first().copied())
        .unwrap_or(Phase::Run)
}

/// Set every law's friction (generation runs frictionless).
pub fn set_friction(world: &mut World, values: &[f64]) {
    let mut inter = world.resource_mut::<Interactions>();
    for (law, &mu) in inter.laws.iter_mut().zip(values) {
        law.set_friction(mu);
    }
}

/// Apply the expansion scale to every particle's shape and mass.
pub fn apply_scale(world: &mut World, full: &[(Shape, f64)], scale: f64) {
    let thickness = world.resource::<Settings>().thickness;
    let mut q = world.query::<(&Particle, &mut ShapeComp, &mut MassProps)>();
    for (p, mut s, mut m) in q.iter_mut(world) {
        let (shape, density) = &full[p.index as usize];
        s.0 = shape.scaled(scale);
        *m = MassProps::of(&s.0, *density, thickness);
    }
}

/// Exclusive `Control` system: advances the protocol's state machine.
pub fn protocol_control(world: &mut World) {
    let Some(state) = world.get_resource::<ProtocolState>() else {
        return;
    };
    let phase = state.phase;
    match phase {
        Phase::Generate => generate_step(world),
        Phase::Settle => {
            let st = world.resource::<ProtocolState>();
            let (ratio, limit) = match &st.expansion {
                Some(e) => (e.spec.equilibrium_ratio, 200_000),
                None => (1e-3, 200_000),
            };
            let step = world.resource::<Clock>().step;
            let steps = st.phase_steps(step);
            let obs = world.resource::<crate::stages::measure::Observables>();
            let (unb, z) = (obs.unbalanced_ratio, obs.coordination);
            // A loose sample (a gas of particles that barely touch, e.g. hexagons
            // grown to a porosity they cannot jam at) has nothing to settle: its
            // unbalanced ratio stays high for as long as it rattles. The servo of
            // the next phase compresses it instead.
            let loose = steps > 2000 && z < LOOSE_COORDINATION;
            if (steps > 200 && unb < ratio) || loose || steps > limit {
                let next = first_phase(&st.kind);
                let why = if loose && unb >= ratio {
                    format!(
                        "loose sample (coordination {z:.2} < {LOOSE_COORDINATION}) after {steps} steps: compressed by the next phase"
                    )
                } else {
                    format!("unbalanced-force ratio {unb:.2e} after {steps} steps")
                };
                world
                    .resource_mut::<ProtocolState>()
                    .set_phase(next, step, why);
            }
        }
        Phase::Run => {
            let (clock, st) = (
                *world.resource::<Clock>(),
                world.resource::<ProtocolState>(),
            );
            if let Protocol::Run { steps, duration } = st.protocol {
                // This step is the (n+1)-th of the phase: stop after it.
                let n = st.phase_steps(clock.step) + 1;
                let t = n as f64 * clock.dt;
                if steps.is_some_and(|s| n >= s)
                    || duration.is_some_and(|d| t >= d - 0.5 * clock.dt)
                {
                    world.resource_mut::<ProtocolState>().set_phase(
                        Phase::Done,
                        clock.step,
                        "run length reached".into(),
                    );
                    world.resource_mut::<RunControl>().stop = Some("done".into());
                }
            }
        }
        Phase::Isotropic | Phase::Friction | Phase::Shear | Phase::Custom(_) => {
            kind_control(world, phase)
        }
        Phase::Done => {
            world
                .resource_mut::<RunControl>()
                .stop
                .get_or_insert_with(|| "done".into());
        }
    }
}

/// A protocol phase: `enter` on its first step, `step` on the others.
fn kind_control(world: &mut World, phase: Phase) {
    let st = world.resource::<ProtocolState>();
    let Some(kind) = st.kind.clone() else {
        return;
    };
    if !st.entered {
        world.resource_mut::<ProtocolState>().entered = true;
        kind.0.enter(world, phase);
        return;
    }
    let step = world.resource::<Clock>().step;
    match kind.0.step(world, phase) {
        Transition::Stay => {}
        Transition::Next(next, why) => {
            world
                .resource_mut::<ProtocolState>()
                .set_phase(next, step, why);
        }
        Transition::Done(why) => {
            world
                .resource_mut::<ProtocolState>()
                .set_phase(Phase::Done, step, why);
            world.resource_mut::<RunControl>().stop = Some("done".into());
        }
    }
}

fn generate_step(world: &mut World) {
    let step = world.resource::<Clock>().step;
    // The full-size shapes are moved out for the step rather than cloned
    // with the state: a clone per step of every polygon was most of a
    // hexagon generation step.
    let full = match world.resource_mut::<ProtocolState>().expansion.as_mut() {
        Some(e) => std::mem::take(&mut e.full),
        None => return,
    };
    let mut st = world.resource::<ProtocolState>().clone();
    let exp = st
        .expansion
        .as_mut()
        .expect("the expansion was there a moment ago");
    if exp.steps_done == 0 {
        let gen_mu = st
            .kind
            .as_ref()
            .map(|k| k.0.generation_friction())
            .unwrap_or(0.0);
        let n = st.friction.len();
        set_friction(world, &vec![gen_mu; n]);
        apply_scale(world, &full, exp.scale);
    }
    exp.steps_done += 1;
    let s0 = exp.spec.initial_scale;
    let total = exp.spec.expand_steps.max(1);
    // Grow every 10 steps (each growth rebuilds the Verlet list).
    if exp.steps_done.is_multiple_of(10) || exp.steps_done >= total {
        let f = (exp.steps_done as f64 / total as f64).min(1.0);
        exp.scale = s0 + (1.0 - s0) * f;
        apply_scale(world, &full, exp.scale);
    }
    exp.full = full;
    let finished = exp.steps_done >= total;
    if finished {
        st.set_phase(Phase::Settle, step, "particles at full size".into());
    }
    world.insert_resource(st);
}

/// The protocol state machine as the `Control` stage's driver.
pub struct StateMachine;

impl ControlDriver for StateMachine {
    fn control(&self, world: &mut World) {
        protocol_control(world);
    }
    fn measure(&self, world: &mut World) {
        let kind = world
            .get_resource::<ProtocolState>()
            .and_then(|s| s.kind.clone());
        match kind {
            Some(k) => k.0.measure(world),
            None => biaxial::measure(world, StressSource::Apparatus),
        }
        world
            .run_system_cached(tracks::record_tracks)
            .expect("record_tracks runs on the world it was built for");
    }
}

/// Put the protocol's state into the world and make its state machine the
/// `Control` stage's driver.
pub fn install(world: &mut World, state: ProtocolState) {
    if let Some(k) = state.kind.clone() {
        k.0.install(world);
    }
    world.insert_resource(state);
    world.insert_resource(ActiveControl(std::sync::Arc::new(StateMachine)));
}
