//! Unit tests of the polygon narrow phases, and the helpers they share
//! (a deterministic generator, random convex polygons, brute-force references).
use std::f64::consts::PI;

use super::clip::{ClipBuf, clip_convex, clip_half_plane};
use super::pair::polygon_polygon_n;
use super::sat::facing_face;
use super::wall::polygon_wall_n;
use super::*;
use crate::shape::corner::{self, Corner};
use crate::shape::{ContactPoint, winkler};

mod chord;
mod construct;
mod pair_sat;
mod potential;
mod wall_disk;
mod winkler_paths;

/// Small deterministic PRNG (xorshift64*), uniform in [0, 1).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn square(half: f64) -> ConvexPolygon {
    ConvexPolygon::from_vertices(vec![
        DVec2::new(-half, -half),
        DVec2::new(half, -half),
        DVec2::new(half, half),
        DVec2::new(-half, half),
    ])
    .unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Case `k` of the corner-path tests: two random convex polygons of up
/// to 8 sides every third case, else two regular hexagons of random
/// size; both with the `Winkler` overlap.
fn winkler_pair(rng: &mut Rng, k: usize) -> (ConvexPolygon, ConvexPolygon) {
    let (a, b) = if k.is_multiple_of(3) {
        (random_convex(rng, 8), random_convex(rng, 8))
    } else {
        (
            ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap(),
            ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap(),
        )
    };
    (
        a.with_overlap(OverlapMeasure::Winkler),
        b.with_overlap(OverlapMeasure::Winkler),
    )
}

fn random_convex(rng: &mut Rng, max_sides: usize) -> ConvexPolygon {
    loop {
        let k = 3 + (rng.next() * (max_sides - 2) as f64) as usize;
        let mut angles: Vec<f64> = (0..k).map(|_| rng.range(0.0, 2.0 * PI)).collect();
        angles.sort_by(f64::total_cmp);
        let sx = rng.range(0.3, 2.0);
        let sy = rng.range(0.3, 2.0);
        let verts: Vec<DVec2> = angles
            .iter()
            .map(|t| DVec2::new(sx * t.cos(), sy * t.sin()))
            .collect();
        if let Ok(p) = ConvexPolygon::from_vertices(verts) {
            return p;
        }
    }
}

/// Brute-force O(n·m) SAT minimum depth, for checking the calipers walk.
fn brute_min_depth(
    pa: DVec2,
    aa: f64,
    a: &ConvexPolygon,
    pb: DVec2,
    ab: f64,
    b: &ConvexPolygon,
) -> Option<f64> {
    let va: Vec<DVec2> = a.world_vertices_iter(pa, aa).collect();
    let vb: Vec<DVec2> = b.world_vertices_iter(pb, ab).collect();
    let mut best = f64::INFINITY;
    for (p, q) in [(&va, &vb), (&vb, &va)] {
        for i in 0..p.len() {
            let nrm = edge_normal(p[i], p[(i + 1) % p.len()]);
            let maxp = p
                .iter()
                .map(|x| nrm.dot(*x))
                .fold(f64::NEG_INFINITY, f64::max);
            let minq = q.iter().map(|x| nrm.dot(*x)).fold(f64::INFINITY, f64::min);
            best = best.min(maxp - minq);
        }
    }
    (best > 0.0).then_some(best)
}

/// Overlap area of two placed polygons (brute clipping).
fn overlap_area(
    pa: DVec2,
    aa: f64,
    a: &ConvexPolygon,
    pb: DVec2,
    ab: f64,
    b: &ConvexPolygon,
) -> f64 {
    let va: Vec<DVec2> = a.world_vertices_iter(pa, aa).collect();
    let vb: Vec<DVec2> = b.world_vertices_iter(pb, ab).collect();
    let lines: Vec<(DVec2, f64)> = (0..va.len())
        .map(|i| {
            let nrm = edge_normal(va[i], va[(i + 1) % va.len()]);
            (nrm, nrm.dot(va[i]))
        })
        .collect();
    let mut b1 = ClipBuf::<130>::new();
    let mut b2 = ClipBuf::<130>::new();
    let r = clip_convex(&vb, &lines, 0, &mut b1, &mut b2);
    if r.len < 3 {
        0.0
    } else {
        polygon_area(r.as_slice())
    }
}

/// Central difference of `f` at 0 with step h, or `None` across a kink
/// (the one-sided differences disagree: a crossing passed a vertex).
fn smooth_derivative(f: impl Fn(f64) -> Option<f64>, h: f64) -> Option<f64> {
    let (m, z, p) = (f(-h)?, f(0.0)?, f(h)?);
    let (fw, bw) = ((p - z) / h, (z - m) / h);
    ((fw - bw).abs() <= 1e-4 * (fw.abs() + bw.abs()) + 1e-9).then_some(0.5 * (fw + bw))
}

/// Asserts that case `k`'s contact by a fast path (`new`) is the clip
/// reference's (`old`) to 1e-9: normal, relative overlap, point (over the
/// size `r`) and relative force scale. Returns the largest difference.
fn same_contact(k: usize, new: &ContactPoint, old: &ContactPoint, r: f64) -> f64 {
    let err = [
        (new.normal - old.normal).length(),
        (new.overlap - old.overlap).abs() / old.overlap,
        (new.point - old.point).length() / r,
        (new.force_scale - old.force_scale).abs() / old.force_scale,
    ];
    for (i, e) in err.iter().enumerate() {
        assert!(
            *e <= 1e-9,
            "case {k}, component {i}: {e:e}\n{new:?}\n{old:?}"
        );
    }
    err.into_iter().fold(0.0, f64::max)
}
