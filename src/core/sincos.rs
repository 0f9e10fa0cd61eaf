//! sin and cos of one angle, for packing the polygons' rotations each step.
//!
//! glibc's `sincos` costs ≈ 25–30 ns here (it is written for every
//! argument up to 1e308); a hexagon step packs ≈ 2 400 rotations, 4 % of the
//! step (systems_docs/performance.md). Body angles are moderate
//! (a particle would need 3 000 turns to leave the fast range), so this
//! reduces the argument by a three-part π/2 (Cody–Waite) and evaluates
//! fdlibm's minimax kernels on |r| ≤ π/4: within 1 ulp of the correctly
//! rounded values (tested against `f64::sin_cos`). Larger or non-finite
//! arguments fall back to `f64::sin_cos`. Plain arithmetic only (no FMA, no
//! libm rounding call), so the bits do not depend on the thread.
//! The quadrant is applied without a branch, and [`sin_cos4`] evaluates
//! four angles in vector lanes with the same bits (the
//! rotations fell from ≈ 7 % to ≈ 3 % of a hexagon step).
use std::f64::consts::FRAC_2_PI;

/// Beyond this |x| (≈ 3 000 turns) the reduction's two roundings can add a
/// second ulp (measured from 2.5e4 on): use libm.
const FAST_LIMIT: f64 = 2.0e4;
/// π/2 in three parts of 33 bits each (k·P1 and k·P2 are exact for |k| < 2²⁰).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
/// Adding and subtracting 1.5·2⁵² rounds to the nearest integer (ties to even).
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

// fdlibm's kernel coefficients (k_sin.c, k_cos.c).
const S1: f64 = -1.666_666_666_666_663_2e-1;
const S2: f64 = 8.333_333_333_322_49e-3;
const S3: f64 = -1.984_126_982_985_795e-4;
const S4: f64 = 2.755_731_370_707_007e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;
const C1: f64 = 4.166_666_666_666_66e-2;
const C2: f64 = -1.388_888_888_887_411e-3;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() <= FAST_LIMIT) {
        return x.sin_cos();
    }
    fast(x)
}

/// [`sin_cos`] of four angles: the same values, bit for bit, computed in
/// lanes (no branch on the data unless an angle needs libm), so that the
/// compiler packs the four kernels into vector instructions.
#[inline]
pub fn sin_cos4(x: [f64; 4]) -> ([f64; 4], [f64; 4]) {
    if !x.iter().all(|x| x.abs() <= FAST_LIMIT) {
        let v = x.map(sin_cos);
        return (v.map(|v| v.0), v.map(|v| v.1));
    }
    let (mut s, mut c) = ([0.0; 4], [0.0; 4]);
    for l in 0..4 {
        (s[l], c[l]) = fast(x[l]);
    }
    (s, c)
}

/// sin and cos for |x| ≤ [`FAST_LIMIT`], without a branch.
#[inline(always)]
fn fast(x: f64) -> (f64, f64) {
    let t = x * FRAC_2_PI + ROUND_MAGIC;
    let k = t - ROUND_MAGIC;
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let (s, c) = (kernel_sin(r), kernel_cos(r));
    // The quadrant q = k mod 4 picks (s, c), (c, −s), (−s, −c) or (−c, s):
    // a swap for odd q, sin negated for q = 2, 3 and cos for q = 1, 2. Done
    // on the bits without branches (q is as good as random from body to
    // body, and a mispredicted branch per body cost more than the kernels;
    // negation is a sign-bit flip, so the bits are those of `-s`, `-c`).
    // t's mantissa holds 2⁵¹ + k (its ulp is 1), so its low two bits are
    // k mod 4, negative k included.
    let q = t.to_bits();
    let swap = 0u64.wrapping_sub(q & 1);
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let (a, b) = ((sb & !swap) | (cb & swap), (cb & !swap) | (sb & swap));
    let sin_sign = (q & 2) << 62;
    let cos_sign = ((q ^ (q >> 1)) & 1) << 63;
    (f64::from_bits(a ^ sin_sign), f64::from_bits(b ^ cos_sign))
}

/// sin r for |r| ≤ π/4.
#[inline(always)]
fn kernel_sin(r: f64) -> f64 {
    let z = r * r;
    let v = z * r;
    let p = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    r + v * (S1 + z * p)
}

/// cos r for |r| ≤ π/4 (1 − z/2 split so that its rounding is recovered).
#[inline(always)]
fn kernel_cos(r: f64) -> f64 {
    let z = r * r;
    let p = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + z * p)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place of `b`.
    fn ulps(a: f64, b: f64) -> f64 {
        let ulp = f64::from_bits(b.abs().to_bits() + 1) - b.abs();
        (a - b).abs() / ulp
    }

    #[test]
    fn matches_libm_within_one_ulp_plus_absolute_round_off() {
        // Deterministic sweep over small, moderate and large angles.
        let mut worst = 0.0f64;
        let mut x = 1.2345e-9f64;
        let mut n = 0;
        while x < 1.0e5 {
            for s in [x, -x] {
                let (sf, cf) = sin_cos(s);
                let (sl, cl) = s.sin_cos();
                // Near a zero of sin or cos the result is tiny and its ulp
                // meaningless: compare absolutely there (π/2 multiples are
                // not representable, so r ≈ 1e-17 is round-off).
                for (f, l) in [(sf, sl), (cf, cl)] {
                    let e = if l.abs() < 1e-3 {
                        (f - l).abs() / 1.2e-16
                    } else {
                        ulps(f, l)
                    };
                    worst = worst.max(e);
                }
                n += 1;
            }
            x *= 1.000_37;
        }
        assert!(n > 40_000);
        assert!(worst <= 1.0, "worst error {worst} ulp");
    }

    #[test]
    fn four_lanes_give_the_scalar_bits() {
        let mut x = [-7.0e3, -2.5, -1.0e-3, 0.0];
        for step in 0..20_000 {
            let (s, c) = sin_cos4(x);
            for l in 0..4 {
                let (ss, cc) = sin_cos(x[l]);
                assert_eq!(
                    (s[l].to_bits(), c[l].to_bits()),
                    (ss.to_bits(), cc.to_bits()),
                    "{}",
                    x[l]
                );
            }
            x = x.map(|v| v + 0.37 + step as f64 * 1e-4);
        }
        // A lane beyond the fast range takes libm, the others keep their bits.
        let (s, c) = sin_cos4([0.5, 3.0e7, f64::NAN, -0.5]);
        assert_eq!((s[1], c[1]), 3.0e7f64.sin_cos());
        assert!(s[2].is_nan() && c[2].is_nan());
        assert_eq!((s[0], c[3]), (sin_cos(0.5).0, sin_cos(-0.5).1));
    }

    #[test]
    fn quadrants_and_fallback() {
        for k in -9..=9 {
            let x = k as f64 * std::f64::consts::FRAC_PI_2 + 0.3;
            let (s, c) = sin_cos(x);
            assert!(
                (s - x.sin()).abs() < 2e-16 && (c - x.cos()).abs() < 2e-16,
                "{x}"
            );
        }
        assert_eq!(sin_cos(3.0e7), 3.0e7f64.sin_cos());
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }
}
