//! Whether a step writes the contacts' records: `ContactForce` of every
//! contact, and in disk samples `ContactGeometry` of the contacts that go on
//! touching (`schedule.contact_records`).
//!
//! The records are what the step computed for each contact, kept for
//! whoever reads them: the observables and tracks (on sample steps), VTK
//! snapshots, checkpoints and user systems. Nothing in the step itself
//! needs them (the law hands its loads to the force sum in `RowLoad`, the
//! walls' servo takes the stiffness of wall rows, which are always
//! written), but writing them streams ≈ 120 bytes per contact per step
//! through memory, which in samples far larger than the cache is ≈ 6 % of
//! the step each (systems_docs/performance.md). So, as LAMMPS
//! computes per-contact forces only when a `compute pair/local` asks, a
//! large sample without user systems writes them on the steps whose records
//! are read:
//! - sample steps (the step after which `Measure` samples: every
//!   `output.history_every` steps, and a step after which the run stops
//!   because the protocol said so in `Control`);
//! - the steps [`Simulation::run`](crate::sim::Simulation::run) knows will
//!   be read: its last step (`--max-steps`) and periodic checkpoints.
//!
//! A checkpoint written on a signal, a failed run's `failed_state.vtp` and
//! a user of [`Simulation::step`](crate::sim::Simulation::step) reading the
//! records between sample steps see those of the last sample step. The
//! numbers of the run are the same bits either way (a record is never an
//! input of a later step; the polygon narrow phase's previous normal is
//! why geometry stays every-step in samples with polygons).
use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::model::{Bodies, Clock, RunControl};
use crate::stages::measure::HistoryWriter;

/// `schedule.contact_records`: when the contact records are written.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum RecordPolicy {
    /// `SampleSteps` for samples of at least
    /// [`crate::core::prefetch::MIN_BODIES`] bodies in scenes without `systems`,
    /// `EveryStep` otherwise.
    #[default]
    Auto,
    /// Every step (what a user system reading `ContactForce` or
    /// `ContactGeometry` needs).
    EveryStep,
    /// Only on the steps whose records are read (see the module docs).
    SampleSteps,
}

/// Whether this step writes the contact records: the scene's
/// [`RecordPolicy`] (`EveryStep` by default, so worlds built by hand keep
/// every record) and whether it adds systems of its own; `forced` is set by
/// the run loop for the next step, whose records it will read (and cleared
/// when that step has decided); `due` is decided in `Detect`, once
/// the bodies are packed, by [`decide_contact_records`].
#[derive(Resource, Clone, Copy, Debug)]
pub struct ContactRecords {
    pub policy: RecordPolicy,
    pub user_systems: bool,
    pub forced: bool,
    pub due: bool,
}

impl Default for ContactRecords {
    fn default() -> Self {
        Self {
            policy: RecordPolicy::EveryStep,
            user_systems: false,
            forced: false,
            due: true,
        }
    }
}

impl ContactRecords {
    /// Whether every step writes the records, in a sample of `bodies` bodies.
    pub fn every_step(&self, bodies: usize) -> bool {
        match self.policy {
            RecordPolicy::EveryStep => true,
            RecordPolicy::SampleSteps => false,
            RecordPolicy::Auto => self.user_systems || bodies < crate::core::prefetch::MIN_BODIES,
        }
    }
}

/// Reads [`Clock`] (the step not yet advanced), [`HistoryWriter`],
/// [`RunControl`], [`Bodies`]; writes [`ContactRecords::due`] (and clears
/// `forced`): every step, a forced step, or a step after which `Measure`
/// samples ([`crate::stages::measure::samples_after`] of the step `Integrate` will
/// advance the clock to).
pub fn decide_contact_records(
    clock: Res<Clock>,
    writer: Option<Res<HistoryWriter>>,
    control: Res<RunControl>,
    bodies: Res<Bodies>,
    mut records: ResMut<ContactRecords>,
) {
    let sampled =
        writer.is_none_or(|w| crate::stages::measure::samples_after(clock.step + 1, &w, &control));
    let forced = std::mem::take(&mut records.forced);
    records.due = records.every_step(bodies.len()) || forced || sampled;
}
