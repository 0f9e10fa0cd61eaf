//! World → [`State`]: copy every entity's components, the Verlet list, the
//! protocol and the output writers' progress out of a world.
use std::collections::HashMap;

use bevy_ecs::prelude::*;

use super::CheckpointError;
use super::state::*;
use crate::law::Interactions;
use crate::model::*;
use crate::protocol::ProtocolState;
use crate::protocol::tracks::TracksWriter;
use crate::stages::detect::BroadPhase;
use crate::stages::measure::{HistoryWriter, Observables};

type R<T> = Result<T, CheckpointError>;

fn unrepresentable(what: impl Into<String>) -> CheckpointError {
    CheckpointError::Unrepresentable(what.into())
}

impl State {
    /// Copy the state out of `world`. Errors if the world holds entities
    /// the checkpoint cannot represent (a particle or contact missing part
    /// of its bundle, or carrying extra components).
    ///
    /// Reads every particle, wall and contact entity and the resources
    /// `Clock`, `Energy`, `RunControl`, `Gravity`, `Interactions`,
    /// `BroadPhase`, `ProtocolState`, `Observables`, `HistoryWriter` and
    /// `TracksWriter`; writes nothing.
    pub fn capture(world: &mut World) -> R<State> {
        check_archetypes(world)?;
        let particles = capture_particles(world);
        let (walls, wall_index) = capture_walls(world);
        let (contacts, row_of) = capture_contacts(world);
        let broad = capture_broad(world.resource::<BroadPhase>(), &row_of)?;
        let protocol = capture_protocol(world, world.resource::<ProtocolState>(), &wall_index)?;
        Ok(State {
            clock: *world.resource::<Clock>(),
            energy: *world.resource::<Energy>(),
            control: world.resource::<RunControl>().clone(),
            gravity: world
                .get_resource::<Gravity>()
                .map(|g| g.0)
                .unwrap_or_default(),
            friction: world
                .resource::<Interactions>()
                .laws
                .iter()
                .map(|l| l.friction())
                .collect(),
            particles,
            walls,
            contacts,
            broad,
            protocol,
            observables: world.resource::<Observables>().clone(),
            history: capture_history(world.resource::<HistoryWriter>()),
            tracks: capture_tracks(world.resource::<TracksWriter>()),
        })
    }
}

/// Particles in table order.
fn capture_particles(world: &mut World) -> Vec<ParticleState> {
    let mut q = world.query::<(
        &Particle,
        &ShapeComp,
        &Pose,
        &Velocity,
        &Load,
        &MassProps,
        &MaterialId,
        &SizeClass,
        &Rotation,
    )>();
    q.iter(world)
        .map(|(p, s, pose, v, l, m, mat, c, r)| {
            ParticleState::from((*p, s.clone(), *pose, *v, *l, *m, *mat, *c, *r))
        })
        .collect()
}

/// Walls by index, and the index of each wall entity.
fn capture_walls(world: &mut World) -> (Vec<WallState>, HashMap<Entity, u32>) {
    let mut q = world.query::<(
        Entity,
        &Wall,
        &WallDrive,
        &WallMotion,
        &WallLoad,
        &MaterialId,
    )>();
    let mut walls: Vec<(Entity, WallBundle)> = q
        .iter(world)
        .map(|(e, w, d, m, l, mat)| (e, (w.clone(), d.clone(), *m, *l, *mat)))
        .collect();
    walls.sort_by_key(|w| w.1.0.index);
    let index = walls.iter().map(|w| (w.0, w.1.0.index)).collect();
    let walls = walls.into_iter().map(|w| WallState::from(w.1)).collect();
    (walls, index)
}

/// Contacts in table order, and the row of each contact entity.
fn capture_contacts(world: &mut World) -> (Vec<ContactState>, HashMap<Entity, u32>) {
    let mut q = world.query::<(
        Entity,
        &ContactPair,
        &ContactGeometry,
        &ContactHistory,
        &ContactForce,
    )>();
    let mut row_of = HashMap::new();
    let mut contacts = Vec::new();
    for (e, p, g, h, f) in q.iter(world) {
        row_of.insert(e, contacts.len() as u32);
        contacts.push(ContactState::from((*p, *g, *h, *f)));
    }
    (contacts, row_of)
}

/// The Verlet list, its contacts by row.
fn capture_broad(bp: &BroadPhase, row_of: &HashMap<Entity, u32>) -> R<BroadState> {
    let mut candidates = Vec::with_capacity(bp.candidates.len());
    for c in &bp.candidates {
        let contact = match c.contact {
            None => None,
            Some(e) => Some(*row_of.get(&e).ok_or_else(|| {
                unrepresentable(format!(
                    "the Verlet list refers to a contact entity {e:?} that does not exist"
                ))
            })?),
        };
        candidates.push(CandidateState {
            a: c.a,
            b: c.b,
            contact,
        });
    }
    Ok(BroadState {
        skin: bp.skin,
        dirty: bp.dirty,
        rebuilds: bp.rebuilds,
        candidates,
        built_pos: bp.built_pos.clone(),
        built_walls: bp.built_walls.clone(),
        built_bound: bp.built_bound.clone(),
    })
}

/// The protocol's state machine, its walls by index.
fn capture_protocol(
    world: &World,
    st: &ProtocolState,
    wall_index: &HashMap<Entity, u32>,
) -> R<ProtocolSaved> {
    let walls = match st.biaxial.walls {
        None => None,
        Some(ws) => {
            let mut out = [0u32; 4];
            for (o, e) in out.iter_mut().zip(ws) {
                *o = *wall_index
                    .get(&e)
                    .ok_or_else(|| unrepresentable("the protocol refers to a missing wall"))?;
            }
            Some(out)
        }
    };
    let b = &st.biaxial;
    Ok(ProtocolSaved {
        phase: st.phase,
        phase_start: st.phase_start,
        entered: st.entered,
        log: st.log.clone(),
        friction: st.friction.clone(),
        expansion: st.expansion.as_ref().map(|e| ExpansionSaved {
            full: e.full.clone(),
            scale: e.scale,
            steps_done: e.steps_done,
        }),
        walls,
        h0: b.h0,
        w0: b.w0,
        axial_rate: b.axial_rate,
        mean_diameter: b.mean_diameter,
        density: b.density,
        last: b.last,
        peak_ratio: b.peak_ratio,
        custom: st
            .kind
            .as_ref()
            .map(|k| k.0.save_state(world))
            .unwrap_or_default(),
    })
}

fn capture_history(h: &HistoryWriter) -> HistorySaved {
    HistorySaved {
        header: h.header.clone(),
        rows: h.rows.clone(),
        written: h.written,
        error: h.error.clone(),
    }
}

fn capture_tracks(t: &TracksWriter) -> TracksSaved {
    TracksSaved {
        enabled: t.enabled,
        rows: t.rows.clone(),
        next_frame: t.next_frame,
        written: t.written,
        contacts_written: t.contacts_written,
        contact_lines: t.contact_lines,
        error: t.error.clone(),
    }
}

/// Particles and contacts must each sit in archetypes of exactly their
/// bundle (a restore spawns the bundle; anything else would be lost). A
/// contact also has the `RowLoad` that `ContactPair` requires: the law
/// rewrites it every step before anything reads it, so it is not saved.
fn check_archetypes(world: &World) -> R<()> {
    let particle = world.component_id::<Particle>();
    let pair = world.component_id::<ContactPair>();
    let row_load = world.component_id::<crate::model::accumulate::RowLoad>();
    for arch in world.archetypes().iter() {
        if arch.is_empty() {
            continue;
        }
        if let (Some(pair), Some(row_load)) = (pair, row_load)
            && arch.contains(pair)
            && !arch.contains(row_load)
        {
            return Err(unrepresentable(
                "contact entities without their RowLoad component",
            ));
        }
        for (cid, name, size) in [(particle, "Particle", 9usize), (pair, "ContactPair", 5)] {
            if let Some(cid) = cid
                && arch.contains(cid)
                && arch.component_count() != size
            {
                return Err(unrepresentable(format!(
                    "entities with {name} carry {} components, the checkpoint knows {size}",
                    arch.component_count()
                )));
            }
        }
    }
    Ok(())
}
