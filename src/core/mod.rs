//! The leaf layer: the stage set, parallel chunking, math helpers and file
//! output. Nothing here knows shapes, laws or scenes.

#[cfg(feature = "huge-pages")]
pub mod huge_pages;
pub mod output;
pub mod prefetch;
pub mod set;
pub mod sincos;
pub mod workers;

pub use set::*;
pub use workers::*;
