//! Bounded optimisers that need few runs (every evaluation is a simulation).
//!
//! Parameters are searched in unit coordinates u ∈ [0, 1] (log-mapped for log parameters).
//! - no parameter: one run;
//! - one integer parameter: the integers in range, nearest the middle first;
//! - one continuous parameter: a coarse grid of 4 points (the misfit of a small DEM sample is
//!   not smooth, so a pure golden-section search could lock onto a local dip), then Brent-style
//!   refinement around the best point: a parabolic step through the best point and its two
//!   neighbours when it falls inside the bracket and not too close to a known point, else a
//!   golden-section step into the larger side;
//! - two or more: coordinate search from the centre with step 1/4, halved when no move
//!   improves.
//!
//! Common random numbers: every run of a calibration uses the model's seed, so differences
//! between runs come from the parameters, not from different packings.
use serde::Serialize;

use super::error::DiagnoseError;
use super::extensions::Param;

/// One evaluation.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Evaluation {
    pub values: Vec<f64>,
    pub misfit: f64,
}

/// What a calibration returns.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Calibration {
    pub best: Vec<f64>,
    pub misfit: f64,
    pub evaluations: Vec<Evaluation>,
}

const GOLD: f64 = 0.381_966_011_250_105;
const MIN_GAP: f64 = 0.01;

/// Minimise `f` over `params` with at most `budget` evaluations. `f` returns the misfit
/// (errors count as an infinite misfit and are returned when every evaluation failed).
pub fn minimise(
    params: &[Param],
    budget: usize,
    f: impl FnMut(&[f64]) -> Result<f64, DiagnoseError>,
) -> Result<Calibration, DiagnoseError> {
    let budget = budget.max(1);
    let mut s = Search {
        params,
        f,
        evals: Vec::new(),
        last_err: None,
    };
    match params.len() {
        0 => {
            s.eval(&[]);
        }
        1 if params[0].integer => s.integers(budget),
        1 => s.line(budget),
        k => s.coordinates(k, budget),
    }
    s.finish()
}

/// The evaluations of one calibration.
struct Search<'a, F> {
    params: &'a [Param],
    f: F,
    /// (unit coordinates, misfit) in evaluation order.
    evals: Vec<(Vec<f64>, f64)>,
    /// The error of the last failed evaluation.
    last_err: Option<DiagnoseError>,
}

impl<F: FnMut(&[f64]) -> Result<f64, DiagnoseError>> Search<'_, F> {
    /// The misfit at unit coordinates `u` (a point already evaluated is not run again).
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
            return e.1;
        }
        let m = match (self.f)(&v) {
            Ok(m) if m.is_finite() => m,
            Ok(_) => f64::INFINITY,
            Err(e) => {
                self.last_err = Some(e);
                f64::INFINITY
            }
        };
        self.evals.push((u.to_vec(), m));
        m
    }

    /// One integer parameter: the integers in range, nearest the middle first.
    fn integers(&mut self, budget: usize) {
        let p = &self.params[0];
        let (lo, hi) = (p.lo.round() as i64, p.hi.round() as i64);
        let mid = (lo + hi) as f64 / 2.0;
        let mut ints: Vec<i64> = (lo..=hi).collect();
        ints.sort_by(|a, b| (*a as f64 - mid).abs().total_cmp(&(*b as f64 - mid).abs()));
        for k in ints.into_iter().take(budget) {
            self.eval(&[p.unit(k as f64)]);
        }
    }

    /// One continuous parameter: a coarse grid, then [`next_1d`] refinement.
    fn line(&mut self, budget: usize) {
        let n0 = budget.min(4);
        for i in 0..n0 {
            self.eval(&[(i as f64 + 0.5) / n0 as f64]);
        }
        while self.evals.len() < budget {
            let Some(u) = next_1d(&self.evals) else { break };
            self.eval(&[u]);
        }
    }

    /// `k` ≥ 2 parameters: coordinate search from the centre, step halved when no move improves.
    fn coordinates(&mut self, k: usize, budget: usize) {
        let mut x = vec![0.5; k];
        let mut fx = self.eval(&x);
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

    /// The best evaluation and every evaluation in parameter values.
    fn finish(self) -> Result<Calibration, DiagnoseError> {
        let params = self.params;
        let best = self
            .evals
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .cloned()
            .ok_or(DiagnoseError::NoEvaluation)?;
        if !best.1.is_finite() {
            return Err(self.last_err.unwrap_or(DiagnoseError::EveryRunFailed));
        }
        let to_values =
            |u: &[f64]| -> Vec<f64> { params.iter().zip(u).map(|(p, u)| p.at(*u)).collect() };
        Ok(Calibration {
            best: to_values(&best.0),
            misfit: best.1,
            evaluations: self
                .evals
                .iter()
                .map(|e| Evaluation {
                    values: to_values(&e.0),
                    misfit: e.1,
                })
                .collect(),
        })
    }
}

/// Next point of the one-dimensional refinement (None when the bracket is exhausted).
fn next_1d(evals: &[(Vec<f64>, f64)]) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = evals.iter().map(|e| (e.0[0], e.1)).collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let ib = (0..pts.len()).min_by(|a, b| pts[*a].1.total_cmp(&pts[*b].1))?;
    let b = pts[ib];
    let a = if ib > 0 { Some(pts[ib - 1]) } else { None };
    let c = pts.get(ib + 1).copied();
    let (la, lc) = (a.map_or(0.0, |p| p.0), c.map_or(1.0, |p| p.0));
    let far = |u: f64| pts.iter().all(|p| (p.0 - u).abs() >= MIN_GAP) && (la..=lc).contains(&u);
    // Parabolic step through a, b, c.
    if let (Some(a), Some(c)) = (a, c)
        && a.1.is_finite()
        && c.1.is_finite()
    {
        let (p, q) = (
            (b.0 - a.0).powi(2) * (b.1 - c.1) - (b.0 - c.0).powi(2) * (b.1 - a.1),
            (b.0 - a.0) * (b.1 - c.1) - (b.0 - c.0) * (b.1 - a.1),
        );
        if q.abs() > 1e-300 {
            let u = b.0 - 0.5 * p / q;
            if u > a.0 && u < c.0 && far(u) {
                return Some(u);
            }
        }
    }
    // Golden step into the larger side.
    let (left, right) = (b.0 - la, lc - b.0);
    let u = if right >= left {
        b.0 + GOLD * right
    } else {
        b.0 - GOLD * left
    };
    if far(u) {
        return Some(u);
    }
    let u = if right >= left {
        b.0 - GOLD * left
    } else {
        b.0 + GOLD * right
    };
    far(u).then_some(u)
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
    }

    #[test]
    fn integers_are_enumerated() {
        let p = [Param::integer("n", 4.0, 8.0)];
        let c = minimise(&p, 10, |v| Ok((v[0] - 6.0).abs())).unwrap();
        assert_eq!(c.best, vec![6.0]);
        assert_eq!(c.evaluations.len(), 5);
    }
}
