//! `tracks.csv`: per-particle snapshots during shear, grouped into frames.
use super::table::Table;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use crate::post::AnalysisError;

/// One snapshot of all tracked particles (structure of arrays, one entry per particle).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    /// Frame number from the file.
    pub frame: i64,
    /// Macroscopic deviatoric strain εs (fraction) of this frame.
    pub deviatoric_strain: f64,
    /// Particle ids.
    pub id: Vec<u64>,
    /// Size class: 0 = small, 1 = big.
    pub size_class: Vec<u8>,
    /// Centre x (m).
    pub x: Vec<f64>,
    /// Centre y (m).
    pub y: Vec<f64>,
    /// Radius (m); for polygons the inscribed radius.
    pub radius: Vec<f64>,
    /// Cumulative rotation since the start of shear (rad, counter-clockwise positive).
    pub rotation: Vec<f64>,
    /// Polygon sides (0 = disk), when the file has a `sides` column.
    pub sides: Option<Vec<u32>>,
    /// Current orientation (rad), when the file has an `angle` column.
    pub angle: Option<Vec<f64>>,
}

impl Frame {
    /// Number of particles in the frame.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True when the frame holds no particle.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    /// Map from particle id to its index in this frame.
    pub fn index_by_id(&self) -> HashMap<u64, usize> {
        self.id.iter().enumerate().map(|(i, &id)| (id, i)).collect()
    }
    /// Sides of particle `i` (0 when unknown or a disk).
    pub fn sides_of(&self, i: usize) -> u32 {
        self.sides.as_ref().map(|s| s[i]).unwrap_or(0)
    }
    /// Orientation of particle `i` (the `angle` column, else 0).
    pub fn angle_of(&self, i: usize) -> f64 {
        self.angle.as_ref().map(|a| a[i]).unwrap_or(0.0)
    }
}

/// Load `tracks.csv` into frames sorted by frame number. Required columns:
/// `frame,deviatoric_strain,id,size_class,x,y,radius,rotation`; optional `sides,angle`.
/// Errors name the file, line and column (field number).
pub fn load_tracks(path: &Path) -> Result<Vec<Frame>, AnalysisError> {
    let t = Table::read(path)?;
    let c_frame = t.require("frame")?;
    let c_eps = t.require("deviatoric_strain")?;
    let c_id = t.require("id")?;
    let c_size = t.require("size_class")?;
    let c_x = t.require("x")?;
    let c_y = t.require("y")?;
    let c_r = t.require("radius")?;
    let c_rot = t.require("rotation")?;
    let c_sides = t.col("sides");
    let c_angle = t.col("angle");
    let mut frames: BTreeMap<i64, Frame> = BTreeMap::new();
    for r in 0..t.rows.len() {
        let f = t.int(r, c_frame)?;
        let eps = t.finite(r, c_eps)?;
        let id = t.int(r, c_id)?;
        if id < 0 {
            return Err(AnalysisError::NegativeId {
                path: path.to_path_buf(),
                line: t.rows[r].0,
                field: c_id + 1,
                id,
            });
        }
        let size = t.int(r, c_size)?.clamp(0, 255) as u8;
        let frame = frames.entry(f).or_insert_with(|| Frame {
            frame: f,
            deviatoric_strain: eps,
            sides: c_sides.map(|_| Vec::new()),
            angle: c_angle.map(|_| Vec::new()),
            ..Frame::default()
        });
        frame.id.push(id as u64);
        frame.size_class.push(size);
        frame.x.push(t.finite(r, c_x)?);
        frame.y.push(t.finite(r, c_y)?);
        frame.radius.push(t.finite(r, c_r)?);
        frame.rotation.push(t.finite(r, c_rot)?);
        if let (Some(c), Some(v)) = (c_sides, frame.sides.as_mut()) {
            let s = if t.cell(r, c).is_empty() {
                0
            } else {
                t.int(r, c)?.clamp(0, 1000) as u32
            };
            v.push(s);
        }
        if let (Some(c), Some(v)) = (c_angle, frame.angle.as_mut()) {
            let a = t.f64(r, c)?;
            v.push(if a.is_finite() { a } else { 0.0 });
        }
    }
    if frames.is_empty() {
        return Err(AnalysisError::NoData {
            path: path.to_path_buf(),
        });
    }
    Ok(frames.into_values().collect())
}

/// Index of the frame whose εs is nearest `eps` (None for no frames).
pub fn nearest_frame(frames: &[Frame], eps: f64) -> Option<usize> {
    frames
        .iter()
        .enumerate()
        .min_by(|a, b| {
            (a.1.deviatoric_strain - eps)
                .abs()
                .total_cmp(&(b.1.deviatoric_strain - eps).abs())
        })
        .map(|(i, _)| i)
}
