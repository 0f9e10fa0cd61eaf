//! Building a world from a scene: bodies, walls, materials and laws
//! ([`build`]), generation by radius expansion ([`generate`]), cell order
//! ([`cell_order`]) and the time step. Errors are [`SetupError`]s.

pub mod build;
pub mod cell_order;
pub mod error;
pub mod generate;

pub use error::{PackingProblem, SetupError};
