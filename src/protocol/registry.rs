//! Registry of protocols by name, like the contact laws' registry: a scene
//! names one with `protocol: Named(name: "…", params: {…})`.
use std::collections::BTreeMap;
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::kind::{ProtocolHandle, ProtocolKind};
use super::spec::Protocol;
use crate::law::registry::{NameKind, RegistryError};

/// A protocol parameter: a number, a list of numbers or a word.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ParamValue {
    Number(f64),
    List(Vec<f64>),
    Text(String),
}

/// A named protocol's parameters.
pub type ProtocolParams = BTreeMap<String, ParamValue>;

/// Builds a protocol from its parameters (the error: a message naming the
/// parameter, shown as is).
pub type ProtocolFactory = fn(&ProtocolParams) -> Result<Arc<dyn ProtocolKind>, String>;

/// Known protocols. Users add their own with [`ProtocolRegistry::register`].
#[derive(Clone)]
pub struct ProtocolRegistry {
    factories: BTreeMap<String, ProtocolFactory>,
}

impl Default for ProtocolRegistry {
    fn default() -> Self {
        let mut r = Self {
            factories: BTreeMap::new(),
        };
        r.register("biaxial", super::biaxial::from_params);
        r.register("oedometer", super::oedometer::from_params);
        r
    }
}

impl ProtocolRegistry {
    pub fn register(&mut self, name: &str, factory: ProtocolFactory) {
        self.factories.insert(name.to_string(), factory);
    }

    pub fn names(&self) -> Vec<String> {
        self.factories.keys().cloned().collect()
    }

    /// The protocol `name` with `params`: [`RegistryError::Unknown`] for a
    /// name not registered, [`RegistryError::Protocol`] for parameters its
    /// factory refuses.
    pub fn build(
        &self,
        name: &str,
        params: &ProtocolParams,
    ) -> Result<Arc<dyn ProtocolKind>, RegistryError> {
        match self.factories.get(name) {
            Some(f) => f(params).map_err(|message| RegistryError::Protocol {
                name: name.to_string(),
                message,
            }),
            None => Err(RegistryError::Unknown {
                kind: NameKind::Protocol,
                name: name.to_string(),
                known: self.names(),
            }),
        }
    }

    /// The implementation a scene's `protocol:` asks for (none for `Run`).
    pub fn resolve(&self, protocol: &Protocol) -> Result<Option<ProtocolHandle>, RegistryError> {
        Ok(match protocol {
            Protocol::Run { .. } => None,
            Protocol::Biaxial(b) => Some(ProtocolHandle(Arc::new(
                super::biaxial::BiaxialProtocol::new(b.clone()),
            ))),
            Protocol::Named { name, params } => Some(ProtocolHandle(self.build(name, params)?)),
        })
    }
}

/// Reads a [`ProtocolParams`] map: numbers, lists, with unknown keys refused.
pub struct ParamReader<'a> {
    protocol: &'a str,
    params: &'a ProtocolParams,
    known: &'a [&'a str],
}

impl<'a> ParamReader<'a> {
    /// A reader for `protocol`'s parameters; `known` lists the accepted keys.
    pub fn new(
        protocol: &'a str,
        params: &'a ProtocolParams,
        known: &'a [&'a str],
    ) -> Result<Self, String> {
        for k in params.keys() {
            if !known.contains(&k.as_str()) {
                return Err(format!(
                    "protocol `{protocol}` has no parameter `{k}`; known parameters: {}",
                    known.join(", ")
                ));
            }
        }
        Ok(Self {
            protocol,
            params,
            known,
        })
    }

    /// A number, `default` when absent.
    pub fn number(&self, key: &str, default: f64) -> Result<f64, String> {
        debug_assert!(self.known.contains(&key));
        match self.params.get(key) {
            None => Ok(default),
            Some(ParamValue::Number(x)) => Ok(*x),
            Some(_) => Err(format!(
                "protocol `{}`: parameter `{key}` must be a number",
                self.protocol
            )),
        }
    }

    /// A number that must be given.
    pub fn required(&self, key: &str) -> Result<f64, String> {
        match self.params.get(key) {
            None => Err(format!(
                "protocol `{}` needs parameter `{key}`",
                self.protocol
            )),
            Some(_) => self.number(key, 0.0),
        }
    }

    /// A list of numbers that must be given (a single number is a list of one).
    pub fn list(&self, key: &str) -> Result<Vec<f64>, String> {
        match self.params.get(key) {
            None => Err(format!(
                "protocol `{}` needs parameter `{key}` (a list of numbers)",
                self.protocol
            )),
            Some(ParamValue::List(v)) => Ok(v.clone()),
            Some(ParamValue::Number(x)) => Ok(vec![*x]),
            Some(ParamValue::Text(_)) => Err(format!(
                "protocol `{}`: parameter `{key}` must be a list of numbers",
                self.protocol
            )),
        }
    }
}
