//! Post-processing of run directories: the analysis of histories and tracks
//! ([`analysis`]), plots ([`plot`]), the HTML report ([`report`]), the seed
//! study's reference numbers ([`reference`]) and VTK files ([`vtk`]). It reads
//! files and knows nothing of the world.

pub mod analysis;
pub mod error;
pub mod plot;
pub mod reference;
pub mod report;
pub mod stages;
pub mod vtk;

pub use error::{AnalysisError, ReportError};
