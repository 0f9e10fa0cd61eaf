//! Stage 3, `ContactLaw`: evaluate each contact's law and accumulate the
//! forces on particles and walls.
//!
//! The contact components are the packed table of the hot loop: the laws
//! run over their contiguous slices (bevy's contiguous query iteration), in
//! parallel chunks on [`Workers`]; each contact's result depends only on its
//! own row, and the forces are then summed serially in table order, so the
//! numbers do not depend on the thread count.
use bevy_ecs::prelude::*;
use glam::DVec2;
use rayon::prelude::*;

use crate::detect::CHUNK;
use crate::law::{ContactInput, ContactOutput};
use crate::model::*;
use crate::schedule::{SimSet, Workers};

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

/// Evaluate a run of contacts (rows of the contact table): gather the law
/// inputs of up to [`BLOCK`] contacts into stack buffers, call each law once
/// per run of equal law (on the contacts' history slice in place), and store
/// the force and the torques on a and b.
fn compute_rows(
    env: &Env,
    pairs: &[ContactPair],
    geom: &[ContactGeometry],
    hist: &mut [ContactHistory],
    force: &mut [ContactForce],
    torque: &mut [[f64; 2]],
) {
    let b = env.bodies;
    let mut inp = [NO_INPUT; BLOCK];
    let mut out = [NO_OUTPUT; BLOCK];
    let mut arm = [[DVec2::ZERO; 2]; BLOCK];
    for (((pairs, geom), (hist, force)), torque) in pairs
        .chunks(BLOCK)
        .zip(geom.chunks(BLOCK))
        .zip(hist.chunks_mut(BLOCK).zip(force.chunks_mut(BLOCK)))
        .zip(torque.chunks_mut(BLOCK))
    {
        let m = pairs.len();
        // Gather.
        for (((p, g), inp), arm) in pairs.iter().zip(geom).zip(&mut inp).zip(&mut arm) {
            let cp = &g.0;
            let a = p.a as usize;
            let nrm = cp.normal;
            let t = DVec2::new(-nrm.y, nrm.x);
            let ra = cp.point - b.pos[a];
            let va = b.vel[a] + cross(b.spin[a], ra);
            let (vb, spin_b, m_eff, rb) = match p.b {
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
            *inp = ContactInput {
                overlap: cp.overlap,
                normal_velocity: dv.dot(nrm),
                tangential_velocity: dv.dot(t),
                relative_spin: spin_b - b.spin[a],
                curvature_a: cp.curvature_a,
                curvature_b: cp.curvature_b,
                effective_mass: m_eff,
                thickness: env.thickness,
                dt: env.dt,
                wall: matches!(p.b, Other::Wall(_)),
            };
            *arm = [ra, rb];
        }
        // Laws, one call per run of equal law.
        let mut s = 0;
        while s < m {
            let law = pairs[s].law;
            let mut e = s + 1;
            while e < m && pairs[e].law == law {
                e += 1;
            }
            env.interactions
                .law(law)
                .compute_batch(&inp[s..e], &mut hist[s..e], &mut out[s..e]);
            s = e;
        }
        // Store.
        for ((((g, res), [ra, rb]), f), tq) in geom
            .iter()
            .zip(&out)
            .zip(&arm)
            .zip(force.iter_mut())
            .zip(torque.iter_mut())
        {
            let nrm = g.0.normal;
            let t = DVec2::new(-nrm.y, nrm.x);
            // Potential-based polygon contacts scale the law's result by
            // |∂δ/∂x| (1 otherwise); the stiffness along the normal by its square.
            let s = g.0.force_scale;
            let (fnorm, ftan, mroll) = (s * res.normal, s * res.tangential, s * res.rolling);
            let fv = nrm * fnorm + t * ftan;
            *f = ContactForce {
                normal: fnorm,
                tangential: ftan,
                rolling: mroll,
                stiffness: s * s * res.stiffness,
                force: fv,
                sliding: res.sliding,
            };
            // Force fv and moment Mr act on b; −fv and −Mr on a.
            *tq = [-(ra.perp_dot(fv) + mroll), rb.perp_dot(fv) + mroll];
        }
    }
}

/// Reads `ContactPair`, `ContactGeometry`, [`Bodies`], [`WallBodies`],
/// [`Interactions`], [`Clock`], [`Settings`], [`Workers`]; writes
/// `ContactHistory`, `ContactForce` and the force accumulators of
/// [`Bodies`]/[`WallBodies`] (cleared first).
///
/// The laws run over the contiguous component slices of the contact table
/// in parallel chunks; each contact's result depends only on its own row.
/// The forces are then summed serially in table order, so the numbers do
/// not depend on the thread count.
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn compute_contact_forces(
    mut bodies: ResMut<Bodies>,
    mut walls: ResMut<WallBodies>,
    interactions: Res<Interactions>,
    clock: Res<Clock>,
    settings: Res<Settings>,
    workers: Res<Workers>,
    mut contacts: Query<(
        &ContactPair,
        &ContactGeometry,
        &mut ContactHistory,
        &mut ContactForce,
    )>,
    mut torque: Local<Vec<[f64; 2]>>,
) {
    let env = Env {
        bodies: &bodies,
        walls: &walls,
        interactions: &interactions,
        dt: clock.dt,
        thickness: settings.thickness,
    };
    let parallel = workers.threads() > 1;
    let n: usize = contacts.iter().len();
    torque.resize(n, [0.0; 2]);
    let mut row0 = 0usize;
    for (pairs, geom, mut hist, mut force) in contacts
        .contiguous_iter_mut()
        .expect("contact components are table-stored")
    {
        let n = pairs.len();
        let (hist, force): (&mut [ContactHistory], &mut [ContactForce]) = (&mut hist, &mut force);
        let torque = &mut torque[row0..row0 + n];
        if parallel {
            workers.install(|| {
                pairs
                    .par_chunks(CHUNK)
                    .zip(geom.par_chunks(CHUNK))
                    .zip(hist.par_chunks_mut(CHUNK).zip(force.par_chunks_mut(CHUNK)))
                    .zip(torque.par_chunks_mut(CHUNK))
                    .for_each(|(((p, g), (h, f)), t)| compute_rows(&env, p, g, h, f, t))
            });
        } else {
            compute_rows(&env, pairs, geom, hist, force, torque);
        }
        row0 += n;
    }

    // Serial accumulation in table order (deterministic).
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
    let mut row0 = 0usize;
    for (pairs, _, _, force) in contacts
        .contiguous_iter_mut()
        .expect("contact components are table-stored")
    {
        let n = pairs.len();
        for ((p, cf), &[ta, tb]) in pairs.iter().zip(force.iter()).zip(&torque[row0..row0 + n]) {
            let f = cf.force;
            let a = p.a as usize;
            b.force[a] -= f;
            b.torque[a] += ta;
            match p.b {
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
                    w.stiffness[k] += cf.stiffness;
                    w.contacts[k] += 1;
                }
            }
        }
        row0 += n;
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
    for (particles, mut load) in loads
        .contiguous_iter_mut()
        .expect("particle components are table-stored")
    {
        let load: &mut [Load] = &mut load;
        for (p, load) in particles.iter().zip(load) {
            let i = p.index as usize;
            load.force += bodies.force[i];
            load.torque += bodies.torque[i];
        }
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
