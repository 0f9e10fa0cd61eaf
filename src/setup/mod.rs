//! Building a world from a scene: bodies, walls, materials and laws
//! ([`build`]), generation by radius expansion ([`generate`]), cell order
//! ([`cell_order`]) and the time step.

pub mod build;
pub mod cell_order;
pub mod generate;
