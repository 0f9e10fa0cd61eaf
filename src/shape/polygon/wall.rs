//! Polygon–wall contact: the polygon clipped by the wall's half-plane and
//! the strip of the segment's extent, or its end point pushing on a face.
use glam::DVec2;

use super::clip::{ClipBuf, chord_of, clip_half_plane, mean_depth};
use super::disk::polygon_disk_rot;
use super::{
    CHORD_EPS, ConvexPolygon, MAX_VERTICES, OverlapMeasure, polygon_area, polygon_centroid,
};
use crate::shape::corner;
use crate::shape::{ContactPoint, winkler};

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
pub(super) fn polygon_wall_n<const C: usize, const CORNER: bool>(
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
    let wall = WallLine {
        point: wall_point,
        normal: wall_normal,
        tangent: wall_tangent,
        half_length: wall_half_length,
        wn: wall_normal.dot(wall_point),
        wt: wall_tangent.dot(wall_point),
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
            (wall.normal, wall.wn),
            wall.tangent,
            wall.wt,
            wall.half_length,
            p,
            poly.mean_side(),
        )
    {
        return Some(winkler_contact(pt, r));
    }
    let mut b1 = ClipBuf::<C>::new();
    let mut b2 = ClipBuf::<C>::new();
    if winkler {
        b1.load(subject[..n].iter().copied());
    } else {
        b1.load(poly.vertices.iter().map(|v| p + rot.rotate(*v)));
    }
    let chord = clip_by_wall(
        &mut b1,
        &mut b2,
        wall,
        poly.overlap == OverlapMeasure::Chord,
    );
    if winkler {
        let lines = [
            (wall.normal, wall.wn),
            (wall.tangent, wall.wt + wall.half_length),
            (-wall.tangent, -wall.wt + wall.half_length),
        ];
        let reg = b2.winkler_region();
        if let Some(pt) = winkler::potential::<C>(&reg, &subject[..n], p, &lines, poly.mean_side())
        {
            return Some(winkler_contact(pt, r));
        }
    }
    if poly.overlap == OverlapMeasure::Conservative
        && let Some(c) = conservative_contact(&b2, r, poly.mean_side())
    {
        return Some(c);
    }
    region_contact(b2.as_slice(), wall, chord, r, poly.overlap)
}

/// A wall segment as the clip reads it: a point on it, its unit normal
/// (into the particle side) and unit tangent, its half length, and the
/// offsets of its line along both (`wn` = normal·point, `wt` =
/// tangent·point).
#[derive(Clone, Copy)]
struct WallLine {
    point: DVec2,
    normal: DVec2,
    tangent: DVec2,
    half_length: f64,
    wn: f64,
    wt: f64,
}

/// The `Winkler` contact of the polygon (the subject and body a, circumradius
/// `r`): the normal a → b is +grad/|grad|.
#[inline(always)]
fn winkler_contact(pt: winkler::Potential, r: f64) -> ContactPoint {
    let s = pt.grad_len;
    ContactPoint {
        normal: pt.grad / s,
        overlap: pt.overlap,
        point: pt.point,
        curvature_a: r,
        curvature_b: f64::INFINITY,
        force_scale: s,
    }
}

/// Clips the polygon loaded in `b1` to the solid side of the wall: behind
/// its line, then within the strip of a finite segment; the region is left
/// in `b2`. With `want_chord`, also returns the chord: the part of the wall
/// line inside the polygon (the edge the wall clip created), limited to the
/// segment, as a range of the tangent coordinate.
#[inline(always)]
fn clip_by_wall<const C: usize>(
    b1: &mut ClipBuf<C>,
    b2: &mut ClipBuf<C>,
    wall: WallLine,
    want_chord: bool,
) -> Option<(f64, f64)> {
    let (t, h, wt) = (wall.tangent, wall.half_length, wall.wt);
    clip_half_plane(b1, wall.normal, wall.wn, 0, b2);
    let chord = want_chord
        .then(|| {
            let k = b2.tags().iter().position(|&t| t)?;
            let v = b2.as_slice();
            let (s1, s2) = (t.dot(v[k]), t.dot(v[(k + 1) % b2.len]));
            let (lo, hi) = (s1.min(s2), s1.max(s2));
            Some((lo.max(wt - h), hi.min(wt + h)))
        })
        .flatten();
    if h.is_finite() {
        clip_half_plane(b2, t, wt + h, 1, b1);
        clip_half_plane(b1, -t, -wt + h, 2, b2);
    }
    chord
}

/// The `Conservative` contact of the clipped region; `None` when it has no
/// chord. The clipper is the wall (a strip with square ends): moving it by
/// dx changes the area by n_len·dx, so the polygon (body a, circumradius
/// `r`, mean side `ell`) is pushed along n_len; the normal a → b is
/// −n_len/|n_len|.
#[inline(always)]
fn conservative_contact<const C: usize>(
    region: &ClipBuf<C>,
    r: f64,
    ell: f64,
) -> Option<ContactPoint> {
    let ch = chord_of(region)?;
    let len = ch.n_len.length();
    (len > 0.0).then(|| ContactPoint {
        normal: -ch.n_len / len,
        overlap: ch.area / ell,
        point: ch.point,
        curvature_a: r,
        curvature_b: f64::INFINITY,
        force_scale: len / ell,
    })
}

/// The contact of the clipped region with normal −wall normal: `None` when
/// nothing lies behind the line. With a `chord` (the `Chord` measure), the
/// exact area gradient: the point is the chord midpoint, the overlap the
/// area over the chord length (at most the depth). Otherwise the point is
/// the region's centroid and the overlap the deepest penetration or, for
/// the area measures, the region's mean depth.
#[inline(always)]
fn region_contact(
    region: &[DVec2],
    wall: WallLine,
    chord: Option<(f64, f64)>,
    r: f64,
    measure: OverlapMeasure,
) -> Option<ContactPoint> {
    let depth = region
        .iter()
        .map(|x| wall.wn - wall.normal.dot(*x))
        .fold(0.0, f64::max);
    if region.is_empty() || depth <= 0.0 {
        return None;
    }
    if let Some((lo, hi)) = chord
        && region.len() > 2
    {
        // Exact area gradient for a wall: the normal is the wall's, the
        // line of action passes through the chord midpoint.
        let point = wall.point + wall.tangent * (0.5 * (lo + hi) - wall.wt);
        let area = polygon_area(region);
        let len = (hi - lo).max(CHORD_EPS * r);
        return Some(ContactPoint {
            normal: -wall.normal,
            overlap: (area / len).min(depth),
            point,
            curvature_a: r,
            curvature_b: f64::INFINITY,
            force_scale: 1.0,
        });
    }
    let depth = if matches!(
        measure,
        OverlapMeasure::Mean | OverlapMeasure::Conservative | OverlapMeasure::Winkler
    ) && region.len() > 2
    {
        mean_depth(region, -wall.normal).unwrap_or(depth)
    } else {
        depth
    };
    Some(ContactPoint {
        normal: -wall.normal,
        overlap: depth,
        point: polygon_centroid(region),
        curvature_a: r,
        curvature_b: f64::INFINITY,
        force_scale: 1.0,
    })
}
