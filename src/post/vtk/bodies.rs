//! Particles as their outlines (`.vtp`, ASCII XML PolyData) and contact force lines.
//!
//! Every particle is one cell: a polygon as a VTK polygon through its world vertices, a disk as
//! a vertex cell at its centre (drawn to scale with ParaView's Glyph filter: 2D circle, scale
//! array `radius`, scale factor 2). Disks come first in the file, then polygons (VTK orders
//! vertex cells before polygon cells), each group in the order given. Cell data, one value per
//! particle: `id`, `size_class`, `sides` (0 = disk), `radius` (disk radius, polygon
//! circumradius, m), `rotation_deg` (cumulative rotation, since the start of shear in a
//! biaxial test), `angle_deg` (orientation), `velocity` (m/s, 3 components), `spin` (rad/s) and,
//! when known, `band` (0/1). A file with disks repeats these arrays as point data (each point
//! has its particle's value, but `radius` is 0 at polygon vertices so that glyphs draw disks
//! only), for glyphs to scale and colour by; a file of polygons only has no point data.
use super::{array, check_len, num};
use crate::post::AnalysisError;
use std::fmt::Write as _;

/// One snapshot of the particles (one entry per particle in every array but `vertices`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodySnapshot {
    /// Particle ids.
    pub id: Vec<u64>,
    /// Centre x (m).
    pub x: Vec<f64>,
    /// Centre y (m).
    pub y: Vec<f64>,
    /// Disk radius or polygon circumradius (m).
    pub radius: Vec<f64>,
    /// Cumulative rotation (rad).
    pub rotation: Vec<f64>,
    /// Orientation (rad).
    pub angle: Vec<f64>,
    /// Linear velocity (m/s).
    pub velocity: Vec<[f64; 2]>,
    /// Angular velocity (rad/s).
    pub spin: Vec<f64>,
    /// Size class (0 small, 1 big, … by species).
    pub size_class: Vec<u8>,
    /// Vertices of each particle's outline (0 = disk).
    pub sides: Vec<u32>,
    /// The polygons' world vertices (m), particle after particle, `sides[k]` for particle `k`.
    pub vertices: Vec<[f64; 2]>,
    /// Shear band membership, when known.
    pub band: Option<Vec<bool>>,
}

impl BodySnapshot {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True without particles.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    /// Points of the file: one per disk, one per polygon vertex.
    pub fn point_count(&self) -> usize {
        self.sides.iter().map(|&s| (s as usize).max(1)).sum()
    }

    /// Every array has one value per particle and the vertices add up to the sides.
    fn check(&self) -> Result<(), AnalysisError> {
        let n = self.id.len();
        check_len("x", self.x.len(), n)?;
        check_len("y", self.y.len(), n)?;
        check_len("radius", self.radius.len(), n)?;
        check_len("rotation", self.rotation.len(), n)?;
        check_len("angle", self.angle.len(), n)?;
        check_len("velocity", self.velocity.len(), n)?;
        check_len("spin", self.spin.len(), n)?;
        check_len("size_class", self.size_class.len(), n)?;
        check_len("sides", self.sides.len(), n)?;
        if let Some(b) = &self.band {
            check_len("band", b.len(), n)?;
        }
        if let Some(k) = self.sides.iter().position(|&s| s == 1 || s == 2) {
            return Err(AnalysisError::Vtk(format!(
                "particle {} has an outline of {} vertices (0 for a disk, at least 3 for a polygon)",
                self.id[k], self.sides[k]
            )));
        }
        let want: usize = self.sides.iter().map(|&s| s as usize).sum();
        if want != self.vertices.len() {
            return Err(AnalysisError::Vtk(format!(
                "{} polygon vertices for outlines of {want} vertices in all",
                self.vertices.len()
            )));
        }
        Ok(())
    }
}

/// The file's cell order (disks, then polygons) and, per particle, where its vertices start.
struct Layout {
    cells: Vec<usize>,
    first_vertex: Vec<usize>,
    disks: usize,
}

fn layout(b: &BodySnapshot) -> Layout {
    let mut first_vertex = Vec::with_capacity(b.len());
    let mut at = 0;
    for &s in &b.sides {
        first_vertex.push(at);
        at += s as usize;
    }
    let disks: Vec<usize> = (0..b.len()).filter(|&k| b.sides[k] == 0).collect();
    let n_disks = disks.len();
    let mut cells = disks;
    cells.extend((0..b.len()).filter(|&k| b.sides[k] > 0));
    Layout {
        cells,
        first_vertex,
        disks: n_disks,
    }
}

/// The particle arrays, one value per entry of `owners` (particle indices); as point data
/// (`points`), `radius` is 0 at polygon vertices.
fn particle_arrays(s: &mut String, b: &BodySnapshot, owners: &[usize], points: bool) {
    let it = || owners.iter().copied();
    array(s, "Float64", "radius", 1, it(), |k| {
        if points && b.sides[k] > 0 {
            "0".into()
        } else {
            num(b.radius[k])
        }
    });
    array(s, "Int64", "id", 1, it(), |k| b.id[k].to_string());
    array(s, "UInt8", "size_class", 1, it(), |k| {
        b.size_class[k].to_string()
    });
    array(s, "Int32", "sides", 1, it(), |k| b.sides[k].to_string());
    array(s, "Float64", "rotation_deg", 1, it(), |k| {
        num(b.rotation[k].to_degrees())
    });
    array(s, "Float64", "angle_deg", 1, it(), |k| {
        num(b.angle[k].to_degrees())
    });
    array(s, "Float64", "velocity", 3, it(), |k| {
        format!("{} {} 0", num(b.velocity[k][0]), num(b.velocity[k][1]))
    });
    array(s, "Float64", "spin", 1, it(), |k| num(b.spin[k]));
    if let Some(band) = &b.band {
        array(s, "UInt8", "band", 1, it(), |k| {
            if band[k] { "1".into() } else { "0".into() }
        });
    }
}

/// Build the outline `.vtp` document (no file I/O).
pub fn bodies_vtp_string(b: &BodySnapshot) -> Result<String, AnalysisError> {
    b.check()?;
    let lay = layout(b);
    let n_points = b.point_count();
    let n_polys = b.len() - lay.disks;
    // The particle owning each point, in point order.
    let mut owners = Vec::with_capacity(n_points);
    for &k in &lay.cells {
        owners.extend(std::iter::repeat_n(k, (b.sides[k] as usize).max(1)));
    }
    let mut s = String::with_capacity(120 * n_points + 200 * b.len() + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n_points}\" NumberOfVerts=\"{}\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"{n_polys}\">",
        lay.disks
    );
    if lay.disks > 0 {
        s.push_str("      <PointData Scalars=\"radius\">\n");
        particle_arrays(&mut s, b, &owners, true);
    } else {
        s.push_str("      <PointData>\n");
    }
    s.push_str("      </PointData>\n      <CellData Scalars=\"rotation_deg\">\n");
    particle_arrays(&mut s, b, &lay.cells, false);
    s.push_str("      </CellData>\n      <Points>\n");
    let point = |k: usize, v: usize| -> [f64; 2] {
        if b.sides[k] == 0 {
            [b.x[k], b.y[k]]
        } else {
            b.vertices[lay.first_vertex[k] + v]
        }
    };
    let coords = lay
        .cells
        .iter()
        .flat_map(|&k| (0..(b.sides[k] as usize).max(1)).map(move |v| (k, v)));
    array(&mut s, "Float64", "Points", 3, coords, |(k, v)| {
        let p = point(k, v);
        format!("{} {} 0", num(p[0]), num(p[1]))
    });
    s.push_str("      </Points>\n      <Verts>\n");
    array(&mut s, "Int64", "connectivity", 1, 0..lay.disks, |i| {
        i.to_string()
    });
    array(&mut s, "Int64", "offsets", 1, 1..=lay.disks, |i| {
        i.to_string()
    });
    s.push_str("      </Verts>\n      <Polys>\n");
    array(
        &mut s,
        "Int64",
        "connectivity",
        1,
        lay.disks..n_points,
        |i| i.to_string(),
    );
    let mut end = lay.disks;
    let offsets = lay.cells[lay.disks..].iter().map(|&k| {
        end += b.sides[k] as usize;
        end
    });
    array(&mut s, "Int64", "offsets", 1, offsets, |i| i.to_string());
    s.push_str("      </Polys>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    Ok(s)
}

/// A contact line between the centres of particles `i` and `j` (indices into the centres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceLine {
    /// First particle index.
    pub i: usize,
    /// Second particle index.
    pub j: usize,
    /// Normal force (N).
    pub normal: f64,
    /// Tangential force (N, signed).
    pub tangential: f64,
}

/// Build the contact `.vtp` document: points = particle centres (with `id` point data), one
/// line cell per contact with cell data `normal_force` and `tangential_force` (N).
pub fn force_lines_vtp_string(
    id: &[u64],
    x: &[f64],
    y: &[f64],
    lines: &[ForceLine],
) -> Result<String, AnalysisError> {
    let n = id.len();
    check_len("x", x.len(), n)?;
    check_len("y", y.len(), n)?;
    if let Some(c) = lines.iter().find(|c| c.i >= n || c.j >= n) {
        return Err(AnalysisError::Vtk(format!(
            "contact ({}, {}) refers past the {n} particles",
            c.i, c.j
        )));
    }
    let nl = lines.len();
    let mut s = String::with_capacity(64 * n + 80 * nl + 1024);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfVerts=\"0\" NumberOfLines=\"{nl}\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">"
    );
    s.push_str("      <PointData>\n");
    array(&mut s, "Int64", "id", 1, id.iter(), |v| v.to_string());
    s.push_str("      </PointData>\n      <CellData Scalars=\"normal_force\">\n");
    array(&mut s, "Float64", "normal_force", 1, lines.iter(), |c| {
        num(c.normal)
    });
    array(
        &mut s,
        "Float64",
        "tangential_force",
        1,
        lines.iter(),
        |c| num(c.tangential),
    );
    s.push_str("      </CellData>\n      <Points>\n");
    array(&mut s, "Float64", "Points", 3, 0..n, |i| {
        format!("{} {} 0", num(x[i]), num(y[i]))
    });
    s.push_str("      </Points>\n      <Lines>\n");
    let ends = lines.iter().flat_map(|c| [c.i, c.j]);
    array(&mut s, "Int64", "connectivity", 1, ends, |i| i.to_string());
    array(
        &mut s,
        "Int64",
        "offsets",
        1,
        (1..=nl).map(|k| 2 * k),
        |i| i.to_string(),
    );
    s.push_str("      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n");
    Ok(s)
}
