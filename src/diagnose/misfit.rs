//! Normalised misfit: z = (model − data)/uncertainty per observable (curves: the root mean
//! square of the pointwise z on the grid, signed by the mean difference), and the total
//! χ² = Σ z² over the observables compared. Over several seeds (sample realisations) each
//! observable's z² is the mean over the seeds ([`mean_over_seeds`]), so the total is the
//! mean χ², with its seed-to-seed standard error.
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
    /// z² on each seed run (one entry with one seed).
    #[serde(skip)]
    pub seed_z2: Vec<f64>,
}

/// The misfit of one model against the data.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Misfit {
    pub items: Vec<Mismatch>,
    /// χ² = Σ z² (over several seeds: the mean χ²).
    pub total: f64,
    /// Seed-to-seed standard error of `total` (None with one seed).
    pub se: Option<f64>,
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
        self.items.extend(other.items);
        *self = Misfit::from_items(std::mem::take(&mut self.items));
    }
    /// The misfit of `items`: total Σ z² and its standard error from their per-seed z².
    pub fn from_items(items: Vec<Mismatch>) -> Misfit {
        Misfit {
            total: items.iter().map(|i| i.z * i.z).sum(),
            se: seed_se(&items),
            items,
        }
    }
}

/// Standard error of the mean over seeds of Σ z²: the per-seed totals' standard deviation
/// over √K (None unless every item has the same K ≥ 2 seeds).
fn seed_se(items: &[Mismatch]) -> Option<f64> {
    let k = items.first()?.seed_z2.len();
    if k < 2 || items.iter().any(|i| i.seed_z2.len() != k) {
        return None;
    }
    let totals: Vec<f64> = (0..k)
        .map(|s| items.iter().map(|i| i.seed_z2[s]).sum())
        .collect();
    let mean = totals.iter().sum::<f64>() / k as f64;
    let var = totals.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (k - 1) as f64;
    Some((var / k as f64).sqrt())
}

/// The misfits of one model on several seeds as one: per observable (and test) compared on
/// every seed, the mean model value and the mean z² (z keeps the sign of the mean z), the
/// per-seed z² kept for the standard error. With one seed, that seed's misfit.
pub fn mean_over_seeds(seeds: Vec<Misfit>) -> Misfit {
    let k = seeds.len();
    let mut it = seeds.into_iter();
    let Some(first) = it.next() else {
        return Misfit::default();
    };
    if k == 1 {
        return first;
    }
    let rest: Vec<Misfit> = it.collect();
    let mut items = Vec::new();
    for m in first.items {
        let others: Vec<&Mismatch> = rest
            .iter()
            .filter_map(|r| {
                r.items
                    .iter()
                    .find(|o| o.observable == m.observable && o.test == m.test)
            })
            .collect();
        if others.len() + 1 != k {
            continue;
        }
        let all: Vec<&Mismatch> = std::iter::once(&m).chain(others).collect();
        let n = k as f64;
        let model = all.iter().map(|o| o.model).sum::<f64>() / n;
        let z2: Vec<f64> = all.iter().map(|o| o.z * o.z).collect();
        let zmean = all.iter().map(|o| o.z).sum::<f64>() / n;
        let z = (z2.iter().sum::<f64>() / n).sqrt().copysign(zmean);
        let sentence = if m.observable.ends_with("_curve") {
            curve_sentence(&m.observable, m.data, model, z.abs())
        } else {
            sentence(&m.observable, m.data, model, z)
        };
        items.push(Mismatch {
            model,
            z,
            sentence: format!("{sentence}, mean over {k} seeds"),
            seed_z2: z2,
            ..m.clone()
        });
    }
    Misfit::from_items(items)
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
                    seed_z2: Vec::new(),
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
                        seed_z2: Vec::new(),
                    })
                }
            }
            _ => None,
        };
        if let Some(mut i) = item
            && i.z.is_finite()
        {
            i.seed_z2 = vec![i.z * i.z];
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

#[cfg(test)]
mod tests {
    use super::*;

    fn item(obs: &str, model: f64, z: f64) -> Mismatch {
        Mismatch {
            observable: obs.into(),
            test: "t".into(),
            data: 1.0,
            model,
            uncertainty: 0.1,
            z,
            points: 1,
            sentence: String::new(),
            seed_z2: vec![z * z],
        }
    }

    #[test]
    fn seeds_average_z2_and_give_a_standard_error() {
        let one = Misfit::from_items(vec![item("peak_stress_ratio", 1.2, 2.0)]);
        assert_eq!(one.se, None);
        assert_eq!(mean_over_seeds(vec![one.clone()]), one);
        let m = mean_over_seeds(vec![
            Misfit::from_items(vec![
                item("peak_stress_ratio", 1.2, 2.0),
                item("a", 0.0, 1.0),
            ]),
            Misfit::from_items(vec![
                item("peak_stress_ratio", 1.0, 0.0),
                item("a", 0.0, 1.0),
            ]),
            Misfit::from_items(vec![item("peak_stress_ratio", 1.1, -1.0)]),
        ]);
        // `a` is not compared on every seed: left out.
        assert_eq!(m.items.len(), 1);
        let i = &m.items[0];
        assert!((i.model - 1.1).abs() < 1e-12);
        assert!((i.z - (5.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((m.total - 5.0 / 3.0).abs() < 1e-12);
        // Totals 4, 0, 1: mean 5/3, sd √(13/3), se = sd/√3.
        let se = ((13.0f64 / 3.0) / 3.0).sqrt();
        assert!((m.se.unwrap() - se).abs() < 1e-12, "{m:?}");
    }
}
