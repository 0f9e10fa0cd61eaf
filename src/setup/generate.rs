//! Sample generation by radius expansion: the particle count follows from
//! the target porosity and the species' mass fractions; particles are placed
//! without overlap at reduced size (random sequential addition on a grid),
//! then grown back to full size in small increments while the walls are
//! fixed and friction is off (PFC's radius expansion).
use glam::DVec2;

use crate::model::Materials;
use crate::protocol::rng::Rng;
use crate::scene::GenerateSpec;
use crate::scene::shape_of;
use crate::setup::build::NewParticle;
use crate::shape::Shape;

use super::error::SetupError;

/// Most particles a scene may generate.
pub const MAX_GENERATED: usize = 1_000_000;

/// Number of particles per species for the box area and porosity:
/// solid area A_s = (1 − n)·W·H, species mass fraction f_i, particle area
/// a_i and density ρ_i: N_i = f_i·M/(ρ_i·a_i) with M = A_s / Σ(f_i/ρ_i).
pub fn species_counts(
    g: &GenerateSpec,
    materials: &Materials,
    area: f64,
) -> Result<Vec<usize>, SetupError> {
    let solid = (1.0 - g.porosity) * area;
    let mut dens = Vec::new();
    for s in &g.species {
        let m = materials
            .index_of(&s.material)
            .ok_or_else(|| SetupError::UnknownMaterial {
                field: None,
                name: s.material.clone(),
            })?;
        dens.push(materials.list[m as usize].density);
    }
    let inv: f64 = g
        .species
        .iter()
        .zip(&dens)
        .map(|(s, d)| s.mass_fraction / d)
        .sum();
    let mass = solid / inv;
    g.species
        .iter()
        .zip(&dens)
        .map(|(s, d)| {
            let a = shape_of(&s.shape)?.area();
            Ok((s.mass_fraction * mass / (d * a)).round() as usize)
        })
        .collect()
}

/// Place the particles (full-size shapes, positions chosen so that the
/// particles at `initial_scale` do not overlap each other or the walls).
/// Size classes follow species order sorted by size (0 = smallest).
pub fn place(
    g: &GenerateSpec,
    materials: &Materials,
    w: f64,
    h: f64,
    seed: u64,
) -> Result<Vec<NewParticle>, SetupError> {
    let counts = species_counts(g, materials, w * h)?;
    let total: usize = counts.iter().sum();
    if total > MAX_GENERATED {
        return Err(SetupError::TooManyParticles {
            width: w,
            height: h,
            porosity: g.porosity,
            count: total,
            limit: MAX_GENERATED,
        });
    }
    if total == 0 {
        return Err(SetupError::NoParticles);
    }
    let mut shapes = Vec::new();
    for s in &g.species {
        shapes.push(shape_of(&s.shape)?);
    }
    let (order, class) = size_classes(&shapes);
    let mut rng = Rng::new(seed);
    // Biggest first: random sequential addition is easier that way.
    let rmax = shapes
        .iter()
        .map(|s| s.bounding_radius())
        .fold(0.0, f64::max)
        * g.initial_scale;
    let mut room = Room::new(w, h, rmax, total);
    for &i in order.iter().rev() {
        let r = shapes[i].bounding_radius() * g.initial_scale;
        let mat = materials.index_of(&g.species[i].material).unwrap_or(0);
        for _ in 0..counts[i] {
            let Some(p) = room.find(&mut rng, r) else {
                return Err(SetupError::CannotPlace {
                    count: counts.iter().sum::<usize>(),
                    initial_scale: g.initial_scale,
                });
            };
            let angle = if g.random_orientation {
                rng.next_f64() * std::f64::consts::TAU
            } else {
                0.0
            };
            room.out.push(NewParticle {
                shape: shapes[i].clone(),
                pos: p,
                angle,
                velocity: DVec2::ZERO,
                spin: 0.0,
                material: mat,
                size_class: class[i],
            });
        }
    }
    let mut out = room.out;
    sort_by_cell(&mut out, 2.0 * rmax / g.initial_scale);
    Ok(out)
}

/// The species in order of bounding radius, and each species' size class
/// (its rank in that order).
fn size_classes(shapes: &[Shape]) -> (Vec<usize>, Vec<u8>) {
    let mut order: Vec<usize> = (0..shapes.len()).collect();
    order.sort_by(|&a, &b| {
        shapes[a]
            .bounding_radius()
            .total_cmp(&shapes[b].bounding_radius())
    });
    let mut class = vec![0u8; shapes.len()];
    for (rank, &i) in order.iter().enumerate() {
        class[i] = rank as u8;
    }
    (order, class)
}

/// The box being filled: a grid of cells holding the particles placed so
/// far (at their reduced radii), and the attempt budget.
struct Room {
    w: f64,
    h: f64,
    cell: f64,
    nx: usize,
    ny: usize,
    grid: Vec<Vec<usize>>,
    placed_r: Vec<f64>,
    out: Vec<NewParticle>,
    attempts: u64,
    budget: u64,
}

impl Room {
    fn new(w: f64, h: f64, rmax: f64, total: usize) -> Self {
        // Cells at least 2·rmax wide, and never more than about 4 per particle.
        let cell = (2.0 * rmax).max((w * h / (4 * total + 1024) as f64).sqrt());
        let nx = ((w / cell).ceil().clamp(1.0, 32768.0)) as usize;
        let ny = ((h / cell).ceil().clamp(1.0, 32768.0)) as usize;
        Room {
            w,
            h,
            cell,
            nx,
            ny,
            grid: vec![Vec::new(); nx * ny],
            placed_r: Vec::new(),
            out: Vec::new(),
            attempts: 0,
            budget: 200 * total as u64 + 100_000,
        }
    }

    /// A free position for a particle of radius `r`, recorded in the grid
    /// (the caller pushes the particle to `out` next); `None` when the
    /// attempts run out.
    fn find(&mut self, rng: &mut Rng, r: f64) -> Option<DVec2> {
        let (w, h, cell, nx, ny) = (self.w, self.h, self.cell, self.nx, self.ny);
        for _attempt in 0..100_000 {
            // A box too full for random placement fails early instead of
            // trying 1e5 times for every particle.
            self.attempts += 1;
            if self.attempts > self.budget {
                break;
            }
            let p = DVec2::new(
                r + rng.next_f64() * (w - 2.0 * r),
                r + rng.next_f64() * (h - 2.0 * r),
            );
            let ix = ((p.x / cell) as usize).min(nx - 1);
            let iy = ((p.y / cell) as usize).min(ny - 1);
            let mut free = true;
            'scan: for jy in iy.saturating_sub(1)..=(iy + 1).min(ny - 1) {
                for jx in ix.saturating_sub(1)..=(ix + 1).min(nx - 1) {
                    for &k in &self.grid[jy * nx + jx] {
                        let d = self.out[k].pos.distance(p);
                        if d < r + self.placed_r[k] {
                            free = false;
                            break 'scan;
                        }
                    }
                }
            }
            if free {
                self.grid[iy * nx + ix].push(self.out.len());
                self.placed_r.push(r);
                return Some(p);
            }
        }
        None
    }
}

/// Number the particles in cell order (rows of square cells of side
/// `cell`, bottom to top, left to right inside a row), so that neighbours in
/// space are neighbours in memory: the contact loops then read and write
/// `Bodies` rows that are already in cache. Random placement order costs
/// ~20 % of the step rate at 270k particles (systems_docs/performance.md).
/// Stable, so ties keep the placement order; deterministic.
pub fn sort_by_cell(list: &mut [NewParticle], cell: f64) {
    if !(cell > 0.0 && cell.is_finite()) {
        return;
    }
    let key = |p: &NewParticle| {
        let c = |x: f64| (x / cell).floor().clamp(-1e9, 1e9) as i64;
        (c(p.pos.y), c(p.pos.x))
    };
    list.sort_by_key(key);
}
