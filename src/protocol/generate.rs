//! Sample generation by radius expansion: the particle count follows from
//! the target porosity and the species' mass fractions; particles are placed
//! without overlap at reduced size (random sequential addition on a grid),
//! then grown back to full size in small increments while the walls are
//! fixed and friction is off (PFC's radius expansion).
use glam::DVec2;

use super::rng::Rng;
use crate::model::Materials;
use crate::scene::GenerateSpec;
use crate::scene::build::{NewParticle, shape_of};

/// Number of particles per species for the box area and porosity:
/// solid area A_s = (1 − n)·W·H, species mass fraction f_i, particle area
/// a_i and density ρ_i: N_i = f_i·M/(ρ_i·a_i) with M = A_s / Σ(f_i/ρ_i).
pub fn species_counts(
    g: &GenerateSpec,
    materials: &Materials,
    area: f64,
) -> Result<Vec<usize>, String> {
    let solid = (1.0 - g.porosity) * area;
    let mut dens = Vec::new();
    for s in &g.species {
        let m = materials
            .index_of(&s.material)
            .ok_or_else(|| format!("unknown material `{}`", s.material))?;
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
) -> Result<Vec<NewParticle>, String> {
    let counts = species_counts(g, materials, w * h)?;
    let mut shapes = Vec::new();
    for s in &g.species {
        shapes.push(shape_of(&s.shape)?);
    }
    // Size classes: rank of the species by bounding radius.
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
    let mut rng = Rng::new(seed);
    let mut out: Vec<NewParticle> = Vec::new();
    // Biggest first: random sequential addition is easier that way.
    let rmax = shapes
        .iter()
        .map(|s| s.bounding_radius())
        .fold(0.0, f64::max)
        * g.initial_scale;
    let cell = 2.0 * rmax;
    let nx = ((w / cell).ceil() as usize).max(1);
    let ny = ((h / cell).ceil() as usize).max(1);
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
    let mut placed_r: Vec<f64> = Vec::new();
    for &i in order.iter().rev() {
        let r = shapes[i].bounding_radius() * g.initial_scale;
        let mat = materials.index_of(&g.species[i].material).unwrap_or(0);
        for _ in 0..counts[i] {
            let mut ok = false;
            for _attempt in 0..100_000 {
                let p = DVec2::new(
                    r + rng.next_f64() * (w - 2.0 * r),
                    r + rng.next_f64() * (h - 2.0 * r),
                );
                let ix = ((p.x / cell) as usize).min(nx - 1);
                let iy = ((p.y / cell) as usize).min(ny - 1);
                let mut free = true;
                'scan: for jy in iy.saturating_sub(1)..=(iy + 1).min(ny - 1) {
                    for jx in ix.saturating_sub(1)..=(ix + 1).min(nx - 1) {
                        for &k in &grid[jy * nx + jx] {
                            let d = out[k].pos.distance(p);
                            if d < r + placed_r[k] {
                                free = false;
                                break 'scan;
                            }
                        }
                    }
                }
                if free {
                    grid[iy * nx + ix].push(out.len());
                    placed_r.push(r);
                    let angle = if g.random_orientation {
                        rng.next_f64() * std::f64::consts::TAU
                    } else {
                        0.0
                    };
                    out.push(NewParticle {
                        shape: shapes[i].clone(),
                        pos: p,
                        angle,
                        velocity: DVec2::ZERO,
                        spin: 0.0,
                        material: mat,
                        size_class: class[i],
                    });
                    ok = true;
                    break;
                }
            }
            if !ok {
                return Err(format!(
                    "particles: could not place {} particles at initial_scale {} (box too full); lower initial_scale",
                    counts.iter().sum::<usize>(),
                    g.initial_scale
                ));
            }
        }
    }
    Ok(out)
}
