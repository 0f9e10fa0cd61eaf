//! Stage 3, `ContactLaw`: evaluate the contacts' laws (all of them, or only
//! those `Detect` did not evaluate in its fused pass: [`FusedLaw`]) and
//! accumulate the forces on particles and walls.
//!
//! The contact components are the packed table of the hot loop: the laws
//! run over their contiguous slices (bevy's contiguous query iteration), in
//! parallel chunks on [`Workers`]; each contact's result depends only on its
//! own row, and the forces are then summed per body in a fixed order
//! ([`add_per_body`]), so the numbers do not depend on the thread count.
use bevy_ecs::entity::Entities;
use bevy_ecs::prelude::*;
use bevy_ecs::storage::TableId;
use glam::DVec2;
use rayon::prelude::*;

pub mod records;

use crate::core::{SimSet, Workers};
use crate::law::{ContactInput, ContactOutput, Interactions};
use crate::model::accumulate::{RowLoad, WallRows, add_per_body};
use crate::model::*;

/// Adds the contact-force systems to `ContactLaw`.
pub struct ContactLawPlugin;

impl crate::core::StagePlugin for ContactLawPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(
            (compute_contact_forces, apply_wall_loads)
                .chain()
                .in_set(SimSet::ContactLaw),
        );
    }
}

#[inline]
fn cross(w: f64, r: DVec2) -> DVec2 {
    DVec2::new(-w * r.y, w * r.x)
}

/// Contacts per law call (stack buffers of a task).
const BLOCK: usize = 64;

const NO_INPUT: ContactInput = ContactInput {
    overlap: 0.0,
    normal_velocity: 0.0,
    tangential_velocity: 0.0,
    relative_spin: 0.0,
    curvature_a: 1.0,
    curvature_b: 1.0,
    effective_mass: 1.0,
    thickness: 1.0,
    dt: 0.0,
    wall: false,
};

const NO_OUTPUT: ContactOutput = ContactOutput {
    normal: 0.0,
    tangential: 0.0,
    rolling: 0.0,
    stiffness: 0.0,
    sliding: false,
};

/// What the law tasks read.
pub(crate) struct Env<'a> {
    pub bodies: &'a Bodies,
    pub walls: &'a WallBodies,
    pub interactions: &'a Interactions,
    pub dt: f64,
    pub thickness: f64,
}

/// Whether `Detect` evaluates the laws of the contacts it refreshes, in the
/// same pass as their narrow phase (`schedule.fuse_contact_passes`), and
/// which rows it evaluated this step.
///
/// With fusion, a contact row's law runs while the row and its two bodies
/// are in cache, and the threads meet once less per step; each row's
/// result depends only on the row, so the numbers are the same bits.
/// `Detect` fuses only when the contacts are one table. Once its commands
/// are applied, the rows it evaluated and kept are that table's first rows
/// (despawns fill holes from the end); what it spawned follows them, or
/// sits in another table when the user gave the existing contacts an extra
/// component. `ContactLaw` evaluates everything else.
///
/// A system placed between the narrow phase and the laws (in `Detect` or
/// `ContactLaw`) would not see the fused rows in between: scenes with such
/// systems in `systems` run unfused. Code that adds systems to those
/// stages directly should set `enabled` to false.
#[derive(Resource, Debug)]
pub struct FusedLaw {
    pub enabled: bool,
    /// Set by `Detect` when it evaluated the rows of the one contact table:
    /// that table and how many of its rows survive its despawns. Taken by
    /// `ContactLaw`.
    pub evaluated: Option<EvaluatedRows>,
    /// Rows per block of the fused pass (narrow phase, then law, block by
    /// block) when the passes hint the cache
    /// ([`crate::model::Bodies::prefetching`], large samples), so that the
    /// law finds the geometry and the bodies' states the narrow phase just
    /// read in cache. [`FUSED_BLOCK`] unless a test changes it.
    pub block: usize,
}

/// Rows per block of the fused pass in large samples: what the law reads
/// of 1024 rows and their bodies (≈ 0.3 MB) stays in L2.
pub const FUSED_BLOCK: usize = 1024;

impl Default for FusedLaw {
    fn default() -> Self {
        Self {
            enabled: false,
            evaluated: None,
            block: FUSED_BLOCK,
        }
    }
}

/// The rows `Detect` evaluated: the first `rows` rows of `table`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvaluatedRows {
    pub table: TableId,
    pub rows: usize,
}

/// Evaluate a run of contacts (rows of the contact table): gather the law
/// inputs of up to [`BLOCK`] contacts into stack buffers, call each law once
/// per run of equal law (on the contacts' history slice in place), and store
/// what the row adds to its bodies ([`RowLoad`]) and, with `records` or for
/// wall rows (whose stiffness the walls' servo reads), the force
/// ([`crate::stages::contact_law::records`]).
pub(crate) fn compute_rows(
    env: &Env,
    pairs: &[ContactPair],
    geom: &[ContactGeometry],
    hist: &mut [ContactHistory],
    force: &mut [ContactForce],
    row_loads: &mut [RowLoad],
    records: bool,
) {
    let b = env.bodies;
    let mut inp = [NO_INPUT; BLOCK];
    let mut out = [NO_OUTPUT; BLOCK];
    let mut arm = [[DVec2::ZERO; 2]; BLOCK];
    for (((pairs, geom), (hist, force)), row_loads) in pairs
        .chunks(BLOCK)
        .zip(geom.chunks(BLOCK))
        .zip(hist.chunks_mut(BLOCK).zip(force.chunks_mut(BLOCK)))
        .zip(row_loads.chunks_mut(BLOCK))
    {
        gather(env, b, pairs, geom, &mut inp, &mut arm);
        run_laws(env.interactions, pairs, &inp, hist, &mut out);
        store(pairs, geom, &out, &arm, force, row_loads, records);
    }
}

/// The law inputs of a block of rows, and each row's lever arms from the
/// centres of its two bodies (zero for a wall); `b` is `env.bodies`.
#[inline(always)]
fn gather(
    env: &Env,
    b: &Bodies,
    pairs: &[ContactPair],
    geom: &[ContactGeometry],
    inp: &mut [ContactInput; BLOCK],
    arm: &mut [[DVec2; 2]; BLOCK],
) {
    for (((p, g), inp), arm) in pairs.iter().zip(geom).zip(inp).zip(arm) {
        let cp = &g.0;
        let sa = &b.state[p.a as usize];
        let nrm = cp.normal;
        let t = DVec2::new(-nrm.y, nrm.x);
        let ra = cp.point - sa.pos;
        let va = sa.vel + cross(sa.spin, ra);
        let (vb, spin_b, m_eff, rb) = match p.b {
            Other::Particle(j) => {
                let sb = &b.state[j as usize];
                let rb = cp.point - sb.pos;
                let (ma, mb) = (sa.mass, sb.mass);
                (
                    sb.vel + cross(sb.spin, rb),
                    sb.spin,
                    ma * mb / (ma + mb),
                    rb,
                )
            }
            Other::Wall(w) => (env.walls.velocity[w as usize], 0.0, sa.mass, DVec2::ZERO),
        };
        let dv = vb - va;
        *inp = ContactInput {
            overlap: cp.overlap,
            normal_velocity: dv.dot(nrm),
            tangential_velocity: dv.dot(t),
            relative_spin: spin_b - sa.spin,
            curvature_a: cp.curvature_a,
            curvature_b: cp.curvature_b,
            effective_mass: m_eff,
            thickness: env.thickness,
            dt: env.dt,
            wall: matches!(p.b, Other::Wall(_)),
        };
        *arm = [ra, rb];
    }
}

/// The laws of a block of rows (inputs `inp`, histories `hist` in place,
/// results into `out`), one call per run of equal law.
#[inline(always)]
fn run_laws(
    interactions: &Interactions,
    pairs: &[ContactPair],
    inp: &[ContactInput; BLOCK],
    hist: &mut [ContactHistory],
    out: &mut [ContactOutput; BLOCK],
) {
    let m = pairs.len();
    let mut s = 0;
    while s < m {
        let law = pairs[s].law;
        let mut e = s + 1;
        while e < m && pairs[e].law == law {
            e += 1;
        }
        interactions
            .law(law)
            .compute_batch(&inp[s..e], &mut hist[s..e], &mut out[s..e]);
        s = e;
    }
}

/// Store a block's results: each row's load on its bodies and, with
/// `records` or for a wall row, its force.
#[inline(always)]
fn store(
    pairs: &[ContactPair],
    geom: &[ContactGeometry],
    out: &[ContactOutput; BLOCK],
    arm: &[[DVec2; 2]; BLOCK],
    force: &mut [ContactForce],
    row_loads: &mut [RowLoad],
    records: bool,
) {
    for (((((p, g), res), [ra, rb]), f), row) in pairs
        .iter()
        .zip(geom)
        .zip(out)
        .zip(arm)
        .zip(force.iter_mut())
        .zip(row_loads.iter_mut())
    {
        let nrm = g.0.normal;
        let t = DVec2::new(-nrm.y, nrm.x);
        // Potential-based polygon contacts scale the law's result by
        // |∂δ/∂x| (1 otherwise); the stiffness along the normal by its square.
        let s = g.0.force_scale;
        let (fnorm, ftan, mroll) = (s * res.normal, s * res.tangential, s * res.rolling);
        let fv = nrm * fnorm + t * ftan;
        if records || matches!(p.b, Other::Wall(_)) {
            *f = ContactForce {
                normal: fnorm,
                tangential: ftan,
                rolling: mroll,
                stiffness: s * s * res.stiffness,
                force: fv,
                sliding: res.sliding,
            };
        }
        // Force fv and moment Mr act on b; −fv and −Mr on a.
        *row = RowLoad {
            force: fv,
            torque_a: -(ra.perp_dot(fv) + mroll),
            torque_b: rb.perp_dot(fv) + mroll,
        };
    }
}

/// The contact components `ContactLaw` reads and writes.
type LawRows = (
    Entity,
    &'static ContactPair,
    &'static ContactGeometry,
    &'static mut ContactHistory,
    &'static mut ContactForce,
    &'static mut RowLoad,
);

/// Reads `ContactPair`, `ContactGeometry`, [`Bodies`], [`WallBodies`],
/// [`Interactions`], [`Clock`], [`Settings`], [`Workers`], [`FusedLaw`],
/// [`crate::stages::contact_law::records::ContactRecords`];
/// writes `ContactHistory`, `ContactForce` (wall rows, and all rows on the
/// steps that write the records), `RowLoad` (all rows, or only
/// the rows `Detect` spawned when it evaluated the others) and the force accumulators of
/// [`Bodies`]/[`WallBodies`] (overwritten); adds each particle's sum to
/// its `Load`.
///
/// The laws run over the contiguous component slices of the contact table
/// in parallel chunks; each contact's result depends only on its own row.
/// Each body's forces are then summed in table order
/// ([`add_per_body`]: tasks own ranges of bodies), so the numbers do not
/// depend on the thread count. When the particles are one table in index
/// order (the usual case) the tasks of that sum also add their bodies'
/// sums to `Load`; otherwise a pass by particle index does.
#[allow(clippy::too_many_arguments)]
pub fn compute_contact_forces(
    mut bodies: ResMut<Bodies>,
    mut walls: ResMut<WallBodies>,
    interactions: Res<Interactions>,
    clock: Res<Clock>,
    settings: Res<Settings>,
    workers: Res<Workers>,
    mut fused: ResMut<FusedLaw>,
    records: Res<crate::stages::contact_law::records::ContactRecords>,
    entities: &Entities,
    mut contacts: Query<LawRows>,
    mut particle_loads: Query<(&'static Particle, &'static mut Load)>,
    mut wall_rows: Local<WallRows>,
) {
    let env = Env {
        bodies: &bodies,
        walls: &walls,
        interactions: &interactions,
        dt: clock.dt,
        thickness: settings.thickness,
    };
    let tables = contacts.contiguous_iter().map_or(0, |t| t.count());
    // The leading rows of a table that `Detect` evaluated, when it fused.
    let evaluated = fused.evaluated.take();
    evaluate_rows(
        &env,
        &workers,
        evaluated,
        entities,
        &mut contacts,
        records.due,
    );
    sum_per_body(
        &mut bodies,
        &mut walls,
        &workers,
        &contacts,
        tables,
        &mut particle_loads,
        &mut wall_rows,
    );
}

/// The laws of every contact row but the leading rows `Detect` evaluated
/// (`evaluated`), in parallel chunks of each table.
fn evaluate_rows(
    env: &Env,
    workers: &Workers,
    evaluated: Option<EvaluatedRows>,
    entities: &Entities,
    contacts: &mut Query<LawRows>,
    records_due: bool,
) {
    let done = |ents: &[Entity]| match (evaluated, ents.first()) {
        (Some(ev), Some(&e))
            if entities
                .get_spawned(e)
                .is_ok_and(|l| l.table_id == ev.table) =>
        {
            ev.rows.min(ents.len())
        }
        _ => 0,
    };
    for (ents, pairs, geom, mut hist, mut force, mut loads) in contacts
        .contiguous_iter_mut()
        .expect("contact components are table-stored")
    {
        let from = done(ents);
        if from == pairs.len() {
            continue;
        }
        let (hist, force, loads): (&mut [ContactHistory], &mut [ContactForce], &mut [RowLoad]) = (
            &mut hist.bypass_change_detection()[from..],
            &mut force.bypass_change_detection()[from..],
            &mut loads.bypass_change_detection()[from..],
        );
        let (pairs, geom) = (&pairs[from..], &geom[from..]);
        let n = pairs.len();
        let task = workers.rows_per_task(n);
        workers.install(|| {
            pairs
                .par_chunks(task)
                .zip(geom.par_chunks(task))
                .zip(hist.par_chunks_mut(task).zip(force.par_chunks_mut(task)))
                .zip(loads.par_chunks_mut(task))
                .for_each(|(((p, g), (h, f)), l)| compute_rows(env, p, g, h, f, l, records_due))
        });
    }
}

/// Each body's contact sum, in table order (`tables` contact tables):
/// bodies by ranges in parallel (each task notes its wall rows), then the
/// walls over those rows only; and the bodies' sums added to the
/// particles' `Load`s.
fn sum_per_body(
    b: &mut Bodies,
    w: &mut WallBodies,
    workers: &Workers,
    contacts: &Query<LawRows>,
    tables: usize,
    particle_loads: &mut Query<(&'static Particle, &'static mut Load)>,
    wall_rows: &mut WallRows,
) {
    for i in 0..w.len() {
        w.force[i] = DVec2::ZERO;
        w.normal_force[i] = 0.0;
        w.tangential_force[i] = 0.0;
        w.stiffness[i] = 0.0;
        w.contacts[i] = 0;
    }
    let per = workers.particles_per_task(b.len());
    let mut load_tables = particle_loads
        .contiguous_iter_mut()
        .expect("particle components are table-stored");
    let mut in_order = match (load_tables.next(), load_tables.next()) {
        (Some(t), None) if b.rows_in_order && t.0.len() == b.len() => Some(t),
        _ => None,
    };
    // The `Load`s of the particles, when they are one table in index order.
    let mut to_add: Option<&mut [Load]> = in_order.as_mut().map(|t| t.1.bypass_change_detection());
    let mut row0 = 0usize;
    for (t, (_, pairs, _, _, cforce, loads)) in contacts
        .contiguous_iter()
        .expect("contact components are table-stored")
        .enumerate()
    {
        let loads: &[RowLoad] = loads;
        let (force, torque) = (&mut b.force, &mut b.torque);
        let zero = row0 == 0;
        let wr = &mut *wall_rows;
        let pl = if t + 1 == tables { to_add.take() } else { None };
        workers.install(|| add_per_body(pairs, loads, force, torque, per, zero, wr, pl));
        add_to_walls(w, pairs, loads, cforce, &wr.rows);
        row0 += pairs.len();
    }
    if row0 == 0 {
        b.force.fill(DVec2::ZERO);
        b.torque.fill(0.0);
    }
    if to_add.is_some() || in_order.is_none() {
        add_to_loads(b, workers, particle_loads);
    }
}

/// Add the bodies' contact sums to the particles' `Load`s, by particle
/// index, in parallel chunks of the particle tables.
fn add_to_loads(b: &Bodies, workers: &Workers, loads: &mut Query<(&Particle, &mut Load)>) {
    for (particles, mut load) in loads
        .contiguous_iter_mut()
        .expect("particle components are table-stored")
    {
        // Nothing reads change ticks of the hot components: skip marking them.
        let load: &mut [Load] = load.bypass_change_detection();
        let per = workers.particles_per_task(particles.len());
        workers.install(|| {
            particles
                .par_chunks(per)
                .zip(load.par_chunks_mut(per))
                .for_each(|(particles, load)| {
                    for (p, load) in particles.iter().zip(load) {
                        let i = p.index as usize;
                        load.force += b.force[i];
                        load.torque += b.torque[i];
                    }
                })
        });
    }
}

/// Add the wall rows' loads to their walls, in table order (the normal
/// stiffness from the rows' `ContactForce`).
fn add_to_walls(
    w: &mut WallBodies,
    pairs: &[ContactPair],
    loads: &[RowLoad],
    forces: &[ContactForce],
    rows: &[u32],
) {
    for &row in rows {
        let (p, l) = (&pairs[row as usize], &loads[row as usize]);
        if let Other::Wall(k) = p.b {
            let k = k as usize;
            w.force[k] += l.force;
            w.normal_force[k] -= l.force.dot(w.normal[k]);
            w.tangential_force[k] += l.force.dot(w.tangent(k));
            w.stiffness[k] += forces[row as usize].stiffness;
            w.contacts[k] += 1;
        }
    }
}

/// Reads the accumulators of [`WallBodies`]; sets `WallLoad` (and its
/// running sums).
pub fn apply_wall_loads(walls: Res<WallBodies>, mut wall_loads: Query<(&Wall, &mut WallLoad)>) {
    for (wall, mut wl) in &mut wall_loads {
        let k = wall.index as usize;
        wl.force = walls.force[k];
        wl.normal_force = walls.normal_force[k];
        wl.tangential_force = walls.tangential_force[k];
        wl.stiffness = walls.stiffness[k];
        wl.contacts = walls.contacts[k];
        wl.sum_normal += wl.normal_force;
        wl.sum_tangential += wl.tangential_force;
        wl.samples += 1;
    }
}
