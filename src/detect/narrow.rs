//! Narrow phase dispatch by shape pair.
use glam::DVec2;

use crate::shape::{ContactPoint, Shape, disk, polygon};

/// Contact between particle a and particle b, if they touch. `rot_a`,
/// `rot_b` are (cos, sin) of the bodies' angles (`DVec2::from_angle`).
#[inline]
pub fn particle_particle(
    pa: DVec2,
    rot_a: DVec2,
    a: &Shape,
    pb: DVec2,
    rot_b: DVec2,
    b: &Shape,
    prev: Option<DVec2>,
) -> Option<ContactPoint> {
    match (a, b) {
        (Shape::Disk { radius: ra }, Shape::Disk { radius: rb }) => {
            disk::disk_disk(pa, *ra, pb, *rb)
        }
        (Shape::Polygon(pa_), Shape::Polygon(pb_)) => {
            polygon::polygon_polygon_rot(pa, rot_a, pa_, pb, rot_b, pb_, prev)
        }
        (Shape::Polygon(poly), Shape::Disk { radius }) => {
            polygon::polygon_disk_rot(pa, rot_a, poly, pb, *radius)
        }
        (Shape::Disk { radius }, Shape::Polygon(poly)) => {
            polygon::polygon_disk_rot(pb, rot_b, poly, pa, *radius).map(flip)
        }
    }
}

/// Contact between a particle and a wall segment (body b is the wall).
#[inline]
pub fn particle_wall(
    p: DVec2,
    angle: f64,
    shape: &Shape,
    center: DVec2,
    normal: DVec2,
    half_length: f64,
) -> Option<ContactPoint> {
    match shape {
        Shape::Disk { radius } => disk::disk_wall(p, *radius, center, normal, half_length),
        Shape::Polygon(poly) => polygon::polygon_wall(
            p,
            angle,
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
