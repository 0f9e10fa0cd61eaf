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
//! for the serial sum (systems_docs/performance.md). With the
//! particles in cell order the body ranges are slabs of the sample, and a
//! task reads the loads of the other task's rows only for the contacts
//! across the slab boundary (with file-order particles, two
//! ranges lost to one task on 2 676 disks, since every row crossed over).
use glam::DVec2;
use rayon::prelude::*;

use crate::model::{ContactPair, Load, Other};

/// What one contact row adds to its bodies: the force on `b` (−force on
/// `a`) and the torques on `a` and `b`: 32 bytes, two rows per cache line
/// (the walls' servo reads the normal stiffness from `ContactForce`).
/// A component of every contact (required by `ContactPair`), written by
/// the law each step and summed per body here.
#[derive(bevy_ecs::component::Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct RowLoad {
    pub force: DVec2,
    pub torque_a: f64,
    pub torque_b: f64,
}

/// Add the rows' loads to `force` and `torque` (one entry per body), in
/// table order per body; tasks on the current rayon pool, each owning a
/// range of `per` bodies (the ranges of the other per-particle passes,
/// [`crate::core::Workers::particles_per_task`]). With `zero`, each
/// task first clears its own range (so no other core writes it). Wall rows
/// add to their particle only; their row numbers are returned in
/// `wall_rows` (ascending), for the walls' sums in table order. With
/// `particle_loads` (one per body, in body order), each task then adds its
/// bodies' sums to their `Load` as well (the last table's call), so no
/// separate pass over the bodies is needed.
#[allow(clippy::too_many_arguments)]
pub fn add_per_body(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    force: &mut [DVec2],
    torque: &mut [f64],
    per: usize,
    zero: bool,
    wall_rows: &mut WallRows,
    particle_loads: Option<&mut [Load]>,
) {
    let per = per.max(1);
    let tasks = force.len().div_ceil(per);
    if let Some(pl) = &particle_loads {
        assert_eq!(pl.len(), force.len(), "one Load per body");
    }
    wall_rows.per_task.resize_with(tasks, Vec::new);
    let task = |k: usize, force: &mut [DVec2], torque: &mut [f64], walls: &mut Vec<u32>| {
        if zero {
            force.fill(DVec2::ZERO);
            torque.fill(0.0);
        }
        walls.clear();
        add_range(pairs, loads, k * per, force, torque, walls);
    };
    let sums = force
        .par_chunks_mut(per)
        .zip(torque.par_chunks_mut(per))
        .zip(wall_rows.per_task.par_iter_mut());
    match particle_loads {
        Some(pl) => sums.zip(pl.par_chunks_mut(per)).enumerate().for_each(
            |(k, (((force, torque), walls), pl))| {
                task(k, force, torque, walls);
                for ((l, f), t) in pl.iter_mut().zip(&*force).zip(&*torque) {
                    l.force += *f;
                    l.torque += *t;
                }
            },
        ),
        None => sums
            .enumerate()
            .for_each(|(k, ((force, torque), walls))| task(k, force, torque, walls)),
    }
    wall_rows.rows.clear();
    for t in &wall_rows.per_task[..tasks] {
        wall_rows.rows.extend_from_slice(t);
    }
    // Each task's rows ascend; the tasks' lists interleave.
    if tasks > 1 {
        wall_rows.rows.sort_unstable();
    }
}

/// The wall rows found by [`add_per_body`] (buffers reused from step to step).
#[derive(Default, Debug)]
pub struct WallRows {
    per_task: Vec<Vec<u32>>,
    /// Rows of the table whose `b` is a wall, ascending.
    pub rows: Vec<u32>,
}

/// The bodies `lo..lo + force.len()` of [`add_per_body`].
fn add_range(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    lo: usize,
    force: &mut [DVec2],
    torque: &mut [f64],
    walls: &mut Vec<u32>,
) {
    let len = force.len();
    let local = |i: u32| (i as usize).wrapping_sub(lo);
    for (row, (p, l)) in pairs.iter().zip(loads).enumerate() {
        let a = local(p.a);
        if a < len {
            force[a] -= l.force;
            torque[a] += l.torque_a;
        }
        match p.b {
            Other::Particle(j) => {
                let j = local(j);
                if j < len {
                    force[j] += l.force;
                    torque[j] += l.torque_b;
                }
            }
            Other::Wall(_) => {
                if a < len {
                    walls.push(row as u32);
                }
            }
        }
    }
}
