//! The stage graph (CONTRACT): one [`SimSet`] enum, chained, run once per
//! time step:
//!
//! 1. `Control`    — protocol phases, servo targets, user controls;
//! 2. `Detect`     — broad and narrow phase, contact entities;
//! 3. `ContactLaw` — contact forces from the interaction laws;
//! 4. `Walls`      — wall drives (fixed, velocity, stress servo) and motion;
//! 5. `Damping`    — Cundall local damping;
//! 6. `Integrate`  — leap-frog update, clock;
//! 7. `Measure`    — observables, guards, outputs.
//!
//! Each stage is a [`StagePlugin`]; a user's system is added into a stage
//! by name ([`SimSet::from_name`]).
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{MultiThreadedExecutor, SingleThreadedExecutor};
use serde::{Deserialize, Serialize};

/// The stages of one time step, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SimSet {
    Control,
    Detect,
    ContactLaw,
    Walls,
    Damping,
    Integrate,
    Measure,
}

impl SimSet {
    pub const ALL: [SimSet; 7] = [
        SimSet::Control,
        SimSet::Detect,
        SimSet::ContactLaw,
        SimSet::Walls,
        SimSet::Damping,
        SimSet::Integrate,
        SimSet::Measure,
    ];

    pub fn name(self) -> &'static str {
        match self {
            SimSet::Control => "Control",
            SimSet::Detect => "Detect",
            SimSet::ContactLaw => "ContactLaw",
            SimSet::Walls => "Walls",
            SimSet::Damping => "Damping",
            SimSet::Integrate => "Integrate",
            SimSet::Measure => "Measure",
        }
    }

    /// Look a stage up by name; the error lists the known ones.
    pub fn from_name(name: &str) -> Result<SimSet, String> {
        SimSet::ALL
            .into_iter()
            .find(|s| s.name().eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                let known: Vec<_> = SimSet::ALL.iter().map(|s| s.name()).collect();
                format!("unknown stage `{name}`; known stages: {}", known.join(", "))
            })
    }
}

/// A stage's systems, added to the schedule.
pub trait StagePlugin {
    fn build(&self, schedule: &mut Schedule);
}

/// Which executor runs the schedule.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Executor {
    /// One system after the other (about 0.3 µs per schedule run here).
    #[default]
    SingleThreaded,
    /// bevy's multi-threaded executor (about 25–50 µs per run on 2 cores).
    MultiThreaded,
}

/// The empty stage graph: the seven sets chained, with the chosen executor.
pub fn stage_graph(executor: Executor) -> Schedule {
    let mut schedule = Schedule::default();
    schedule.configure_sets(
        (
            SimSet::Control,
            SimSet::Detect,
            SimSet::ContactLaw,
            SimSet::Walls,
            SimSet::Damping,
            SimSet::Integrate,
            SimSet::Measure,
        )
            .chain(),
    );
    match executor {
        Executor::SingleThreaded => {
            schedule.set_executor(SingleThreadedExecutor::new());
        }
        Executor::MultiThreaded => {
            bevy_tasks::ComputeTaskPool::get_or_init(bevy_tasks::TaskPool::default);
            schedule.set_executor(MultiThreadedExecutor::new());
        }
    }
    schedule
}
