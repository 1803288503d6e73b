//! The large planes of the horizon stage: allocated once per call, first touched by writes
//! spread over the workers, and (on Linux) backed by transparent huge pages where the system
//! allows them.
//!
//! A call holds one strip layout at a time (heights and the accumulator in `f32`, the three
//! normal components in 16-bit fixed point: 14 bytes per texel, 12 more for bent normals), the
//! second layout being built (or, for a square of whole strips, transposed) in the first one's
//! buffers, and the results written into planes that are done with; at 2048² a layout is about 59 MB, some
//! 14 000 pages of 4 KiB, each a fault on first touch. Advising the
//! kernel (`madvise(MADV_HUGEPAGE)`, honoured when `/sys/kernel/mm/transparent_hugepage/enabled`
//! is `always` or `madvise`) maps them 2 MiB at a time: `perf stat -e page-faults` on
//! `aomap-eval horizon-time` (2048², three calls, whole process, when both layouts were held
//! at once) went from 140 000 to 38 000
//! faults, the time change within the noise. Where the advice is refused or unknown the planes
//! are ordinary memory: results never depend on it.

use crate::simd::pages::advise_huge_pages;
use rayon::prelude::*;

/// A plane of `n` zeros, its pages advised to be huge and first touched by parallel writes.
///
/// (`vec![0.0; n]` maps the shared zero page lazily instead; a plane that is read before it is
/// written, an accumulator, then takes a second, copy-on-write fault per page, each with a TLB
/// shootdown across the cores.)
pub(crate) fn zeroed<T: Copy + Default + Send + Sync>(n: usize) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(n);
    advise_huge_pages(v.spare_capacity_mut());
    v.par_extend(rayon::iter::repeat_n(T::default(), n));
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zeroed_planes_hold_zeros() {
        for n in [0, 1, 1000, 5 << 20] {
            let v: Vec<f32> = zeroed(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }
}
