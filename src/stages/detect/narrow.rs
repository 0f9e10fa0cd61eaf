//! Narrow phase dispatch by shape pair.
use glam::DVec2;

use crate::shape::{ContactPoint, Shape, disk, polygon};

/// Contact between particle a and particle b, written into `out` if they
/// touch (`out` is left as it was otherwise). `rot_a`, `rot_b` are
/// (cos, sin) of the bodies' angles (`DVec2::from_angle`). Polygon pairs,
/// the costly ones, store in place (`polygon_polygon_rot_into`).
///
/// `gap`: a distance the bodies are apart by when they do not touch and a
/// polygon pair's test found a separating axis
/// ([`polygon::polygon_polygon_gap`]); set to 0 otherwise. `note`: the
/// contact's narrow-phase note ([`crate::model::ContactPair::hint`]), read
/// and updated by polygon pairs ([`polygon::polygon_polygon_noted`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn particle_particle(
    pa: DVec2,
    rot_a: DVec2,
    a: &Shape,
    pb: DVec2,
    rot_b: DVec2,
    b: &Shape,
    prev: Option<DVec2>,
    out: &mut ContactPoint,
    gap: &mut f64,
    note: &mut u8,
) -> bool {
    let found = match (a, b) {
        (Shape::Disk { radius: ra }, Shape::Disk { radius: rb }) => {
            *gap = 0.0;
            return disk::disk_disk_into(pa, *ra, pb, *rb, out);
        }
        (Shape::Polygon(pa_), Shape::Polygon(pb_)) => {
            return polygon::polygon_polygon_noted(
                pa, rot_a, pa_, pb, rot_b, pb_, prev, out, gap, note,
            );
        }
        (Shape::Polygon(poly), Shape::Disk { radius }) => {
            polygon::polygon_disk_rot(pa, rot_a, poly, pb, *radius)
        }
        (Shape::Disk { radius }, Shape::Polygon(poly)) => {
            polygon::polygon_disk_rot(pb, rot_b, poly, pa, *radius).map(flip)
        }
    };
    *gap = 0.0;
    store(found, out)
}

/// Write a found contact into `out`; whether there was one.
#[inline(always)]
pub fn store(found: Option<ContactPoint>, out: &mut ContactPoint) -> bool {
    match found {
        Some(cp) => {
            *out = cp;
            true
        }
        None => false,
    }
}

/// Contact between a particle and a wall segment (body b is the wall).
/// `rot` is (cos, sin) of the particle's angle (`DVec2::from_angle`; not
/// read for a disk).
#[inline]
pub fn particle_wall(
    p: DVec2,
    rot: DVec2,
    shape: &Shape,
    center: DVec2,
    normal: DVec2,
    half_length: f64,
) -> Option<ContactPoint> {
    match shape {
        Shape::Disk { radius } => disk::disk_wall(p, *radius, center, normal, half_length),
        Shape::Polygon(poly) => polygon::polygon_wall_rot(
            p,
            rot,
            poly,
            center,
            normal,
            DVec2::new(normal.y, -normal.x),
            half_length,
        ),
    }
}

/// The same contact seen from the other body.
#[inline]
pub fn flip(c: ContactPoint) -> ContactPoint {
    ContactPoint {
        normal: -c.normal,
        overlap: c.overlap,
        point: c.point,
        curvature_a: c.curvature_b,
        curvature_b: c.curvature_a,
        force_scale: c.force_scale,
    }
}
