//! Sub-models shared by the laws: tangential spring with Coulomb cap,
//! dashpots, and the rolling-resistance spring (PFC `rrlinear`).
use super::{ContactInput, harmonic};
use crate::model::ContactHistory;

/// Incremental tangential spring: `Fs ← Fs − ks·vt·dt`, capped at `μ·Fn`.
/// A viscous part `−cs·vt` is added while not sliding (PFC convention).
/// Returns (total tangential force, sliding).
#[inline]
pub fn tangential(
    input: &ContactInput,
    history: &mut ContactHistory,
    ks: f64,
    cs: f64,
    mu: f64,
    fn_: f64,
) -> (f64, bool) {
    let trial = history.shear - ks * input.tangential_velocity * input.dt;
    let cap = mu * fn_;
    // Both outcomes, then a select: whether a contact slides is data, so
    // a branch on it can be mispredicted (and LLVM made one of the plain
    // `if`: 15 % of a disk step's mispredictions, callgrind).
    let sliding = trial.abs() > cap;
    let capped = cap.copysign(trial);
    let viscous = trial - cs * input.tangential_velocity;
    history.shear = std::hint::select_unpredictable(sliding, capped, trial);
    (
        std::hint::select_unpredictable(sliding, capped, viscous),
        sliding,
    )
}

/// Rolling resistance (Iwashita & Oda; PFC `rrlinear`): R̄ = R1R2/(R1+R2)
/// (wall: R1), kr = ks·R̄², `Mr ← Mr − kr·(ω_b − ω_a)·dt`, `|Mr| ≤ μr·R̄·Fn`.
/// Returns the moment on body b.
#[inline]
pub fn rolling(
    input: &ContactInput,
    history: &mut ContactHistory,
    ks: f64,
    mu_r: f64,
    fn_: f64,
) -> f64 {
    if mu_r <= 0.0 {
        history.rolling = 0.0;
        return 0.0;
    }
    let r_bar = harmonic(input.curvature_a, input.curvature_b);
    let kr = ks * r_bar * r_bar;
    let trial = history.rolling - kr * input.relative_spin * input.dt;
    let cap = mu_r * r_bar * fn_;
    // A select, as in `tangential`.
    let m = std::hint::select_unpredictable(trial.abs() > cap, cap.copysign(trial), trial);
    history.rolling = m;
    m
}

/// Dashpot coefficient for a damping ratio β: c = 2β√(m*·k).
#[inline]
pub fn dashpot(beta: f64, effective_mass: f64, k: f64) -> f64 {
    if beta > 0.0 {
        2.0 * beta * (effective_mass * k).sqrt()
    } else {
        0.0
    }
}
