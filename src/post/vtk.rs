//! VTK XML PolyData (`.vtp`, ASCII) snapshots of particles for ParaView.
//!
//! A run's snapshots draw particles as their outlines ([`bodies`]) and contacts as force lines,
//! one pair of files per tracks frame listed in `.pvd` collections ([`series`]). The writer
//! below draws particles as points, for data that has no outlines (a `tracks.csv` alone):
//! points are particle centres (z = 0) with one vertex cell each; contacts, if given, are line
//! cells between two particles. Point data: `id`, `radius`, `rotation` (rad), `rotation_deg`,
//! `size_class`, `sides`, `angle` (if known), `velocity` (3 components, if given), `band`
//! (0/1, if given). Cell data: `force` (0 for the vertex cells, the contact normal force for
//! lines). The file is written to a temporary sibling and renamed into place.
use crate::post::AnalysisError;
use crate::post::analysis::io::write_atomic;
use crate::post::analysis::tracks::Frame;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

pub mod bodies;
pub mod series;
pub use bodies::{BodySnapshot, ForceLine, bodies_vtp_string, force_lines_vtp_string};
pub use series::{PvdEntry, contacts_file, frame_file, pvd_string, write_pvd, write_with_band};

/// Particle data of one snapshot; optional fields are left out of the file when None.
#[derive(Clone, Copy, Debug, Default)]
pub struct VtkParticles<'a> {
    /// Particle ids.
    pub id: Option<&'a [u64]>,
    /// Centre x (m).
    pub x: &'a [f64],
    /// Centre y (m).
    pub y: &'a [f64],
    /// Radius (m).
    pub radius: &'a [f64],
    /// Cumulative rotation (rad).
    pub rotation: &'a [f64],
    /// Size class (0 small, 1 big).
    pub size_class: &'a [u8],
    /// Polygon sides (0 = disk).
    pub sides: Option<&'a [u32]>,
    /// Orientation (rad).
    pub angle: Option<&'a [f64]>,
    /// Velocity (m/s).
    pub velocity: Option<&'a [[f64; 2]]>,
    /// Shear band flag.
    pub band: Option<&'a [bool]>,
}

/// A contact drawn as a line between particles `i` and `j` (indices into the particle arrays).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VtkContact {
    /// First particle index.
    pub i: usize,
    /// Second particle index.
    pub j: usize,
    /// Normal force (N).
    pub force: f64,
}

pub(crate) fn check_len(name: &str, len: usize, n: usize) -> Result<(), AnalysisError> {
    if len != n {
        return Err(AnalysisError::Vtk(format!(
            "'{name}' has {len} values for {n} particles"
        )));
    }
    Ok(())
}

pub(crate) fn num(v: f64) -> String {
    if v.is_finite() {
        format!("{v:e}")
    } else {
        "0".into()
    }
}

pub(crate) fn array<T>(
    out: &mut String,
    ty: &str,
    name: &str,
    comps: usize,
    vals: impl Iterator<Item = T>,
    f: impl Fn(T) -> String,
) {
    let _ = writeln!(
        out,
        "        <DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
    );
    out.push_str("          ");
    for (k, v) in vals.enumerate() {
        if k > 0 {
            out.push(if k % 12 == 0 { '\n' } else { ' ' });
        }
        out.push_str(&f(v));
    }
    out.push_str("\n        </DataArray>\n");
}

/// Build the `.vtp` document as a string (no file I/O).
pub fn vtp_string(p: &VtkParticles, contacts: &[VtkContact]) -> Result<String, AnalysisError> {
    check_arrays(p, contacts)?;
    let n = p.x.len();
    let nl = contacts.len();
    let mut s = String::with_capacity(200 * n + 64 * nl + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"{n}\" NumberOfLines=\"{nl}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    point_data(&mut s, p);
    cells(&mut s, p, contacts);
    s.push_str("    </Piece>\n  </PolyData>\n</VTKFile>\n");
    Ok(s)
}

/// Every array has one value per particle and every contact joins two of them.
fn check_arrays(p: &VtkParticles, contacts: &[VtkContact]) -> Result<(), AnalysisError> {
    let n = p.x.len();
    check_len("y", p.y.len(), n)?;
    check_len("radius", p.radius.len(), n)?;
    check_len("rotation", p.rotation.len(), n)?;
    check_len("size_class", p.size_class.len(), n)?;
    if let Some(v) = p.id {
        check_len("id", v.len(), n)?;
    }
    if let Some(v) = p.sides {
        check_len("sides", v.len(), n)?;
    }
    if let Some(v) = p.angle {
        check_len("angle", v.len(), n)?;
    }
    if let Some(v) = p.velocity {
        check_len("velocity", v.len(), n)?;
    }
    if let Some(v) = p.band {
        check_len("band", v.len(), n)?;
    }
    if let Some(c) = contacts.iter().find(|c| c.i >= n || c.j >= n) {
        return Err(AnalysisError::Vtk(format!(
            "contact ({}, {}) refers past the {n} particles",
            c.i, c.j
        )));
    }
    Ok(())
}

/// The `<PointData>` block: one array per particle field given.
fn point_data(s: &mut String, p: &VtkParticles) {
    let n = p.x.len();
    s.push_str("      <PointData Scalars=\"radius\">\n");
    if let Some(id) = p.id {
        array(s, "Int64", "id", 1, id.iter(), |v| v.to_string());
    }
    array(s, "Float64", "radius", 1, p.radius.iter(), |v| num(*v));
    array(s, "Float64", "rotation", 1, p.rotation.iter(), |v| num(*v));
    array(s, "Float64", "rotation_deg", 1, p.rotation.iter(), |v| {
        num(v.to_degrees())
    });
    array(s, "UInt8", "size_class", 1, p.size_class.iter(), |v| {
        v.to_string()
    });
    let zeros = vec![0u32; n];
    array(
        s,
        "Int32",
        "sides",
        1,
        p.sides.unwrap_or(&zeros).iter(),
        |v| v.to_string(),
    );
    if let Some(a) = p.angle {
        array(s, "Float64", "angle", 1, a.iter(), |v| num(*v));
    }
    if let Some(v) = p.velocity {
        array(s, "Float64", "velocity", 3, v.iter(), |v| {
            format!("{} {} 0", num(v[0]), num(v[1]))
        });
    }
    if let Some(b) = p.band {
        array(s, "UInt8", "band", 1, b.iter(), |v| {
            if *v { "1".into() } else { "0".into() }
        });
    }
    s.push_str("      </PointData>\n");
}

/// The `<CellData>`, `<Points>`, `<Verts>` and `<Lines>` blocks: a vertex per particle,
/// a line per contact, with the contact force as cell data.
fn cells(s: &mut String, p: &VtkParticles, contacts: &[VtkContact]) {
    let (n, nl) = (p.x.len(), contacts.len());
    s.push_str("      <CellData Scalars=\"force\">\n");
    array(
        s,
        "Float64",
        "force",
        1,
        (0..n).map(|_| 0.0).chain(contacts.iter().map(|c| c.force)),
        num,
    );
    s.push_str("      </CellData>\n      <Points>\n");
    array(s, "Float64", "Points", 3, 0..n, |i| {
        format!("{} {} 0", num(p.x[i]), num(p.y[i]))
    });
    s.push_str("      </Points>\n      <Verts>\n");
    array(s, "Int64", "connectivity", 1, 0..n, |i| i.to_string());
    array(s, "Int64", "offsets", 1, 1..=n, |i| i.to_string());
    s.push_str("      </Verts>\n      <Lines>\n");
    array(
        s,
        "Int64",
        "connectivity",
        1,
        contacts.iter().flat_map(|c| [c.i, c.j]),
        |i| i.to_string(),
    );
    array(s, "Int64", "offsets", 1, (1..=nl).map(|k| 2 * k), |i| {
        i.to_string()
    });
    s.push_str("      </Lines>\n");
}

/// Write a `.vtp` snapshot (temp file + rename); the message of a failure names the file.
pub fn write_polydata(
    path: &Path,
    p: &VtkParticles,
    contacts: &[VtkContact],
) -> Result<(), AnalysisError> {
    let s = vtp_string(p, contacts).map_err(|e| AnalysisError::io(path, e))?;
    write_atomic(path, s.as_bytes())
}

/// [`write_polydata`] for callers whose errors are strings.
pub fn write_vtp(path: &Path, p: &VtkParticles, contacts: &[VtkContact]) -> Result<(), String> {
    Ok(write_polydata(path, p, contacts)?)
}

/// Write a `.vtp` snapshot of a tracks frame, with band flags when `band` (id → inside) is given.
/// When the run's outline snapshot of that frame ([`frame_file`]) is beside `path`, the file is
/// that snapshot with the band added ([`write_with_band`]); otherwise particles are points.
pub fn write_frame_vtp(
    path: &Path,
    frame: &Frame,
    band: Option<&HashMap<u64, bool>>,
) -> Result<(), AnalysisError> {
    if let (Some(dir), Ok(k)) = (path.parent(), u32::try_from(frame.frame)) {
        let source = dir.join(frame_file(k));
        if source.is_file() && source != path && write_with_band(&source, path, band).is_ok() {
            return Ok(());
        }
    }
    let flags: Option<Vec<bool>> = band.map(|b| {
        frame
            .id
            .iter()
            .map(|id| b.get(id).copied().unwrap_or(false))
            .collect()
    });
    let p = VtkParticles {
        id: Some(&frame.id),
        x: &frame.x,
        y: &frame.y,
        radius: &frame.radius,
        rotation: &frame.rotation,
        size_class: &frame.size_class,
        sides: frame.sides.as_deref(),
        angle: frame.angle.as_deref(),
        velocity: None,
        band: flags.as_deref(),
    };
    write_polydata(path, &p, &[])
}
