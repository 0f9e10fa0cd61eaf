//! Summing the contact table's forces per body, in table order, on any
//! number of threads with the same bits.
//!
//! The serial sum walks the table once and adds each row's force to its two
//! bodies; per body the terms arrive in row order. In parallel, each task
//! owns a range of body indices and adds, in row order, every row touching
//! its bodies: per body the same terms arrive in the same order, so the
//! sums are bit-identical whatever the number of tasks. A task finds those
//! rows without reading the whole table: the table is cut into one row
//! range per task, and a first pass lists, per range, the rows touching
//! another task's bodies ([`add_per_body`]). A gather through a per-body
//! index of rows (CSR) was tried first: with its random reads of the rows
//! it took ≈ 60 µs per step on 2 676 disks and 2 threads, against ≈ 21 µs
//! for the serial sum (systems_docs/performance.md). Each task walking the
//! whole table and adding only to its own bodies came next: every task
//! then streamed the rows the other cores had just written, and the sum
//! took as long on 2 threads as on 1. With the particles in cell order the
//! body ranges are slabs of the sample, and the rows of a range are mostly
//! the contacts of one slab; only those across a slab boundary are read by
//! two tasks.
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
///
/// With several tasks the table is cut into as many row ranges, range `t`
/// mostly the contacts of body range `t` (cell order), and summed in two
/// passes: first each task lists the rows of its row range that touch
/// another task's bodies ([`route_rows`]); then each task adds, in row
/// order, the listed rows of the ranges before its own, every row of its
/// own range, and the listed rows of the ranges after it. Each task reads
/// its own rows (which its core just wrote in the law's pass) and only the
/// few rows across the slab boundaries of the others, instead of the whole
/// table.
#[allow(clippy::too_many_arguments)]
pub fn add_per_body(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    force: &mut [DVec2],
    torque: &mut [f64],
    per: usize,
    zero: bool,
    scratch: &mut WallRows,
    particle_loads: Option<&mut [Load]>,
) {
    let per = per.max(1);
    let tasks = force.len().div_ceil(per);
    if let Some(pl) = &particle_loads {
        assert_eq!(pl.len(), force.len(), "one Load per body");
    }
    let rows_per = pairs.len().div_ceil(tasks.max(1)).max(1);
    let range = |t: usize| (t * rows_per).min(pairs.len())..((t + 1) * rows_per).min(pairs.len());
    if tasks > 1 {
        route_rows(pairs, per, tasks, rows_per, scratch);
    } else {
        scratch.routed.resize_with(tasks * tasks, Vec::new);
        scratch.walls_per_range.resize_with(tasks, Vec::new);
    }
    let (routed, walls_per_range) = (&scratch.routed, &mut scratch.walls_per_range);
    let one = tasks == 1;
    let task = |k: usize, force: &mut [DVec2], torque: &mut [f64], walls: &mut Vec<u32>| {
        if zero {
            force.fill(DVec2::ZERO);
            torque.fill(0.0);
        }
        let lo = k * per;
        if one {
            walls.clear();
        }
        for t in 0..tasks {
            if t == k {
                let r = range(t);
                let walls = one.then_some(&mut *walls);
                add_range(
                    &pairs[r.clone()],
                    &loads[r.clone()],
                    r.start,
                    lo,
                    force,
                    torque,
                    walls,
                );
            } else {
                add_listed(pairs, loads, &routed[t * tasks + k], lo, force, torque);
            }
        }
    };
    let sums = force
        .par_chunks_mut(per)
        .zip(torque.par_chunks_mut(per))
        .zip(walls_per_range.par_iter_mut());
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
    // Each range's wall rows ascend, and the ranges follow each other.
    scratch.rows.clear();
    for t in &scratch.walls_per_range[..tasks] {
        scratch.rows.extend_from_slice(t);
    }
}

/// The first pass of [`add_per_body`] on `tasks` tasks: for each row range
/// `t` (`rows_per` rows) and each other task `k`, the rows of range `t`
/// touching a body of `k` (bodies `k·per..`), ascending, into
/// `routed[t·tasks + k]`; and the wall rows of range `t` into
/// `walls_per_range[t]`.
fn route_rows(pairs: &[ContactPair], per: usize, tasks: usize, rows_per: usize, s: &mut WallRows) {
    s.routed.resize_with(tasks * tasks, Vec::new);
    s.walls_per_range.resize_with(tasks, Vec::new);
    let owner = |i: u32| (i as usize / per).min(tasks - 1);
    s.routed[..tasks * tasks]
        .par_chunks_mut(tasks)
        .zip(s.walls_per_range[..tasks].par_iter_mut())
        .enumerate()
        .for_each(|(t, (out, walls))| {
            out.iter_mut().for_each(Vec::clear);
            walls.clear();
            let r0 = (t * rows_per).min(pairs.len());
            let r1 = ((t + 1) * rows_per).min(pairs.len());
            for (row, p) in (r0..).zip(&pairs[r0..r1]) {
                let oa = owner(p.a);
                if oa != t {
                    out[oa].push(row as u32);
                }
                match p.b {
                    Other::Particle(j) => {
                        let ob = owner(j);
                        if ob != t && ob != oa {
                            out[ob].push(row as u32);
                        }
                    }
                    Other::Wall(_) => walls.push(row as u32),
                }
            }
        });
}

/// The buffers of [`add_per_body`] (reused from step to step): the wall
/// rows it found, and its routing lists.
#[derive(Default, Debug)]
pub struct WallRows {
    /// Per row range, its wall rows.
    walls_per_range: Vec<Vec<u32>>,
    /// Per row range `t` and task `k` (`t·tasks + k`), the rows of `t`
    /// touching a body of `k`.
    routed: Vec<Vec<u32>>,
    /// Rows of the table whose `b` is a wall, ascending.
    pub rows: Vec<u32>,
}

/// The listed `rows` of the table, added to the bodies `lo..lo +
/// force.len()` they touch.
fn add_listed(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    rows: &[u32],
    lo: usize,
    force: &mut [DVec2],
    torque: &mut [f64],
) {
    let len = force.len();
    let local = |i: u32| (i as usize).wrapping_sub(lo);
    for &row in rows {
        let (p, l) = (&pairs[row as usize], &loads[row as usize]);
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

/// The rows `pairs`/`loads` (table rows `row0..`), added to the bodies
/// `lo..lo + force.len()` they touch; with `walls`, the wall rows noted.
fn add_range(
    pairs: &[ContactPair],
    loads: &[RowLoad],
    row0: usize,
    lo: usize,
    force: &mut [DVec2],
    torque: &mut [f64],
    mut walls: Option<&mut Vec<u32>>,
) {
    let len = force.len();
    let local = |i: u32| (i as usize).wrapping_sub(lo);
    for (row, (p, l)) in (row0..).zip(pairs.iter().zip(loads)) {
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
                if let Some(w) = walls.as_deref_mut() {
                    w.push(row as u32);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scrambled table of `rows` contacts among `n` bodies (every fifth
    /// row a wall row), with loads of every magnitude so that a change of
    /// order shows in the bits.
    fn table(n: u32, rows: usize) -> (Vec<ContactPair>, Vec<RowLoad>) {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut pairs = Vec::new();
        let mut loads = Vec::new();
        for r in 0..rows {
            let a = (next() % n as u64) as u32;
            let b = if r % 5 == 4 {
                Other::Wall((next() % 4) as u32)
            } else {
                Other::Particle((a + 1 + (next() % 40) as u32).min(n - 1))
            };
            pairs.push(ContactPair {
                a,
                b,
                law: 0,
                hint: 0,
            });
            let f = |v: u64| (v % 1_000_003) as f64 * 10f64.powi((v % 19) as i32 - 9);
            loads.push(RowLoad {
                force: DVec2::new(f(next()), -f(next())),
                torque_a: f(next()),
                torque_b: -f(next()),
            });
        }
        (pairs, loads)
    }

    fn sums(
        pairs: &[ContactPair],
        loads: &[RowLoad],
        n: usize,
        per: usize,
    ) -> (Vec<u64>, Vec<u32>) {
        let mut force = vec![DVec2::splat(1.0); n];
        let mut torque = vec![1.0; n];
        let mut scratch = WallRows::default();
        let mut pl = vec![Load::default(); n];
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        for _ in 0..2 {
            pool.install(|| {
                add_per_body(
                    pairs,
                    loads,
                    &mut force,
                    &mut torque,
                    per,
                    true,
                    &mut scratch,
                    Some(&mut pl),
                )
            });
        }
        let bits = pl
            .iter()
            .flat_map(|l| [l.force.x.to_bits(), l.force.y.to_bits(), l.torque.to_bits()])
            .collect();
        (bits, scratch.rows.clone())
    }

    #[test]
    fn any_number_of_body_ranges_gives_the_serial_bits() {
        let n = 300;
        let (pairs, loads) = table(n as u32, 2000);
        let serial = sums(&pairs, &loads, n, n);
        let walls: Vec<u32> = (0..2000).filter(|r| r % 5 == 4).collect();
        assert_eq!(serial.1, walls);
        for per in [1, 7, 64, 100, 150, 299] {
            assert!(
                sums(&pairs, &loads, n, per) == serial,
                "{per} bodies per task"
            );
        }
        let (few, few_loads) = (&pairs[..3], &loads[..3]);
        assert!(sums(few, few_loads, n, 64) == sums(few, few_loads, n, n));
    }
}
