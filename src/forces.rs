//! Stage 3, `ContactLaw`: evaluate each contact's law and accumulate the
//! forces on particles and walls.
use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::law::ContactInput;
use crate::model::*;
use crate::schedule::SimSet;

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

/// Reads `ContactPair`, `ContactGeometry`, [`Bodies`], [`WallBodies`],
/// [`Interactions`], [`Clock`], [`Settings`]; writes `ContactHistory`,
/// `ContactForce` and the force accumulators of [`Bodies`]/[`WallBodies`].
pub fn compute_contact_forces(
    mut bodies: ResMut<Bodies>,
    mut walls: ResMut<WallBodies>,
    interactions: Res<Interactions>,
    clock: Res<Clock>,
    settings: Res<Settings>,
    mut contacts: Query<(
        &ContactPair,
        &ContactGeometry,
        &mut ContactHistory,
        &mut ContactForce,
    )>,
) {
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
    let dt = clock.dt;
    let thickness = settings.thickness;
    for (pair, geom, mut hist, mut out) in &mut contacts {
        let cp = geom.0;
        let a = pair.a as usize;
        let n = cp.normal;
        let t = DVec2::new(-n.y, n.x);
        let ra = cp.point - b.pos[a];
        let va = b.vel[a] + cross(b.spin[a], ra);
        let (vb, spin_b, m_eff) = match pair.b {
            Other::Particle(j) => {
                let j = j as usize;
                let rb = cp.point - b.pos[j];
                let ma = b.mass[a];
                let mb = b.mass[j];
                (
                    b.vel[j] + cross(b.spin[j], rb),
                    b.spin[j],
                    ma * mb / (ma + mb),
                )
            }
            Other::Wall(k) => (w.velocity[k as usize], 0.0, b.mass[a]),
        };
        let dv = vb - va;
        let input = ContactInput {
            overlap: cp.overlap,
            normal_velocity: dv.dot(n),
            tangential_velocity: dv.dot(t),
            relative_spin: spin_b - b.spin[a],
            curvature_a: cp.curvature_a,
            curvature_b: cp.curvature_b,
            effective_mass: m_eff,
            thickness,
            dt,
            wall: matches!(pair.b, Other::Wall(_)),
        };
        let res = interactions.law(pair.law).compute(&input, &mut hist);
        let f = n * res.normal + t * res.tangential;
        *out = ContactForce {
            normal: res.normal,
            tangential: res.tangential,
            rolling: res.rolling,
            stiffness: res.stiffness,
            force: f,
            sliding: res.sliding,
        };
        // Force f and moment Mr act on b; −f and −Mr on a.
        b.force[a] -= f;
        b.torque[a] -= ra.perp_dot(f) + res.rolling;
        match pair.b {
            Other::Particle(j) => {
                let j = j as usize;
                let rb = cp.point - b.pos[j];
                b.force[j] += f;
                b.torque[j] += rb.perp_dot(f) + res.rolling;
            }
            Other::Wall(k) => {
                let k = k as usize;
                w.force[k] += f;
                w.normal_force[k] -= f.dot(w.normal[k]);
                w.tangential_force[k] += f.dot(w.tangent(k));
                w.stiffness[k] += res.stiffness;
                w.contacts[k] += 1;
            }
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
