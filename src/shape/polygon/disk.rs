//! Polygon–disk contact: the face or vertex region the centre lies in.
use glam::DVec2;

use super::{ConvexPolygon, edge_normal, inv};
use crate::shape::ContactPoint;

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
