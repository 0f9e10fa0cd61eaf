//! A cache hint for the passes over the contact table and the candidate
//! list, whose second bodies' states are read out of order.
//!
//! In cell order a pair's second body is mostly a few hundred indices
//! ahead of the first: its state is read for the first time out of
//! sequence, which the hardware prefetcher does not foresee. At 270k disks
//! that first read missed the caches in ≈ 11 % of the step (perf,
//! systems_docs/performance.md). The passes ask for the state
//! of the pair [`AHEAD`] rows on while they work on the current one, in
//! samples of at least [`MIN_BODIES`].

/// How many rows ahead the passes ask for a second body's state. A row
/// takes ≈ 10–20 ns at 270k, a miss to memory ≈ 100 ns or more, and the
/// CPU keeps many requests in flight: at 270k disks (perf, the law's share
/// of the step as yardstick, 400 steps per run) 8 rows gave 16.9 % (four
/// runs), 16 18.0 %, 32 18.1 %, 64 **18.3 %** (five runs), 128 17.5 %:
/// 64 shortens the step by ≈ 8 % against 8 (timed pairs are within the
/// host's noise, median +0.5 … +10 %), at 27k by ≈ 1.5 %.
pub const AHEAD: usize = 64;

/// Fewest bodies for which the passes hint: 16 384 packed states are
/// 1 MB, the L2 of one core here. Below, everything stays in cache and the
/// hints would only add instructions (+5.7 % on the 2676-disk step).
pub const MIN_BODIES: usize = 16_384;

/// Ask the CPU to bring the cache line of `x` into L1. A hint only: it
/// never faults, changes no value, and is a no-op off x86_64.
#[inline(always)]
pub fn prefetch<T>(x: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `prefetch` only hints the cache; the pointer comes from a
    // reference, and a prefetch does not access memory architecturally.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((x as *const T).cast::<i8>());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}
