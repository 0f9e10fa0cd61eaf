//! Rotation statistics: r_m = Σ|θi|/N (degrees) over particle sets, its history, histograms.
use super::tracks::Frame;
use serde::Serialize;
use std::collections::HashMap;

/// Mean absolute cumulative rotation in degrees of rotations given in radians (None if empty).
pub fn rm_deg(rotations_rad: &[f64]) -> Option<f64> {
    if rotations_rad.is_empty() {
        return None;
    }
    Some(
        rotations_rad.iter().map(|t| t.abs()).sum::<f64>() / rotations_rad.len() as f64 * 180.0
            / std::f64::consts::PI,
    )
}

/// r_m (degrees) of one frame over the sets of the study; None where a set is empty.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RmSets {
    /// Deviatoric strain εs of the frame.
    pub deviatoric_strain: f64,
    /// All particles.
    pub all: Option<f64>,
    /// Particles inside the shear band.
    pub inside: Option<f64>,
    /// Particles outside the shear band (including those without a micro-strain value).
    pub outside: Option<f64>,
    /// Size class 0.
    pub small: Option<f64>,
    /// Size class 1.
    pub big: Option<f64>,
}

/// r_m sets of one frame. `band` maps particle id → inside band; without it (or for ids not in
/// it) inside/outside are left out.
pub fn rm_sets(frame: &Frame, band: Option<&HashMap<u64, bool>>) -> RmSets {
    let (mut all, mut ins, mut out, mut small, mut big) = (vec![], vec![], vec![], vec![], vec![]);
    for i in 0..frame.len() {
        let t = frame.rotation[i];
        all.push(t);
        match frame.size_class[i] {
            0 => small.push(t),
            1 => big.push(t),
            _ => {}
        }
        if let Some(b) = band.and_then(|m| m.get(&frame.id[i])) {
            if *b { ins.push(t) } else { out.push(t) }
        }
    }
    RmSets {
        deviatoric_strain: frame.deviatoric_strain,
        all: rm_deg(&all),
        inside: rm_deg(&ins),
        outside: rm_deg(&out),
        small: rm_deg(&small),
        big: rm_deg(&big),
    }
}

/// r_m (degrees) versus εs for every frame.
pub type RmHistory = Vec<RmSets>;

/// r_m history over all frames with one band membership (as the study does: membership from
/// the final pair of frames applied to every frame).
pub fn rm_history(frames: &[Frame], band: Option<&HashMap<u64, bool>>) -> RmHistory {
    frames.iter().map(|f| rm_sets(f, band)).collect()
}

/// A density histogram with fixed bins.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Histogram {
    /// Bin edges (len = bins + 1), in the unit of the data (degrees for rotations).
    pub edges: Vec<f64>,
    /// Counts per bin.
    pub counts: Vec<usize>,
    /// Probability density per bin: count / (n · width), so Σ density·width = 1 − (outside)/n.
    pub density: Vec<f64>,
    /// Number of values given (finite ones).
    pub n: usize,
    /// Values below the first edge.
    pub underflow: usize,
    /// Values at or above the last edge.
    pub overflow: usize,
}

/// Density histogram of `values` on fixed bins [lo, hi) of width `bin` (empty for bad bins).
pub fn histogram(values: &[f64], lo: f64, hi: f64, bin: f64) -> Histogram {
    if !(bin > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return Histogram::default();
    }
    let nb = (((hi - lo) / bin).round() as usize).clamp(1, 100_000);
    let edges: Vec<f64> = (0..=nb).map(|k| lo + k as f64 * bin).collect();
    let mut h = Histogram {
        counts: vec![0; nb],
        edges,
        ..Histogram::default()
    };
    for &v in values.iter().filter(|v| v.is_finite()) {
        h.n += 1;
        if v < lo {
            h.underflow += 1;
        } else {
            let k = ((v - lo) / bin).floor() as usize;
            if k >= nb {
                h.overflow += 1
            } else {
                h.counts[k] += 1
            }
        }
    }
    let norm = if h.n > 0 {
        1.0 / (h.n as f64 * bin)
    } else {
        0.0
    };
    h.density = h.counts.iter().map(|&c| c as f64 * norm).collect();
    h
}

/// Density histogram of cumulative rotations (radians in, degrees out) on fixed bins
/// [lo_deg, hi_deg) of width `bin_deg`; the study's figures use about −90…90° with 5° bins.
pub fn rotation_histogram(
    rotations_rad: &[f64],
    lo_deg: f64,
    hi_deg: f64,
    bin_deg: f64,
) -> Histogram {
    let deg: Vec<f64> = rotations_rad.iter().map(|t| t.to_degrees()).collect();
    histogram(&deg, lo_deg, hi_deg, bin_deg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_counts_out_of_range_and_rejects_bad_bins() {
        let h = histogram(
            &[-100.0, -90.0, 0.0, 89.9, 90.0, f64::NAN],
            -90.0,
            90.0,
            5.0,
        );
        assert_eq!((h.n, h.underflow, h.overflow), (5, 1, 1));
        assert_eq!(h.counts.iter().sum::<usize>(), 3);
        assert!(histogram(&[1.0], 0.0, 1.0, 0.0).counts.is_empty());
        assert!(histogram(&[1.0], 1.0, 0.0, 0.1).counts.is_empty());
    }
}
