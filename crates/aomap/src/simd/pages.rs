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
