//! Runs of [`LANES`] values of the horizon's strip layout (`horizon/layout.rs`): a run of
//! `LANES` consecutive minor indices starting `o` values into a strip's row is the last
//! `LANES − o` values of that row and the first `o` of the same row of the next strip.
//!
//! AVX-512 reads and writes such a run with masked loads and stores, or two-table permutes;
//! AVX2 with masked loads and stores on two halves of eight lanes (`vmaskmovps`). The portable
//! code is a loop per lane, which the compiler does not vectorise for a split that varies from
//! run to run: on an AVX2 CPU these runs were about a tenth of the horizon stage before they
//! had kernels of their own.
//!
//! The runs the sweep reads most, the interpolated heights and the fixed-point normals, are
//! read on AVX2 straight from the layout where it holds the values around both rows
//! ([`lerp_run_in`], [`unit_run_in`]): one unaligned load from `o` into the first row (running
//! on into the values after it), one ending at `o` in the second row (starting in the values
//! before it), blended by lane; two loads and a blend per run of normals. At the layout's
//! edges, and for [`lerp_run`] and [`unit_run`] given two rows, the same kernel reads the two
//! rows copied side by side. The values, and so the results, are those of the portable code.

use super::{SimdLevel, Vector, LANES};

/// `v[l] = r(l) + (r(l + 1) − r(l))·f` over the 32 values `r = a ++ b`, for `l = o .. o + LANES`
/// (`o < LANES`): the interpolated run of the strip rows `a` and `b`. The same arithmetic on
/// every level, so the same result.
#[inline(always)]
pub(crate) fn lerp_run<V: Vector>(
    _: V,
    a: &[f32; LANES],
    b: &[f32; LANES],
    o: usize,
    f: f32,
) -> [f32; LANES] {
    assert!(o < LANES);
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx512 {
        // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F.
        return unsafe { avx512::lerp_run(a, b, o, f) };
    }
    let mut run = [0.0f32; 2 * LANES];
    run[..LANES].copy_from_slice(a);
    run[LANES..].copy_from_slice(b);
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx2 {
        // The two rows side by side hold both runs: the blend takes every lane from them.
        let r: &[f32; LANES + 1] = run[o..o + LANES + 1].try_into().expect("LANES + 1 values");
        // SAFETY: an AVX2 token exists only where the CPU supports AVX2.
        return unsafe { avx2::lerp_blend(r, r, o, f) };
    }
    let r = &run[o..o + LANES + 1];
    let mut v = [0.0f32; LANES];
    for l in 0..LANES {
        v[l] = r[l] + (r[l + 1] - r[l]) * f;
    }
    v
}

/// `v[l] = r(l) · step` over the 32 values `r = a ++ b` of two rows of 16-bit fixed point, for
/// `l = o .. o + LANES` (`o < LANES`): the run of the strip rows `a` and `b`, converted. The
/// same arithmetic on every level.
#[inline(always)]
pub(crate) fn unit_run<V: Vector>(
    _: V,
    a: &[i16; LANES],
    b: &[i16; LANES],
    o: usize,
    step: f32,
) -> [f32; LANES] {
    assert!(o < LANES);
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx512 {
        // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F.
        return unsafe { avx512::unit_run(a, b, o, step) };
    }
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx2 {
        // The two rows side by side hold the run: the blend takes every lane from them.
        let mut run = [0i16; 2 * LANES];
        run[..LANES].copy_from_slice(a);
        run[LANES..].copy_from_slice(b);
        let r: &[i16; LANES] = run[o..o + LANES].try_into().expect("LANES values");
        // SAFETY: an AVX2 token exists only where the CPU supports AVX2.
        return unsafe { avx2::unit_blend(r, r, o, step) };
    }
    let mut v = [0.0f32; LANES];
    let (lo, hi) = v.split_at_mut(LANES - o);
    for (d, &x) in lo.iter_mut().zip(&a[o..]) {
        *d = x as f32 * step;
    }
    for (d, &x) in hi.iter_mut().zip(&b[..o]) {
        *d = x as f32 * step;
    }
    v
}

/// [`lerp_run`] of the rows `src[a .. a + LANES]` and `src[b .. b + LANES]`, from the layout
/// itself: on AVX2, where the layout holds the values around both rows, each of the two runs
/// (at `o` and `o + 1`) is two unaligned loads across the rows' neighbours, blended, with no
/// copy of the rows (the same values, so the same result).
#[inline(always)]
pub(crate) fn lerp_run_in<V: Vector>(
    v: V,
    src: &[f32],
    a: usize,
    b: usize,
    o: usize,
    f: f32,
) -> [f32; LANES] {
    assert!(o < LANES);
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx2
        && b + o >= LANES
        && a + o + LANES < src.len()
        && b + o < src.len()
    {
        let lo = src[a + o..a + o + LANES + 1]
            .try_into()
            .expect("LANES + 1 values");
        let hi = src[b + o - LANES..b + o + 1]
            .try_into()
            .expect("LANES + 1 values");
        // SAFETY: an AVX2 token exists only where the CPU supports AVX2.
        return unsafe { avx2::lerp_blend(lo, hi, o, f) };
    }
    let row =
        |at: usize| -> &[f32; LANES] { src[at..at + LANES].try_into().expect("LANES values") };
    lerp_run(v, row(a), row(b), o, f)
}

/// [`unit_run`] of the rows `src[a .. a + LANES]` and (for `o > 0`) `src[b .. b + LANES]`, from
/// the layout itself: on AVX2, where the layout holds the values around both rows, one
/// unaligned load across each row's neighbours, blended, with no copy of the rows (the same
/// values, so the same result).
#[inline(always)]
pub(crate) fn unit_run_in<V: Vector>(
    v: V,
    src: &[i16],
    a: usize,
    b: usize,
    o: usize,
    step: f32,
) -> [f32; LANES] {
    assert!(o < LANES);
    let row =
        |at: usize| -> &[i16; LANES] { src[at..at + LANES].try_into().expect("LANES values") };
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx2 {
        if o == 0 {
            let r = row(a);
            // SAFETY: an AVX2 token exists only where the CPU supports AVX2.
            return unsafe { avx2::unit_blend(r, r, 0, step) };
        }
        if b + o >= LANES && a + o + LANES <= src.len() && b + o <= src.len() {
            let lo = src[a + o..a + o + LANES].try_into().expect("LANES values");
            let hi = src[b + o - LANES..b + o].try_into().expect("LANES values");
            // SAFETY: an AVX2 token exists only where the CPU supports AVX2.
            return unsafe { avx2::unit_blend(lo, hi, o, step) };
        }
    }
    // The second row is needed only for o > 0 (it is past the layout's end for the last
    // strip's o = 0).
    let next = if o > 0 { row(b) } else { row(a) };
    unit_run(v, row(a), next, o, step)
}

/// The run of `src` whose lanes `..LANES − o` are `src[a ..]` and whose lanes `LANES − o ..`
/// are `src[b .. b + o]` (`o < LANES`; `b` is not used when `o = 0`).
#[cfg(test)]
#[inline(always)]
pub(crate) fn read_run<V: Vector>(_: V, src: &[f32], a: usize, b: usize, o: usize) -> [f32; LANES] {
    assert!(o < LANES && a + (LANES - o) <= src.len() && (o == 0 || b + o <= src.len()));
    // SAFETY: the assertion above: both parts lie in `src` (the second is empty for `o = 0`),
    // which is borrowed (nobody writes it meanwhile).
    unsafe { read_run_raw::<V>(src.as_ptr(), a, b, o) }
}

/// [`read_run`] through a pointer.
///
/// # Safety
/// `src + a .. src + a + LANES − o` and `src + b .. src + b + o` (empty for `o = 0`, whatever
/// `b`) are readable `f32`s that no other thread writes meanwhile, and `o < LANES`.
#[inline(always)]
pub(super) unsafe fn read_run_raw<V: Vector>(
    src: *const f32,
    a: usize,
    b: usize,
    o: usize,
) -> [f32; LANES] {
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx512 {
        // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F; the caller
        // guarantees the two parts.
        return unsafe { avx512::read_run(src, a, b, o) };
    }
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx2 {
        // SAFETY: an AVX2 token exists only where the CPU supports AVX2; the caller
        // guarantees the two parts.
        return unsafe { avx2::read_run(src, a, b, o) };
    }
    let mut v = [0.0f32; LANES];
    for (l, x) in v.iter_mut().enumerate() {
        // SAFETY: lane `l < LANES − o` is `a + l`, the others `b + l − (LANES − o) < b + o`:
        // inside the parts the caller guarantees.
        *x = unsafe {
            if l < LANES - o {
                *src.add(a + l)
            } else {
                *src.add(b + l - (LANES - o))
            }
        };
    }
    v
}

/// Writes `v` as [`read_run`] reads: lanes `..LANES − o` to `dst[a ..]`, the others to
/// `dst[b .. b + o]`. Only those positions are written.
///
/// # Safety
/// Those positions are writable `f32`s that no other thread accesses meanwhile, and
/// `o < LANES`.
#[inline(always)]
pub(super) unsafe fn write_run_raw<V: Vector>(
    dst: *mut f32,
    a: usize,
    b: usize,
    o: usize,
    v: &[f32; LANES],
) {
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx512 {
        // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F; the caller
        // guarantees the positions.
        unsafe { avx512::write_run(dst, a, b, o, v) };
        return;
    }
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx2 {
        // SAFETY: an AVX2 token exists only where the CPU supports AVX2; the caller
        // guarantees the positions.
        unsafe { avx2::write_run(dst, a, b, o, v) };
        return;
    }
    for (l, &x) in v[..LANES - o].iter().enumerate() {
        // SAFETY: `a + l < a + LANES − o`, a position the caller guarantees.
        unsafe { *dst.add(a + l) = x };
    }
    for (l, &x) in v[LANES - o..].iter().enumerate() {
        // SAFETY: `b + l < b + o`, a position the caller guarantees.
        unsafe { *dst.add(b + l) = x };
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::LANES;
    use std::arch::x86_64::*;

    /// See [`super::lerp_run`]: the two rows as one 32-value table, two permutes.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) fn lerp_run(ra: &[f32; LANES], rb: &[f32; LANES], o: usize, f: f32) -> [f32; LANES] {
        // SAFETY: both arrays hold LANES = 16 values, one unaligned 512-bit load each.
        let (a, b) = unsafe { (_mm512_loadu_ps(ra.as_ptr()), _mm512_loadu_ps(rb.as_ptr())) };
        let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let i = _mm512_add_epi32(iota, _mm512_set1_epi32(o as i32));
        let lo = _mm512_permutex2var_ps(a, i, b);
        let hi = _mm512_permutex2var_ps(a, _mm512_add_epi32(i, _mm512_set1_epi32(1)), b);
        let v = _mm512_add_ps(lo, _mm512_mul_ps(_mm512_sub_ps(hi, lo), _mm512_set1_ps(f)));
        let mut out = [0.0f32; LANES];
        // SAFETY: `out` holds 16 values.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), v) };
        out
    }

    /// See [`super::unit_run`]: both rows widened to `f32`, one permute.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) fn unit_run(
        ra: &[i16; LANES],
        rb: &[i16; LANES],
        o: usize,
        step: f32,
    ) -> [f32; LANES] {
        // SAFETY: both arrays hold LANES = 16 values of 2 bytes, one unaligned 256-bit load
        // each.
        let (a, b) = unsafe {
            (
                _mm256_loadu_si256(ra.as_ptr().cast()),
                _mm256_loadu_si256(rb.as_ptr().cast()),
            )
        };
        let a = _mm512_cvtepi32_ps(_mm512_cvtepi16_epi32(a));
        let b = _mm512_cvtepi32_ps(_mm512_cvtepi16_epi32(b));
        let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let i = _mm512_add_epi32(iota, _mm512_set1_epi32(o as i32));
        let v = _mm512_mul_ps(_mm512_permutex2var_ps(a, i, b), _mm512_set1_ps(step));
        let mut out = [0.0f32; LANES];
        // SAFETY: `out` holds 16 values.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), v) };
        out
    }

    /// The lanes `..LANES − o` (a run starting `o` values into a strip's row).
    #[inline(always)]
    fn head_mask(o: usize) -> __mmask16 {
        (((1u32 << (LANES - o)) - 1) & 0xffff) as __mmask16
    }

    /// See [`super::read_run_raw`]: two masked loads.
    ///
    /// # Safety
    /// As for [`super::read_run_raw`].
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn read_run(src: *const f32, a: usize, b: usize, o: usize) -> [f32; LANES] {
        let head = head_mask(o);
        // SAFETY: a masked load touches only its enabled lanes: lanes `..LANES − o` at
        // `src + a ..`, and lanes `LANES − o ..` at `src + b ..b + o` (the base is moved back
        // by `LANES − o`, with wrapping arithmetic since only the lanes' addresses matter).
        let (x, y) = unsafe {
            (
                _mm512_maskz_loadu_ps(head, src.add(a)),
                _mm512_maskz_loadu_ps(!head, src.wrapping_add(b).wrapping_sub(LANES - o)),
            )
        };
        let mut out = [0.0f32; LANES];
        // SAFETY: `out` holds 16 values.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), _mm512_mask_blend_ps(head, y, x)) };
        out
    }

    /// See [`super::write_run_raw`]: two masked stores.
    ///
    /// # Safety
    /// As for [`super::write_run_raw`].
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn write_run(dst: *mut f32, a: usize, b: usize, o: usize, v: &[f32; LANES]) {
        // SAFETY: `v` holds 16 values.
        let x = unsafe { _mm512_loadu_ps(v.as_ptr()) };
        let head = head_mask(o);
        // SAFETY: a masked store touches only its enabled lanes, `dst + a .. + LANES − o`.
        unsafe { _mm512_mask_storeu_ps(dst.add(a), head, x) };
        if o > 0 {
            // SAFETY: lane `l ≥ LANES − o` goes to `dst + b + l − (LANES − o) < dst + b + o`;
            // the other lanes are masked off (wrapping base, as in `read_run`).
            unsafe { _mm512_mask_storeu_ps(dst.wrapping_add(b).wrapping_sub(LANES - o), !head, x) };
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::LANES;
    use std::arch::x86_64::*;

    /// Eight lanes: a run of `LANES` is two of them.
    const HALF: usize = LANES / 2;

    /// The halves stored as one run.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn store(v: [__m256; 2]) -> [f32; LANES] {
        let mut out = [0.0f32; LANES];
        // SAFETY: `out` holds 16 values, two unaligned 256-bit stores.
        unsafe {
            _mm256_storeu_ps(out.as_mut_ptr(), v[0]);
            _mm256_storeu_ps(out.as_mut_ptr().add(HALF), v[1]);
        }
        out
    }

    /// See [`super::lerp_run_in`]: `lo` and `hi` are the 17 values from `o` of the first row
    /// and up to `o + 1` of the second, with their neighbours in the layout; the run at `o`
    /// takes its lanes `..LANES − o` from `lo`, the run at `o + 1` its lanes `..LANES − 1 − o`
    /// from `lo[1..]`, the rest from `hi` and `hi[1..]`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn lerp_blend(
        lo: &[f32; LANES + 1],
        hi: &[f32; LANES + 1],
        o: usize,
        f: f32,
    ) -> [f32; LANES] {
        let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let (n0, n1) = (
            _mm256_set1_epi32((LANES - o) as i32),
            _mm256_set1_epi32((LANES - o) as i32 - 1),
        );
        let f = _mm256_set1_ps(f);
        store(std::array::from_fn(|h| {
            let lane = _mm256_add_epi32(iota, _mm256_set1_epi32((h * HALF) as i32));
            let (m0, m1) = (
                _mm256_castsi256_ps(_mm256_cmpgt_epi32(n0, lane)),
                _mm256_castsi256_ps(_mm256_cmpgt_epi32(n1, lane)),
            );
            // SAFETY: `h·8 + 1 + 8 ≤ 17`: unaligned 256-bit loads inside both arrays.
            let (l0, l1, h0, h1) = unsafe {
                let (lo, hi) = (lo.as_ptr().add(h * HALF), hi.as_ptr().add(h * HALF));
                (
                    _mm256_loadu_ps(lo),
                    _mm256_loadu_ps(lo.add(1)),
                    _mm256_loadu_ps(hi),
                    _mm256_loadu_ps(hi.add(1)),
                )
            };
            let (w0, w1) = (_mm256_blendv_ps(h0, l0, m0), _mm256_blendv_ps(h1, l1, m1));
            // `w0 + (w1 − w0)·f` with a separate product and sum, as the portable kernel.
            _mm256_add_ps(w0, _mm256_mul_ps(_mm256_sub_ps(w1, w0), f))
        }))
    }

    /// See [`super::unit_run_in`]: lanes `..LANES − o` from `lo` (the first row's values from
    /// `o`), the others from `hi` (the second row's values up to `o`), widened and scaled.
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) fn unit_blend(
        lo: &[i16; LANES],
        hi: &[i16; LANES],
        o: usize,
        step: f32,
    ) -> [f32; LANES] {
        // SAFETY: both arrays hold 16 values of 2 bytes, one unaligned 256-bit load each.
        let (l, h) = unsafe {
            (
                _mm256_loadu_si256(lo.as_ptr().cast()),
                _mm256_loadu_si256(hi.as_ptr().cast()),
            )
        };
        let lane = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let take_lo = _mm256_cmpgt_epi16(_mm256_set1_epi16((LANES - o) as i16), lane);
        let x = _mm256_blendv_epi8(h, l, take_lo);
        let step = _mm256_set1_ps(step);
        let widen = |v: __m128i| _mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_cvtepi16_epi32(v)), step);
        store([
            widen(_mm256_castsi256_si128(x)),
            widen(_mm256_extracti128_si256::<1>(x)),
        ])
    }

    /// Per half, the lanes `..LANES − o` (a run starting `o` values into a strip's row) as
    /// a load/store mask.
    #[inline]
    #[target_feature(enable = "avx2")]
    fn head_masks(o: usize) -> [__m256i; 2] {
        let n = _mm256_set1_epi32((LANES - o) as i32);
        let iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        [0, HALF as i32]
            .map(|h| _mm256_cmpgt_epi32(n, _mm256_add_epi32(iota, _mm256_set1_epi32(h))))
    }

    /// See [`super::read_run_raw`]: two masked loads per half.
    ///
    /// # Safety
    /// As for [`super::read_run_raw`].
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn read_run(src: *const f32, a: usize, b: usize, o: usize) -> [f32; LANES] {
        if o == 0 {
            // SAFETY: with `o = 0` the run is `src + a .. + LANES`, which the caller
            // guarantees; two unaligned 256-bit loads.
            return store(unsafe {
                [
                    _mm256_loadu_ps(src.add(a)),
                    _mm256_loadu_ps(src.add(a + HALF)),
                ]
            });
        }
        let head = head_masks(o);
        let tail = src.wrapping_add(b).wrapping_sub(LANES - o);
        store(std::array::from_fn(|h| {
            let m = head[h];
            let not_m = _mm256_xor_si256(m, _mm256_set1_epi32(-1));
            // SAFETY: a masked load touches only its enabled lanes: lanes `l < LANES − o` at
            // `src + a + l`, the others at `src + b + l − (LANES − o) < src + b + o`, the parts
            // the caller guarantees (the bases are formed with wrapping arithmetic since only
            // the enabled lanes' addresses matter).
            let (x, y) = unsafe {
                (
                    _mm256_maskload_ps(src.wrapping_add(a + h * HALF), m),
                    _mm256_maskload_ps(tail.wrapping_add(h * HALF), not_m),
                )
            };
            _mm256_blendv_ps(y, x, _mm256_castsi256_ps(m))
        }))
    }

    /// See [`super::write_run_raw`]: two masked stores per half.
    ///
    /// # Safety
    /// As for [`super::write_run_raw`].
    #[inline]
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn write_run(dst: *mut f32, a: usize, b: usize, o: usize, v: &[f32; LANES]) {
        if o == 0 {
            // SAFETY: with `o = 0` the run is `dst + a .. + LANES`, positions the caller
            // guarantees; `v` holds 16 values.
            unsafe {
                _mm256_storeu_ps(dst.add(a), _mm256_loadu_ps(v.as_ptr()));
                _mm256_storeu_ps(dst.add(a + HALF), _mm256_loadu_ps(v.as_ptr().add(HALF)));
            }
            return;
        }
        let head = head_masks(o);
        let tail = dst.wrapping_add(b).wrapping_sub(LANES - o);
        for (h, &m) in head.iter().enumerate() {
            // SAFETY: `v` holds 16 values; half `h` is 8 of them.
            let x = unsafe { _mm256_loadu_ps(v.as_ptr().add(h * HALF)) };
            // SAFETY: a masked store touches only its enabled lanes, `dst + a .. + LANES − o`
            // and `dst + b .. + o`, the positions the caller guarantees (wrapping bases, as
            // in `read_run`).
            unsafe {
                _mm256_maskstore_ps(dst.wrapping_add(a + h * HALF), m, x);
                let not_m = _mm256_xor_si256(m, _mm256_set1_epi32(-1));
                _mm256_maskstore_ps(tail.wrapping_add(h * HALF), not_m, x);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Isa, Kernel};

    /// [`lerp_run`] and [`unit_run`] of two fixed rows at every offset, at one level.
    struct TwoRows;

    impl Kernel for TwoRows {
        type Output = Vec<[f32; LANES]>;

        fn run<V: Vector>(self, v: V) -> Self::Output {
            let a: [f32; LANES] = std::array::from_fn(|l| (l * l) as f32 * 0.37 - 3.0);
            let b: [f32; LANES] = std::array::from_fn(|l| 50.0 - (l as f32) * 1.3);
            let ia: [i16; LANES] = std::array::from_fn(|l| (l as i16 - 7) * 2003);
            let ib: [i16; LANES] =
                std::array::from_fn(|l| (i32::from(i16::MIN) + l as i32 * 4001) as i16);
            (0..LANES)
                .flat_map(|o| [lerp_run(v, &a, &b, o, 0.3), unit_run(v, &ia, &ib, o, 0.5)])
                .collect()
        }
    }

    #[test]
    fn two_row_runs_match_the_portable_code_at_every_offset() {
        let want = Isa::new(SimdLevel::Scalar).run(TwoRows);
        for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
            assert_eq!(Isa::new(level).run(TwoRows), want, "{level}");
        }
    }
}
