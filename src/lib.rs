// Validation writes `!(x > 0.0)` on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

//! grainbox — a 2D discrete element method framework for granular
//! mechanics on `bevy_ecs`.
//!
//! Particles, walls and contacts are entities; one time step is the stage
//! graph [`schedule::SimSet`]: `Control → Detect → ContactLaw → Walls →
//! Damping → Integrate → Measure`. Scenes ([`scene`]) choose shapes, contact
//! laws and extra systems by registered name ([`registry`]).

pub mod accumulate;
pub mod analysis;
pub mod checkpoint;
pub mod contact_records;
pub mod cputime;
pub mod damping;
pub mod detect;
pub mod diagnose;
pub mod forces;
pub mod huge_pages;
pub mod integrate;
pub mod law;
pub mod measure;
pub mod model;
pub mod output;
pub mod plot;
pub mod prefetch;
pub mod protocol;
pub mod registry;
pub mod report;
pub mod scene;
pub mod schedule;
pub mod shape;
pub mod sim;
pub mod sincos;
pub mod stage_timer;
pub mod vtk;
pub mod walls;

/// The `Control` stage's plugin lives with the protocols.
pub mod control {
    pub use crate::protocol::ControlPlugin;
}

pub use registry::Registry;
pub use sim::Simulation;
