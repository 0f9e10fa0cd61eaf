//! `tracks.csv`: per-particle snapshots during shear, grouped into frames; read as grainbox
//! writes it or as other codes and image analysis do (aliases, units, labels, any ids).
use super::table::{Quantity, Table, Units};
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

/// Names a `tracks.csv` column is also found by, after its own: normalised headers
/// ([`split_header`](super::table::split_header): lower case, `_` between words, a unit suffix such as `_m`, `[mm]`,
/// `(deg)` taken off). `diameter` (`d`, `diam`) stands in for `radius` (halved).
pub const TRACK_ALIASES: &[(&str, &[&str])] = &[
    (
        "frame",
        &[
            "frame_id",
            "frame_no",
            "frame_number",
            "image",
            "snapshot",
            "step",
            "timestep",
        ],
    ),
    (
        "deviatoric_strain",
        &[
            "eps_s",
            "epsilon_s",
            "es",
            "eps_d",
            "epsilon_d",
            "shear_strain",
        ],
    ),
    (
        "id",
        &[
            "particle_id",
            "particle",
            "pid",
            "grain_id",
            "grain",
            "track_id",
            "track",
        ],
    ),
    (
        "size_class",
        &["class", "size_label", "species", "type", "grade"],
    ),
    (
        "x",
        &[
            "pos_x",
            "position_x",
            "px",
            "cx",
            "xc",
            "x_c",
            "center_x",
            "centre_x",
        ],
    ),
    (
        "y",
        &[
            "pos_y",
            "position_y",
            "py",
            "cy",
            "yc",
            "y_c",
            "center_y",
            "centre_y",
        ],
    ),
    ("radius", &["r"]),
    ("diameter", &["d", "diam"]),
    (
        "rotation",
        &[
            "theta",
            "rot",
            "cumulative_rotation",
            "total_rotation",
            "rotation_angle",
        ],
    ),
    ("sides", &["n_sides", "nsides", "vertices", "n_vertices"]),
    ("angle", &["orientation", "phi"]),
];

/// The aliases of a `tracks.csv` column.
fn aliases(name: &str) -> &'static [&'static str] {
    TRACK_ALIASES
        .iter()
        .find(|a| a.0 == name)
        .map(|a| a.1)
        .unwrap_or(&[])
}

/// Names taken as small (class 0) and big (class 1) when the labels cannot be ranked by radius.
const SMALL_NAMES: &[&str] = &["small", "s", "fine", "f", "sm"];
const BIG_NAMES: &[&str] = &["big", "b", "large", "l", "coarse", "c", "lg"];

/// The columns of one `tracks.csv`: index and factor to grainbox's unit.
struct Columns {
    frame: Option<usize>,
    eps: (usize, f64),
    id: usize,
    class: Option<usize>,
    x: (usize, f64),
    y: (usize, f64),
    radius: Option<(usize, f64)>,
    rotation: (usize, f64),
    sides: Option<usize>,
    angle: Option<(usize, f64)>,
}

impl Columns {
    fn find(t: &Table, units: &Units) -> Result<Columns, AnalysisError> {
        let opt = |name: &str, q: Quantity| -> Result<Option<(usize, f64)>, AnalysisError> {
            match t.find(name, aliases(name)) {
                Some(f) => Ok(Some((f.index, t.factor(&f, q, units)?))),
                None => Ok(None),
            }
        };
        let req = |name: &str, q: Quantity| -> Result<(usize, f64), AnalysisError> {
            opt(name, q)?.ok_or_else(|| AnalysisError::MissingColumn {
                path: t.path.clone(),
                column: name.to_string(),
                columns: t.headers.clone(),
            })
        };
        let frame = opt("frame", Quantity::Number)?.map(|c| c.0);
        let eps = req("deviatoric_strain", Quantity::Strain)?;
        let id = req("id", Quantity::Number)?.0;
        let class = t.find("size_class", aliases("size_class")).map(|f| f.index);
        let x = req("x", Quantity::Length)?;
        let y = req("y", Quantity::Length)?;
        let radius = match opt("radius", Quantity::Length)? {
            Some(r) => Some(r),
            None => opt("diameter", Quantity::Length)?.map(|(c, f)| (c, 0.5 * f)),
        };
        let rotation = req("rotation", Quantity::Angle)?;
        let sides = opt("sides", Quantity::Number)?.map(|c| c.0);
        let angle = opt("angle", Quantity::Angle)?;
        Ok(Columns {
            frame,
            eps,
            id,
            class,
            x,
            y,
            radius,
            rotation,
            sides,
            angle,
        })
    }
}

/// `v` times `f`, exactly `v` when `f` is 1.
fn scaled(v: f64, f: f64) -> f64 {
    if f == 1.0 { v } else { v * f }
}

/// Load `tracks.csv` into frames sorted by frame number, in grainbox's units.
/// See [`load_tracks_as`].
pub fn load_tracks(path: &Path) -> Result<Vec<Frame>, AnalysisError> {
    load_tracks_as(path, &Units::default())
}

/// Load a `tracks.csv` written by grainbox or by another code, `units` applying to the
/// columns whose header names no unit. Columns are found by name or by a
/// [`TRACK_ALIASES`] alias, in any order; others are ignored. Required: `deviatoric_strain`,
/// `id`, `x`, `y`, `rotation`; `frame` (else frames are the distinct εs values in file
/// order), `size_class`, `radius` (or `diameter`), `sides`, `angle` optional. Particle ids
/// are any unique integers in a frame (negative ones shifted by the smallest) or any
/// strings (numbered in order of appearance). Size classes: see `size_classes`. Errors
/// name the file, line and column (field number).
pub fn load_tracks_as(path: &Path, units: &Units) -> Result<Vec<Frame>, AnalysisError> {
    let t = Table::read(path)?;
    let c = Columns::find(&t, units)?;
    let n = t.rows.len();
    let mut radius = Vec::with_capacity(n);
    if let Some((col, f)) = c.radius {
        for r in 0..n {
            radius.push(scaled(t.finite(r, col)?, f));
        }
    }
    let radius = c.radius.map(|_| radius);
    let ids = particle_ids(&t, c.id)?;
    let classes = size_classes(&t, c.class, &ids, radius.as_deref())?;
    let mut frames: BTreeMap<i64, Frame> = BTreeMap::new();
    let mut strain_frames: Vec<u64> = Vec::new();
    let mut seen: HashMap<(i64, u64), usize> = HashMap::new();
    for r in 0..n {
        let eps = scaled(t.finite(r, c.eps.0)?, c.eps.1);
        let f = match c.frame {
            Some(col) => t.int(r, col)?,
            None => match strain_frames.iter().position(|b| *b == eps.to_bits()) {
                Some(k) => k as i64,
                None => {
                    strain_frames.push(eps.to_bits());
                    strain_frames.len() as i64 - 1
                }
            },
        };
        if let Some(first) = seen.insert((f, ids[r]), r) {
            return Err(t.invalid(
                r,
                c.id,
                format!(
                    "particle id '{}' appears twice in frame {f} (first on line {}); ids must be unique in a frame",
                    t.cell(r, c.id),
                    t.line(first)
                ),
            ));
        }
        let frame = frames.entry(f).or_insert_with(|| Frame {
            frame: f,
            deviatoric_strain: eps,
            sides: c.sides.map(|_| Vec::new()),
            angle: c.angle.map(|_| Vec::new()),
            ..Frame::default()
        });
        frame.id.push(ids[r]);
        frame.size_class.push(classes[r]);
        frame.x.push(scaled(t.finite(r, c.x.0)?, c.x.1));
        frame.y.push(scaled(t.finite(r, c.y.0)?, c.y.1));
        frame
            .radius
            .push(radius.as_ref().map(|v| v[r]).unwrap_or(f64::NAN));
        frame
            .rotation
            .push(scaled(t.finite(r, c.rotation.0)?, c.rotation.1));
        if let (Some(col), Some(v)) = (c.sides, frame.sides.as_mut()) {
            let s = if t.cell(r, col).is_empty() {
                0
            } else {
                t.int(r, col)?.clamp(0, 1000) as u32
            };
            v.push(s);
        }
        if let (Some((col, fa)), Some(v)) = (c.angle, frame.angle.as_mut()) {
            let a = t.f64(r, col)?;
            v.push(if a.is_finite() { scaled(a, fa) } else { 0.0 });
        }
    }
    if frames.is_empty() {
        return Err(AnalysisError::NoData {
            path: path.to_path_buf(),
        });
    }
    Ok(frames.into_values().collect())
}

/// Particle id of every row: the integers as they are when none is negative, shifted by
/// the smallest when one is; when a cell is not an integer, every distinct text numbered
/// 0, 1, … in order of appearance. An empty cell is an error.
fn particle_ids(t: &Table, col: usize) -> Result<Vec<u64>, AnalysisError> {
    let n = t.rows.len();
    let mut ints = Vec::with_capacity(n);
    for r in 0..n {
        if t.cell(r, col).is_empty() {
            return Err(t.invalid(r, col, "empty cell; expected a particle id"));
        }
        match t.int(r, col) {
            Ok(v) => ints.push(v),
            Err(_) => break,
        }
    }
    if ints.len() == n {
        let min = ints.iter().copied().min().unwrap_or(0).min(0);
        return Ok(ints
            .iter()
            .map(|&v| (i128::from(v) - i128::from(min)) as u64)
            .collect());
    }
    let mut names: HashMap<&str, u64> = HashMap::new();
    let mut out = Vec::with_capacity(n);
    for r in 0..n {
        let s = t.cell(r, col);
        if s.is_empty() {
            return Err(t.invalid(r, col, "empty cell; expected a particle id"));
        }
        let next = names.len() as u64;
        out.push(*names.entry(s).or_insert(next));
    }
    Ok(out)
}

/// Size class of every row (0 = small, 1 = big, 2… = in between):
/// - integers among which 0 occurs, or a single integer: as written (grainbox's classes);
/// - other values (labels such as `fine`/`coarse`, or integers such as 1/2): ranked by the
///   mean radius of the rows of each — largest = 1, smallest = 0, the others 2, 3, … from
///   small to big. Without a radius column the names small/s/fine/f/sm and
///   big/b/large/l/coarse/c/lg are used; other labels are then an error;
/// - no column: from each particle's mean radius — up to 8 distinct radii ranked as labels,
///   more (measured radii) split at the largest ratio between successive sorted radii;
///   without a radius column either, an error.
fn size_classes(
    t: &Table,
    col: Option<usize>,
    ids: &[u64],
    radius: Option<&[f64]>,
) -> Result<Vec<u8>, AnalysisError> {
    let n = t.rows.len();
    let Some(col) = col else {
        let Some(radius) = radius else {
            return Err(AnalysisError::Csv {
                path: t.path.clone(),
                line: 1,
                message: format!(
                    "neither a size_class nor a radius (or diameter) column: the size classes cannot be told (columns: {})",
                    t.headers.join(",")
                ),
            });
        };
        return Ok(classes_from_radius(ids, radius));
    };
    let mut ints = Vec::with_capacity(n);
    for r in 0..n {
        if t.cell(r, col).is_empty() {
            return Err(t.invalid(r, col, "empty cell; expected a size class"));
        }
        match t.int(r, col) {
            Ok(v) => ints.push(v),
            Err(_) => break,
        }
    }
    if ints.len() == n {
        let first = ints.first().copied().unwrap_or(0);
        if ints.contains(&0) || ints.iter().all(|&v| v == first) {
            return Ok(ints.iter().map(|&v| v.clamp(0, 255) as u8).collect());
        }
    }
    // Labels: the integers by value (`1` and `1.0` alike), other cells by their text.
    let key = |r: usize| -> String {
        match ints.get(r) {
            Some(v) if ints.len() == n => v.to_string(),
            _ => t.cell(r, col).to_string(),
        }
    };
    let keys: Vec<String> = (0..n).map(key).collect();
    let mut labels: Vec<(String, usize, f64, usize)> = Vec::new(); // label, first row, Σr, rows
    for (r, k) in keys.iter().enumerate() {
        match labels.iter_mut().find(|l| &l.0 == k) {
            Some(l) => {
                l.2 += radius.map(|v| v[r]).unwrap_or(0.0);
                l.3 += 1;
            }
            None => labels.push((k.clone(), r, radius.map(|v| v[r]).unwrap_or(0.0), 1)),
        }
    }
    if labels.len() > 255 {
        return Err(t.invalid(
            0,
            col,
            format!(
                "{} distinct size classes; at most 255 (column '{}')",
                labels.len(),
                t.headers[col]
            ),
        ));
    }
    let class_of = rank_labels(t, col, &labels, radius.is_some())?;
    Ok(keys
        .iter()
        .map(|k| {
            class_of
                .iter()
                .find(|c| &c.0 == k)
                .map(|c| c.1)
                .unwrap_or(0)
        })
        .collect())
}

/// grainbox class of each label (see `size_classes`): by mean radius when `by_radius`,
/// else by the small/big names.
fn rank_labels(
    t: &Table,
    col: usize,
    labels: &[(String, usize, f64, usize)],
    by_radius: bool,
) -> Result<Vec<(String, u8)>, AnalysisError> {
    let named = |l: &str| -> Option<u8> {
        let l = l.to_lowercase();
        if SMALL_NAMES.contains(&l.as_str()) {
            Some(0)
        } else if BIG_NAMES.contains(&l.as_str()) {
            Some(1)
        } else {
            None
        }
    };
    if !by_radius {
        let mut out = Vec::new();
        for l in labels {
            let Some(c) = named(&l.0) else {
                return Err(t.invalid(
                    l.1,
                    col,
                    format!(
                        "size class '{}' is neither a number with 0 among the classes nor a known name (small/big, fine/coarse, …); add a radius (or diameter) column to rank the classes by size",
                        l.0
                    ),
                ));
            };
            out.push((l.0.clone(), c));
        }
        return Ok(out);
    }
    let mut order: Vec<(String, usize, f64)> = labels
        .iter()
        .map(|l| (l.0.clone(), l.1, l.2 / l.3 as f64))
        .collect();
    order.sort_by(|a, b| a.2.total_cmp(&b.2));
    for w in order.windows(2) {
        if (w[1].2 - w[0].2).abs() <= 1e-9 * w[1].2.abs() {
            return Err(t.invalid(
                w[1].1,
                col,
                format!(
                    "size classes '{}' and '{}' have the same mean radius ({:e}); they cannot be ranked small/big",
                    w[0].0, w[1].0, w[1].2
                ),
            ));
        }
    }
    let last = order.len() - 1;
    let mut out = Vec::new();
    for (k, (label, row, _)) in order.iter().enumerate() {
        let class = match k {
            0 => 0,
            k if k == last => 1,
            k => (k + 1) as u8,
        };
        if let Some(c) = named(label)
            && order.len() == 2
            && c != class
        {
            return Err(t.invalid(
                *row,
                col,
                format!(
                    "size class '{label}' has the {} mean radius of the two classes; its name says the opposite",
                    if class == 1 { "larger" } else { "smaller" }
                ),
            ));
        }
        out.push((label.clone(), class));
    }
    Ok(out)
}

/// Size class of every row from the mean radius of its particle (see `size_classes`).
fn classes_from_radius(ids: &[u64], radius: &[f64]) -> Vec<u8> {
    let mut sum: HashMap<u64, (f64, usize)> = HashMap::new();
    for (id, r) in ids.iter().zip(radius) {
        let e = sum.entry(*id).or_insert((0.0, 0));
        e.0 += r;
        e.1 += 1;
    }
    let mean: HashMap<u64, f64> = sum.iter().map(|(k, v)| (*k, v.0 / v.1 as f64)).collect();
    let mut sorted: Vec<f64> = mean.values().copied().collect();
    sorted.sort_by(f64::total_cmp);
    // Distinct radii (relative tolerance 1e-9).
    let mut distinct: Vec<f64> = Vec::new();
    for r in &sorted {
        if distinct
            .last()
            .is_none_or(|d| (r - d).abs() > 1e-9 * r.abs())
        {
            distinct.push(*r);
        }
    }
    let class_of_radius = |r: f64| -> u8 {
        if distinct.len() <= 8 {
            let k = distinct
                .iter()
                .position(|d| (r - d).abs() <= 1e-9 * r.abs())
                .unwrap_or(0);
            match k {
                0 => 0,
                k if k == distinct.len() - 1 => 1,
                k => (k + 1) as u8,
            }
        } else {
            let split = distinct
                .windows(2)
                .max_by(|a, b| (a[1] / a[0]).total_cmp(&(b[1] / b[0])))
                .map(|w| w[0])
                .unwrap_or(f64::INFINITY);
            u8::from(r > split)
        }
    };
    ids.iter().map(|id| class_of_radius(mean[id])).collect()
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
