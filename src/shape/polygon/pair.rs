//! Polygon–polygon contact: the public entry points, the buffers sized by
//! polygon size, and the steps of one pair (corner path, Winkler clip,
//! separating axis, overlap region, the measure's contact).
use glam::DVec2;

use super::clip::{ClipBuf, chord_of, clip_convex, mean_depth};
use super::sat::{Axis, facing_face, separating_axis};
use super::{
    CHORD_DEPTH_CAP, CHORD_EPS, ConvexPolygon, MAX_VERTICES, OverlapMeasure, inv, polygon_centroid,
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
#[allow(clippy::too_many_arguments)]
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
        match corner_of_size(n, a, b, off, rel, ell, note) {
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
    let Some(axis) = separating_axis::<N>((av, na), (wb, nb), prev, rot_a_inv, ra + rb) else {
        return false;
    };
    let at = Frame { pa, rot_a, ra, rb };
    let mut b1 = ClipBuf::<C>::new();
    let mut b2 = ClipBuf::<C>::new();
    let region = overlap_region::<N, C>(a, wb, nb, axis.best, &mut b1, &mut b2);
    // The clipper is a when the reference face is a's: its outward normal
    // then points from a to b.
    let a_clips = axis.best < n;
    if measure == OverlapMeasure::Conservative
        && conservative_contact(region, a_clips, ell, at, out)
    {
        return true;
    }
    if measure == OverlapMeasure::Chord && chord_contact(region, a_clips, &axis, at, out) {
        return true;
    }
    *out = region_contact(region, av, wb, &axis, measure, at);
    true
}

/// Where a pair's contact is reported: the steps work in a's body frame
/// (a at `pa` turned by `rot_a`); the curvatures are the circumradii.
#[derive(Clone, Copy)]
struct Frame {
    pa: DVec2,
    rot_a: DVec2,
    ra: f64,
    rb: f64,
}

impl Frame {
    /// The contact with normal `nrm` and point `pt` given in a's frame.
    #[inline(always)]
    fn contact(self, nrm: DVec2, overlap: f64, pt: DVec2, force_scale: f64) -> ContactPoint {
        ContactPoint {
            normal: self.rot_a.rotate(nrm),
            overlap,
            point: self.pa + self.rot_a.rotate(pt),
            curvature_a: self.ra,
            curvature_b: self.rb,
            force_scale,
        }
    }
}

/// [`corner_contact`] for two polygons of `n` vertices each, the count
/// fixed at compile time for 3 to 8; [`Corner::Unknown`] for others.
#[inline(always)]
fn corner_of_size(
    n: usize,
    a: &ConvexPolygon,
    b: &ConvexPolygon,
    off: DVec2,
    rel: DVec2,
    ell: f64,
    note: &mut u8,
) -> Corner {
    match n {
        3 => corner_contact::<3>(a, b, off, rel, ell, note),
        4 => corner_contact::<4>(a, b, off, rel, ell, note),
        5 => corner_contact::<5>(a, b, off, rel, ell, note),
        6 => corner_contact::<6>(a, b, off, rel, ell, note),
        7 => corner_contact::<7>(a, b, off, rel, ell, note),
        8 => corner_contact::<8>(a, b, off, rel, ell, note),
        _ => Corner::Unknown,
    }
}

/// The overlap polygon: the non-reference polygon clipped by the reference
/// one, starting with the reference face `best` (see [`Axis::best`]); `wb`
/// and `nb` are b's vertices and face normals in a's frame.
#[inline(always)]
fn overlap_region<'a, const N: usize, const C: usize>(
    a: &ConvexPolygon,
    wb: &[DVec2],
    nb: &[DVec2],
    best: usize,
    b1: &'a mut ClipBuf<C>,
    b2: &'a mut ClipBuf<C>,
) -> &'a ClipBuf<C> {
    let n = a.vertices.len();
    if best < n {
        clip_convex(wb, &a.lines, best, b1, b2)
    } else {
        let mut lines_b = [(DVec2::ZERO, 0.0); N];
        for (l, (nrm, v)) in lines_b.iter_mut().zip(nb.iter().zip(wb)) {
            *l = (*nrm, nrm.dot(*v));
        }
        clip_convex(&a.vertices, &lines_b[..nb.len()], best - n, b1, b2)
    }
}

/// The `Conservative` contact of an overlap region, written into `out`:
/// false (and `out` untouched) when the region has no chord. `a_clips`:
/// the clipper is a (else b, whose chord normal is then negated).
#[inline(always)]
fn conservative_contact<const C: usize>(
    region: &ClipBuf<C>,
    a_clips: bool,
    ell: f64,
    at: Frame,
    out: &mut ContactPoint,
) -> bool {
    let Some(ch) = chord_of(region) else {
        return false;
    };
    let nl = if a_clips { ch.n_len } else { -ch.n_len };
    let len = nl.length();
    if len > 0.0 {
        *out = at.contact(nl / len, ch.area / ell, ch.point, len / ell);
        return true;
    }
    false
}

/// The `Chord` contact of an overlap region, written into `out`: false
/// (and `out` untouched) when the region has no chord or it degenerates.
/// `a_clips` as for [`conservative_contact`].
#[inline(always)]
fn chord_contact<const C: usize>(
    region: &ClipBuf<C>,
    a_clips: bool,
    axis: &Axis,
    at: Frame,
    out: &mut ContactPoint,
) -> bool {
    let Some(ch) = chord_of(region) else {
        return false;
    };
    let nl = if a_clips { ch.n_len } else { -ch.n_len };
    // Regularised towards the SAT normal for a vanishing chord (first
    // touch): continuous, and within (ε/L)² of the chord normal otherwise.
    let eps = CHORD_EPS * (at.ra + at.rb);
    let reg = nl + axis.normal * (eps * eps / (eps + nl.length()));
    let len = reg.length();
    if len > 0.0 && len.is_finite() {
        let nc = reg / len;
        let overlap = (ch.area / len).min(CHORD_DEPTH_CAP * axis.dmin);
        *out = at.contact(nc, overlap, ch.point, 1.0);
        return true;
    }
    false
}

/// The separating-axis contact: normal along the axis, point at the
/// centroid of the overlap region (the midpoint of the deepest points of
/// a, vertices `av`, and b, vertices `wb`, when round-off emptied it),
/// overlap the axis depth or, for the area measures, the region's mean
/// depth.
#[inline(always)]
fn region_contact<const C: usize>(
    region: &ClipBuf<C>,
    av: &[DVec2],
    wb: &[DVec2],
    axis: &Axis,
    measure: OverlapMeasure,
    at: Frame,
) -> ContactPoint {
    let nrm = axis.normal;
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
        mean_depth(region.as_slice(), nrm).unwrap_or(axis.depth)
    } else {
        axis.depth
    };
    at.contact(nrm, depth, pt, 1.0)
}
