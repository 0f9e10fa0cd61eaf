//! Stage 7, `Measure`: observables of the state (energy, coordination,
//! unbalanced force, wall stresses), numerical guards, and the history
//! output.

pub mod guards;
pub mod history;
pub mod observables;

use bevy_ecs::prelude::*;

pub use history::HistoryWriter;
pub use observables::Observables;

use crate::schedule::SimSet;

pub struct MeasurePlugin;

impl crate::schedule::StagePlugin for MeasurePlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(
            (
                observables::measure_state,
                observables::measure_walls,
                guards::check_state,
            )
                .chain()
                .in_set(SimSet::Measure),
        );
        schedule.add_systems(history::write_history.in_set(SimSet::Measure).after(guards::check_state));
    }
}
