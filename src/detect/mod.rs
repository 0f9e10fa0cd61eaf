//! Stage 2, `Detect`: pack body state, keep the Verlet list of candidate
//! pairs (broad phase), run the narrow phase on every candidate, and keep
//! contact entities in step with touching pairs (spawned on touch, updated
//! while touching, despawned on separation).

pub mod broad;
pub mod narrow;

use bevy_ecs::prelude::*;
use rayon::prelude::*;

pub use broad::{BroadPhase, Candidate};

use crate::model::*;
use crate::schedule::{SimSet, Workers};
use crate::shape::ContactPoint;

/// Adds the detection systems to `Detect`.
pub struct DetectPlugin;

impl crate::schedule::StagePlugin for DetectPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(
            (pack_bodies, detect_contacts)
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
) {
    let n = particles.iter().len();
    if bodies.len() != n {
        bodies.resize(n);
        broad.dirty = true;
    }
    let b = &mut *bodies;
    for (p, pose, vel, mass, mat) in &particles {
        let i = p.index as usize;
        b.pos[i] = pose.pos;
        b.angle[i] = pose.angle;
        b.vel[i] = vel.lin;
        b.spin[i] = vel.ang;
        b.mass[i] = mass.mass;
        b.material[i] = mat.0;
    }
    for (p, shape) in &shapes {
        let i = p.index as usize;
        b.bound[i] = shape.0.bounding_radius();
        b.shape[i] = shape.0.clone();
        broad.dirty = true;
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

/// Reads [`Bodies`], [`WallBodies`], [`Interactions`]; writes
/// [`BroadPhase`] and the contact entities (`ContactPair`,
/// `ContactGeometry`, `ContactHistory`, `ContactForce`).
pub fn detect_contacts(
    mut commands: Commands,
    mut broad: ResMut<BroadPhase>,
    bodies: Res<Bodies>,
    walls: Res<WallBodies>,
    interactions: Res<Interactions>,
    workers: Res<Workers>,
    mut geometry: Query<&mut ContactGeometry>,
) {
    if broad.needs_rebuild(&bodies, &walls) {
        for e in broad.rebuild(&bodies, &walls) {
            commands.entity(e).despawn();
        }
    }
    let found: Vec<Option<ContactPoint>> = if workers.threads() > 1 {
        workers.install(|| {
            broad
                .candidates
                .par_iter()
                .with_min_len(256)
                .map(|c| narrow_phase(c, &bodies, &walls))
                .collect()
        })
    } else {
        broad
            .candidates
            .iter()
            .map(|c| narrow_phase(c, &bodies, &walls))
            .collect()
    };
    for (c, hit) in broad.candidates.iter_mut().zip(found) {
        match (hit, c.contact) {
            (Some(cp), Some(e)) => {
                if let Ok(mut g) = geometry.get_mut(e) {
                    g.0 = cp;
                }
                c.prev_normal = Some(cp.normal);
            }
            (Some(cp), None) => {
                let mat_b = match c.b {
                    Other::Particle(j) => bodies.material[j as usize],
                    Other::Wall(w) => walls.material[w as usize],
                };
                let law = interactions.law_index(bodies.material[c.a as usize], mat_b);
                let e = commands
                    .spawn((
                        ContactPair {
                            a: c.a,
                            b: c.b,
                            law,
                        },
                        ContactGeometry(cp),
                        ContactHistory::default(),
                        ContactForce::default(),
                    ))
                    .id();
                c.contact = Some(e);
                c.prev_normal = Some(cp.normal);
            }
            (None, Some(e)) => {
                commands.entity(e).despawn();
                c.contact = None;
                c.prev_normal = None;
            }
            (None, None) => {}
        }
    }
}

#[inline]
fn narrow_phase(c: &Candidate, bodies: &Bodies, walls: &WallBodies) -> Option<ContactPoint> {
    let a = c.a as usize;
    match c.b {
        Other::Particle(j) => {
            let j = j as usize;
            narrow::particle_particle(
                bodies.pos[a],
                bodies.angle[a],
                &bodies.shape[a],
                bodies.pos[j],
                bodies.angle[j],
                &bodies.shape[j],
                c.prev_normal,
            )
        }
        Other::Wall(w) => {
            let w = w as usize;
            narrow::particle_wall(
                bodies.pos[a],
                bodies.angle[a],
                &bodies.shape[a],
                walls.center[w],
                walls.normal[w],
                walls.half_length[w],
            )
        }
    }
}
