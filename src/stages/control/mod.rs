//! Stage 1, `Control`: what the experiment does this step — protocol
//! phases, wall drives' targets, friction changes — and, on sampled steps in
//! `Measure`, the experiment's own observables.
//!
//! The stage knows no protocol: it runs the [`ActiveControl`] resource's
//! [`ControlDriver`], which the protocol layer installs
//! ([`crate::protocol`]). A world without one has no control.
use std::sync::Arc;

use bevy_ecs::prelude::*;

use crate::core::{SimSet, StagePlugin};
use crate::stages::measure;

/// An experiment's control: called with the whole world, once per step in
/// `Control`, and on sampled steps in `Measure` after the walls' loads are
/// measured and before the guards check the state.
pub trait ControlDriver: Send + Sync + 'static {
    /// Advance the experiment by one step (phase changes, wall drives).
    fn control(&self, world: &mut World);
    /// Measure what the experiment adds to the history (strains, stresses,
    /// tracks).
    fn measure(&self, world: &mut World);
}

/// The driver the `Control` stage runs.
#[derive(Resource, Clone)]
pub struct ActiveControl(pub Arc<dyn ControlDriver>);

/// Reads [`ActiveControl`]; the driver reads and writes the world.
pub fn run_control(world: &mut World) {
    let Some(driver) = world.get_resource::<ActiveControl>().map(|d| d.0.clone()) else {
        return;
    };
    driver.control(world);
}

/// Reads [`ActiveControl`]; the driver reads and writes the world.
pub fn run_control_measure(world: &mut World) {
    let Some(driver) = world.get_resource::<ActiveControl>().map(|d| d.0.clone()) else {
        return;
    };
    driver.measure(world);
}

/// Adds the driver's step to `Control` and its measurements to `Measure`.
pub struct ControlPlugin;

impl StagePlugin for ControlPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(run_control.in_set(SimSet::Control));
        schedule.add_systems(
            run_control_measure
                .run_if(measure::sample_due)
                .in_set(SimSet::Measure)
                .after(measure::observables::measure_walls)
                .before(measure::guards::check_state),
        );
    }
}
