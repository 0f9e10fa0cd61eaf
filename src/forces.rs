//! Stage 3, `ContactLaw`: evaluate each contact's law and accumulate the
//! forces on particles and walls.
//!
//! The laws run over the packed contact table of [`BroadPhase`] (rows in
//! candidate order), in parallel chunks on [`Workers`]; each contact's
//! result depends only on its own row, and the forces are then summed
//! serially in candidate order, so the numbers do not depend on the thread
//! count. Finally the table is mirrored into the contact components.
use bevy_ecs::prelude::*;
use glam::DVec2;
use rayon::prelude::*;

use crate::detect::{BroadPhase, CHUNK, Candidate, ContactSlot};
use crate::law::{ContactInput, ContactOutput};
use crate::model::*;
use crate::schedule::{SimSet, Workers};
use crate::shape::ContactPoint;

/// Adds the contact-force systems to `ContactLaw`.
pub struct ContactLawPlugin;

impl crate::schedule::StagePlugin for ContactLawPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(
            (compute_contact_forces, apply_contact_loads)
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

/// What the tasks read.
struct Env<'a> {
    bodies: &'a Bodies,
    walls: &'a WallBodies,
    interactions: &'a Interactions,
    dt: f64,
    thickness: f64,
}

/// The rows of one task (a chunk of the candidate list).
struct Rows<'a> {
    cands: &'a [Candidate],
    geom: &'a [ContactPoint],
    touching: &'a [bool],
    law: &'a [u16],
    hist: &'a mut [ContactHistory],
    force: &'a mut [ContactForce],
    torque: &'a mut [[f64; 2]],
}

/// Evaluate the touching rows of one chunk: gather the law inputs of up to
/// [`BLOCK`] contacts into stack buffers, call each law once per run of
/// equal law, and store force, torques and history.
fn compute_rows(env: &Env, rows: Rows) {
    let b = env.bodies;
    let mut inp = [NO_INPUT; BLOCK];
    let mut hist = [ContactHistory::default(); BLOCK];
    let mut out = [NO_OUTPUT; BLOCK];
    let mut row = [0u32; BLOCK];
    let mut arm = [[DVec2::ZERO; 2]; BLOCK];
    let n = rows.cands.len();
    let mut i0 = 0;
    while i0 < n {
        // Gather.
        let mut k = 0;
        let mut i = i0;
        while i < n && k < BLOCK {
            if rows.touching[i] {
                let c = &rows.cands[i];
                let cp = &rows.geom[i];
                let a = c.a as usize;
                let nrm = cp.normal;
                let t = DVec2::new(-nrm.y, nrm.x);
                let ra = cp.point - b.pos[a];
                let va = b.vel[a] + cross(b.spin[a], ra);
                let (vb, spin_b, m_eff, rb) = match c.b {
                    Other::Particle(j) => {
                        let j = j as usize;
                        let rb = cp.point - b.pos[j];
                        let (ma, mb) = (b.mass[a], b.mass[j]);
                        (
                            b.vel[j] + cross(b.spin[j], rb),
                            b.spin[j],
                            ma * mb / (ma + mb),
                            rb,
                        )
                    }
                    Other::Wall(w) => (env.walls.velocity[w as usize], 0.0, b.mass[a], DVec2::ZERO),
                };
                let dv = vb - va;
                inp[k] = ContactInput {
                    overlap: cp.overlap,
                    normal_velocity: dv.dot(nrm),
                    tangential_velocity: dv.dot(t),
                    relative_spin: spin_b - b.spin[a],
                    curvature_a: cp.curvature_a,
                    curvature_b: cp.curvature_b,
                    effective_mass: m_eff,
                    thickness: env.thickness,
                    dt: env.dt,
                    wall: matches!(c.b, Other::Wall(_)),
                };
                hist[k] = rows.hist[i];
                arm[k] = [ra, rb];
                row[k] = i as u32;
                k += 1;
            }
            i += 1;
        }
        i0 = i;
        // Laws, one call per run of equal law.
        let mut s = 0;
        while s < k {
            let law = rows.law[row[s] as usize];
            let mut e = s + 1;
            while e < k && rows.law[row[e] as usize] == law {
                e += 1;
            }
            env.interactions.law(law).compute_batch(
                &inp[s..e],
                &mut hist[s..e],
                &mut out[s..e],
            );
            s = e;
        }
        // Store.
        for m in 0..k {
            let i = row[m] as usize;
            let res = &out[m];
            let nrm = rows.geom[i].normal;
            let t = DVec2::new(-nrm.y, nrm.x);
            let f = nrm * res.normal + t * res.tangential;
            rows.hist[i] = hist[m];
            rows.force[i] = ContactForce {
                normal: res.normal,
                tangential: res.tangential,
                rolling: res.rolling,
                stiffness: res.stiffness,
                force: f,
                sliding: res.sliding,
            };
            let [ra, rb] = arm[m];
            // Force f and moment Mr act on b; −f and −Mr on a.
            rows.torque[i] = [
                -(ra.perp_dot(f) + res.rolling),
                rb.perp_dot(f) + res.rolling,
            ];
        }
    }
}

/// Reads [`BroadPhase`] (candidates, contact geometry), [`Bodies`],
/// [`WallBodies`], [`Interactions`], [`Clock`], [`Settings`], [`Workers`];
/// writes the contact table's history, force and torque rows, the force
/// accumulators of [`Bodies`]/[`WallBodies`] (cleared first), and the
/// `ContactGeometry`, `ContactHistory` and `ContactForce` of every contact
/// entity (the history without change detection: see `detect_contacts`).
#[allow(clippy::too_many_arguments)]
pub fn compute_contact_forces(
    mut bodies: ResMut<Bodies>,
    mut walls: ResMut<WallBodies>,
    mut broad: ResMut<BroadPhase>,
    interactions: Res<Interactions>,
    clock: Res<Clock>,
    settings: Res<Settings>,
    workers: Res<Workers>,
    mut contacts: Query<(
        &ContactSlot,
        &mut ContactGeometry,
        &mut ContactHistory,
        &mut ContactForce,
    )>,
) {
    let BroadPhase {
        candidates, table, ..
    } = &mut *broad;
    {
        let env = Env {
            bodies: &bodies,
            walls: &walls,
            interactions: &interactions,
            dt: clock.dt,
            thickness: settings.thickness,
        };
        let rows = |(((((cands, geom), touching), law), hist), (force, torque))| Rows {
            cands,
            geom,
            touching,
            law,
            hist,
            force,
            torque,
        };
        if workers.threads() > 1 {
            workers.install(|| {
                candidates
                    .par_chunks(CHUNK)
                    .zip(table.geom.par_chunks(CHUNK))
                    .zip(table.touching.par_chunks(CHUNK))
                    .zip(table.law.par_chunks(CHUNK))
                    .zip(table.hist.par_chunks_mut(CHUNK))
                    .zip(
                        table
                            .force
                            .par_chunks_mut(CHUNK)
                            .zip(table.torque.par_chunks_mut(CHUNK)),
                    )
                    .for_each(|r| compute_rows(&env, rows(r)))
            });
        } else {
            candidates
                .chunks(CHUNK)
                .zip(table.geom.chunks(CHUNK))
                .zip(table.touching.chunks(CHUNK))
                .zip(table.law.chunks(CHUNK))
                .zip(table.hist.chunks_mut(CHUNK))
                .zip(
                    table
                        .force
                        .chunks_mut(CHUNK)
                        .zip(table.torque.chunks_mut(CHUNK)),
                )
                .for_each(|r| compute_rows(&env, rows(r)));
        }
    }
    // Serial accumulation in candidate order (deterministic).
    let b = &mut *bodies;
    b.force.iter_mut().for_each(|f| *f = DVec2::ZERO);
    b.torque.iter_mut().for_each(|t| *t = 0.0);
    let w = &mut *walls;
    for i in 0..w.len() {
        w.force[i] = DVec2::ZERO;
        w.normal_force[i] = 0.0;
        w.tangential_force[i] = 0.0;
        w.stiffness[i] = 0.0;
        w.contacts[i] = 0;
    }
    for (i, c) in candidates.iter().enumerate() {
        if !table.touching[i] {
            continue;
        }
        let f = table.force[i].force;
        let [ta, tb] = table.torque[i];
        let a = c.a as usize;
        b.force[a] -= f;
        b.torque[a] += ta;
        match c.b {
            Other::Particle(j) => {
                let j = j as usize;
                b.force[j] += f;
                b.torque[j] += tb;
            }
            Other::Wall(k) => {
                let k = k as usize;
                w.force[k] += f;
                w.normal_force[k] -= f.dot(w.normal[k]);
                w.tangential_force[k] += f.dot(w.tangent(k));
                w.stiffness[k] += table.force[i].stiffness;
                w.contacts[k] += 1;
            }
        }
    }
    // Mirror the table into the components.
    for (slot, mut g, mut h, mut f) in &mut contacts {
        let i = slot.0 as usize;
        if i < table.len() {
            g.0 = table.geom[i];
            *h.bypass_change_detection() = table.hist[i];
            *f = table.force[i];
        }
    }
}

/// Reads the accumulators of [`Bodies`]/[`WallBodies`]; adds to `Load` and
/// sets `WallLoad`.
pub fn apply_contact_loads(
    bodies: Res<Bodies>,
    walls: Res<WallBodies>,
    mut loads: Query<(&Particle, &mut Load)>,
    mut wall_loads: Query<(&Wall, &mut WallLoad)>,
) {
    for (p, mut load) in &mut loads {
        let i = p.index as usize;
        load.force += bodies.force[i];
        load.torque += bodies.torque[i];
    }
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
