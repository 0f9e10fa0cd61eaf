//! Particle components.
use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::shape::Shape;

/// Marks a particle. `index` (0..N) is its slot in the packed buffers the
/// hot systems use; `id` is its name in inputs and outputs (tracks, VTK
/// snapshots, messages): the row of its packing file or scene list, or its
/// rank in generation. Packed and generated samples of at least
/// [`crate::setup::build::CELL_ORDER_MIN`] particles are spawned in cell
/// order (`index` follows space, [`crate::setup::cell_order`]) so that
/// neighbours sit close in memory; otherwise `index == id`.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Particle {
    pub index: u32,
    pub id: u32,
}

/// The particle's shape in its body frame.
#[derive(Component, Clone, Debug)]
pub struct ShapeComp(pub Shape);

/// Position of the centroid (m) and orientation (rad, counter-clockwise).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose {
    pub pos: DVec2,
    pub angle: f64,
}

/// Linear (m/s) and angular (rad/s) velocity. With leap-frog these are the
/// mid-step velocities, half a step behind the pose.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Velocity {
    pub lin: DVec2,
    pub ang: f64,
}

/// Force (N) and torque (N·m) accumulated during a step; cleared after
/// integration. Any system before `Damping` may add to it.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Load {
    pub force: DVec2,
    pub torque: f64,
}

/// Mass (kg) and polar inertia (kg·m²) with their inverses.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct MassProps {
    pub mass: f64,
    pub inertia: f64,
    pub inv_mass: f64,
    pub inv_inertia: f64,
}

impl MassProps {
    /// Mass properties of `shape` with `density` (kg/m³) and `thickness` (m).
    pub fn of(shape: &Shape, density: f64, thickness: f64) -> Self {
        let mass = density * shape.area() * thickness;
        let inertia = mass * shape.inertia_per_mass();
        Self {
            mass,
            inertia,
            inv_mass: 1.0 / mass,
            inv_inertia: 1.0 / inertia,
        }
    }
}

/// Index of the particle's material in [`crate::model::Materials`].
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MaterialId(pub u16);

/// Size class (0 = small, 1 = big, … by species order).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SizeClass(pub u8);

/// Cumulative rotation (rad) since the last reset (start of shear).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct Rotation {
    pub cumulative: f64,
    /// Position when the counter was last reset (for displacements).
    pub origin: DVec2,
}

/// Every component a particle entity has, in one bundle: the scene builder
/// spawns it and a checkpoint saves and restores exactly these (a new
/// particle component must be added here, which makes the checkpoint code
/// fail to compile until it handles it).
pub type ParticleBundle = (
    Particle,
    ShapeComp,
    Pose,
    Velocity,
    Load,
    MassProps,
    MaterialId,
    SizeClass,
    Rotation,
);
