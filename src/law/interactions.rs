//! The interaction table: which law instance acts between two materials.
use bevy_ecs::prelude::*;

use super::ContactLaw;

/// Interaction laws (the "interaction" side): one law instance per
/// material pair, looked up symmetrically.
#[derive(Resource, Default)]
pub struct Interactions {
    pub laws: Vec<Box<dyn ContactLaw>>,
    /// `pair[i * n + j]` = index into `laws` for materials i and j.
    pub pair: Vec<u16>,
    pub materials: usize,
}

impl Interactions {
    pub fn law_index(&self, a: u16, b: u16) -> u16 {
        self.pair[a as usize * self.materials + b as usize]
    }
    pub fn law(&self, index: u16) -> &dyn ContactLaw {
        self.laws[index as usize].as_ref()
    }
}
