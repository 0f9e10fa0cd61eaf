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
use std::mem::MaybeUninit;

use glam::DVec2;
use serde::{Deserialize, Serialize};

use super::corner::{self, Corner};
use super::fixed::FixedVec;
use super::{ContactPoint, winkler};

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

/// Fixed-capacity vertex buffer for clipping. The intersection of two convex
/// polygons with n and m vertices has at most n + m vertices, and each
/// Sutherland–Hodgman step adds at most one vertex, so a capacity of
/// 2·N + 2 suffices for polygons of up to N vertices.
///
/// `on_clip[k]` records where the edge from vertex k to vertex k + 1 comes
/// from: `true` if it lies on a clipping line (the boundary of the clipper),
/// `false` if it is a piece of an edge of the subject. The chord of
/// [`OverlapMeasure::Chord`] is read off these flags.
///
/// `edge[k]` is the index of the face that edge lies on: a face of the
/// subject when `on_clip[k]` is false, of the clipper otherwise. The
/// provenance of each vertex of [`OverlapMeasure::Winkler`] (subject
/// vertex, clipper vertex or face crossing) is read off both.
struct ClipBuf<const C: usize> {
    v: [MaybeUninit<DVec2>; C],
    on_clip: [MaybeUninit<bool>; C],
    edge: [MaybeUninit<u16>; C],
    len: usize,
}

impl<const C: usize> ClipBuf<C> {
    /// An empty buffer; the storage is left uninitialised (only the first
    /// `len` entries are ever read), so a pair does not pay for zeroing it.
    #[inline(always)]
    fn new() -> Self {
        Self {
            v: [const { MaybeUninit::uninit() }; C],
            on_clip: [const { MaybeUninit::uninit() }; C],
            edge: [const { MaybeUninit::uninit() }; C],
            len: 0,
        }
    }
    #[inline(always)]
    fn push(&mut self, p: DVec2, on_clip: bool, edge: u16) {
        // Capacity cannot be exceeded for valid inputs (see above).
        if self.len < C {
            self.v[self.len] = MaybeUninit::new(p);
            self.on_clip[self.len] = MaybeUninit::new(on_clip);
            self.edge[self.len] = MaybeUninit::new(edge);
            self.len += 1;
        }
    }
    /// Write entry `i` (without touching `len`; the clip loops keep the
    /// count in a register and set `len` once) and return the next index.
    #[inline(always)]
    fn put(&mut self, i: usize, p: DVec2, on_clip: bool, edge: u16) -> usize {
        if i < C {
            self.v[i] = MaybeUninit::new(p);
            self.on_clip[i] = MaybeUninit::new(on_clip);
            self.edge[i] = MaybeUninit::new(edge);
            i + 1
        } else {
            i
        }
    }
    /// Load a subject polygon: edge k runs from vertex k to vertex k + 1.
    fn load(&mut self, subject: impl IntoIterator<Item = DVec2>) {
        self.len = 0;
        for (k, p) in subject.into_iter().enumerate() {
            self.push(p, false, k as u16);
        }
    }
    /// The first `len` entries of `buf`.
    #[inline(always)]
    fn init<T>(buf: &[MaybeUninit<T>; C], len: usize) -> &[T] {
        // SAFETY: `push` writes every entry below `len` (and `len ≤ C`);
        // `MaybeUninit<T>` has the layout of `T`.
        unsafe { std::slice::from_raw_parts(buf.as_ptr().cast::<T>(), len) }
    }
    #[inline(always)]
    fn as_slice(&self) -> &[DVec2] {
        Self::init(&self.v, self.len)
    }
    /// `on_clip` of each edge.
    #[inline(always)]
    fn tags(&self) -> &[bool] {
        Self::init(&self.on_clip, self.len)
    }
    /// `edge` (face index) of each edge.
    #[inline(always)]
    fn edges(&self) -> &[u16] {
        Self::init(&self.edge, self.len)
    }
    /// The region with its edge provenance, as [`winkler::potential`] reads it.
    fn winkler_region(&self) -> winkler::Region<'_> {
        winkler::Region {
            v: self.as_slice(),
            on_clip: self.tags(),
            edge: self.edges(),
        }
    }
}

/// Sutherland–Hodgman step: keep the part of `input` with `nrm·x ≤ d`
/// (clipper face `face`). Edge provenance: an entry point starts the rest
/// of the entering edge, a kept vertex keeps its edge, an exit point starts
/// an edge on the clip line.
fn clip_half_plane<const C: usize>(
    input: &ClipBuf<C>,
    nrm: DVec2,
    d: f64,
    face: u16,
    out: &mut ClipBuf<C>,
) {
    let mut dist = FixedVec::<f64, C>::new();
    for p in input.as_slice() {
        dist.push(nrm.dot(*p) - d);
    }
    clip_half_plane_dist(input, &dist, face as usize, out);
}

/// [`clip_half_plane`] with the vertices' signed distances `dist` to the
/// line given (positive outside).
#[inline(always)]
fn clip_half_plane_dist<const C: usize>(
    input: &ClipBuf<C>,
    dist: &[f64],
    face: usize,
    out: &mut ClipBuf<C>,
) {
    out.len = 0;
    let k = input.len;
    if k == 0 {
        return;
    }
    let face = face as u16;
    let (v, tags, edges) = (input.as_slice(), input.tags(), input.edges());
    let mut prev = v[k - 1];
    let (mut tag_prev, mut edge_prev) = (tags[k - 1], edges[k - 1]);
    let mut dp = dist[k - 1];
    let mut n = 0;
    for i in 0..k {
        let cur = v[i];
        let (tag_cur, edge_cur) = (tags[i], edges[i]);
        let dc = dist[i];
        if dc <= 0.0 {
            if dp > 0.0 {
                n = out.put(
                    n,
                    prev + (cur - prev) * (dp / (dp - dc)),
                    tag_prev,
                    edge_prev,
                );
            }
            n = out.put(n, cur, tag_cur, edge_cur);
        } else if dp <= 0.0 {
            n = out.put(n, prev + (cur - prev) * (dp / (dp - dc)), true, face);
        }
        prev = cur;
        tag_prev = tag_cur;
        edge_prev = edge_cur;
        dp = dc;
    }
    out.len = n;
}

/// Intersection of convex `subject` with a convex clipper given by its
/// face lines (`lines[i]` = (outward normal, offset) of clipper face i, same
/// frame, counter-clockwise), starting with clipper face `start`. Returns
/// the buffer holding the result.
fn clip_convex<'a, const C: usize>(
    subject: &[DVec2],
    lines: &[(DVec2, f64)],
    start: usize,
    b1: &'a mut ClipBuf<C>,
    b2: &'a mut ClipBuf<C>,
) -> &'a ClipBuf<C> {
    let n = lines.len();
    let k = subject.len();
    // The first (reference-face) clip reads the subject directly: vertex i
    // starts the subject's edge i.
    b1.len = 0;
    if k == 0 {
        return b1;
    }
    let (nrm, d) = lines[start];
    let mut prev = subject[k - 1];
    let mut dp = nrm.dot(prev) - d;
    let mut e_prev = k - 1;
    let mut len = 0;
    for (i, &cur) in subject.iter().enumerate() {
        let dc = nrm.dot(cur) - d;
        if dc <= 0.0 {
            if dp > 0.0 {
                let q = prev + (cur - prev) * (dp / (dp - dc));
                len = b1.put(len, q, false, e_prev as u16);
            }
            len = b1.put(len, cur, false, i as u16);
        } else if dp <= 0.0 {
            let q = prev + (cur - prev) * (dp / (dp - dc));
            len = b1.put(len, q, true, start as u16);
        }
        prev = cur;
        dp = dc;
        e_prev = i;
    }
    b1.len = len;
    if b1.len == 0 {
        return b1;
    }
    let (mut src, mut dst) = (b1, b2);
    // Bounding box of the region after the first clip; the region only
    // shrinks, so it stays valid and lets faces far from the sliver be
    // skipped with one dot product (a face whose line leaves the whole box
    // inside cuts nothing).
    let (mut lo, mut hi) = (src.as_slice()[0], src.as_slice()[0]);
    for p in &src.as_slice()[1..] {
        // Plain comparisons (minsd/maxsd; the vertices are finite).
        lo.x = if p.x < lo.x { p.x } else { lo.x };
        lo.y = if p.y < lo.y { p.y } else { lo.y };
        hi.x = if p.x > hi.x { p.x } else { hi.x };
        hi.y = if p.y > hi.y { p.y } else { hi.y };
    }
    let (centre, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let slack = 1e-12 * (half.x + half.y + centre.abs().max_element());
    for s in 1..n {
        let i = if start + s >= n {
            start + s - n
        } else {
            start + s
        };
        let (nrm, d) = lines[i];
        if nrm.dot(centre) + nrm.abs().dot(half) + slack <= d {
            continue;
        }
        // Signed distances of the vertices to the line, reused by the clip.
        let mut dist = FixedVec::<f64, C>::new();
        let mut outside = false;
        for p in src.as_slice() {
            let x = nrm.dot(*p) - d;
            outside |= x > 0.0;
            dist.push(x);
        }
        if !outside {
            continue;
        }
        clip_half_plane_dist(src, &dist, i, dst);
        std::mem::swap(&mut src, &mut dst);
        if src.len == 0 {
            break;
        }
    }
    src
}

/// Penetration depth of `other` into `reference` along every outward face
/// normal of `reference`: `depth[i] = max_ref(n_i·x) − min_other(n_i·x)`.
/// Rotating-calipers walk, O(n + m). Returns false as soon as some depth is
/// negative (a separating axis).
fn face_depths(reference: &[DVec2], normals: &[DVec2], other: &[DVec2], depth: &mut [f64]) -> bool {
    let m = other.len();
    let n0 = normals[0];
    let mut j = 0;
    let mut fj = n0.dot(other[0]);
    for (k, w) in other.iter().enumerate().skip(1) {
        let f = n0.dot(*w);
        if f < fj {
            fj = f;
            j = k;
        }
    }
    for i in 0..reference.len() {
        let nrm = normals[i];
        fj = nrm.dot(other[j]);
        for _ in 0..m {
            let jn = if j + 1 == m { 0 } else { j + 1 };
            let f = nrm.dot(other[jn]);
            if f < fj {
                j = jn;
                fj = f;
            } else {
                break;
            }
        }
        let d = nrm.dot(reference[i]) - fj;
        if d < 0.0 {
            return false;
        }
        depth[i] = d;
    }
    true
}

/// The face whose outward normal looks most towards `dir` (the first one on
/// ties): when the bodies are apart, clipping by it usually empties the
/// other body at once.
#[inline(always)]
fn facing_face(lines: &[(DVec2, f64)], dir: DVec2) -> usize {
    let (mut start, mut best) = (0, f64::NEG_INFINITY);
    for (i, (nrm, _)) in lines.iter().enumerate() {
        let x = nrm.dot(dir);
        if x > best {
            start = i;
            best = x;
        }
    }
    start
}

/// [`corner::winkler_corner`] for two polygons of `K` vertices each (b at
/// `off`, turned by `rel`, in a's frame), with arrays of that size so that
/// its loops unroll; [`Corner::Unknown`] for other sizes.
#[inline(always)]
fn corner_contact<const K: usize>(
    a: &ConvexPolygon,
    b: &ConvexPolygon,
    off: DVec2,
    rel: DVec2,
    ell: f64,
    note: &mut u8,
) -> Corner {
    let (Ok(av), Ok(a_lines), Ok(bv), Ok(b_lines)) = (
        <&[DVec2; K]>::try_from(a.fast_vertices()),
        <&[(DVec2, f64); K]>::try_from(a.face_lines()),
        <&[DVec2; K]>::try_from(b.fast_vertices()),
        <&[(DVec2, f64); K]>::try_from(b.face_lines()),
    ) else {
        return Corner::Unknown;
    };
    corner::winkler_corner(
        &corner::Pair {
            av,
            a_lines,
            bv,
            b_lines,
            off,
            rel,
            ell,
        },
        note,
    )
}

/// Polygon–polygon contact, one point per pair.
///
/// `a` at `pa` rotated by `angle_a`, `b` at `pb` rotated by `angle_b`.
/// Returns `None` when the polygons are separated (or only touch). The
/// normal is a unit vector from `a` to `b` (a face normal of `a` or the
/// negated face normal of `b`, whichever SAT axis is shallowest, subject to
/// the hysteresis on `prev`); `overlap` is the penetration depth along it;
/// `point` is the centroid of the overlap polygon; curvatures are the
/// circumradii. `prev` is the normal this contact had at the previous step
/// (world frame, from `a` to `b`; negate it if you swap `a` and `b`).
#[allow(clippy::too_many_arguments)]
pub fn polygon_polygon(
    pa: DVec2,
    angle_a: f64,
    a: &ConvexPolygon,
    pb: DVec2,
    angle_b: f64,
    b: &ConvexPolygon,
    prev: Option<DVec2>,
) -> Option<ContactPoint> {
    polygon_polygon_rot(
        pa,
        DVec2::from_angle(angle_a),
        a,
        pb,
        DVec2::from_angle(angle_b),
        b,
        prev,
    )
}

/// [`polygon_polygon`] with the bodies' rotations given as (cos, sin)
/// (`DVec2::from_angle`), as the narrow phase packs them once per step.
#[allow(clippy::too_many_arguments)]
pub fn polygon_polygon_rot(
    pa: DVec2,
    rot_a: DVec2,
    a: &ConvexPolygon,
    pb: DVec2,
    rot_b: DVec2,
    b: &ConvexPolygon,
    prev: Option<DVec2>,
) -> Option<ContactPoint> {
    let mut cp = ContactPoint::NONE;
    polygon_polygon_rot_into(pa, rot_a, a, pb, rot_b, b, prev, &mut cp).then_some(cp)
}

/// [`polygon_polygon_rot`] written into `out` (left as it was when they do
/// not touch), as the narrow phase stores it in place: returned as an
/// `Option`, the contact went through a stack temporary whose reload
/// stalled on store forwarding (2.5 % of a hexagon step, perf).
#[allow(clippy::too_many_arguments)]
pub fn polygon_polygon_rot_into(
    pa: DVec2,
    rot_a: DVec2,
    a: &ConvexPolygon,
    pb: DVec2,
    rot_b: DVec2,
    b: &ConvexPolygon,
    prev: Option<DVec2>,
    out: &mut ContactPoint,
) -> bool {
    polygon_polygon_gap(pa, rot_a, a, pb, rot_b, b, prev, out, &mut 0.0)
}

/// [`polygon_polygon_rot_into`] that also reports, when the polygons are
/// apart, a distance they are apart by: `gap` is set to the gap along a
/// separating axis the test found (the line of centres, a face normal, or
/// the bounding circles), and to 0 when they touch or it found none. The narrow phase uses it to skip the pair while the two
/// bodies have moved less than that.
#[allow(clippy::too_many_arguments)]
pub fn polygon_polygon_gap(
    pa: DVec2,
    rot_a: DVec2,
    a: &ConvexPolygon,
    pb: DVec2,
    rot_b: DVec2,
    b: &ConvexPolygon,
    prev: Option<DVec2>,
    out: &mut ContactPoint,
    gap: &mut f64,
) -> bool {
    polygon_polygon_noted(pa, rot_a, a, pb, rot_b, b, prev, out, gap, &mut 0)
}

/// [`polygon_polygon_gap`] for a contact that keeps a note from step to
/// step ([`crate::model::ContactPair::hint`]): the configuration that
/// decided it last step is tried first, and `note` is set to the one that
/// decided it now (0 when none did).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn polygon_polygon_noted(
    pa: DVec2,
    rot_a: DVec2,
    a: &ConvexPolygon,
    pb: DVec2,
    rot_b: DVec2,
    b: &ConvexPolygon,
    prev: Option<DVec2>,
    out: &mut ContactPoint,
    gap: &mut f64,
    note: &mut u8,
) -> bool {
    a.check_size();
    b.check_size();
    // Buffer sizes by polygon size, so that hexagons do not pay for
    // initialising 64-gon buffers.
    match a.vertices.len().max(b.vertices.len()) {
        0..=8 => polygon_polygon_n::<8, 18, true>(pa, rot_a, a, pb, rot_b, b, prev, out, gap, note),
        9..=16 => {
            polygon_polygon_n::<16, 34, true>(pa, rot_a, a, pb, rot_b, b, prev, out, gap, note)
        }
        _ => polygon_polygon_n::<MAX_VERTICES, { 2 * MAX_VERTICES + 2 }, true>(
            pa, rot_a, a, pb, rot_b, b, prev, out, gap, note,
        ),
    }
}

/// [`polygon_polygon_rot`] with buffers for `N` vertices per polygon and
/// `C` per clip region. `CORNER`: whether the `Winkler` contact of small
/// polygons first tries a corner in a face without clipping
/// ([`corner::winkler_corner`]); false only in tests, as the reference the
/// corner path must reproduce.
#[allow(clippy::too_many_arguments)]
fn polygon_polygon_n<const N: usize, const C: usize, const CORNER: bool>(
    pa: DVec2,
    rot_a: DVec2,
    a: &ConvexPolygon,
    pb: DVec2,
    rot_b: DVec2,
    b: &ConvexPolygon,
    prev: Option<DVec2>,
    out: &mut ContactPoint,
    gap: &mut f64,
    note: &mut u8,
) -> bool {
    let (ra, rb) = (a.bounding_radius(), b.bounding_radius());
    let d = pb - pa;
    *gap = 0.0;
    if d.length_squared() >= (ra + rb) * (ra + rb) {
        *gap = d.length() - (ra + rb);
        return false;
    }
    let (n, m) = (a.vertices.len(), b.vertices.len());
    let av = &a.vertices[..];
    // Work in a's body frame.
    let rot_a_inv = inv(rot_a);
    // Rotation of b relative to a: rot_b · conj(rot_a).
    let rel = rot_a_inv.rotate(rot_b);
    let off = rot_a_inv.rotate(d);
    let measure = a.overlap.max(b.overlap);
    let ell = a.mean_side().min(b.mean_side());
    // b is the subject of the Winkler contact; the force on it is −f·grad,
    // so the normal (a → b) is −grad/|grad|.
    let contact = |pt: winkler::Potential| {
        let s = pt.grad_len;
        ContactPoint {
            // −1/s, bit for bit (IEEE negation and division commute).
            normal: rot_a.rotate(pt.grad * -pt.inv_grad_len),
            overlap: pt.overlap,
            point: pa + rot_a.rotate(pt.point),
            curvature_a: ra,
            curvature_b: rb,
            force_scale: s,
        }
    };
    if CORNER && N <= corner::MAX_VERTICES && measure == OverlapMeasure::Winkler && n == m {
        // A corner in a face (most contacts) without clipping, with the
        // vertex count fixed at compile time.
        let found = match n {
            3 => corner_contact::<3>(a, b, off, rel, ell, note),
            4 => corner_contact::<4>(a, b, off, rel, ell, note),
            5 => corner_contact::<5>(a, b, off, rel, ell, note),
            6 => corner_contact::<6>(a, b, off, rel, ell, note),
            7 => corner_contact::<7>(a, b, off, rel, ell, note),
            8 => corner_contact::<8>(a, b, off, rel, ell, note),
            _ => Corner::Unknown,
        };
        match found {
            Corner::Contact(pt) => {
                *out = contact(pt);
                return true;
            }
            Corner::Apart(g) => {
                *gap = g;
                return false;
            }
            Corner::Unknown => {}
        }
    }
    let wb = FixedVec::<DVec2, N>::from_map(b.fast_vertices(), |v| off + rel.rotate(v));
    let wb = wb.as_slice();
    let na = &a.normals[..];

    if measure == OverlapMeasure::Winkler {
        // No separating-axis test: the clip of b by a is empty when they
        // are apart, and the potential needs no reference face.
        let lines = a.face_lines();
        let start = facing_face(lines, off);
        let mut b1 = ClipBuf::<C>::new();
        let mut b2 = ClipBuf::<C>::new();
        let region = clip_convex(wb, lines, start, &mut b1, &mut b2);
        if region.len < 3 {
            return false;
        }
        let reg = region.winkler_region();
        if let Some(pt) = winkler::potential::<C>(&reg, wb, off, lines, ell) {
            *out = contact(pt);
            return true;
        }
        // Degenerate region: the separating-axis contact below (Mean).
    }
    let mut nb = [DVec2::ZERO; N];
    for (x, nrm) in nb.iter_mut().zip(&b.normals) {
        *x = rel.rotate(*nrm);
    }
    let nb = &nb[..m];
    let mut da = [0.0; N];
    let mut db = [0.0; N];
    if !face_depths(av, na, wb, &mut da) || !face_depths(wb, nb, av, &mut db) {
        return false;
    }
    // Candidate c < n: face c of a (normal na[c]); c ≥ n: face c − n of b
    // (normal −nb[c − n], so that it points from a to b).
    let depth_of = |c: usize| if c < n { da[c] } else { db[c - n] };
    let normal_of = |c: usize| if c < n { na[c] } else { -nb[c - n] };
    let (da, db) = (&da[..n], &db[..m]);
    let (mut best, mut dmin) = (0, da[0]);
    for (c, &d) in da
        .iter()
        .enumerate()
        .chain(db.iter().enumerate().map(|(k, d)| (n + k, d)))
    {
        if d < dmin {
            best = c;
            dmin = d;
        }
    }
    if dmin <= 0.0 {
        return false;
    }
    if let Some(prev) = prev {
        let pl = rot_a_inv.rotate(prev);
        let mut kept = 0;
        let mut kept_dot = f64::NEG_INFINITY;
        for (c, dt) in na.iter().map(|x| x.dot(pl)).enumerate().chain(
            nb.iter()
                .map(|x| -x.dot(pl))
                .enumerate()
                .map(|(k, d)| (n + k, d)),
        ) {
            if dt > kept_dot {
                kept_dot = dt;
                kept = c;
            }
        }
        let len = prev.length();
        if len > 0.0
            && kept_dot >= PREV_NORMAL_MIN_COS * len
            && depth_of(kept) <= dmin * (1.0 + CONTACT_HYSTERESIS) + HYSTERESIS_ABS * (ra + rb)
        {
            best = kept;
        }
    }
    let nrm = normal_of(best);
    let depth = depth_of(best);

    // Overlap polygon: clip the non-reference polygon by the reference one,
    // starting with the reference face.
    let mut b1 = ClipBuf::<C>::new();
    let mut b2 = ClipBuf::<C>::new();
    let region = if best < n {
        clip_convex(wb, &a.lines, best, &mut b1, &mut b2)
    } else {
        let mut lines_b = [(DVec2::ZERO, 0.0); N];
        for (l, (nrm, v)) in lines_b.iter_mut().zip(nb.iter().zip(wb)) {
            *l = (*nrm, nrm.dot(*v));
        }
        clip_convex(av, &lines_b[..m], best - n, &mut b1, &mut b2)
    };
    if measure == OverlapMeasure::Conservative
        && let Some(ch) = chord_of(region)
    {
        // The clipper is a when the reference face is a's: its outward
        // normal then points from a to b.
        let nl = if best < n { ch.n_len } else { -ch.n_len };
        let len = nl.length();
        if len > 0.0 {
            *out = ContactPoint {
                normal: rot_a.rotate(nl / len),
                overlap: ch.area / ell,
                point: pa + rot_a.rotate(ch.point),
                curvature_a: ra,
                curvature_b: rb,
                force_scale: len / ell,
            };
            return true;
        }
    }
    if measure == OverlapMeasure::Chord
        && let Some(ch) = chord_of(region)
    {
        // The clipper is a when the reference face is a's: its outward
        // normal then points from a to b.
        let nl = if best < n { ch.n_len } else { -ch.n_len };
        // Regularised towards the SAT normal for a vanishing chord (first
        // touch): continuous, and within (ε/L)² of the chord normal otherwise.
        let eps = CHORD_EPS * (ra + rb);
        let reg = nl + nrm * (eps * eps / (eps + nl.length()));
        let len = reg.length();
        if len > 0.0 && len.is_finite() {
            let nc = reg / len;
            *out = ContactPoint {
                normal: rot_a.rotate(nc),
                overlap: (ch.area / len).min(CHORD_DEPTH_CAP * dmin),
                point: pa + rot_a.rotate(ch.point),
                curvature_a: ra,
                curvature_b: rb,
                force_scale: 1.0,
            };
            return true;
        }
    }
    let pt = if region.len > 0 {
        polygon_centroid(region.as_slice())
    } else {
        // Round-off on a vanishing overlap: midpoint of the deepest points.
        let sa = av
            .iter()
            .copied()
            .max_by(|p, q| nrm.dot(*p).total_cmp(&nrm.dot(*q)))
            .unwrap_or_default();
        let sb = wb
            .iter()
            .copied()
            .min_by(|p, q| nrm.dot(*p).total_cmp(&nrm.dot(*q)))
            .unwrap_or_default();
        0.5 * (sa + sb)
    };
    let depth = if matches!(
        measure,
        OverlapMeasure::Mean | OverlapMeasure::Conservative | OverlapMeasure::Winkler
    ) && region.len > 2
    {
        mean_depth(region.as_slice(), nrm).unwrap_or(depth)
    } else {
        depth
    };
    *out = ContactPoint {
        normal: rot_a.rotate(nrm),
        overlap: depth,
        point: pa + rot_a.rotate(pt),
        curvature_a: ra,
        curvature_b: rb,
        force_scale: 1.0,
    };
    true
}

/// The chord of an overlap region (see [`OverlapMeasure::Chord`]).
struct Chord {
    /// ∫ n ds over the clipper's boundary inside the subject, n the
    /// clipper's outward normal: L × the unit chord normal (out of the
    /// clipper) for a single chord of length L. It is the gradient of the
    /// overlap area with respect to a translation of the clipper.
    n_len: DVec2,
    /// A point on the line of action of the area gradient: the chord
    /// midpoint for a single chord.
    point: DVec2,
    /// Area of the region.
    area: f64,
}

/// The chord of an overlap region from its edge provenance: the edges
/// flagged `on_clip` are the pieces of the clipper's boundary inside the
/// subject; each maximal run of them spans one chord (for two convex
/// polygons in a shallow contact there is exactly one). Moving the clipper
/// by dx changes the area by `n_len·dx`, rotating it by dθ about a point c
/// changes it by `(point − c) × n_len dθ` (the integrand r × n ds of a
/// boundary piece is the exact differential −d(|r − c|²/2), so it only
/// depends on the run's end points). `None` when no edge, or every edge,
/// comes from the clipper (one polygon inside the other: the area does not
/// change under translation and there is no chord), or the region is
/// degenerate.
fn chord_of<const C: usize>(region: &ClipBuf<C>) -> Option<Chord> {
    let k = region.len;
    if k < 3 {
        return None;
    }
    let v = region.as_slice();
    let tag = region.tags();
    let o = v[0];
    let (mut area2, mut c, mut ends, mut runs) = (0.0, DVec2::ZERO, DVec2::ZERO, 0usize);
    for i in 0..k {
        let j = if i + 1 == k { 0 } else { i + 1 };
        let (p, q) = (v[i] - o, v[j] - o);
        area2 += p.perp_dot(q);
        if tag[i] {
            c += q - p;
            if !tag[if i == 0 { k - 1 } else { i - 1 }] {
                ends += p;
                runs += 1;
            }
            if !tag[j] {
                ends += q;
            }
        }
    }
    if runs == 0 || !(area2 > 0.0) {
        return None;
    }
    let g = o + ends / (2 * runs) as f64;
    let n_len = DVec2::new(c.y, -c.x);
    let mut point = g;
    if runs > 1 {
        // Several chords (deep overlaps): the point on the line of action
        // nearest to the mean of the chord ends, from the moment about it.
        let mut m = 0.0;
        for i in 0..k {
            if tag[i] {
                let j = if i + 1 == k { 0 } else { i + 1 };
                m -= 0.5 * ((v[j] - g).length_squared() - (v[i] - g).length_squared());
            }
        }
        let l2 = n_len.length_squared();
        if l2 > 0.0 {
            point = g + DVec2::new(n_len.y, -n_len.x) * (m / l2);
        }
    }
    Some(Chord {
        n_len,
        point,
        area: 0.5 * area2,
    })
}

/// Mean depth of an overlap region: area / extent along the tangent.
fn mean_depth(region: &[DVec2], nrm: DVec2) -> Option<f64> {
    let t = DVec2::new(-nrm.y, nrm.x);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut area2 = 0.0;
    for (i, v) in region.iter().enumerate() {
        let w = region[(i + 1) % region.len()];
        area2 += v.perp_dot(w);
        let s = v.dot(t);
        lo = lo.min(s);
        hi = hi.max(s);
    }
    let len = hi - lo;
    let area = 0.5 * area2.abs();
    (len > 0.0 && area > 0.0).then(|| area / len)
}

/// Polygon–wall contact. Body a is the polygon, body b the wall.
///
/// The wall is the segment through `wall_point` along the unit
/// `wall_tangent`, extending `wall_half_length` each way (may be
/// `f64::INFINITY`), with unit `wall_normal` pointing into the particle
/// side. Solid wall = the half-plane behind the segment line, limited to the
/// strip of the segment's extent. While the polygon centroid lies within the
/// strip: the normal is `-wall_normal` (polygon → wall); overlap is the
/// deepest penetration of the polygon behind the line; point is the centroid
/// of the part of the polygon behind the line, within the strip (the strip
/// cuts it square at the segment ends). When the centroid lies beyond a
/// segment end (the rule `disk_wall` uses): contact only if that end point is
/// inside the polygon, with normal = outward normal of the polygon face
/// nearest to it, overlap = its distance to that face, point halfway between
/// the end point and its foot on the face. Curvatures: polygon circumradius, wall
/// `INFINITY`. A polygon whose centroid lies more than its circumradius
/// behind the line is considered to be on the other side of the wall (`None`).
pub fn polygon_wall(
    p: DVec2,
    angle: f64,
    poly: &ConvexPolygon,
    wall_point: DVec2,
    wall_normal: DVec2,
    wall_tangent: DVec2,
    wall_half_length: f64,
) -> Option<ContactPoint> {
    polygon_wall_rot(
        p,
        DVec2::from_angle(angle),
        poly,
        wall_point,
        wall_normal,
        wall_tangent,
        wall_half_length,
    )
}

/// [`polygon_wall`] with the body's rotation given as (cos, sin)
/// (`DVec2::from_angle`), as the narrow phase packs it once per step.
pub fn polygon_wall_rot(
    p: DVec2,
    rot: DVec2,
    poly: &ConvexPolygon,
    wall_point: DVec2,
    wall_normal: DVec2,
    wall_tangent: DVec2,
    wall_half_length: f64,
) -> Option<ContactPoint> {
    poly.check_size();
    let w = (wall_point, wall_normal, wall_tangent, wall_half_length);
    match poly.vertices.len() {
        0..=8 => polygon_wall_n::<12, true>(p, rot, poly, w),
        _ => polygon_wall_n::<{ MAX_VERTICES + 4 }, false>(p, rot, poly, w),
    }
}

/// [`polygon_wall_rot`] with the clip buffers' capacity `C`; `CORNER`: try
/// the corner path (`corner::winkler_wall`) before clipping (at most
/// [`corner::MAX_VERTICES`] vertices).
fn polygon_wall_n<const C: usize, const CORNER: bool>(
    p: DVec2,
    rot: DVec2,
    poly: &ConvexPolygon,
    (wall_point, wall_normal, wall_tangent, wall_half_length): (DVec2, DVec2, DVec2, f64),
) -> Option<ContactPoint> {
    let r = poly.bounding_radius();
    let rel = p - wall_point;
    let h = rel.dot(wall_normal);
    if h >= r || h <= -r {
        return None;
    }
    let st = rel.dot(wall_tangent);
    if st.abs() >= wall_half_length + r {
        return None;
    }
    if st.abs() > wall_half_length {
        // Centroid beyond the end (as disk_wall): the end point, if inside
        // the polygon, pushes on the nearest face.
        let end = wall_point + wall_tangent * wall_half_length.copysign(st);
        return polygon_disk_rot(p, rot, poly, end, 0.0).map(|c| ContactPoint {
            curvature_b: f64::INFINITY,
            ..c
        });
    }
    let wn = wall_normal.dot(wall_point);
    let wt = wall_tangent.dot(wall_point);
    // The polygon is the subject and body a: the normal a → b is
    // +grad/|grad|.
    let wall_contact = |pt: winkler::Potential| {
        let s = pt.grad_len;
        ContactPoint {
            normal: pt.grad / s,
            overlap: pt.overlap,
            point: pt.point,
            curvature_a: r,
            curvature_b: f64::INFINITY,
            force_scale: s,
        }
    };
    let n = poly.vertices.len();
    let winkler = poly.overlap == OverlapMeasure::Winkler;
    let mut subject = [DVec2::ZERO; C];
    if winkler {
        for (w, v) in subject.iter_mut().zip(&poly.vertices) {
            *w = p + rot.rotate(*v);
        }
    }
    if CORNER
        && winkler
        && n <= corner::MAX_VERTICES
        && let Some(pt) = corner::winkler_wall(
            &subject[..n],
            (wall_normal, wn),
            wall_tangent,
            wt,
            wall_half_length,
            p,
            poly.mean_side(),
        )
    {
        return Some(wall_contact(pt));
    }
    let mut b1 = ClipBuf::<C>::new();
    let mut b2 = ClipBuf::<C>::new();
    if winkler {
        b1.load(subject[..n].iter().copied());
    } else {
        b1.load(poly.vertices.iter().map(|v| p + rot.rotate(*v)));
    }
    clip_half_plane(&b1, wall_normal, wn, 0, &mut b2);
    // The chord: the part of the wall line inside the polygon (the edge the
    // wall clip created), limited to the segment, as a tangent range.
    let chord = (poly.overlap == OverlapMeasure::Chord)
        .then(|| {
            let k = b2.tags().iter().position(|&t| t)?;
            let v = b2.as_slice();
            let (s1, s2) = (
                wall_tangent.dot(v[k]),
                wall_tangent.dot(v[(k + 1) % b2.len]),
            );
            let (lo, hi) = (s1.min(s2), s1.max(s2));
            Some((lo.max(wt - wall_half_length), hi.min(wt + wall_half_length)))
        })
        .flatten();
    if wall_half_length.is_finite() {
        clip_half_plane(&b2, wall_tangent, wt + wall_half_length, 1, &mut b1);
        clip_half_plane(&b1, -wall_tangent, -wt + wall_half_length, 2, &mut b2);
    }
    if winkler {
        let lines = [
            (wall_normal, wn),
            (wall_tangent, wt + wall_half_length),
            (-wall_tangent, -wt + wall_half_length),
        ];
        let reg = b2.winkler_region();
        if let Some(pt) = winkler::potential::<C>(&reg, &subject[..n], p, &lines, poly.mean_side())
        {
            return Some(wall_contact(pt));
        }
    }
    if poly.overlap == OverlapMeasure::Conservative
        && let Some(ch) = chord_of(&b2)
    {
        // The clipper is the wall (a strip with square ends): moving it by
        // dx changes the area by n_len·dx, so the polygon (body a) is pushed
        // along n_len; the normal a → b is −n_len/|n_len|.
        let len = ch.n_len.length();
        if len > 0.0 {
            let ell = poly.mean_side();
            return Some(ContactPoint {
                normal: -ch.n_len / len,
                overlap: ch.area / ell,
                point: ch.point,
                curvature_a: r,
                curvature_b: f64::INFINITY,
                force_scale: len / ell,
            });
        }
    }
    let region = b2.as_slice();
    let depth = region
        .iter()
        .map(|x| wn - wall_normal.dot(*x))
        .fold(0.0, f64::max);
    if region.is_empty() || depth <= 0.0 {
        return None;
    }
    if let Some((lo, hi)) = chord
        && region.len() > 2
    {
        // Exact area gradient for a wall: the normal is the wall's, the
        // line of action passes through the chord midpoint.
        let point = wall_point + wall_tangent * (0.5 * (lo + hi) - wt);
        let area = polygon_area(region);
        let len = (hi - lo).max(CHORD_EPS * r);
        return Some(ContactPoint {
            normal: -wall_normal,
            overlap: (area / len).min(depth),
            point,
            curvature_a: r,
            curvature_b: f64::INFINITY,
            force_scale: 1.0,
        });
    }
    let depth = if matches!(
        poly.overlap,
        OverlapMeasure::Mean | OverlapMeasure::Conservative | OverlapMeasure::Winkler
    ) && region.len() > 2
    {
        mean_depth(region, -wall_normal).unwrap_or(depth)
    } else {
        depth
    };
    Some(ContactPoint {
        normal: -wall_normal,
        overlap: depth,
        point: polygon_centroid(region),
        curvature_a: r,
        curvature_b: f64::INFINITY,
        force_scale: 1.0,
    })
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

/// Polygon–disk contact. Body a is the polygon, body b the disk (centre `c`,
/// `radius`).
///
/// Face region (the closest boundary feature is a face, or the centre is
/// inside the polygon): normal = that face's outward normal, overlap =
/// radius − signed distance of the centre to the face line. Vertex region:
/// normal = from the vertex towards the centre, overlap = radius − distance.
/// Point: halfway between the polygon's deepest point (vertex, or foot of the
/// centre on the face) and the disk's deepest point (`c − radius·normal`).
/// Curvatures: polygon circumradius, disk radius.
pub fn polygon_disk(
    p: DVec2,
    angle: f64,
    poly: &ConvexPolygon,
    c: DVec2,
    radius: f64,
) -> Option<ContactPoint> {
    polygon_disk_rot(p, DVec2::from_angle(angle), poly, c, radius)
}

/// [`polygon_disk`] with the polygon's rotation given as (cos, sin).
pub fn polygon_disk_rot(
    p: DVec2,
    rot: DVec2,
    poly: &ConvexPolygon,
    c: DVec2,
    radius: f64,
) -> Option<ContactPoint> {
    poly.check_size();
    let rp = poly.bounding_radius();
    let d = c - p;
    if d.length_squared() >= (rp + radius) * (rp + radius) {
        return None;
    }
    let cl = inv(rot).rotate(d);
    let v = &poly.vertices;
    let n = v.len();
    let (mut best, mut smax, mut nbest) = (0, f64::NEG_INFINITY, DVec2::ZERO);
    for i in 0..n {
        let nrm = edge_normal(v[i], v[(i + 1) % n]);
        let s = nrm.dot(cl - v[i]);
        if s > smax {
            smax = s;
            best = i;
            nbest = nrm;
        }
    }
    if smax >= radius {
        return None;
    }
    let face = |s: f64, nrm: DVec2| (nrm, radius - s, cl - nrm * (0.5 * (radius + s)));
    let (nrm, depth, pt) = if smax <= 0.0 {
        face(smax, nbest)
    } else {
        let (v1, v2) = (v[best], v[(best + 1) % n]);
        let vert = if (cl - v1).dot(v2 - v1) <= 0.0 {
            Some(v1)
        } else if (cl - v2).dot(v1 - v2) <= 0.0 {
            Some(v2)
        } else {
            None
        };
        match vert {
            None => face(smax, nbest),
            Some(vx) => {
                let dv = cl - vx;
                let dist = dv.length();
                if dist >= radius {
                    return None;
                }
                let nrm = if dist > 0.0 { dv / dist } else { nbest };
                (nrm, radius - dist, 0.5 * (vx + cl - nrm * radius))
            }
        }
    };
    Some(ContactPoint {
        normal: rot.rotate(nrm),
        overlap: depth,
        point: p + rot.rotate(pt),
        curvature_a: rp,
        curvature_b: radius,
        force_scale: 1.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Small deterministic PRNG (xorshift64*), uniform in [0, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    fn square(half: f64) -> ConvexPolygon {
        ConvexPolygon::from_vertices(vec![
            DVec2::new(-half, -half),
            DVec2::new(half, -half),
            DVec2::new(half, half),
            DVec2::new(-half, half),
        ])
        .unwrap()
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    /// Case `k` of the corner-path tests: two random convex polygons of up
    /// to 8 sides every third case, else two regular hexagons of random
    /// size; both with the `Winkler` overlap.
    fn winkler_pair(rng: &mut Rng, k: usize) -> (ConvexPolygon, ConvexPolygon) {
        let (a, b) = if k.is_multiple_of(3) {
            (random_convex(rng, 8), random_convex(rng, 8))
        } else {
            (
                ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap(),
                ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap(),
            )
        };
        (
            a.with_overlap(OverlapMeasure::Winkler),
            b.with_overlap(OverlapMeasure::Winkler),
        )
    }

    fn random_convex(rng: &mut Rng, max_sides: usize) -> ConvexPolygon {
        loop {
            let k = 3 + (rng.next() * (max_sides - 2) as f64) as usize;
            let mut angles: Vec<f64> = (0..k).map(|_| rng.range(0.0, 2.0 * PI)).collect();
            angles.sort_by(f64::total_cmp);
            let sx = rng.range(0.3, 2.0);
            let sy = rng.range(0.3, 2.0);
            let verts: Vec<DVec2> = angles
                .iter()
                .map(|t| DVec2::new(sx * t.cos(), sy * t.sin()))
                .collect();
            if let Ok(p) = ConvexPolygon::from_vertices(verts) {
                return p;
            }
        }
    }

    /// Brute-force O(n·m) SAT minimum depth, for checking the calipers walk.
    fn brute_min_depth(
        pa: DVec2,
        aa: f64,
        a: &ConvexPolygon,
        pb: DVec2,
        ab: f64,
        b: &ConvexPolygon,
    ) -> Option<f64> {
        let va: Vec<DVec2> = a.world_vertices_iter(pa, aa).collect();
        let vb: Vec<DVec2> = b.world_vertices_iter(pb, ab).collect();
        let mut best = f64::INFINITY;
        for (p, q) in [(&va, &vb), (&vb, &va)] {
            for i in 0..p.len() {
                let nrm = edge_normal(p[i], p[(i + 1) % p.len()]);
                let maxp = p
                    .iter()
                    .map(|x| nrm.dot(*x))
                    .fold(f64::NEG_INFINITY, f64::max);
                let minq = q.iter().map(|x| nrm.dot(*x)).fold(f64::INFINITY, f64::min);
                best = best.min(maxp - minq);
            }
        }
        (best > 0.0).then_some(best)
    }

    #[test]
    fn hexagon_area_inertia_closed_form() {
        let r = 0.37;
        let h = ConvexPolygon::regular(6, r).unwrap();
        assert!(close(h.area(), 2.0 * 3f64.sqrt() * r * r, 1e-14));
        assert!(close(h.inertia_per_mass(), 5.0 / 9.0 * r * r, 1e-14));
        assert!(close(h.inscribed_radius(), r, 1e-14));
        assert!(close(h.bounding_radius(), r / (PI / 6.0).cos(), 1e-14));
        // side 2r/√3
        assert!(close(
            (h.vertices[1] - h.vertices[0]).length(),
            2.0 * r / 3f64.sqrt(),
            1e-14
        ));
        // flat face down: face 0 normal is −y
        let n0 = h.face_normal(0);
        assert!(close(n0.x, 0.0, 1e-15) && close(n0.y, -1.0, 1e-15));
        assert!(h.centroid().length() < 1e-15);
    }

    #[test]
    fn regular_ngon_closed_forms_and_64gon_vs_disk() {
        for &n in &[3usize, 4, 5, 6, 8, 17, 64] {
            let r = 1.3;
            let p = ConvexPolygon::regular(n, r).unwrap();
            let t = PI / n as f64;
            let area = n as f64 * r * r * t.tan();
            let ipm = r * r * (2.0 + (2.0 * t).cos()) / (6.0 * t.cos() * t.cos());
            assert!(close(p.area(), area, 1e-12 * area), "n={n}");
            assert!(close(p.inertia_per_mass(), ipm, 1e-12 * ipm), "n={n}");
        }
        let r = 1.0;
        let p = ConvexPolygon::regular(64, r).unwrap();
        let rc = p.bounding_radius();
        // vs circumscribed disk (radius = circumradius) and inscribed disk
        let rel = |x: f64, y: f64| (x - y).abs() / y;
        assert!(rel(p.area(), PI * rc * rc) < 2e-3);
        assert!(rel(p.inertia_per_mass(), 0.5 * rc * rc) < 2e-3);
        assert!(rel(p.area(), PI * r * r) < 2e-3);
        assert!(rel(p.inertia_per_mass(), 0.5 * r * r) < 2e-3);
    }

    #[test]
    fn regular_rejects_bad_input() {
        assert!(
            ConvexPolygon::regular(2, 1.0)
                .unwrap_err()
                .contains("at least 3")
        );
        assert!(
            ConvexPolygon::regular(65, 1.0)
                .unwrap_err()
                .contains("at most")
        );
        assert!(ConvexPolygon::regular(6, 0.0).is_err());
        assert!(ConvexPolygon::regular(6, f64::NAN).is_err());
    }

    #[test]
    fn from_vertices_validation_and_recentring() {
        let cw = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 1.0),
            DVec2::new(1.0, 0.0),
        ];
        let e = ConvexPolygon::from_vertices(cw).unwrap_err();
        assert!(e.contains("clockwise"), "{e}");
        let dart = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 1.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(0.5, 1.0),
        ];
        let e = ConvexPolygon::from_vertices(dart).unwrap_err();
        assert!(e.contains("not convex"), "{e}");
        // pentagram: all turns one way but winds twice
        let star: Vec<DVec2> = (0..5)
            .map(|i| DVec2::from_angle(i as f64 * 4.0 * PI / 5.0))
            .collect();
        let e = ConvexPolygon::from_vertices(star).unwrap_err();
        assert!(e.contains("not convex"), "{e}");
        let e = ConvexPolygon::from_vertices(vec![DVec2::ZERO, DVec2::X]).unwrap_err();
        assert!(e.contains("at least 3"), "{e}");
        let e =
            ConvexPolygon::from_vertices(vec![DVec2::ZERO, DVec2::X, 2.0 * DVec2::X]).unwrap_err();
        assert!(e.contains("degenerate"), "{e}");
        // offset square with a duplicate and a collinear vertex
        let p = ConvexPolygon::from_vertices(vec![
            DVec2::new(3.0, 5.0),
            DVec2::new(4.0, 5.0),
            DVec2::new(5.0, 5.0),
            DVec2::new(5.0, 7.0),
            DVec2::new(5.0, 7.0),
            DVec2::new(3.0, 7.0),
        ])
        .unwrap();
        assert_eq!(p.len(), 4);
        assert!(p.centroid().length() < 1e-14);
        assert!(close(p.area(), 4.0, 1e-14));
        assert!(close(p.vertices[0].x, -1.0, 1e-14) && close(p.vertices[0].y, -1.0, 1e-14));
        assert!(close(p.inscribed_radius(), 1.0, 1e-14));
    }

    #[test]
    fn world_vertices_and_normals() {
        let s = square(1.0);
        let mut out = Vec::new();
        s.world_vertices(DVec2::new(10.0, 0.0), PI / 2.0, &mut out);
        // (-1,-1) rotated 90° → (1,-1)
        assert!((out[0] - DVec2::new(11.0, -1.0)).length() < 1e-14);
        let normals: Vec<DVec2> = s.face_normals().collect();
        assert!((normals[0] - DVec2::new(0.0, -1.0)).length() < 1e-15);
        assert!((normals[1] - DVec2::new(1.0, 0.0)).length() < 1e-15);
        let scaled = s.scaled(2.0);
        assert!(close(scaled.area(), 16.0, 1e-13));
    }

    #[test]
    fn square_square_face_contact() {
        let s = square(1.0);
        let delta = 1e-3;
        for &dx in &[0.0, 0.3] {
            let c = polygon_polygon(
                DVec2::ZERO,
                0.0,
                &s,
                DVec2::new(dx, 2.0 - delta),
                0.0,
                &s,
                None,
            )
            .unwrap();
            assert!(close(c.overlap, delta, 1e-13));
            assert!((c.normal - DVec2::Y).length() < 1e-14);
            // overlap x ∈ [dx − 1, 1], y ∈ [1 − δ, 1]
            assert!(close(c.point.x, 0.5 * dx, 1e-12), "{:?}", c.point);
            assert!(close(c.point.y, 1.0 - 0.5 * delta, 1e-12), "{:?}", c.point);
            assert!(close(c.curvature_a, 2f64.sqrt(), 1e-14));
        }
        // rotated frame: whole configuration rotated by phi
        let phi = 0.7;
        let rot = DVec2::from_angle(phi);
        let pa = DVec2::new(1.0, -2.0);
        let c = polygon_polygon(
            pa,
            phi,
            &s,
            pa + rot.rotate(DVec2::new(0.3, 2.0 - delta)),
            phi,
            &s,
            None,
        )
        .unwrap();
        assert!(close(c.overlap, delta, 1e-12));
        assert!((c.normal - rot.rotate(DVec2::Y)).length() < 1e-12);
        assert!(
            (c.point - (pa + rot.rotate(DVec2::new(0.15, 1.0 - 0.5 * delta)))).length() < 1e-12
        );
    }

    #[test]
    fn separated_gives_none() {
        let s = square(1.0);
        let h = ConvexPolygon::regular(6, 1.0).unwrap();
        assert!(
            polygon_polygon(DVec2::ZERO, 0.0, &s, DVec2::new(2.001, 0.0), 0.0, &s, None).is_none()
        );
        // bounding circles overlap but SAT separates (corner gap)
        assert!(
            polygon_polygon(
                DVec2::ZERO,
                0.0,
                &s,
                DVec2::new(2.05, 2.05),
                0.0,
                &s,
                Some(DVec2::X)
            )
            .is_none()
        );
        // hexagons: flat faces 2r apart
        assert!(
            polygon_polygon(DVec2::ZERO, 0.0, &h, DVec2::new(0.0, 2.0001), 0.0, &h, None).is_none()
        );
        assert!(
            polygon_wall(
                DVec2::new(0.0, 1.0001),
                0.0,
                &h,
                DVec2::ZERO,
                DVec2::Y,
                DVec2::X,
                5.0
            )
            .is_none()
        );
        assert!(polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(1.6, 1.6), 0.8).is_none());
        assert!(polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(0.0, 1.5), 0.5).is_none());
    }

    #[test]
    fn sat_walk_matches_brute_force_and_swap_symmetry() {
        let mut rng = Rng(0x1234_5678_9abc_def1);
        let mut contacts = 0;
        for _ in 0..4000 {
            let a = random_convex(&mut rng, 64);
            let b = random_convex(&mut rng, 64);
            let pa = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let pb = pa + DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.5, 3.5);
            let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
            let c1 = polygon_polygon(pa, aa, &a, pb, ab, &b, None);
            let brute = brute_min_depth(pa, aa, &a, pb, ab, &b);
            match (c1, brute) {
                (None, None) => {}
                (Some(c), Some(d)) => {
                    contacts += 1;
                    assert!(close(c.overlap, d, 1e-12), "{} vs {}", c.overlap, d);
                    assert!(close(c.normal.length(), 1.0, 1e-12));
                    let c2 = polygon_polygon(pb, ab, &b, pa, aa, &a, None).unwrap();
                    assert!((c2.normal + c.normal).length() < 1e-9);
                    assert!(close(c2.overlap, c.overlap, 1e-12));
                    assert!((c2.point - c.point).length() < 1e-9);
                    assert!(close(c2.curvature_a, c.curvature_b, 0.0));
                    // translating b out along the normal by the depth separates them
                    let pb2 = pb + c.normal * (c.overlap * (1.0 + 1e-9) + 1e-12);
                    assert!(brute_min_depth(pa, aa, &a, pb2, ab, &b).is_none());
                }
                (x, y) => panic!("mismatch {x:?} vs {y:?}"),
            }
        }
        assert!(contacts > 1000, "{contacts}");
    }

    #[test]
    fn overlap_point_is_inside_both() {
        let mut rng = Rng(42);
        for _ in 0..2000 {
            let a = random_convex(&mut rng, 12);
            let b = random_convex(&mut rng, 12);
            let pb = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.5, 3.0);
            let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
            if let Some(c) = polygon_polygon(DVec2::ZERO, aa, &a, pb, ab, &b, None) {
                for (p, ang, poly) in [(DVec2::ZERO, aa, &a), (pb, ab, &b)] {
                    let l = inv(DVec2::from_angle(ang)).rotate(c.point - p);
                    let out = poly
                        .face_normals()
                        .zip(&poly.vertices)
                        .map(|(nrm, v)| nrm.dot(l - *v))
                        .fold(f64::NEG_INFINITY, f64::max);
                    assert!(out < 1e-9, "point outside by {out}");
                }
            }
        }
    }

    #[test]
    fn corner_corner_normal_does_not_flip_with_prev() {
        // Hexagons tip to tip along x: the four candidate axes are at ±30°,
        // with equal depths; without prev the choice is decided by round-off.
        let h = ConvexPolygon::regular(6, 1.0).unwrap();
        let rc = h.bounding_radius();
        let delta = 1e-3;
        let base = DVec2::new(2.0 * rc - delta, 0.0);
        let first = polygon_polygon(DVec2::ZERO, 0.0, &h, base, 0.0, &h, None).unwrap();
        assert!(close(first.normal.x, (PI / 6.0).cos(), 1e-12));
        let mut rng = Rng(7);
        let (mut plus, mut minus) = (0, 0);
        for _ in 0..2000 {
            let eps = 1e-6; // positions perturbed by 1e-3 of the depth
            let pa = DVec2::new(rng.range(-eps, eps), rng.range(-eps, eps));
            let pb = base + DVec2::new(rng.range(-eps, eps), rng.range(-eps, eps));
            let (aa, ab) = (rng.range(-1e-7, 1e-7), rng.range(-1e-7, 1e-7));
            let with = polygon_polygon(pa, aa, &h, pb, ab, &h, Some(first.normal)).unwrap();
            assert!(
                with.normal.dot(first.normal) > 1.0 - 1e-12,
                "{:?}",
                with.normal
            );
            let cp_with_prev = with.point;
            let without = polygon_polygon(pa, aa, &h, pb, ab, &h, None).unwrap();
            if without.normal.y > 0.0 {
                plus += 1;
            } else {
                minus += 1;
            }
            // point is independent of the chosen axis
            assert!((without.point - cp_with_prev).length() < 1e-12);
            // kept depth is within the hysteresis margin of the true minimum
            assert!(with.overlap <= without.overlap * (1.0 + CONTACT_HYSTERESIS));
        }
        // without prev the normal does flip between +30° and −30°
        assert!(plus > 100 && minus > 100, "{plus} {minus}");

        // Squares corner to corner: x- and y-axes tie.
        let s = square(1.0);
        let base = DVec2::new(2.0 - delta, 2.0 - delta);
        for &prev in &[DVec2::X, DVec2::Y] {
            for _ in 0..1000 {
                let pb = base + DVec2::new(rng.range(-1e-6, 1e-6), rng.range(-1e-6, 1e-6));
                let c = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, Some(prev)).unwrap();
                assert!((c.normal - prev).length() < 1e-12);
                assert!((c.point - DVec2::splat(1.0 - 0.5 * delta)).length() < 2e-6);
            }
        }
    }

    #[test]
    fn hysteresis_releases_when_other_axis_is_clearly_shallower() {
        let s = square(1.0);
        // x depth 1e-3, y depth 0.9e-3 (10 % shallower): switches to y.
        let pb = DVec2::new(2.0 - 1e-3, 2.0 - 0.9e-3);
        let c = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, Some(DVec2::X)).unwrap();
        assert!((c.normal - DVec2::Y).length() < 1e-14);
        assert!(close(c.overlap, 0.9e-3, 1e-14));
        // 0.5 % shallower: keeps x.
        let pb = DVec2::new(2.0 - 1e-3, 2.0 - 0.995e-3);
        let c = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, Some(DVec2::X)).unwrap();
        assert!((c.normal - DVec2::X).length() < 1e-14);
        assert!(close(c.overlap, 1e-3, 1e-14));
        // stale prev (far from every axis within 20°) is ignored
        let c = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &s,
            pb,
            0.0,
            &s,
            Some(DVec2::new(1.0, 1.0).normalize()),
        )
        .unwrap();
        assert!((c.normal - DVec2::Y).length() < 1e-14);
    }

    #[test]
    fn polygon_wall_cases() {
        let r = 0.5;
        let h = ConvexPolygon::regular(6, r).unwrap();
        let delta = 1e-3;
        // resting on a flat face: point straight below the centroid
        let c = polygon_wall(
            DVec2::new(0.3, r - delta),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!((c.normal - DVec2::new(0.0, -1.0)).length() < 1e-15);
        assert!(close(c.overlap, delta, 1e-14));
        assert!(close(c.point.x, 0.3, 1e-12), "{:?}", c.point);
        // trapezoid sliver: width s at y = −δ, s + 2δ/√3 at y = 0
        let (b1, b2) = (
            2.0 * r / 3f64.sqrt(),
            2.0 * r / 3f64.sqrt() + 2.0 * delta / 3f64.sqrt(),
        );
        let yc = -delta + delta * (b1 + 2.0 * b2) / (3.0 * (b1 + b2));
        assert!(close(c.point.y, yc, 1e-12), "{:?} vs {yc}", c.point);
        assert!(c.curvature_b.is_infinite() && close(c.curvature_a, h.bounding_radius(), 0.0));
        // on a corner (rotated 30°): triangle sliver, centroid at depth/3
        let rc = h.bounding_radius();
        let c = polygon_wall(
            DVec2::new(0.3, rc - delta),
            PI / 6.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!(close(c.overlap, delta, 1e-12));
        assert!(close(c.point.x, 0.3, 1e-12));
        assert!(close(c.point.y, -delta / 3.0, 1e-9));
        // tilted wall (a ceiling facing down), infinite extent
        let c = polygon_wall(
            DVec2::new(0.0, 5.0 - r + delta),
            0.0,
            &h,
            DVec2::new(7.0, 5.0),
            -DVec2::Y,
            DVec2::X,
            f64::INFINITY,
        )
        .unwrap();
        assert!((c.normal - DVec2::Y).length() < 1e-15);
        assert!(close(c.overlap, delta, 1e-12));
        assert!(close(c.point.x, 0.0, 1e-12));
        // beyond the segment end: no contact; half over the end: clipped
        assert!(
            polygon_wall(
                DVec2::new(12.0, r - delta),
                0.0,
                &h,
                DVec2::ZERO,
                DVec2::Y,
                DVec2::X,
                10.0
            )
            .is_none()
        );
        let c = polygon_wall(
            DVec2::new(10.0, r - delta),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        let s = 2.0 * r / 3f64.sqrt(); // bottom face spans x ∈ [10 − s/2, 10 + s/2]
        // left half of the trapezoid: rectangle + thin triangle
        let (a_rect, x_rect) = (0.5 * s * delta, 10.0 - 0.25 * s);
        let t = delta / 3f64.sqrt();
        let (a_tri, x_tri) = (0.5 * delta * t, 10.0 - 0.5 * s - t / 3.0);
        let xc = (a_rect * x_rect + a_tri * x_tri) / (a_rect + a_tri);
        assert!(close(c.point.x, xc, 1e-12), "{:?} vs {xc}", c.point);
        assert!(close(c.overlap, delta, 1e-12));
        // centroid just beyond the end: the end point pushes on the bottom face
        let c = polygon_wall(
            DVec2::new(10.01, r - delta),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!((c.normal - DVec2::new(0.0, -1.0)).length() < 1e-14);
        assert!(close(c.overlap, delta, 1e-12));
        assert!((c.point - DVec2::new(10.0, -0.5 * delta)).length() < 1e-12);
        assert!(c.curvature_b.is_infinite());
        // ... and near a corner of the hexagon: end point inside, nearest face slanted
        let c = polygon_wall(
            DVec2::new(10.0 + h.bounding_radius() - 0.01, 0.0),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!(
            (c.normal - DVec2::from_angle(-5.0 * PI / 6.0)).length() < 1e-12
                || (c.normal - DVec2::from_angle(5.0 * PI / 6.0)).length() < 1e-12,
            "{:?}",
            c.normal
        );
        assert!(close(c.overlap, 0.01 * (PI / 6.0).cos(), 1e-12));
        // beyond the end with the end point outside the polygon: none
        assert!(
            polygon_wall(
                DVec2::new(10.4, r - delta),
                0.0,
                &h,
                DVec2::ZERO,
                DVec2::Y,
                DVec2::X,
                10.0
            )
            .is_none()
        );
        // far behind the wall: other side, no contact
        assert!(
            polygon_wall(
                DVec2::new(0.0, -0.7),
                0.0,
                &h,
                DVec2::ZERO,
                DVec2::Y,
                DVec2::X,
                10.0
            )
            .is_none()
        );
    }

    #[test]
    fn polygon_disk_cases() {
        let s = square(1.0);
        // face region, centre outside
        let c = polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(0.2, 1.4), 0.5).unwrap();
        assert!((c.normal - DVec2::Y).length() < 1e-15);
        assert!(close(c.overlap, 0.1, 1e-14));
        assert!((c.point - DVec2::new(0.2, 0.95)).length() < 1e-14);
        assert!(close(c.curvature_b, 0.5, 0.0) && close(c.curvature_a, 2f64.sqrt(), 1e-15));
        // vertex region
        let c = polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(1.3, 1.4), 0.6).unwrap();
        assert!((c.normal - DVec2::new(0.6, 0.8)).length() < 1e-14);
        assert!(close(c.overlap, 0.1, 1e-14));
        assert!((c.point - DVec2::new(0.97, 0.96)).length() < 1e-14);
        // centre inside the polygon
        let c = polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(0.0, 0.9), 0.2).unwrap();
        assert!((c.normal - DVec2::Y).length() < 1e-15);
        assert!(close(c.overlap, 0.3, 1e-14));
        assert!((c.point - DVec2::new(0.0, 0.85)).length() < 1e-14);
        // rotated and translated polygon: same contact in the rotated frame
        let phi = 1.1;
        let rot = DVec2::from_angle(phi);
        let p = DVec2::new(-3.0, 2.0);
        let c = polygon_disk(p, phi, &s, p + rot.rotate(DVec2::new(1.3, 1.4)), 0.6).unwrap();
        assert!((c.normal - rot.rotate(DVec2::new(0.6, 0.8))).length() < 1e-13);
        assert!(close(c.overlap, 0.1, 1e-13));
        assert!((c.point - (p + rot.rotate(DVec2::new(0.97, 0.96)))).length() < 1e-13);
        // a 64-gon disk stand-in gives nearly the same face contact
        let r = 0.5;
        let g = ConvexPolygon::regular(64, r).unwrap();
        let ctr = DVec2::new(0.2, 1.0 + r - 0.01);
        let cd = polygon_disk(DVec2::ZERO, 0.0, &s, ctr, r).unwrap();
        let cg = polygon_polygon(DVec2::ZERO, 0.0, &s, ctr, 0.0, &g, None).unwrap();
        assert!((cg.normal - cd.normal).length() < 1e-12);
        assert!(close(cg.overlap, cd.overlap, 1e-12)); // flat face of the 64-gon down
        assert!((cg.point - cd.point).length() < 0.01);
    }

    #[test]
    fn polygon_disk_matches_fine_polygon() {
        // Randomised: disk vs a square compared with a 64-gon of the same
        // inscribed radius rotated by a random angle: depth differs by at
        // most circumradius − inscribed radius.
        let s = square(1.0);
        let r = 0.5;
        let g = ConvexPolygon::regular(64, r).unwrap();
        let gap = g.bounding_radius() - r;
        let mut rng = Rng(99);
        let mut n = 0;
        for _ in 0..2000 {
            let ctr = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(1.0, 1.9);
            let ang = rng.range(0.0, 2.0 * PI);
            if let (Some(cd), Some(cg)) = (
                polygon_disk(DVec2::ZERO, 0.0, &s, ctr, r),
                polygon_polygon(DVec2::ZERO, 0.0, &s, ctr, ang, &g, None),
            ) {
                n += 1;
                assert!(cg.overlap >= cd.overlap - 1e-12 && cg.overlap <= cd.overlap + gap + 1e-12);
            }
        }
        assert!(n > 200, "{n}");
    }

    fn chord(p: &ConvexPolygon) -> ConvexPolygon {
        p.clone().with_overlap(OverlapMeasure::Chord)
    }

    /// Overlap area of two placed polygons (brute clipping).
    fn overlap_area(
        pa: DVec2,
        aa: f64,
        a: &ConvexPolygon,
        pb: DVec2,
        ab: f64,
        b: &ConvexPolygon,
    ) -> f64 {
        let va: Vec<DVec2> = a.world_vertices_iter(pa, aa).collect();
        let vb: Vec<DVec2> = b.world_vertices_iter(pb, ab).collect();
        let lines: Vec<(DVec2, f64)> = (0..va.len())
            .map(|i| {
                let nrm = edge_normal(va[i], va[(i + 1) % va.len()]);
                (nrm, nrm.dot(va[i]))
            })
            .collect();
        let mut b1 = ClipBuf::<130>::new();
        let mut b2 = ClipBuf::<130>::new();
        let r = clip_convex(&vb, &lines, 0, &mut b1, &mut b2);
        if r.len < 3 {
            0.0
        } else {
            polygon_area(r.as_slice())
        }
    }

    const POTENTIALS: [OverlapMeasure; 2] = [OverlapMeasure::Conservative, OverlapMeasure::Winkler];

    /// Central difference of `f` at 0 with step h, or `None` across a kink
    /// (the one-sided differences disagree: a crossing passed a vertex).
    fn smooth_derivative(f: impl Fn(f64) -> Option<f64>, h: f64) -> Option<f64> {
        let (m, z, p) = (f(-h)?, f(0.0)?, f(h)?);
        let (fw, bw) = ((p - z) / h, (z - m) / h);
        ((fw - bw).abs() <= 1e-4 * (fw.abs() + bw.abs()) + 1e-9).then_some(0.5 * (fw + bw))
    }

    /// The closed-form Winkler gradient (`winkler::potential`) against the
    /// dual-number one (`winkler::potential_dual`) on the clip regions of
    /// random convex pairs and hexagon pairs, shallow to deep.
    #[test]
    fn winkler_closed_form_matches_dual_numbers() {
        let mut rng = Rng(0x00c1_05ed);
        let (mut checked, mut worst, mut triangles, mut quads) = (0, 0.0f64, 0, 0);
        let mut trapezoids = 0;
        let closed0 = winkler::TRAPEZOIDS.with(|t| t.get());
        for k in 0..20_000 {
            let (a, b) = if k % 2 == 0 {
                (random_convex(&mut rng, 12), random_convex(&mut rng, 12))
            } else {
                let h = ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap();
                (
                    h.clone(),
                    ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap(),
                )
            };
            let reach = a.bounding_radius() + b.bounding_radius();
            let depth = if k % 3 == 0 { 1e-4 } else { 0.4 };
            let off =
                DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(1.0 - depth, 1.0) * reach;
            let rel = DVec2::from_angle(rng.range(-PI, PI));
            let wb: Vec<DVec2> = b.vertices.iter().map(|v| off + rel.rotate(*v)).collect();
            let lines = a.face_lines();
            let start = facing_face(lines, off);
            let mut b1 = ClipBuf::<130>::new();
            let mut b2 = ClipBuf::<130>::new();
            let region = clip_convex(&wb, lines, start, &mut b1, &mut b2);
            if region.len < 3 {
                continue;
            }
            let ell = a.mean_side().min(b.mean_side());
            let reg = region.winkler_region();
            let new = winkler::potential::<130>(&reg, &wb, off, lines, ell);
            let old = winkler::potential_dual::<130>(&reg, &wb, off, lines, ell);
            let (Some(new), Some(old)) = (new, old) else {
                assert_eq!(new.is_some(), old.is_some(), "case {k}");
                continue;
            };
            let s = old.grad.length();
            let r = a.bounding_radius().max(b.bounding_radius());
            let err = [
                (new.overlap - old.overlap).abs() / old.overlap,
                (new.grad - old.grad).length() / s,
                (new.grad_turn - old.grad_turn).abs() / (s * r),
                (new.point - old.point).length() / r,
            ];
            for (i, e) in err.iter().enumerate() {
                assert!(
                    *e < 1e-9,
                    "case {k}, component {i}: {e:e}\n{new:?}\n{old:?}"
                );
                worst = worst.max(*e);
            }
            checked += 1;
            triangles += usize::from(region.len == 3);
            quads += usize::from(region.len == 4);
            // One clipper edge or one subject edge: a face in a face.
            let clipper_edges = reg.on_clip.iter().filter(|c| **c).count();
            trapezoids += usize::from(region.len == 4 && clipper_edges != 2);
        }
        println!(
            "closed form vs dual numbers: {checked} regions ({triangles} triangles, {quads} quadrilaterals, {trapezoids} of them a face in a face), worst relative difference {worst:.1e}"
        );
        // The trapezoid's closed form itself ran (not only the sweep after
        // an overhang).
        let closed = winkler::TRAPEZOIDS.with(|t| t.get()) - closed0;
        println!("  faces in faces in closed form: {closed}");
        assert!(
            checked > 5_000 && triangles > 1_000 && trapezoids > 200 && closed > 150,
            "{checked} {triangles} {trapezoids} {closed}"
        );
    }

    /// Asserts that case `k`'s contact by a fast path (`new`) is the clip
    /// reference's (`old`) to 1e-9: normal, relative overlap, point (over the
    /// size `r`) and relative force scale. Returns the largest difference.
    fn same_contact(k: usize, new: &ContactPoint, old: &ContactPoint, r: f64) -> f64 {
        let err = [
            (new.normal - old.normal).length(),
            (new.overlap - old.overlap).abs() / old.overlap,
            (new.point - old.point).length() / r,
            (new.force_scale - old.force_scale).abs() / old.force_scale,
        ];
        for (i, e) in err.iter().enumerate() {
            assert!(
                *e <= 1e-9,
                "case {k}, component {i}: {e:e}\n{new:?}\n{old:?}"
            );
        }
        err.into_iter().fold(0.0, f64::max)
    }

    /// The `Winkler` contact with the corner path (`corner::winkler_corner`)
    /// against the clip-only reference, on random hexagon pairs and random
    /// convex pairs of up to 8 sides, shallow to deep, with and without a
    /// previous normal: the same `None`/`Some` and the same contact to 1e-9.
    #[test]
    fn winkler_corner_path_matches_the_clip() {
        let mut rng = Rng(0x0c07_7e57);
        let (mut contacts, mut corners, mut worst) = (0, 0, 0.0f64);
        let taken0 = corner::counts::get();
        for k in 0..30_000 {
            let (a, b) = winkler_pair(&mut rng, k);
            let reach = a.bounding_radius() + b.bounding_radius();
            let depth = [1e-6, 1e-3, 0.05, 0.4][k % 4];
            let dir = DVec2::from_angle(rng.range(-PI, PI));
            let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
            // From the inscribed circles' sum (less `depth`) to the reach.
            let near = (a.inscribed_radius() + b.inscribed_radius()) * (1.0 - depth);
            let pb = pa + dir * rng.range(near, reach);
            let (ra, rb) = (
                DVec2::from_angle(rng.range(-PI, PI)),
                DVec2::from_angle(rng.range(-PI, PI)),
            );
            let prev = (k % 5 == 1).then_some(dir);
            let (mut new, mut old) = (ContactPoint::NONE, ContactPoint::NONE);
            let mut gap = 0.0;
            let new = polygon_polygon_n::<8, 18, true>(
                pa, ra, &a, pb, rb, &b, prev, &mut new, &mut gap, &mut 0,
            )
            .then_some(new);
            let old = polygon_polygon_n::<8, 18, false>(
                pa, ra, &a, pb, rb, &b, prev, &mut old, &mut 0.0, &mut 0,
            )
            .then_some(old);
            let (Some(new), Some(old)) = (new, old) else {
                assert_eq!(new, old, "case {k}");
                continue;
            };
            let r = a.bounding_radius().max(b.bounding_radius());
            worst = worst.max(same_contact(k, &new, &old, r));
            assert_eq!(
                (new.curvature_a, new.curvature_b),
                (old.curvature_a, old.curvature_b)
            );
            contacts += 1;
            let inv = DVec2::new(ra.x, -ra.y);
            let (off, rel) = (inv.rotate(pb - pa), inv.rotate(rb));
            let pair = corner::Pair {
                av: &a.vertices,
                a_lines: a.face_lines(),
                bv: &b.vertices,
                b_lines: b.face_lines(),
                off,
                rel,
                ell: a.mean_side().min(b.mean_side()),
            };
            corners += usize::from(matches!(
                corner::winkler_corner(&pair, &mut 0),
                Corner::Contact(_)
            ));
        }
        let taken = corner::counts::get().map(|x| x as i64);
        let taken: Vec<i64> = taken
            .iter()
            .zip(taken0)
            .map(|(t, t0)| t - t0 as i64)
            .collect();
        println!(
            "corner path vs clip: {contacts} contacts ({corners} by the corner path; faces of b / a in a face {} / {}, deeper neighbour of b / a {} / {}), worst relative difference {worst:.1e}",
            taken[0], taken[1], taken[2], taken[3]
        );
        assert!(contacts > 15_000 && corners > 4_000, "{contacts} {corners}");
        // Each later-added configuration decided some contacts
        // (checked against the clip above).
        assert!(taken.iter().all(|t| *t > 20), "{taken:?}");
    }

    /// The bits of a contact (all its fields).
    fn contact_bits(c: &ContactPoint) -> [u64; 8] {
        [
            c.normal.x,
            c.normal.y,
            c.overlap,
            c.point.x,
            c.point.y,
            c.curvature_a,
            c.curvature_b,
            c.force_scale,
        ]
        .map(f64::to_bits)
    }

    /// The noted configurations four at a time in vector lanes
    /// (`noted4::noted_contacts`) against the scalar path: on random
    /// hexagon pairs and the next step's pose, a lane holds exactly when the
    /// scalar path's note decided the contact by its triangle or
    /// quadrilateral, and then with the scalar bits; both kinds of lane
    /// (held, fell back) occur for every note kind.
    #[test]
    fn lanes_give_the_scalar_bits_of_noted_configurations() {
        use super::super::noted4::{self, Kind, Lane};
        let bits = contact_bits;
        let mut rng = Rng(0x1a2e_5eed);
        let pool: Vec<ConvexPolygon> = (0..12)
            .map(|_| {
                ConvexPolygon::regular(6, rng.range(0.5, 1.5))
                    .unwrap()
                    .with_overlap(OverlapMeasure::Winkler)
            })
            .collect();
        // Per kind: the rows waiting, with the scalar path's contact when
        // its note decided it by the triangle or the quadrilateral (None
        // otherwise).
        let mut queues: [Vec<(Lane, Option<ContactPoint>)>; 3] = [vec![], vec![], vec![]];
        let (mut held, mut fell_back) = ([0; 3], [0; 3]);
        for k in 0..40_000 {
            let (a, b) = (&pool[k % 12], &pool[(k / 12 + 5 * k) % 12]);
            let depth = [1e-3, 0.05, 0.2][k % 3];
            let dir = DVec2::from_angle(rng.range(-PI, PI));
            let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
            let near = (a.inscribed_radius() + b.inscribed_radius()) * (1.0 - depth);
            let reach = a.bounding_radius() + b.bounding_radius();
            let pb = pa + dir * rng.range(near, reach);
            let (ta, tb) = (rng.range(-PI, PI), rng.range(-PI, PI));
            let (ra, rb) = (DVec2::from_angle(ta), DVec2::from_angle(tb));
            let mut note = 0;
            let mut cp = ContactPoint::NONE;
            if !polygon_polygon_n::<8, 18, true>(
                pa, ra, a, pb, rb, b, None, &mut cp, &mut 0.0, &mut note,
            ) {
                continue;
            }
            let Some((kind, .., a_corner)) = noted4::lane_kind(
                &super::super::Shape::Polygon(Box::new(a.clone())),
                &super::super::Shape::Polygon(Box::new(b.clone())),
                note,
            ) else {
                continue;
            };
            // The next step: b moved (up to 2 % of a size: some notes no
            // longer hold, and some pairs part).
            let step = 0.02 * reach * rng.next();
            let pb = pb + DVec2::from_angle(rng.range(-PI, PI)) * step;
            let rb = DVec2::from_angle(tb + rng.range(-0.02, 0.02));
            let trapezoids = super::corner::counts::get();
            let mut h = note;
            let hit = polygon_polygon_n::<8, 18, true>(
                pa, ra, a, pb, rb, b, None, &mut cp, &mut 0.0, &mut h,
            );
            let by_triangle =
                hit && h == note && super::corner::counts::get()[..2] == trapezoids[..2];
            let lane = Lane {
                a,
                b,
                pa,
                rot_a: ra,
                pb,
                rot_b: rb,
                corner: (note & 7) as usize,
                a_corner,
            };
            let q = &mut queues[kind as usize];
            q.push((lane, by_triangle.then_some(cp)));
            if q.len() == 4 {
                let rows = std::array::from_fn(|l| q[l].0);
                let mut out = [ContactPoint::NONE; 4];
                let got = noted4::noted_contacts::<6>(kind, &rows, &mut out);
                for (l, (_, want)) in q.iter().enumerate() {
                    assert_eq!(
                        got & 1 << l != 0,
                        want.is_some(),
                        "case {k}, lane {l}, {kind:?}"
                    );
                    if let Some(want) = want {
                        assert_eq!(bits(&out[l]), bits(want), "case {k}, lane {l}, {kind:?}");
                        held[kind as usize] += 1;
                    } else {
                        fell_back[kind as usize] += 1;
                    }
                }
                q.clear();
            }
        }
        println!("lanes held (B, A, Q) {held:?}, fell back {fell_back:?}");
        for kind in [Kind::B, Kind::A, Kind::Q] {
            assert!(held[kind as usize] > 2_000, "{kind:?}: {held:?}");
            assert!(fell_back[kind as usize] > 100, "{kind:?}: {fell_back:?}");
        }
    }

    /// The contact's note (`ContactPair::hint`): the configuration that
    /// decided a contact, tried first on the next call, gives the contact
    /// the search gives. On random hexagon and convex pairs: the same pose
    /// again gives the same bits and keeps the note; a pose moved a little
    /// gives, where the search decides by the same configuration, the same
    /// bits, and otherwise the same contact to 1e-9 (the search clipped
    /// what the note found); and any other note, however wrong, is checked
    /// before it is used, so it changes the contact by round-off at most.
    #[test]
    fn noted_configurations_give_the_contact_the_search_gives() {
        let bits = contact_bits;
        let call =
            |pose: (DVec2, DVec2, DVec2, DVec2), a: &ConvexPolygon, b: &ConvexPolygon, note: u8| {
                let (pa, ra, pb, rb) = pose;
                let (mut cp, mut note) = (ContactPoint::NONE, note);
                let hit = polygon_polygon_n::<8, 18, true>(
                    pa, ra, a, pb, rb, b, None, &mut cp, &mut 0.0, &mut note,
                );
                (hit.then_some(cp), note)
            };
        let mut rng = Rng(0x4e07_ed00);
        let (mut noted, mut same_path, mut other_path, mut wrong) = (0, 0, 0, 0);
        for k in 0..30_000 {
            let (a, b) = winkler_pair(&mut rng, k);
            let depth = [1e-3, 0.05, 0.2][k % 3];
            let dir = DVec2::from_angle(rng.range(-PI, PI));
            let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
            let near = (a.inscribed_radius() + b.inscribed_radius()) * (1.0 - depth);
            let reach = a.bounding_radius() + b.bounding_radius();
            let pb = pa + dir * rng.range(near, reach);
            let (ta, tb) = (rng.range(-PI, PI), rng.range(-PI, PI));
            let pose = (pa, DVec2::from_angle(ta), pb, DVec2::from_angle(tb));
            let r = a.bounding_radius().max(b.bounding_radius());
            let (first, h) = call(pose, &a, &b, 0);
            let Some(first) = first else { continue };
            if h == 0 {
                continue;
            }
            noted += 1;
            // The same pose with the note: the same bits, the same note.
            let (again, h2) = call(pose, &a, &b, h);
            assert_eq!(again.map(|c| bits(&c)), Some(bits(&first)), "case {k}");
            assert_eq!(h2, h, "case {k}");
            // The next step's pose: a small move of b.
            let step = 1e-3 * r;
            let moved = (
                pa,
                pose.1,
                pb + DVec2::from_angle(rng.range(-PI, PI)) * step,
                DVec2::from_angle(tb + rng.range(-1e-3, 1e-3)),
            );
            let (searched, hs) = call(moved, &a, &b, 0);
            let (hinted, hh) = call(moved, &a, &b, h);
            match (searched, hinted) {
                (Some(s), Some(t)) if hs == hh && hs != 0 => {
                    assert_eq!(bits(&s), bits(&t), "case {k}");
                    same_path += 1;
                }
                (Some(s), Some(t)) => {
                    same_contact(k, &t, &s, r);
                    other_path += 1;
                }
                (s, t) => assert_eq!(s.is_some(), t.is_some(), "case {k}"),
            }
            // A wrong note (any kind, any corners) is checked first.
            let bad = (rng.next() * 255.0) as u8 + 1;
            let (with_bad, _) = call(pose, &a, &b, bad);
            let with_bad =
                with_bad.unwrap_or_else(|| panic!("case {k}: note {bad:#x} lost the contact"));
            if bits(&with_bad) != bits(&first) {
                same_contact(k, &with_bad, &first, r);
                wrong += 1;
            }
        }
        println!(
            "notes: {noted} noted contacts; moved: {same_path} by the same configuration (same bits), {other_path} otherwise (to 1e-9); wrong notes that changed bits: {wrong}"
        );
        assert!(noted > 10_000 && same_path > 8_000, "{noted} {same_path}");
    }

    /// The `Winkler` polygon–wall contact with the corner path
    /// (`corner::winkler_wall`: a corner or a face of the polygon in the
    /// wall) against the clip-only reference, on random hexagons and convex
    /// polygons of up to 8 sides pressed into a wall segment at random
    /// angles and depths, some across the segment's ends: the same
    /// `None`/`Some` and the same contact to 1e-9, and both configurations
    /// taken by the corner path.
    #[test]
    fn winkler_wall_corner_path_matches_the_clip() {
        let mut rng = Rng(0x3a11_c0de);
        let (mut contacts, mut corners, mut faces, mut worst) = (0, 0, 0, 0.0f64);
        for k in 0..30_000 {
            let (poly, _) = winkler_pair(&mut rng, k);
            let normal = DVec2::from_angle(rng.range(-PI, PI));
            let tangent = DVec2::new(normal.y, -normal.x);
            // An endless wall every fifth case.
            let half = if k % 5 == 4 { f64::INFINITY } else { 3.0 };
            let wall = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let r = poly.bounding_radius();
            let depth = [1e-6, 1e-3, 0.05, 0.4][k % 4];
            let along = rng.range(-3.0 - r, 3.0 + r);
            let p = wall
                + tangent * along
                + normal * rng.range(poly.inscribed_radius() * (1.0 - depth), r);
            // A face nearly flat on the wall every other case.
            let angle = if k % 2 == 0 {
                let face = poly.normals[k % poly.normals.len()];
                face.angle_to(-normal) + rng.range(-1e-2, 1e-2)
            } else {
                rng.range(-PI, PI)
            };
            let rot = DVec2::from_angle(angle);
            let w = (wall, normal, tangent, half);
            let new = polygon_wall_n::<12, true>(p, rot, &poly, w);
            let old = polygon_wall_n::<12, false>(p, rot, &poly, w);
            let (Some(new), Some(old)) = (new, old) else {
                assert_eq!(new, old, "case {k}");
                continue;
            };
            worst = worst.max(same_contact(k, &new, &old, r));
            contacts += 1;
            let subject: Vec<DVec2> = poly.vertices.iter().map(|v| p + rot.rotate(*v)).collect();
            let line = (normal, normal.dot(wall));
            let wt = tangent.dot(wall);
            if corner::winkler_wall(&subject, line, tangent, wt, half, p, poly.mean_side())
                .is_some()
            {
                let inside = subject
                    .iter()
                    .filter(|v| normal.dot(**v) - line.1 <= 0.0)
                    .count();
                corners += usize::from(inside == 1);
                faces += usize::from(inside == 2);
            }
        }
        println!(
            "wall corner path vs clip: {contacts} contacts ({corners} corners and {faces} faces by the corner path), worst relative difference {worst:.1e}"
        );
        assert!(
            contacts > 8_000 && corners > 3_000 && faces > 1_500,
            "{contacts} {corners} {faces}"
        );
    }

    /// The gap `polygon_polygon_gap` reports for a pair it finds apart is a
    /// true lower bound on their distance: it does not exceed the distance
    /// between the two boundaries (the least vertex–edge distance), and after
    /// random rigid motions of
    /// both bodies whose points move less than the gap in all (|Δx| + R|Δθ|
    /// each, R the bounding radius), the clip-only reference still finds
    /// them apart. Random hexagon and convex pairs near touching, most of
    /// them inside each other's bounding circles (so that the gap comes
    /// from the corner test's axes).
    #[test]
    fn reported_gaps_are_lower_bounds_on_the_distance() {
        let mut rng = Rng(0x6a95_0001);
        let (mut apart, mut inside_circles, mut moved_close) = (0, 0, 0);
        for k in 0..40_000 {
            let (a, b) = winkler_pair(&mut rng, k);
            let (ra_, rb_) = (a.bounding_radius(), b.bounding_radius());
            let near = a.inscribed_radius() + b.inscribed_radius();
            let dir = DVec2::from_angle(rng.range(-PI, PI));
            let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
            let pb = pa + dir * rng.range(near, (ra_ + rb_) * 1.05);
            let (ta, tb) = (rng.range(-PI, PI), rng.range(-PI, PI));
            let (mut cp, mut gap) = (ContactPoint::NONE, f64::NAN);
            let rot = DVec2::from_angle;
            if polygon_polygon_gap(pa, rot(ta), &a, pb, rot(tb), &b, None, &mut cp, &mut gap) {
                assert_eq!(gap, 0.0, "case {k}");
                continue;
            }
            assert!(gap >= 0.0, "case {k}: gap {gap}");
            if gap == 0.0 {
                continue;
            }
            apart += 1;
            inside_circles += usize::from((pb - pa).length() < ra_ + rb_);
            let world = |p: &ConvexPolygon, at: DVec2, t: f64| -> Vec<DVec2> {
                p.vertices.iter().map(|v| at + rot(t).rotate(*v)).collect()
            };
            let distance = boundary_distance(&world(&a, pa, ta), &world(&b, pb, tb));
            assert!(
                gap <= distance + 1e-12 * (ra_ + rb_),
                "case {k}: gap {gap:e} > distance {distance:e}"
            );
            // Split 0.999 of the gap at random between the four motions.
            let mut w = [0.0; 4];
            for x in &mut w {
                *x = rng.range(0.0, 1.0);
            }
            let sum: f64 = w.iter().sum();
            let budget = w.map(|x| 0.999 * gap * x / sum);
            let shift = |len: f64, rng: &mut Rng| DVec2::from_angle(rng.range(-PI, PI)) * len;
            let (da, db) = (shift(budget[0], &mut rng), shift(budget[1], &mut rng));
            let sign = |rng: &mut Rng| {
                if rng.range(-1.0, 1.0) < 0.0 {
                    -1.0
                } else {
                    1.0
                }
            };
            let ta2 = ta + sign(&mut rng) * budget[2] / ra_;
            let tb2 = tb + sign(&mut rng) * budget[3] / rb_;
            let (pa2, pb2) = (pa + da, pb + db);
            moved_close += usize::from(polygon_polygon_n::<8, 18, false>(
                pa2,
                rot(ta2),
                &a,
                pb2,
                rot(tb2),
                &b,
                None,
                &mut cp,
                &mut 0.0,
                &mut 0,
            ));
            // The same with b moved straight at a by the whole gap budget.
            let towards = (pa - pb).normalize() * (0.999 * gap);
            moved_close += usize::from(polygon_polygon_n::<8, 18, false>(
                pa,
                rot(ta),
                &a,
                pb + towards,
                rot(tb),
                &b,
                None,
                &mut cp,
                &mut 0.0,
                &mut 0,
            ));
        }
        assert_eq!(moved_close, 0, "pairs that touched within their gap");
        assert!(
            apart > 10_000 && inside_circles > 5_000,
            "{apart} {inside_circles}"
        );
    }

    /// The least distance between a vertex of one closed polygon and an
    /// edge of the other: the distance between two disjoint convex polygons.
    fn boundary_distance(x: &[DVec2], y: &[DVec2]) -> f64 {
        let to_edge = |p: DVec2, a: DVec2, b: DVec2| {
            let e = b - a;
            let t = ((p - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
            (a + e * t - p).length()
        };
        let mut d = f64::INFINITY;
        for (p, q) in [(x, y), (y, x)] {
            for v in p {
                for i in 0..q.len() {
                    d = d.min(to_edge(*v, q[i], q[(i + 1) % q.len()]));
                }
            }
        }
        d
    }

    /// Polygons with the same centre overlap: the corner test must not
    /// call them apart along a line of centres of zero length.
    #[test]
    fn concentric_polygons_touch() {
        let a = ConvexPolygon::regular(6, 1.0)
            .unwrap()
            .with_overlap(OverlapMeasure::Winkler);
        let b = ConvexPolygon::regular(6, 0.8)
            .unwrap()
            .with_overlap(OverlapMeasure::Winkler);
        let p = DVec2::new(0.3, -0.2);
        let (rot_a, rot_b) = (DVec2::from_angle(0.1), DVec2::from_angle(0.4));
        let mut cp = ContactPoint::NONE;
        let mut gap = f64::NAN;
        let touch = polygon_polygon_gap(p, rot_a, &a, p, rot_b, &b, None, &mut cp, &mut gap);
        assert!(touch && gap == 0.0, "{touch} {gap}");
    }

    #[test]
    fn potential_forces_are_the_gradient_of_the_overlap() {
        for m in POTENTIALS {
            pair_force_is_the_gradient_of_the_overlap(m);
        }
    }

    #[test]
    fn potential_wall_forces_are_the_gradient_of_the_overlap() {
        for m in POTENTIALS {
            wall_force_is_the_gradient_of_the_overlap(m);
        }
    }

    fn pair_force_is_the_gradient_of_the_overlap(measure: OverlapMeasure) {
        let conservative = |p: &ConvexPolygon| p.clone().with_overlap(measure);
        // The contact reports δ and a generalised force: moving b by dx
        // changes δ by −s n·dx, turning b by dθ about its centroid by
        // −(p − c_b) × s n dθ, turning a by +(p − c_a) × s n dθ (s the force
        // scale, n the normal, p the point). Checked against finite
        // differences of δ itself, for random convex pairs and hexagons.
        let mut rng = Rng(0x5eed_cafe);
        let (mut checked, mut worst) = (0, 0.0f64);
        for k in 0..6000 {
            let (a, b) = if k % 2 == 0 {
                (
                    conservative(&random_convex(&mut rng, 12)),
                    conservative(&random_convex(&mut rng, 12)),
                )
            } else {
                let h = conservative(&ConvexPolygon::regular(6, 1.0).unwrap());
                (h.clone(), h)
            };
            let pa = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let reach = a.bounding_radius() + b.bounding_radius();
            let pb = pa + DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.6, 1.0) * reach;
            let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
            let Some(c) = polygon_polygon(pa, aa, &a, pb, ab, &b, None) else {
                continue;
            };
            if c.force_scale == 1.0 {
                continue; // fallback (nested or degenerate)
            }
            let delta = |pa: DVec2, aa: f64, pb: DVec2, ab: f64| {
                polygon_polygon(pa, aa, &a, pb, ab, &b, None)
                    .filter(|c| c.force_scale != 1.0)
                    .map(|c| c.overlap)
            };
            let h = 1e-7 * reach;
            let g = c.normal * c.force_scale;
            let expect = [
                -g.x,
                -g.y,
                -(c.point - pb).perp_dot(g),
                (c.point - pa).perp_dot(g),
            ];
            let got = [
                smooth_derivative(|e| delta(pa, aa, pb + DVec2::X * e, ab), h),
                smooth_derivative(|e| delta(pa, aa, pb + DVec2::Y * e, ab), h),
                smooth_derivative(|e| delta(pa, aa, pb, ab + e), 1e-7),
                smooth_derivative(|e| delta(pa, aa + e, pb, ab), 1e-7),
            ];
            if got.iter().any(|g| g.is_none()) {
                continue;
            }
            for (i, (e, g)) in expect.iter().zip(got).enumerate() {
                let g = g.unwrap();
                let err = (e - g).abs() / (c.force_scale * reach.max(1.0));
                worst = worst.max(err);
                assert!(err < 1e-5, "component {i}: {e} vs {g} ({c:?})");
            }
            checked += 1;
        }
        println!("{measure:?} gradient: {checked} pairs, worst relative error {worst:.1e}");
        assert!(checked > 1000, "{checked}");
    }

    fn wall_force_is_the_gradient_of_the_overlap(measure: OverlapMeasure) {
        let conservative = |p: &ConvexPolygon| p.clone().with_overlap(measure);
        let mut rng = Rng(0xa11_3a11);
        let mut checked = 0;
        for k in 0..3000 {
            let poly = if k % 2 == 0 {
                conservative(&random_convex(&mut rng, 12))
            } else {
                conservative(&ConvexPolygon::regular(6, 1.0).unwrap())
            };
            let r = poly.bounding_radius();
            let p = DVec2::new(rng.range(-1.0, 1.0), rng.range(0.2, 1.0) * r);
            let ang = rng.range(-4.0, 4.0);
            let half = if k % 3 == 0 { 1.5 } else { f64::INFINITY };
            let wall = |p: DVec2, ang: f64| {
                polygon_wall(p, ang, &poly, DVec2::ZERO, DVec2::Y, DVec2::X, half)
                    .filter(|c| c.force_scale != 1.0)
            };
            let Some(c) = wall(p, ang) else { continue };
            let delta = |p: DVec2, ang: f64| wall(p, ang).map(|c| c.overlap);
            let g = c.normal * c.force_scale;
            let expect = [g.x, g.y, (c.point - p).perp_dot(g)];
            let got = [
                smooth_derivative(|e| delta(p + DVec2::X * e, ang), 1e-7),
                smooth_derivative(|e| delta(p + DVec2::Y * e, ang), 1e-7),
                smooth_derivative(|e| delta(p, ang + e), 1e-7),
            ];
            if got.iter().any(|g| g.is_none()) {
                continue;
            }
            for (i, (e, g)) in expect.iter().zip(got).enumerate() {
                let g = g.unwrap();
                assert!(
                    (e - g).abs() < 1e-5 * c.force_scale * r.max(1.0),
                    "component {i}: {e} vs {g} ({c:?})"
                );
            }
            checked += 1;
        }
        assert!(checked > 500, "{checked}");
    }

    #[test]
    fn chord_force_is_the_area_gradient() {
        // Finite differences of the overlap area A: moving b by dx changes A
        // by −L n·dx, turning b by dθ about its centroid by −L (m − c_b)×n dθ
        // (and turning a about its own centroid by +L (m − c_a)×n dθ), with
        // L n = the chord vector and m the contact point.
        let mut rng = Rng(0xfeed_f00d);
        let mut checked = 0;
        for _ in 0..3000 {
            let a = chord(&random_convex(&mut rng, 12));
            let b = chord(&random_convex(&mut rng, 12));
            let pa = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let pb = pa + DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.5, 3.5);
            let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
            let Some(c) = polygon_polygon(pa, aa, &a, pb, ab, &b, None) else {
                continue;
            };
            let area = overlap_area(pa, aa, &a, pb, ab, &b);
            // Skip the nested fallback (the area does not change under
            // translation, there is no chord).
            if area < 1e-6 || (area - a.area().min(b.area())).abs() < 1e-9 {
                continue;
            }
            let ln = c.normal * (area / c.overlap);
            if c.overlap
                >= CHORD_DEPTH_CAP * brute_min_depth(pa, aa, &a, pb, ab, &b).unwrap() * (1.0 - 1e-9)
            {
                continue; // capped: deep overlap, A/L not the overlap
            }
            let h = 1e-6;
            let f = |pa: DVec2, aa: f64, pb: DVec2, ab: f64| overlap_area(pa, aa, &a, pb, ab, &b);
            let dx =
                (f(pa, aa, pb + DVec2::X * h, ab) - f(pa, aa, pb - DVec2::X * h, ab)) / (2.0 * h);
            let dy =
                (f(pa, aa, pb + DVec2::Y * h, ab) - f(pa, aa, pb - DVec2::Y * h, ab)) / (2.0 * h);
            let dtb = (f(pa, aa, pb, ab + h) - f(pa, aa, pb, ab - h)) / (2.0 * h);
            let dta = (f(pa, aa + h, pb, ab) - f(pa, aa - h, pb, ab)) / (2.0 * h);
            let scale = ln.length().max(1e-3);
            let tol = 1e-6 * scale + 1e-7;
            assert!(
                (DVec2::new(dx, dy) + ln).length() < tol,
                "{dx} {dy} vs {ln:?}"
            );
            assert!(
                (dtb + (c.point - pb).perp_dot(ln)).abs() < tol * 3.0,
                "{dtb}"
            );
            assert!(
                (dta - (c.point - pa).perp_dot(ln)).abs() < tol * 3.0,
                "{dta}"
            );
            checked += 1;
        }
        assert!(checked > 500, "{checked}");
    }

    #[test]
    fn chord_contact_shapes() {
        let h = chord(&ConvexPolygon::regular(6, 1.0).unwrap());
        let rc = h.bounding_radius();
        let d = 1e-3;
        // Head-on corner–corner: diamond overlap with diagonals d and √3 d,
        // normal along the line of centres, point on it, A/L = d/2.
        let c = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &h,
            DVec2::new(2.0 * rc - d, 0.0),
            0.0,
            &h,
            None,
        )
        .unwrap();
        assert!((c.normal - DVec2::X).length() < 1e-9, "{:?}", c.normal);
        assert!(close(c.overlap, 0.5 * d, 1e-9));
        assert!((c.point - DVec2::new(rc - 0.5 * d, 0.0)).length() < 1e-12);
        // ... the same with any prev normal: no hysteresis, no flip.
        for prev in [DVec2::from_angle(0.5), DVec2::from_angle(-0.5), -DVec2::X] {
            let c2 = polygon_polygon(
                DVec2::ZERO,
                0.0,
                &h,
                DVec2::new(2.0 * rc - d, 0.0),
                0.0,
                &h,
                Some(prev),
            )
            .unwrap();
            assert!((c2.normal - c.normal).length() < 1e-9);
            assert!(close(c2.overlap, c.overlap, 1e-15));
            assert!((c2.point - c.point).length() < 1e-15);
        }
        // Face to face, offset: the chord joins the ends of the overlap, its
        // midpoint is the middle of the common face.
        let s = chord(&square(1.0));
        let c = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &s,
            DVec2::new(0.4, 2.0 - d),
            0.0,
            &s,
            None,
        )
        .unwrap();
        let l = (1.6f64 * 1.6 + d * d).sqrt();
        assert!(close(c.overlap, 1.6 * d / l, 1e-12));
        assert!(
            (c.normal - DVec2::new(d, 1.6) / l).length() < 1e-9,
            "{:?}",
            c.normal
        );
        assert!((c.point - DVec2::new(0.2, 1.0 - 0.5 * d)).length() < 1e-12);
        // Swap symmetry.
        let c2 = polygon_polygon(
            DVec2::new(0.4, 2.0 - d),
            0.0,
            &s,
            DVec2::ZERO,
            0.0,
            &s,
            None,
        )
        .unwrap();
        assert!((c2.normal + c.normal).length() < 1e-12);
        assert!(close(c2.overlap, c.overlap, 1e-15) && (c2.point - c.point).length() < 1e-14);
        // A corner entering a face: chord on the face, A/L = depth/2.
        let c = polygon_polygon(
            DVec2::ZERO,
            PI / 4.0,
            &s,
            DVec2::new(0.1, 2f64.sqrt() + 1.0 - d),
            0.0,
            &s,
            None,
        )
        .unwrap();
        assert!((c.normal - DVec2::Y).length() < 1e-9);
        assert!(close(c.overlap, 0.5 * d, 1e-12));
        assert!((c.point - DVec2::new(0.0, 2f64.sqrt() - d)).length() < 1e-12);
    }

    #[test]
    fn chord_degenerate_cases_are_finite_and_continuous() {
        let h = chord(&ConvexPolygon::regular(6, 1.0).unwrap());
        let s = chord(&square(1.0));
        let rc = h.bounding_radius();
        let ok = |c: &ContactPoint| {
            c.normal.is_finite()
                && (c.normal.length() - 1.0).abs() < 1e-12
                && c.overlap.is_finite()
                && c.overlap >= 0.0
                && c.point.is_finite()
        };
        // First touch: the normal tends to the SAT normal, the overlap to 0.
        for d in [1e-3, 1e-6, 1e-9, 1e-12, 1e-15] {
            // corner–corner, slightly off the line of centres
            let c = polygon_polygon(
                DVec2::ZERO,
                0.0,
                &h,
                DVec2::new(2.0 * rc - d, 0.3 * d),
                0.0,
                &h,
                Some(DVec2::X),
            );
            if let Some(c) = c {
                assert!(ok(&c), "{c:?}");
                assert!(c.overlap <= 2.0 * d + 1e-15);
            }
            // corner on a face
            let c = polygon_polygon(
                DVec2::ZERO,
                PI / 4.0,
                &s,
                DVec2::new(0.1, 2f64.sqrt() + 1.0 - d),
                0.0,
                &s,
                None,
            );
            if let Some(c) = c {
                assert!(ok(&c), "{c:?}");
                assert!((c.normal - DVec2::Y).length() < 1e-6, "{d}: {:?}", c.normal);
                assert!(c.overlap <= 2.0 * d + 1e-15);
            }
        }
        // A vertex exactly on the other's edge, and exactly coincident faces.
        for pb in [
            DVec2::new(0.0, 2.0),
            DVec2::new(1.0, 2.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.5, 1.5),
        ] {
            if let Some(c) = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, None) {
                assert!(ok(&c), "{pb}: {c:?}");
            }
        }
        let c = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &s,
            DVec2::new(0.0, 2.0 - 1e-3),
            0.0,
            &s,
            None,
        )
        .unwrap();
        assert!(ok(&c) && (c.normal - DVec2::Y).length() < 1e-12 && close(c.overlap, 1e-3, 1e-12));
        // Nested (a small square inside a big one, and concentric): SAT fallback.
        let small = chord(&square(0.2));
        for off in [DVec2::ZERO, DVec2::new(0.3, 0.1), DVec2::new(0.0, 0.79)] {
            let c = polygon_polygon(DVec2::ZERO, 0.0, &s, off, 0.3, &small, None).unwrap();
            assert!(ok(&c), "{c:?}");
            let c2 = polygon_polygon(DVec2::ZERO, 0.0, &s, off, 0.3, &small, None).unwrap();
            assert_eq!(c, c2);
            let c3 = polygon_polygon(off, 0.3, &small, DVec2::ZERO, 0.0, &s, None).unwrap();
            assert!(ok(&c3), "{c3:?}");
        }
        // Identical placement.
        let c = polygon_polygon(DVec2::ZERO, 0.0, &h, DVec2::ZERO, 0.0, &h, None).unwrap();
        assert!(ok(&c), "{c:?}");
        // Random deep and shallow overlaps: always finite.
        let mut rng = Rng(5);
        for _ in 0..20000 {
            let a = chord(&random_convex(&mut rng, 10));
            let b = chord(&random_convex(&mut rng, 10));
            let pb = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.0, 3.0);
            let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
            if let Some(c) = polygon_polygon(DVec2::ZERO, aa, &a, pb, ab, &b, None) {
                assert!(ok(&c), "{c:?}");
                let d = brute_min_depth(DVec2::ZERO, aa, &a, pb, ab, &b).unwrap_or(0.0);
                assert!(c.overlap <= CHORD_DEPTH_CAP * d * (1.0 + 1e-12) + 1e-15);
            }
        }
    }

    #[test]
    fn chord_mean_depth_against_sat_depth() {
        // How close the guard cap comes to binding: (A/L) / SAT depth over
        // shallow random contacts (overlap area below 2 % of the smaller
        // polygon), and for hexagons of the scenes' two sizes.
        let mut rng = Rng(77);
        let ratio = |rng: &mut Rng, a: &ConvexPolygon, b: &ConvexPolygon, dist: (f64, f64)| {
            let pb = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(dist.0, dist.1);
            let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
            let c = polygon_polygon(DVec2::ZERO, aa, a, pb, ab, b, None)?;
            let area = overlap_area(DVec2::ZERO, aa, a, pb, ab, b);
            if area > 0.02 * a.area().min(b.area()) {
                return None;
            }
            let d = brute_min_depth(DVec2::ZERO, aa, a, pb, ab, b).unwrap();
            Some(c.overlap / d)
        };
        let (mut n, mut worst) = (0, 0.0f64);
        for _ in 0..40000 {
            let a = chord(&random_convex(&mut rng, 12));
            let b = chord(&random_convex(&mut rng, 12));
            if let Some(x) = ratio(&mut rng, &a, &b, (0.5, 3.5)) {
                worst = worst.max(x);
                n += 1;
            }
        }
        let (h5, h3) = (
            chord(&ConvexPolygon::regular(6, 5.0).unwrap()),
            chord(&ConvexPolygon::regular(6, 3.0).unwrap()),
        );
        let (mut nh, mut worst_h) = (0, 0.0f64);
        for k in 0..40000 {
            let (a, b, lo) = match k % 3 {
                0 => (&h5, &h5, 10.0),
                1 => (&h5, &h3, 8.0),
                _ => (&h3, &h3, 6.0),
            };
            if let Some(x) = ratio(&mut rng, a, b, (lo - 0.5, lo + 3.0)) {
                worst_h = worst_h.max(x);
                nh += 1;
            }
        }
        println!(
            "shallow chord contacts: {n} random, largest (A/L)/depth_SAT = {worst:.4}; {nh} hexagon pairs, largest {worst_h:.4}"
        );
        assert!(n > 500 && nh > 5000, "{n} {nh}");
        assert!(worst < 0.8 * CHORD_DEPTH_CAP, "{worst}");
        assert!(worst_h <= 1.0, "{worst_h}");
    }

    #[test]
    fn chord_polygon_wall() {
        let r = 0.5;
        let h = chord(&ConvexPolygon::regular(6, r).unwrap());
        let delta = 1e-3;
        // Flat face: point on the wall line below the centroid, A/L ≈ δ.
        let c = polygon_wall(
            DVec2::new(0.3, r - delta),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!((c.normal + DVec2::Y).length() < 1e-15);
        assert!(
            (c.point - DVec2::new(0.3, 0.0)).length() < 1e-12,
            "{:?}",
            c.point
        );
        let s = 2.0 * r / 3f64.sqrt();
        let (b1, b2) = (s, s + 2.0 * delta / 3f64.sqrt());
        assert!(close(c.overlap, 0.5 * (b1 + b2) * delta / b2, 1e-12));
        // Corner: triangle, A/L = δ/2, point on the line above the corner.
        let rc = h.bounding_radius();
        let c = polygon_wall(
            DVec2::new(0.3, rc - delta),
            PI / 6.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!(close(c.overlap, 0.5 * delta, 1e-12));
        assert!((c.point - DVec2::new(0.3, 0.0)).length() < 1e-12);
        // Tilted by θ: the force through the chord midpoint is the exact area
        // gradient in rotation too.
        let (y, th) = (r - delta, 2e-3);
        let area = |y: f64, th: f64| {
            let mut b1 = ClipBuf::<12>::new();
            let mut b2 = ClipBuf::<12>::new();
            b1.load(h.world_vertices_iter(DVec2::new(0.3, y), th));
            clip_half_plane(&b1, DVec2::Y, 0.0, 0, &mut b2);
            polygon_area(b2.as_slice())
        };
        let c = polygon_wall(
            DVec2::new(0.3, y),
            th,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        let l = area(y, th) / c.overlap;
        let e = 1e-7;
        let dth = (area(y, th + e) - area(y, th - e)) / (2.0 * e);
        let dy = (area(y + e, th) - area(y - e, th)) / (2.0 * e);
        assert!(close(dy, -l, 1e-6 * l), "{dy} vs {l}");
        let lever = (c.point - DVec2::new(0.3, y)).perp_dot(c.normal * l);
        assert!(close(dth, lever, 1e-8), "{dth} vs {lever}");
        // Over the segment end: chord limited to the segment.
        let c = polygon_wall(
            DVec2::new(10.0, r - delta),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        )
        .unwrap();
        assert!(c.point.x < 10.0 && c.point.x > 10.0 - 0.5 * s);
        assert!(c.overlap.is_finite() && c.overlap > 0.0 && c.overlap <= delta);
        // Just touching: finite.
        for d in [1e-9, 1e-13, 1e-16] {
            if let Some(c) = polygon_wall(
                DVec2::new(0.0, rc - d),
                PI / 6.0,
                &h,
                DVec2::ZERO,
                DVec2::Y,
                DVec2::X,
                10.0,
            ) {
                assert!(c.overlap.is_finite() && c.overlap <= d && c.point.is_finite());
            }
        }
    }
}
