//! The AVX-512 and AVX2 kernels of the horizon's direct search over a short window, both sides
//! of a line at once; the definition and the portable kernel are in `horizon::sweep`
//! (`search_pairs`), whose results these reproduce bit for bit.
//!
//! Each pair of samples `j < i` at most `W` apart gives one slope `t = (z_j − z_i)·inv[i − j]`:
//! the slope of `j` seen from `i` (behind `i`), and, negated, the slope of `i` seen from `j`
//! (ahead of `j`), because `(z_i − z_j)·c = −((z_j − z_i)·c)` exactly. So one subtraction and
//! one multiplication serve both sides: a maximum into `i`'s horizon behind and a minimum into
//! `j`'s least slope ahead.
//!
//! A block of samples `i` is searched together, each with its running maximum in a register,
//! against every earlier sample `j` its window reaches, one `j` at a time: one load of `z_j`
//! and of its running minimum, and per sample of the block one subtraction, one
//! multiplication by the broadcast `1/((i − j)·step)`, one maximum and one minimum.

use super::{SimdLevel, Vector};
use crate::horizon::sweep::{LANES, RING};

/// Searches with the vector kernel of `V`'s level the samples `lo ..= hi` of `z` (`LANES`
/// values per sample) against the samples `max(0, i − W) .. i` before each (`W = inv.len() −
/// 1`): writes the clamped largest slope behind `i` to ring slot `i mod RING` of `behind`,
/// sets slot `i mod RING` of `low` to `+∞` and lowers the slots of the earlier samples to the
/// slopes of `lo ..= hi` (see `horizon::sweep::search_pairs`); `false`, and nothing done, for
/// the portable token.
///
/// Panics unless `1 ≤ lo`, `hi` is a sample of `z`, `inv` is not empty, and both rings hold
/// `RING` runs.
#[inline]
pub(crate) fn search_pairs<V: Vector>(
    _: V,
    z: &[f32],
    inv: &[f32],
    lo: usize,
    hi: usize,
    behind: &mut [f32],
    low: &mut [f32],
) -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        let kernel = match V::LEVEL {
            SimdLevel::Avx512 => Kernel::Avx512,
            SimdLevel::Avx2 => Kernel::Avx2,
            SimdLevel::Scalar => return false,
        };
        // SAFETY: an AVX-512 (AVX2) token exists only where the CPU supports AVX-512F (AVX2).
        unsafe { run(kernel, z, inv, lo, hi, behind, low) };
        true
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        let _ = (z, inv, lo, hi, behind, low);
        false
    }
}

/// [`search_pairs`] with the AVX-512 kernel's blocks of eight samples written in AVX2
/// instructions (`false`, and nothing done, without AVX2), for the tests: the two kernels are
/// one macro, so on a CPU without AVX-512 this runs the block arithmetic and the reach of the
/// partial blocks that the AVX-512 kernel runs, which the AVX2 kernel's blocks of six do not.
#[cfg(test)]
pub(crate) fn search_pairs_in_blocks_of_eight(
    z: &[f32],
    inv: &[f32],
    lo: usize,
    hi: usize,
    behind: &mut [f32],
    low: &mut [f32],
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if SimdLevel::Avx2.is_supported() {
        // SAFETY: the CPU supports AVX2 (checked above).
        unsafe { run(Kernel::Avx2BlocksOfEight, z, inv, lo, hi, behind, low) };
        return true;
    }
    let _ = (z, inv, lo, hi, behind, low);
    false
}

/// The search kernels.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy)]
enum Kernel {
    Avx512,
    Avx2,
    #[cfg(test)]
    Avx2BlocksOfEight,
}

/// Checks the sizes (see [`search_pairs`]) and runs `kernel`.
///
/// # Safety
/// The CPU supports the instructions of `kernel`.
#[cfg(target_arch = "x86_64")]
#[inline]
unsafe fn run(
    kernel: Kernel,
    z: &[f32],
    inv: &[f32],
    lo: usize,
    hi: usize,
    behind: &mut [f32],
    low: &mut [f32],
) {
    if lo > hi {
        return;
    }
    assert!(lo >= 1 && (hi + 1) * LANES <= z.len() && !inv.is_empty());
    assert!(behind.len() == RING * LANES && low.len() == RING * LANES);
    // SAFETY: the caller vouches for the instructions; the sizes were checked.
    unsafe {
        match kernel {
            Kernel::Avx512 => avx512::search_pairs(z, inv, lo, hi, behind, low),
            Kernel::Avx2 => avx2::search_pairs(z, inv, lo, hi, behind, low),
            #[cfg(test)]
            Kernel::Avx2BlocksOfEight => {
                avx2_blocks_of_eight::search_pairs(z, inv, lo, hi, behind, low)
            }
        }
    }
}

/// One level's kernel module: blocks of `$block` samples, the `LANES` lanes of a sample in the
/// vectors starting at the offsets `$halves`, with that level's intrinsics. Written once for
/// both levels so that they stay the same arithmetic.
macro_rules! pair_kernel {
    (
        $(#[$doc:meta])*
        mod $name:ident: $feature:literal, $vec:ty, block $block:literal, halves $halves:expr,
        $load:ident, $store:ident, $set1:ident, $add:ident, $sub:ident, $mul:ident, $max:ident,
        $min:ident
    ) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        mod $name {
            use super::{LANES, RING};
            use crate::horizon::sweep::NO_HORIZON;
            use std::arch::x86_64::*;

            /// Samples per block: their running maxima stay in registers.
            const B: usize = $block;

            /// See [`super::search_pairs`].
            ///
            /// # Safety
            /// The sizes pass the checks of [`super::search_pairs`].
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn search_pairs(
                z: &[f32],
                inv: &[f32],
                lo: usize,
                hi: usize,
                behind: &mut [f32],
                low: &mut [f32],
            ) {
                let w = inv.len() - 1;
                let tail = lo + (hi + 1 - lo) / B * B;
                for half in $halves {
                    // SAFETY: `half < LANES`, inside every buffer.
                    let (z, behind, low) = unsafe {
                        (
                            z.as_ptr().add(half),
                            behind.as_mut_ptr().add(half),
                            low.as_mut_ptr().add(half),
                        )
                    };
                    // `block` reads the samples `i0 − min(w, i0) … i0 + C − 1 ≤ hi` of `z`, the
                    // entries `≤ w` of `inv`, and ring slots (always reduced mod RING) of
                    // `behind` and `low`, all checked by the caller.
                    for i0 in (lo..tail).step_by(B) {
                        // SAFETY: as above, `i0 + B − 1 < tail ≤ hi + 1`.
                        unsafe { block::<B>(z, inv, w, i0, behind, low) };
                    }
                    for i0 in tail..=hi {
                        // SAFETY: as above, `i0 ≤ hi`.
                        unsafe { block::<1>(z, inv, w, i0, behind, low) };
                    }
                }
            }

            /// The pairs of the `C` samples from `i0` with the samples before them.
            ///
            /// # Safety
            /// `z` holds the samples `0 ..= i0 + C − 1`, `inv` the entries `0 ..= w`, and
            /// `behind` and `low` `RING` runs each.
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn block<const C: usize>(
                z: *const f32,
                inv: &[f32],
                w: usize,
                i0: usize,
                behind: *mut f32,
                low: *mut f32,
            ) {
                let slot = |s: usize| (s % RING) * LANES;
                // SAFETY: every sample loaded is one of `0 ..= i0 + C − 1`, which the caller
                // vouches for.
                let load = |s: usize| unsafe { $load(z.add(s * LANES)) };
                // SAFETY: every offset is `1 ..= w` (the pairs' `i − j`), an entry of `inv`.
                let c = |o: usize| $set1(unsafe { *inv.get_unchecked(o) });
                let zi: [$vec; C] = std::array::from_fn(|k| load(i0 + k));
                for k in 0..C {
                    // SAFETY: a ring slot.
                    unsafe { $store(low.add(slot(i0 + k)), $set1(f32::INFINITY)) };
                }
                let mut best = [$set1(f32::NEG_INFINITY); C];
                // The samples `j` that every sample of the block reaches (`all .. i0`), and
                // before and after them the ones that only some reach.
                let first = i0.saturating_sub(w);
                let all = (i0 + C - 1).saturating_sub(w).clamp(first, i0);
                // One `j` against the block samples `k` that `reach(k)`.
                let mut row = |j: usize, reach: &dyn Fn(usize) -> bool| {
                    let zj = load(j);
                    // SAFETY: a ring slot.
                    let mut am = unsafe { $load(low.add(slot(j))) };
                    for k in 0..C {
                        if reach(k) {
                            let t = $mul($sub(zj, zi[k]), c(i0 + k - j));
                            // `t > best ? t : best` and `t < am ? t : am`, as the portable
                            // kernel.
                            best[k] = $max(t, best[k]);
                            am = $min(t, am);
                        }
                    }
                    // SAFETY: a ring slot.
                    unsafe { $store(low.add(slot(j)), am) };
                };
                if i0 >= w && w + 1 >= C {
                    // The whole window lies in the line and spans the block: the partial
                    // `j` reach a fixed set of `k` (unrolled, without tests).
                    for d in 0..C - 1 {
                        row(first + d, &|k| k <= d);
                    }
                    for j in all..i0 {
                        row(j, &|_| true);
                    }
                    for d in 0..C - 1 {
                        row(i0 + d, &|k| k > d);
                    }
                } else {
                    for j in first..all {
                        row(j, &|k| i0 + k <= j + w);
                    }
                    for j in all..i0 {
                        row(j, &|_| true);
                    }
                    for j in i0..i0 + C - 1 {
                        row(j, &|k| k > j - i0 && i0 + k <= j + w);
                    }
                }
                let (lo, hi, zero) = ($set1(NO_HORIZON), $set1(-NO_HORIZON), $set1(0.0));
                for (k, &b) in best.iter().enumerate() {
                    // Clamped, and a zero slope as +0 (`x + 0 = x` otherwise).
                    let b = $add($min($max(b, lo), hi), zero);
                    // SAFETY: a ring slot.
                    unsafe { $store(behind.add(slot(i0 + k)), b) };
                }
            }
        }
    };
}

pair_kernel! {
    /// AVX-512: a sample's sixteen lanes in one vector, eight samples per block.
    mod avx512: "avx512f", __m512, block 8, halves [0],
    _mm512_loadu_ps, _mm512_storeu_ps, _mm512_set1_ps, _mm512_add_ps, _mm512_sub_ps,
    _mm512_mul_ps, _mm512_max_ps, _mm512_min_ps
}

pair_kernel! {
    /// AVX2: the two halves of eight lanes one after the other, six samples per block (their
    /// heights and maxima, with `z_j`, its running minimum, the broadcast and the slope, the
    /// sixteen registers).
    mod avx2: "avx2", __m256, block 6, halves [0, LANES / 2],
    _mm256_loadu_ps, _mm256_storeu_ps, _mm256_set1_ps, _mm256_add_ps, _mm256_sub_ps,
    _mm256_mul_ps, _mm256_max_ps, _mm256_min_ps
}

#[cfg(test)]
pair_kernel! {
    /// The AVX-512 kernel's arrangement (blocks of eight samples) in AVX2 instructions, the two
    /// halves of eight lanes one after the other: see [`search_pairs_in_blocks_of_eight`].
    mod avx2_blocks_of_eight: "avx2", __m256, block 8, halves [0, LANES / 2],
    _mm256_loadu_ps, _mm256_storeu_ps, _mm256_set1_ps, _mm256_add_ps, _mm256_sub_ps,
    _mm256_mul_ps, _mm256_max_ps, _mm256_min_ps
}
