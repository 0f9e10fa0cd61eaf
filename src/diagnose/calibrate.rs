//! Bounded optimisers that need few runs. Every evaluation is a simulation, and its misfit is
//! noisy: a small chaotic sample decorrelates between neighbouring parameter values, so the
//! misfit is a smooth trend plus a jagged scatter.
//!
//! Parameters are searched in unit coordinates u ∈ [0, 1] (log-mapped for log parameters).
//! - no parameter: one run;
//! - one integer parameter: both bounds, then the other integers, nearest the middle first;
//! - one continuous parameter: a grid that includes both bounds, with [`grid_points`] points
//!   (5 to 8, set by the range's width against the parameter's resolution); then a weighted
//!   local quadratic of misfit against u over the points around the best one ([`local_fit`]);
//!   its minimum (clamped to those points' span, hence to the range) is evaluated and the fit
//!   redone with it, until the budget is spent or the fitted minimum falls on a point already
//!   evaluated (then the wider gap beside it is halved). The answer is the lowest point evaluated
//!   at the last fitted minimum (within 2 % of the range) unless an evaluated point is lower
//!   by more than two noises ([`accept`]): the seed-to-seed standard errors when several
//!   seeds are run, else the fit's residual scatter;
//! - two or more: the centre and the corners of the box (the axis ends when the corners would
//!   take more than half the budget), then a coordinate search from the best of them with
//!   step 1/4, halved when no move improves.
//!
//! Common random numbers: every run of a calibration uses the same seeds, so differences
//! between runs come from the parameters, not from different packings.
use serde::Serialize;

use super::error::DiagnoseError;
use super::extensions::Param;

/// The misfit of one evaluation: the mean over the seeds run and its seed-to-seed standard
/// error (None with one seed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Score {
    pub mean: f64,
    pub se: Option<f64>,
}

impl From<f64> for Score {
    fn from(mean: f64) -> Self {
        Score { mean, se: None }
    }
}

/// One evaluation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Evaluation {
    pub values: Vec<f64>,
    /// Mean χ² over the seeds.
    pub misfit: f64,
    /// Seed-to-seed standard error of `misfit` (None with one seed).
    pub misfit_se: Option<f64>,
    /// Whether the point is the minimum of a fitted quadratic.
    pub fitted: bool,
}

/// What a calibration returns.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Calibration {
    /// The parameters accepted.
    pub best: Vec<f64>,
    /// Their evaluated misfit and its standard error.
    pub misfit: f64,
    pub misfit_se: Option<f64>,
    /// Index of the accepted evaluation in `evaluations`.
    pub best_index: usize,
    pub evaluations: Vec<Evaluation>,
}

/// Unit-coordinate gap below which two points count as one.
const MIN_GAP: f64 = 0.01;
/// Relative resolution of a linear parameter (of its larger bound) …
const LINEAR_RESOLUTION: f64 = 0.12;
/// … and of a log parameter (a factor).
const LOG_RESOLUTION: f64 = 1.25;
/// Unit-coordinate distance from a fitted minimum within which evaluated points count as
/// at it (2 % of the range: 10 % of a value a fifth of the way up a range from 0).
const NEAR: f64 = 0.02;
/// Points of the local quadratic fit.
const FIT_POINTS: usize = 7;

/// Minimise `f` over `params` with at most `budget` evaluations. `f` returns the misfit (an
/// `f64`, or a [`Score`] with its standard error); errors count as an infinite misfit and
/// are returned when every evaluation failed.
pub fn minimise<S: Into<Score>>(
    params: &[Param],
    budget: usize,
    f: impl FnMut(&[f64]) -> Result<S, DiagnoseError>,
) -> Result<Calibration, DiagnoseError> {
    let budget = budget.max(1);
    let mut s = Search {
        params,
        f,
        evals: Vec::new(),
        fitted: Vec::new(),
        last_err: None,
    };
    let mut fit = None;
    match params.len() {
        0 => {
            s.eval(&[]);
        }
        1 if params[0].integer => s.integers(budget),
        1 => fit = s.line(budget),
        k => s.coordinates(k, budget),
    }
    s.finish(fit)
}

/// Grid points of a bounded one-parameter search (bounds included): the range's width over
/// the parameter's resolution (12 % of the larger bound, or a factor 1.25 for a log
/// parameter), plus one, between 5 and 8.
pub fn grid_points(p: &Param) -> usize {
    let (width, res) = if p.log {
        ((p.hi / p.lo).ln().abs(), LOG_RESOLUTION.ln())
    } else {
        (
            (p.hi - p.lo).abs(),
            LINEAR_RESOLUTION * p.lo.abs().max(p.hi.abs()),
        )
    };
    if !(width.is_finite() && res > 0.0) {
        return 5;
    }
    ((width / res).ceil() as usize + 1).clamp(5, 8)
}

/// The evaluations of one calibration.
struct Search<'a, F> {
    params: &'a [Param],
    f: F,
    /// (unit coordinates, score) in evaluation order.
    evals: Vec<(Vec<f64>, Score)>,
    /// Whether each evaluation is a fitted minimum.
    fitted: Vec<bool>,
    /// The error of the last failed evaluation.
    last_err: Option<DiagnoseError>,
}

impl<S: Into<Score>, F: FnMut(&[f64]) -> Result<S, DiagnoseError>> Search<'_, F> {
    /// The mean misfit at unit coordinates `u` (a point already evaluated is not run again).
    fn eval(&mut self, u: &[f64]) -> f64 {
        let params = self.params;
        let v: Vec<f64> = params.iter().zip(u).map(|(p, u)| p.at(*u)).collect();
        // Integer rounding can map two unit points to one value.
        if let Some(e) = self.evals.iter().find(|e| {
            e.0.iter()
                .zip(params)
                .map(|(u, p)| p.at(*u))
                .zip(&v)
                .all(|(a, b)| a == *b)
        }) {
            return e.1.mean;
        }
        let s = match (self.f)(&v) {
            Ok(s) => {
                let s: Score = s.into();
                if s.mean.is_finite() {
                    s
                } else {
                    f64::INFINITY.into()
                }
            }
            Err(e) => {
                self.last_err = Some(e);
                f64::INFINITY.into()
            }
        };
        self.evals.push((u.to_vec(), s));
        self.fitted.push(false);
        s.mean
    }

    /// One integer parameter: the bounds, then the integers nearest the middle first.
    fn integers(&mut self, budget: usize) {
        let p = &self.params[0];
        let (lo, hi) = (p.lo.round() as i64, p.hi.round() as i64);
        let mid = (lo + hi) as f64 / 2.0;
        let mut inner: Vec<i64> = (lo + 1..hi).collect();
        inner.sort_by(|a, b| (*a as f64 - mid).abs().total_cmp(&(*b as f64 - mid).abs()));
        let mut ints = vec![lo];
        if hi > lo {
            ints.push(hi);
        }
        ints.extend(inner);
        for k in ints.into_iter().take(budget) {
            self.eval(&[p.unit(k as f64)]);
        }
    }

    /// One continuous parameter: the grid, then fitted minima (see the module).
    fn line(&mut self, budget: usize) -> Option<Fit> {
        let n = grid_points(&self.params[0])
            .min(budget.saturating_sub(1))
            .max(budget.min(2));
        if n < 2 {
            self.eval(&[0.5]);
        } else {
            for i in 0..n {
                self.eval(&[i as f64 / (n - 1) as f64]);
            }
        }
        let mut fit = None;
        while self.evals.len() < budget {
            let pts = finite_points(&self.evals);
            let Some(ft) = local_fit(&pts) else { break };
            fit = Some(ft);
            if let Some(i) = self.nearest(ft.u) {
                self.fitted[i] = true;
                let Some(u) = split_gap(&pts, ft.u) else {
                    break;
                };
                self.eval(&[u]);
            } else {
                self.eval(&[ft.u]);
                if let Some(f) = self.fitted.last_mut() {
                    *f = true;
                }
            }
        }
        // The last fit, redone with every point.
        let pts = finite_points(&self.evals);
        if let Some(ft) = local_fit(&pts) {
            fit = Some(ft);
        }
        fit
    }

    /// The evaluation within [`MIN_GAP`] of `u` (one parameter).
    fn nearest(&self, u: f64) -> Option<usize> {
        self.evals
            .iter()
            .enumerate()
            .filter(|(_, e)| (e.0[0] - u).abs() < MIN_GAP)
            .min_by(|a, b| (a.1.0[0] - u).abs().total_cmp(&(b.1.0[0] - u).abs()))
            .map(|(i, _)| i)
    }

    /// `k` ≥ 2 parameters: the centre and the corners (or the axis ends), then coordinate
    /// search from the best of them, step halved when no move improves.
    fn coordinates(&mut self, k: usize, budget: usize) {
        let mut starts = vec![vec![0.5; k]];
        if k < 16 && (1usize << k) < budget / 2 {
            for m in 0..1usize << k {
                starts.push((0..k).map(|d| ((m >> d) & 1) as f64).collect());
            }
        } else {
            for d in 0..k {
                for end in [0.0, 1.0] {
                    let mut x = vec![0.5; k];
                    x[d] = end;
                    starts.push(x);
                }
            }
        }
        let (mut x, mut fx) = (starts[0].clone(), f64::INFINITY);
        for y in starts.into_iter().take(budget) {
            let fy = self.eval(&y);
            if fy < fx {
                (x, fx) = (y, fy);
            }
        }
        let mut step = 0.25;
        while self.evals.len() < budget && step > 0.02 {
            let mut moved = false;
            for d in 0..k {
                for s in [step, -step] {
                    if self.evals.len() >= budget {
                        break;
                    }
                    let mut y = x.clone();
                    y[d] = (y[d] + s).clamp(0.0, 1.0);
                    if (y[d] - x[d]).abs() < 1e-12 {
                        continue;
                    }
                    let fy = self.eval(&y);
                    if fy < fx {
                        x = y;
                        fx = fy;
                        moved = true;
                        break;
                    }
                }
            }
            if !moved {
                step /= 2.0;
            }
        }
    }

    /// The accepted evaluation and every evaluation in parameter values.
    fn finish(self, fit: Option<Fit>) -> Result<Calibration, DiagnoseError> {
        let params = self.params;
        if self.evals.is_empty() {
            return Err(DiagnoseError::NoEvaluation);
        }
        let ib = accept(&self.evals, fit);
        let best = &self.evals[ib];
        if !best.1.mean.is_finite() {
            return Err(self.last_err.unwrap_or(DiagnoseError::EveryRunFailed));
        }
        let to_values =
            |u: &[f64]| -> Vec<f64> { params.iter().zip(u).map(|(p, u)| p.at(*u)).collect() };
        Ok(Calibration {
            best: to_values(&best.0),
            misfit: best.1.mean,
            misfit_se: best.1.se,
            best_index: ib,
            evaluations: self
                .evals
                .iter()
                .zip(&self.fitted)
                .map(|(e, f)| Evaluation {
                    values: to_values(&e.0),
                    misfit: e.1.mean,
                    misfit_se: e.1.se,
                    fitted: *f,
                })
                .collect(),
        })
    }
}

/// The finite evaluations of a one-parameter search as (u, misfit, se), sorted by u.
fn finite_points(evals: &[(Vec<f64>, Score)]) -> Vec<(f64, f64, Option<f64>)> {
    let mut pts: Vec<(f64, f64, Option<f64>)> = evals
        .iter()
        .filter(|e| e.1.mean.is_finite())
        .map(|e| (e.0[0], e.1.mean, e.1.se))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    pts
}

/// A local quadratic fit of misfit against u.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fit {
    /// The fitted minimum (clamped to the span of the points fitted).
    pub u: f64,
    /// The span of the points fitted.
    pub lo: f64,
    pub hi: f64,
    /// y = a + b(u − u0) + c(u − u0)².
    coef: (f64, f64, f64, f64),
    /// Rms of the residuals (degrees of freedom counted; None with 3 points).
    pub residual: Option<f64>,
}

impl Fit {
    /// The fitted misfit at `u`.
    pub fn at(&self, u: f64) -> f64 {
        let (a, b, c, u0) = self.coef;
        a + b * (u - u0) + c * (u - u0).powi(2)
    }
}

/// Least-squares quadratic through the [`FIT_POINTS`] points (sorted by u) nearest the
/// minimum: first around the lowest point, then around the fitted minimum until the points
/// stay the same (so that one lucky point does not pull the fit to itself); None with fewer
/// than 3 finite points. A concave or flat fit gives the lower end of the points' span.
pub fn local_fit(pts: &[(f64, f64, Option<f64>)]) -> Option<Fit> {
    if pts.len() < 3 {
        return None;
    }
    let ib = (0..pts.len()).min_by(|a, b| pts[*a].1.total_cmp(&pts[*b].1))?;
    let m = FIT_POINTS.min(pts.len());
    let mut centre = pts[ib].0;
    let mut start = usize::MAX;
    let mut fit = None;
    for _ in 0..4 {
        // The m points nearest `centre`: a window of consecutive points.
        let mut s = ib.min(pts.len() - m);
        while s > 0 && (pts[s - 1].0 - centre).abs() < (pts[s + m - 1].0 - centre).abs() {
            s -= 1;
        }
        while s + m < pts.len() && (pts[s + m].0 - centre).abs() < (pts[s].0 - centre).abs() {
            s += 1;
        }
        if s == start {
            break;
        }
        start = s;
        let win = &pts[s..s + m];
        let f = fit_window(win, centre)?;
        centre = f.u;
        fit = Some(f);
    }
    fit
}

/// The least-squares quadratic of `win` (sorted by u), expanded about `u0`.
fn fit_window(win: &[(f64, f64, Option<f64>)], u0: f64) -> Option<Fit> {
    let m = win.len();
    let w = vec![1.0; m];
    let (a, b, c) = quadratic(win, &w, u0)?;
    let (lo, hi) = (win[0].0, win[m - 1].0);
    let mut fit = Fit {
        u: lo,
        lo,
        hi,
        coef: (a, b, c, u0),
        residual: None,
    };
    fit.u = if c > 1e-12 * (a.abs() + b.abs() + 1.0) {
        (u0 - b / (2.0 * c)).clamp(lo, hi)
    } else if fit.at(lo) <= fit.at(hi) {
        lo
    } else {
        hi
    };
    let ssr: f64 = win.iter().map(|p| (p.1 - fit.at(p.0)).powi(2)).sum();
    fit.residual = (m > 3).then(|| (ssr / (m - 3) as f64).sqrt());
    Some(fit)
}

/// Coefficients (a, b, c) of y = a + b(u − u0) + c(u − u0)² minimising Σ w (y − fit)².
fn quadratic(pts: &[(f64, f64, Option<f64>)], w: &[f64], u0: f64) -> Option<(f64, f64, f64)> {
    // Normal equations M·(a, b, c) = r with M[i][j] = Σ w x^(i+j), r[i] = Σ w x^i y.
    let mut s = [0.0f64; 5];
    let mut r = [0.0f64; 3];
    for (p, w) in pts.iter().zip(w) {
        let x = p.0 - u0;
        let mut xp = 1.0;
        for (k, sk) in s.iter_mut().enumerate() {
            *sk += w * xp;
            if k < 3 {
                r[k] += w * xp * p.1;
            }
            xp *= x;
        }
    }
    let m = [[s[0], s[1], s[2]], [s[1], s[2], s[3]], [s[2], s[3], s[4]]];
    let det = |m: &[[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(&m);
    if !d.is_finite() || d.abs() < 1e-300 {
        return None;
    }
    let col = |j: usize| {
        let mut mj = m;
        for i in 0..3 {
            mj[i][j] = r[i];
        }
        det(&mj) / d
    };
    let (a, b, c) = (col(0), col(1), col(2));
    (a.is_finite() && b.is_finite() && c.is_finite()).then_some((a, b, c))
}

/// A point halving the wider gap beside `u` among `pts` (sorted by u), when that gap is
/// wider than 4 × [`MIN_GAP`].
fn split_gap(pts: &[(f64, f64, Option<f64>)], u: f64) -> Option<f64> {
    let left = pts.iter().map(|p| p.0).rfind(|x| *x < u - MIN_GAP);
    let right = pts.iter().map(|p| p.0).find(|x| *x > u + MIN_GAP);
    let gl = left.map_or(0.0, |l| u - l);
    let gr = right.map_or(0.0, |r| r - u);
    let (g, x) = if gr >= gl {
        (gr, u + 0.5 * gr)
    } else {
        (gl, u - 0.5 * gl)
    };
    (g > 4.0 * MIN_GAP).then_some(x)
}

/// The evaluation a search accepts: the lowest of the evaluated points within [`NEAR`] of
/// the last fit's minimum (else the point the fit puts lowest among those it spans), unless
/// the lowest evaluation of all is below it by more than two noises — √(se² + se²) of the
/// two points when both carry a standard error, else the fit's residual scatter. Without a
/// fit, the lowest evaluation.
fn accept(evals: &[(Vec<f64>, Score)], fit: Option<Fit>) -> usize {
    let by_mean = |a: &usize, b: &usize| evals[*a].1.mean.total_cmp(&evals[*b].1.mean);
    let ib = (0..evals.len()).min_by(by_mean).unwrap_or(0);
    let Some(fit) = fit else { return ib };
    let finite = |i: &usize| evals[*i].1.mean.is_finite();
    let near = (0..evals.len())
        .filter(finite)
        .filter(|&i| (evals[i].0[0] - fit.u).abs() <= NEAR)
        .min_by(by_mean);
    let spanned = || {
        (0..evals.len())
            .filter(finite)
            .filter(|&i| (fit.lo..=fit.hi).contains(&evals[i].0[0]))
            .min_by(|a, b| fit.at(evals[*a].0[0]).total_cmp(&fit.at(evals[*b].0[0])))
    };
    let Some(jf) = near.or_else(spanned) else {
        return ib;
    };
    let (b, f) = (evals[ib].1, evals[jf].1);
    let noise = match (b.se, f.se) {
        (Some(x), Some(y)) => (x * x + y * y).sqrt(),
        _ => fit.residual.unwrap_or(0.0),
    };
    if b.mean < f.mean - 2.0 * noise {
        ib
    } else {
        jf
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_parabola_minimum_in_few_runs() {
        let p = [Param::linear("x", 0.0, 0.5)];
        let c = minimise(&p, 7, |v| Ok((v[0] - 0.2).powi(2))).unwrap();
        assert!((c.best[0] - 0.2).abs() < 0.01, "{:?}", c);
        assert!(c.evaluations.len() <= 7);
        // Both bounds are evaluated.
        assert!(c.evaluations.iter().any(|e| e.values[0] == 0.0));
        assert!(c.evaluations.iter().any(|e| e.values[0] == 0.5));
    }

    #[test]
    fn log_parameter_and_two_dimensions() {
        let p = [Param::log("s", 0.2, 5.0)];
        let c = minimise(&p, 8, |v| Ok((v[0].ln() - 3f64.ln()).powi(2))).unwrap();
        assert!((c.best[0] / 3.0 - 1.0).abs() < 0.1, "{:?}", c);
        let p = [Param::linear("a", 0.0, 1.0), Param::linear("b", 0.0, 1.0)];
        let c = minimise(&p, 20, |v| Ok((v[0] - 0.3).powi(2) + (v[1] - 0.7).powi(2))).unwrap();
        assert!(
            (c.best[0] - 0.3).abs() < 0.07 && (c.best[1] - 0.7).abs() < 0.07,
            "{:?}",
            c
        );
        // The corners are evaluated.
        for corner in [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]] {
            assert!(
                c.evaluations.iter().any(|e| e.values == corner),
                "{corner:?}"
            );
        }
    }

    #[test]
    fn integers_are_enumerated() {
        let p = [Param::integer("n", 4.0, 8.0)];
        let c = minimise(&p, 10, |v| Ok((v[0] - 6.0).abs())).unwrap();
        assert_eq!(c.best, vec![6.0]);
        assert_eq!(c.evaluations.len(), 5);
        // With a short budget the bounds come first.
        let c = minimise(&p, 2, |v| Ok((v[0] - 6.0).abs())).unwrap();
        let v: Vec<f64> = c.evaluations.iter().map(|e| e.values[0]).collect();
        assert_eq!(v, vec![4.0, 8.0]);
    }

    #[test]
    fn grids_follow_the_range_width() {
        assert_eq!(grid_points(&Param::linear("rolling_friction", 0.0, 0.5)), 8);
        assert_eq!(grid_points(&Param::linear("porosity", 0.11, 0.23)), 6);
        assert_eq!(grid_points(&Param::log("stiffness_scale", 0.25, 4.0)), 8);
        assert_eq!(grid_points(&Param::linear("narrow", 0.5, 0.55)), 5);
    }

    /// Deterministic pseudo-noise in [−1, 1] of the bits of `x` and a `phase`: unrelated
    /// between neighbouring values, like the misfit of a chaotic sample.
    fn noise(x: f64, phase: u64) -> f64 {
        let mut h = x.to_bits() ^ phase.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
        h ^= h >> 33;
        (h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    /// The calibrated value of `f` (with its noise phase) over `p` with the default budget
    /// of 10 runs, for eight noise phases.
    fn calibrated(p: &Param, f: impl Fn(f64, u64) -> f64) -> Vec<f64> {
        (0..8)
            .map(|phase| {
                let c = minimise(std::slice::from_ref(p), 10, |v| Ok(f(v[0], phase))).unwrap();
                assert!(c.evaluations.len() <= 10);
                c.best[0]
            })
            .collect()
    }

    #[test]
    fn a_noisy_minimum_inside_the_range_is_recovered_within_ten_percent() {
        // μr = 0.2 in [0, 0.5]; noise ±2 on a rise of 27 to the far bound (more than the
        // rise between neighbouring grid points near the minimum).
        let p = Param::linear("rolling_friction", 0.0, 0.5);
        let got = calibrated(&p, |x, k| {
            10.0 + 300.0 * (x - 0.2).powi(2) + 2.0 * noise(x, k)
        });
        assert!(got.iter().all(|x| (x - 0.2).abs() <= 0.02), "{got:?}");
        // μ = 0.2 in [0, 0.8] (a 4-point grid missed it): noise ±4 on a rise of 144.
        let p = Param::linear("wall_friction", 0.0, 0.8);
        let got = calibrated(&p, |x, k| {
            14.0 + 400.0 * (x - 0.2).powi(2) + 4.0 * noise(x, k)
        });
        assert!(got.iter().all(|x| (x - 0.2).abs() <= 0.02), "{got:?}");
        // A log parameter: stiffness × 3 in [0.25, 4].
        let p = Param::log("stiffness_scale", 0.25, 4.0);
        let got = calibrated(&p, |x, k| 40.0 * (x / 3.0).ln().powi(2) + 2.0 * noise(x, k));
        assert!(got.iter().all(|x| (x / 3.0 - 1.0).abs() <= 0.1), "{got:?}");
    }

    #[test]
    fn a_noisy_minimum_at_a_bound_is_recovered() {
        // μw = 0 at the lower end of [0, 0.8]: within 10 % of the range's width … to zero.
        let p = Param::linear("wall_friction", 0.0, 0.8);
        let got = calibrated(&p, |x, k| 5.0 + 50.0 * x + 30.0 * x * x + 2.0 * noise(x, k));
        assert!(got.iter().all(|x| *x <= 0.04), "{got:?}");
        // μ = 0.8 at the upper end of [0.05, 0.8].
        let p = Param::linear("friction", 0.05, 0.8);
        let got = calibrated(&p, |x, k| {
            60.0 * (0.8 - x) + 100.0 * (0.8 - x).powi(2) + 2.0 * noise(x, k)
        });
        assert!(got.iter().all(|x| (x - 0.8).abs() <= 0.08), "{got:?}");
    }

    #[test]
    fn standard_errors_are_carried_and_decide_acceptance() {
        let p = [Param::linear("x", 0.0, 0.5)];
        let c = minimise(&p, 10, |v| {
            Ok(Score {
                mean: 10.0 + 300.0 * (v[0] - 0.2).powi(2) + 2.0 * noise(v[0], 1),
                se: Some(3.0),
            })
        })
        .unwrap();
        assert!((c.best[0] - 0.2).abs() <= 0.02, "{c:?}");
        assert_eq!(c.misfit_se, Some(3.0));
        assert!(c.evaluations.iter().all(|e| e.misfit_se == Some(3.0)));
        assert!(c.evaluations.iter().any(|e| e.fitted), "{c:?}");
    }
}
