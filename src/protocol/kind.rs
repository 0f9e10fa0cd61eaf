//! The protocol trait: what an experiment does after generation, as phases
//! run in the `Control` stage. Biaxial and oedometer are implementations;
//! users register their own in [`super::registry::ProtocolRegistry`].
use std::path::Path;
use std::sync::Arc;

use bevy_ecs::prelude::*;

use super::Phase;

/// What a protocol's step asks for.
#[derive(Clone, Debug, PartialEq)]
pub enum Transition {
    /// Stay in the current phase.
    Stay,
    /// Go to another phase (its `enter` runs on the next step), with the
    /// reason for the log.
    Next(Phase, String),
    /// The experiment is over.
    Done(String),
}

/// An experiment, driven by the protocol's state machine after radius
/// expansion and settling (or at once for a scene with given particles).
///
/// Calls, all with the whole world: [`ProtocolKind::install`] once when the
/// simulation is built; in `Control`, the first step of a phase calls
/// [`ProtocolKind::enter`] and every later step [`ProtocolKind::step`]; on
/// sampled steps in `Measure`, [`ProtocolKind::measure`]. The protocol keeps
/// its state in resources of its own and hands it to checkpoints as bytes.
pub trait ProtocolKind: Send + Sync + 'static {
    /// The registered name.
    fn name(&self) -> &str;
    /// Phases in order; the first is entered after settling. Own phases of
    /// a protocol are `Phase::Custom(k)`.
    fn phases(&self) -> Vec<Phase>;
    /// The name of a phase in `history.csv` and the log.
    fn phase_name(&self, phase: Phase) -> String {
        phase.name().to_string()
    }
    /// Interparticle friction during radius expansion.
    fn generation_friction(&self) -> f64 {
        0.0
    }
    /// Insert the protocol's own resources.
    fn install(&self, _world: &mut World) {}
    /// The first step of `phase`: set wall drives, friction.
    fn enter(&self, world: &mut World, phase: Phase);
    /// Every later step of `phase`: decide whether it ends.
    fn step(&self, world: &mut World, phase: Phase) -> Transition;
    /// Fill `Observables` (σ1, σ3, porosity, strains, phase name) for the
    /// history row of this step.
    fn measure(&self, world: &mut World);
    /// Numbers the protocol adds to `summary.json`.
    fn summary(&self, _world: &World) -> serde_json::Map<String, serde_json::Value> {
        Default::default()
    }
    /// Files the protocol writes into the run directory at the end of a run
    /// (and before each checkpoint), e.g. `stages.csv`.
    fn write_outputs(&self, _world: &World, _dir: &Path) -> Result<(), String> {
        Ok(())
    }
    /// The protocol's own state for a checkpoint.
    fn save_state(&self, _world: &World) -> Vec<u8> {
        Vec::new()
    }
    /// Restore what [`ProtocolKind::save_state`] gave.
    fn load_state(&self, _world: &mut World, _bytes: &[u8]) -> Result<(), String> {
        Ok(())
    }
}

/// A shared protocol, as the state machine holds it.
#[derive(Clone)]
pub struct ProtocolHandle(pub Arc<dyn ProtocolKind>);

impl std::fmt::Debug for ProtocolHandle {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "ProtocolHandle({})", self.0.name())
    }
}
