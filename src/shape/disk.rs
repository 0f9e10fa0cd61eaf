//! Disk narrow phases: disk–disk and disk–wall segment.
use glam::DVec2;

use super::ContactPoint;

/// Contact of disk a (centre `pa`, radius `ra`) with disk b; normal a → b,
/// point in the middle of the overlap.
#[inline]
pub fn disk_disk(pa: DVec2, ra: f64, pb: DVec2, rb: f64) -> Option<ContactPoint> {
    let mut cp = ContactPoint::NONE;
    disk_disk_into(pa, ra, pb, rb, &mut cp).then_some(cp)
}

/// [`disk_disk`] written into `out` (left as it was when they do not
/// touch). The hot loops store the contact in place this way: returned
/// as an `Option`, the point went through a stack temporary whose 8-byte
/// stores a 16-byte reload could not forward, a stall that was 11 % of a
/// disk step's samples (perf).
#[inline(always)]
pub fn disk_disk_into(pa: DVec2, ra: f64, pb: DVec2, rb: f64, out: &mut ContactPoint) -> bool {
    let d = pb - pa;
    let dist2 = d.length_squared();
    let sum = ra + rb;
    if dist2 >= sum * sum || dist2 == 0.0 {
        return false;
    }
    let dist = dist2.sqrt();
    let normal = d / dist;
    let overlap = sum - dist;
    *out = ContactPoint {
        normal,
        overlap,
        point: pa + normal * (ra - 0.5 * overlap),
        curvature_a: ra,
        curvature_b: rb,
        force_scale: 1.0,
    };
    true
}

/// Contact of disk a with a wall segment (centre `c`, inward unit normal
/// `n`, half length `h`); body b is the wall, so the normal points from the
/// disk to the wall. Beyond the segment's ends the nearest end point is used.
#[inline]
pub fn disk_wall(p: DVec2, r: f64, c: DVec2, n: DVec2, h: f64) -> Option<ContactPoint> {
    let mut cp = ContactPoint::NONE;
    disk_wall_into(p, r, c, n, h, &mut cp).then_some(cp)
}

/// [`disk_wall`] written into `out` (as [`disk_disk_into`]).
#[inline(always)]
pub fn disk_wall_into(
    p: DVec2,
    r: f64,
    c: DVec2,
    n: DVec2,
    h: f64,
    out: &mut ContactPoint,
) -> bool {
    let t = DVec2::new(n.y, -n.x);
    let rel = p - c;
    let s = rel.dot(t);
    if s.abs() <= h {
        let dist = rel.dot(n);
        let overlap = r - dist;
        if overlap <= 0.0 || dist < -r {
            return false;
        }
        let normal = -n;
        *out = ContactPoint {
            normal,
            overlap,
            point: p + normal * (r - 0.5 * overlap),
            curvature_a: r,
            curvature_b: f64::INFINITY,
            force_scale: 1.0,
        };
        return true;
    }
    // Beyond the ends: contact with the end point, if it lies inside the disk.
    let end = c + t * h.copysign(s);
    let d = end - p;
    let dist = d.length();
    if dist >= r || dist == 0.0 {
        return false;
    }
    let normal = d / dist;
    let overlap = r - dist;
    *out = ContactPoint {
        normal,
        overlap,
        point: p + normal * (r - 0.5 * overlap),
        curvature_a: r,
        curvature_b: f64::INFINITY,
        force_scale: 1.0,
    };
    true
}
