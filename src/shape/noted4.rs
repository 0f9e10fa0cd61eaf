//! Four polygon contacts' noted corner-in-face configurations at once, in
//! vector lanes ([`F4`]): [`super::corner`]'s `noted` for a `B` note (b's
//! corner in a face of a) or an `A` note (a's corner in a face of b) whose
//! overlap is still that triangle, or a `Q` note (a face across a face)
//! whose overlap is still that quadrilateral: 95 % of the contacts of the
//! full hexagon sample (systems_docs/shapes.md).
//!
//! Every lane repeats the scalar path's arithmetic operation for operation
//! (the bounding circles, the moves between the frames, the inside test,
//! the two exits through the face, the two crossings, the chord frame, the
//! triangle's closed form, `winkler::finish` and the world-frame contact),
//! so a lane gives the scalar path's bits; four pairs' chains of roots and
//! divisions share each instruction. The scalar path's branches are lane
//! conditions here: a lane whose configuration no longer holds (or that
//! would take any other branch) is reported, and the caller runs the
//! scalar narrow phase for it.
//!
//! This is a second copy of the arithmetic of `corner::noted`,
//! `winkler::edge_crossing`, `ChordFrame::new`, `triangle`, `quad`,
//! `pose_gradient` and `finish`: a change there must be made here too, and
//! the test `lanes_give_the_scalar_bits_of_noted_configurations`
//! (polygon.rs) fails until it is.
use glam::DVec2;

use super::corner::{after, before};
use super::lanes::{F4, M4, V4};
use super::polygon::{ConvexPolygon, INLINE_VERTICES};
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
    V4::new(std::array::from_fn(|l| v[l][idx[l] % INLINE_VERTICES]))
}

/// Line `idx[l]` (outward normal, offset) of lane l's polygon.
#[inline(always)]
fn line_at(lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4], idx: [usize; 4]) -> (V4, F4) {
    let at: [(DVec2, f64); 4] = std::array::from_fn(|l| lines[l][idx[l] % INLINE_VERTICES]);
    (V4::new(at.map(|x| x.0)), F4::new(at.map(|x| x.1)))
}

/// Lane l of `v[idx[l]]`.
#[inline(always)]
fn pick<const K: usize>(v: &[[f64; 4]; K], idx: [usize; 4]) -> F4 {
    F4::new(std::array::from_fn(|l| v[idx[l] % K][l]))
}

/// `corner::beyond`.
#[inline(always)]
fn beyond((n, c): (V4, F4), p: V4) -> F4 {
    n.dot(p) - c
}

/// `corner::inside`: the distances of `p` beyond the K face `lines` (by
/// face), whether it is inside (beyond none), and the face it is nearest
/// to (the first of the largest distances).
#[inline(always)]
fn inside<const K: usize>(
    lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4],
    p: V4,
) -> ([[f64; 4]; K], M4, [usize; 4]) {
    let mut dist = [[0.0; 4]; K];
    let first = beyond(line_at(lines, [0; 4]), p);
    dist[0] = first.to_array();
    let (mut face, mut best) = (F4::splat(0.0), first);
    for (k, d) in dist.iter_mut().enumerate().skip(1) {
        let x = beyond(line_at(lines, [k; 4]), p);
        *d = x.to_array();
        let gt = x.gt(best);
        best = gt.select(x, best);
        face = gt.select(F4::splat(k as f64), face);
    }
    (
        dist,
        best.le(F4::splat(0.0)),
        face.to_array().map(|f| f as usize),
    )
}

/// `corner::leaves_through`: whether the segment from the inside point
/// (`dist` its distances beyond the K face `lines`) to `p_out` leaves
/// through face `f`.
#[inline(always)]
fn leaves_through<const K: usize>(
    lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4],
    f: [usize; 4],
    dist: &[[f64; 4]; K],
    p_out: V4,
) -> M4 {
    let zero = F4::splat(0.0);
    let (g0, g1) = (f.map(|f| before(f, K)), f.map(|f| after(f, K)));
    let out_f = beyond(line_at(lines, f), p_out);
    out_f.gt(zero)
        & (pick(dist, f) * beyond(line_at(lines, g0), p_out) - pick(dist, g0) * out_f).ge(zero)
        & (pick(dist, f) * beyond(line_at(lines, g1), p_out) - pick(dist, g1) * out_f).ge(zero)
}

/// `corner::inside` and both `corner::leaves_through` tests of the
/// corner-in-face triangle: `p` inside the polygon of `lines` (K faces),
/// and the segments from it to `p_next` and to `p_prev` leave through its
/// nearest face f (returned per lane).
#[inline(always)]
fn corner_in_face<const K: usize>(
    lines: &[&[(DVec2, f64); INLINE_VERTICES]; 4],
    p: V4,
    p_next: V4,
    p_prev: V4,
) -> (M4, [usize; 4]) {
    let (dist, inside, f) = inside::<K>(lines, p);
    (
        inside
            & leaves_through::<K>(lines, f, &dist, p_next)
            & leaves_through::<K>(lines, f, &dist, p_prev),
        f,
    )
}

/// A crossing (`winkler::edge_crossing`): point, edge vector, line normal,
/// 1/(e·n), and whether the edge is not parallel to the line.
struct Crossing4 {
    q: V4,
    e: V4,
    n: V4,
    inv_den: F4,
    ok: M4,
}

/// `winkler::edge_crossing` of four edges p0 → p1 with four lines.
#[inline(always)]
fn edge_crossing(p0: V4, p1: V4, (n, c): (V4, F4)) -> Crossing4 {
    let e = p1 - p0;
    let den = e.x * n.x + e.y * n.y;
    let ok = !den.abs().lt(F4::splat(1e-300));
    let num = c - (p0.x * n.x + p0.y * n.y);
    let inv_den = F4::splat(1.0) / den;
    let s = num * inv_den;
    Crossing4 {
        q: V4 {
            x: p0.x + e.x * s,
            y: p0.y + e.y * s,
        },
        e,
        n,
        inv_den,
        ok,
    }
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
    let pa = V4::new(each(rows, |r| r.pa));
    let d = V4::new(each(rows, |r| r.pb)) - pa;
    let rr = ra + rb;
    let rot_a = V4::new(each(rows, |r| r.rot_a));
    let inv_a = V4 {
        x: rot_a.x,
        y: -rot_a.y,
    };
    Frame4 {
        pa,
        rot_a,
        off: inv_a.rotate(d),
        rel: inv_a.rotate(V4::new(each(rows, |r| r.rot_b))),
        ell: F4::new(each(rows, |r| r.a.mean_side().min(r.b.mean_side()))),
        ra,
        rb,
        near: !d.dot(d).ge(rr * rr),
    }
}

/// `winkler::ChordFrame::new` of the chord q1 → q2: the chord, its length
/// and inverse length, its unit direction, and whether it is long enough.
struct Chord4 {
    chord: V4,
    len: F4,
    inv: F4,
    t: V4,
    ok: M4,
}

#[inline(always)]
fn chord_frame(x1: &Crossing4, x2: &Crossing4) -> Chord4 {
    let chord = x2.q - x1.q;
    let ll = chord.x * chord.x + chord.y * chord.y;
    let len = ll.sqrt();
    let inv = len * (F4::splat(1.0) / ll);
    Chord4 {
        chord,
        len,
        inv,
        t: chord.scale(inv),
        ok: ll.ge(F4::splat(f64::MIN_POSITIVE)) & x1.ok & x2.ok,
    }
}

/// `winkler::pose_gradient` about b's centroid `off` of the variation
/// g1·dq1 + g2·dq2 (+ gp·dP for b's point P of `point`).
#[inline(always)]
fn pose_gradient(
    x1: &Crossing4,
    x2: &Crossing4,
    off: V4,
    g1: V4,
    g2: V4,
    point: Option<(V4, V4)>,
) -> [F4; 3] {
    let along = |x: &Crossing4, g: V4| {
        let a = (x.n.x * g.y - x.n.y * g.x) * x.inv_den;
        [-x.e.y * a, x.e.x * a, x.e.dot(x.q - off) * a]
    };
    let (b1, b2) = (along(x1, g1), along(x2, g2));
    let mut gw = [b1[0] + b2[0], b1[1] + b2[1], b1[2] + b2[2]];
    if let Some((p, gp)) = point {
        gw[0] = gw[0] + gp.x;
        gw[1] = gw[1] + gp.y;
        gw[2] = gw[2] + (p - off).perp_dot(gp);
    }
    gw
}

/// `winkler::finish` of W = `w` and ∂W/∂pose `gw` (chord q1 → q2), then
/// the polygon path's world-frame contact, in `out`; the lanes where it is
/// defined.
#[inline(always)]
fn finish(fr: &Frame4, w: F4, gw: [F4; 3], (q1, q2): (V4, V4), out: &mut [ContactPoint; 4]) -> M4 {
    let zero = F4::splat(0.0);
    let off = fr.off;
    let w_ok = w.gt(zero);
    let y = w * fr.ell;
    let gg = gw[0] * gw[0] + gw[1] * gw[1];
    let (root_y, root_gg) = (y.sqrt(), gg.sqrt());
    let (inv_y, inv_gg) = (F4::splat(1.0) / y, F4::splat(1.0) / gg);
    let k = F4::splat(0.5) * root_y * inv_y;
    let overlap = w * root_y * inv_y;
    let grad = V4 {
        x: gw[0] * k,
        y: gw[1] * k,
    };
    let grad_turn = gw[2] * k;
    let gl = root_gg * k;
    let inv_g = F4::splat(2.0) * root_y * root_gg * inv_gg;
    let finite = gl.gt(zero)
        & grad.is_finite()
        & grad_turn.is_finite()
        & overlap.is_finite()
        & inv_g.is_finite();
    let mid = (q1 + q2).scale(F4::splat(0.5));
    let mu = ((mid - off).perp_dot(grad) - grad_turn) * inv_g;
    let point = mid + grad.perp().scale(mu * inv_g);
    // The polygon path's `contact`: back to the world frame.
    let normal = fr.rot_a.rotate(grad.scale(-inv_g)).to_array();
    let at = (fr.pa + fr.rot_a.rotate(point)).to_array();
    let (overlap, ra, rb, gl) = (
        overlap.to_array(),
        fr.ra.to_array(),
        fr.rb.to_array(),
        gl.to_array(),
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
    w_ok & finite
}

/// The triangle's contact (`winkler::triangle_potential`) of the corner
/// `p` (the subject b's when `MOVING`) between the crossings `x1` and
/// `x2`, in `out`; the lanes where every step is defined.
#[inline(always)]
fn triangle_contact<const MOVING: bool>(
    fr: &Frame4,
    x1: &Crossing4,
    x2: &Crossing4,
    p: V4,
    out: &mut [ContactPoint; 4],
) -> M4 {
    let zero = F4::splat(0.0);
    let ch = chord_frame(x1, x2);
    let (chord, t, inv) = (ch.chord, ch.t, ch.inv);
    // winkler::triangle.
    let rp = p - x1.q;
    let xp = rp.x * t.x + rp.y * t.y;
    let within = xp.gt(zero) & xp.lt(ch.len);
    let cr = chord.perp_dot(rp);
    let (f, g) = (cr * (inv * F4::splat(1.0 / 3.0)), cr * inv);
    let w = cr * f;
    let r = -rp.perp();
    let pc = chord.perp();
    let g2 = (r.scale(F4::splat(2.0)) - t.scale(g)).scale(f);
    let gp = pc.scale(F4::splat(2.0) * f);
    let g1 = -g2 - gp;
    let gw = pose_gradient(x1, x2, fr.off, g1, g2, MOVING.then_some((p, gp)));
    ch.ok & within & finish(fr, w, gw, (x1.q, x2.q), out)
}

/// The quadrilateral's contact (`winkler::quad_potential`) of a's corner
/// `c` and b's corner `sv` between the crossings `x1` and `x2`, in `out`;
/// the lanes where every step is defined.
#[inline(always)]
fn quad_contact(
    fr: &Frame4,
    x1: &Crossing4,
    x2: &Crossing4,
    c: V4,
    sv: V4,
    out: &mut [ContactPoint; 4],
) -> M4 {
    let zero = F4::splat(0.0);
    let s = F4::splat;
    let ch = chord_frame(x1, x2);
    let (chord, t, inv, len) = (ch.chord, ch.t, ch.inv, ch.len);
    // winkler::quad.
    let (uc, us) = (c - x1.q, sv - x1.q);
    let xc = uc.x * t.x + uc.y * t.y;
    let xs = us.x * t.x + us.y * t.y;
    let within = xc.gt(zero) & xc.lt(len) & xs.gt(zero) & xs.lt(len);
    let (p, q) = (chord.perp_dot(uc), chord.perp_dot(us));
    let c_lo = xc.le(xs);
    let (lo, hi) = (c_lo.select(xc, xs), c_lo.select(xs, xc));
    let nq = s(2.0) * hi * len - lo * lo - hi * hi;
    let dd = len - lo;
    let (inv_nq, inv_dd, inv_hi) = (s(1.0) / nq, s(1.0) / dd, s(1.0) / hi);
    let i = len * nq * s(1.0 / 6.0) * inv_hi * inv_dd;
    let i_l = i * (inv + s(2.0) * hi * inv_nq - inv_dd);
    let i_lo = i * (s(-2.0) * lo * inv_nq + inv_dd);
    let i_hi = i * ((s(2.0) * len - s(2.0) * hi) * inv_nq - inv_hi);
    let (i_c, i_s) = (c_lo.select(i_lo, i_hi), c_lo.select(i_hi, i_lo));
    let (inv3, inv_l2) = (inv * s(1.0 / 3.0), inv * inv);
    let (pp_qq, pq) = (p * p + q * q, p * q);
    let w = pp_qq * inv3 - s(2.0) * pq * i * inv_l2;
    let w_p = s(2.0) * p * inv3 - s(2.0) * q * i * inv_l2;
    let w_q = s(2.0) * q * inv3 - s(2.0) * p * i * inv_l2;
    let kpq = s(-2.0) * pq * inv_l2;
    let w_l = -pp_qq * inv3 * inv + s(4.0) * pq * i * inv_l2 * inv + kpq * i_l;
    let (w_c, w_s) = (kpq * i_c, kpq * i_s);
    let pc = chord.perp();
    let (ucc, usc) = (-uc.perp(), -us.perp());
    let gc = ucc.scale(w_p)
        + usc.scale(w_q)
        + t.scale(w_l)
        + (uc - t.scale(xc)).scale(w_c * inv)
        + (us - t.scale(xs)).scale(w_s * inv);
    let guc = pc.scale(w_p) + chord.scale(w_c * inv);
    let gus = pc.scale(w_q) + chord.scale(w_s * inv);
    let g1 = -gc - guc - gus;
    let gw = pose_gradient(x1, x2, fr.off, g1, gc, Some((sv, gus)));
    ch.ok & within & finish(fr, w, gw, (x1.q, x2.q), out)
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
    // b's vertices into a's frame.
    let moved = |idx: [usize; 4]| fr.off + fr.rel.rotate(vertex_at(&bv, idx));
    let c = each(rows, |r| r.corner);
    let (cb, ca) = (c.map(|i| before(i, K)), c.map(|i| after(i, K)));
    let held = match kind {
        Kind::B => {
            // `corner::b_in_face`: b's corner i in a's face f; b leaves a
            // along its edge i and enters it along its edge i − 1.
            let (w_i, w_ib, w_ia) = (moved(c), moved(cb), moved(ca));
            let (held, f) = corner_in_face::<K>(&al, w_i, w_ia, w_ib);
            let line = line_at(&al, f);
            let x1 = edge_crossing(w_i, w_ia, line);
            let x2 = edge_crossing(w_ib, w_i, line);
            held & triangle_contact::<true>(&fr, &x1, &x2, w_i, out)
        }
        Kind::A => {
            // `corner::a_in_face`: a's corner u in b's face g (tested in
            // b's frame); b leaves a on a's face u − 1 and enters it on
            // a's face u, both along its edge g.
            let back = V4 {
                x: fr.rel.x,
                y: -fr.rel.y,
            };
            let to_b = |x: V4| back.rotate(x - fr.off);
            let a_u = vertex_at(&av, c);
            let (held, g) = corner_in_face::<K>(
                &bl,
                to_b(a_u),
                to_b(vertex_at(&av, ca)),
                to_b(vertex_at(&av, cb)),
            );
            let (g0, g1) = (moved(g), moved(g.map(|g| after(g, K))));
            let x1 = edge_crossing(g0, g1, line_at(&al, cb));
            let x2 = edge_crossing(g0, g1, line_at(&al, c));
            held & triangle_contact::<false>(&fr, &x1, &x2, a_u, out)
        }
        Kind::Q => {
            // `corner::across`: b's corner i inside a, a's corner u inside
            // b, b's edges at i leaving a through a's faces at u.
            let u = each(rows, |r| r.a_corner);
            let ub = u.map(|u| before(u, K));
            let (here, prev_b, next_b) = (moved(c), moved(cb), moved(ca));
            let (dist, in_a, _) = inside::<K>(&al, here);
            let back = V4 {
                x: fr.rel.x,
                y: -fr.rel.y,
            };
            let a_u = vertex_at(&av, u);
            let (_, in_b, _) = inside::<K>(&bl, back.rotate(a_u - fr.off));
            let held = in_a
                & in_b
                & leaves_through::<K>(&al, ub, &dist, next_b)
                & leaves_through::<K>(&al, u, &dist, prev_b);
            let x1 = edge_crossing(here, next_b, line_at(&al, ub));
            let x2 = edge_crossing(prev_b, here, line_at(&al, u));
            held & quad_contact(&fr, &x1, &x2, a_u, here, out)
        }
    };
    (held & fr.near).bits()
}
