//! The separating-axis test: penetration depths along face normals by a
//! rotating-calipers walk, and the choice of the contact axis.
use glam::DVec2;

use super::{CONTACT_HYSTERESIS, HYSTERESIS_ABS, PREV_NORMAL_MIN_COS};

/// The contact axis of two polygons in a's frame, chosen by the
/// separating-axis test.
pub(super) struct Axis {
    /// Candidate c < n: face c of a; c ≥ n: face c − n of b.
    pub(super) best: usize,
    /// Unit normal of the axis, from a to b (a's face normal, or b's
    /// negated).
    pub(super) normal: DVec2,
    /// Penetration depth along the axis.
    pub(super) depth: f64,
    /// The shallowest depth over all axes.
    pub(super) dmin: f64,
}

/// The separating-axis test of `a` (vertices `av`, face normals `na`)
/// against `b` (vertices `wb`, face normals `nb`, both in a's frame):
/// `None` when some axis separates them (or they only touch), else the
/// shallowest axis, or the one closest to the previous normal `prev`
/// (world frame; `rot_a_inv` turns it into a's) while its depth stays
/// within the hysteresis margin (floor `HYSTERESIS_ABS × reach`). Ties go
/// to the faces of a.
#[inline(always)]
pub(super) fn separating_axis<const N: usize>(
    (av, na): (&[DVec2], &[DVec2]),
    (wb, nb): (&[DVec2], &[DVec2]),
    prev: Option<DVec2>,
    rot_a_inv: DVec2,
    reach: f64,
) -> Option<Axis> {
    let (n, m) = (av.len(), wb.len());
    let mut da = [0.0; N];
    let mut db = [0.0; N];
    if !face_depths(av, na, wb, &mut da) || !face_depths(wb, nb, av, &mut db) {
        return None;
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
        return None;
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
            && depth_of(kept) <= dmin * (1.0 + CONTACT_HYSTERESIS) + HYSTERESIS_ABS * reach
        {
            best = kept;
        }
    }
    Some(Axis {
        best,
        normal: normal_of(best),
        depth: depth_of(best),
        dmin,
    })
}

/// Penetration depth of `other` into `reference` along every outward face
/// normal of `reference`: `depth[i] = max_ref(n_i·x) − min_other(n_i·x)`.
/// Rotating-calipers walk, O(n + m). Returns false as soon as some depth is
/// negative (a separating axis).
pub(super) fn face_depths(
    reference: &[DVec2],
    normals: &[DVec2],
    other: &[DVec2],
    depth: &mut [f64],
) -> bool {
    let m = other.len();
    let n0 = normals[0];
    let mut j = 0;
    let mut fj = n0.dot(other[0]);
    for (k, w) in other.iter().enumerate().skip(1) {
        let f = n0.dot(*w);
        if f < fj {
            fj = f;
            j = k;
        }
    }
    for i in 0..reference.len() {
        let nrm = normals[i];
        fj = nrm.dot(other[j]);
        for _ in 0..m {
            let jn = if j + 1 == m { 0 } else { j + 1 };
            let f = nrm.dot(other[jn]);
            if f < fj {
                j = jn;
                fj = f;
            } else {
                break;
            }
        }
        let d = nrm.dot(reference[i]) - fj;
        if d < 0.0 {
            return false;
        }
        depth[i] = d;
    }
    true
}

/// The face whose outward normal looks most towards `dir` (the first one on
/// ties): when the bodies are apart, clipping by it usually empties the
/// other body at once.
#[inline(always)]
pub(super) fn facing_face(lines: &[(DVec2, f64)], dir: DVec2) -> usize {
    let (mut start, mut best) = (0, f64::NEG_INFINITY);
    for (i, (nrm, _)) in lines.iter().enumerate() {
        let x = nrm.dot(dir);
        if x > best {
            start = i;
            best = x;
        }
    }
    start
}
