//! The model: components of particles, walls and contacts, and the resources
//! every stage shares.

pub mod accumulate;
pub mod bodies;
pub mod contact;
pub mod particle;
pub mod resources;
pub mod wall;

pub use bodies::*;
pub use contact::*;
pub use particle::*;
pub use resources::*;
pub use wall::*;
