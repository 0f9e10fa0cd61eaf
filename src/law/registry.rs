//! Registry of contact laws by name, and the errors of looking a name up.
use std::collections::BTreeMap;

use super::hertz_mindlin::HertzMindlin;
use super::linear::Linear;
use super::{ContactLaw, LawParams};

/// Builds a law from its parameters (the error: a message naming the
/// parameter, shown as is).
pub type LawFactory = fn(&LawParams) -> Result<Box<dyn ContactLaw>, String>;

/// What kind of name a scene refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NameKind {
    /// A contact law ([`LawRegistry`]).
    Law,
    /// An extra system (`crate::registry::SystemRegistry`).
    System,
    /// A material of the scene.
    Material,
    /// A stage of the stage graph (`crate::core::SimSet`).
    Stage,
    /// A protocol (`crate::protocol::registry::ProtocolRegistry`).
    Protocol,
}

impl NameKind {
    /// The kind in an error message: `unknown contact law`.
    pub fn noun(self) -> &'static str {
        match self {
            NameKind::Law => "contact law",
            NameKind::System => "system",
            NameKind::Material => "material",
            NameKind::Stage => "stage",
            NameKind::Protocol => "protocol",
        }
    }

    /// The list of known names in an error message: `known laws`.
    pub fn plural(self) -> &'static str {
        match self {
            NameKind::Law => "laws",
            NameKind::System => "systems",
            NameKind::Material => "materials",
            NameKind::Stage => "stages",
            NameKind::Protocol => "protocols",
        }
    }
}

/// A registry could not give what was asked for.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RegistryError {
    /// No entry of that name; `known` lists the registered names.
    #[error("unknown {} `{name}`; known {}: {}", .kind.noun(), .kind.plural(), .known.join(", "))]
    Unknown {
        kind: NameKind,
        name: String,
        known: Vec<String>,
    },
    /// The law's factory refused its parameters (its message, as is).
    #[error("{message}")]
    Law { name: String, message: String },
    /// The system's factory refused its parameters or stage (its message,
    /// as is).
    #[error("{message}")]
    System { name: String, message: String },
    /// The protocol's factory refused its parameters (its message, as is).
    #[error("{message}")]
    Protocol { name: String, message: String },
}

impl From<RegistryError> for String {
    fn from(e: RegistryError) -> String {
        e.to_string()
    }
}

/// Known contact laws. Users add their own with [`LawRegistry::register`].
#[derive(Clone)]
pub struct LawRegistry {
    factories: BTreeMap<String, LawFactory>,
}

impl Default for LawRegistry {
    fn default() -> Self {
        let mut r = Self {
            factories: BTreeMap::new(),
        };
        r.register("linear", |p| {
            Ok(Box::new(Linear::from_params("linear", p)?))
        });
        r.register("rolling_linear", |p| {
            Ok(Box::new(Linear::from_params("rolling_linear", p)?))
        });
        r.register("hertz_mindlin", |p| {
            Ok(Box::new(HertzMindlin::from_params(p)?))
        });
        r
    }
}

impl LawRegistry {
    pub fn register(&mut self, name: &str, factory: LawFactory) {
        self.factories.insert(name.to_string(), factory);
    }

    pub fn names(&self) -> Vec<String> {
        self.factories.keys().cloned().collect()
    }

    /// The law `name` with `params`: [`RegistryError::Unknown`] for a name
    /// not registered, [`RegistryError::Law`] for parameters its factory
    /// refuses.
    pub fn build(
        &self,
        name: &str,
        params: &LawParams,
    ) -> Result<Box<dyn ContactLaw>, RegistryError> {
        match self.factories.get(name) {
            Some(f) => f(params).map_err(|message| RegistryError::Law {
                name: name.to_string(),
                message,
            }),
            None => Err(RegistryError::Unknown {
                kind: NameKind::Law,
                name: name.to_string(),
                known: self.names(),
            }),
        }
    }
}
