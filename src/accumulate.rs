//! Summing the contact table's forces per body, in table order, on any
//! number of threads with the same bits.
//!
//! The serial sum walks the table once and adds each row's force to its two
//! bodies; per body the terms arrive in row order. In parallel, each task
//! owns a range of body indices and walks the *whole* table, adding only to
//! the bodies it owns: per body the same terms arrive in the same order, so
//! the sums are bit-identical whatever the number of tasks. Each task reads
//! the table (streamed, cheap) and does its share of the scattered
//! read-modify-writes (the expensive part). A gather through a per-body
//! index of rows (CSR) was tried first: with its random reads of the rows
//! it took ≈ 60 µs per step on 2 676 disks and 2 threads, against ≈ 21 µs
//! for the serial sum (systems_docs/performance.md, session 4). With the
//! particles in cell order the body ranges are slabs of the sample, and a
//! task reads the loads of the other task's rows only for the contacts
//! across the slab boundary (session 5: with file-order particles, two
//! ranges lost to one task on 2 676 disks, since every row crossed over).
use glam::DVec2;
use rayon::prelude::*;

use crate::model::{ContactPair, Other};

/// What one contact row adds to its bodies: the force on `b` (−force on
/// `a`), the torques on `a` and `b`, and the normal stiffness (walls' servo).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RowLoad {
    pub force: DVec2,
    pub torque_a: f64,
    pub torque_b: f64,
    pub stiffness: f64,
}

/// Add the rows' loads to `force` and `torque` (one entry per body), in
/// table order per body; tasks on the current rayon pool, each owning a
/// range of `per` bodies (the ranges of the other per-particle passes,
/// [`crate::schedule::Workers::particles_per_task`]). Wall rows add to
/// their particle only.
pub fn add_per_body(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    force: &mut [DVec2],
    torque: &mut [f64],
    per: usize,
) {
    let per = per.max(1);
    force
        .par_chunks_mut(per)
        .zip(torque.par_chunks_mut(per))
        .enumerate()
        .for_each(|(k, (force, torque))| {
            add_range(pairs, loads, k * per, force, torque);
        });
}

/// The bodies `lo..lo + force.len()` of [`add_per_body`].
fn add_range(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    lo: usize,
    force: &mut [DVec2],
    torque: &mut [f64],
) {
    let len = force.len();
    let local = |i: u32| (i as usize).wrapping_sub(lo);
    for (p, l) in pairs.iter().zip(loads) {
        let a = local(p.a);
        if a < len {
            force[a] -= l.force;
            torque[a] += l.torque_a;
        }
        if let Other::Particle(j) = p.b {
            let j = local(j);
            if j < len {
                force[j] += l.force;
                torque[j] += l.torque_b;
            }
        }
    }
}
