//! Resources shared by the stages.
use bevy_ecs::prelude::*;
use glam::DVec2;

/// Simulation clock.
#[derive(Resource, Clone, Copy, Debug)]
pub struct Clock {
    pub dt: f64,
    pub time: f64,
    pub step: u64,
}

/// Global settings of the run.
#[derive(Resource, Clone, Debug)]
pub struct Settings {
    /// Out-of-plane thickness of every body (m); PFC2D's default is 1 m.
    pub thickness: f64,
    /// Cundall local damping coefficient α.
    pub local_damping: f64,
    /// Number of worker threads for the data-parallel systems.
    pub threads: usize,
}

/// A material: what belongs to one body (MercuryDPM's "species" side).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    pub density: f64,
}

/// Materials by index ([`crate::model::MaterialId`]).
#[derive(Resource, Clone, Debug, Default)]
pub struct Materials {
    pub list: Vec<Material>,
}

impl Materials {
    pub fn index_of(&self, name: &str) -> Option<u16> {
        self.list
            .iter()
            .position(|m| m.name == name)
            .map(|i| i as u16)
    }
    pub fn names(&self) -> Vec<String> {
        self.list.iter().map(|m| m.name.clone()).collect()
    }
}

/// Uniform body force per unit mass (m/s²), applied by the `gravity` system.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct Gravity(pub DVec2);

/// Set by any system to stop the run after the current step, with a reason.
#[derive(Resource, Clone, Debug, Default)]
pub struct RunControl {
    pub stop: Option<String>,
    /// Set when the run stops because something went wrong.
    pub failed: bool,
}

/// Energy bookkeeping (J), accumulated by the damping and law stages.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct Energy {
    pub kinetic: f64,
    pub damped: f64,
}
