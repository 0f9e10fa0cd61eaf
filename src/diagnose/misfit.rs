//! Normalised misfit: z = (model − data)/uncertainty per observable (curves: the root mean
//! square of the pointwise z on the grid, signed by the mean difference), and the total
//! χ² = Σ z² over the observables compared.
use std::collections::BTreeMap;

use serde::Serialize;

use super::observables::{ObsMap, Value, default_uncertainty, label, relative_uncertainty};

/// One observable compared.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Mismatch {
    /// Observable name.
    pub observable: String,
    /// Test it belongs to (`all tests` for dataset-level scalars).
    pub test: String,
    /// Data value (curves: mean over the grid points compared).
    pub data: f64,
    /// Model value (curves: mean over the same points).
    pub model: f64,
    /// One standard uncertainty used.
    pub uncertainty: f64,
    /// Normalised misfit (signed: positive when the model is above the data).
    pub z: f64,
    /// Grid points compared (1 for a scalar).
    pub points: usize,
    /// A plain sentence.
    pub sentence: String,
}

/// The misfit of one model against the data.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Misfit {
    pub items: Vec<Mismatch>,
    /// χ² = Σ z².
    pub total: f64,
}

impl Misfit {
    /// z² of one observable of one test (None when not compared).
    pub fn z2(&self, observable: &str, test: &str) -> Option<f64> {
        self.items
            .iter()
            .find(|m| m.observable == observable && m.test == test)
            .map(|m| m.z * m.z)
    }
    /// The items ranked worst first.
    pub fn ranked(&self) -> Vec<Mismatch> {
        let mut v = self.items.clone();
        v.sort_by(|a, b| (b.z.abs()).total_cmp(&a.z.abs()));
        v
    }
    pub fn merge(&mut self, other: Misfit) {
        self.total += other.total;
        self.items.extend(other.items);
    }
}

/// Uncertainties per observable: the dataset's, or the defaults; per-scalar ones win.
#[derive(Clone, Debug, Default)]
pub struct Uncertainties {
    pub overrides: BTreeMap<String, f64>,
}

impl Uncertainties {
    /// Absolute uncertainty of `name` for data value `data` (relative ones scaled by |data|).
    pub fn get(&self, name: &str, data: f64) -> f64 {
        let u = self
            .overrides
            .get(name)
            .copied()
            .unwrap_or_else(|| default_uncertainty(name));
        if relative_uncertainty(name) {
            (u * data.abs()).max(1e-12)
        } else {
            u
        }
    }
}

/// Compare one test's model observables with its data observables.
/// `scalar_uncertainty` gives per-scalar uncertainties reported with the data.
pub fn compare(
    test: &str,
    data: &ObsMap,
    model: &ObsMap,
    unc: &Uncertainties,
    scalar_uncertainty: &BTreeMap<String, f64>,
) -> Misfit {
    let mut m = Misfit::default();
    for (name, d) in data {
        let Some(v) = model.get(name) else { continue };
        let item = match (d, v) {
            (Value::Scalar(d), Value::Scalar(v)) => {
                let u = scalar_uncertainty
                    .get(name)
                    .copied()
                    .unwrap_or_else(|| unc.get(name, *d));
                let z = (v - d) / u;
                Some(Mismatch {
                    observable: name.clone(),
                    test: test.to_string(),
                    data: *d,
                    model: *v,
                    uncertainty: u,
                    z,
                    points: 1,
                    sentence: sentence(name, *d, *v, z),
                })
            }
            (Value::Curve(d), Value::Curve(v)) => {
                let pairs: Vec<(f64, f64)> = d
                    .iter()
                    .zip(v)
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| (*a, *b))
                    .collect();
                if pairs.is_empty() {
                    None
                } else {
                    let n = pairs.len() as f64;
                    let md = pairs.iter().map(|p| p.0).sum::<f64>() / n;
                    let mm = pairs.iter().map(|p| p.1).sum::<f64>() / n;
                    let u = unc.get(name, md);
                    let rms =
                        (pairs.iter().map(|p| (p.1 - p.0).powi(2)).sum::<f64>() / n).sqrt() / u;
                    let z = if mm >= md { rms } else { -rms };
                    Some(Mismatch {
                        observable: name.clone(),
                        test: test.to_string(),
                        data: md,
                        model: mm,
                        uncertainty: u,
                        z,
                        points: pairs.len(),
                        sentence: curve_sentence(name, md, mm, rms),
                    })
                }
            }
            _ => None,
        };
        if let Some(i) = item
            && i.z.is_finite()
        {
            m.total += i.z * i.z;
            m.items.push(i);
        }
    }
    m
}

fn times(a: f64, b: f64) -> f64 {
    if a.abs() > 0.0 { b / a } else { f64::INFINITY }
}

/// A plain sentence on one scalar mismatch, in the data's terms.
pub fn sentence(name: &str, data: f64, model: f64, z: f64) -> String {
    let lbl = label(name);
    let rel = format!("model {model:.3} vs data {data:.3}, z = {z:+.1}");
    if z.abs() < 1.0 {
        return format!("the model matches the data on the {lbl} ({rel})");
    }
    if name.starts_with("rm_") && data > 0.0 && model > 0.0 {
        let place = match name {
            "rm_total_deg" => "",
            "rm_inside_band_deg" => " inside the band",
            "rm_outside_band_deg" => " outside the band",
            "rm_small_deg" => " (small particles)",
            "rm_big_deg" => " (big particles)",
            _ => "",
        };
        return if model > data {
            format!(
                "the data rotate {:.1}× less than the model{place} ({rel})",
                times(data, model)
            )
        } else {
            format!(
                "the data rotate {:.1}× more than the model{place} ({rel})",
                times(model, data)
            )
        };
    }
    let dir = if model > data { "higher" } else { "lower" };
    let amount =
        if data.abs() > 0.0 && (model / data > 1.5 || model / data < 0.67) && model / data > 0.0 {
            let r = model / data;
            if r > 1.0 {
                format!("{r:.1}× ")
            } else {
                format!("{:.1}× ", 1.0 / r)
            }
        } else {
            format!("{:.3} ", (model - data).abs())
        };
    format!("the model's {lbl} is {amount}{dir} than the data's ({rel})")
}

fn curve_sentence(name: &str, data_mean: f64, model_mean: f64, rms: f64) -> String {
    let lbl = label(name);
    if rms < 1.0 {
        return format!("the model follows the measured {lbl} (rms z = {rms:.1})");
    }
    let dir = if model_mean > data_mean {
        "above"
    } else {
        "below"
    };
    format!(
        "the model's {lbl} lies {dir} the data's (mean {model_mean:.4} vs {data_mean:.4}, rms z = {rms:.1})"
    )
}
