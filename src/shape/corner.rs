//! The Winkler contact of a corner poking into a face, recognised without
//! clipping: the overlap of most shallow contacts between small polygons.
//!
//! Let P be a corner of a convex polygon Y inside a convex polygon X, and
//! let both edges of Y at P leave X through the same face f (each crosses
//! f's line between the lines of f's two neighbours, that is within the
//! face). Then X ∩ Y is the triangle (q₁, P, q₂) of P and the two
//! crossings: Y's boundary meets f's line only at the two crossings (Y is
//! convex), so the part of Y on X's side of that line is the triangle,
//! which lies in X (its corners do). [`corner_face`] checks exactly this,
//! with the clip's arithmetic for "inside" (`n·p − c ≤ 0`), so the clip of b
//! by a's faces would give that triangle too (up to a corner lying on a
//! line to round-off), and [`winkler::triangle_potential`] gives the
//! contact [`winkler::potential`] gives for it.
//!
//! [`winkler_corner`] tries the corner of b deepest towards a, then the
//! corner of a deepest towards b. Those two corners also give a cheap
//! separating axis, the line of centres.
use glam::DVec2;

use super::winkler::{self, Potential};

/// Largest number of vertices of either polygon [`winkler_corner`] is used
/// for.
pub(super) const MAX_VERTICES: usize = 8;

/// The two polygons of a pair in a's body frame, where the narrow phase
/// works, and the map from a's frame into b's.
pub(super) struct Pair<'a> {
    /// a's vertices and face lines (outward normal n, offset c: n·x ≤ c
    /// inside).
    pub av: &'a [DVec2],
    pub a_lines: &'a [(DVec2, f64)],
    /// b's vertices in a's frame and b's face lines in b's own frame.
    pub wb: &'a [DVec2],
    pub b_lines: &'a [(DVec2, f64)],
    /// b's centroid in a's frame and b's rotation relative to a
    /// (cos, sin): a point x of b's frame is at `off + rel.rotate(x)`.
    pub off: DVec2,
    pub rel: DVec2,
    /// The reference length ℓ of the Winkler overlap.
    pub ell: f64,
}

impl Pair<'_> {
    /// A point of a's frame in b's frame.
    #[inline(always)]
    fn to_b(&self, x: DVec2) -> DVec2 {
        DVec2::new(self.rel.x, -self.rel.y).rotate(x - self.off)
    }
}

/// What [`winkler_corner`] found.
pub(super) enum Corner {
    /// A corner in a face: the Winkler potential of the triangle (b is the
    /// subject, as in the clip of b by a).
    Contact(Potential),
    /// The line of centres separates the polygons.
    Apart,
    /// Neither corner pokes into a face alone (or the triangle is
    /// degenerate): the caller clips.
    Unknown,
}

/// The signed distance of `p` beyond the face line (n, c), with the clip's
/// arithmetic (positive outside).
#[inline(always)]
fn beyond((nrm, c): (DVec2, f64), p: DVec2) -> f64 {
    nrm.dot(p) - c
}

/// Whether the segment from `p_in` (not beyond the line of face `f` of the
/// convex polygon of `lines`; `d_in` its distances beyond the lines f − 1,
/// f, f + 1) to `p_out` leaves the polygon through face `f`: `p_out` is
/// beyond f's line and the crossing is beyond neither neighbouring face's
/// line g (with d the distances beyond the lines, the crossing is beyond g
/// when d_in,f·d_out,g < d_in,g·d_out,f).
#[inline(always)]
fn leaves_through(lines: &[(DVec2, f64)], f: [usize; 3], d_in: [f64; 3], p_out: DVec2) -> bool {
    let out_f = beyond(lines[f[1]], p_out);
    out_f > 0.0
        && d_in[1] * beyond(lines[f[0]], p_out) - d_in[0] * out_f >= 0.0
        && d_in[1] * beyond(lines[f[2]], p_out) - d_in[2] * out_f >= 0.0
}

/// The face of the convex polygon of `lines` into which corner `p` (with
/// its neighbours `prev` and `next` on the other polygon, all in this
/// polygon's frame) pokes alone, so that the overlap is the triangle of `p`
/// and its edges' crossings with that face (see the module doc): `p` is
/// beyond no face line and both edges leave through the face whose line
/// `p` is nearest to. `None` otherwise.
#[inline(always)]
fn corner_face(lines: &[(DVec2, f64)], prev: DVec2, p: DVec2, next: DVec2) -> Option<usize> {
    let n = lines.len();
    let mut d = [0.0; MAX_VERTICES];
    for (x, line) in d.iter_mut().zip(lines) {
        *x = beyond(*line, p);
    }
    let (mut face, mut best) = (0, d[0]);
    for (f, x) in d[..n].iter().enumerate().skip(1) {
        if *x > best {
            (face, best) = (f, *x);
        }
    }
    if !(best <= 0.0) {
        return None;
    }
    let f = [before(face, n), face, after(face, n)];
    let d_in = [d[f[0]], best, d[f[2]]];
    (leaves_through(lines, f, d_in, next) && leaves_through(lines, f, d_in, prev)).then_some(face)
}

/// The index before `j` among `k` (cyclically).
#[inline(always)]
fn before(j: usize, k: usize) -> usize {
    if j == 0 { k - 1 } else { j - 1 }
}

/// The index after `j` among `k` (cyclically).
#[inline(always)]
fn after(j: usize, k: usize) -> usize {
    if j + 1 == k { 0 } else { j + 1 }
}

/// The index of the point of `pts` with the largest projection on `dir`
/// (the first on ties) and that projection.
#[inline(always)]
fn support(pts: &[DVec2], dir: DVec2) -> (usize, f64) {
    let (mut best, mut top) = (0, dir.dot(pts[0]));
    for (i, p) in pts.iter().enumerate().skip(1) {
        let x = dir.dot(*p);
        if x > top {
            (best, top) = (i, x);
        }
    }
    (best, top)
}

/// The Winkler contact of the pair when a corner of b pokes alone into a
/// face of a, or a corner of a into a face of b (the corners deepest
/// towards the other body are tried); [`Corner::Apart`] when those corners
/// show the polygons apart along the line of centres. Both polygons must
/// have at most [`MAX_VERTICES`] vertices.
#[inline(always)]
pub(super) fn winkler_corner(p: &Pair) -> Corner {
    let (n, m) = (p.av.len(), p.wb.len());
    debug_assert!(n <= MAX_VERTICES && m <= MAX_VERTICES);
    let (i, low_b) = support(p.wb, -p.off);
    let (u, high_a) = support(p.av, p.off);
    // b lies beyond off·x = −low_b, a below off·x = high_a.
    if -low_b >= high_a {
        return Corner::Apart;
    }
    let (ib, ia) = (before(i, m), after(i, m));
    // The crossings (b leaving a, b entering a), the corner and whether it
    // is b's.
    let (x1, x2, corner, moving);
    if let Some(f) = corner_face(p.a_lines, p.wb[ib], p.wb[i], p.wb[ia]) {
        // b's corner i in a's face f: b leaves a along its edge i and
        // enters it along its edge i − 1.
        let line = p.a_lines[f];
        (x1, x2) = (
            winkler::crossing_of(p.wb, i, line),
            winkler::crossing_of(p.wb, ib, line),
        );
        (corner, moving) = (p.wb[i], true);
    } else {
        let (ub, ua) = (before(u, n), after(u, n));
        let (prev, at, next) = (p.to_b(p.av[ub]), p.to_b(p.av[u]), p.to_b(p.av[ua]));
        let Some(g) = corner_face(p.b_lines, prev, at, next) else {
            return Corner::Unknown;
        };
        // a's corner u in b's face g: b leaves a on a's face u − 1 and
        // enters it on a's face u, both along its edge g.
        (x1, x2) = (
            winkler::crossing_of(p.wb, g, p.a_lines[ub]),
            winkler::crossing_of(p.wb, g, p.a_lines[u]),
        );
        (corner, moving) = (p.av[u], false);
    }
    let (Some(x1), Some(x2)) = (x1, x2) else {
        return Corner::Unknown;
    };
    match winkler::triangle_potential(&x1, &x2, corner, moving, p.off, p.ell) {
        Some(pt) => Corner::Contact(pt),
        None => Corner::Unknown,
    }
}
