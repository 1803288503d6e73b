//! Memory hints: huge pages for large planes, cache prefetches. Neither changes a value.

use std::mem::MaybeUninit;

/// Asks the kernel to back the whole pages inside `region` with transparent huge pages
/// (`madvise(MADV_HUGEPAGE)` on Linux, nothing elsewhere). Advice only: the contents and the
/// program's behaviour do not change, whatever the answer.
pub(crate) fn advise_huge_pages<T>(region: &mut [MaybeUninit<T>]) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let start = region.as_mut_ptr() as usize;
        let end = start + std::mem::size_of_val(region);
        let (lo, hi) = (start.next_multiple_of(PAGE), end / PAGE * PAGE);
        if hi > lo {
            // SAFETY: `lo .. hi` lies inside `region`, memory this process owns and holds
            // borrowed; MADV_HUGEPAGE changes no contents and cannot invalidate it.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = region;
}

/// Hints that the cache line at `p` will be used soon. Any address: a prefetch never faults
/// and reads nothing observable.
#[inline(always)]
pub(crate) fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and reads nothing observable (SSE, part of x86-64).
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(p as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// [`prefetch`] of index `at` of `plane` (any index, even outside it).
#[inline(always)]
pub(crate) fn prefetch_index<T>(plane: &[T], at: usize) {
    prefetch(plane.as_ptr().wrapping_add(at));
}

/// Allocations at least this large are advised to be huge pages ([`HugePageAlloc`]).
const HUGE_MIN: usize = 4 << 20;

/// The global allocator of the front ends: the system's allocator, with every allocation of
/// at least 4 MiB advised to be backed by transparent huge pages (`MADV_HUGEPAGE`)
/// before its first touch.
///
/// Why: a map's planes are allocated fresh for every stage and first touched once, and on
/// virtual machines a first touch is dear. Measured on the two-core development machine (a
/// C program writing 512 MiB of fresh anonymous memory twice): 1.2–1.3 ms per MiB the first
/// time in 4 KiB pages against 0.06 ms per MiB the second time, and 0.21–0.27 ms per MiB the
/// first time with the huge-page advice. A whole `aomap --method horizon` at 4096² faults about
/// 94 000 pages in (its peak, 370 MiB, touched once).
///
/// The values a program computes never depend on it; where the system refuses the advice the
/// memory is ordinary. Declare it in a binary with
/// `#[global_allocator] static ALLOC: aomap::simd::HugePageAlloc = aomap::simd::HugePageAlloc;`.
#[derive(Debug, Clone, Copy, Default)]
pub struct HugePageAlloc;

impl HugePageAlloc {
    /// The advice for a fresh block `p .. p + size` (nothing for small or failed ones).
    fn advise(p: *mut u8, size: usize) {
        if !p.is_null() && size >= HUGE_MIN {
            let region = std::ptr::slice_from_raw_parts_mut(p.cast::<MaybeUninit<u8>>(), size);
            // SAFETY: `p` is a live allocation of `size` bytes that the allocator has just
            // handed out and nobody else holds yet; `advise_huge_pages` neither reads nor
            // writes it.
            advise_huge_pages(unsafe { &mut *region });
        }
    }
}

// SAFETY: every request is passed to the system allocator unchanged (the same layouts and
// pointers), so its guarantees hold; the advice changes no contents.
unsafe impl std::alloc::GlobalAlloc for HugePageAlloc {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: the caller's guarantees for `alloc`, passed on.
        let p = unsafe { std::alloc::System.alloc(layout) };
        Self::advise(p, layout.size());
        p
    }

    unsafe fn alloc_zeroed(&self, layout: std::alloc::Layout) -> *mut u8 {
        // SAFETY: the caller's guarantees for `alloc_zeroed`, passed on.
        let p = unsafe { std::alloc::System.alloc_zeroed(layout) };
        Self::advise(p, layout.size());
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: the caller's guarantees for `dealloc`; `ptr` came from the system allocator.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's guarantees for `realloc`; `ptr` came from the system allocator.
        let p = unsafe { std::alloc::System.realloc(ptr, layout, new_size) };
        Self::advise(p, new_size);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::alloc::{GlobalAlloc, Layout};

    #[test]
    fn the_allocator_hands_out_and_keeps_memory_like_the_systems() {
        let a = HugePageAlloc;
        for size in [16usize, HUGE_MIN - 1, HUGE_MIN, 3 * HUGE_MIN + 5] {
            let layout = Layout::from_size_align(size, 64).expect("a valid layout");
            // SAFETY: a non-zero size; every block is freed with its own layout below, and
            // only its `size` (later `2·size`) bytes are touched.
            unsafe {
                let p = a.alloc_zeroed(layout);
                assert!(!p.is_null());
                let zeroed = std::slice::from_raw_parts_mut(p, size);
                assert!(zeroed.iter().all(|&b| b == 0), "{size}: zeroed");
                for (i, b) in zeroed.iter_mut().enumerate() {
                    *b = (i % 251) as u8;
                }
                let q = a.realloc(p, layout, 2 * size);
                assert!(!q.is_null());
                let kept = std::slice::from_raw_parts(q, size);
                assert!(kept.iter().enumerate().all(|(i, &b)| b == (i % 251) as u8));
                a.dealloc(q, Layout::from_size_align(2 * size, 64).expect("valid"));
                let r = a.alloc(layout);
                assert!(!r.is_null());
                r.write_bytes(7, size);
                a.dealloc(r, layout);
            }
        }
    }
}
