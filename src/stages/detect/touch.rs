//! The new touches of `Detect`: the narrow phase of the Verlet list's
//! candidates without a contact, skipping those a separation certificate
//! keeps apart.

use super::{Candidate, narrow_phase};
use crate::core::prefetch::AHEAD;
use crate::model::*;
use crate::shape::ContactPoint;

/// The candidates `cands` (list positions `first..`) without a contact
/// that touch now, with their geometry, in `hits` (cleared first).
///
/// With `certs` (polygon samples), `until` are the candidates' separation
/// certificates ([`BroadPhase`](super::BroadPhase)'s `apart_until`): a pair whose bodies have
/// travelled less than its certificate allows is skipped, and a pair found
/// apart by a gap of at least [`MIN_CERTIFIED_GAP`] of the bodies' bounding
/// radii gets a new certificate.
pub(super) fn new_touches(
    cands: &[Candidate],
    until: &mut [f64],
    certs: Option<&[f64]>,
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    hits: &mut Vec<(u32, ContactPoint)>,
) {
    hits.clear();
    let mut cp = ContactPoint::NONE;
    let mut gap = 0.0;
    let Some(travel) = certs else {
        if b.prefetching() {
            touches::<true>(cands, first, b, w, hits);
        } else {
            touches::<false>(cands, first, b, w, hits);
        }
        return;
    };
    for_free(cands, |k| {
        // (The lists have one certificate per candidate: `detect_contacts`.)
        let (c, Some(until)) = (&cands[k], until.get_mut(k)) else {
            return;
        };
        let Other::Particle(j) = c.b else {
            if narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0) {
                hits.push(((first + k) as u32, cp));
            }
            return;
        };
        let (i, j) = (c.a as usize, j as usize);
        let moved = travel[i] + travel[j];
        if moved < *until {
            return;
        }
        gap = 0.0;
        if narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0) {
            hits.push(((first + k) as u32, cp));
        } else if gap >= MIN_CERTIFIED_GAP * (b.bound[i] + b.bound[j]) {
            *until = moved + CERTIFIED_SHARE * gap;
        }
    });
}

/// Call `f` with the index of every candidate of `cands` without a
/// contact, in order. The candidates are read 64 at a time into a mask of
/// the free ones, whose set bits are then visited: whether a candidate
/// has a contact is data (about half of a dense sample's candidates do),
/// and a branch on it per candidate was a third of a disk step's
/// mispredicted branches (callgrind); now one loop exit per 64 candidates
/// is.
#[inline(always)]
fn for_free(cands: &[Candidate], mut f: impl FnMut(usize)) {
    for (g, group) in cands.chunks(64).enumerate() {
        let mut free = 0u64;
        for (k, c) in group.iter().enumerate() {
            free |= u64::from(c.contact.is_none()) << k;
        }
        while free != 0 {
            let k = free.trailing_zeros() as usize;
            free &= free - 1;
            f(g * 64 + k);
        }
    }
}

/// [`new_touches`] without separation certificates (disk samples), asking
/// for the second body of the candidate [`AHEAD`] on when `HINT`
/// ([`Bodies::prefetching`]).
#[inline(always)]
fn touches<const HINT: bool>(
    cands: &[Candidate],
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    hits: &mut Vec<(u32, ContactPoint)>,
) {
    let mut cp = ContactPoint::NONE;
    let mut gap = 0.0;
    if HINT {
        // Large samples: every candidate asks for the body of the one
        // `AHEAD` on, so each free candidate's body is on its way when it
        // comes (the mask below would skip the asks of the busy ones).
        for (k, c) in cands.iter().enumerate() {
            if let Some(ahead) = cands.get(k + AHEAD) {
                b.prefetch_other(ahead.b);
            }
            if c.contact.is_none() && narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0)
            {
                hits.push(((first + k) as u32, cp));
            }
        }
        return;
    }
    for_free(cands, |k| {
        let c = &cands[k];
        if narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0) {
            hits.push(((first + k) as u32, cp));
        }
    });
}

/// The smallest gap, relative to the sum of the two bounding radii, for
/// which a pair found apart gets a separation certificate.
pub const MIN_CERTIFIED_GAP: f64 = 1e-6;

/// The share of its gap a certified pair may close before its narrow phase
/// runs again. The pair is then still apart by (1 − this) of the gap,
/// ≥ 1e-7 of the bounding radii: far above the narrow phase's round-off
/// (≈ 1e-15 of them), so the narrow phase would find it apart too, and
/// skipping it changes nothing.
pub const CERTIFIED_SHARE: f64 = 0.9;
