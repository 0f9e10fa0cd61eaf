//! Stage 2, `Detect`: pack body state, keep the Verlet list of candidate
//! pairs (broad phase), run the narrow phase on every candidate, and keep
//! contact entities in step with touching pairs (spawned on touch, updated
//! while touching, despawned on separation).
//!
//! [`pack_bodies`] (`pack.rs`) copies the bodies' state; [`detect_contacts`]
//! keeps the list ([`broad`]), refreshes the existing contacts (`refresh.rs`)
//! and finds the new touches (`touch.rs`), both through `narrow_phase`.

pub mod broad;
pub mod narrow;
mod pack;
mod refresh;
mod touch;

use bevy_ecs::prelude::*;
use rayon::prelude::*;

pub use broad::{BroadPhase, Candidate};
pub use pack::pack_bodies;
pub use touch::{CERTIFIED_SHARE, MIN_CERTIFIED_GAP};

use crate::core::{SimSet, Workers};
use crate::law::Interactions;
use crate::model::accumulate::RowLoad;
use crate::model::*;
use crate::shape::{ContactPoint, disk};
use crate::stages::contact_law::records::ContactRecords;
use crate::stages::contact_law::{Env, EvaluatedRows, FusedLaw, compute_rows};
use bevy_ecs::entity::Entities;
use bevy_ecs::storage::TableId;
use glam::DVec2;
use refresh::refresh_rows;
use touch::new_touches;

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
pub use crate::core::CHUNK;

/// The contact components `Detect` reads and writes.
type ContactRows = (
    Entity,
    &'static mut ContactPair,
    &'static mut ContactGeometry,
    &'static mut ContactHistory,
    &'static mut ContactForce,
    &'static mut RowLoad,
);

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
    records: Res<ContactRecords>,
    entity_locations: &Entities,
    mut contacts: Query<ContactRows>,
    mut scratch: Local<DetectScratch>,
) {
    let bp = &mut *broad;
    let scratch = &mut *scratch;
    scratch.orphans.clear();
    keep_list(bp, &bodies, &walls, &workers, &mut scratch.orphans);
    scratch.ended.clear();
    if bp.apart_until.len() != bp.candidates.len() {
        // A list not made by `rebuild` (restored from a checkpoint): nothing
        // known yet, and travel counted from here. (The zips of the passes
        // stop at the shorter side.)
        bp.reset_certificates(&bodies);
    }
    let env = Env {
        bodies: &bodies,
        walls: &walls,
        interactions: &interactions,
        dt: clock.dt,
        thickness: settings.thickness,
    };
    let fuse = (fused.enabled, fused.block.max(1), records.due);
    let fused_table = narrow_phases(
        &mut contacts,
        bp,
        &env,
        &workers,
        fuse,
        entity_locations,
        scratch,
    );

    // 3. Serial, in a fixed order: despawn orphans (pairs that left the
    // list) and separated contacts (table order), spawn new contacts
    // (candidate order).
    let despawned = despawn_separated(
        &mut commands,
        bp,
        &mut contacts,
        &scratch.orphans,
        &scratch.ended,
    );
    spawn_touches(&mut commands, bp, &env, &scratch.hits);
    // Despawns fill the holes from the end: the evaluated rows that stay
    // are the table's first ones once the commands apply.
    fused.evaluated = fused_table.map(|(table, n)| EvaluatedRows {
        table,
        rows: n.saturating_sub(despawned),
    });
}

/// Rebuild the Verlet list when a body moved more than the skin allows
/// (the displacement `pack_bodies` measured while copying, or a pass of
/// its own), listing in `orphans` the contacts whose pairs left it.
fn keep_list(
    bp: &mut BroadPhase,
    bodies: &Bodies,
    walls: &WallBodies,
    workers: &Workers,
    orphans: &mut Vec<Entity>,
) {
    let per = workers.particles_per_task(bodies.len());
    let rebuild = match bp.packed_moved_sq.take() {
        // `pack_bodies` measured the displacements while copying.
        Some(moved_sq) => bp.needs_rebuild_moved(bodies, walls, moved_sq),
        None => workers.install(|| bp.needs_rebuild(bodies, walls, per)),
    };
    if rebuild {
        bp.rebuild(bodies, walls, orphans);
    }
}

/// The narrow phases of the step, into `scratch.ended` and `scratch.hits`.
/// First, existing contacts: refresh their geometry in place; list the rows
/// (numbered across tables) that no longer touch. Second, candidates without
/// a contact: do they touch now? (Listed with their geometry, in candidate
/// order.) The two passes are independent; when the contacts are in one
/// table and both passes split into the same number of tasks (the usual
/// case), each task does its share of both ([`fused_pass`]), so the threads
/// meet once instead of twice.
///
/// `fuse`: [`FusedLaw::enabled`], its block (at least 1) and whether the
/// step writes the records. The table whose rows the fused pass evaluated,
/// and its length.
fn narrow_phases(
    contacts: &mut Query<ContactRows>,
    bp: &mut BroadPhase,
    env: &Env,
    workers: &Workers,
    fuse: (bool, usize, bool),
    entity_locations: &Entities,
    scratch: &mut DetectScratch,
) -> Option<(TableId, usize)> {
    let DetectScratch {
        ended_per_task,
        ended,
        hits_per_task,
        hits,
        geom_per_task,
        ..
    } = scratch;
    let mut cands = CandidateRows {
        list: &bp.candidates,
        until: &mut bp.apart_until,
        certs: bp.certify.then_some(&bp.travel[..]),
    };
    let cand_per = workers.rows_per_task(cands.list.len());
    let cand_tasks = cands.list.len().div_ceil(cand_per);
    hits_per_task.resize_with(cand_tasks, Vec::new);
    let one_table = contacts.contiguous_iter().is_ok_and(|t| t.count() == 1);
    let mut candidates_done = false;
    // The table whose rows the fused pass evaluated, and its length.
    let mut fused_table: Option<(TableId, usize)> = None;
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
            let plan = FusePlan::new(row0, per_task, cand_per, fuse, env.bodies);
            geom_per_task.resize_with(tasks, Vec::new);
            candidates_done = true;
            if plan.laws {
                fused_table = table_of(entities, entity_locations);
            }
            let rows = TableRows {
                pairs,
                geom,
                hist: hist.bypass_change_detection(),
                force: force.bypass_change_detection(),
                loads: loads.bypass_change_detection(),
            };
            let lists = (
                &mut **ended_per_task,
                &mut **hits_per_task,
                &mut **geom_per_task,
            );
            fused_pass(workers, env, &plan, rows, cands.reborrow(), lists);
        } else {
            refresh_pass(workers, env, pairs, geom, row0, per_task, ended_per_task);
        }
        for t in &ended_per_task[..tasks] {
            ended.extend_from_slice(t);
        }
        row0 += n;
    }
    if !candidates_done {
        touches_pass(workers, env, cands, cand_per, hits_per_task);
    }
    hits.clear();
    for t in &hits_per_task[..cand_tasks] {
        hits.extend_from_slice(t);
    }
    fused_table
}

/// One contact table's component slices, or one task's share of them.
struct TableRows<'a> {
    pairs: &'a mut [ContactPair],
    geom: &'a mut [ContactGeometry],
    hist: &'a mut [ContactHistory],
    force: &'a mut [ContactForce],
    loads: &'a mut [RowLoad],
}

/// The Verlet list's candidates, their separation certificates
/// (`BroadPhase::apart_until`) and, when certifying, the bodies' travel.
struct CandidateRows<'a> {
    list: &'a [Candidate],
    until: &'a mut [f64],
    certs: Option<&'a [f64]>,
}

/// The table of the contacts `entities` (its first row's) and their
/// number.
fn table_of(entities: &[Entity], locations: &Entities) -> Option<(TableId, usize)> {
    entities
        .first()
        .and_then(|&e| locations.get_spawned(e).ok())
        .map(|l| (l.table_id, entities.len()))
}

impl CandidateRows<'_> {
    /// The same rows, borrowed for one pass.
    fn reborrow(&mut self) -> CandidateRows<'_> {
        CandidateRows {
            list: self.list,
            until: self.until,
            certs: self.certs,
        }
    }
}

/// How [`fused_pass`] splits and evaluates one contact table.
struct FusePlan {
    /// The table's first row, numbered across tables.
    row0: usize,
    /// Rows per task of the table.
    per_task: usize,
    /// Candidates per task of the list.
    cand_per: usize,
    /// Each task's rows get their law right after their narrow phase
    /// ([`FusedLaw::enabled`]; rows that stopped touching too: they are
    /// despawned later, with what the law wrote).
    laws: bool,
    /// Rows per block of a large sample ([`FusedLaw::block`], at least 1).
    block: usize,
    /// A large sample's block keeps its geometry in the task's buffer, not
    /// in the table.
    geom_in_block: bool,
    /// The step writes the contact records.
    records_due: bool,
}

impl FusePlan {
    /// The plan of a table whose first row is `row0`; `fuse` is
    /// [`FusedLaw::enabled`], its block (at least 1), and whether the step
    /// writes the records. Disk samples keep their contacts' geometry in a
    /// buffer of the block on the steps that write no records: only the
    /// law reads it (polygon pairs read last step's normal from the
    /// record).
    fn new(
        row0: usize,
        per_task: usize,
        cand_per: usize,
        (laws, block, records_due): (bool, usize, bool),
        bodies: &Bodies,
    ) -> Self {
        FusePlan {
            row0,
            per_task,
            cand_per,
            laws,
            block,
            geom_in_block: !records_due && !bodies.any_polygon,
            records_due,
        }
    }
}

/// Per task of [`fused_pass`]: its ended rows, its new touches, and its
/// block's geometry buffer.
type TaskLists<'a> = (
    &'a mut [Vec<u32>],
    &'a mut [Vec<(u32, ContactPoint)>],
    &'a mut [Vec<ContactGeometry>],
);

/// Both narrow-phase passes over one table and the candidate list, split
/// into the same tasks: each task refreshes its rows (and evaluates their
/// laws, with `plan.laws`), then tests its candidates.
fn fused_pass(
    workers: &Workers,
    env: &Env,
    plan: &FusePlan,
    rows: TableRows,
    cands: CandidateRows,
    (ended_per_task, hits_per_task, geom_per_task): TaskLists,
) {
    let (b, w) = (env.bodies, env.walls);
    let (per_task, cand_per) = (plan.per_task, plan.cand_per);
    let certs = cands.certs;
    workers.install(|| {
        rows.pairs
            .par_chunks_mut(per_task)
            .zip(rows.geom.par_chunks_mut(per_task))
            .zip(ended_per_task.par_iter_mut())
            .zip(cands.list.par_chunks(cand_per))
            .zip(cands.until.par_chunks_mut(cand_per))
            .zip(hits_per_task.par_iter_mut())
            .zip(rows.hist.par_chunks_mut(per_task))
            .zip(rows.force.par_chunks_mut(per_task))
            .zip(rows.loads.par_chunks_mut(per_task))
            .zip(geom_per_task.par_iter_mut())
            .enumerate()
            .for_each(
                |(t, (((((((((pairs, geom), ended), cands), until), hits), h), f), l), buf))| {
                    let first = plan.row0 + t * per_task;
                    ended.clear();
                    if plan.laws {
                        let rows = TableRows {
                            pairs,
                            geom,
                            hist: h,
                            force: f,
                            loads: l,
                        };
                        fused_rows(env, plan, rows, buf, first, ended);
                    } else {
                        refresh_rows(pairs, geom, first, b, w, ended);
                    }
                    let first = t * cand_per;
                    new_touches(cands, until, certs, first, b, w, hits);
                },
            )
    });
}

/// One task's rows of [`fused_pass`] with laws (table rows `first..`):
/// narrow phase, then law. Block by block in large samples, so that the
/// law finds the geometry and the bodies' states the narrow phase just read
/// in cache.
#[inline(always)]
fn fused_rows(
    env: &Env,
    plan: &FusePlan,
    rows: TableRows,
    buf: &mut Vec<ContactGeometry>,
    first: usize,
    ended: &mut Vec<u32>,
) {
    let (b, w) = (env.bodies, env.walls);
    let TableRows {
        pairs,
        geom,
        hist,
        force,
        loads,
    } = rows;
    let (block, in_block) = if b.prefetching() {
        (plan.block, plan.geom_in_block)
    } else {
        (pairs.len().max(1), false)
    };
    if in_block {
        buf.resize(block, ContactGeometry(ContactPoint::NONE));
    }
    for (k, ((((pairs, geom), h), f), l)) in pairs
        .chunks_mut(block)
        .zip(geom.chunks_mut(block))
        .zip(hist.chunks_mut(block))
        .zip(force.chunks_mut(block))
        .zip(loads.chunks_mut(block))
        .enumerate()
    {
        let first = first + k * block;
        let geom = if in_block {
            &mut buf[..pairs.len()]
        } else {
            geom
        };
        refresh_rows(pairs, geom, first, b, w, ended);
        compute_rows(env, pairs, geom, h, f, l, plan.records_due);
    }
}

/// The narrow phase of one table's contacts alone (rows numbered from
/// `row0`, `per_task` per task).
fn refresh_pass(
    workers: &Workers,
    env: &Env,
    pairs: &mut [ContactPair],
    geom: &mut [ContactGeometry],
    row0: usize,
    per_task: usize,
    ended_per_task: &mut [Vec<u32>],
) {
    let (b, w) = (env.bodies, env.walls);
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

/// The new touches of the candidate list alone (`cand_per` per task).
fn touches_pass(
    workers: &Workers,
    env: &Env,
    cands: CandidateRows,
    cand_per: usize,
    hits_per_task: &mut [Vec<(u32, ContactPoint)>],
) {
    let (b, w) = (env.bodies, env.walls);
    let certs = cands.certs;
    workers.install(|| {
        cands
            .list
            .par_chunks(cand_per)
            .zip(cands.until.par_chunks_mut(cand_per))
            .zip(hits_per_task.par_iter_mut())
            .enumerate()
            .for_each(|(t, ((cands, until), hits))| {
                new_touches(cands, until, certs, t * cand_per, b, w, hits)
            })
    });
}

/// Despawn the `orphans` (pairs that left the list), then the contacts of
/// the `ended` rows (ascending, numbered across tables) in table order;
/// how many were despawned.
fn despawn_separated(
    commands: &mut Commands,
    bp: &mut BroadPhase,
    contacts: &mut Query<ContactRows>,
    orphans: &[Entity],
    ended: &[u32],
) -> usize {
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
    despawned
}

/// Spawn a contact for each of the new touches `hits` (candidate
/// positions with their geometry), in candidate order.
fn spawn_touches(
    commands: &mut Commands,
    bp: &mut BroadPhase,
    env: &Env,
    hits: &[(u32, ContactPoint)],
) {
    let (b, w) = (env.bodies, env.walls);
    for &(i, cp) in hits.iter() {
        let c = &mut bp.candidates[i as usize];
        let mat_b = match c.b {
            Other::Particle(j) => b.material[j as usize],
            Other::Wall(k) => w.material[k as usize],
        };
        let law = env.interactions.law_index(b.material[c.a as usize], mat_b);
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
}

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
