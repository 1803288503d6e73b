//! The AVX-512 and AVX2 kernels of the horizon's direct search over a short window; the
//! definition and the portable kernel are `horizon::sweep::sweep_window`, whose results these
//! reproduce bit for bit (the same products, and maxima taken in the same order of offsets).
//!
//! A block of samples is searched together, each with its own running maximum in a register,
//! so that consecutive maxima do not wait on each other: per offset and sample one load, one
//! subtraction, one multiplication by the broadcast `1/(o·step)` and one maximum.

use super::{SimdLevel, Vector};
use crate::horizon::sweep::LANES;

/// Searches with the vector kernel of `V`'s level: for the samples `first ..= last` of `z`
/// (`LANES` values per sample), the clamped largest slope `(z_j − z_i)·inv[o]` over the
/// offsets `o = 1 ..= min(w, reach)` (`w = inv.len() − 1`), written from `out[0]` on; `false`,
/// and nothing done, for the portable token. [`Toward::Behind`]: `j = i − o`, `reach = i`
/// (the sentinel at sample 0); [`Toward::Ahead`]: `j = i + o`, `reach = end − i` (the
/// sentinel at `end`), which for reversed samples is the search behind, bit for bit.
///
/// Panics unless the samples searched lie in `z` (`1 ≤ first` behind, `last < end` ahead) and
/// `out` holds the outputs.
#[inline]
pub(crate) fn sweep_window<V: Vector>(
    _: V,
    z: &[f32],
    inv: &[f32],
    first: usize,
    last: usize,
    toward: Toward,
    out: &mut [f32],
) -> bool {
    if first > last {
        return true;
    }
    let top = match toward {
        Toward::Behind => {
            assert!(first >= 1);
            last
        }
        Toward::Ahead { end } => {
            assert!(last < end);
            end
        }
    };
    assert!((top + 1) * LANES <= z.len() && !inv.is_empty());
    assert!(out.len() >= (last + 1 - first) * LANES);
    match V::LEVEL {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 => {
            // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F; the sizes
            // were checked.
            unsafe { avx512::sweep_window(z, inv, first, last, toward, out) };
            true
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => {
            // SAFETY: an AVX2 token exists only where the CPU supports AVX2; the sizes were
            // checked.
            unsafe { avx2::sweep_window(z, inv, first, last, toward, out) };
            true
        }
        _ => false,
    }
}

/// The side of each sample that [`sweep_window`] searches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Toward {
    /// The samples before it, down to the sentinel at sample 0.
    Behind,
    /// The samples after it, up to the sentinel at sample `end`.
    Ahead { end: usize },
}

/// How `first ..= last` is searched: the samples `first .. blocks` (the ones whose window
/// reaches the sentinel, each over the offsets `1 ..= i`) and `tail ..= last` one at a time,
/// `blocks .. tail` in blocks of `b` over the whole window.
#[inline(always)]
fn plan(first: usize, last: usize, window: usize, b: usize) -> (usize, usize) {
    let blocks = first.max(window + 1).min(last + 1);
    let tail = blocks + (last + 1 - blocks) / b * b;
    (blocks, tail)
}

/// One level's kernel module: blocks of `$block` samples, the
/// `LANES` lanes of a sample in the vectors starting at the offsets `$halves`, with that
/// level's intrinsics. Written once for both levels so that they stay the same arithmetic.
macro_rules! window_kernel {
    (
        $(#[$doc:meta])*
        mod $name:ident: $feature:literal, $vec:ty, block $block:literal, halves $halves:expr,
        $load:ident, $store:ident, $set1:ident, $sub:ident, $mul:ident, $max:ident, $min:ident
    ) => {
        $(#[$doc])*
        #[cfg(target_arch = "x86_64")]
        mod $name {
            use super::{plan, Toward, LANES};
            use crate::horizon::sweep::NO_HORIZON;
            use std::arch::x86_64::*;

            /// Samples per block: their running maxima and heights stay in registers.
            const B: usize = $block;

            /// See [`super::sweep_window`].
            ///
            /// # Safety
            /// The sizes pass the checks of [`super::sweep_window`].
            #[target_feature(enable = $feature)]
            pub(super) unsafe fn sweep_window(
                z: &[f32],
                inv: &[f32],
                first: usize,
                last: usize,
                toward: Toward,
                out: &mut [f32],
            ) {
                match toward {
                    // SAFETY: the caller's checks, passed on.
                    Toward::Behind => unsafe { behind(z, inv, first, last, out) },
                    // SAFETY: the caller's checks, passed on.
                    Toward::Ahead { end } => unsafe { ahead(z, inv, first, last, end, out) },
                }
            }

            /// [`sweep_window`] behind.
            ///
            /// # Safety
            /// The sizes pass the checks of [`super::sweep_window`].
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn behind(
                z: &[f32],
                inv: &[f32],
                first: usize,
                last: usize,
                out: &mut [f32],
            ) {
                let window = inv.len() - 1;
                let (blocks, tail) = plan(first, last, window, B);
                for half in $halves {
                    // SAFETY: `half < LANES ≤ z.len()`, and `out` holds at least one run.
                    let (z, out) = unsafe { (z.as_ptr().add(half), out.as_mut_ptr().add(half)) };
                    // SAFETY (the three loops): `search` reads the samples `i − w ≥ 0 … i + C
                    // − 1 ≤ last` of `z` and writes the outputs `i − first … i − first + C −
                    // 1` of `out`, which the caller checked are there.
                    for i in first..blocks {
                        // SAFETY: as above, `w = i`, `C = 1`.
                        unsafe { search::<1, false>(z, inv, i, i, out.add((i - first) * LANES)) };
                    }
                    for i in (blocks..tail).step_by(B) {
                        // SAFETY: as above, `i ≥ blocks > window`, `i + B − 1 < tail ≤ last + 1`.
                        unsafe {
                            search::<B, false>(z, inv, i, window, out.add((i - first) * LANES))
                        };
                    }
                    for i in tail..=last {
                        // SAFETY: as above, `i ≥ tail ≥ blocks > window`.
                        unsafe {
                            search::<1, false>(z, inv, i, window, out.add((i - first) * LANES))
                        };
                    }
                }
            }

            /// [`sweep_window`] ahead.
            ///
            /// # Safety
            /// The sizes pass the checks of [`super::sweep_window`].
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn ahead(
                z: &[f32],
                inv: &[f32],
                first: usize,
                last: usize,
                end: usize,
                out: &mut [f32],
            ) {
                let window = inv.len() - 1;
                // The samples `i ≤ end − window` search the whole window: in blocks, then one
                // at a time; the last ones up to the sentinel at `end`.
                let full = (end + 1).saturating_sub(window).clamp(first, last + 1);
                let tail = first + (full - first) / B * B;
                for half in $halves {
                    // SAFETY: `half < LANES ≤ z.len()`, and `out` holds at least one run.
                    let (z, out) = unsafe { (z.as_ptr().add(half), out.as_mut_ptr().add(half)) };
                    // SAFETY (the three loops): `search` reads the samples `i … i + C − 1 + w
                    // ≤ end` of `z` and writes the outputs `i − first … i − first + C − 1` of
                    // `out`, which the caller checked are there.
                    for i in (first..tail).step_by(B) {
                        // SAFETY: as above, `i + B − 1 < full ≤ end − window + 1`.
                        unsafe {
                            search::<B, true>(z, inv, i, window, out.add((i - first) * LANES))
                        };
                    }
                    for i in tail..full {
                        // SAFETY: as above, `i ≤ end − window`.
                        unsafe {
                            search::<1, true>(z, inv, i, window, out.add((i - first) * LANES))
                        };
                    }
                    for i in full..=last {
                        // SAFETY: as above, `w = end − i < window`.
                        unsafe {
                            search::<1, true>(z, inv, i, end - i, out.add((i - first) * LANES))
                        };
                    }
                }
            }

            /// The clamped largest slope over the offsets `1 ..= w` of the `C` samples from
            /// `i`, behind them (`AHEAD = false`, the samples `i + k − o`) or ahead (`i + k + o`),
            /// stored to the `C` runs from `out`.
            ///
            /// # Safety
            /// `z` holds the samples `i − w … i + C − 1` (ahead: `i … i + C − 1 + w`) and `out`
            /// the `C` runs.
            #[inline]
            #[target_feature(enable = $feature)]
            unsafe fn search<const C: usize, const AHEAD: bool>(
                z: *const f32,
                inv: &[f32],
                i: usize,
                w: usize,
                out: *mut f32,
            ) {
                // SAFETY: within the samples the caller vouches for.
                let load = |s: usize| unsafe { $load(z.add(s * LANES)) };
                let zi: [$vec; C] = std::array::from_fn(|k| load(i + k));
                let mut best = [$set1(f32::NEG_INFINITY); C];
                for (o, &c) in inv[..=w].iter().enumerate().skip(1) {
                    let c = $set1(c);
                    for k in 0..C {
                        let j = if AHEAD { i + k + o } else { i + k - o };
                        let t = $mul($sub(load(j), zi[k]), c);
                        // `t > best ? t : best`, as the portable kernel.
                        best[k] = $max(t, best[k]);
                    }
                }
                let (lo, hi) = ($set1(NO_HORIZON), $set1(-NO_HORIZON));
                for (k, &b) in best.iter().enumerate() {
                    // SAFETY: run `k < C` of `out`.
                    unsafe { $store(out.add(k * LANES), $min($max(b, lo), hi)) };
                }
            }
        }
    };
}

window_kernel! {
    /// AVX-512: a sample's sixteen lanes in one vector, eight samples per block (sixteen of the
    /// thirty-two registers for their maxima and heights).
    mod avx512: "avx512f", __m512, block 8, halves [0],
    _mm512_loadu_ps, _mm512_storeu_ps, _mm512_set1_ps, _mm512_sub_ps, _mm512_mul_ps,
    _mm512_max_ps, _mm512_min_ps
}

window_kernel! {
    /// AVX2: the two halves of eight lanes one after the other, six samples per block (with the
    /// broadcast and the slope, fourteen of the sixteen registers).
    mod avx2: "avx2", __m256, block 6, halves [0, LANES / 2],
    _mm256_loadu_ps, _mm256_storeu_ps, _mm256_set1_ps, _mm256_sub_ps, _mm256_mul_ps,
    _mm256_max_ps, _mm256_min_ps
}
