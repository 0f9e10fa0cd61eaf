//! The seven stages of a time step, one module per stage, in the order of
//! [`SimSet`](crate::core::SimSet). [`default_plugins`] is the one list of
//! their plugins.

pub mod contact_law;
pub mod control;
pub mod damping;
pub mod detect;
pub mod integrate;
pub mod measure;
pub mod walls;

use crate::core::StagePlugin;

/// The built-in stages.
pub fn default_plugins() -> Vec<Box<dyn StagePlugin>> {
    vec![
        Box::new(control::ControlPlugin),
        Box::new(detect::DetectPlugin),
        Box::new(contact_law::ContactLawPlugin),
        Box::new(walls::WallsPlugin),
        Box::new(damping::DampingPlugin),
        Box::new(integrate::IntegratePlugin),
        Box::new(measure::MeasurePlugin),
    ]
}
