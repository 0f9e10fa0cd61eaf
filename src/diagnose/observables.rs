//! Observables, computed the same way from a model run and from a measured test: curves on a
//! common εs grid and scalars, each only where the data has what it needs.
//!
//! Definitions (all on the shear rows, εs = ε1 − ε3, compression positive):
//! - `stress_ratio_curve`, `volumetric_strain_curve`: σ1/σ3 and εn = ε1 + ε3 linearly
//!   interpolated on the grid;
//! - `peak_stress_ratio`: the largest σ1/σ3 with εs ≤ the grid's end;
//! - `critical_stress_ratio`: mean σ1/σ3 over the critical window (εs in [0.15, 0.20] when
//!   the curves reach 20 %, else the last third of the common range);
//! - `max_dilatancy_rate`: the largest −dεn/dεs, a least-squares slope over a sliding window
//!   of 1/6 of the common range;
//! - `initial_stiffness`: secant slope of σ1/σ3 against εs up to half the peak rise,
//!   (R50 − 1)/εs50 with R50 = 1 + (peak − 1)/2;
//! - `coordination`: mean coordination number over the critical window;
//! - from tracks at the frame nearest the rotation strain: `rm_total_deg`,
//!   `rm_inside_band_deg`, `rm_outside_band_deg` (band from the Delaunay micro-strain between
//!   that frame and the one 4 % of εs before, threshold 0.05), `rm_small_deg`, `rm_big_deg`,
//!   `rotation_ratio_small_big`, `rotation_spread_deg` (standard deviation of θ).
use std::collections::BTreeMap;

use serde::Serialize;

use super::dataset::TestData;
use crate::post::analysis::{BandOptions, Frame, nearest_frame, rm_sets, shear_band_from_frames};

/// Every observable the diagnosis knows, with a short human label.
pub const OBSERVABLES: &[(&str, &str)] = &[
    ("stress_ratio_curve", "σ1/σ3–εs curve"),
    ("volumetric_strain_curve", "εn–εs curve"),
    ("peak_stress_ratio", "peak stress ratio"),
    ("critical_stress_ratio", "critical stress ratio"),
    ("max_dilatancy_rate", "maximum dilatancy rate −dεn/dεs"),
    (
        "initial_stiffness",
        "initial stiffness (secant to half peak)",
    ),
    ("coordination", "coordination number"),
    ("rm_total_deg", "r_m of all particles"),
    ("rm_inside_band_deg", "r_m inside the shear band"),
    ("rm_outside_band_deg", "r_m outside the shear band"),
    ("rm_small_deg", "r_m of small particles"),
    ("rm_big_deg", "r_m of big particles"),
    ("rotation_ratio_small_big", "r_m small / r_m big"),
    ("rotation_spread_deg", "spread (std) of rotations"),
    ("final_porosity", "final porosity"),
    ("band_fraction", "shear band fraction"),
];

/// Human label of an observable (its name when unknown).
pub fn label(name: &str) -> &str {
    OBSERVABLES
        .iter()
        .find(|o| o.0 == name)
        .map(|o| o.1)
        .unwrap_or(name)
}

/// Whether an observable is a particle-scale (tracks) one.
pub fn needs_tracks(name: &str) -> bool {
    name.starts_with("rm_") || name.starts_with("rotation_") || name == "band_fraction"
}

/// Default one-standard uncertainty of an observable (absolute; `initial_stiffness` relative).
pub fn default_uncertainty(name: &str) -> f64 {
    match name {
        "stress_ratio_curve" => 0.1,
        "volumetric_strain_curve" => 0.002,
        "peak_stress_ratio" | "critical_stress_ratio" => 0.1,
        "max_dilatancy_rate" => 0.05,
        "initial_stiffness" => 0.15,
        "coordination" => 0.05,
        "rotation_ratio_small_big" => 0.1,
        "rotation_spread_deg" => 1.5,
        "final_porosity" => 0.005,
        "band_fraction" => 0.05,
        n if n.starts_with("rm_") => 1.0,
        _ => 0.1,
    }
}

/// Whether the uncertainty of an observable is relative to the data value.
pub fn relative_uncertainty(name: &str) -> bool {
    name == "initial_stiffness"
}

/// How observables are computed, shared by data and model so both use the same grid and
/// windows.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Spec {
    /// Common εs grid of the curves.
    pub grid: Vec<f64>,
    /// εs window of the critical state.
    pub critical_window: (f64, f64),
    /// εs at which rotations are read.
    pub rotation_strain: f64,
    /// Band threshold.
    pub band_threshold: f64,
}

impl Spec {
    /// The spec for comparing a test whose data reach `data_max` (None: scalars only) with a
    /// model sheared to `model_max`; `rotation_strain` from the data (frames or scalars).
    pub fn new(data_max: Option<f64>, model_max: f64, rotation_strain: Option<f64>) -> Self {
        let end = match data_max {
            Some(d) if d.is_finite() => d.min(model_max),
            _ => model_max,
        };
        let n = 40;
        let grid = (1..=n).map(|k| end * k as f64 / n as f64).collect();
        let critical_window = if end >= 0.2 - 1e-3 {
            (0.15, 0.20)
        } else {
            (end * 2.0 / 3.0, end + 1e-9)
        };
        Spec {
            grid,
            critical_window,
            rotation_strain: rotation_strain.unwrap_or(end).min(model_max),
            band_threshold: 0.05,
        }
    }

    pub fn end(&self) -> f64 {
        self.grid.last().copied().unwrap_or(0.0)
    }
}

/// A value of one observable.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Value {
    Scalar(f64),
    /// Values on the spec's grid (NaN where the data do not reach).
    Curve(Vec<f64>),
}

impl Value {
    pub fn scalar(&self) -> Option<f64> {
        match self {
            Value::Scalar(x) => Some(*x),
            Value::Curve(_) => None,
        }
    }
}

/// Observables of one test, by name.
pub type ObsMap = BTreeMap<String, Value>;

/// Linear interpolation of (x, y) (x sorted) at `at`; NaN outside [x0, xn] (with a tolerance
/// of one grid step below the first point: curves start at εs ≈ 0).
pub fn interp(x: &[f64], y: &[f64], at: f64) -> f64 {
    if x.is_empty() || at > x[x.len() - 1] + 1e-9 {
        return f64::NAN;
    }
    if at <= x[0] {
        return y[0];
    }
    let i = x.partition_point(|v| *v < at).min(x.len() - 1);
    let (x0, x1, y0, y1) = (x[i - 1], x[i], y[i - 1], y[i]);
    if x1 > x0 {
        y0 + (y1 - y0) * (at - x0) / (x1 - x0)
    } else {
        y1
    }
}

fn mean(v: impl Iterator<Item = f64>) -> Option<f64> {
    let (s, n) = v.fold((0.0, 0usize), |a, x| (a.0 + x, a.1 + 1));
    (n > 0).then(|| s / n as f64)
}

/// Least-squares slope of y over x.
fn slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len() as f64;
    if x.len() < 2 {
        return None;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Observables of one test computed from its curves and tracks with `spec`; scalars the test
/// reports fill in observables the curves and tracks cannot give.
pub fn compute(test: &TestData, spec: &Spec) -> ObsMap {
    let mut out = ObsMap::new();
    let end = spec.end();
    if let Some(c) = &test.curves {
        let es = &c.deviatoric_strain;
        let in_range: Vec<usize> = (0..es.len()).filter(|&i| es[i] <= end + 1e-9).collect();
        let (w0, w1) = spec.critical_window;
        let window: Vec<usize> = (0..es.len())
            .filter(|&i| es[i] >= w0 && es[i] <= w1)
            .collect();
        if let Some(r) = &c.stress_ratio {
            out.insert(
                "stress_ratio_curve".into(),
                Value::Curve(spec.grid.iter().map(|&g| interp(es, r, g)).collect()),
            );
            let peak = in_range.iter().map(|&i| r[i]).fold(f64::NAN, f64::max);
            if peak.is_finite() {
                out.insert("peak_stress_ratio".into(), Value::Scalar(peak));
                // Secant stiffness to half the peak rise.
                let half = 1.0 + 0.5 * (peak - 1.0);
                if peak > 1.0 {
                    let mut prev = (0.0, 1.0);
                    for &i in &in_range {
                        if r[i] >= half {
                            let (e0, r0) = prev;
                            let e = if r[i] > r0 {
                                e0 + (es[i] - e0) * (half - r0) / (r[i] - r0)
                            } else {
                                es[i]
                            };
                            if e > 0.0 {
                                out.insert(
                                    "initial_stiffness".into(),
                                    Value::Scalar((half - 1.0) / e),
                                );
                            }
                            break;
                        }
                        prev = (es[i], r[i]);
                    }
                }
            }
            if let Some(m) = mean(window.iter().map(|&i| r[i])) {
                out.insert("critical_stress_ratio".into(), Value::Scalar(m));
            }
        }
        if let Some(ev) = &c.volumetric_strain {
            let g: Vec<f64> = spec.grid.iter().map(|&x| interp(es, ev, x)).collect();
            // Sliding least-squares slope over 1/6 of the range.
            let w = (spec.grid.len() / 6).max(3);
            let mut best = f64::NAN;
            for k in 0..spec.grid.len().saturating_sub(w - 1) {
                let (xs, ys) = (&spec.grid[k..k + w], &g[k..k + w]);
                if ys.iter().all(|v| v.is_finite())
                    && let Some(s) = slope(xs, ys)
                {
                    best = best.max(-s);
                }
            }
            out.insert("volumetric_strain_curve".into(), Value::Curve(g));
            if best.is_finite() {
                out.insert("max_dilatancy_rate".into(), Value::Scalar(best));
            }
        }
        if let Some(z) = &c.coordination
            && let Some(m) = mean(window.iter().map(|&i| z[i]))
        {
            out.insert("coordination".into(), Value::Scalar(m));
        }
    }
    if let Some(frames) = &test.frames {
        for (k, v) in rotations(frames, spec) {
            out.insert(k, Value::Scalar(v));
        }
    }
    for (k, s) in &test.scalars {
        out.entry(k.clone()).or_insert(Value::Scalar(s.value));
    }
    out
}

/// Rotation observables of the frame nearest `spec.rotation_strain`.
pub fn rotations(frames: &[Frame], spec: &Spec) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    let usable: Vec<Frame> = frames
        .iter()
        .filter(|f| f.deviatoric_strain <= spec.rotation_strain + 0.006)
        .cloned()
        .collect();
    let Some(j) = nearest_frame(&usable, spec.rotation_strain) else {
        return out;
    };
    let frames = &usable[..=j];
    let f = &frames[j];
    let opts = BandOptions {
        from_strain: (f.deviatoric_strain - 0.04).max(0.0),
        to_strain: f.deviatoric_strain,
        threshold: spec.band_threshold,
        ..BandOptions::default()
    };
    let band = if frames.len() >= 2 {
        shear_band_from_frames(frames, &opts).ok()
    } else {
        None
    };
    let membership = band.as_ref().map(|b| b.membership());
    let s = rm_sets(f, membership.as_ref());
    let mut put = |k: &str, v: Option<f64>| {
        if let Some(v) = v.filter(|v| v.is_finite()) {
            out.push((k.to_string(), v));
        }
    };
    put("rm_total_deg", s.all);
    put("rm_inside_band_deg", s.inside);
    put("rm_outside_band_deg", s.outside);
    put("rm_small_deg", s.small);
    put("rm_big_deg", s.big);
    put(
        "rotation_ratio_small_big",
        match (s.small, s.big) {
            (Some(a), Some(b)) if b > 0.0 => Some(a / b),
            _ => None,
        },
    );
    let deg: Vec<f64> = f.rotation.iter().map(|t| t.to_degrees()).collect();
    if deg.len() >= 2 {
        let m = deg.iter().sum::<f64>() / deg.len() as f64;
        let var = deg.iter().map(|d| (d - m) * (d - m)).sum::<f64>() / (deg.len() - 1) as f64;
        put("rotation_spread_deg", Some(var.sqrt()));
    }
    put("band_fraction", band.as_ref().map(|b| b.fraction));
    out
}

/// Rotation strain the data imply: the `at_deviatoric_strain` of a rotation scalar, else the
/// last track frame's εs.
pub fn data_rotation_strain(
    test: &TestData,
    global: &BTreeMap<String, super::Scalar>,
) -> Option<f64> {
    let from_scalars = test
        .scalars
        .iter()
        .chain(global.iter())
        .filter(|(k, _)| needs_tracks(k))
        .find_map(|(_, s)| s.at_deviatoric_strain);
    from_scalars.or_else(|| {
        test.frames
            .as_ref()
            .and_then(|f| f.last())
            .map(|f| f.deviatoric_strain)
    })
}
