//! Registry of contact laws by name.
use std::collections::BTreeMap;

use super::hertz_mindlin::HertzMindlin;
use super::linear::Linear;
use super::{ContactLaw, LawParams};

/// Builds a law from its parameters.
pub type LawFactory = fn(&LawParams) -> Result<Box<dyn ContactLaw>, String>;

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

    pub fn build(&self, name: &str, params: &LawParams) -> Result<Box<dyn ContactLaw>, String> {
        match self.factories.get(name) {
            Some(f) => f(params),
            None => Err(format!(
                "unknown contact law `{name}`; known laws: {}",
                self.names().join(", ")
            )),
        }
    }
}
