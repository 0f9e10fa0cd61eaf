//! [`State`] → world: check a decoded state against the scene, then put it
//! into a world built from that scene.
use bevy_ecs::prelude::*;

use super::CheckpointError;
use super::state::*;
use crate::law::Interactions;
use crate::model::*;
use crate::protocol::tracks::TracksWriter;
use crate::protocol::{Expansion, ProtocolState};
use crate::scene::{ParticleSource, Scene};
use crate::shape::Shape;
use crate::shape::polygon::MAX_VERTICES;
use crate::stages::detect::{BroadPhase, Candidate};
use crate::stages::measure::HistoryWriter;

type R<T> = Result<T, CheckpointError>;

fn mismatch<T>(what: impl Into<String>) -> R<T> {
    Err(CheckpointError::Mismatch(what.into()))
}

impl State {
    /// Check every index against the scene (materials) and every shape, so
    /// that restoring cannot make a system index out of bounds.
    pub fn check(&self, scene: &Scene) -> R<()> {
        let n = self.particles.len();
        let nm = scene.materials.len();
        let mut seen = vec![false; n];
        for p in &self.particles {
            let i = p.particle.index as usize;
            if i >= n || seen[i] {
                return mismatch(format!("particle index {i} repeated or out of range"));
            }
            seen[i] = true;
            if p.material.0 as usize >= nm {
                return mismatch(format!("particle material {} out of range", p.material.0));
            }
            check_shape(&p.shape)?;
        }
        for (k, w) in self.walls.iter().enumerate() {
            if w.wall.index as usize != k || w.material.0 as usize >= nm {
                return mismatch(format!(
                    "wall `{}` index or material out of range",
                    w.wall.name
                ));
            }
        }
        self.check_pairs()?;
        self.check_protocol(scene)
    }

    /// Contacts and Verlet-list pairs refer to existing bodies, laws and
    /// contacts.
    fn check_pairs(&self) -> R<()> {
        let (n, nw, nl) = (self.particles.len(), self.walls.len(), self.friction.len());
        let ok_other = |o: Other| match o {
            Other::Particle(j) => (j as usize) < n,
            Other::Wall(k) => (k as usize) < nw,
        };
        for c in &self.contacts {
            let p = &c.pair;
            if p.a as usize >= n || !ok_other(p.b) || p.law as usize >= nl {
                return mismatch("a contact refers to a missing body or law");
            }
        }
        let nc = self.contacts.len();
        for c in &self.broad.candidates {
            if c.a as usize >= n || !ok_other(c.b) || c.contact.is_some_and(|r| r as usize >= nc) {
                return mismatch("a Verlet-list pair refers to a missing body or contact");
            }
        }
        Ok(())
    }

    /// The expansion covers every particle of a generated sample; the wall
    /// roles name existing walls.
    fn check_protocol(&self, scene: &Scene) -> R<()> {
        if let Some(e) = &self.protocol.expansion {
            if e.full.len() != self.particles.len() {
                return mismatch("the expansion does not cover every particle");
            }
            if !matches!(scene.particles, ParticleSource::Generate(_)) {
                return mismatch(
                    "a radius expansion, but the scene does not generate its particles",
                );
            }
            for (s, _) in &e.full {
                check_shape(s)?;
            }
        }
        if let Some(ws) = self.protocol.walls
            && ws.iter().any(|&w| w as usize >= self.walls.len())
        {
            return mismatch("a wall role refers to a missing wall");
        }
        Ok(())
    }

    /// Put the state into `world`, built from the same scene with the
    /// particles from [`State::take_particles`].
    ///
    /// Writes the resources `Clock`, `Energy`, `RunControl`, `Gravity`,
    /// `Interactions` (friction), `Bodies`, `WallBodies`, `BroadPhase`,
    /// `ProtocolState`, `Observables`, `HistoryWriter` and `TracksWriter`,
    /// every wall's components, and spawns the contacts.
    pub fn apply(self, world: &mut World) -> R<()> {
        *world.resource_mut::<Clock>() = self.clock;
        *world.resource_mut::<Energy>() = self.energy;
        *world.resource_mut::<RunControl>() = self.control;
        world.insert_resource(Gravity(self.gravity));
        apply_friction(world, &self.friction)?;
        let nw = self.walls.len();
        let wall_entity = apply_walls(world, self.walls)?;
        // Contacts, in their table order.
        let contacts: Vec<Entity> = world
            .spawn_batch(self.contacts.into_iter().map(ContactBundle::from))
            .collect();
        apply_packed_shapes(world, nw);
        apply_broad(world, self.broad, &contacts);
        apply_protocol(world, self.protocol, &wall_entity)?;
        world.insert_resource(self.observables);
        apply_history(world, self.history);
        apply_tracks(world, self.tracks);
        Ok(())
    }
}

/// A polygon has 3 to [`MAX_VERTICES`] vertices (the narrow phase's
/// buffers).
fn check_shape(s: &Shape) -> R<()> {
    match s {
        Shape::Disk { .. } => Ok(()),
        Shape::Polygon(p) if (3..=MAX_VERTICES).contains(&p.vertices.len()) => Ok(()),
        Shape::Polygon(p) => mismatch(format!(
            "a polygon with {} vertices (3 to {MAX_VERTICES} allowed)",
            p.vertices.len()
        )),
    }
}

/// Each law's current friction.
fn apply_friction(world: &mut World, friction: &[f64]) -> R<()> {
    let mut inter = world.resource_mut::<Interactions>();
    if inter.laws.len() != friction.len() {
        return mismatch(format!(
            "{} laws saved, the scene has {}",
            friction.len(),
            inter.laws.len()
        ));
    }
    for (law, &mu) in inter.laws.iter_mut().zip(friction) {
        law.set_friction(mu);
    }
    Ok(())
}

/// Overwrite the scene's walls by index; returns the entity of each index.
fn apply_walls(world: &mut World, walls: Vec<WallState>) -> R<Vec<Entity>> {
    let mut wall_entity = vec![Entity::PLACEHOLDER; walls.len()];
    let mut q = world.query::<(
        Entity,
        &mut Wall,
        &mut WallDrive,
        &mut WallMotion,
        &mut WallLoad,
        &mut MaterialId,
    )>();
    let mut count = 0usize;
    for (e, mut w, mut d, mut m, mut l, mut mat) in q.iter_mut(world) {
        count += 1;
        let Some(saved) = walls.get(w.index as usize) else {
            return mismatch(format!("wall `{}` is not in the checkpoint", w.name));
        };
        if saved.wall.name != w.name {
            return mismatch(format!(
                "wall {} is `{}` in the checkpoint, `{}` in the scene",
                w.index, saved.wall.name, w.name
            ));
        }
        wall_entity[w.index as usize] = e;
        *w = saved.wall.clone();
        *d = saved.drive.clone();
        *m = saved.motion;
        *l = saved.load;
        *mat = saved.material;
    }
    if count != walls.len() {
        return mismatch(format!(
            "{} walls saved, the scene has {count}",
            walls.len()
        ));
    }
    Ok(wall_entity)
}

/// The packed shapes as the last `Detect` left them (so that the first
/// step after the restore keeps the saved Verlet list).
fn apply_packed_shapes(world: &mut World, walls: usize) {
    let mut q = world.query::<(&Particle, &ShapeComp)>();
    let shapes: Vec<(usize, Shape)> = q
        .iter(world)
        .map(|(p, s)| (p.index as usize, s.0.clone()))
        .collect();
    let mut bodies = world.resource_mut::<Bodies>();
    bodies.resize(shapes.len());
    for (i, s) in shapes {
        bodies.set_shape(i, &s);
    }
    world.resource_mut::<WallBodies>().resize(walls);
}

/// The Verlet list, its contact rows mapped to the spawned `contacts`.
fn apply_broad(world: &mut World, b: BroadState, contacts: &[Entity]) {
    let mut bp = world.resource_mut::<BroadPhase>();
    bp.skin = b.skin;
    bp.dirty = b.dirty;
    bp.rebuilds = b.rebuilds;
    bp.candidates = b
        .candidates
        .into_iter()
        .map(|c| Candidate {
            a: c.a,
            b: c.b,
            contact: c.contact.map(|r| contacts[r as usize]),
        })
        .collect();
    bp.built_pos = b.built_pos;
    bp.built_walls = b.built_walls;
    bp.built_bound = b.built_bound;
}

/// The protocol's state machine (the expansion plan is the scene's).
fn apply_protocol(world: &mut World, p: ProtocolSaved, wall_entity: &[Entity]) -> R<()> {
    let mut st = world.resource_mut::<ProtocolState>();
    let spec = st.expansion.as_ref().map(|e| e.spec);
    st.expansion = match (p.expansion, spec) {
        (None, _) => None,
        (Some(e), Some(spec)) => Some(Expansion {
            spec,
            full: e.full,
            scale: e.scale,
            steps_done: e.steps_done,
        }),
        (Some(_), None) => return mismatch("a radius expansion the scene does not have"),
    };
    st.phase = p.phase;
    st.phase_start = p.phase_start;
    st.entered = p.entered;
    st.log = p.log;
    st.friction = p.friction;
    let b = &mut st.biaxial;
    b.walls = p.walls.map(|ws| ws.map(|w| wall_entity[w as usize]));
    b.h0 = p.h0;
    b.w0 = p.w0;
    b.axial_rate = p.axial_rate;
    b.mean_diameter = p.mean_diameter;
    b.density = p.density;
    b.last = p.last;
    b.peak_ratio = p.peak_ratio;
    let kind = st.kind.clone();
    if let Some(k) = kind
        && let Err(e) = k.0.load_state(world, &p.custom)
    {
        return mismatch(e);
    }
    Ok(())
}

fn apply_history(world: &mut World, h: HistorySaved) {
    let mut w = world.resource_mut::<HistoryWriter>();
    w.header = h.header;
    w.rows = h.rows;
    w.written = h.written;
    w.error = h.error;
}

fn apply_tracks(world: &mut World, t: TracksSaved) {
    let mut w = world.resource_mut::<TracksWriter>();
    w.enabled = t.enabled;
    w.rows = t.rows;
    w.next_frame = t.next_frame;
    w.written = t.written;
    w.contacts_written = t.contacts_written;
    w.contact_lines = t.contact_lines;
    w.error = t.error;
}
