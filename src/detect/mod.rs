//! Stage 2, `Detect`: pack body state, keep the Verlet list of candidate
//! pairs (broad phase), run the narrow phase on every candidate, and keep
//! contact entities in step with touching pairs (spawned on touch, updated
//! while touching, despawned on separation).

pub mod broad;
pub mod narrow;

use bevy_ecs::prelude::*;
use rayon::prelude::*;

pub use broad::{BroadPhase, Candidate, ContactTable};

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

/// Index of a contact entity's row in [`BroadPhase::candidates`] and
/// [`BroadPhase::table`] (kept up to date across Verlet rebuilds).
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct ContactSlot(pub u32);

/// Candidates per parallel task of the narrow phase and the contact laws.
pub const CHUNK: usize = 512;

/// Reads [`Bodies`], [`WallBodies`], [`Interactions`], `ContactHistory`
/// (only where another system changed it since the last step); writes
/// [`BroadPhase`] (candidates and contact table) and spawns/despawns the
/// contact entities (`ContactPair`, `ContactGeometry`, `ContactHistory`,
/// `ContactForce`, [`ContactSlot`]). The components of continuing contacts
/// are refreshed at the end of `ContactLaw` (`compute_contact_forces`).
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn detect_contacts(
    mut commands: Commands,
    mut broad: ResMut<BroadPhase>,
    bodies: Res<Bodies>,
    walls: Res<WallBodies>,
    interactions: Res<Interactions>,
    workers: Res<Workers>,
    mut contacts: ParamSet<(
        Query<(&ContactSlot, &ContactHistory), Changed<ContactHistory>>,
        Query<&mut ContactSlot>,
    )>,
    mut orphans: Local<Vec<Entity>>,
) {
    let bp = &mut *broad;
    // A user system may have edited a contact's history: take it over
    // (`compute_contact_forces` writes the components without marking them
    // changed, so only such edits, and fresh spawns, show up here).
    for (slot, h) in &contacts.p0() {
        if let Some(x) = bp.table.hist.get_mut(slot.0 as usize) {
            *x = *h;
        }
    }
    if bp.needs_rebuild(&bodies, &walls) {
        orphans.clear();
        bp.rebuild(&bodies, &walls, &mut orphans);
        for &e in orphans.iter() {
            commands.entity(e).despawn();
        }
        let mut slots = contacts.p1();
        for (i, c) in bp.candidates.iter().enumerate() {
            if let Some(e) = c.contact
                && let Ok(mut s) = slots.get_mut(e)
            {
                s.0 = i as u32;
            }
        }
    }
    let BroadPhase {
        candidates, table, ..
    } = bp;
    let (b, w) = (&*bodies, &*walls);
    let task = |((cands, geom), touching): ((&mut [Candidate], &mut [ContactPoint]), &mut [bool])| {
        for ((c, g), t) in cands.iter_mut().zip(geom).zip(touching) {
            match narrow_phase(c, b, w) {
                Some(cp) => {
                    *g = cp;
                    *t = true;
                    c.prev_normal = Some(cp.normal);
                }
                None => {
                    *t = false;
                    c.prev_normal = None;
                }
            }
        }
    };
    if workers.threads() > 1 {
        workers.install(|| {
            candidates
                .par_chunks_mut(CHUNK)
                .zip(table.geom.par_chunks_mut(CHUNK))
                .zip(table.touching.par_chunks_mut(CHUNK))
                .for_each(task)
        });
    } else {
        candidates
            .chunks_mut(CHUNK)
            .zip(table.geom.chunks_mut(CHUNK))
            .zip(table.touching.chunks_mut(CHUNK))
            .for_each(task);
    }
    // Contacts that start or end (serial, in candidate order).
    for (i, c) in candidates.iter_mut().enumerate() {
        match (table.touching[i], c.contact) {
            (true, None) => {
                let mat_b = match c.b {
                    Other::Particle(j) => b.material[j as usize],
                    Other::Wall(k) => w.material[k as usize],
                };
                let law = interactions.law_index(b.material[c.a as usize], mat_b);
                table.law[i] = law;
                table.hist[i] = ContactHistory::default();
                let e = commands
                    .spawn((
                        ContactPair {
                            a: c.a,
                            b: c.b,
                            law,
                        },
                        ContactGeometry(table.geom[i]),
                        ContactHistory::default(),
                        ContactForce::default(),
                        ContactSlot(i as u32),
                    ))
                    .id();
                c.contact = Some(e);
            }
            (false, Some(e)) => {
                commands.entity(e).despawn();
                c.contact = None;
            }
            _ => {}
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
