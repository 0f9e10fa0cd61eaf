//! Contact-normal fabric: φ = (1/C) Σ n⊗n, anisotropy a = 2(λ1 − λ2), rose diagram.
//!
//! With λ1 ≥ λ2 the eigenvalues of φ (λ1 + λ2 = 1), λ1 − λ2 = √((φ11−φ22)² + 4φ12²), so
//! a = 2√((φ11−φ22)² + 4φ12²): 0 for an isotropic set, 2 when all normals are parallel, and
//! for a normal density E(θ) = (1/2π)(1 + a·cos 2(θ − θa)) it returns that a (Rothenburg & Bathurst).
use serde::Serialize;
use std::f64::consts::PI;

/// Fabric tensor of a set of contact normals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Fabric {
    /// φ11, φ22, φ12.
    pub phi: [f64; 3],
    /// Eigenvalues λ1 ≥ λ2.
    pub eigenvalues: [f64; 2],
    /// Anisotropy a = 2(λ1 − λ2).
    pub anisotropy: f64,
    /// Direction of the major principal axis, radians in [0, π) from +x counter-clockwise.
    pub direction: f64,
    /// Number of contacts.
    pub contacts: usize,
}

/// Fabric tensor of unit (or any non-zero) normals; each normal is normalised; None if empty.
pub fn fabric_tensor(normals: &[[f64; 2]]) -> Option<Fabric> {
    let (mut a, mut b, mut c, mut n) = (0.0, 0.0, 0.0, 0usize);
    for v in normals {
        let l2 = v[0] * v[0] + v[1] * v[1];
        if !(l2 > 0.0 && l2.is_finite()) {
            continue;
        }
        a += v[0] * v[0] / l2;
        b += v[1] * v[1] / l2;
        c += v[0] * v[1] / l2;
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let (p11, p22, p12) = (a / n as f64, b / n as f64, c / n as f64);
    let d = (p11 - p22).hypot(2.0 * p12);
    let m = 0.5 * (p11 + p22);
    let mut dir = 0.5 * (2.0 * p12).atan2(p11 - p22);
    if dir < 0.0 {
        dir += PI;
    }
    Some(Fabric {
        phi: [p11, p22, p12],
        eigenvalues: [m + 0.5 * d, m - 0.5 * d],
        anisotropy: 2.0 * d,
        direction: dir % PI,
        contacts: n,
    })
}

/// Polar histogram of axial normals (n ≡ −n) on [0, π).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Rose {
    /// Bin edges in radians (len = bins + 1), from 0 to π.
    pub edges: Vec<f64>,
    /// Contacts per bin.
    pub counts: Vec<usize>,
    /// Fraction of contacts per bin.
    pub fraction: Vec<f64>,
    /// Mean normal force per bin (NaN where empty or forces unknown).
    pub mean_force: Vec<f64>,
}

/// Rose diagram of normals folded into [0, π) with `bins` equal bins; `force` (same length,
/// optional) gives the mean normal force per bin.
pub fn rose(normals: &[[f64; 2]], force: Option<&[f64]>, bins: usize) -> Rose {
    let bins = bins.clamp(1, 3600);
    let w = PI / bins as f64;
    let mut counts = vec![0usize; bins];
    let mut fsum = vec![0.0; bins];
    let mut fcount = vec![0usize; bins];
    let mut total = 0;
    for (k, v) in normals.iter().enumerate() {
        if !(v[0].is_finite() && v[1].is_finite()) || (v[0] == 0.0 && v[1] == 0.0) {
            continue;
        }
        let t = v[1].atan2(v[0]).rem_euclid(PI);
        let b = ((t / w) as usize).min(bins - 1);
        counts[b] += 1;
        total += 1;
        if let Some(f) = force.and_then(|f| f.get(k)).filter(|f| f.is_finite()) {
            fsum[b] += f;
            fcount[b] += 1;
        }
    }
    Rose {
        edges: (0..=bins).map(|k| k as f64 * w).collect(),
        fraction: counts
            .iter()
            .map(|&c| {
                if total > 0 {
                    c as f64 / total as f64
                } else {
                    0.0
                }
            })
            .collect(),
        mean_force: (0..bins)
            .map(|b| {
                if fcount[b] > 0 {
                    fsum[b] / fcount[b] as f64
                } else {
                    f64::NAN
                }
            })
            .collect(),
        counts,
    }
}
