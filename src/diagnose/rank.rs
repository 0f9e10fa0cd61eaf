//! Ranking the calibrated candidates and saying when the data cannot tell them apart.
use std::collections::BTreeMap;

use serde::Serialize;

use super::calibrate::Evaluation;
use super::observables::default_uncertainty;

/// One candidate cause after calibration.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Cause {
    /// 1 = most likely; 0 when the candidate could not be evaluated.
    pub rank: usize,
    pub name: String,
    pub description: String,
    /// Calibrated parameters.
    pub params: BTreeMap<String, f64>,
    /// Number of free parameters.
    pub parameters: usize,
    /// χ² of the model on the calibration tests.
    pub misfit_before: f64,
    /// χ² with this extension at its calibrated parameters.
    pub misfit_after: f64,
    /// 1 − after/before.
    pub explained_fraction: f64,
    /// misfit_after + penalty × parameters (lower is better).
    pub score: f64,
    pub runs: usize,
    pub evaluations: Vec<Evaluation>,
    /// Why it could not be evaluated.
    pub error: Option<String>,
    /// Scalar observables of the calibrated run(s) (first calibration test), including those
    /// the data lack: used to say what would separate ambiguous causes.
    pub model_scalars: BTreeMap<String, f64>,
    /// Run directories of the calibrated runs.
    pub run_dirs: Vec<String>,
    /// Per-observable misfit at the calibrated parameters.
    pub mismatches_after: Vec<super::Mismatch>,
    /// Observables of the calibrated runs, per calibration test.
    #[serde(skip)]
    pub obs: Vec<super::ObsMap>,
}

/// Causes the data cannot tell apart.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Ambiguity {
    pub candidates: Vec<String>,
    pub explained_fractions: Vec<f64>,
    pub sentence: String,
    /// Observables the data lack that would separate them, with the two calibrated values.
    pub would_separate: Vec<String>,
}

/// Score, sort and number the causes (failed ones last, rank 0).
pub fn rank(causes: &mut [Cause], penalty: f64) {
    for c in causes.iter_mut() {
        if c.error.is_none() && c.misfit_after.is_finite() {
            c.explained_fraction = if c.misfit_before > 0.0 {
                1.0 - c.misfit_after / c.misfit_before
            } else {
                0.0
            };
            c.score = c.misfit_after + penalty * c.parameters as f64;
        } else {
            c.score = f64::INFINITY;
            c.explained_fraction = f64::NAN;
        }
    }
    causes.sort_by(|a, b| a.score.total_cmp(&b.score));
    let mut k = 0;
    for c in causes.iter_mut() {
        if c.score.is_finite() {
            k += 1;
            c.rank = k;
        } else {
            c.rank = 0;
        }
    }
}

/// Candidates whose penalised scores are within `threshold` × misfit_before of the best one,
/// and which explain at least half the misfit, are indistinguishable with these data.
/// `data_observables` are the ones the data have; among the rest, those where the calibrated
/// candidates differ by more than three default uncertainties are listed as separating.
pub fn ambiguities(
    causes: &[Cause],
    threshold: f64,
    data_observables: &[String],
) -> Vec<Ambiguity> {
    let ok: Vec<&Cause> = causes.iter().filter(|c| c.rank > 0).collect();
    let Some(best) = ok.first() else {
        return Vec::new();
    };
    if best.explained_fraction < 0.5 {
        return Vec::new();
    }
    let close: Vec<&&Cause> = ok[1..]
        .iter()
        .filter(|c| {
            c.explained_fraction >= 0.5
                && (c.score - best.score) < threshold * best.misfit_before.max(1e-12)
        })
        .collect();
    if close.is_empty() {
        return Vec::new();
    }
    let mut names = vec![best.name.clone()];
    let mut fr = vec![best.explained_fraction];
    let mut sep = Vec::new();
    for c in &close {
        names.push(c.name.clone());
        fr.push(c.explained_fraction);
        for (k, a) in &best.model_scalars {
            if data_observables.contains(k) {
                continue;
            }
            if let Some(b) = c.model_scalars.get(k) {
                let u = if super::observables::relative_uncertainty(k) {
                    default_uncertainty(k) * a.abs().max(b.abs())
                } else {
                    default_uncertainty(k)
                };
                if (a - b).abs() > 3.0 * u {
                    sep.push(format!(
                        "{k}: {a:.3} with {} vs {b:.3} with {}",
                        best.name, c.name
                    ));
                }
            }
        }
    }
    let list = names.join(" and ");
    let pct: Vec<String> = fr.iter().map(|f| format!("{:.0} %", 100.0 * f)).collect();
    let mut sentence = format!(
        "{list} cannot be told apart with the data given: calibrated, they explain {} of the misfit",
        pct.join(" and ")
    );
    if sep.is_empty() {
        sentence
            .push_str("; none of the observables computed from the runs separates them either.");
    } else {
        sentence.push_str(&format!(
            "; measuring {} would separate them.",
            sep.iter()
                .map(|s| s.split(':').next().unwrap_or("").to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    vec![Ambiguity {
        candidates: names,
        explained_fractions: fr,
        sentence,
        would_separate: sep,
    }]
}
