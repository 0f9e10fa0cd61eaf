//! Offline analysis of run directories: pure functions on `history.csv`, `tracks.csv` and
//! `contacts.csv` (see DESIGN.md, "Run directory = dataset").
//!
//! - [`tracks`]: per-particle frames during shear;
//! - [`history`]: macroscopic curves (`history.csv`), tolerant of missing columns;
//! - [`contacts`]: contact normals and forces per frame;
//! - [`microstrain`]: Delaunay micro-strain (Catalano et al. 2014) and shear band membership;
//! - [`rotation`]: mean absolute cumulative rotation r_m and rotation histograms;
//! - [`fabric`]: contact-normal fabric tensor, anisotropy and rose diagram.

pub mod contacts;
pub mod fabric;
pub mod history;
pub mod io;
pub mod microstrain;
pub mod rotation;
pub mod table;
pub mod tracks;

pub use contacts::{ContactFrame, load_contacts};
pub use fabric::{Fabric, Rose, fabric_tensor, rose};
pub use history::{History, load_history};
pub use microstrain::{
    BandOptions, Microstrain, MicrostrainOptions, ShearBand, SliverRule, StrainConvention,
    microstrain, shear_band, shear_band_from_frames,
};
pub use rotation::{Histogram, RmHistory, RmSets, rm_deg, rm_history, rm_sets, rotation_histogram};
pub use tracks::{Frame, load_tracks, nearest_frame};
