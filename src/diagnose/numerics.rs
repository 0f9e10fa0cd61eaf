//! Numerical candidates are not causes: when the best-ranked candidate is numerical
//! (damping, inertial number, time step), the model's response depends on its numerics, so
//! the diagnosis checks the convergence of the model instead of recommending it, and
//! recommends the best non-numerical candidate ([`recommend`], [`check`]).
use serde::Serialize;

use super::context::{Ctx, sanitize};
use super::extensions::Kind;
use super::misfit::{self, Misfit};
use super::rank::Cause;
use crate::scene::{Protocol, Scene};

/// The sentence the convergence check leads the report with.
pub const NOT_CONVERGED: &str =
    "the model is not quasi-static / converged; fix the numerics before reading a physical cause";

/// What the ranking recommends: indices into the ranked causes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Recommendation {
    /// The cause recommended: the best non-numerical one explaining at least `min_explained`.
    pub chosen: Option<usize>,
    /// The numerical cause ranked first (explaining at least `min_explained`): the model is
    /// to be checked for convergence before any cause is read.
    pub numerical_best: Option<usize>,
}

/// The recommendation of ranked `causes` (rank 1 = best; rank 0 not evaluated): the first
/// ranked cause if it is physical or a measurement, else — the first being numerical — the
/// best non-numerical one, with the numerical one flagged.
pub fn recommend(causes: &[Cause], min_explained: f64) -> Recommendation {
    let good = |c: &Cause| c.rank > 0 && c.explained_fraction >= min_explained;
    let mut ranked: Vec<usize> = (0..causes.len()).filter(|&i| good(&causes[i])).collect();
    ranked.sort_by_key(|&i| causes[i].rank);
    let best = causes
        .iter()
        .position(|c| c.rank == 1)
        .filter(|&i| good(&causes[i]));
    let Some(b) = best else {
        return Recommendation {
            chosen: None,
            numerical_best: None,
        };
    };
    if causes[b].kind != Kind::Numerical {
        return Recommendation {
            chosen: Some(b),
            numerical_best: None,
        };
    }
    Recommendation {
        chosen: ranked
            .into_iter()
            .find(|&i| causes[i].kind != Kind::Numerical),
        numerical_best: Some(b),
    }
}

/// One run of the convergence check: the model with one numerical setting changed.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ConvergenceRun {
    /// What was changed, e.g. `inertial number halved: 1.000e-3 → 5.000e-4`.
    pub change: String,
    /// χ² against the data on the calibration tests (infinite when the run failed).
    pub misfit: f64,
    /// `misfit` − the unchanged model's χ².
    pub misfit_change: f64,
    /// χ² of the changed run against the unchanged model's own observables (with the data's
    /// uncertainties): how far the response moved. A converged model moves by no more than
    /// its realisation noise.
    pub response_change: f64,
    /// Why the run failed.
    pub error: Option<String>,
    pub run_dirs: Vec<String>,
}

/// The convergence check made instead of recommending a numerical candidate.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ConvergenceCheck {
    /// The numerical candidate ranked first, its parameters and the fraction it explains.
    pub numerical_candidate: String,
    pub params: std::collections::BTreeMap<String, f64>,
    pub explained_fraction: f64,
    /// The unchanged model's χ² on the calibration tests.
    pub misfit_before: f64,
    pub runs: Vec<ConvergenceRun>,
    /// [`NOT_CONVERGED`].
    pub verdict: String,
}

/// The two changes checked: the inertial number (or strain rate) halved and the local
/// damping halved (set to 0.1 when the model has none); the changed scene and its wording.
fn changes(base: &Scene) -> Vec<(String, Scene)> {
    let mut out = Vec::new();
    let mut s = base.clone();
    if let Protocol::Biaxial(b) = &mut s.protocol {
        let change = match (b.strain_rate.as_mut(), b.inertial_number.as_mut()) {
            (Some(r), _) => {
                let old = *r;
                *r *= 0.5;
                format!("strain rate halved: {old:.3e} → {:.3e} 1/s", *r)
            }
            (None, Some(i)) => {
                let old = *i;
                *i *= 0.5;
                format!("inertial number halved: {old:.3e} → {:.3e}", *i)
            }
            (None, None) => String::new(),
        };
        if !change.is_empty() {
            out.push((change, s));
        }
    }
    let mut s = base.clone();
    let old = s.damping.local;
    s.damping.local = if old > 0.0 { 0.5 * old } else { 0.1 };
    let verb = if old > 0.0 { "halved" } else { "set" };
    out.push((
        format!("local damping {verb}: {old:.3} → {:.3}", s.damping.local),
        s,
    ));
    out
}

/// Run the model with each of [`changes`] on the calibration tests `calib` (runs under
/// `OUT/runs/convergence/`), scored against the data and against the unchanged model's
/// observables `base_obs` (per calibration test, per seed; the response's change is taken on
/// the first seed, the same sample realisation in both); `cause` is the numerical candidate
/// ranked first.
pub(super) fn check(
    ctx: &Ctx,
    cause: &Cause,
    calib: &[usize],
    base_misfit: f64,
    base_obs: &[super::context::TestObs],
) -> ConvergenceCheck {
    let root = ctx.out.join("runs").join("convergence");
    let list = changes(&ctx.base);
    let runs = super::par_map(&list, ctx.opts.jobs, |(change, scene)| {
        let dir = root.join(sanitize(change.split(':').next().unwrap_or("change")));
        match ctx.evaluate(scene, calib, &dir, false) {
            Ok(e) => {
                let mut moved = Misfit::default();
                for (k, &t) in calib.iter().enumerate() {
                    let (Some(before), Some(after)) = (base_obs[k].first(), e.obs[k].first())
                    else {
                        continue;
                    };
                    moved.merge(misfit::compare(
                        &ctx.data.tests[t].name,
                        before,
                        after,
                        &ctx.unc,
                        &Default::default(),
                    ));
                }
                ConvergenceRun {
                    change: change.clone(),
                    misfit: e.misfit.total,
                    misfit_change: e.misfit.total - base_misfit,
                    response_change: moved.total,
                    error: None,
                    run_dirs: e.dirs,
                }
            }
            Err(err) => ConvergenceRun {
                change: change.clone(),
                misfit: f64::INFINITY,
                misfit_change: f64::INFINITY,
                response_change: f64::INFINITY,
                error: Some(err.to_string()),
                run_dirs: Vec::new(),
            },
        }
    });
    for r in &runs {
        ctx.say(&format!(
            "convergence: {}: χ² {base_misfit:.1} → {:.1} (response moved by χ² {:.1})",
            r.change, r.misfit, r.response_change
        ));
    }
    ConvergenceCheck {
        numerical_candidate: cause.name.clone(),
        params: cause.params.clone(),
        explained_fraction: cause.explained_fraction,
        misfit_before: base_misfit,
        runs,
        verdict: NOT_CONVERGED.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    fn cause(name: &str, kind: Kind, after: f64) -> Cause {
        Cause {
            rank: 0,
            name: name.into(),
            kind,
            description: String::new(),
            params: BTreeMap::new(),
            parameters: 1,
            misfit_before: 100.0,
            misfit_before_se: None,
            misfit_after: after,
            misfit_after_se: None,
            score_se: None,
            explained_fraction: 0.0,
            score: 0.0,
            runs: 1,
            evaluations: Vec::new(),
            error: None,
            failed_runs: Vec::new(),
            model_scalars: BTreeMap::new(),
            run_dirs: Vec::new(),
            mismatches_after: Vec::new(),
            obs: Vec::new(),
        }
    }

    fn ranked(list: Vec<Cause>) -> Vec<Cause> {
        let mut c = list;
        super::super::rank::rank(&mut c, 2.0);
        c
    }

    #[test]
    fn a_numerical_best_is_checked_not_recommended() {
        let c = ranked(vec![
            cause("interparticle_friction", Kind::Physical, 40.0),
            cause("damping", Kind::Numerical, 5.0),
            cause("stress_reading", Kind::Measurement, 70.0),
        ]);
        let r = recommend(&c, 0.2);
        assert_eq!(c[r.numerical_best.unwrap()].name, "damping");
        assert_eq!(c[r.chosen.unwrap()].name, "interparticle_friction");
    }

    #[test]
    fn a_physical_or_measurement_best_is_recommended() {
        let c = ranked(vec![
            cause("damping", Kind::Numerical, 30.0),
            cause("stress_reading", Kind::Measurement, 3.0),
        ]);
        let r = recommend(&c, 0.2);
        assert_eq!(r.numerical_best, None);
        assert_eq!(c[r.chosen.unwrap()].name, "stress_reading");
    }

    #[test]
    fn nothing_is_recommended_when_only_numerics_explain() {
        let c = ranked(vec![
            cause("damping", Kind::Numerical, 5.0),
            cause("time_step", Kind::Numerical, 8.0),
            cause("wall_friction", Kind::Physical, 95.0),
        ]);
        let r = recommend(&c, 0.2);
        assert_eq!(c[r.numerical_best.unwrap()].name, "damping");
        assert_eq!(r.chosen, None, "wall_friction explains 5 % only");
        // Below min_explained nothing is flagged either.
        let c = ranked(vec![cause("damping", Kind::Numerical, 95.0)]);
        assert_eq!(
            recommend(&c, 0.2),
            Recommendation {
                chosen: None,
                numerical_best: None
            }
        );
    }

    #[test]
    fn the_check_halves_the_inertial_number_and_the_damping() {
        let mut s = crate::scene::parse(include_str!("../../scenes/diagnose_model.ron"), "model")
            .expect("the model scene parses");
        let ch = changes(&s);
        assert_eq!(ch.len(), 2);
        let Protocol::Biaxial(b) = &ch[0].1.protocol else {
            panic!("biaxial")
        };
        assert_eq!(b.inertial_number, Some(5e-4));
        assert_eq!(ch[1].1.damping.local, 0.1);
        s.damping.local = 0.0;
        assert_eq!(changes(&s)[1].1.damping.local, 0.1);
    }
}
