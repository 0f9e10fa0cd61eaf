//! The numbers the contact closed forms are written over: one value
//! (`f64`, its conditions `bool`) or four lanes of values
//! ([`super::lanes::F4`], its conditions [`super::lanes::M4`]).
//!
//! The closed forms of `super::winkler` and the tests of `super::corner`
//! are written once over [`Real`] and its 2-vectors [`Vector`]; the scalar
//! narrow phase runs them on `f64` and `DVec2` (glam's own operations, as
//! the rest of the narrow phase), `super::noted4` on four contacts at
//! once. Every operation is the IEEE one lane by lane, in `DVec2`'s order,
//! so a lane gives the bits the scalar path gives for the same inputs.
//!
//! A condition a closed form needs (a chord long enough, a corner over
//! the chord) goes through [`Mask::require`]: the scalar path stops there
//! when it fails (`None`, before the rest is computed), the lanes go on
//! and clear the lane in the mask they carry, so that the caller hands the
//! lanes that failed to the scalar path.
use std::ops::{Add, BitAnd, Div, Mul, Neg, Not, Sub};

use glam::DVec2;

/// Conditions, one per lane: `bool` for one value.
pub trait Mask: Copy + BitAnd<Output = Self> + Not<Output = Self> {
    /// A condition the rest needs: for one value `None` when it fails
    /// (the caller stops), for lanes always `Some` with the failing lanes
    /// cleared in `held`.
    fn require(self, held: &mut Self) -> Option<()>;
}

impl Mask for bool {
    #[inline(always)]
    fn require(self, _held: &mut Self) -> Option<()> {
        self.then_some(())
    }
}

/// IEEE f64 arithmetic on one value or lane by lane.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The lanes' conditions.
    type Mask: Mask;
    /// The lanes' 2-vectors.
    type V: Vector<Self>;
    /// A face number per lane, chosen lane by lane ([`Real::select_index`]).
    type Index: Copy;

    fn splat(x: f64) -> Self;
    fn sqrt(self) -> Self;
    /// |x| (the sign bit cleared).
    fn abs(self) -> Self;
    /// Ordered comparisons (false for a NaN).
    fn gt(self, o: Self) -> Self::Mask;
    fn ge(self, o: Self) -> Self::Mask;
    fn lt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    /// `a` where `m` holds, `b` elsewhere.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    /// Not ±∞, not NaN.
    fn is_finite(self) -> Self::Mask;
    /// Face `k` in every lane.
    fn index(k: usize) -> Self::Index;
    /// `a` where `m` holds, `b` elsewhere.
    fn select_index(m: Self::Mask, a: Self::Index, b: Self::Index) -> Self::Index;
}

impl Real for f64 {
    type Mask = bool;
    type V = DVec2;
    type Index = usize;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn index(k: usize) -> usize {
        k
    }
    #[inline(always)]
    fn select_index(m: bool, a: usize, b: usize) -> usize {
        if m { a } else { b }
    }
}

/// A 2-vector of [`Real`]s with `DVec2`'s operations (for `DVec2`, glam's
/// own).
pub trait Vector<T: Real>:
    Copy + Add<Output = Self> + Sub<Output = Self> + Neg<Output = Self>
{
    fn new(x: T, y: T) -> Self;
    fn x(self) -> T;
    fn y(self) -> T;
    /// `DVec2::dot`.
    fn dot(self, o: Self) -> T;
    /// `DVec2::perp_dot`.
    fn perp_dot(self, o: Self) -> T;
    /// `DVec2::perp`.
    fn perp(self) -> Self;
    /// `DVec2::rotate`: `o` turned by (cos, sin) = self.
    fn rotate(self, o: Self) -> Self;
    /// Both components times `s` (`DVec2 * f64`).
    fn scale(self, s: T) -> Self;
    /// `DVec2::is_finite`.
    fn is_finite(self) -> T::Mask;

    /// The inverse rotation of (cos, sin) = self: (cos, −sin).
    #[inline(always)]
    fn conj(self) -> Self {
        Self::new(self.x(), -self.y())
    }
}

impl Vector<f64> for DVec2 {
    #[inline(always)]
    fn new(x: f64, y: f64) -> Self {
        DVec2::new(x, y)
    }
    #[inline(always)]
    fn x(self) -> f64 {
        self.x
    }
    #[inline(always)]
    fn y(self) -> f64 {
        self.y
    }
    #[inline(always)]
    fn dot(self, o: Self) -> f64 {
        DVec2::dot(self, o)
    }
    #[inline(always)]
    fn perp_dot(self, o: Self) -> f64 {
        DVec2::perp_dot(self, o)
    }
    #[inline(always)]
    fn perp(self) -> Self {
        DVec2::perp(self)
    }
    #[inline(always)]
    fn rotate(self, o: Self) -> Self {
        DVec2::rotate(self, o)
    }
    #[inline(always)]
    fn scale(self, s: f64) -> Self {
        self * s
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        DVec2::is_finite(self)
    }
}

/// A point `x` of b's frame in a's frame, b's centroid at `off` there and
/// b turned by `rel` relative to a: `off + rel.rotate(x)`.
#[inline(always)]
pub fn into_a<T: Real>(off: T::V, rel: T::V, x: T::V) -> T::V {
    off + rel.rotate(x)
}

/// A point `x` of a's frame in b's frame (the inverse of [`into_a`]).
#[inline(always)]
pub fn into_b<T: Real>(off: T::V, rel: T::V, x: T::V) -> T::V {
    rel.conj().rotate(x - off)
}
