//! Four polygon contacts' noted corner-in-face configurations at once, in
//! vector lanes ([`F4`]): [`super::corner`]'s `noted` for a `B` note (b's
//! corner in a face of a) or an `A` note (a's corner in a face of b) whose
//! overlap is still that triangle, or a `Q` note (a face across a face)
//! whose overlap is still that quadrilateral: 95 % of the contacts of the
//! full hexagon sample (systems_docs/shapes.md).
//!
//! The lanes run the scalar path's own code: the tests of `super::corner`
//! (`inside_of`, `leaves_through_of`), the moves between the frames
//! (`num::into_a`, `into_b`) and the closed forms (`corner::b_corner_delta`,
//! `a_corner_delta`, `across_delta`, and through them the crossings, the
//! chord frame, the triangle, the quadrilateral and `finish` of
//! `super::winkler`) are written once over [`super::num::Real`] and run
//! here on [`F4`], so a lane gives the scalar path's bits; four pairs'
//! chains of roots and divisions share each instruction. What is this
//! module's own is the gathering of the four rows' vertices and face lines
//! by their per-lane indices, and the polygon path's frame (the bounding
//! circles, b in a's frame) and world-frame contact. The scalar path's
//! branches are lane conditions here: a lane whose configuration no longer
//! holds (or that would take any other branch) is reported, and the caller
//! runs the scalar narrow phase for it. The test
//! `lanes_give_the_scalar_bits_of_noted_configurations` (polygon.rs)
//! compares the bits.
use glam::DVec2;

use super::corner::{self, after, before};
use super::lanes::{F4, M4, V4};
use super::num::{Vector, into_a, into_b};
use super::polygon::{ConvexPolygon, INLINE_VERTICES};
use super::winkler::Delta;
use super::{ContactPoint, OverlapMeasure, Shape};

/// The vertex count of the lane path: hexagons.
pub const LANE_VERTICES: usize = 6;

/// Which body's corner a lane row's note names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// b's corner in a face of a.
    B,
    /// a's corner in a face of b.
    A,
    /// b's corner and a's corner inside each other (a face across a face).
    Q,
}

impl Kind {
    /// The kinds by their index (`kind as usize`).
    pub const ALL: [Kind; 3] = [Kind::B, Kind::A, Kind::Q];
}

/// One row of a batch: the polygons, the bodies' positions and rotations
/// ((cos, sin)) and the noted corner.
#[derive(Clone, Copy)]
pub struct Lane<'a> {
    pub a: &'a ConvexPolygon,
    pub b: &'a ConvexPolygon,
    pub pa: DVec2,
    pub rot_a: DVec2,
    pub pb: DVec2,
    pub rot_b: DVec2,
    /// The noted corner (b's for `B` and `Q`, a's for `A`).
    pub corner: usize,
    /// a's corner of a `Q` note (not read otherwise).
    pub a_corner: usize,
}

/// What the lanes need of a pair of shapes `a`, `b` with narrow-phase note
/// `note` when it can go to them: the kind, the polygons and the noted
/// corners (as [`Lane::corner`], [`Lane::a_corner`]). Two polygons of
/// [`LANE_VERTICES`] vertices, the Winkler measure, and a note.
pub type LaneShapes<'a> = (Kind, &'a ConvexPolygon, &'a ConvexPolygon, usize, usize);

/// [`LaneShapes`] of a pair, if it can go to the lanes.
#[inline(always)]
pub fn lane_kind<'a>(a: &'a Shape, b: &'a Shape, note: u8) -> Option<LaneShapes<'a>> {
    use super::corner::hint;
    // The kind from the note's two high bits without a branch on it (it
    // changes from row to row): B, A, Q are 1, 2, 3.
    const _: () = assert!(hint::B >> 6 == 1 && hint::A >> 6 == 2 && hint::Q >> 6 == 3);
    let kind = match (note >> 6).checked_sub(1) {
        Some(k) => Kind::ALL[k as usize],
        None => return None,
    };
    let (Shape::Polygon(a), Shape::Polygon(b)) = (a, b) else {
        return None;
    };
    let (i, u) = (hint::low(note), hint::mid(note));
    (a.vertices.len() == LANE_VERTICES
        && b.vertices.len() == LANE_VERTICES
        && a.overlap.max(b.overlap) == OverlapMeasure::Winkler
        && i < LANE_VERTICES
        && u < LANE_VERTICES)
        .then_some((kind, &**a, &**b, i, u))
}

/// `f` of each row (by reference: `[T; 4]::map` would copy the rows).
#[inline(always)]
fn each<'a, T>(rows: &[Lane<'a>; 4], f: impl Fn(&Lane<'a>) -> T) -> [T; 4] {
    std::array::from_fn(|l| f(&rows[l]))
}

/// The four vertices `idx[l]` of lane l's polygon (its own frame).
#[inline(always)]
fn vertex_at(v: &[&[DVec2; INLINE_VERTICES]; 4], idx: [usize; 4]) -> V4 {
    V4::from_array(std::array::from_fn(|l| v[l][idx[l] % INLINE_VERTICES]))
}

/// Line `idx[l]` (outward normal, offset) of lane l's polygon.
#[inline(always)]
fn line_at(lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4], idx: [usize; 4]) -> (V4, F4) {
    let at: [(DVec2, f64); 4] = std::array::from_fn(|l| lines[l][idx[l] % INLINE_VERTICES]);
    (V4::from_array(at.map(|x| x.0)), F4::new(at.map(|x| x.1)))
}

/// Lane l of `v[idx[l]]`.
#[inline(always)]
fn pick<const K: usize>(v: &[[f64; 4]; K], idx: [usize; 4]) -> F4 {
    F4::new(std::array::from_fn(|l| v[idx[l] % K][l]))
}

/// `corner::inside_of` of the K face `lines`: the distances of `p` beyond
/// them (by face), whether it is inside (beyond none), and the face it is
/// nearest to (the first of the largest distances).
#[inline(always)]
fn inside<const K: usize>(
    lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4],
    p: V4,
) -> ([[f64; 4]; K], M4, [usize; 4]) {
    let (dist, inside, face) = corner::inside_of::<F4, K>(K, |k| line_at(lines, [k; 4]), p);
    (
        dist.map(F4::to_array),
        inside,
        face.to_array().map(|f| f as usize),
    )
}

/// `corner::leaves_through_of`: the lanes where the segment from the
/// inside point (`dist` its distances beyond the K face `lines`) to
/// `p_out` does not leave through face `f` are cleared in `held`.
#[inline(always)]
fn leaves_through<const K: usize>(
    lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4],
    f: [usize; 4],
    dist: &[[f64; 4]; K],
    p_out: V4,
    held: &mut M4,
) {
    let (g0, g1) = (f.map(|f| before(f, K)), f.map(|f| after(f, K)));
    let line = |g| line_at(lines, g);
    corner::leaves_through_of(line, |g| pick(dist, g), [f, g0, g1], p_out, held);
}

/// The inside test and both exits of the corner-in-face triangle: `p`
/// inside the polygon of `lines` (K faces), and the segments from it to
/// `p_next` and to `p_prev` leave through its nearest face f (returned per
/// lane).
#[inline(always)]
fn corner_in_face<const K: usize>(
    lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4],
    p: V4,
    p_next: V4,
    p_prev: V4,
) -> (M4, [usize; 4]) {
    let (dist, mut held, f) = inside::<K>(lines, p);
    leaves_through::<K>(lines, f, &dist, p_next, &mut held);
    leaves_through::<K>(lines, f, &dist, p_prev, &mut held);
    (held, f)
}

/// The polygon path's frame of four pairs: a's pose, b's centroid and
/// rotation in a's frame, ℓ, the bounding radii, and whether the bounding
/// circles overlap.
struct Frame4 {
    pa: V4,
    rot_a: V4,
    off: V4,
    rel: V4,
    ell: F4,
    ra: F4,
    rb: F4,
    near: M4,
}

#[inline(always)]
fn frame(rows: &[Lane; 4]) -> Frame4 {
    let ra = F4::new(each(rows, |r| r.a.bounding_radius()));
    let rb = F4::new(each(rows, |r| r.b.bounding_radius()));
    let pa = V4::from_array(each(rows, |r| r.pa));
    let d = V4::from_array(each(rows, |r| r.pb)) - pa;
    let rr = ra + rb;
    let rot_a = V4::from_array(each(rows, |r| r.rot_a));
    let inv_a = rot_a.conj();
    Frame4 {
        pa,
        rot_a,
        off: inv_a.rotate(d),
        rel: inv_a.rotate(V4::from_array(each(rows, |r| r.rot_b))),
        ell: F4::new(each(rows, |r| r.a.mean_side().min(r.b.mean_side()))),
        ra,
        rb,
        near: !d.dot(d).ge(rr * rr),
    }
}

/// The polygon path's world-frame contact of b's δ `d`, in `out`.
#[inline(always)]
fn world_contact(fr: &Frame4, d: &Delta<F4>, out: &mut [ContactPoint; 4]) {
    let normal = fr.rot_a.rotate(d.grad.scale(-d.inv_grad_len)).to_array();
    let at = (fr.pa + fr.rot_a.rotate(d.point)).to_array();
    let (overlap, ra, rb, gl) = (
        d.overlap.to_array(),
        fr.ra.to_array(),
        fr.rb.to_array(),
        d.grad_len.to_array(),
    );
    for (l, o) in out.iter_mut().enumerate() {
        *o = ContactPoint {
            normal: normal[l],
            overlap: overlap[l],
            point: at[l],
            curvature_a: ra[l],
            curvature_b: rb[l],
            force_scale: gl[l],
        };
    }
}

/// The contact of each row (all with `K` ≤ [`INLINE_VERTICES`] vertices and
/// the Winkler measure, notes of `kind`) whose note still decides it by
/// the triangle (`B`, `A`) or the quadrilateral (`Q`),
/// written into `out`; bit l of the result is set when lane l's does (the
/// others' `out` is not meaningful).
#[inline(always)]
pub fn noted_contacts<const K: usize>(
    kind: Kind,
    rows: &[Lane; 4],
    out: &mut [ContactPoint; 4],
) -> u32 {
    const { assert!(K <= INLINE_VERTICES) };
    let fr = frame(rows);
    let (av, al) = (
        each(rows, |r| r.a.inline_parts().0),
        each(rows, |r| r.a.inline_parts().1),
    );
    let (bv, bl) = (
        each(rows, |r| r.b.inline_parts().0),
        each(rows, |r| r.b.inline_parts().1),
    );
    // b's vertices into a's frame, a's points into b's.
    let moved = |idx: [usize; 4]| into_a::<F4>(fr.off, fr.rel, vertex_at(&bv, idx));
    let to_b = |x: V4| into_b::<F4>(fr.off, fr.rel, x);
    let c = each(rows, |r| r.corner);
    let (cb, ca) = (c.map(|i| before(i, K)), c.map(|i| after(i, K)));
    // The subject b's centroid and ℓ.
    let subject = (fr.off, fr.ell);
    let mut held = fr.near;
    let found = match kind {
        Kind::B => {
            // `corner::b_in_face`: b's corner i in a's face f.
            let (w_i, w_ib, w_ia) = (moved(c), moved(cb), moved(ca));
            let (in_face, f) = corner_in_face::<K>(&al, w_i, w_ia, w_ib);
            held = held & in_face;
            let line = line_at(&al, f);
            corner::b_corner_delta([w_ib, w_i, w_ia], line, subject, &mut held)
        }
        Kind::A => {
            // `corner::a_in_face`: a's corner u in b's face g (tested in
            // b's frame).
            let a_u = vertex_at(&av, c);
            let (in_face, g) = corner_in_face::<K>(
                &bl,
                to_b(a_u),
                to_b(vertex_at(&av, ca)),
                to_b(vertex_at(&av, cb)),
            );
            held = held & in_face;
            let edge = (moved(g), moved(g.map(|g| after(g, K))));
            let lines = (line_at(&al, cb), line_at(&al, c));
            corner::a_corner_delta(edge, lines, a_u, subject, &mut held)
        }
        Kind::Q => {
            // `corner::across`: b's corner i inside a, a's corner u inside
            // b, b's edges at i leaving a through a's faces at u.
            let u = each(rows, |r| r.a_corner);
            let ub = u.map(|u| before(u, K));
            let (here, prev_b, next_b) = (moved(c), moved(cb), moved(ca));
            let (dist, in_a, _) = inside::<K>(&al, here);
            let a_u = vertex_at(&av, u);
            let (_, in_b, _) = inside::<K>(&bl, to_b(a_u));
            held = held & in_a & in_b;
            leaves_through::<K>(&al, ub, &dist, next_b, &mut held);
            leaves_through::<K>(&al, u, &dist, prev_b, &mut held);
            let lines = (line_at(&al, ub), line_at(&al, u));
            corner::across_delta(here, next_b, prev_b, lines, a_u, subject, &mut held)
        }
    };
    // (Always found: the lanes only clear `held`.)
    let Some(d) = found else { return 0 };
    world_contact(&fr, &d, out);
    held.bits()
}
