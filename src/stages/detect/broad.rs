//! Broad phase: a cell grid builds a Verlet list of candidate pairs whose
//! bounding circles are within `skin`; the list is kept until some body has
//! moved more than half the skin (or shapes/walls changed), so it is not
//! rebuilt every step.
//!
//! The list is sorted by pair, and a rebuild carries the contact entities
//! over with a linear merge of the old and new lists; all buffers are
//! reused, so neither stepping nor rebuilding allocates once warmed up.
use bevy_ecs::prelude::*;
use glam::DVec2;
use rayon::prelude::*;

use crate::model::{Bodies, Other, WallBodies};

/// A pair that may touch, with the contact entity while they do.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub a: u32,
    pub b: Other,
    pub contact: Option<Entity>,
}

/// The Verlet list and what it was built from.
#[derive(Resource, Debug, Default)]
pub struct BroadPhase {
    /// Extra distance (m) beyond touching at which pairs are listed.
    pub skin: f64,
    /// Candidate pairs, sorted by (a, b) (particle pairs of `a` before its wall pairs).
    pub candidates: Vec<Candidate>,
    /// Positions and wall centres when the list was built.
    pub(crate) built_pos: Vec<DVec2>,
    pub(crate) built_walls: Vec<DVec2>,
    pub(crate) built_bound: Vec<f64>,
    /// Force a rebuild (shapes changed, bodies added).
    pub dirty: bool,
    /// Largest squared particle displacement since the build, measured by
    /// `pack_bodies` while packing this step (taken by `detect_contacts`).
    pub(crate) packed_moved_sq: Option<f64>,
    pub rebuilds: u64,
    /// Separation certificates, kept when some body is a polygon
    /// (`certify`, set by the build), whose narrow phase is costly. A
    /// body's `travel` bounds how far any of its points has moved since the
    /// build: `pack_bodies` adds |Δx| + |Δy| + R|Δθ| each step (R its
    /// bounding radius; a turn by Δθ moves a point at most R|Δθ|), so it
    /// only grows, and the growth between two steps bounds the motion
    /// between them. When the narrow phase finds a candidate apart by a gap
    /// g, `apart_until` holds its two bodies' travels plus 0.9 g
    /// (`detect::CERTIFIED_SHARE`); while their travels sum to less, the two
    /// bodies have come less than 0.9 g closer, so the pair is still apart
    /// (by more than 0.1 g) and its narrow phase is skipped.
    /// 0: nothing known. One entry per body and per candidate (zeros for
    /// disk samples), reset by the build.
    pub(crate) certify: bool,
    /// Whether to keep separation certificates for polygon samples
    /// (`schedule.separation_certificates`; default true).
    pub certificates: bool,
    pub(crate) travel: Vec<f64>,
    pub(crate) apart_until: Vec<f64>,
    cells: Vec<u32>,
    cell_start: Vec<u32>,
    fill: Vec<u32>,
    order: Vec<u32>,
    /// Double buffer of the rebuild (reused, so rebuilds do not allocate).
    spare: Vec<Candidate>,
}

impl BroadPhase {
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            dirty: true,
            certificates: true,
            ..Default::default()
        }
    }

    /// Whether the list must be rebuilt: something moved more than half the
    /// skin (walls count with particles: worst case both approach). The
    /// particles are scanned in parallel on the current rayon pool, `per`
    /// at a time.
    pub fn needs_rebuild(&self, bodies: &Bodies, walls: &WallBodies, per: usize) -> bool {
        if self.stale(bodies, walls) {
            return true;
        }
        // In parallel chunks on the current pool (the maximum does not
        // depend on the order).
        let max_p_sq = bodies
            .state
            .par_chunks(per.max(1))
            .zip(self.built_pos.par_chunks(per.max(1)))
            .map(|(p, q)| {
                p.iter()
                    .zip(q)
                    .fold(0.0f64, |m, (p, q)| m.max(p.pos.distance_squared(*q)))
            })
            .reduce(|| 0.0, f64::max);
        self.needs_rebuild_moved(bodies, walls, max_p_sq)
    }

    /// Flagged dirty, or built for other bodies or walls than these.
    fn stale(&self, bodies: &Bodies, walls: &WallBodies) -> bool {
        self.dirty || self.built_pos.len() != bodies.len() || self.built_walls.len() != walls.len()
    }

    /// [`BroadPhase::needs_rebuild`] given the largest squared particle
    /// displacement since the build.
    pub(crate) fn needs_rebuild_moved(
        &self,
        bodies: &Bodies,
        walls: &WallBodies,
        max_p_sq: f64,
    ) -> bool {
        if self.stale(bodies, walls) {
            return true;
        }
        let mut max_w = 0.0f64;
        for (p, q) in walls.center.iter().zip(&self.built_walls) {
            max_w = max_w.max(p.distance_squared(*q));
        }
        let grew = bodies
            .bound
            .iter()
            .zip(&self.built_bound)
            .fold(false, |g, (b, q)| g | (b > q));
        if grew {
            return true;
        }
        let (dp, dw) = (max_p_sq.sqrt(), max_w.sqrt());
        2.0 * dp >= self.skin || dp + dw >= self.skin
    }

    /// Rebuild the list. Existing contact entities are carried over by
    /// pair with a linear merge of the old and new sorted lists; the
    /// entities of contacts whose pair is no longer listed are appended to
    /// `orphans` (in pair order) and must be removed.
    pub fn rebuild(&mut self, bodies: &Bodies, walls: &WallBodies, orphans: &mut Vec<Entity>) {
        self.rebuilds += 1;
        let mut out = std::mem::take(&mut self.spare);
        out.clear();
        self.build_pairs(bodies, walls, &mut out);
        let old = &self.candidates;
        let mut k = 0usize;
        for c in out.iter_mut() {
            let key = (c.a, c.b);
            while k < old.len() && (old[k].a, old[k].b) < key {
                orphans.extend(old[k].contact);
                k += 1;
            }
            if k < old.len() && (old[k].a, old[k].b) == key {
                c.contact = old[k].contact;
                k += 1;
            }
        }
        for o in &old[k..] {
            orphans.extend(o.contact);
        }
        self.spare = std::mem::replace(&mut self.candidates, out);
        self.built_pos.clear();
        self.built_pos.extend(bodies.state.iter().map(|st| st.pos));
        self.built_walls.clone_from(&walls.center);
        self.built_bound.clone_from(&bodies.bound);
        self.reset_certificates(bodies);
        self.dirty = false;
    }

    /// Start the separation certificates afresh for the current list:
    /// kept if enabled and some body is a polygon, no travel, nothing known.
    pub(crate) fn reset_certificates(&mut self, bodies: &Bodies) {
        self.certify = self.certificates && bodies.any_polygon;
        self.travel.clear();
        self.travel.resize(bodies.len(), 0.0);
        self.apart_until.clear();
        self.apart_until.resize(self.candidates.len(), 0.0);
    }

    /// Whether this list keeps separation certificates (set by the build).
    pub fn certifying(&self) -> bool {
        self.certify
    }

    /// How many candidate pairs hold a separation certificate that the
    /// bodies' travel has not used up: the next step skips their narrow
    /// phase (0 without `certify`).
    pub fn certified_apart(&self) -> usize {
        if !self.certify {
            return 0;
        }
        self.candidates
            .iter()
            .zip(&self.apart_until)
            .filter(|(c, until)| {
                let b = match c.b {
                    Other::Particle(j) => j as usize,
                    Other::Wall(_) => return false,
                };
                c.contact.is_none() && self.travel[c.a as usize] + self.travel[b] < **until
            })
            .count()
    }

    /// Index of the candidate for pair (a, b), if listed (binary search).
    pub fn find(&self, a: u32, b: Other) -> Option<usize> {
        self.candidates
            .binary_search_by(|c| (c.a, c.b).cmp(&(a, b)))
            .ok()
    }

    /// All candidate pairs, in (a, b) order: for each particle a, its
    /// particle partners j > a (ascending), then its walls (ascending).
    fn build_pairs(&mut self, bodies: &Bodies, walls: &WallBodies, out: &mut Vec<Candidate>) {
        let n = bodies.len();
        if n == 0 {
            return;
        }
        let max_b = bodies.bound.iter().copied().fold(0.0, f64::max);
        let cell = (2.0 * max_b + self.skin).max(1e-12);
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for st in &bodies.state {
            lo = lo.min(st.pos);
            hi = hi.max(st.pos);
        }
        // Never more than about 4 cells per body (sparse or runaway packings
        // would otherwise allocate a huge grid).
        let span = hi - lo;
        let max_cells = (4 * n).max(1024) as f64;
        let cell = cell.max((span.x.max(cell) * span.y.max(cell) / max_cells).sqrt());
        let nx = ((hi.x - lo.x) / cell).floor().clamp(0.0, 32767.0) as usize + 1;
        let ny = ((hi.y - lo.y) / cell).floor().clamp(0.0, 32767.0) as usize + 1;
        let inv_cell = 1.0 / cell;
        let cell_of = |p: DVec2| -> (usize, usize) {
            let ix = (((p.x - lo.x) * inv_cell) as usize).min(nx - 1);
            let iy = (((p.y - lo.y) * inv_cell) as usize).min(ny - 1);
            (ix, iy)
        };
        // Counting sort of bodies by cell.
        self.cells.clear();
        self.cells.extend(bodies.state.iter().map(|st| {
            let (ix, iy) = cell_of(st.pos);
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
        self.fill.clone_from(&self.cell_start);
        for (i, &c) in self.cells.iter().enumerate() {
            self.order[self.fill[c as usize] as usize] = i as u32;
            self.fill[c as usize] += 1;
        }
        let skin = self.skin;
        let nw = walls.len();
        for i in 0..n {
            let c0 = self.cells[i] as usize;
            let (ix, iy) = (c0 % nx, c0 / nx);
            let pi = bodies.pos(i);
            let bi = bodies.bound[i];
            let start = out.len();
            for jy in iy.saturating_sub(1)..=(iy + 1).min(ny - 1) {
                let row = jy * nx;
                let c_lo = row + ix.saturating_sub(1);
                let c_hi = row + (ix + 1).min(nx - 1);
                // The cells of one row are contiguous in `order`.
                let (k0, k1) = (self.cell_start[c_lo], self.cell_start[c_hi + 1]);
                for &j in &self.order[k0 as usize..k1 as usize] {
                    let j = j as usize;
                    if j <= i {
                        continue;
                    }
                    let reach = bi + bodies.bound[j] + skin;
                    if pi.distance_squared(bodies.pos(j)) < reach * reach {
                        out.push(Candidate {
                            a: i as u32,
                            b: Other::Particle(j as u32),
                            contact: None,
                        });
                    }
                }
            }
            // Deterministic order, independent of the grid: by b (few entries).
            out[start..].sort_unstable_by_key(|c| c.b);
            let reach = bi + skin;
            for w in 0..nw {
                let rel = pi - walls.center[w];
                let d = rel.dot(walls.normal[w]);
                let s = rel.dot(walls.tangent(w)).abs();
                if d < reach && d > -reach && s < walls.half_length[w] + reach {
                    out.push(Candidate {
                        a: i as u32,
                        b: Other::Wall(w as u32),
                        contact: None,
                    });
                }
            }
        }
    }
}
