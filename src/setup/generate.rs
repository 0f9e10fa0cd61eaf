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

/// Most particles a scene may generate.
pub const MAX_GENERATED: usize = 1_000_000;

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
    let total: usize = counts.iter().sum();
    if total > MAX_GENERATED {
        return Err(format!(
            "particles: the box ({w} × {h} m) and porosity {} imply {total} particles, more than the limit {MAX_GENERATED}",
            g.porosity
        ));
    }
    if total == 0 {
        return Err("particles: the box, porosity and species imply no particle at all".into());
    }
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
    // Cells at least 2·rmax wide, and never more than about 4 per particle.
    let cell = (2.0 * rmax).max((w * h / (4 * total + 1024) as f64).sqrt());
    let nx = ((w / cell).ceil().clamp(1.0, 32768.0)) as usize;
    let ny = ((h / cell).ceil().clamp(1.0, 32768.0)) as usize;
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); nx * ny];
    let mut placed_r: Vec<f64> = Vec::new();
    let (mut attempts, budget) = (0u64, 200 * total as u64 + 100_000);
    for &i in order.iter().rev() {
        let r = shapes[i].bounding_radius() * g.initial_scale;
        let mat = materials.index_of(&g.species[i].material).unwrap_or(0);
        for _ in 0..counts[i] {
            let mut ok = false;
            for _attempt in 0..100_000 {
                // A box too full for random placement fails early instead of
                // trying 1e5 times for every particle.
                attempts += 1;
                if attempts > budget {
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
    sort_by_cell(&mut out, 2.0 * rmax / g.initial_scale);
    Ok(out)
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
