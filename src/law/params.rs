//! Law parameters as scenes give them: a map of named numbers.
use std::collections::BTreeMap;

/// Named numeric parameters of a law, e.g. `{"emod": 2e7, "kratio": 2.0}`.
pub type LawParams = BTreeMap<String, f64>;

/// Reads parameters and reports unknown, missing or invalid ones by name.
pub struct ParamReader<'a> {
    law: &'a str,
    params: &'a LawParams,
    known: Vec<&'static str>,
}

impl<'a> ParamReader<'a> {
    pub fn new(law: &'a str, params: &'a LawParams) -> Self {
        Self {
            law,
            params,
            known: Vec::new(),
        }
    }

    /// A required parameter.
    pub fn required(&mut self, name: &'static str) -> Result<f64, String> {
        self.known.push(name);
        self.params.get(name).copied().ok_or_else(|| {
            format!(
                "law `{}` needs parameter `{}` (known: {})",
                self.law,
                name,
                self.known_list()
            )
        })
    }

    /// An optional parameter with a default.
    pub fn optional(&mut self, name: &'static str, default: f64) -> f64 {
        self.known.push(name);
        self.params.get(name).copied().unwrap_or(default)
    }

    /// Declare the rest of the known names (for the error message) and fail
    /// on any parameter the law does not know.
    pub fn finish(self, also_known: &[&'static str]) -> Result<(), String> {
        let mut known = self.known.clone();
        known.extend_from_slice(also_known);
        for key in self.params.keys() {
            if !known.contains(&key.as_str()) {
                known.sort();
                return Err(format!(
                    "law `{}` has no parameter `{}`; known parameters: {}",
                    self.law,
                    key,
                    known.join(", ")
                ));
            }
        }
        Ok(())
    }

    fn known_list(&self) -> String {
        self.known.join(", ")
    }
}

/// Check that a value is finite and positive.
pub fn positive(law: &str, name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("law `{law}`: `{name}` must be > 0, got {v}"))
    }
}

/// Check that a value is finite and non-negative.
pub fn non_negative(law: &str, name: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("law `{law}`: `{name}` must be ≥ 0, got {v}"))
    }
}
