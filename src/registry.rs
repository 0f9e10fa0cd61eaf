//! Registries of what scenes refer to by name: contact laws, protocols,
//! shapes and extra systems. Users register their own before building a simulation.
use std::collections::BTreeMap;

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::core::SimSet;
pub use crate::law::registry::{NameKind, RegistryError};
use crate::law::{LawParams, LawRegistry};
use crate::model::{Gravity, Load, MassProps};
pub use crate::protocol::registry::ProtocolRegistry;

/// Adds a named system into `stage` of `schedule`, reading its parameters;
/// may insert resources into `world`. The error is a message naming the
/// parameter or stage, shown as is.
pub type SystemFactory = fn(&mut Schedule, SimSet, &LawParams, &mut World) -> Result<(), String>;

/// Known extra systems.
#[derive(Clone)]
pub struct SystemRegistry {
    factories: BTreeMap<String, SystemFactory>,
}

impl Default for SystemRegistry {
    fn default() -> Self {
        let mut r = Self {
            factories: BTreeMap::new(),
        };
        r.register("gravity", add_gravity);
        r
    }
}

impl SystemRegistry {
    pub fn register(&mut self, name: &str, f: SystemFactory) {
        self.factories.insert(name.to_string(), f);
    }
    pub fn contains(&self, name: &str) -> bool {
        self.factories.contains_key(name)
    }
    pub fn names(&self) -> Vec<String> {
        self.factories.keys().cloned().collect()
    }
    /// Add the system `name` into `stage`: [`RegistryError::Unknown`] for a
    /// name not registered, [`RegistryError::System`] for what its factory
    /// refuses.
    pub fn add(
        &self,
        name: &str,
        schedule: &mut Schedule,
        stage: SimSet,
        params: &LawParams,
        world: &mut World,
    ) -> Result<(), RegistryError> {
        let f = self
            .factories
            .get(name)
            .ok_or_else(|| RegistryError::Unknown {
                kind: NameKind::System,
                name: name.to_string(),
                known: self.names(),
            })?;
        f(schedule, stage, params, world).map_err(|message| RegistryError::System {
            name: name.to_string(),
            message,
        })
    }
}

/// Everything a scene can name.
#[derive(Clone, Default)]
pub struct Registry {
    pub laws: LawRegistry,
    pub systems: SystemRegistry,
    pub protocols: ProtocolRegistry,
}

impl Registry {
    /// Names of the shape kinds.
    pub fn shapes(&self) -> Vec<String> {
        crate::shape::SHAPE_KINDS
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
}

fn add_gravity(
    schedule: &mut Schedule,
    stage: SimSet,
    p: &LawParams,
    world: &mut World,
) -> Result<(), String> {
    for k in p.keys() {
        if k != "gx" && k != "gy" {
            return Err(format!(
                "system `gravity` has no parameter `{k}`; known parameters: gx, gy"
            ));
        }
    }
    let g = DVec2::new(
        p.get("gx").copied().unwrap_or(0.0),
        p.get("gy").copied().unwrap_or(-9.81),
    );
    world.insert_resource(Gravity(g));
    if matches!(stage, SimSet::Integrate | SimSet::Measure) {
        return Err(format!(
            "system `gravity` must run before Damping, not in {}",
            stage.name()
        ));
    }
    schedule.add_systems(apply_gravity.in_set(stage));
    Ok(())
}

/// Reads [`Gravity`], `MassProps`; adds m·g to `Load`.
pub fn apply_gravity(g: Res<Gravity>, mut q: Query<(&MassProps, &mut Load)>) {
    for (m, mut load) in &mut q {
        load.force += g.0 * m.mass;
    }
}
