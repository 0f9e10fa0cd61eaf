//! Convex polygons and their narrow phases (polygon–polygon, polygon–wall,
//! polygon–disk), one contact point per pair.
//!
//! # Choice of contact model
//!
//! This follows option 1 of `PHYSICS.md` ("Polygon (hexagon) contact"), the
//! PFC rigid-block approach:
//!
//! * **Normal and depth by the separating axis test (SAT).** For two convex
//!   polygons the minimum translation that separates them is along a face
//!   normal of one of them, so we evaluate the penetration depth along every
//!   outward face normal of `a` and of `b` and keep the shallowest. The depth
//!   along a face normal is found with a rotating-calipers walk over the
//!   other polygon's vertices (the supporting vertex only advances while the
//!   face normal turns counter-clockwise), so a pair costs O(n + m), not
//!   O(n·m); this matters because 64-gons are used as disk stand-ins.
//! * **Contact point at the centroid of the overlap polygon**, obtained by
//!   Sutherland–Hodgman clipping of one polygon by the other. Clipping starts
//!   with the reference face (the SAT face), which cuts the subject down to
//!   the thin overlap sliver at once, so the remaining clips are cheap. The
//!   centroid is computed about a local origin (a vertex of the sliver) to
//!   avoid cancellation for thin slivers. The point does not depend on
//!   which axis the SAT picked, and it slides continuously along a face as
//!   the bodies roll, which is how rotational resistance of faceted grains
//!   emerges. [`OverlapMeasure::Chord`] uses the chord normal and midpoint
//!   instead (the exact gradient of the overlap area); see its doc.
//! * **Hysteresis against normal flipping at corner–corner contacts.** At a
//!   corner–corner contact two (or more) axes have almost the same depth and a
//!   plain SAT would flip the normal between them under round-off-sized
//!   perturbations (for hexagons a 60° jump). The caller passes the normal of
//!   the same contact at the previous step (`prev`, world frame, from `a` to
//!   `b`). The candidate axis closest in direction to `prev` (cosine at least
//!   [`PREV_NORMAL_MIN_COS`]) is kept as long as its depth does not exceed the
//!   shallowest depth by more than the relative margin [`CONTACT_HYSTERESIS`]
//!   (1 %, plus an absolute floor of 1e-9 × the sum of bounding radii for
//!   just-touching contacts). 1 % is far above the relative depth noise
//!   caused by round-off or by a step's worth of jitter, yet small enough
//!   that keeping the "wrong" axis overestimates the depth by at most 1 %
//!   (≤ 1.5 % force with a Hertzian law) before the normal switches; the
//!   switch then happens once, cleanly, instead of chattering. Without `prev`
//!   the shallowest axis wins and ties go to the faces of `a`.
//! * **Curvature convention.** A polygon reports its circumradius
//!   ([`ConvexPolygon::bounding_radius`]) as radius of curvature — PFC's
//!   default for non-circular bodies, which gives Hertz-type laws a finite,
//!   size-consistent stiffness; a disk reports its radius; a wall reports
//!   `f64::INFINITY`.
//!
//! All narrow-phase functions are allocation-free: they use fixed stack
//! buffers, sized (by const generics) for 8, 16 or [`MAX_VERTICES`] = 64
//! vertices per polygon so that hexagons do not pay for zeroing 64-gon
//! buffers. The constructors enforce the 64 limit; a polygon built by hand
//! with more vertices makes the narrow phase panic.
//!
//! Frames: `angle` is the body rotation (counter-clockwise, radians); a body
//! vertex `v` is at `pos + R(angle) v` in the world.
//!
//! This module holds the polygon itself; the narrow phases are in `pair`
//! (polygon–polygon), `wall` and `disk`, built on `sat` (the separating-axis
//! test) and `clip` (the overlap region and what it measures).

mod clip;
mod disk;
mod pair;
mod sat;
#[cfg(test)]
mod tests;
mod wall;

use glam::DVec2;
use serde::{Deserialize, Serialize};

pub use disk::{polygon_disk, polygon_disk_rot};
pub use pair::{
    polygon_polygon, polygon_polygon_gap, polygon_polygon_noted, polygon_polygon_rot,
    polygon_polygon_rot_into,
};
pub use wall::{polygon_wall, polygon_wall_rot};

/// Largest number of vertices a [`ConvexPolygon`] may have (the narrow phase
/// uses fixed buffers of this size).
pub const MAX_VERTICES: usize = 64;

/// Polygons with at most this many vertices keep an inline copy of their
/// vertices and face lines (see [`ConvexPolygon::fast_vertices`]).
pub(super) const INLINE_VERTICES: usize = 8;

/// Relative depth margin by which another SAT axis must be shallower than
/// the previous contact's axis before the normal switches.
pub const CONTACT_HYSTERESIS: f64 = 1e-2;

/// The previous normal is matched to the candidate axis closest to it only if
/// their cosine is at least this (cos 20°); otherwise `prev` is ignored.
pub const PREV_NORMAL_MIN_COS: f64 = 0.939_692_620_785_908_4;

/// Absolute hysteresis floor, relative to the sum of the bounding radii.
const HYSTERESIS_ABS: f64 = 1e-9;

/// [`OverlapMeasure::Chord`]: the chord vector L·n is regularised as
/// L·n + n_SAT·ε²/(ε + L) with ε this times the sum of the bounding radii,
/// so that the normal tends continuously to the separating-axis normal as
/// the chord vanishes (first touch) and A/L never divides by zero, while a
/// chord of length L ≫ ε is perturbed by a relative (ε/L)² only.
const CHORD_EPS: f64 = 1e-9;

/// [`OverlapMeasure::Chord`]: the mean depth A/L is capped at this multiple
/// of the separating-axis depth. A guard only: A/L stays below the SAT depth
/// in shallow contacts, but it grows without bound as one polygon swallows
/// the other (the chord shrinks while the area does not).
const CHORD_DEPTH_CAP: f64 = 2.0;

/// A convex polygon in its body frame: vertices counter-clockwise, centroid at the origin.
///
/// Built by [`ConvexPolygon::regular`], [`ConvexPolygon::from_vertices`] or
/// [`ConvexPolygon::from_parts`], which also compute the face normals, the
/// circumradius and the mean side once (the narrow phase reads them for
/// every pair). `vertices` is read-only by convention: change the shape by
/// building a new polygon.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(from = "PolygonParts")]
pub struct ConvexPolygon {
    pub vertices: Vec<DVec2>,
    /// How the overlap handed to the contact law is measured.
    #[serde(default)]
    pub overlap: OverlapMeasure,
    #[serde(skip)]
    normals: Vec<DVec2>,
    /// Face lines (outward normal n, offset n·v): n·x ≤ offset inside.
    #[serde(skip)]
    lines: Vec<(DVec2, f64)>,
    /// Copies of the vertices and face lines of a polygon with at most
    /// [`INLINE_VERTICES`] vertices, stored in the polygon itself so that the
    /// narrow phase reads them without chasing two heap pointers per pair.
    #[serde(skip)]
    inline_vertices: [DVec2; INLINE_VERTICES],
    #[serde(skip)]
    inline_lines: [(DVec2, f64); INLINE_VERTICES],
    #[serde(skip)]
    circumradius: f64,
    #[serde(skip)]
    mean_side: f64,
}

/// What a serialised [`ConvexPolygon`] holds; the rest is recomputed.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PolygonParts {
    vertices: Vec<DVec2>,
    #[serde(default)]
    overlap: OverlapMeasure,
}

impl From<PolygonParts> for ConvexPolygon {
    fn from(p: PolygonParts) -> Self {
        ConvexPolygon::from_parts(p.vertices, p.overlap)
    }
}

/// The overlap a polygon contact reports to the law.
///
/// `Deepest` is the separating-axis penetration depth (the deepest vertex).
/// It has a cusp for nearly aligned face–face contacts (depth δ + s·|θ|/2
/// for a small relative rotation θ), which feeds energy into dense, highly
/// loaded packings: the quick hexagon biaxial scene never equilibrates with
/// it (unbalanced-force ratio stays ≈ 1e-2, kinetic energy 4e-4 J).
/// `Mean` is the mean depth A/L of the overlap region (area over its extent
/// across the normal): smooth in θ, equal to δ for a face contact and δ/2 for
/// a vertex entering a face; with it the same packing equilibrates
/// (unbalanced ratio 1e-5). Its weakness: a head-on corner–corner hit of
/// two hexagons gains about 6 % kinetic energy (Deepest: < 1 %).
///
/// `Chord` is the energy-conserving area contact of Feng, Han & Owen (2012):
/// the normal is the unit normal of the chord joining the two points where
/// the boundaries cross (the exact direction of the gradient of the overlap
/// area A), the point is the chord midpoint (the exact line of action of
/// that gradient, so the torques are consistent and angular momentum is
/// conserved), and the overlap is the mean depth A/L with L the chord
/// length. The normal turns continuously, so no hysteresis is needed at
/// corner–corner contacts. Degenerate cases: a vanishing chord is
/// regularised towards the SAT normal (see `CHORD_EPS`); nested polygons
/// (no chord) and a degenerate overlap fall back to the `Deepest` contact;
/// A/L is capped at twice the SAT depth (never reached in shallow
/// contacts). Measured weakness: A/L is not a function of the area alone, so
/// the force is still not conservative (elastic hexagon collisions gain up
/// to 2.1 %, lose up to 16 %), and a uniform line load gives a flat face no
/// rotational stiffness while the whole face touches; the quick hexagon
/// packing does not equilibrate with it (unbalanced ratio 3e-2).
/// Polygon–wall: normal = wall normal, point = midpoint of the part of the
/// wall line inside the polygon, overlap = A/L.
///
/// `Conservative` is the area potential of Feng, Han & Owen (2012): the
/// overlap handed to the law is δ = A/ℓ, with A the overlap area and ℓ a
/// length fixed per pair (the shorter mean side of the two polygons; the
/// polygon's mean side against a wall), so that δ is the depth of a face
/// pressed on a face. δ is a C¹ function of the configuration, its
/// gradient is the chord normal × L/ℓ acting through the chord midpoint,
/// and the contact applies exactly that: normal = chord normal, point =
/// chord midpoint, `ContactPoint::force_scale` = L/ℓ (L the chord length).
/// The elastic force is then −f(δ)·∂δ/∂x: it has the potential energy
/// ∫f dδ, and the force changes continuously (no jump when a face starts
/// to tip onto a corner). Consequences of the choice: a corner entering a
/// face (A = L·d/2, L ∝ d) is much softer than a face (F ∝ d³ for the
/// linear law, d⁴ for Hertz), and a face resting fully on a face has no
/// rotational stiffness until one end lifts (|θ| < 2δ/s), like `Chord`.
/// Nested polygons (no chord) fall back to the `Mean` contact.
///
/// `Winkler` is an elastic-foundation potential (see [`super::winkler`]):
/// the overlap region is a bed of springs along the chord, energy ∝
/// W = ∫g² dX (g the region's thickness across the chord), δ = √(W/ℓ) with
/// ℓ as for `Conservative`. It is C¹ and its gradient is computed exactly
/// (in closed form), so it conserves energy like `Conservative`, but a face
/// on a face has the rotational stiffness of a real face (W gains s³θ²/12)
/// and a corner is stiffer (F ∝ d² for the linear law). Degenerate regions
/// (nested polygons, several chords) fall back to the `Mean` contact.
///
/// When the two polygons of a pair ask for different measures, the later
/// one in the order `Deepest` < `Mean` < `Chord` < `Conservative` <
/// `Winkler` is used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub enum OverlapMeasure {
    #[default]
    Deepest,
    Mean,
    Chord,
    Conservative,
    Winkler,
}

impl ConvexPolygon {
    /// A polygon from vertices that are already counter-clockwise, convex
    /// and centred (not checked; use [`ConvexPolygon::from_vertices`] for
    /// user input), with its derived geometry computed.
    pub fn from_parts(vertices: Vec<DVec2>, overlap: OverlapMeasure) -> Self {
        let n = vertices.len();
        let normals: Vec<DVec2> = (0..n)
            .map(|i| edge_normal(vertices[i], vertices[(i + 1) % n]))
            .collect();
        let lines: Vec<(DVec2, f64)> = normals
            .iter()
            .zip(&vertices)
            .map(|(nrm, v)| (*nrm, nrm.dot(*v)))
            .collect();
        let mut inline_vertices = [DVec2::ZERO; INLINE_VERTICES];
        let mut inline_lines = [(DVec2::ZERO, 0.0); INLINE_VERTICES];
        if n <= INLINE_VERTICES {
            inline_vertices[..n].copy_from_slice(&vertices);
            inline_lines[..n].copy_from_slice(&lines);
        }
        let circumradius = vertices
            .iter()
            .map(|v| v.length_squared())
            .fold(0.0, f64::max)
            .sqrt();
        let per: f64 = (0..n)
            .map(|i| vertices[i].distance(vertices[(i + 1) % n]))
            .sum();
        Self {
            vertices,
            overlap,
            normals,
            lines,
            inline_vertices,
            inline_lines,
            circumradius,
            mean_side: if n > 0 { per / n as f64 } else { 0.0 },
        }
    }

    /// The same polygon with another overlap measure.
    pub fn with_overlap(mut self, overlap: OverlapMeasure) -> Self {
        self.overlap = overlap;
        self
    }

    /// Regular polygon with `sides` sides and inscribed radius (apothem)
    /// `inscribed_radius`, with face 0 flat at the bottom (outward normal
    /// along −y) at angle 0. For a hexagon: side 2r/√3, circumradius
    /// r/cos 30°, area 2√3 r², corners pointing along ±x.
    pub fn regular(sides: usize, inscribed_radius: f64) -> Result<Self, String> {
        if sides < 3 {
            return Err(format!(
                "a regular polygon needs at least 3 sides, got {sides}"
            ));
        }
        if sides > MAX_VERTICES {
            return Err(format!(
                "a polygon may have at most {MAX_VERTICES} sides, got {sides}"
            ));
        }
        if !(inscribed_radius.is_finite() && inscribed_radius > 0.0) {
            return Err(format!(
                "the inscribed radius of a regular polygon must be positive and finite, got {inscribed_radius}"
            ));
        }
        let n = sides as f64;
        let half = std::f64::consts::PI / n;
        let circum = inscribed_radius / half.cos();
        let start = -std::f64::consts::FRAC_PI_2 - half;
        let vertices = (0..sides)
            .map(|i| DVec2::from_angle(start + 2.0 * half * i as f64) * circum)
            .collect();
        Ok(Self::from_parts(vertices, OverlapMeasure::Deepest))
    }

    /// Polygon from vertices in any frame, counter-clockwise. Duplicate and
    /// collinear vertices are dropped; the result is recentred so that its
    /// centroid is at the origin (the caller places the body at the old
    /// centroid if it cares). Errors: fewer than 3 vertices, more than
    /// [`MAX_VERTICES`], non-finite coordinates, zero area, non-convex or
    /// self-intersecting outline, clockwise order.
    pub fn from_vertices(vertices: Vec<DVec2>) -> Result<Self, String> {
        if vertices.len() < 3 {
            return Err(format!(
                "a polygon needs at least 3 vertices, got {}",
                vertices.len()
            ));
        }
        if vertices.len() > MAX_VERTICES {
            return Err(format!(
                "a polygon may have at most {MAX_VERTICES} vertices, got {}",
                vertices.len()
            ));
        }
        if vertices.iter().any(|v| !v.is_finite()) {
            return Err("polygon vertices must be finite".to_string());
        }
        let scale = vertices
            .iter()
            .map(|v| (*v - vertices[0]).length())
            .fold(0.0, f64::max);
        if scale == 0.0 {
            return Err("degenerate polygon: all vertices coincide (zero area)".to_string());
        }
        let tol = 1e-12 * scale;
        // Drop (near-)duplicates, then collinear vertices, until stable.
        let mut v: Vec<DVec2> = Vec::with_capacity(vertices.len());
        for p in &vertices {
            if v.last().is_none_or(|q| (*p - *q).length() > tol) {
                v.push(*p);
            }
        }
        while v.len() > 1 && (v[0] - v[v.len() - 1]).length() <= tol {
            v.pop();
        }
        loop {
            let n = v.len();
            if n < 3 {
                break;
            }
            let drop = (0..n).find(|&i| {
                let (p, q, r) = (v[(i + n - 1) % n], v[i], v[(i + 1) % n]);
                let (e1, e2) = (q - p, r - q);
                e1.perp_dot(e2).abs() <= 1e-12 * e1.length() * e2.length() && e1.dot(e2) > 0.0
            });
            match drop {
                Some(i) => {
                    v.remove(i);
                }
                None => break,
            }
        }
        let n = v.len();
        if n < 3 {
            return Err(
                "degenerate polygon: vertices are collinear or coincide (zero area)".to_string(),
            );
        }
        // Signed area and convexity: all turns of one sign, winding once.
        let area2: f64 = (0..n).map(|i| v[i].perp_dot(v[(i + 1) % n])).sum();
        if area2.abs() <= 1e-12 * scale * scale {
            return Err("degenerate polygon: zero area".to_string());
        }
        let (mut pos, mut neg, mut turning) = (0usize, 0usize, 0.0f64);
        for i in 0..n {
            let e1 = v[(i + 1) % n] - v[i];
            let e2 = v[(i + 2) % n] - v[(i + 1) % n];
            let c = e1.perp_dot(e2);
            if c > 0.0 {
                pos += 1;
            } else if c < 0.0 {
                neg += 1;
            }
            turning += c.atan2(e1.dot(e2));
        }
        let winds_once = (turning.abs() - std::f64::consts::TAU).abs() < 1e-6;
        if (pos > 0 && neg > 0) || !winds_once {
            return Err(
                "polygon is not convex (or its outline self-intersects); give the vertices of a convex polygon in counter-clockwise order"
                    .to_string(),
            );
        }
        if area2 < 0.0 {
            return Err(
                "polygon vertices are in clockwise order; give them counter-clockwise (reverse the list)"
                    .to_string(),
            );
        }
        let c = polygon_centroid(&v);
        Ok(Self::from_parts(
            v.into_iter().map(|p| p - c).collect(),
            OverlapMeasure::Deepest,
        ))
    }

    /// Number of vertices (= number of faces).
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// True if the polygon has no vertices (never for a constructed polygon).
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Area centroid in the body frame (the origin for a well-formed polygon).
    pub fn centroid(&self) -> DVec2 {
        polygon_centroid(&self.vertices)
    }

    /// Area (m²).
    pub fn area(&self) -> f64 {
        polygon_area(&self.vertices)
    }

    /// Polar second moment of area about the centroid (the origin) divided by
    /// the area (m²); polar inertia = mass × this.
    pub fn inertia_per_mass(&self) -> f64 {
        let n = self.vertices.len();
        let (mut num, mut den) = (0.0, 0.0);
        for i in 0..n {
            let (a, b) = (self.vertices[i], self.vertices[(i + 1) % n]);
            let c = a.perp_dot(b);
            num += c * (a.dot(a) + a.dot(b) + b.dot(b));
            den += c;
        }
        num / (6.0 * den)
    }

    /// Perimeter divided by the number of sides (the side of a regular
    /// polygon): the length ℓ of [`OverlapMeasure::Conservative`].
    pub fn mean_side(&self) -> f64 {
        self.mean_side
    }

    /// Circumradius about the centroid: the radius of the smallest centred
    /// circle enclosing the polygon. Also the radius of curvature the narrow
    /// phase reports for a polygon.
    pub fn bounding_radius(&self) -> f64 {
        self.circumradius
    }

    /// Inscribed radius about the centroid: the smallest distance from the
    /// centroid to a face line.
    pub fn inscribed_radius(&self) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|i| self.face_normal(i).dot(self.vertices[i]))
            .fold(f64::INFINITY, f64::min)
    }

    /// Copy with every length scaled by `f`.
    pub fn scaled(&self, f: f64) -> Self {
        Self::from_parts(self.vertices.iter().map(|v| *v * f).collect(), self.overlap)
    }

    /// Outward unit normal of face `i` (from vertex `i` to vertex `i + 1`),
    /// body frame.
    pub fn face_normal(&self, i: usize) -> DVec2 {
        self.normals[i]
    }

    /// Outward unit face normals in the body frame, face `i` from vertex `i`
    /// to vertex `i + 1`.
    pub fn face_normals(&self) -> impl Iterator<Item = DVec2> + '_ {
        self.normals.iter().copied()
    }

    /// World-frame vertices of the body at `pos` rotated by `angle`, without
    /// allocating.
    pub fn world_vertices_iter(&self, pos: DVec2, angle: f64) -> impl Iterator<Item = DVec2> + '_ {
        let rot = DVec2::from_angle(angle);
        self.vertices.iter().map(move |v| pos + rot.rotate(*v))
    }

    /// World-frame vertices into `out` (cleared first; reuse it to avoid
    /// allocations).
    pub fn world_vertices(&self, pos: DVec2, angle: f64, out: &mut Vec<DVec2>) {
        out.clear();
        out.extend(self.world_vertices_iter(pos, angle));
    }

    /// The vertices, from the inline copy when there is one.
    #[inline(always)]
    pub(super) fn fast_vertices(&self) -> &[DVec2] {
        let n = self.vertices.len();
        if n <= INLINE_VERTICES {
            &self.inline_vertices[..n]
        } else {
            &self.vertices
        }
    }

    /// The inline copies of the vertices and face lines (the first n
    /// entries; only for n ≤ [`INLINE_VERTICES`]).
    #[inline(always)]
    pub(super) fn inline_parts(
        &self,
    ) -> (&[DVec2; INLINE_VERTICES], &[(DVec2, f64); INLINE_VERTICES]) {
        (&self.inline_vertices, &self.inline_lines)
    }

    /// The face lines (outward normal, offset), from the inline copy when
    /// there is one.
    #[inline(always)]
    pub(super) fn face_lines(&self) -> &[(DVec2, f64)] {
        let n = self.lines.len();
        if n <= INLINE_VERTICES {
            &self.inline_lines[..n]
        } else {
            &self.lines
        }
    }

    fn check_size(&self) {
        assert!(
            self.vertices.len() >= 3 && self.vertices.len() <= MAX_VERTICES,
            "ConvexPolygon narrow phase supports 3..={MAX_VERTICES} vertices, got {}",
            self.vertices.len()
        );
    }
}

/// Outward unit normal of the edge a→b of a counter-clockwise polygon.
#[inline]
fn edge_normal(a: DVec2, b: DVec2) -> DVec2 {
    let e = b - a;
    DVec2::new(e.y, -e.x) / e.length()
}

/// Inverse of a rotation given as (cos, sin).
#[inline]
fn inv(rot: DVec2) -> DVec2 {
    DVec2::new(rot.x, -rot.y)
}

/// Area centroid of a polygon, computed about its first vertex (robust for
/// thin slivers). Falls back to the vertex average when the area is zero or
/// the result leaves the bounding box (round-off on a degenerate sliver).
fn polygon_centroid(p: &[DVec2]) -> DVec2 {
    let n = p.len();
    if n == 0 {
        return DVec2::ZERO;
    }
    let o = p[0];
    let (mut a2, mut c) = (0.0, DVec2::ZERO);
    let (mut lo, mut hi) = (o, o);
    let mut sum = DVec2::ZERO;
    for i in 0..n {
        let (u, w) = (p[i] - o, p[(i + 1) % n] - o);
        let cr = u.perp_dot(w);
        a2 += cr;
        c += (u + w) * cr;
        lo = lo.min(p[i]);
        hi = hi.max(p[i]);
        sum += p[i];
    }
    let avg = sum / n as f64;
    if a2 > 0.0 {
        let g = o + c / (3.0 * a2);
        let slack = 1e-9 * (hi - lo).max_element();
        if g.is_finite()
            && g.cmpge(lo - DVec2::splat(slack)).all()
            && g.cmple(hi + DVec2::splat(slack)).all()
        {
            return g;
        }
    }
    avg
}

/// Area of a counter-clockwise polygon, about its first vertex.
fn polygon_area(p: &[DVec2]) -> f64 {
    let o = p[0];
    let mut a2 = 0.0;
    for i in 1..p.len().saturating_sub(1) {
        a2 += (p[i] - o).perp_dot(p[i + 1] - o);
    }
    (0.5 * a2).max(0.0)
}
