//! Stage 2, `Detect`: pack body state, keep the Verlet list of candidate
//! pairs (broad phase), run the narrow phase on every candidate, and keep
//! contact entities in step with touching pairs (spawned on touch, updated
//! while touching, despawned on separation).

pub mod broad;
pub mod narrow;

use bevy_ecs::prelude::*;
use rayon::prelude::*;

pub use broad::{BroadPhase, Candidate};

use crate::core::prefetch::AHEAD;
use crate::core::{SimSet, Workers};
use crate::law::Interactions;
use crate::model::accumulate::RowLoad;
use crate::model::*;
use crate::shape::{ContactPoint, disk, noted4};
use crate::stages::contact_law::{Env, EvaluatedRows, FusedLaw, compute_rows};
use bevy_ecs::entity::Entities;
use bevy_ecs::storage::TableId;
use glam::DVec2;

/// Adds the detection systems to `Detect`.
pub struct DetectPlugin;

impl crate::core::StagePlugin for DetectPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(
            (
                pack_bodies,
                crate::stages::contact_law::records::decide_contact_records,
                detect_contacts,
            )
                .chain()
                .in_set(SimSet::Detect),
        );
    }
}

/// Reads `Particle, Pose, Velocity, MassProps, MaterialId, ShapeComp`, `Wall,
/// WallMotion, MaterialId`; writes the packed [`Bodies`] and [`WallBodies`].
#[allow(clippy::type_complexity)]
pub fn pack_bodies(
    mut bodies: ResMut<Bodies>,
    mut walls: ResMut<WallBodies>,
    mut broad: ResMut<BroadPhase>,
    particles: Query<(&Particle, &Pose, &Velocity, &MassProps, &MaterialId)>,
    shapes: Query<(&Particle, &ShapeComp), Changed<ShapeComp>>,
    wall_q: Query<(&Wall, &WallMotion, &MaterialId)>,
    workers: Res<Workers>,
) {
    let n = particles.iter().len();
    if bodies.len() != n {
        bodies.resize(n);
        broad.dirty = true;
    }
    let b = &mut *bodies;
    let mut tables = particles
        .contiguous_iter()
        .expect("particle components are table-stored");
    let first = tables.next();
    let rest = tables.next().is_some();
    // The largest displacement since the Verlet list was built, found while
    // copying (the skin check of `detect_contacts` then needs no pass).
    let bp = &mut *broad;
    let built: &[DVec2] = if bp.built_pos.len() == n {
        &bp.built_pos
    } else {
        &[]
    };
    let have_built = !built.is_empty();
    // The separation certificates' travel (`BroadPhase::certify`), from the
    // packed state before and after.
    let certify = bp.certify;
    let travel = &mut bp.travel;
    travel.resize(n, 0.0);
    let bound = &b.bound;
    let mut packed = None;
    if let Some((ps, poses, vels, masses, mats)) = first.filter(|t| !rest && t.0.len() == n) {
        // One table (the usual case): copy in one range per thread, checking
        // that its rows are the particles 0..n in order.
        let per = workers.particles_per_task(n);
        packed = workers.install(|| {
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
                        let mut in_order = true;
                        let mut moved = 0.0f64;
                        let built = built.get(base..base + ps.len());
                        // One pass over the range (a 270k sample's state is
                        // streamed from memory once, not three times); the
                        // branches are the same for every body.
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
                    },
                )
                .reduce(
                    || Some(0.0),
                    |x, y| match (x, y) {
                        (Some(x), Some(y)) => Some(x.max(y)),
                        _ => None,
                    },
                )
        });
    }
    b.rows_in_order = packed.is_some();
    match packed {
        Some(moved) => {
            bp.packed_moved_sq = have_built.then_some(moved);
        }
        None => {
            bp.packed_moved_sq = None;
            for (ps, poses, vels, masses, mats) in particles
                .contiguous_iter()
                .expect("particle components are table-stored")
            {
                for ((((p, pose), vel), mass), mat) in
                    ps.iter().zip(poses).zip(vels).zip(masses).zip(mats)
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
    }
    // The Verlet list depends on positions and bounding radii only: a
    // changed shape forces a rebuild when its bounding radius changed (a
    // shape re-inserted with the same value, as after a checkpoint restore,
    // keeps the list).
    let mut shapes_changed = false;
    for (p, shape) in &shapes {
        shapes_changed = true;
        if b.set_shape(p.index as usize, &shape.0) {
            broad.dirty = true;
        }
    }
    if shapes_changed {
        // A certificate holds for the shapes it was found with: a shape
        // changed without changing its bounding radius keeps the list but
        // not what is known about its pairs.
        broad.apart_until.fill(0.0);
        b.prune_shapes();
        b.any_polygon = b.state.iter().any(|st| st.disk_radius == 0.0);
    }
    if b.any_polygon {
        let Bodies { state, rot, .. } = b;
        let per = workers.particles_per_task(rot.len());
        workers.install(|| {
            rot.par_chunks_mut(per)
                .zip(state.par_chunks(per))
                .for_each(|(rot, state)| {
                    // Four bodies at a time, in vector lanes (disks are
                    // computed and not written). Exact chunks and a scalar
                    // remainder: one loop over padded short chunks packed
                    // less well (pack_bodies 3.2–3.4 % → 5.2–5.6 % of the
                    // hexagon step).
                    let mut rot4 = rot.chunks_exact_mut(4);
                    let mut state4 = state.chunks_exact(4);
                    for (r, st) in (&mut rot4).zip(&mut state4) {
                        let (s, c) = crate::core::sincos::sin_cos4([
                            st[0].angle,
                            st[1].angle,
                            st[2].angle,
                            st[3].angle,
                        ]);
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
                })
        });
    }
    let nw = wall_q.iter().len();
    if walls.len() != nw {
        walls.resize(nw);
        broad.dirty = true;
    }
    for (w, motion, mat) in &wall_q {
        let i = w.index as usize;
        walls.center[i] = w.center;
        walls.normal[i] = w.normal;
        walls.half_length[i] = w.half_length;
        walls.velocity[i] = motion.velocity;
        walls.material[i] = mat.0;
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

pub use crate::core::CHUNK;

/// Reads [`Bodies`], [`WallBodies`], [`Interactions`], [`Clock`],
/// [`Settings`], `ContactPair`; writes [`BroadPhase`], `ContactPair::hint`
/// and `ContactGeometry` of every contact, [`FusedLaw`], and spawns / despawns contact entities
/// (`ContactPair`, `ContactGeometry`, `ContactHistory`, `ContactForce`,
/// `RowLoad`). With [`FusedLaw::enabled`] it also writes `ContactHistory`,
/// `ContactForce` and `RowLoad` of the contacts it refreshes (their laws,
/// evaluated right after their narrow phase, as `ContactLaw` would).
///
/// A contact entity needs all five contact components (`ContactPair` adds
/// `RowLoad` itself) to be seen here.
///
/// Two data-parallel passes (one region when they split alike) on [`Workers`]: the existing contacts are
/// updated in place over the contiguous component slices of their table
/// (narrow phase per contact entity), and the candidates without a contact
/// are tested for a new touch. Each task lists its separated rows and its
/// new touches, so the serial part that follows — separated contacts
/// despawned in table order, new ones spawned in candidate order — costs
/// what changed, not a scan of the whole table and list (which, with a few
/// contacts changing in most steps, made detection grow faster than the
/// sample: systems_docs/performance.md).
#[allow(clippy::too_many_arguments)]
pub fn detect_contacts(
    mut commands: Commands,
    mut broad: ResMut<BroadPhase>,
    bodies: Res<Bodies>,
    walls: Res<WallBodies>,
    interactions: Res<Interactions>,
    workers: Res<Workers>,
    (clock, settings): (Res<Clock>, Res<Settings>),
    mut fused: ResMut<FusedLaw>,
    records: Res<crate::stages::contact_law::records::ContactRecords>,
    entity_locations: &Entities,
    mut contacts: Query<(
        Entity,
        &mut ContactPair,
        &mut ContactGeometry,
        &mut ContactHistory,
        &mut ContactForce,
        &mut RowLoad,
    )>,
    mut scratch: Local<DetectScratch>,
) {
    let bp = &mut *broad;
    let DetectScratch {
        orphans,
        ended_per_task,
        ended,
        hits_per_task,
        hits,
        geom_per_task,
    } = &mut *scratch;
    orphans.clear();
    let per = workers.particles_per_task(bodies.len());
    let rebuild = match bp.packed_moved_sq.take() {
        // `pack_bodies` measured the displacements while copying.
        Some(moved_sq) => bp.needs_rebuild_moved(&bodies, &walls, moved_sq),
        None => workers.install(|| bp.needs_rebuild(&bodies, &walls, per)),
    };
    if rebuild {
        bp.rebuild(&bodies, &walls, orphans);
    }
    let (b, w) = (&*bodies, &*walls);

    // 1. Existing contacts: refresh their geometry in place; list the rows
    // (numbered across tables) that no longer touch. 2. Candidates without
    // a contact: do they touch now? (Listed with their geometry, in
    // candidate order.) The two passes are independent; when the contacts
    // are in one table and both passes split into the same number of
    // tasks (the usual case), each task does its share of both, so the
    // threads meet once instead of twice.
    ended.clear();
    if bp.apart_until.len() != bp.candidates.len() {
        // A list not made by `rebuild` (restored from a checkpoint): nothing
        // known yet, and travel counted from here. (The zips below stop at
        // the shorter side.)
        bp.reset_certificates(&bodies);
    }
    let candidates = &bp.candidates;
    let apart_until = &mut bp.apart_until;
    let certs = bp.certify.then_some(&bp.travel[..]);
    let cand_per = workers.rows_per_task(candidates.len());
    let cand_tasks = candidates.len().div_ceil(cand_per);
    hits_per_task.resize_with(cand_tasks, Vec::new);
    let one_table = contacts.contiguous_iter().is_ok_and(|t| t.count() == 1);
    let mut candidates_done = false;
    // The table whose rows the fused pass evaluated, and its length.
    let mut fused_table: Option<(TableId, usize)> = None;
    let env = Env {
        bodies: b,
        walls: w,
        interactions: &interactions,
        dt: clock.dt,
        thickness: settings.thickness,
    };
    let mut row0 = 0usize;
    for (entities, mut pairs, mut geom, mut hist, mut force, mut loads) in contacts
        .contiguous_iter_mut()
        .expect("contact components are table-stored")
    {
        let n = entities.len();
        // The pairs' narrow-phase notes (`ContactPair::hint`) change; nothing
        // reads the pairs' change ticks.
        let pairs: &mut [ContactPair] = pairs.bypass_change_detection();
        let geom: &mut [ContactGeometry] = geom.bypass_change_detection();
        let per_task = workers.rows_per_task(n);
        let tasks = n.div_ceil(per_task);
        ended_per_task.resize_with(tasks, Vec::new);
        if one_table && tasks == cand_tasks {
            // Fused: each task's rows get their law right after their
            // narrow phase (rows that stopped touching too: they are
            // despawned below, with what the law wrote).
            let (fuse, fuse_block) = (fused.enabled, fused.block.max(1));
            // Disk samples keep their contacts' geometry in a buffer of the
            // block on the steps that write no records: only the law reads it
            // (polygon pairs read last step's normal from the record).
            let records_due = records.due;
            let geom_in_block = !records_due && !b.any_polygon;
            geom_per_task.resize_with(tasks, Vec::new);
            candidates_done = true;
            if fuse {
                fused_table = entities
                    .first()
                    .and_then(|&e| entity_locations.get_spawned(e).ok())
                    .map(|l| (l.table_id, n));
            }
            let hist: &mut [ContactHistory] = hist.bypass_change_detection();
            let force: &mut [ContactForce] = force.bypass_change_detection();
            let loads: &mut [RowLoad] = loads.bypass_change_detection();
            workers.install(|| {
                pairs
                    .par_chunks_mut(per_task)
                    .zip(geom.par_chunks_mut(per_task))
                    .zip(ended_per_task.par_iter_mut())
                    .zip(candidates.par_chunks(cand_per))
                    .zip(apart_until.par_chunks_mut(cand_per))
                    .zip(hits_per_task.par_iter_mut())
                    .zip(hist.par_chunks_mut(per_task))
                    .zip(force.par_chunks_mut(per_task))
                    .zip(loads.par_chunks_mut(per_task))
                    .zip(geom_per_task.par_iter_mut())
                    .enumerate()
                    .for_each(
                        |(
                            t,
                            (((((((((pairs, geom), ended), cands), until), hits), h), f), l), buf),
                        )| {
                            let first = row0 + t * per_task;
                            ended.clear();
                            if fuse {
                                // Block by block in large samples, so that
                                // the law finds the geometry and the bodies'
                                // states the narrow phase just read in cache.
                                let (block, in_block) = if b.prefetching() {
                                    (fuse_block, geom_in_block)
                                } else {
                                    (pairs.len().max(1), false)
                                };
                                if in_block {
                                    buf.resize(block, ContactGeometry(ContactPoint::NONE));
                                }
                                for (k, ((((pairs, geom), h), f), l)) in pairs
                                    .chunks_mut(block)
                                    .zip(geom.chunks_mut(block))
                                    .zip(h.chunks_mut(block))
                                    .zip(f.chunks_mut(block))
                                    .zip(l.chunks_mut(block))
                                    .enumerate()
                                {
                                    let first = first + k * block;
                                    let geom = if in_block {
                                        &mut buf[..pairs.len()]
                                    } else {
                                        geom
                                    };
                                    refresh_rows(pairs, geom, first, b, w, ended);
                                    compute_rows(&env, pairs, geom, h, f, l, records_due);
                                }
                            } else {
                                refresh_rows(pairs, geom, first, b, w, ended);
                            }
                            let first = t * cand_per;
                            new_touches(cands, until, certs, first, b, w, hits);
                        },
                    )
            });
        } else {
            workers.install(|| {
                pairs
                    .par_chunks_mut(per_task)
                    .zip(geom.par_chunks_mut(per_task))
                    .zip(ended_per_task.par_iter_mut())
                    .enumerate()
                    .for_each(|(t, ((pairs, geom), ended))| {
                        ended.clear();
                        refresh_rows(pairs, geom, row0 + t * per_task, b, w, ended);
                    })
            });
        }
        for t in &ended_per_task[..tasks] {
            ended.extend_from_slice(t);
        }
        row0 += n;
    }
    if !candidates_done {
        workers.install(|| {
            candidates
                .par_chunks(cand_per)
                .zip(apart_until.par_chunks_mut(cand_per))
                .zip(hits_per_task.par_iter_mut())
                .enumerate()
                .for_each(|(t, ((cands, until), hits))| {
                    new_touches(cands, until, certs, t * cand_per, b, w, hits)
                })
        });
    }
    hits.clear();
    for t in &hits_per_task[..cand_tasks] {
        hits.extend_from_slice(t);
    }

    // 3. Serial, in a fixed order: despawn orphans (pairs that left the
    // list) and separated contacts (table order), spawn new contacts
    // (candidate order).
    let mut despawned = orphans.len();
    for &e in orphans.iter() {
        commands.entity(e).despawn();
    }
    if !ended.is_empty() {
        let mut next = ended.iter().copied().peekable();
        let mut row0 = 0u32;
        for (entities, pairs, ..) in contacts
            .contiguous_iter_mut()
            .expect("contact components are table-stored")
        {
            let end = row0 + entities.len() as u32;
            while let Some(row) = next.next_if(|&r| r < end) {
                let k = (row - row0) as usize;
                let (e, p) = (entities[k], &pairs[k]);
                // An orphan is no longer listed: it was despawned above.
                if let Some(i) = bp.find(p.a, p.b)
                    && bp.candidates[i].contact == Some(e)
                {
                    bp.candidates[i].contact = None;
                    commands.entity(e).despawn();
                    despawned += 1;
                }
            }
            row0 = end;
        }
    }
    for &(i, cp) in hits.iter() {
        let c = &mut bp.candidates[i as usize];
        let mat_b = match c.b {
            Other::Particle(j) => b.material[j as usize],
            Other::Wall(k) => w.material[k as usize],
        };
        let law = interactions.law_index(b.material[c.a as usize], mat_b);
        let bundle: ContactBundle = (
            ContactPair {
                a: c.a,
                b: c.b,
                law,
                hint: 0,
            },
            ContactGeometry(cp),
            ContactHistory::default(),
            ContactForce::default(),
        );
        let e = commands.spawn(bundle).id();
        c.contact = Some(e);
    }
    // Despawns fill the holes from the end: the evaluated rows that stay
    // are the table's first ones once the commands apply.
    fused.evaluated = fused_table.map(|(table, n)| EvaluatedRows {
        table,
        rows: n.saturating_sub(despawned),
    });
}

/// The narrow phase of existing contacts `pairs` (table rows `first..`):
/// geometry refreshed in place, the rows that no longer touch appended to
/// `ended`.
fn refresh_rows(
    pairs: &mut [ContactPair],
    geom: &mut [ContactGeometry],
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    ended: &mut Vec<u32>,
) {
    // Disk samples keep the plain loop (no lane test per row).
    match (b.prefetching(), b.any_polygon && !b.scalar_narrow_phase) {
        (true, true) => refresh::<true, true>(pairs, geom, first, b, w, ended),
        (true, false) => refresh::<true, false>(pairs, geom, first, b, w, ended),
        (false, true) => refresh::<false, true>(pairs, geom, first, b, w, ended),
        (false, false) => refresh::<false, false>(pairs, geom, first, b, w, ended),
    }
}

/// [`refresh_rows`], asking for the second body of the row [`AHEAD`] on
/// when `HINT` ([`Bodies::prefetching`]). With `LANES` (a sample with
/// polygons) the rows of hexagon pairs whose note is a corner in a face or
/// a face across a face go four at a time to [`noted4::noted_contacts`]
/// (the scalar path's bits); the rows whose note no longer decides them,
/// and those left in a queue at the end, take the scalar narrow phase.
/// Rows finish out of order then, so `ended` is sorted at the end.
#[inline(always)]
fn refresh<const HINT: bool, const LANES: bool>(
    pairs: &mut [ContactPair],
    geom: &mut [ContactGeometry],
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    ended: &mut Vec<u32>,
) {
    let mut gap = 0.0;
    let start = ended.len();
    let mut scalar = |k: usize, pairs: &mut [ContactPair], geom: &mut [ContactGeometry]| {
        let (p, g) = (&mut pairs[k], &mut geom[k]);
        let prev = Some(g.0.normal);
        if !narrow_phase(p.a, p.b, b, w, prev, &mut g.0, &mut gap, &mut p.hint) {
            ended.push((first + k) as u32);
        }
    };
    // The lane rows wait in a queue per kind (B, A, Q) until four are there.
    let mut queues: [Option<LaneQueue>; 3] = [None, None, None];
    let (mut batched, mut decided) = (false, 0);
    for k in 0..pairs.len().min(geom.len()) {
        if HINT && let Some(ahead) = pairs.get(k + AHEAD) {
            b.prefetch_other(ahead.b);
        }
        if LANES && let Some((kind, lane)) = lane_row(&pairs[k], b) {
            let q = &mut queues[kind as usize];
            let q = q.get_or_insert(LaneQueue {
                lanes: [lane; 4],
                rows: [k; 4],
                len: 0,
            });
            q.lanes[q.len] = lane;
            q.rows[q.len] = k;
            q.len += 1;
            if q.len == 4 {
                q.len = 0;
                batched = true;
                let mut out = [ContactPoint::NONE; 4];
                let held =
                    noted4::noted_contacts::<{ noted4::LANE_VERTICES }>(kind, &q.lanes, &mut out);
                decided += held.count_ones() as usize;
                for (l, &k) in q.rows.iter().enumerate() {
                    if held & 1 << l != 0 {
                        geom[k].0 = out[l];
                    } else {
                        scalar(k, pairs, geom);
                    }
                }
            }
            continue;
        }
        scalar(k, pairs, geom);
    }
    if !LANES {
        return;
    }
    for q in queues.iter().flatten() {
        for &k in &q.rows[..q.len] {
            scalar(k, pairs, geom);
        }
    }
    if batched {
        ended[start..].sort_unstable();
        b.add_lane_rows(decided);
    }
}

/// Up to four rows waiting for the lanes ([`noted4::noted_contacts`]).
struct LaneQueue<'a> {
    lanes: [noted4::Lane<'a>; 4],
    rows: [usize; 4],
    len: usize,
}

/// The lane kind and inputs of row `p` if it can go to the lanes
/// ([`noted4::lane_kind`]).
#[inline(always)]
fn lane_row<'a>(p: &ContactPair, b: &'a Bodies) -> Option<(noted4::Kind, noted4::Lane<'a>)> {
    let Other::Particle(j) = p.b else {
        return None;
    };
    let (i, j) = (p.a as usize, j as usize);
    let (kind, pa, pb, corner, a_corner) = noted4::lane_kind(&b.shape[i], &b.shape[j], p.hint)?;
    Some((
        kind,
        noted4::Lane {
            a: pa,
            b: pb,
            pa: b.state[i].pos,
            rot_a: b.rot[i],
            pb: b.state[j].pos,
            rot_b: b.rot[j],
            corner,
            a_corner,
        },
    ))
}

/// The candidates `cands` (list positions `first..`) without a contact
/// that touch now, with their geometry, in `hits` (cleared first).
///
/// With `certs` (polygon samples), `until` are the candidates' separation
/// certificates ([`BroadPhase`]'s `apart_until`): a pair whose bodies have
/// travelled less than its certificate allows is skipped, and a pair found
/// apart by a gap of at least [`MIN_CERTIFIED_GAP`] of the bodies' bounding
/// radii gets a new certificate.
fn new_touches(
    cands: &[Candidate],
    until: &mut [f64],
    certs: Option<&[f64]>,
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    hits: &mut Vec<(u32, ContactPoint)>,
) {
    hits.clear();
    let mut cp = ContactPoint::NONE;
    let mut gap = 0.0;
    let Some(travel) = certs else {
        if b.prefetching() {
            touches::<true>(cands, first, b, w, hits);
        } else {
            touches::<false>(cands, first, b, w, hits);
        }
        return;
    };
    for_free(cands, |k| {
        // (The lists have one certificate per candidate: `detect_contacts`.)
        let (c, Some(until)) = (&cands[k], until.get_mut(k)) else {
            return;
        };
        let Other::Particle(j) = c.b else {
            if narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0) {
                hits.push(((first + k) as u32, cp));
            }
            return;
        };
        let (i, j) = (c.a as usize, j as usize);
        let moved = travel[i] + travel[j];
        if moved < *until {
            return;
        }
        gap = 0.0;
        if narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0) {
            hits.push(((first + k) as u32, cp));
        } else if gap >= MIN_CERTIFIED_GAP * (b.bound[i] + b.bound[j]) {
            *until = moved + CERTIFIED_SHARE * gap;
        }
    });
}

/// Call `f` with the index of every candidate of `cands` without a
/// contact, in order. The candidates are read 64 at a time into a mask of
/// the free ones, whose set bits are then visited: whether a candidate
/// has a contact is data (about half of a dense sample's candidates do),
/// and a branch on it per candidate was a third of a disk step's
/// mispredicted branches (callgrind); now one loop exit per 64 candidates
/// is.
#[inline(always)]
fn for_free(cands: &[Candidate], mut f: impl FnMut(usize)) {
    for (g, group) in cands.chunks(64).enumerate() {
        let mut free = 0u64;
        for (k, c) in group.iter().enumerate() {
            free |= u64::from(c.contact.is_none()) << k;
        }
        while free != 0 {
            let k = free.trailing_zeros() as usize;
            free &= free - 1;
            f(g * 64 + k);
        }
    }
}

/// [`new_touches`] without separation certificates (disk samples), asking
/// for the second body of the candidate [`AHEAD`] on when `HINT`
/// ([`Bodies::prefetching`]).
#[inline(always)]
fn touches<const HINT: bool>(
    cands: &[Candidate],
    first: usize,
    b: &Bodies,
    w: &WallBodies,
    hits: &mut Vec<(u32, ContactPoint)>,
) {
    let mut cp = ContactPoint::NONE;
    let mut gap = 0.0;
    if HINT {
        // Large samples: every candidate asks for the body of the one
        // `AHEAD` on, so each free candidate's body is on its way when it
        // comes (the mask below would skip the asks of the busy ones).
        for (k, c) in cands.iter().enumerate() {
            if let Some(ahead) = cands.get(k + AHEAD) {
                b.prefetch_other(ahead.b);
            }
            if c.contact.is_none() && narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0)
            {
                hits.push(((first + k) as u32, cp));
            }
        }
        return;
    }
    for_free(cands, |k| {
        let c = &cands[k];
        if narrow_phase(c.a, c.b, b, w, None, &mut cp, &mut gap, &mut 0) {
            hits.push(((first + k) as u32, cp));
        }
    });
}

/// The smallest gap, relative to the sum of the two bounding radii, for
/// which a pair found apart gets a separation certificate.
pub const MIN_CERTIFIED_GAP: f64 = 1e-6;

/// The share of its gap a certified pair may close before its narrow phase
/// runs again. The pair is then still apart by (1 − this) of the gap,
/// ≥ 1e-7 of the bounding radii: far above the narrow phase's round-off
/// (≈ 1e-15 of them), so the narrow phase would find it apart too, and
/// skipping it changes nothing.
pub const CERTIFIED_SHARE: f64 = 0.9;

/// Reusable buffers of [`detect_contacts`].
#[derive(Default)]
pub struct DetectScratch {
    orphans: Vec<Entity>,
    ended_per_task: Vec<Vec<u32>>,
    /// Rows of the contact table that stopped touching, ascending.
    ended: Vec<u32>,
    hits_per_task: Vec<Vec<(u32, ContactPoint)>>,
    /// Candidates without a contact that touch now, with their geometry.
    hits: Vec<(u32, ContactPoint)>,
    /// Per task of the fused pass, the geometry of its current block when
    /// the step does not write the geometry records.
    geom_per_task: Vec<Vec<ContactGeometry>>,
}

/// The contact of body `a` with `other`, written into `out` if they touch
/// (`out` is left as it was otherwise); `prev` is last step's normal of a
/// continuing contact. Disk pairs store in place ([`disk::disk_disk_into`]).
/// `gap`: a polygon pair found apart sets it to a gap along a separating
/// axis (or 0), see [`narrow::particle_particle`]; other pairs leave it.
/// `note`: the contact's narrow-phase note (`ContactPair::hint`; a
/// throw-away 0 for a candidate without a contact).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn narrow_phase(
    a: u32,
    other: Other,
    bodies: &Bodies,
    walls: &WallBodies,
    prev: Option<DVec2>,
    out: &mut ContactPoint,
    gap: &mut f64,
    note: &mut u8,
) -> bool {
    let a = a as usize;
    let sa = &bodies.state[a];
    let ra = sa.disk_radius;
    match other {
        Other::Particle(j) => {
            let j = j as usize;
            let sb = &bodies.state[j];
            let rb = sb.disk_radius;
            if ra > 0.0 && rb > 0.0 {
                return disk::disk_disk_into(sa.pos, ra, sb.pos, rb, out);
            }
            narrow::particle_particle(
                sa.pos,
                bodies.rot[a],
                &bodies.shape[a],
                sb.pos,
                bodies.rot[j],
                &bodies.shape[j],
                prev,
                out,
                gap,
                note,
            )
        }
        Other::Wall(w) => {
            let w = w as usize;
            if ra > 0.0 {
                return disk::disk_wall_into(
                    sa.pos,
                    ra,
                    walls.center[w],
                    walls.normal[w],
                    walls.half_length[w],
                    out,
                );
            }
            let found = narrow::particle_wall(
                sa.pos,
                bodies.rot[a],
                &bodies.shape[a],
                walls.center[w],
                walls.normal[w],
                walls.half_length[w],
            );
            narrow::store(found, out)
        }
    }
}
