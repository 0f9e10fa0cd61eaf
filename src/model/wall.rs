//! Wall components: rigid line segments with an inward normal.
use bevy_ecs::prelude::*;
use glam::DVec2;

/// A rigid wall segment. `normal` points into the region the particles
/// occupy; `tangent` is `normal` turned clockwise (so that for the bottom
/// wall, normal +y, the tangent is +x).
#[derive(Component, Clone, Debug)]
pub struct Wall {
    pub name: String,
    /// Index among the walls (stable; order of the scene).
    pub index: u32,
    pub center: DVec2,
    pub normal: DVec2,
    pub half_length: f64,
}

impl Wall {
    pub fn tangent(&self) -> DVec2 {
        DVec2::new(self.normal.y, -self.normal.x)
    }
    /// Signed distance of `p` from the wall line, positive on the inside.
    pub fn distance(&self, p: DVec2) -> f64 {
        (p - self.center).dot(self.normal)
    }
}

/// How a wall moves.
#[derive(Component, Clone, Debug, PartialEq)]
pub enum WallDrive {
    Fixed,
    /// Prescribed velocity (m/s).
    Velocity(DVec2),
    /// Servo along the normal to a target normal stress (Pa) exerted by the
    /// particles on the wall; `gain` is the PFC relaxation factor (0.5–0.8),
    /// `max_speed` caps the wall speed (m/s). The target force follows the
    /// current loaded length (`loaded_length` × thickness × stress).
    Servo {
        stress: f64,
        gain: f64,
        max_speed: f64,
    },
}

/// Kinematic state of a wall: velocity and displacement since the last
/// strain reset.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct WallMotion {
    pub velocity: DVec2,
    pub displacement: DVec2,
    /// Integral part of the servo speed (m/s).
    pub servo_integral: f64,
}

/// Force that the particles exert on the wall this step (N), split into its
/// normal (compressive positive, i.e. against `-normal`) and tangential parts,
/// plus the sum of normal stiffnesses of its contacts (N/m) for the servo.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct WallLoad {
    pub force: DVec2,
    pub normal_force: f64,
    pub tangential_force: f64,
    pub stiffness: f64,
    pub contacts: u32,
    /// Length over which the wall is loaded (m); the protocol sets it to the
    /// current distance between the walls that bound it. Defaults to the
    /// segment length.
    pub loaded_length: f64,
    /// Sums of the normal and tangential force since the last sample, and
    /// their count: the recorded stresses are means over the output
    /// interval, as a load cell read by a data logger.
    pub sum_normal: f64,
    pub sum_tangential: f64,
    pub samples: u32,
}

/// Every component of a wall entity (see [`crate::model::ParticleBundle`]).
pub type WallBundle = (
    Wall,
    WallDrive,
    WallMotion,
    WallLoad,
    crate::model::MaterialId,
);
