//! Body packing, the first system of `Detect`: the particles' and walls'
//! state copied into the packed [`Bodies`] and [`WallBodies`] that the
//! narrow phase and the laws read.

use bevy_ecs::prelude::*;
use glam::DVec2;
use rayon::prelude::*;

use super::BroadPhase;
use crate::core::Workers;
use crate::model::*;

/// What [`pack_bodies`] reads of each particle.
type ParticleState = (
    &'static Particle,
    &'static Pose,
    &'static Velocity,
    &'static MassProps,
    &'static MaterialId,
);

/// One table of [`ParticleState`], as contiguous slices.
type ParticleTable<'a> = (
    &'a [Particle],
    &'a [Pose],
    &'a [Velocity],
    &'a [MassProps],
    &'a [MaterialId],
);

/// Reads `Particle, Pose, Velocity, MassProps, MaterialId, ShapeComp`, `Wall,
/// WallMotion, MaterialId`; writes the packed [`Bodies`] and [`WallBodies`].
pub fn pack_bodies(
    mut bodies: ResMut<Bodies>,
    mut walls: ResMut<WallBodies>,
    mut broad: ResMut<BroadPhase>,
    particles: Query<ParticleState>,
    shapes: Query<(&'static Particle, &'static ShapeComp), Changed<ShapeComp>>,
    wall_q: Query<(&'static Wall, &'static WallMotion, &'static MaterialId)>,
    workers: Res<Workers>,
) {
    let n = particles.iter().len();
    if bodies.len() != n {
        bodies.resize(n);
        broad.dirty = true;
    }
    let b = &mut *bodies;
    let bp = &mut *broad;
    pack_motion(b, bp, n, &particles, &workers);
    pack_shapes(b, bp, &shapes);
    if b.any_polygon {
        pack_rotations(b, &workers);
    }
    pack_walls(&mut walls, bp, &wall_q);
}

/// Copy the particles' motion and material into `b`, add their travel to
/// the separation certificates' (`BroadPhase::certify`), and note whether
/// the rows are the particles in index order (`Bodies::rows_in_order`) and
/// the largest displacement since the Verlet list was built
/// (`BroadPhase::packed_moved_sq`, so the skin check of `detect_contacts`
/// needs no pass).
fn pack_motion(
    b: &mut Bodies,
    bp: &mut BroadPhase,
    n: usize,
    particles: &Query<ParticleState>,
    workers: &Workers,
) {
    let mut tables = particles
        .contiguous_iter()
        .expect("particle components are table-stored");
    let first = tables.next();
    let rest = tables.next().is_some();
    let built: &[DVec2] = if bp.built_pos.len() == n {
        &bp.built_pos
    } else {
        &[]
    };
    let have_built = !built.is_empty();
    // The separation certificates' travel, from the packed state before
    // and after.
    let certify = bp.certify;
    let travel = &mut bp.travel;
    travel.resize(n, 0.0);
    let mut packed = None;
    if let Some(table) = first.filter(|t| !rest && t.0.len() == n) {
        packed = pack_table(table, b, built, certify, travel, workers);
    }
    b.rows_in_order = packed.is_some();
    match packed {
        Some(moved) => {
            bp.packed_moved_sq = have_built.then_some(moved);
        }
        None => {
            bp.packed_moved_sq = None;
            pack_by_index(particles, b, certify, travel);
        }
    }
}

/// [`pack_motion`] of the one table holding all particles (the usual
/// case): one range per thread, each checking that its rows are the
/// particles in order. The largest squared displacement from `built` (0
/// when empty), or `None` if some row is out of order.
fn pack_table(
    (ps, poses, vels, masses, mats): ParticleTable,
    b: &mut Bodies,
    built: &[DVec2],
    certify: bool,
    travel: &mut [f64],
    workers: &Workers,
) -> Option<f64> {
    let per = workers.particles_per_task(ps.len());
    let bound = &b.bound;
    workers.install(|| {
        (
            ps.par_chunks(per),
            poses.par_chunks(per),
            vels.par_chunks(per),
            masses.par_chunks(per),
            mats.par_chunks(per),
            b.state.par_chunks_mut(per),
            b.material.par_chunks_mut(per),
            travel.par_chunks_mut(per),
            bound.par_chunks(per),
        )
            .into_par_iter()
            .enumerate()
            .map(
                |(c, (ps, poses, vels, masses, mats, state, mat, travel, bound))| {
                    let base = c * per;
                    let built = built.get(base..base + ps.len());
                    pack_range(
                        base,
                        (ps, poses, vels, masses, mats),
                        state,
                        mat,
                        travel,
                        bound,
                        built,
                        certify,
                    )
                },
            )
            .reduce(
                || Some(0.0),
                |x, y| match (x, y) {
                    (Some(x), Some(y)) => Some(x.max(y)),
                    _ => None,
                },
            )
    })
}

/// One task's range of [`pack_table`] (rows `base..`): the largest squared
/// displacement from `built` (when given), or `None` if a row is out of
/// order. One pass over the range (a 270k sample's state is streamed from
/// memory once, not three times); the branches are the same for every body.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pack_range(
    base: usize,
    (ps, poses, vels, masses, mats): ParticleTable,
    state: &mut [BodyState],
    mat: &mut [u16],
    travel: &mut [f64],
    bound: &[f64],
    built: Option<&[DVec2]>,
    certify: bool,
) -> Option<f64> {
    let mut in_order = true;
    let mut moved = 0.0f64;
    for k in 0..ps.len() {
        if certify {
            travel[k] += travel_between(&state[k], &poses[k], bound[k]);
        }
        in_order &= ps[k].index as usize == base + k;
        state[k].set_motion(&poses[k], &vels[k], &masses[k]);
        mat[k] = mats[k].0;
        if let Some(built) = built {
            moved = moved.max(poses[k].pos.distance_squared(built[k]));
        }
    }
    in_order.then_some(moved)
}

/// [`pack_motion`] of particles in several tables or out of order: each
/// row written at its particle's index.
fn pack_by_index(
    particles: &Query<ParticleState>,
    b: &mut Bodies,
    certify: bool,
    travel: &mut [f64],
) {
    for (ps, poses, vels, masses, mats) in particles
        .contiguous_iter()
        .expect("particle components are table-stored")
    {
        for ((((p, pose), vel), mass), mat) in ps.iter().zip(poses).zip(vels).zip(masses).zip(mats)
        {
            let i = p.index as usize;
            if certify {
                travel[i] += travel_between(&b.state[i], pose, b.bound[i]);
            }
            b.state[i].set_motion(pose, vel, mass);
            b.material[i] = mat.0;
        }
    }
}

/// How far any point of a body of bounding radius `bound` can have moved
/// from its packed state `last` to `pose`: |Δx| + |Δy| + bound·|Δθ| (a turn
/// by Δθ moves a point at most bound·|Δθ|). See `BroadPhase::certify`.
#[inline(always)]
fn travel_between(last: &BodyState, pose: &Pose, bound: f64) -> f64 {
    let d = pose.pos - last.pos;
    d.x.abs() + d.y.abs() + bound * (pose.angle - last.angle).abs()
}

/// Copy the changed shapes into `b`. The Verlet list depends on positions
/// and bounding radii only: a changed shape forces a rebuild when its
/// bounding radius changed (a shape re-inserted with the same value, as
/// after a checkpoint restore, keeps the list).
fn pack_shapes(
    b: &mut Bodies,
    bp: &mut BroadPhase,
    shapes: &Query<(&'static Particle, &'static ShapeComp), Changed<ShapeComp>>,
) {
    let mut shapes_changed = false;
    for (p, shape) in shapes {
        shapes_changed = true;
        if b.set_shape(p.index as usize, &shape.0) {
            bp.dirty = true;
        }
    }
    if shapes_changed {
        // A certificate holds for the shapes it was found with: a shape
        // changed without changing its bounding radius keeps the list but
        // not what is known about its pairs.
        bp.apart_until.fill(0.0);
        b.prune_shapes();
        b.any_polygon = b.state.iter().any(|st| st.disk_radius == 0.0);
    }
}

/// The polygons' rotations (cos θ, sin θ) from their angles, one range per
/// thread.
fn pack_rotations(b: &mut Bodies, workers: &Workers) {
    let Bodies { state, rot, .. } = b;
    let per = workers.particles_per_task(rot.len());
    workers.install(|| {
        rot.par_chunks_mut(per)
            .zip(state.par_chunks(per))
            .for_each(|(rot, state)| rotate_range(rot, state))
    });
}

/// [`pack_rotations`] of one range. Four bodies at a time, in vector lanes
/// (disks are computed and not written). Exact chunks and a scalar
/// remainder: one loop over padded short chunks packed less well
/// (pack_bodies 3.2–3.4 % → 5.2–5.6 % of the hexagon step).
#[inline(always)]
fn rotate_range(rot: &mut [DVec2], state: &[BodyState]) {
    let mut rot4 = rot.chunks_exact_mut(4);
    let mut state4 = state.chunks_exact(4);
    for (r, st) in (&mut rot4).zip(&mut state4) {
        let (s, c) =
            crate::core::sincos::sin_cos4([st[0].angle, st[1].angle, st[2].angle, st[3].angle]);
        for l in 0..4 {
            if st[l].disk_radius == 0.0 {
                r[l] = DVec2::new(c[l], s[l]);
            }
        }
    }
    for (r, st) in rot4.into_remainder().iter_mut().zip(state4.remainder()) {
        if st.disk_radius == 0.0 {
            let (s, c) = crate::core::sincos::sin_cos(st.angle);
            *r = DVec2::new(c, s);
        }
    }
}

/// Copy the walls' state into `walls` (resized, and the Verlet list marked
/// for a rebuild, when their number changed).
fn pack_walls(
    walls: &mut WallBodies,
    bp: &mut BroadPhase,
    wall_q: &Query<(&'static Wall, &'static WallMotion, &'static MaterialId)>,
) {
    let nw = wall_q.iter().len();
    if walls.len() != nw {
        walls.resize(nw);
        bp.dirty = true;
    }
    for (w, motion, mat) in wall_q {
        let i = w.index as usize;
        walls.center[i] = w.center;
        walls.normal[i] = w.normal;
        walls.half_length[i] = w.half_length;
        walls.velocity[i] = motion.velocity;
        walls.material[i] = mat.0;
    }
}
