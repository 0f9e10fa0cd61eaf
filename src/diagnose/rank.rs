//! Ranking the calibrated candidates and saying when the data cannot tell them apart.
//!
//! With several seeds every misfit is a mean over sample realisations with a seed-to-seed
//! standard error, and two candidates are told apart when their scores differ by more than
//! `sigmas` standard errors of the difference. With one seed there is no measured noise:
//! the margin is the larger of a fraction of the initial χ² and `sigmas` × the χ² noise
//! model [`chi2_noise`] ([`ambiguity_margin`]).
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
    /// Physical, measurement or numerical.
    pub kind: super::extensions::Kind,
    pub description: String,
    /// Calibrated parameters.
    pub params: BTreeMap<String, f64>,
    /// Number of free parameters.
    pub parameters: usize,
    /// χ² of the model on the calibration tests (mean over the seeds).
    pub misfit_before: f64,
    /// Its seed-to-seed standard error (None with one seed).
    pub misfit_before_se: Option<f64>,
    /// χ² with this extension at its calibrated parameters (mean over the seeds).
    pub misfit_after: f64,
    /// Its seed-to-seed standard error (None with one seed).
    pub misfit_after_se: Option<f64>,
    /// 1 − after/before.
    pub explained_fraction: f64,
    /// misfit_after + penalty × parameters (lower is better).
    pub score: f64,
    /// The standard error of `score` (that of `misfit_after`).
    #[serde(default)]
    pub score_se: Option<f64>,
    pub runs: usize,
    pub evaluations: Vec<Evaluation>,
    /// Why it could not be evaluated.
    pub error: Option<String>,
    /// Calibration runs that failed (counted as an infinite misfit), with the reason.
    pub failed_runs: Vec<String>,
    /// Scalar observables of the calibrated run(s) (first calibration test), including those
    /// the data lack: used to say what would separate ambiguous causes.
    pub model_scalars: BTreeMap<String, f64>,
    /// Run directories of the calibrated runs.
    pub run_dirs: Vec<String>,
    /// Per-observable misfit at the calibrated parameters.
    pub mismatches_after: Vec<super::Mismatch>,
    /// Observables of the calibrated runs, per calibration test and seed.
    #[serde(skip)]
    pub obs: Vec<Vec<super::ObsMap>>,
}

/// Causes the data cannot tell apart.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Ambiguity {
    pub candidates: Vec<String>,
    pub explained_fractions: Vec<f64>,
    pub sentence: String,
    /// Score differences from the first candidate and the margins they fell within
    /// (per candidate after the first).
    pub score_differences: Vec<f64>,
    pub margins: Vec<f64>,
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
            c.score_se = c.misfit_after_se;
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

/// One-standard noise of a χ² over `n` observables: a χ² of `n` unit-variance z-scores with
/// non-centrality λ has variance 2(n + 2λ); λ is estimated as max(χ² − n, 0). This is the
/// scatter another realisation of the same sample would give (the dataset's uncertainties
/// are meant as sample-to-sample scatter), and it does not shrink with the initial misfit.
pub fn chi2_noise(chi2: f64, n: usize) -> f64 {
    let n = n as f64;
    (2.0 * (n + 2.0 * (chi2 - n).max(0.0))).sqrt()
}

/// " ± se" (empty without one).
pub fn pm(se: Option<f64>) -> String {
    se.map_or(String::new(), |s| format!(" ± {s:.1}"))
}

/// The combined seed-to-seed standard error of the score difference of `best` and `c`,
/// √(se_best² + se_c²), when both carry one (several seeds).
pub fn seed_noise(best: &Cause, c: &Cause) -> Option<f64> {
    match (best.score_se, c.score_se) {
        (Some(a), Some(b)) => Some((a * a + b * b).sqrt()),
        _ => None,
    }
}

/// The score margin within which `c` cannot be told from `best`. With standard errors
/// from several seeds: `sigmas` × [`seed_noise`]. With one seed: the larger of
/// `threshold` × misfit_before and `sigmas` × √(noise_best² + noise_c²) ([`chi2_noise`] of
/// each calibrated χ² over its observables; the two taken as independent, which
/// over-estimates the noise of runs sharing a seed).
pub fn ambiguity_margin(best: &Cause, c: &Cause, threshold: f64, sigmas: f64) -> f64 {
    if let Some(n) = seed_noise(best, c) {
        return sigmas * n;
    }
    let nb = chi2_noise(best.misfit_after, best.mismatches_after.len());
    let nc = chi2_noise(c.misfit_after, c.mismatches_after.len());
    (threshold * best.misfit_before.max(1e-12)).max(sigmas * (nb * nb + nc * nc).sqrt())
}

/// Candidates that explain at least half the misfit and whose penalised scores are within
/// [`ambiguity_margin`] of the best one are indistinguishable with these data.
/// `data_observables` are the ones the data have; among the rest, those where the calibrated
/// candidates differ by more than three default uncertainties are listed as separating.
pub fn ambiguities(
    causes: &[Cause],
    threshold: f64,
    sigmas: f64,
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
                && (c.score - best.score) < ambiguity_margin(best, c, threshold, sigmas)
        })
        .collect();
    if close.is_empty() {
        return Vec::new();
    }
    let mut names = vec![best.name.clone()];
    let mut fr = vec![best.explained_fraction];
    let mut sep = Vec::new();
    let (mut diffs, mut margins) = (Vec::new(), Vec::new());
    for c in &close {
        names.push(c.name.clone());
        fr.push(c.explained_fraction);
        diffs.push(c.score - best.score);
        margins.push(ambiguity_margin(best, c, threshold, sigmas));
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
    let dm: Vec<String> = diffs
        .iter()
        .zip(&margins)
        .map(|(d, m)| format!("{d:.1} < {m:.1}"))
        .collect();
    let rule = if close.iter().all(|c| seed_noise(best, c).is_some()) {
        format!("{sigmas} seed-to-seed standard errors of the difference")
    } else {
        format!(
            "the larger of {:.0} % of the initial χ² and {sigmas} noises of the difference",
            100.0 * threshold
        )
    };
    let mut sentence = format!(
        "{list} cannot be told apart with the data given: calibrated, they explain {} of the misfit (score difference {} = {rule})",
        pct.join(" and "),
        dm.join(", "),
    );
    if sep.is_empty() {
        sentence
            .push_str("; none of the observables computed from the runs separates them either.");
    } else {
        // One name per observable, even when it separates several pairs.
        let mut names: Vec<String> = Vec::new();
        for s in &sep {
            let k = s.split(':').next().unwrap_or("").to_string();
            if !names.contains(&k) {
                names.push(k);
            }
        }
        sentence.push_str(&format!(
            "; measuring {} would separate them.",
            names.join(", ")
        ));
    }
    vec![Ambiguity {
        candidates: names,
        explained_fractions: fr,
        sentence,
        score_differences: diffs,
        margins,
        would_separate: sep,
    }]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::Mismatch;

    fn cause(name: &str, before: f64, after: f64, n: usize, rm: f64) -> Cause {
        let item = Mismatch {
            observable: "peak_stress_ratio".into(),
            test: "t".into(),
            data: 0.0,
            model: 0.0,
            uncertainty: 1.0,
            z: 0.0,
            points: 1,
            sentence: String::new(),
            seed_z2: vec![0.0],
        };
        Cause {
            rank: 0,
            name: name.into(),
            kind: crate::diagnose::extensions::Kind::Physical,
            description: String::new(),
            params: BTreeMap::new(),
            parameters: 1,
            misfit_before: before,
            misfit_before_se: None,
            misfit_after: after,
            misfit_after_se: None,
            explained_fraction: 0.0,
            score: 0.0,
            score_se: None,
            runs: 1,
            evaluations: Vec::new(),
            error: None,
            failed_runs: Vec::new(),
            model_scalars: [("rm_total_deg".to_string(), rm)].into_iter().collect(),
            run_dirs: Vec::new(),
            mismatches_after: vec![item; n],
            obs: Vec::new(),
        }
    }

    #[test]
    fn chi2_noise_grows_with_the_misfit_left() {
        assert!((chi2_noise(0.0, 7) - 14f64.sqrt()).abs() < 1e-12);
        assert!((chi2_noise(7.0, 7) - 14f64.sqrt()).abs() < 1e-12);
        assert!((chi2_noise(17.0, 7) - 54f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn a_small_initial_misfit_is_judged_by_the_noise_not_by_ten_percent() {
        // χ² 32 → 0 and → 12 on 7 observables: 10 % of 32 is 3.2, but two noises of the
        // difference are 2·√(14 + 2(7 + 2·5)) ≈ 13.9: not separable.
        let mut c = vec![
            cause("a", 32.0, 0.0, 7, 5.0),
            cause("b", 32.0, 12.0, 7, 17.0),
        ];
        rank(&mut c, 2.0);
        let a = ambiguities(&c, 0.1, 2.0, &[]);
        assert_eq!(a.len(), 1, "{a:?}");
        assert_eq!(a[0].candidates, vec!["a".to_string(), "b".to_string()]);
        assert!((a[0].margins[0] - 2.0 * (14.0f64 + 34.0).sqrt()).abs() < 1e-9);
        assert!(a[0].would_separate[0].starts_with("rm_total_deg"));
        // Without the noise term the old 10 % rule separates them.
        assert!(ambiguities(&c, 0.1, 0.0, &[]).is_empty());
        // A large gap is not noise.
        let mut c = vec![
            cause("a", 290.0, 0.2, 15, 5.0),
            cause("b", 290.0, 75.0, 15, 17.0),
        ];
        rank(&mut c, 2.0);
        assert!(ambiguities(&c, 0.1, 2.0, &[]).is_empty());
    }

    #[test]
    fn with_seeds_the_standard_errors_decide() {
        // Score gap 10: within 2 × √(3² + 3²) ≈ 8.5? No: separable. With se 4: 11.3, not.
        let mut c = vec![
            cause("a", 100.0, 10.0, 7, 5.0),
            cause("b", 100.0, 20.0, 7, 17.0),
        ];
        for x in &mut c {
            x.misfit_after_se = Some(3.0);
        }
        rank(&mut c, 2.0);
        assert!(ambiguities(&c, 0.1, 2.0, &[]).is_empty());
        for x in &mut c {
            x.misfit_after_se = Some(4.0);
        }
        rank(&mut c, 2.0);
        let a = ambiguities(&c, 0.1, 2.0, &[]);
        assert_eq!(a.len(), 1, "{a:?}");
        assert!((a[0].margins[0] - 2.0 * 32f64.sqrt()).abs() < 1e-9);
        assert!(a[0].sentence.contains("seed-to-seed"), "{}", a[0].sentence);
        // One candidate without a standard error: the one-seed rule (10 % of 100 = 10 and
        // two χ² noises 2·√(2(7 + 2·3) + 2(7 + 2·13)) = 2·√92 ≈ 19.2).
        c[1].misfit_after_se = None;
        rank(&mut c, 2.0);
        let a = ambiguities(&c, 0.1, 2.0, &[]);
        assert!((a[0].margins[0] - 2.0 * 92f64.sqrt()).abs() < 1e-9, "{a:?}");
    }
}
