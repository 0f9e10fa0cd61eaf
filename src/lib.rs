// Validation writes `!(x > 0.0)` on purpose: it is also true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

//! grainbox — a 2D discrete element method framework for granular
//! mechanics on `bevy_ecs`.
//!
//! Particles, walls and contacts are entities; one time step is the stage
//! graph [`core::SimSet`]: `Control → Detect → ContactLaw → Walls →
//! Damping → Integrate → Measure`. Scenes ([`scene`]) choose shapes by name
//! from a closed set ([`shape::Shape`]), contact laws per material pair and
//! extra systems by registered name ([`registry`]).
//!
//! The modules, in dependency order (each uses only those above it; the
//! test `tests/layout.rs` fails on a cycle):
//!
//! | module | what it holds |
//! |---|---|
//! | [`core`] | the stage set, parallel chunking, math, file output |
//! | [`shape`] | disks, convex polygons, contact geometry, closed forms |
//! | [`model`] | components and resources: particles, walls, contacts, packed bodies |
//! | [`law`] | contact laws, their parameters and registry, the interaction table |
//! | [`stages`] | one module per stage and the one list of their plugins |
//! | [`protocol`] | what runs in `Control`: the Run and Biaxial state machine, tracks |
//! | [`registry`] | names → contact laws and user systems |
//! | [`scene`] | scene files as data: schema, load, overrides, validate |
//! | [`setup`] | building a world from a scene |
//! | [`post`] | analysis, plots, report and VTK of run directories |
//! | [`sim`] | the simulation, its checkpoints and timers |
//! | [`sweep`] | many runs of scenes: sweep files, points, the local executor, `sweep.csv` |
//! | [`diagnose`] | model against measured data: misfit, causes, calibration |
//! | [`cli`] | the command line |

pub mod cli;
pub mod core;
pub mod diagnose;
pub mod law;
pub mod model;
pub mod post;
pub mod protocol;
pub mod registry;
pub mod scene;
pub mod setup;
pub mod shape;
pub mod sim;
pub mod stages;
pub mod sweep;

pub use registry::Registry;
pub use sim::Simulation;
