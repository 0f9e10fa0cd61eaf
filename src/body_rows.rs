//! Each body's rows of the contact table (a compressed sparse row index),
//! so that the contact forces can be summed per body in parallel while
//! keeping the serial sum's order — and so its bits.
//!
//! The serial scatter walks the table once and adds each row's force to its
//! two bodies; per body the terms arrive in row order. [`BodyRows`] lists,
//! for every body, its rows in that same order, so a gather over bodies
//! (any number of threads) adds the same terms in the same order. The index
//! is rebuilt only when the table's pairs change (spawned, despawned or
//! moved contacts); it checks this itself against the pairs it was built
//! from.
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

/// Bodies per parallel task of the gather.
const BODY_CHUNK: usize = 1024;

/// Rows per parallel task of the validity check.
const ROW_CHUNK: usize = 8192;

/// The per-body contact rows of a contact table.
#[derive(Default, Debug)]
pub struct BodyRows {
    /// The `(a, b)` of each row when the index was built.
    keys: Vec<(u32, Other)>,
    /// Body `i`'s entries are `entries[start[i]..start[i + 1]]`.
    start: Vec<u32>,
    /// `row << 1 | side`: side 0 = the body is `a`, 1 = it is `b`.
    entries: Vec<u32>,
    /// Rows whose `b` is a wall, in table order.
    wall_rows: Vec<u32>,
    /// How many times the index was built (diagnostics).
    pub builds: u64,
}

impl BodyRows {
    /// Is the index still that of `pairs` (the table's rows, in order) for
    /// `bodies` bodies? Compared in parallel chunks.
    pub fn matches(&self, pairs: &[ContactPair], bodies: usize) -> bool {
        self.keys.len() == pairs.len()
            && self.start.len() == bodies + 1
            && self
                .keys
                .par_chunks(ROW_CHUNK)
                .zip(pairs.par_chunks(ROW_CHUNK))
                .all(|(k, p)| k.iter().zip(p).all(|(k, p)| *k == (p.a, p.b)))
    }

    /// Build the index of `pairs` for `bodies` bodies (a counting sort by
    /// body; the rows stay in table order within each body).
    pub fn build(&mut self, pairs: &[ContactPair], bodies: usize) {
        self.builds += 1;
        self.keys.clear();
        self.keys.extend(pairs.iter().map(|p| (p.a, p.b)));
        self.wall_rows.clear();
        self.start.clear();
        self.start.resize(bodies + 1, 0);
        for p in pairs {
            self.start[p.a as usize + 1] += 1;
            if let Other::Particle(j) = p.b {
                self.start[j as usize + 1] += 1;
            }
        }
        for i in 0..bodies {
            self.start[i + 1] += self.start[i];
        }
        self.entries.clear();
        self.entries.resize(self.start[bodies] as usize, 0);
        let mut cursor = self.start[..bodies].to_vec();
        for (row, p) in pairs.iter().enumerate() {
            let row = row as u32;
            let a = p.a as usize;
            self.entries[cursor[a] as usize] = row << 1;
            cursor[a] += 1;
            match p.b {
                Other::Particle(j) => {
                    let j = j as usize;
                    self.entries[cursor[j] as usize] = row << 1 | 1;
                    cursor[j] += 1;
                }
                Other::Wall(_) => self.wall_rows.push(row),
            }
        }
    }

    /// Sum the rows' loads per body into `force` and `torque` (overwritten),
    /// in parallel chunks of bodies; the same numbers as the serial scatter.
    pub fn gather(&self, loads: &[RowLoad], force: &mut [DVec2], torque: &mut [f64]) {
        force
            .par_chunks_mut(BODY_CHUNK)
            .zip(torque.par_chunks_mut(BODY_CHUNK))
            .enumerate()
            .for_each(|(c, (force, torque))| {
                let i0 = c * BODY_CHUNK;
                for (k, (f, t)) in force.iter_mut().zip(torque).enumerate() {
                    let i = i0 + k;
                    let (s, e) = (self.start[i] as usize, self.start[i + 1] as usize);
                    let (mut fi, mut ti) = (DVec2::ZERO, 0.0);
                    for &entry in &self.entries[s..e] {
                        let l = &loads[(entry >> 1) as usize];
                        if entry & 1 == 0 {
                            fi -= l.force;
                            ti += l.torque_a;
                        } else {
                            fi += l.force;
                            ti += l.torque_b;
                        }
                    }
                    *f = fi;
                    *t = ti;
                }
            });
    }

    /// The rows whose second body is a wall, in table order.
    pub fn wall_rows(&self) -> &[u32] {
        &self.wall_rows
    }
}
