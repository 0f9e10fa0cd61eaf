//! The numbers the contact closed forms are written over: one value
//! (`f64`, its conditions `bool`) or four lanes of values
//! ([`super::lanes::F4`], its conditions [`super::lanes::M4`]).
//!
//! The closed forms of `super::winkler` and the tests of `super::corner`
//! are written once over [`Real`] and [`V2`]; the scalar narrow phase runs
//! them on `f64`, `super::noted4` on four contacts at once. Every
//! operation is the IEEE one lane by lane, so a lane gives the bits the
//! scalar path gives for the same inputs.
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

/// A 2-vector of [`Real`]s, with `DVec2`'s arithmetic (the same operations
/// in the same order, so that `V2<f64>` gives `DVec2`'s bits).
#[derive(Clone, Copy, Debug)]
pub struct V2<T> {
    pub x: T,
    pub y: T,
}

impl<T: Real> V2<T> {
    #[inline(always)]
    pub fn new(x: T, y: T) -> Self {
        Self { x, y }
    }

    /// `DVec2::dot`.
    #[inline(always)]
    pub fn dot(self, o: Self) -> T {
        self.x * o.x + self.y * o.y
    }

    /// `DVec2::perp_dot`.
    #[inline(always)]
    pub fn perp_dot(self, o: Self) -> T {
        self.x * o.y - self.y * o.x
    }

    /// `DVec2::perp`.
    #[inline(always)]
    pub fn perp(self) -> Self {
        Self {
            x: -self.y,
            y: self.x,
        }
    }

    /// `DVec2::rotate`: `o` turned by (cos, sin) = self.
    #[inline(always)]
    pub fn rotate(self, o: Self) -> Self {
        Self {
            x: self.x * o.x - self.y * o.y,
            y: self.y * o.x + self.x * o.y,
        }
    }

    /// The inverse rotation of (cos, sin) = self: (cos, −sin).
    #[inline(always)]
    pub fn conj(self) -> Self {
        Self {
            x: self.x,
            y: -self.y,
        }
    }

    /// Both components times `s` (`DVec2 * f64`).
    #[inline(always)]
    pub fn scale(self, s: T) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
        }
    }

    /// `DVec2::is_finite`.
    #[inline(always)]
    pub fn is_finite(self) -> T::Mask {
        self.x.is_finite() & self.y.is_finite()
    }
}

impl<T: Real> Add for V2<T> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl<T: Real> Sub for V2<T> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

impl<T: Real> Neg for V2<T> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
        }
    }
}

impl From<DVec2> for V2<f64> {
    #[inline(always)]
    fn from(v: DVec2) -> Self {
        Self { x: v.x, y: v.y }
    }
}

impl From<V2<f64>> for DVec2 {
    #[inline(always)]
    fn from(v: V2<f64>) -> Self {
        DVec2::new(v.x, v.y)
    }
}

/// A point `x` of b's frame in a's frame, b's centroid at `off` there and
/// b turned by `rel` relative to a: `off + rel.rotate(x)`.
#[inline(always)]
pub fn into_a<T: Real>(off: V2<T>, rel: V2<T>, x: V2<T>) -> V2<T> {
    off + rel.rotate(x)
}

/// A point `x` of a's frame in b's frame (the inverse of [`into_a`]).
#[inline(always)]
pub fn into_b<T: Real>(off: V2<T>, rel: V2<T>, x: V2<T>) -> V2<T> {
    rel.conj().rotate(x - off)
}
