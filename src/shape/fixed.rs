//! A fixed-capacity vector on the stack that is not initialised up front.
//!
//! The narrow phase builds a few small arrays per pair (clip buffers, the
//! Winkler region's dual-number vertices). Zeroing a `[T; C]` sized for the
//! worst case costs more than filling the few entries a shallow contact
//! uses, so this keeps the storage uninitialised and only ever exposes the
//! `len` entries that were written.
use std::mem::MaybeUninit;

/// Up to `C` values of a `Copy` type; pushes beyond capacity are dropped
/// (callers size `C` so that valid inputs never exceed it).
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

    /// Append `x`; a no-op when full.
    #[inline(always)]
    pub fn push(&mut self, x: T) {
        if self.len < C {
            self.buf[self.len] = MaybeUninit::new(x);
            self.len += 1;
        }
    }

    /// `f` of each of the first `C` entries of `src` (the count kept in a
    /// register, not re-stored per entry as `push` does).
    #[inline(always)]
    pub fn from_map<S: Copy>(src: &[S], f: impl Fn(S) -> T) -> Self {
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
    fn push_within_and_beyond_capacity() {
        let mut v = FixedVec::<u32, 3>::new();
        assert!(v.as_slice().is_empty());
        for x in 0..5 {
            v.push(x);
        }
        assert_eq!(v.as_slice(), &[0, 1, 2]);
        assert_eq!(&v[1..], &[1, 2]);
        let w = FixedVec::<u32, 3>::from_map(&[1, 2, 3, 4], |x| 10 * x);
        assert_eq!(w.as_slice(), &[10, 20, 30]);
    }
}
