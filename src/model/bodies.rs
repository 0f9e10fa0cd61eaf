//! Packed copies of body state for the hot loops (detection, contact laws).
//! Rebuilt from the components at the start of `Detect` each step; the
//! components stay the source of truth.
use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::shape::Shape;

/// What the narrow phase and the contact laws read of one body, in one
/// 64-byte line: a contact's gather touches one line per body (and checks
/// one index), instead of one per quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(64))]
pub struct BodyState {
    pub pos: DVec2,
    pub vel: DVec2,
    pub spin: f64,
    pub mass: f64,
    /// The radius of a disk, 0 for other shapes (narrow-phase fast path).
    pub disk_radius: f64,
    pub angle: f64,
}

/// Particle state packed by [`crate::model::Particle::index`].
#[derive(Resource, Default, Debug)]
pub struct Bodies {
    /// Position, velocity, spin, mass, disk radius, angle.
    pub state: Vec<BodyState>,
    /// (cos, sin) of `angle` for polygons (packed each step, so that the
    /// narrow phase needs no trigonometry per pair); unused for disks.
    pub rot: Vec<DVec2>,
    pub material: Vec<u16>,
    pub shape: Vec<Shape>,
    /// Bounding radius of each shape (broad phase).
    pub bound: Vec<f64>,
    /// Some body is not a disk (its `rot` is packed each step); set with
    /// the shapes.
    pub any_polygon: bool,
    /// Force and torque from contacts this step.
    pub force: Vec<DVec2>,
    pub torque: Vec<f64>,
}

impl Bodies {
    pub fn len(&self) -> usize {
        self.state.len()
    }
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }
    /// Position of body `i`.
    #[inline]
    pub fn pos(&self, i: usize) -> DVec2 {
        self.state[i].pos
    }
    /// Grow every buffer to `n` bodies.
    pub fn resize(&mut self, n: usize) {
        self.state.resize(n, BodyState::default());
        self.rot.resize(n, DVec2::X);
        self.material.resize(n, 0);
        self.shape.resize(n, Shape::Disk { radius: 0.0 });
        self.bound.resize(n, 0.0);
        self.force.resize(n, DVec2::ZERO);
        self.torque.resize(n, 0.0);
    }
}

/// Wall state packed by [`crate::model::Wall::index`].
#[derive(Resource, Default, Debug)]
pub struct WallBodies {
    pub center: Vec<DVec2>,
    pub normal: Vec<DVec2>,
    pub half_length: Vec<f64>,
    pub velocity: Vec<DVec2>,
    pub material: Vec<u16>,
    pub force: Vec<DVec2>,
    pub normal_force: Vec<f64>,
    pub tangential_force: Vec<f64>,
    pub stiffness: Vec<f64>,
    pub contacts: Vec<u32>,
}

impl WallBodies {
    pub fn len(&self) -> usize {
        self.center.len()
    }
    pub fn is_empty(&self) -> bool {
        self.center.is_empty()
    }
    pub fn tangent(&self, w: usize) -> DVec2 {
        let n = self.normal[w];
        DVec2::new(n.y, -n.x)
    }
    pub fn resize(&mut self, n: usize) {
        self.center.resize(n, DVec2::ZERO);
        self.normal.resize(n, DVec2::Y);
        self.half_length.resize(n, 0.0);
        self.velocity.resize(n, DVec2::ZERO);
        self.material.resize(n, 0);
        self.force.resize(n, DVec2::ZERO);
        self.normal_force.resize(n, 0.0);
        self.tangential_force.resize(n, 0.0);
        self.stiffness.resize(n, 0.0);
        self.contacts.resize(n, 0);
    }
}
