//! Four f64 lanes, for evaluating four contacts' closed forms side by side
//! ([`super::noted4`]): the four-lane [`Real`] and [`Mask`] the closed
//! forms are written over.
//!
//! Every operation is the scalar one lane by lane (IEEE add, subtract,
//! multiply, divide and square root, ordered comparisons that are false
//! for a NaN, negation as a sign flip), so a lane gives the bits the scalar
//! code gives for the same inputs. With AVX (the x86-64-v3 build of
//! `.cargo/config.toml`) each is one 256-bit instruction; elsewhere a
//! plain array stands in, lane by lane.
use std::ops::{Add, BitAnd, Div, Mul, Neg, Not, Sub};

use glam::DVec2;

use super::num::{Mask, Real, Vector};

pub use imp::{F4, M4};

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod imp {
    use std::arch::x86_64::*;

    /// Four f64 values.
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct F4(pub(super) __m256d);

    /// Four lane conditions (all bits set where true).
    #[derive(Clone, Copy, Debug)]
    #[repr(transparent)]
    pub struct M4(pub(super) __m256d);

    // SAFETY (every `unsafe` block of this module): the intrinsics need
    // AVX, which this module is compiled only with (`cfg(target_feature =
    // "avx")`: the whole crate is built for a CPU that has it); the loads
    // and stores go through references to `[f64; 4]`.
    impl F4 {
        #[inline(always)]
        pub fn new(x: [f64; 4]) -> Self {
            Self(unsafe { _mm256_loadu_pd(x.as_ptr()) })
        }

        #[inline(always)]
        pub fn splat(x: f64) -> Self {
            Self(unsafe { _mm256_set1_pd(x) })
        }

        #[inline(always)]
        pub fn to_array(self) -> [f64; 4] {
            let mut x = [0.0; 4];
            unsafe { _mm256_storeu_pd(x.as_mut_ptr(), self.0) };
            x
        }

        #[inline(always)]
        pub fn sqrt(self) -> Self {
            Self(unsafe { _mm256_sqrt_pd(self.0) })
        }

        /// |x| (the sign bit cleared, as `f64::abs`).
        #[inline(always)]
        pub fn abs(self) -> Self {
            Self(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
        }

        #[inline(always)]
        pub fn gt(self, o: Self) -> M4 {
            M4(unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) })
        }

        #[inline(always)]
        pub fn ge(self, o: Self) -> M4 {
            M4(unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) })
        }

        #[inline(always)]
        pub fn lt(self, o: Self) -> M4 {
            M4(unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) })
        }

        #[inline(always)]
        pub fn le(self, o: Self) -> M4 {
            M4(unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0) })
        }

        #[inline(always)]
        pub(super) fn add(self, o: Self) -> Self {
            Self(unsafe { _mm256_add_pd(self.0, o.0) })
        }

        #[inline(always)]
        pub(super) fn sub(self, o: Self) -> Self {
            Self(unsafe { _mm256_sub_pd(self.0, o.0) })
        }

        #[inline(always)]
        pub(super) fn mul(self, o: Self) -> Self {
            Self(unsafe { _mm256_mul_pd(self.0, o.0) })
        }

        #[inline(always)]
        pub(super) fn div(self, o: Self) -> Self {
            Self(unsafe { _mm256_div_pd(self.0, o.0) })
        }

        /// −x (the sign bit flipped, as f64 negation).
        #[inline(always)]
        pub(super) fn neg(self) -> Self {
            Self(unsafe { _mm256_xor_pd(_mm256_set1_pd(-0.0), self.0) })
        }
    }

    impl M4 {
        /// `a` in the lanes where the condition holds, `b` elsewhere.
        #[inline(always)]
        pub fn select(self, a: F4, b: F4) -> F4 {
            F4(unsafe { _mm256_blendv_pd(b.0, a.0, self.0) })
        }

        /// Bit l set where lane l holds.
        #[inline(always)]
        pub fn bits(self) -> u32 {
            (unsafe { _mm256_movemask_pd(self.0) }) as u32
        }

        #[inline(always)]
        pub(super) fn and(self, o: Self) -> Self {
            Self(unsafe { _mm256_and_pd(self.0, o.0) })
        }

        #[inline(always)]
        pub(super) fn not(self) -> Self {
            Self(unsafe { _mm256_xor_pd(self.0, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) })
        }
    }
}

#[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
mod imp {
    /// Four f64 values.
    #[derive(Clone, Copy, Debug)]
    pub struct F4(pub(super) [f64; 4]);

    /// Four lane conditions.
    #[derive(Clone, Copy, Debug)]
    pub struct M4(pub(super) [bool; 4]);

    impl F4 {
        #[inline(always)]
        pub fn new(x: [f64; 4]) -> Self {
            Self(x)
        }

        #[inline(always)]
        pub fn splat(x: f64) -> Self {
            Self([x; 4])
        }

        #[inline(always)]
        pub fn to_array(self) -> [f64; 4] {
            self.0
        }

        #[inline(always)]
        pub fn sqrt(self) -> Self {
            Self(self.0.map(f64::sqrt))
        }

        #[inline(always)]
        pub fn abs(self) -> Self {
            Self(self.0.map(f64::abs))
        }

        #[inline(always)]
        fn cmp(self, o: Self, f: impl Fn(f64, f64) -> bool) -> M4 {
            M4(std::array::from_fn(|l| f(self.0[l], o.0[l])))
        }

        #[inline(always)]
        pub fn gt(self, o: Self) -> M4 {
            self.cmp(o, |a, b| a > b)
        }

        #[inline(always)]
        pub fn ge(self, o: Self) -> M4 {
            self.cmp(o, |a, b| a >= b)
        }

        #[inline(always)]
        pub fn lt(self, o: Self) -> M4 {
            self.cmp(o, |a, b| a < b)
        }

        #[inline(always)]
        pub fn le(self, o: Self) -> M4 {
            self.cmp(o, |a, b| a <= b)
        }

        #[inline(always)]
        fn zip(self, o: Self, f: impl Fn(f64, f64) -> f64) -> Self {
            Self(std::array::from_fn(|l| f(self.0[l], o.0[l])))
        }

        #[inline(always)]
        pub(super) fn add(self, o: Self) -> Self {
            self.zip(o, |a, b| a + b)
        }

        #[inline(always)]
        pub(super) fn sub(self, o: Self) -> Self {
            self.zip(o, |a, b| a - b)
        }

        #[inline(always)]
        pub(super) fn mul(self, o: Self) -> Self {
            self.zip(o, |a, b| a * b)
        }

        #[inline(always)]
        pub(super) fn div(self, o: Self) -> Self {
            self.zip(o, |a, b| a / b)
        }

        #[inline(always)]
        pub(super) fn neg(self) -> Self {
            Self(self.0.map(|x| -x))
        }
    }

    impl M4 {
        #[inline(always)]
        pub fn select(self, a: F4, b: F4) -> F4 {
            F4(std::array::from_fn(
                |l| if self.0[l] { a.0[l] } else { b.0[l] },
            ))
        }

        #[inline(always)]
        pub fn bits(self) -> u32 {
            (0..4).map(|l| u32::from(self.0[l]) << l).sum()
        }

        #[inline(always)]
        pub(super) fn and(self, o: Self) -> Self {
            Self(std::array::from_fn(|l| self.0[l] & o.0[l]))
        }

        #[inline(always)]
        pub(super) fn not(self) -> Self {
            Self(self.0.map(|x| !x))
        }
    }
}

impl F4 {
    /// Finite (not ±∞, not NaN) lanes.
    #[inline(always)]
    pub fn is_finite(self) -> M4 {
        self.abs().lt(F4::splat(f64::INFINITY))
    }
}

macro_rules! lane_op {
    ($tr:ident, $f:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                F4::$f(self, o)
            }
        }
    };
}
lane_op!(Add, add);
lane_op!(Sub, sub);
lane_op!(Mul, mul);
lane_op!(Div, div);

impl Neg for F4 {
    type Output = F4;
    #[inline(always)]
    fn neg(self) -> F4 {
        F4::neg(self)
    }
}

impl BitAnd for M4 {
    type Output = M4;
    #[inline(always)]
    fn bitand(self, o: M4) -> M4 {
        M4::and(self, o)
    }
}

impl Not for M4 {
    type Output = M4;
    #[inline(always)]
    fn not(self) -> M4 {
        M4::not(self)
    }
}

/// Four 2-vectors, by component.
#[derive(Clone, Copy, Debug)]
pub struct V4 {
    pub x: F4,
    pub y: F4,
}

impl V4 {
    /// The four vectors `v`.
    #[inline(always)]
    pub fn from_array(v: [DVec2; 4]) -> Self {
        Self {
            x: F4::new(v.map(|v| v.x)),
            y: F4::new(v.map(|v| v.y)),
        }
    }

    /// The four vectors as `DVec2`s.
    #[inline(always)]
    pub fn to_array(self) -> [DVec2; 4] {
        let (x, y) = (self.x.to_array(), self.y.to_array());
        std::array::from_fn(|l| DVec2::new(x[l], y[l]))
    }
}

impl Vector<F4> for V4 {
    #[inline(always)]
    fn new(x: F4, y: F4) -> Self {
        Self { x, y }
    }
    #[inline(always)]
    fn x(self) -> F4 {
        self.x
    }
    #[inline(always)]
    fn y(self) -> F4 {
        self.y
    }
    #[inline(always)]
    fn dot(self, o: Self) -> F4 {
        self.x * o.x + self.y * o.y
    }
    #[inline(always)]
    fn perp_dot(self, o: Self) -> F4 {
        self.x * o.y - self.y * o.x
    }
    #[inline(always)]
    fn perp(self) -> Self {
        Self {
            x: -self.y,
            y: self.x,
        }
    }
    #[inline(always)]
    fn rotate(self, o: Self) -> Self {
        Self {
            x: self.x * o.x - self.y * o.y,
            y: self.y * o.x + self.x * o.y,
        }
    }
    #[inline(always)]
    fn scale(self, s: F4) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
        }
    }
    #[inline(always)]
    fn is_finite(self) -> M4 {
        self.x.is_finite() & self.y.is_finite()
    }
}

impl Add for V4 {
    type Output = V4;
    #[inline(always)]
    fn add(self, o: V4) -> V4 {
        V4 {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl Sub for V4 {
    type Output = V4;
    #[inline(always)]
    fn sub(self, o: V4) -> V4 {
        V4 {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

impl Neg for V4 {
    type Output = V4;
    #[inline(always)]
    fn neg(self) -> V4 {
        V4 {
            x: -self.x,
            y: -self.y,
        }
    }
}

impl Mask for M4 {
    #[inline(always)]
    fn require(self, held: &mut Self) -> Option<()> {
        *held = *held & self;
        Some(())
    }
}

impl Real for F4 {
    type Mask = M4;
    type V = V4;
    /// Face numbers as lane values (chosen by [`M4::select`]).
    type Index = F4;

    #[inline(always)]
    fn splat(x: f64) -> Self {
        F4::splat(x)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F4::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M4 {
        F4::gt(self, o)
    }
    #[inline(always)]
    fn ge(self, o: Self) -> M4 {
        F4::ge(self, o)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M4 {
        F4::lt(self, o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> M4 {
        F4::le(self, o)
    }
    #[inline(always)]
    fn select(m: M4, a: Self, b: Self) -> Self {
        m.select(a, b)
    }
    #[inline(always)]
    fn is_finite(self) -> M4 {
        F4::is_finite(self)
    }
    #[inline(always)]
    fn index(k: usize) -> F4 {
        F4::splat(k as f64)
    }
    #[inline(always)]
    fn select_index(m: M4, a: F4, b: F4) -> F4 {
        m.select(a, b)
    }
}
