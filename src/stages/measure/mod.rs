//! Stage 7, `Measure`: observables of the state (energy, coordination,
//! unbalanced force, wall stresses), numerical guards, and the history
//! output.

pub mod guards;
pub mod history;
pub mod observables;

use bevy_ecs::prelude::*;

pub use history::HistoryWriter;
pub use observables::Observables;

use crate::core::SimSet;
use crate::model::{Clock, RunControl};

/// Observables are computed on output steps only (every
/// `output.history_every` steps) and when the run is about to stop.
pub fn sample_due(clock: Res<Clock>, w: Res<HistoryWriter>, control: Res<RunControl>) -> bool {
    samples_after(clock.step, &w, &control)
}

/// Whether `Measure` samples once the clock reads `step` (see [`sample_due`]).
pub fn samples_after(step: u64, w: &HistoryWriter, control: &RunControl) -> bool {
    step.is_multiple_of(w.every) || control.stop.is_some()
}

pub struct MeasurePlugin;

impl crate::core::StagePlugin for MeasurePlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(
            (observables::measure_state, observables::measure_walls)
                .chain()
                .run_if(sample_due)
                .in_set(SimSet::Measure),
        );
        schedule.add_systems(
            guards::check_state
                .in_set(SimSet::Measure)
                .after(observables::measure_walls),
        );
        schedule.add_systems(
            history::write_history
                .in_set(SimSet::Measure)
                .after(guards::check_state),
        );
    }
}
