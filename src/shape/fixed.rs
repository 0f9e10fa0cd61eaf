//! A fixed-capacity vector on the stack that is not initialised up front.
//!
//! The narrow phase builds a few small arrays per pair (clip buffers, the
//! Winkler region's dual-number vertices). Zeroing a `[T; C]` sized for the
//! worst case costs more than filling the few entries a shallow contact
//! uses, so this keeps the storage uninitialised and only ever exposes the
//! `len` entries that were written.
use std::mem::MaybeUninit;

/// Up to `C` values of a `Copy` type.
///
/// A full vector is a bug in the caller, never a case to handle: every
/// caller writes at most one entry per vertex of a region that holds at
/// most `C` of them (a clip buffer of capacity `C`, the `C`-vertex polygon
/// it was sized for, or a region whose length the caller checked against
/// `C` first), so `C` bounds the count by construction. [`FixedVec::push`]
/// and [`FixedVec::from_map`] assert it in builds with debug assertions
/// (the tests); without them they saturate at `C` (the entries past it are
/// not stored), so a broken bound can give a wrong contact but never a
/// write past the storage.
pub struct FixedVec<T: Copy, const C: usize> {
    buf: [MaybeUninit<T>; C],
    len: usize,
}

impl<T: Copy, const C: usize> FixedVec<T, C> {
    /// An empty vector (no initialisation of the storage).
    #[inline(always)]
    pub fn new() -> Self {
        Self {
            buf: [const { MaybeUninit::uninit() }; C],
            len: 0,
        }
    }

    /// Append `x`. The vector must not be full (see the type's doc): a
    /// debug assertion, and `x` is not stored when it is.
    #[inline(always)]
    pub fn push(&mut self, x: T) {
        debug_assert!(self.len < C, "FixedVec of capacity {C} pushed when full");
        if self.len < C {
            self.buf[self.len] = MaybeUninit::new(x);
            self.len += 1;
        }
    }

    /// `f` of each entry of `src` (the count kept in a register, not
    /// re-stored per entry as `push` does). `src` must not hold more than
    /// `C` entries (see the type's doc): a debug assertion, and only the
    /// first `C` are mapped when it does.
    #[inline(always)]
    pub fn from_map<S: Copy>(src: &[S], f: impl Fn(S) -> T) -> Self {
        debug_assert!(
            src.len() <= C,
            "FixedVec of capacity {C} built from {} entries",
            src.len()
        );
        let mut v = Self::new();
        let n = src.len().min(C);
        for (slot, x) in v.buf[..n].iter_mut().zip(src) {
            *slot = MaybeUninit::new(f(*x));
        }
        v.len = n;
        v
    }

    /// The values written so far.
    #[inline(always)]
    pub fn as_slice(&self) -> &[T] {
        // SAFETY: the first `len` entries were written by `push` (and `len`
        // never exceeds `C`); `MaybeUninit<T>` has the layout of `T`.
        unsafe { std::slice::from_raw_parts(self.buf.as_ptr().cast::<T>(), self.len) }
    }
}

impl<T: Copy, const C: usize> Default for FixedVec<T, C> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Copy, const C: usize> std::ops::Deref for FixedVec<T, C> {
    type Target = [T];
    #[inline(always)]
    fn deref(&self) -> &[T] {
        self.as_slice()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_and_map_within_capacity() {
        let mut v = FixedVec::<u32, 3>::new();
        assert!(v.as_slice().is_empty());
        for x in 0..3 {
            v.push(x);
        }
        assert_eq!(v.as_slice(), &[0, 1, 2]);
        assert_eq!(&v[1..], &[1, 2]);
        let w = FixedVec::<u32, 3>::from_map(&[1, 2, 3], |x| 10 * x);
        assert_eq!(w.as_slice(), &[10, 20, 30]);
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "pushed when full")]
    fn push_on_a_full_vector_is_a_bug() {
        let mut v = FixedVec::<u32, 2>::new();
        for x in 0..3 {
            v.push(x);
        }
    }

    #[test]
    #[cfg(debug_assertions)]
    #[should_panic(expected = "built from 4 entries")]
    fn mapping_more_than_the_capacity_is_a_bug() {
        let _ = FixedVec::<u32, 3>::from_map(&[1, 2, 3, 4], |x| x);
    }
}
