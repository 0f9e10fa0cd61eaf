//! A global allocator that asks Linux for transparent huge pages (2 MiB) on
//! large blocks: the system allocator for blocks under [`MIN_BLOCK`] bytes;
//! larger ones are mapped on whole huge pages (aligned to 2 MiB) and
//! advised `madvise(MADV_HUGEPAGE)`, so that they are backed by huge pages
//! from their first touch (advising blocks from the system allocator left
//! two thirds of a 270k sample on small pages: a growing table is copied
//! page by page). Blocks are told apart by their layout alone (size at least
//! [`MIN_BLOCK`], alignment at most a huge page), so each is freed the way
//! it was made.
//!
//! Why: the contact table, the candidate list and the packed bodies of a
//! 270 000-disk sample span ≈ 500 MB, streamed every step. With 4 KiB pages
//! that is ≈ 125 000 pages, far beyond the data TLB (≈ 3 000 entries, 12 MB
//! reach on this machine), so the streams pay page walks; 2 MiB pages
//! reach the whole working set with ≈ 250 entries (measured: the 270k
//! sample's rate rose from 0.63–0.71 to 0.82–1.06 of the 2.7k sample's,
//! systems_docs/performance.md). Most kernels ship THP in
//! `madvise` mode (`/sys/kernel/mm/transparent_hugepage/enabled`), where a
//! process gets huge pages only for the ranges it advises.
//!
//! The advice changes no value the program computes (it is a hint about
//! page size; a kernel without THP ignores it). `GRAINBOX_HUGE_PAGES=0` in
//! the environment turns it off (to compare, or on a host where huge pages
//! cost more than they bring). The binary and the benches
//! install it with
//! `#[global_allocator] static ALLOC: grainbox::core::huge_pages::HugePageAlloc = grainbox::core::huge_pages::HugePageAlloc;`;
//! a program that embeds grainbox may do the same, or not.
use std::alloc::{GlobalAlloc, Layout, System};

/// Smallest block mapped on huge pages (2 MiB): rounding a block up to
/// whole huge pages wastes less than half of it, and such blocks are few
/// (tables, lists, packed bodies), so the system calls cost nothing next
/// to the memory they cover. (With 8 MiB, a 270k sample had 350 of its
/// 490 MB on huge pages; with 2 MiB, 470 of 510 MB.)
pub const MIN_BLOCK: usize = 2 << 20;

/// [`System`] for small blocks, huge pages for large ones (Linux only;
/// elsewhere exactly [`System`]).
pub struct HugePageAlloc;

#[cfg(target_os = "linux")]
mod sys {
    use std::alloc::Layout;
    use std::sync::atomic::{AtomicU8, Ordering};

    /// Huge page size on x86-64 and aarch64 Linux (4 KiB base pages).
    pub const HUGE_PAGE: usize = 2 << 20;

    /// 0 not yet read, 1 on, 2 off (`GRAINBOX_HUGE_PAGES=0`).
    static ENABLED: AtomicU8 = AtomicU8::new(0);

    /// Whether `GRAINBOX_HUGE_PAGES` allows huge pages (read once, with
    /// `getenv`, which does not allocate: this runs inside the allocator).
    fn enabled() -> bool {
        let mut state = ENABLED.load(Ordering::Relaxed);
        if state == 0 {
            // SAFETY: a NUL-terminated name; the value is only read here.
            let off = unsafe {
                let v = libc::getenv(c"GRAINBOX_HUGE_PAGES".as_ptr());
                !v.is_null() && *v == b'0' as libc::c_char
            };
            state = if off { 2 } else { 1 };
            ENABLED.store(state, Ordering::Relaxed);
        }
        state == 1
    }

    /// Whether a block of `layout` is mapped here rather than taken from
    /// `System`: large, with an alignment a huge page satisfies, and huge
    /// pages on.
    #[inline]
    pub fn mapped(layout: &Layout) -> bool {
        layout.size() >= super::MIN_BLOCK && layout.align() <= HUGE_PAGE && enabled()
    }

    /// The length mapped for a block of `size` bytes: whole huge pages.
    #[inline]
    pub fn mapped_len(size: usize) -> usize {
        size.next_multiple_of(HUGE_PAGE)
    }

    /// A fresh block of `size` bytes on whole huge pages, aligned to
    /// [`HUGE_PAGE`] and advised; zero-filled (anonymous memory). Null when
    /// the kernel refuses, as an allocator reports running out.
    pub fn map(size: usize) -> *mut u8 {
        let len = mapped_len(size);
        // Map a huge page more than needed, then unmap the ends around the
        // aligned part.
        let Some(over) = len.checked_add(HUGE_PAGE) else {
            return std::ptr::null_mut();
        };
        // SAFETY: an anonymous private mapping at an address the kernel
        // picks; the unmapped ends lie inside it, and the advised range is
        // the part kept.
        unsafe {
            let raw = libc::mmap(
                std::ptr::null_mut(),
                over,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_PRIVATE | libc::MAP_ANONYMOUS,
                -1,
                0,
            );
            if raw == libc::MAP_FAILED {
                return std::ptr::null_mut();
            }
            let base = raw as usize;
            let start = base.next_multiple_of(HUGE_PAGE);
            let head = start - base;
            if head > 0 {
                libc::munmap(raw, head);
            }
            let tail = over - head - len;
            if tail > 0 {
                libc::munmap((start + len) as *mut libc::c_void, tail);
            }
            // Advice only: without THP the block stays on small pages.
            libc::madvise(start as *mut libc::c_void, len, libc::MADV_HUGEPAGE);
            start as *mut u8
        }
    }

    /// Unmap a block [`map`] made for `size` bytes.
    pub fn unmap(ptr: *mut u8, size: usize) {
        // SAFETY: `ptr` and the length are those `map` returned and kept.
        unsafe {
            libc::munmap(ptr as *mut libc::c_void, mapped_len(size));
        }
    }
}

#[cfg(not(target_os = "linux"))]
mod sys {
    use std::alloc::Layout;
    pub fn mapped(_: &Layout) -> bool {
        false
    }
    pub fn mapped_len(size: usize) -> usize {
        size
    }
    pub fn map(_: usize) -> *mut u8 {
        std::ptr::null_mut()
    }
    pub fn unmap(_: *mut u8, _: usize) {}
}

// SAFETY: a block is mapped here or taken from `System` by its layout alone
// (`sys::mapped`), and each is returned the way it came; mapped blocks are
// aligned to a huge page, at least the layout's alignment.
unsafe impl GlobalAlloc for HugePageAlloc {
    #[inline]
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if sys::mapped(&layout) {
            sys::map(layout.size())
        } else {
            unsafe { System.alloc(layout) }
        }
    }
    #[inline]
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if sys::mapped(&layout) {
            // Fresh anonymous memory is zero.
            sys::map(layout.size())
        } else {
            unsafe { System.alloc_zeroed(layout) }
        }
    }
    #[inline]
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if sys::mapped(&layout) {
            sys::unmap(ptr, layout.size());
        } else {
            unsafe { System.dealloc(ptr, layout) }
        }
    }
    #[inline]
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: `GlobalAlloc::realloc` requires that new_size, rounded up
        // to the alignment, does not overflow isize.
        let new_layout = unsafe { Layout::from_size_align_unchecked(new_size, layout.align()) };
        let (was, will) = (sys::mapped(&layout), sys::mapped(&new_layout));
        if !was && !will {
            return unsafe { System.realloc(ptr, layout, new_size) };
        }
        if was && will && sys::mapped_len(layout.size()) == sys::mapped_len(new_size) {
            // Within the same huge pages.
            return ptr;
        }
        // Into, out of or across the mapped sizes: a new block and the
        // contents copied (when a table or list grows, a few times a run).
        let p = unsafe { self.alloc(new_layout) };
        if !p.is_null() {
            unsafe {
                std::ptr::copy_nonoverlapping(ptr, p, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A byte pattern that differs from block to block and offset to offset.
    fn byte(seed: usize, k: usize) -> u8 {
        (k.wrapping_mul(31).wrapping_add(seed * 7) % 251) as u8
    }

    /// Blocks on both sides of `MIN_BLOCK`, grown and shrunk across it:
    /// the contents survive every move, mapped blocks are zeroed and
    /// aligned to a huge page, and each block is freed the way it was made
    /// (a mismatch would crash or trip the system allocator's checks).
    #[test]
    fn blocks_keep_contents_across_the_threshold() {
        let a = HugePageAlloc;
        let sizes = [
            4096,
            MIN_BLOCK - 8,
            MIN_BLOCK,
            MIN_BLOCK + 8,
            3 * MIN_BLOCK + 5,
            MIN_BLOCK / 2,
        ];
        unsafe {
            let mut layout = Layout::from_size_align(sizes[0], 8).unwrap();
            let mut p = a.alloc(layout);
            assert!(!p.is_null());
            for k in 0..layout.size() {
                *p.add(k) = byte(0, k);
            }
            for (seed, &size) in sizes.iter().enumerate().skip(1) {
                let q = a.realloc(p, layout, size);
                assert!(!q.is_null(), "realloc to {size}");
                let kept = layout.size().min(size);
                for k in (0..kept).step_by(997).chain(kept.saturating_sub(16)..kept) {
                    assert_eq!(*q.add(k), byte(seed - 1, k), "size {size}, byte {k}");
                }
                layout = Layout::from_size_align(size, 8).unwrap();
                if cfg!(target_os = "linux") && size >= MIN_BLOCK {
                    assert_eq!(q as usize % (2 << 20), 0, "mapped block aligned to 2 MiB");
                }
                for k in 0..size {
                    *q.add(k) = byte(seed, k);
                }
                p = q;
            }
            a.dealloc(p, layout);

            let big = Layout::from_size_align(MIN_BLOCK + 3, 64).unwrap();
            let z = a.alloc_zeroed(big);
            assert!(!z.is_null());
            assert!((0..big.size()).step_by(4093).all(|k| *z.add(k) == 0));
            assert_eq!(*z.add(big.size() - 1), 0);
            a.dealloc(z, big);
        }
    }
}
