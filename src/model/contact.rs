//! Contact components: a contact is an entity that lives while two bodies
//! touch (it is created on touch and removed on separation, never rebuilt in
//! between, so its history survives).
use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::shape::ContactPoint;

/// What the second body of a contact is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Other {
    Particle(u32),
    Wall(u32),
}

/// The two bodies of a contact (`a` is always a particle) and the index of
/// the interaction law that governs it. Requires the row's
/// [`crate::model::accumulate::RowLoad`] (what the law adds to the two bodies).
///
/// `hint` is the narrow phase's note to itself for the next step (polygon
/// pairs: which corner-in-face configuration decided the contact, tried
/// first next step; 0 = none, as for a new contact). It sits in the
/// struct's padding, is saved in checkpoints (a resumed run takes the same
/// path), and changes a contact at most by round-off: a configuration the
/// search would have missed is taken by its closed form instead of the
/// clip.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
#[require(crate::model::accumulate::RowLoad)]
pub struct ContactPair {
    pub a: u32,
    pub b: Other,
    pub law: u16,
    pub hint: u8,
}

/// Geometry from the narrow phase: refreshed every step, or, in large disk
/// samples without user systems, on the steps whose records are read
/// ([`crate::stages::contact_law::records`]).
#[derive(Component, Clone, Copy, Debug)]
pub struct ContactGeometry(pub ContactPoint);

/// History carried by the contact from step to step: the tangential
/// (shear) spring force along `perp(normal)` and the rolling moment. In 2D
/// a scalar along the current tangent is the previous shear force rotated
/// into the current contact frame. `extra` is free for user laws.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactHistory {
    pub shear: f64,
    pub rolling: f64,
    pub extra: [f64; 2],
}

/// Result of the contact law this step: normal force (on `b` along +normal;
/// positive is repulsive, a dashpot can pull slightly), tangential force (on `b` along the tangent
/// `perp(normal)`), rolling moment (on `b`), the normal tangent stiffness
/// (N/m) and the world force on `b`. Written every step, or, in large
/// samples without user systems, on the steps whose records are read (wall
/// rows every step: [`crate::stages::contact_law::records`]).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactForce {
    pub normal: f64,
    pub tangential: f64,
    pub rolling: f64,
    pub stiffness: f64,
    pub force: DVec2,
    pub sliding: bool,
}

/// Every component of a contact entity (see [`crate::model::ParticleBundle`]).
pub type ContactBundle = (ContactPair, ContactGeometry, ContactHistory, ContactForce);
