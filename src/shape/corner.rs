//! The Winkler contact of the common shallow overlaps of small polygons,
//! recognised without clipping: a corner poking into a face (a triangle), a
//! face across a face (a quadrilateral with one corner of each body), or a
//! face lying in a face (a trapezoid: two corners of one body), also
//! against a wall segment.
//!
//! The overlap K = X ∩ Y of two convex polygons is convex, and a convex
//! polygon Q ⊆ K whose every edge lies on the boundary of X or of Y is K
//! itself (a point of K outside Q would make a point of Q's boundary
//! interior to K). So:
//! * *Triangle.* If a corner P of Y is inside X and both edges of Y at P
//!   leave X through the same face f (each crosses f's line between the
//!   lines of f's two neighbours, that is within the face), K is the
//!   triangle of P and the two crossings.
//! * *Quadrilateral.* If a corner P of Y is inside X, a corner U of X is
//!   inside Y, and Y's edges at P leave X through the two faces of X at U
//!   (the edge after P through the face before U), K is the quadrilateral
//!   of the two crossings, U and P.
//! * *Trapezoid.* If two adjacent corners P₁, P₂ of Y are inside X and the
//!   edges of Y beyond them both leave X through the same face f, K is the
//!   quadrilateral of the two crossings, P₁ and P₂ ([`b_in_face`],
//!   [`a_in_face`]).
//!
//! The checks use the clip's arithmetic for "inside" (`n·p − c ≤ 0`), so the
//! clip of b by a's faces gives the same region (up to a corner lying on a
//! line to round-off), and [`winkler::triangle_potential`],
//! [`winkler::quad_delta`] and [`winkler::trapezoid_potential`] give
//! the contact [`winkler::potential`] gives for it. [`winkler_corner`]
//! tries the corner of b deepest towards a and the corner of a deepest
//! towards b, then (when one of them is outside) its deeper neighbour.
//! Those corners also give cheap separating axes: the line of centres, and
//! the faces they are farthest beyond when both are outside.
//! [`winkler_wall`] does the same for a polygon against a wall segment.
//!
//! The exit test (an edge leaving through a face, [`leaves_through_of`]),
//! the moves between the frames and the closed forms of the triangle and
//! the quadrilateral ([`b_corner_delta`], [`a_corner_delta`],
//! [`across_delta`]) are written once over [`Real`]: the scalar path runs
//! them on `f64`, `super::noted4` on four contacts at once in vector
//! lanes. The inside test has its generic form [`inside_of`] (the lanes')
//! and, for one value, [`inside`] written out with the same arithmetic:
//! the generic form costs the scalar search ≈ 6 % more instructions.
use glam::DVec2;

use super::num::{Mask, Real, Vector, into_a, into_b};
use super::winkler::{self, Delta, Potential};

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
    /// b's vertices and face lines in b's own frame ([`Pair::wb`] moves a
    /// vertex into a's frame).
    pub bv: &'a [DVec2],
    pub b_lines: &'a [(DVec2, f64)],
    /// b's centroid in a's frame and b's rotation relative to a
    /// (cos, sin): a point x of b's frame is at `off + rel.rotate(x)`.
    pub off: DVec2,
    pub rel: DVec2,
    /// The reference length ℓ of the Winkler overlap.
    pub ell: f64,
}

impl Pair<'_> {
    /// b's vertex `k` in a's frame. Moved one at a time where it is needed:
    /// a noted configuration reads three or four of b's vertices, not all.
    #[inline(always)]
    pub fn wb(&self, k: usize) -> DVec2 {
        into_a::<f64>(self.off, self.rel, self.bv[k])
    }

    /// All of b's vertices in a's frame (the search), in the first
    /// `bv.len()` entries.
    #[inline(always)]
    fn all_wb(&self) -> [DVec2; MAX_VERTICES] {
        let mut wb = [DVec2::ZERO; MAX_VERTICES];
        for (k, w) in wb.iter_mut().enumerate().take(self.bv.len()) {
            *w = self.wb(k);
        }
        wb
    }

    /// A point of a's frame in b's frame.
    #[inline(always)]
    fn to_b(&self, x: DVec2) -> DVec2 {
        into_b::<f64>(self.off, self.rel, x)
    }
}

/// What [`winkler_corner`] found.
pub(super) enum Corner {
    /// A corner in a face or a face across a face: the Winkler potential
    /// of the triangle or quadrilateral (b is the subject, as in the clip
    /// of b by a).
    Contact(Potential),
    /// The line of centres, or a face of a or b, separates the polygons,
    /// by this distance (the gap between the two bodies along that axis).
    Apart(f64),
    /// Neither configuration (or a degenerate region, or a corner
    /// overhanging an end of the chord): the caller clips.
    Unknown,
}

/// The signed distance of `p` beyond the face line (n, c), with the clip's
/// arithmetic (positive outside).
#[inline(always)]
pub(super) fn beyond<T: Real>((nrm, c): (T::V, T), p: T::V) -> T {
    nrm.dot(p) - c
}

/// The distances of `p` beyond the `n` face lines `line(f)` of a convex
/// polygon (in the first `n` entries), whether it is beyond none (inside,
/// as the clip decides), and the face whose line it is nearest to when
/// inside, farthest beyond when not (the first of the largest distances).
#[inline(always)]
pub(super) fn inside_of<T: Real, const K: usize>(
    n: usize,
    line: impl Fn(usize) -> (T::V, T),
    p: T::V,
) -> ([T; K], T::Mask, T::Index) {
    let mut d = [T::splat(0.0); K];
    for (f, x) in d.iter_mut().enumerate().take(n) {
        *x = beyond(line(f), p);
    }
    let (mut face, mut best) = (T::index(0), d[0]);
    for (f, x) in d[..n].iter().enumerate().skip(1) {
        let gt = x.gt(best);
        best = T::select(gt, *x, best);
        face = T::select_index(gt, T::index(f), face);
    }
    (d, best.le(T::splat(0.0)), face)
}

/// The distances of `p` beyond each face line of the convex polygon of
/// `lines` and the face whose line it is nearest to, if it is beyond none
/// (inside, as the clip decides); else `Err` of the face it is farthest
/// beyond.
#[inline(always)]
fn inside(lines: &[(DVec2, f64)], p: DVec2) -> Result<([f64; MAX_VERTICES], usize), usize> {
    // `inside_of`'s arithmetic, written out for one value (the generic
    // form, with its lane selects, costs the search ≈ 6 % instructions);
    // the lane test compares the two.
    let mut d = [0.0; MAX_VERTICES];
    for (x, line) in d.iter_mut().zip(lines) {
        *x = beyond::<f64>(*line, p);
    }
    let (mut face, mut best) = (0, d[0]);
    for (f, x) in d[..lines.len()].iter().enumerate().skip(1) {
        if *x > best {
            (face, best) = (f, *x);
        }
    }
    if best <= 0.0 {
        Ok((d, face))
    } else {
        Err(face)
    }
}

/// How far the nearest point of `pts` is beyond the face line `line` when
/// every point is strictly beyond it (a separating axis, and the gap along
/// it); −∞ otherwise (also for a NaN).
#[inline(always)]
fn least_beyond(line: (DVec2, f64), pts: &[DVec2]) -> f64 {
    pts.iter().fold(f64::INFINITY, |gap, x| {
        let d = beyond::<f64>(line, *x);
        if d > 0.0 {
            gap.min(d)
        } else {
            f64::NEG_INFINITY
        }
    })
}

/// Whether the segment from `p_in` (inside a convex polygon; `d_in(g)` its
/// distance beyond face line `line(g)`) to `p_out` leaves the polygon
/// through face `f`, with `g0`, `g1` the faces before and after f:
/// `p_out` is beyond f's line and the crossing is beyond neither
/// neighbouring face's line g (with d the distances beyond the lines, the
/// crossing is beyond g when d_in,f·d_out,g < d_in,g·d_out,f). `G` names a
/// face (one index, or one per lane). `None` when it does not (for one
/// value; for lanes, the lanes where it does not are cleared in `held`).
#[inline(always)]
pub(super) fn leaves_through_of<T: Real, G: Copy>(
    line: impl Fn(G) -> (T::V, T),
    d_in: impl Fn(G) -> T,
    [f, g0, g1]: [G; 3],
    p_out: T::V,
    held: &mut T::Mask,
) -> Option<()> {
    let zero = T::splat(0.0);
    let out_f = beyond(line(f), p_out);
    out_f.gt(zero).require(held)?;
    (d_in(f) * beyond(line(g0), p_out) - d_in(g0) * out_f)
        .ge(zero)
        .require(held)?;
    (d_in(f) * beyond(line(g1), p_out) - d_in(g1) * out_f)
        .ge(zero)
        .require(held)
}

/// [`leaves_through_of`] of the convex polygon of `lines`, `d_in` the
/// inside point's distances beyond them.
#[inline(always)]
fn leaves_through(
    lines: &[(DVec2, f64)],
    f: usize,
    d_in: &[f64; MAX_VERTICES],
    p_out: DVec2,
) -> bool {
    let n = lines.len();
    leaves_through_of(
        |g| lines[g],
        |g| d_in[g],
        [f, before(f, n), after(f, n)],
        p_out,
        &mut true,
    )
    .is_some()
}

/// The index before `j` among `k` (cyclically).
#[inline(always)]
pub(super) fn before(j: usize, k: usize) -> usize {
    if j == 0 { k - 1 } else { j - 1 }
}

/// The index after `j` among `k` (cyclically).
#[inline(always)]
pub(super) fn after(j: usize, k: usize) -> usize {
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

/// A configuration [`winkler_corner`] found, kept by the contact for the
/// next step ([`crate::model::ContactPair::hint`]): 0 none; `B | i` b's
/// corner i (alone, or with a neighbour: a face of b) in a face of a;
/// `A | u` a's corner u in a face of b; `Q | u << 3 | i` b's corner i and
/// a's corner u inside each other (a face across a face). Corner indices
/// are below [`MAX_VERTICES`] = 8, so they fit three bits.
pub(super) mod hint {
    pub const KIND: u8 = 0b1100_0000;
    pub const B: u8 = 0b0100_0000;
    pub const A: u8 = 0b1000_0000;
    pub const Q: u8 = 0b1100_0000;
    /// The corner index in the low bits (b's for `B` and `Q`, a's for `A`).
    #[inline(always)]
    pub fn low(h: u8) -> usize {
        (h & 7) as usize
    }
    /// a's corner of a `Q` hint.
    #[inline(always)]
    pub fn mid(h: u8) -> usize {
        ((h >> 3) & 7) as usize
    }
}

/// The Winkler contact of the pair when a corner of b pokes alone into a
/// face of a, or a corner of a into a face of b, or both corners poke
/// through the faces next to the other (a face across a face); the corners
/// deepest towards the other body are tried, b's first. [`Corner::Apart`]
/// when those corners show the polygons apart along the line of centres
/// or along a face of either. Both
/// polygons must have at most [`MAX_VERTICES`] vertices.
///
/// `note` ([`hint`]): the configuration that decided the contact last step,
/// tried first; on return, the one that decided it now (0 for none). A
/// configuration is the overlap itself (K is a triangle at one corner, a
/// quadrilateral of two corners, or a trapezoid of a face), so trying the
/// noted one first gives what the search would give, except where the
/// search would miss it and clip (the same contact to round-off).
#[inline(always)]
pub(super) fn winkler_corner(p: &Pair, note: &mut u8) -> Corner {
    let h = std::mem::take(note);
    if h != 0
        && let Some(pt) = noted(p, h)
    {
        *note = h;
        return Corner::Contact(pt);
    }
    let (n, m) = (p.av.len(), p.bv.len());
    debug_assert!(n <= MAX_VERTICES && m <= MAX_VERTICES);
    let wb = p.all_wb();
    let wb = &wb[..m];
    let (i, low_b) = support(wb, -p.off);
    let in_a = inside(p.a_lines, wb[i]);
    if let Ok((d, f)) = &in_a
        && let Some(found) = b_in_face(p, i, d, *f)
    {
        return noting(found, note, hint::B | i as u8);
    }
    // b's corner alone does not decide (a's corner and b's face lines are
    // read only from here on).
    let (u, high_a) = support(p.av, p.off);
    // b lies beyond off·x = −low_b, a below off·x = high_a.
    if -low_b >= high_a && p.off != DVec2::ZERO {
        // Gap along the unit line of centres.
        return Corner::Apart((-low_b - high_a) / p.off.length());
    }
    let in_b = inside(p.b_lines, p.to_b(p.av[u]));
    if let Ok((d, g)) = &in_b
        && let Some(found) = a_in_face(p, u, d, *g)
    {
        return noting(found, note, hint::A | u as u8);
    }
    if let (Ok((d, _)), Ok(_)) = (&in_a, &in_b)
        && let Some(found) = across(p, i, u, d)
    {
        return noting(found, note, hint::Q | (u as u8) << 3 | i as u8);
    }
    if let (Err(fa), Err(fb)) = (&in_a, &in_b) {
        // Both corners outside: the faces they are farthest beyond are
        // the likely separating axes (b's face moved into a's frame).
        let (nb, cb) = p.b_lines[*fb];
        let nrm = p.rel.rotate(nb);
        let gap = least_beyond(p.a_lines[*fa], wb);
        if gap > 0.0 {
            return Corner::Apart(gap);
        }
        let gap = least_beyond((nrm, cb + nrm.dot(p.off)), p.av);
        if gap > 0.0 {
            return Corner::Apart(gap);
        }
    }
    // The deepest corners were outside (or decided nothing): a face
    // meeting a face nearly parallel often has the other corner of the
    // face inside instead, so try the next deepest corner of each body.
    if in_a.is_err() {
        let j = deeper_neighbour(wb, i, -p.off);
        if let Ok((d, f)) = inside(p.a_lines, wb[j])
            && let Some(found) = b_in_face(p, j, &d, f)
        {
            #[cfg(test)]
            counts::add(2);
            return noting(found, note, hint::B | j as u8);
        }
    }
    if in_b.is_err() {
        let v = deeper_neighbour(p.av, u, p.off);
        if let Ok((d, g)) = inside(p.b_lines, p.to_b(p.av[v]))
            && let Some(found) = a_in_face(p, v, &d, g)
        {
            #[cfg(test)]
            counts::add(3);
            return noting(found, note, hint::A | v as u8);
        }
    }
    Corner::Unknown
}

/// The contact by the configuration `h` ([`hint`]) alone, if it still
/// holds: the same tests and closed forms as [`winkler_corner`]'s search.
/// `super::noted4` runs the triangle and quadrilateral cases on four
/// contacts at once, through the same exit test ([`leaves_through_of`]),
/// the inside test's generic form ([`inside_of`], the arithmetic
/// [`inside`] writes out) and the same closed forms ([`b_corner_delta`],
/// [`a_corner_delta`], [`across_delta`]).
#[inline(always)]
fn noted(p: &Pair, h: u8) -> Option<Potential> {
    let (n, m) = (p.av.len(), p.bv.len());
    let low = hint::low(h);
    // Conditional branches, not a jump table: the kind changes from row to
    // row, and an indirect jump mispredicts at least as often.
    let kind = h & hint::KIND;
    let found = if kind == hint::B {
        if low >= m {
            return None;
        }
        match inside(p.a_lines, p.wb(low)) {
            Ok((d, f)) => b_in_face(p, low, &d, f),
            Err(_) => None,
        }
    } else if kind == hint::A {
        if low >= n {
            return None;
        }
        match inside(p.b_lines, p.to_b(p.av[low])) {
            Ok((d, g)) => a_in_face(p, low, &d, g),
            Err(_) => None,
        }
    } else {
        let u = hint::mid(h);
        if low >= m || u >= n {
            return None;
        }
        match inside(p.a_lines, p.wb(low)) {
            Ok((d, _)) if inside(p.b_lines, p.to_b(p.av[u])).is_ok() => across(p, low, u, &d),
            _ => None,
        }
    };
    match found {
        Some(Corner::Contact(pt)) => Some(pt),
        _ => None,
    }
}

/// `found`, noting `h` when it is a contact.
#[inline(always)]
fn noting(found: Corner, note: &mut u8, h: u8) -> Corner {
    if matches!(found, Corner::Contact(_)) {
        *note = h;
    }
    found
}

/// The contact of a face across a face: b's corner `i` inside a (`d` its
/// distances beyond a's face lines) and a's corner `u` inside b, b's edges
/// at i leaving a through the faces at u: the quadrilateral q1 (b's edge i
/// on a's face u − 1), a's corner u, q2 (b's edge i − 1 on a's face u),
/// b's corner i. Its edges all lie on the boundaries, so it is the whole
/// overlap. `None` for any other configuration.
#[inline(always)]
fn across(p: &Pair, i: usize, u: usize, d: &[f64; MAX_VERTICES]) -> Option<Corner> {
    let (n, m) = (p.av.len(), p.bv.len());
    let (ib, ub) = (before(i, m), before(u, n));
    let (prev_b, here, next_b) = (p.wb(ib), p.wb(i), p.wb(after(i, m)));
    if !(leaves_through(p.a_lines, ub, d, next_b) && leaves_through(p.a_lines, u, d, prev_b)) {
        return None;
    }
    let lines = (p.a_lines[ub], p.a_lines[u]);
    let a_u = p.av[u];
    Some(scalar(across_delta(
        here,
        next_b,
        prev_b,
        lines,
        a_u,
        (p.off, p.ell),
        &mut true,
    )))
}

/// The quadrilateral of a face across a face ([`across`]): b's corner
/// `here` (its neighbours `next_b`, `prev_b`) and a's corner `a_u`, b's
/// edges at `here` leaving a through a's faces `lines` = (u − 1, u); the
/// subject b's centroid and ℓ in `(off, ell)`. `None` (or the lanes
/// cleared in `held`) when the closed form does not hold.
#[inline(always)]
pub(super) fn across_delta<T: Real>(
    here: T::V,
    next_b: T::V,
    prev_b: T::V,
    (line_ub, line_u): ((T::V, T), (T::V, T)),
    a_u: T::V,
    (off, ell): (T::V, T),
    held: &mut T::Mask,
) -> Option<Delta<T>> {
    // Both crossings before either is tested (side by side).
    let x1 = winkler::crossing(here, next_b, line_ub, held);
    let x2 = winkler::crossing(prev_b, here, line_u, held);
    let (x1, x2) = (x1?, x2?);
    winkler::quad_delta(&x1, &x2, a_u, here, off, ell, held)
}

/// b's corner `w_i` (its neighbours `w_ia` after, `w_ib` before) in a's
/// face `line`: b leaves a along its edge i and enters it along its edge
/// i − 1 (the triangle of [`b_in_face`]). `None` (or the lanes cleared in
/// `held`) when the closed form does not hold.
#[inline(always)]
pub(super) fn b_corner_delta<T: Real>(
    [w_ib, w_i, w_ia]: [T::V; 3],
    line: (T::V, T),
    (off, ell): (T::V, T),
    held: &mut T::Mask,
) -> Option<Delta<T>> {
    let x1 = winkler::crossing(w_i, w_ia, line, held);
    let x2 = winkler::crossing(w_ib, w_i, line, held);
    let (x1, x2) = (x1?, x2?);
    winkler::triangle_delta(&x1, &x2, w_i, true, off, ell, held)
}

/// a's corner `a_u` in b's face from `g0` to `g1` (a's frame): b leaves a
/// on a's face u − 1 and enters it on a's face u, `lines` = (u − 1, u),
/// both along its edge g (the triangle of [`a_in_face`]). `None` (or the
/// lanes cleared in `held`) when the closed form does not hold.
#[inline(always)]
pub(super) fn a_corner_delta<T: Real>(
    (g0, g1): (T::V, T::V),
    (line_ub, line_u): ((T::V, T), (T::V, T)),
    a_u: T::V,
    (off, ell): (T::V, T),
    held: &mut T::Mask,
) -> Option<Delta<T>> {
    let x1 = winkler::crossing(g0, g1, line_ub, held);
    let x2 = winkler::crossing(g0, g1, line_u, held);
    let (x1, x2) = (x1?, x2?);
    winkler::triangle_delta(&x1, &x2, a_u, false, off, ell, held)
}

/// Of the two neighbours of corner `i` of `pts`, the one with the larger
/// projection on `dir` (the first on ties).
#[inline(always)]
fn deeper_neighbour(pts: &[DVec2], i: usize, dir: DVec2) -> usize {
    let k = pts.len();
    let (ib, ia) = (before(i, k), after(i, k));
    if dir.dot(pts[ia]) > dir.dot(pts[ib]) {
        ia
    } else {
        ib
    }
}

/// The contact when b's corner `i`, inside a (`d` its distances beyond
/// a's face lines, `f` the nearest face), pokes alone into a's face f (a
/// triangle), or with a neighbouring corner that is inside a too (a's face
/// f holds b's face: a trapezoid); `None` for any other configuration.
#[inline(always)]
fn b_in_face(p: &Pair, i: usize, d: &[f64; MAX_VERTICES], f: usize) -> Option<Corner> {
    let m = p.bv.len();
    let (ib, ia) = (before(i, m), after(i, m));
    let (w_ib, w_i, w_ia) = (p.wb(ib), p.wb(i), p.wb(ia));
    let line = p.a_lines[f];
    let leaves_next = leaves_through(p.a_lines, f, d, w_ia);
    if leaves_next && leaves_through(p.a_lines, f, d, w_ib) {
        // b's corner i in a's face f.
        let corners = [w_ib, w_i, w_ia];
        let frame = (p.off, p.ell);
        return Some(scalar(b_corner_delta(corners, line, frame, &mut true)));
    }
    // b's face (lo, lo + 1) in a's face f: the neighbour on the side b
    // does not leave through f is inside a too, and the edges beyond the
    // two corners leave through f. b leaves a along its edge lo + 1 and
    // enters it along its edge lo − 1.
    // (lo, hi): b's face; `other` the corner beside i, `far` the corner
    // beyond it; the crossings are on b's edges hi (hi → after hi) and
    // before lo (before lo → lo).
    let (w_lo, w_hi, other, far, w_after_hi, w_before_lo) = if leaves_next {
        let far = p.wb(before(ib, m));
        (w_ib, w_i, w_ib, far, w_ia, far)
    } else {
        let far = p.wb(after(ia, m));
        (w_i, w_ia, w_ia, far, far, w_ib)
    };
    let Ok((d2, _)) = inside(p.a_lines, other) else {
        return None;
    };
    if !(leaves_through(p.a_lines, f, &d2, far)
        && (leaves_next || leaves_through(p.a_lines, f, d, w_ib)))
    {
        return None;
    }
    #[cfg(test)]
    counts::add(0);
    let (x1, x2) = (
        winkler::edge_crossing(w_hi, w_after_hi, line),
        winkler::edge_crossing(w_before_lo, w_lo, line),
    );
    Some(contact(x1.zip(x2).and_then(|(x1, x2)| {
        winkler::trapezoid_potential(&x1, &x2, w_lo, w_hi, true, p.off, p.ell)
    })))
}

/// The contact when a's corner `u`, inside b (`d` its distances beyond
/// b's face lines in b's frame, `g` the nearest face), pokes alone into
/// b's face g (a triangle), or with a neighbouring corner that is inside b
/// too (a trapezoid); `None` for any other configuration.
#[inline(always)]
fn a_in_face(p: &Pair, u: usize, d: &[f64; MAX_VERTICES], g: usize) -> Option<Corner> {
    let n = p.av.len();
    let (ub, ua) = (before(u, n), after(u, n));
    let (prev_a, next_a) = (p.to_b(p.av[ub]), p.to_b(p.av[ua]));
    let leaves_next = leaves_through(p.b_lines, g, d, next_a);
    // b's edge g in a's frame.
    let edge = || (p.wb(g), p.wb(after(g, p.bv.len())));
    if leaves_next && leaves_through(p.b_lines, g, d, prev_a) {
        // a's corner u in b's face g.
        let (g0, g1) = edge();
        let lines = (p.a_lines[ub], p.a_lines[u]);
        let frame = (p.off, p.ell);
        let found = a_corner_delta((g0, g1), lines, p.av[u], frame, &mut true);
        return Some(scalar(found));
    }
    // a's face (lo, lo + 1) in b's face g (as in `b_in_face`): b leaves a
    // on a's face lo − 1 and enters it on a's face lo + 1, both along its
    // edge g.
    let (lo, hi, other, far) = if leaves_next {
        (ub, u, prev_a, p.to_b(p.av[before(ub, n)]))
    } else {
        (u, ua, next_a, p.to_b(p.av[after(ua, n)]))
    };
    let Ok((d2, _)) = inside(p.b_lines, other) else {
        return None;
    };
    if !(leaves_through(p.b_lines, g, &d2, far)
        && (leaves_next || leaves_through(p.b_lines, g, d, prev_a)))
    {
        return None;
    }
    #[cfg(test)]
    counts::add(1);
    let (g0, g1) = edge();
    let (x1, x2) = (
        winkler::edge_crossing(g0, g1, p.a_lines[before(lo, n)]),
        winkler::edge_crossing(g0, g1, p.a_lines[hi]),
    );
    Some(contact(x1.zip(x2).and_then(|(x1, x2)| {
        winkler::trapezoid_potential(&x1, &x2, p.av[lo], p.av[hi], false, p.off, p.ell)
    })))
}

/// The Winkler contact of a polygon (the subject, vertices `subject` in
/// the world frame, centroid `centre`) with a wall segment (the clipper:
/// the face line `line` = (n, c), n·x ≤ c inside the wall's half-plane;
/// tangent `tangent`, the segment |tangent·x − mid| < `half`) when one
/// corner or one face (two adjacent corners) is beyond the wall line and
/// the region (the corners and the two crossings) lies strictly within the
/// segment, so that the end caps clip nothing: the triangle or trapezoid
/// of [`winkler::potential`]. `None` for any other configuration (the
/// caller clips).
#[inline(always)]
pub(super) fn winkler_wall(
    subject: &[DVec2],
    line: (DVec2, f64),
    tangent: DVec2,
    mid: f64,
    half: f64,
    centre: DVec2,
    ell: f64,
) -> Option<Potential> {
    let n = subject.len();
    debug_assert!(n <= MAX_VERTICES);
    let mut d = [0.0; MAX_VERTICES];
    for (x, v) in d.iter_mut().zip(subject) {
        *x = beyond::<f64>(line, *v);
    }
    // The deepest corner: the least distance beyond the line (the first on
    // ties).
    let mut i = 0;
    for (j, x) in d[..n].iter().enumerate().skip(1) {
        if *x < d[i] {
            i = j;
        }
    }
    if !(d[i] <= 0.0) {
        return None;
    }
    let (ib, ia) = (before(i, n), after(i, n));
    let within = |x: DVec2| (tangent.dot(x) - mid).abs() < half;
    let inside_count = d[..n].iter().filter(|x| **x <= 0.0).count();
    if inside_count == 1 {
        // The corner i in the wall: the subject leaves the wall along its
        // edge i and enters it along its edge i − 1.
        let x1 = winkler::crossing_of(subject, i, line)?;
        let x2 = winkler::crossing_of(subject, ib, line)?;
        if !(within(subject[i]) && within(x1.point()) && within(x2.point())) {
            return None;
        }
        return winkler::triangle_potential(&x1, &x2, subject[i], true, centre, ell);
    }
    if inside_count != 2 {
        return None;
    }
    // The face (lo, lo + 1) in the wall: the other corner inside is a
    // neighbour of the deepest one.
    let (lo, hi) = if d[ia] <= 0.0 {
        (i, ia)
    } else if d[ib] <= 0.0 {
        (ib, i)
    } else {
        return None;
    };
    let x1 = winkler::crossing_of(subject, hi, line)?;
    let x2 = winkler::crossing_of(subject, before(lo, n), line)?;
    if !(within(subject[lo]) && within(subject[hi]) && within(x1.point()) && within(x2.point())) {
        return None;
    }
    winkler::trapezoid_potential(&x1, &x2, subject[lo], subject[hi], true, centre, ell)
}

/// [`contact`] of a closed form over `f64`.
#[inline(always)]
fn scalar(d: Option<Delta<f64>>) -> Corner {
    contact(d.map(Potential::from))
}

/// [`Corner::Contact`] of a potential, [`Corner::Unknown`] without one
/// (the caller clips and decides).
#[inline(always)]
fn contact(pt: Option<Potential>) -> Corner {
    match pt {
        Some(pt) => Corner::Contact(pt),
        None => Corner::Unknown,
    }
}

/// Test builds: how often each of the later-added configurations was
/// recognised on this thread (a face of b and of a in a face) or decided a
/// contact (the deeper neighbour of b's and of a's deepest corner), so that
/// the tests can tell that they ran.
#[cfg(test)]
pub(super) mod counts {
    use std::cell::Cell;
    thread_local! {
        pub static TAKEN: Cell<[usize; 4]> = const { Cell::new([0; 4]) };
    }
    pub fn add(k: usize) {
        TAKEN.with(|t| {
            let mut v = t.get();
            v[k] += 1;
            t.set(v);
        });
    }
    pub fn get() -> [usize; 4] {
        TAKEN.with(Cell::get)
    }
}
