//! Disk narrow phases: disk–disk and disk–wall segment.
use glam::DVec2;

use super::ContactPoint;

/// Contact of disk a (centre `pa`, radius `ra`) with disk b; normal a → b,
/// point in the middle of the overlap.
#[inline]
pub fn disk_disk(pa: DVec2, ra: f64, pb: DVec2, rb: f64) -> Option<ContactPoint> {
    let d = pb - pa;
    let dist2 = d.length_squared();
    let sum = ra + rb;
    if dist2 >= sum * sum || dist2 == 0.0 {
        return None;
    }
    let dist = dist2.sqrt();
    let normal = d / dist;
    let overlap = sum - dist;
    Some(ContactPoint {
        normal,
        overlap,
        point: pa + normal * (ra - 0.5 * overlap),
        curvature_a: ra,
        curvature_b: rb,
        force_scale: 1.0,
    })
}

/// Contact of disk a with a wall segment (centre `c`, inward unit normal
/// `n`, half length `h`); body b is the wall, so the normal points from the
/// disk to the wall. Beyond the segment's ends the nearest end point is used.
#[inline]
pub fn disk_wall(p: DVec2, r: f64, c: DVec2, n: DVec2, h: f64) -> Option<ContactPoint> {
    let t = DVec2::new(n.y, -n.x);
    let rel = p - c;
    let s = rel.dot(t);
    if s.abs() <= h {
        let dist = rel.dot(n);
        let overlap = r - dist;
        if overlap <= 0.0 || dist < -r {
            return None;
        }
        let normal = -n;
        return Some(ContactPoint {
            normal,
            overlap,
            point: p + normal * (r - 0.5 * overlap),
            curvature_a: r,
            curvature_b: f64::INFINITY,
            force_scale: 1.0,
        });
    }
    // Beyond the ends: contact with the end point, if it lies inside the disk.
    let end = c + t * h.copysign(s);
    let d = end - p;
    let dist = d.length();
    if dist >= r || dist == 0.0 {
        return None;
    }
    let normal = d / dist;
    let overlap = r - dist;
    Some(ContactPoint {
        normal,
        overlap,
        point: p + normal * (r - 0.5 * overlap),
        curvature_a: r,
        curvature_b: f64::INFINITY,
        force_scale: 1.0,
    })
}
