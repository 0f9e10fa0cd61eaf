//! Broad phase: a cell grid builds a Verlet list of candidate pairs whose
//! bounding circles are within `skin`; the list is kept until some body has
//! moved more than half the skin (or shapes/walls changed), so it is not
//! rebuilt every step.
use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::model::{Bodies, Other, WallBodies};

/// A pair that may touch, with the contact entity while they do.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub a: u32,
    pub b: Other,
    pub contact: Option<Entity>,
    /// Last contact normal (for polygon narrow-phase hysteresis).
    pub prev_normal: Option<DVec2>,
}

/// The Verlet list and what it was built from.
#[derive(Resource, Debug, Default)]
pub struct BroadPhase {
    /// Extra distance (m) beyond touching at which pairs are listed.
    pub skin: f64,
    pub candidates: Vec<Candidate>,
    /// Positions and wall centres when the list was built.
    built_pos: Vec<DVec2>,
    built_walls: Vec<DVec2>,
    built_bound: Vec<f64>,
    /// Force a rebuild (shapes changed, bodies added).
    pub dirty: bool,
    pub rebuilds: u64,
    cells: Vec<u32>,
    cell_start: Vec<u32>,
    order: Vec<u32>,
}

impl BroadPhase {
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            dirty: true,
            ..Default::default()
        }
    }

    /// Whether the list must be rebuilt: something moved more than half the
    /// skin (walls count with particles: worst case both approach).
    pub fn needs_rebuild(&self, bodies: &Bodies, walls: &WallBodies) -> bool {
        if self.dirty
            || self.built_pos.len() != bodies.len()
            || self.built_walls.len() != walls.len()
        {
            return true;
        }
        let mut max_p = 0.0f64;
        for (p, q) in bodies.pos.iter().zip(&self.built_pos) {
            max_p = max_p.max(p.distance_squared(*q));
        }
        let mut max_w = 0.0f64;
        for (p, q) in walls.center.iter().zip(&self.built_walls) {
            max_w = max_w.max(p.distance_squared(*q));
        }
        for (b, q) in bodies.bound.iter().zip(&self.built_bound) {
            if b > q {
                return true;
            }
        }
        let (dp, dw) = (max_p.sqrt(), max_w.sqrt());
        2.0 * dp >= self.skin || dp + dw >= self.skin
    }

    /// Rebuild the list; existing contacts are carried over by pair.
    pub fn rebuild(&mut self, bodies: &Bodies, walls: &WallBodies) -> Vec<Entity> {
        self.rebuilds += 1;
        let old: HashMap<(u32, Other), (Entity, Option<DVec2>)> = self
            .candidates
            .iter()
            .filter_map(|c| c.contact.map(|e| ((c.a, c.b), (e, c.prev_normal))))
            .collect();
        let mut out = Vec::with_capacity(self.candidates.len().max(bodies.len() * 4));
        self.grid_pairs(bodies, &mut out);
        self.wall_pairs(bodies, walls, &mut out);
        let mut kept = 0usize;
        for c in out.iter_mut() {
            if let Some((e, n)) = old.get(&(c.a, c.b)) {
                c.contact = Some(*e);
                c.prev_normal = *n;
                kept += 1;
            }
        }
        // Contacts whose pair is no longer listed must be removed.
        let mut orphans = Vec::new();
        if kept != old.len() {
            let listed: std::collections::HashSet<(u32, Other)> =
                out.iter().map(|c| (c.a, c.b)).collect();
            for (k, (e, _)) in &old {
                if !listed.contains(k) {
                    orphans.push(*e);
                }
            }
            orphans.sort();
        }
        self.candidates = out;
        self.built_pos.clone_from(&bodies.pos);
        self.built_walls.clone_from(&walls.center);
        self.built_bound.clone_from(&bodies.bound);
        self.dirty = false;
        orphans
    }

    fn grid_pairs(&mut self, bodies: &Bodies, out: &mut Vec<Candidate>) {
        let n = bodies.len();
        if n == 0 {
            return;
        }
        let max_b = bodies.bound.iter().copied().fold(0.0, f64::max);
        let cell = (2.0 * max_b + self.skin).max(1e-12);
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in &bodies.pos {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let nx = (((hi.x - lo.x) / cell).floor() as usize + 1).min(1 << 15);
        let ny = (((hi.y - lo.y) / cell).floor() as usize + 1).min(1 << 15);
        let cell_of = |p: DVec2| -> (usize, usize) {
            let ix = (((p.x - lo.x) / cell) as usize).min(nx - 1);
            let iy = (((p.y - lo.y) / cell) as usize).min(ny - 1);
            (ix, iy)
        };
        // Counting sort of bodies by cell.
        self.cells.clear();
        self.cells.extend(bodies.pos.iter().map(|p| {
            let (ix, iy) = cell_of(*p);
            (iy * nx + ix) as u32
        }));
        self.cell_start.clear();
        self.cell_start.resize(nx * ny + 1, 0);
        for &c in &self.cells {
            self.cell_start[c as usize + 1] += 1;
        }
        for i in 0..nx * ny {
            self.cell_start[i + 1] += self.cell_start[i];
        }
        self.order.clear();
        self.order.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cells.iter().enumerate() {
            self.order[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        let skin = self.skin;
        for i in 0..n {
            let (ix, iy) = cell_of(bodies.pos[i]);
            let pi = bodies.pos[i];
            let bi = bodies.bound[i];
            for jy in iy.saturating_sub(1)..=(iy + 1).min(ny - 1) {
                for jx in ix.saturating_sub(1)..=(ix + 1).min(nx - 1) {
                    let c = jy * nx + jx;
                    for k in self.cell_start[c]..self.cell_start[c + 1] {
                        let j = self.order[k as usize] as usize;
                        if j <= i {
                            continue;
                        }
                        let reach = bi + bodies.bound[j] + skin;
                        if pi.distance_squared(bodies.pos[j]) < reach * reach {
                            out.push(Candidate {
                                a: i as u32,
                                b: Other::Particle(j as u32),
                                contact: None,
                                prev_normal: None,
                            });
                        }
                    }
                }
            }
        }
        // Deterministic order, independent of the grid: by (a, b).
        out.sort_unstable_by_key(|c| (c.a, c.b));
    }

    fn wall_pairs(&self, bodies: &Bodies, walls: &WallBodies, out: &mut Vec<Candidate>) {
        for w in 0..walls.len() {
            let c = walls.center[w];
            let nrm = walls.normal[w];
            let t = walls.tangent(w);
            let h = walls.half_length[w];
            for i in 0..bodies.len() {
                let rel = bodies.pos[i] - c;
                let reach = bodies.bound[i] + self.skin;
                let d = rel.dot(nrm);
                let s = rel.dot(t).abs();
                if d < reach && d > -reach && s < h + reach {
                    out.push(Candidate {
                        a: i as u32,
                        b: Other::Wall(w as u32),
                        contact: None,
                        prev_normal: None,
                    });
                }
            }
        }
    }
}
