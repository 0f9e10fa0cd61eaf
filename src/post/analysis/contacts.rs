//! `contacts.csv`: contact normals and normal forces per frame (`frame,deviatoric_strain,nx,ny,fn`).
use super::table::Table;
use std::collections::BTreeMap;
use std::path::Path;

use crate::post::AnalysisError;

/// The contacts of one frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ContactFrame {
    /// Frame number.
    pub frame: i64,
    /// Macroscopic εs of the frame.
    pub deviatoric_strain: f64,
    /// Unit contact normals (nx, ny).
    pub normal: Vec<[f64; 2]>,
    /// Normal force per contact (N); NaN when the file has no `fn` column.
    pub force: Vec<f64>,
}

/// Load `contacts.csv` into frames sorted by frame number. `fn` is optional. Normals are
/// normalised; a zero normal is an error naming its line.
pub fn load_contacts(path: &Path) -> Result<Vec<ContactFrame>, AnalysisError> {
    let t = Table::read(path)?;
    let c_frame = t.require("frame")?;
    let c_eps = t.col("deviatoric_strain");
    let c_nx = t.require("nx")?;
    let c_ny = t.require("ny")?;
    let c_fn = t.col("fn");
    let mut frames: BTreeMap<i64, ContactFrame> = BTreeMap::new();
    for r in 0..t.rows.len() {
        let f = t.int(r, c_frame)?;
        let eps = match c_eps {
            Some(c) => t.f64(r, c)?,
            None => f64::NAN,
        };
        let (nx, ny) = (t.finite(r, c_nx)?, t.finite(r, c_ny)?);
        let len = nx.hypot(ny);
        if len < 1e-12 {
            return Err(AnalysisError::ZeroNormal {
                path: path.to_path_buf(),
                line: t.rows[r].0,
            });
        }
        let force = match c_fn {
            Some(c) => t.f64(r, c)?,
            None => f64::NAN,
        };
        let fr = frames.entry(f).or_insert_with(|| ContactFrame {
            frame: f,
            deviatoric_strain: eps,
            ..ContactFrame::default()
        });
        fr.normal.push([nx / len, ny / len]);
        fr.force.push(force);
    }
    if frames.is_empty() {
        return Err(AnalysisError::NoData {
            path: path.to_path_buf(),
        });
    }
    Ok(frames.into_values().collect())
}
