//! The contact-table refresh of `Detect`: the narrow phase of every
//! existing contact, its geometry rewritten in place, the rows that no
//! longer touch listed.

use super::narrow_phase;
use crate::core::prefetch::AHEAD;
use crate::model::*;
use crate::shape::{ContactPoint, noted4};

/// The narrow phase of existing contacts `pairs` (table rows `first..`):
/// geometry refreshed in place, the rows that no longer touch appended to
/// `ended`.
pub(super) fn refresh_rows(
    pairs: &mut [ContactPair],
    geom: &mut [ContactGeometry],
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    ended: &mut Vec<u32>,
) {
    // Disk samples keep the plain loop (no lane test per row).
    match (b.prefetching(), b.any_polygon && !b.scalar_narrow_phase) {
        (true, true) => refresh::<true, true>(pairs, geom, first, b, w, ended),
        (true, false) => refresh::<true, false>(pairs, geom, first, b, w, ended),
        (false, true) => refresh::<false, true>(pairs, geom, first, b, w, ended),
        (false, false) => refresh::<false, false>(pairs, geom, first, b, w, ended),
    }
}

/// [`refresh_rows`], asking for the second body of the row [`AHEAD`] on
/// when `HINT` ([`Bodies::prefetching`]). With `LANES` (a sample with
/// polygons) the rows of hexagon pairs whose note is a corner in a face or
/// a face across a face go four at a time to [`noted4::noted_contacts`]
/// (the scalar path's bits); the rows whose note no longer decides them,
/// and those left in a queue at the end, take the scalar narrow phase.
/// Rows finish out of order then, so `ended` is sorted at the end.
#[inline(always)]
fn refresh<const HINT: bool, const LANES: bool>(
    pairs: &mut [ContactPair],
    geom: &mut [ContactGeometry],
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    ended: &mut Vec<u32>,
) {
    let mut gap = 0.0;
    let start = ended.len();
    let mut scalar = |k: usize, pairs: &mut [ContactPair], geom: &mut [ContactGeometry]| {
        let (p, g) = (&mut pairs[k], &mut geom[k]);
        let prev = Some(g.0.normal);
        if !narrow_phase(p.a, p.b, b, w, prev, &mut g.0, &mut gap, &mut p.hint) {
            ended.push((first + k) as u32);
        }
    };
    // The lane rows wait in a queue per kind (B, A, Q) until four are there.
    let mut queues: [Option<LaneQueue>; 3] = [None, None, None];
    let (mut batched, mut decided) = (false, 0);
    for k in 0..pairs.len().min(geom.len()) {
        if HINT && let Some(ahead) = pairs.get(k + AHEAD) {
            b.prefetch_other(ahead.b);
        }
        if LANES && let Some((kind, lane)) = lane_row(&pairs[k], b) {
            let q = &mut queues[kind as usize];
            let q = q.get_or_insert(LaneQueue {
                lanes: [lane; 4],
                rows: [k; 4],
                len: 0,
            });
            q.lanes[q.len] = lane;
            q.rows[q.len] = k;
            q.len += 1;
            if q.len == 4 {
                q.len = 0;
                batched = true;
                let mut out = [ContactPoint::NONE; 4];
                let held =
                    noted4::noted_contacts::<{ noted4::LANE_VERTICES }>(kind, &q.lanes, &mut out);
                decided += held.count_ones() as usize;
                for (l, &k) in q.rows.iter().enumerate() {
                    if held & 1 << l != 0 {
                        geom[k].0 = out[l];
                    } else {
                        scalar(k, pairs, geom);
                    }
                }
            }
            continue;
        }
        scalar(k, pairs, geom);
    }
    if !LANES {
        return;
    }
    for q in queues.iter().flatten() {
        for &k in &q.rows[..q.len] {
            scalar(k, pairs, geom);
        }
    }
    if batched {
        ended[start..].sort_unstable();
        b.add_lane_rows(decided);
    }
}

/// Up to four rows waiting for the lanes ([`noted4::noted_contacts`]).
struct LaneQueue<'a> {
    lanes: [noted4::Lane<'a>; 4],
    rows: [usize; 4],
    len: usize,
}

/// The lane kind and inputs of row `p` if it can go to the lanes
/// ([`noted4::lane_kind`]).
#[inline(always)]
fn lane_row<'a>(p: &ContactPair, b: &'a Bodies) -> Option<(noted4::Kind, noted4::Lane<'a>)> {
    let Other::Particle(j) = p.b else {
        return None;
    };
    let (i, j) = (p.a as usize, j as usize);
    let (kind, pa, pb, corner, a_corner) = noted4::lane_kind(&b.shape[i], &b.shape[j], p.hint)?;
    Some((
        kind,
        noted4::Lane {
            a: pa,
            b: pb,
            pa: b.state[i].pos,
            rot_a: b.rot[i],
            pb: b.state[j].pos,
            rot_b: b.rot[j],
            corner,
            a_corner,
        },
    ))
}
