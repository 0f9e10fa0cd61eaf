//! Polygon–polygon contact: the public entry points, the buffers sized by
//! polygon size, and one pair's contact (corner path, Winkler clip,
//! separating axis, overlap region, the measure's contact).
use glam::DVec2;

use super::clip::{ClipBuf, chord_of, clip_convex, mean_depth};
use super::sat::{face_depths, facing_face};
use super::{
    CHORD_DEPTH_CAP, CHORD_EPS, CONTACT_HYSTERESIS, ConvexPolygon, HYSTERESIS_ABS, MAX_VERTICES,
    OverlapMeasure, PREV_NORMAL_MIN_COS, inv, polygon_centroid,
};
use crate::shape::corner::{self, Corner};
use crate::shape::fixed::FixedVec;
use crate::shape::{ContactPoint, winkler};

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
///
/// One function on purpose: with its separating-axis tail moved into
/// inlined helpers, the hexagon narrow phase ran 1 % more instructions
/// (callgrind), all in this function.
#[allow(clippy::too_many_arguments, clippy::too_many_lines)]
pub(super) fn polygon_polygon_n<const N: usize, const C: usize, const CORNER: bool>(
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
