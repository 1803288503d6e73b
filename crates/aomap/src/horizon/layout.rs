//! The memory layout the sweeps of one direction family read and write.
//!
//! The lines of a direction advance one sample per *major* index `m` (a row for steep
//! directions, a column for shallow ones) and a group of [`LANES`] neighbouring lines reads, at
//! every sample, a short run of neighbouring *minor* indices. In a plain row-major plane those
//! runs are one row apart: for a 1024-wide image every sample of a group lands on another
//! 4 KiB page and in the same few cache sets, and the sweep waits on the memory system
//! rather than computing.
//!
//! So the plane is stored in *strips* of [`LANES`] minor indices: strip `a` holds, for every
//! major index in order, the `LANES` values of minor indices `a·LANES ..= a·LANES + LANES − 1`:
//!
//! ```text
//! index(m, i) = ⌊i / LANES⌋ · (M · LANES) + m · LANES + (i mod LANES)
//! ```
//!
//! A group walks down one or two strips sequentially (the lines' shear moves it from one strip
//! to the next only gradually), which the hardware prefetchers follow and which keeps the
//! number of pages touched small. Minor indices past `N` (the last strip's padding) hold a
//! neutral value and are never a texel.
//!
//! The layout of steep directions has the image's rows as major index, that of shallow ones its
//! columns. Per-texel work that does not care about order (the visibility integral) runs over
//! the layout directly, padding included; the results are added back to the image at the end.

use super::memory::zeroed;
use super::sweep::LANES;

/// Sizes of one strip layout.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Strips {
    /// Number of major indices `M`.
    pub major: usize,
    /// Number of minor indices `N` (before padding).
    pub minor: usize,
}

impl Strips {
    /// Values per strip.
    #[inline(always)]
    pub fn strip_len(self) -> usize {
        self.major * LANES
    }

    /// Values in the whole layout, padding included.
    pub fn len(self) -> usize {
        self.minor.div_ceil(LANES) * self.strip_len()
    }

    /// The position of major index `m`, minor index `i`.
    #[inline(always)]
    pub fn index(self, m: usize, i: usize) -> usize {
        (i / LANES) * self.strip_len() + m * LANES + i % LANES
    }

    /// The layout of a `w × h` image for steep directions (major = rows) or shallow ones
    /// (major = columns).
    pub fn of_image(w: usize, h: usize, shallow: bool) -> Self {
        if shallow {
            Self { major: w, minor: h }
        } else {
            Self { major: h, minor: w }
        }
    }
}

/// The `K` row-major `w × h` planes `src` in the strip layout of steep (`shallow = false`) or
/// shallow directions, every run of `LANES` texels' values (`run[k][lane]`, plane `k`) passed
/// through `f` on the way (which may change them in place), the padding filled with `pad`.
/// The strips are built in parallel.
pub(crate) fn to_strips<const K: usize>(
    src: [&[f32]; K],
    w: usize,
    h: usize,
    shallow: bool,
    pad: [f32; K],
    f: impl Fn(&mut [[f32; LANES]; K]) + Sync,
) -> [Vec<f32>; K] {
    use rayon::prelude::*;
    let s = Strips::of_image(w, h, shallow);
    assert!(src.iter().all(|p| p.len() == w * h));
    let mut dst: [Vec<f32>; K] = std::array::from_fn(|_| zeroed(s.len()));
    let mut chunks = dst.each_mut().map(|d| d.chunks_exact_mut(s.strip_len()));
    let strips: Vec<[&mut [f32]; K]> = (0..s.len() / s.strip_len())
        .map(|_| {
            chunks
                .each_mut()
                .map(|c| c.next().expect("one chunk per strip"))
        })
        .collect();
    // Row-major index of major index m, minor index i.
    let (major_stride, minor_stride) = if shallow { (1, w) } else { (w, 1) };
    strips.into_par_iter().enumerate().for_each(|(a, strip)| {
        let first = a * LANES;
        let valid = (s.minor - first).min(LANES);
        let mut run = [[0.0f32; LANES]; K];
        for m in 0..s.major {
            let base = m * major_stride + first * minor_stride;
            for k in 0..K {
                for o in 0..valid {
                    run[k][o] = src[k][base + o * minor_stride];
                }
            }
            f(&mut run);
            for k in 0..K {
                run[k][valid..].fill(pad[k]);
                strip[k][m * LANES..(m + 1) * LANES].copy_from_slice(&run[k]);
            }
        }
    });
    dst
}

/// One plane in the strip layout, unchanged (see [`to_strips`]).
pub(crate) fn plane_to_strips(
    src: &[f32],
    w: usize,
    h: usize,
    shallow: bool,
    pad: f32,
) -> Vec<f32> {
    let [p] = to_strips([src], w, h, shallow, [pad], |_| {});
    p
}

/// The `w × h` row-major plane `f(Σ parts)`: the sum, texel by texel, of strip-layout planes
/// (each with its `shallow` flag, see [`to_strips`]) mapped through `f`. Built in parallel.
pub(crate) fn from_strips(
    parts: &[(&[f32], bool)],
    w: usize,
    h: usize,
    f: impl Fn(f32) -> f32 + Sync,
) -> Vec<f32> {
    use rayon::prelude::*;
    let layouts: Vec<(&[f32], Strips, bool)> = parts
        .iter()
        .map(|&(p, shallow)| {
            let s = Strips::of_image(w, h, shallow);
            assert_eq!(p.len(), s.len());
            (p, s, shallow)
        })
        .collect();
    let mut out = zeroed(w * h);
    // Bands of LANES rows: a shallow layout's strip is read once per band.
    out.par_chunks_mut(w * LANES)
        .enumerate()
        .for_each(|(band, rows)| {
            for (o, row) in rows.chunks_exact_mut(w).enumerate() {
                let y = band * LANES + o;
                for (x, d) in row.iter_mut().enumerate() {
                    let mut sum = 0.0;
                    for &(p, s, shallow) in &layouts {
                        let (m, i) = if shallow { (x, y) } else { (y, x) };
                        sum += p[s.index(m, i)];
                    }
                    *d = f(sum);
                }
            }
        });
    out
}

/// `LANES` values linearly interpolated along the minor axis at major index `m`:
/// `v[l] = h(i0 + l) + (h(i0 + l + 1) − h(i0 + l))·f`, for `i0 + LANES < N` (so the run lies
/// in strip `⌊i0/LANES⌋` and the next). `VECTOR`: use AVX-512 (the caller runs with it
/// enabled); the arithmetic is the same, so the result is too.
#[inline(always)]
pub(crate) fn lerp_run<const VECTOR: bool>(
    heights: &[f32],
    s: Strips,
    m: usize,
    i0: usize,
    f: f32,
) -> [f32; LANES] {
    let o = i0 % LANES;
    let a = s.index(m, i0 - o);
    let b = a + s.strip_len();
    let (ra, rb) = (&heights[a..a + LANES], &heights[b..b + LANES]);
    #[cfg(target_arch = "x86_64")]
    if VECTOR {
        // SAFETY: the caller has AVX-512F enabled; both runs are LANES values long.
        return unsafe { avx512::lerp_run(ra, rb, o, f) };
    }
    let mut run = [0.0f32; 2 * LANES];
    run[..LANES].copy_from_slice(ra);
    run[LANES..].copy_from_slice(rb);
    let r = &run[o..o + LANES + 1];
    let mut v = [0.0f32; LANES];
    for l in 0..LANES {
        v[l] = r[l] + (r[l + 1] - r[l]) * f;
    }
    v
}

/// Writes `v` to the `LANES` consecutive minor indices `first ..` at major index `m` of the
/// layout behind `dst` (`first + LANES ≤ N`): the end of one strip's run and the start of the
/// next's. Only those positions are written.
///
/// # Safety
/// `dst` points to a layout of sizes `s`, and no other thread accesses these positions.
#[inline(always)]
pub(crate) unsafe fn write_run<const VECTOR: bool>(
    dst: *mut f32,
    s: Strips,
    m: usize,
    first: usize,
    v: &[f32; LANES],
) {
    let o = first % LANES;
    let a = s.index(m, first);
    #[cfg(target_arch = "x86_64")]
    if VECTOR {
        avx512::write_run(dst, a, a - o + s.strip_len(), o, v);
        return;
    }
    for (l, &x) in v[..LANES - o].iter().enumerate() {
        *dst.add(a + l) = x;
    }
    let b = a - o + s.strip_len();
    for (l, &x) in v[LANES - o..].iter().enumerate() {
        *dst.add(b + l) = x;
    }
}

/// The `LANES` values at minor indices `first ..` (`first + LANES ≤ N`) of major index `m`
/// of the layout behind `src`. Only those positions are read.
///
/// # Safety
/// `src` points to a layout of sizes `s`, and no other thread writes these positions.
#[inline(always)]
pub(crate) unsafe fn read_run<const VECTOR: bool>(
    src: *const f32,
    s: Strips,
    m: usize,
    first: usize,
) -> [f32; LANES] {
    let o = first % LANES;
    let a = s.index(m, first);
    let b = a - o + s.strip_len();
    #[cfg(target_arch = "x86_64")]
    if VECTOR {
        return avx512::read_run(src, a, b, o);
    }
    let mut v = [0.0f32; LANES];
    for (l, x) in v.iter_mut().enumerate() {
        *x = if l < LANES - o {
            *src.add(a + l)
        } else {
            *src.add(b + l - (LANES - o))
        };
    }
    v
}

/// Adds `v` to the `LANES` values at minor indices `first ..` of major index `m` (see
/// [`write_run`]).
///
/// # Safety
/// As for [`write_run`].
#[inline(always)]
pub(crate) unsafe fn add_run<const VECTOR: bool>(
    dst: *mut f32,
    s: Strips,
    m: usize,
    first: usize,
    v: &[f32; LANES],
) {
    let old = read_run::<VECTOR>(dst, s, m, first);
    let mut sum = old;
    for (s, x) in sum.iter_mut().zip(v) {
        *s += x;
    }
    write_run::<VECTOR>(dst, s, m, first, &sum);
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::LANES;
    use std::arch::x86_64::*;

    /// See [`super::lerp_run`]: the two runs as one 32-value table, two permutes.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn lerp_run(ra: &[f32], rb: &[f32], o: usize, f: f32) -> [f32; LANES] {
        let (a, b) = (_mm512_loadu_ps(ra.as_ptr()), _mm512_loadu_ps(rb.as_ptr()));
        let iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let i = _mm512_add_epi32(iota, _mm512_set1_epi32(o as i32));
        let lo = _mm512_permutex2var_ps(a, i, b);
        let hi = _mm512_permutex2var_ps(a, _mm512_add_epi32(i, _mm512_set1_epi32(1)), b);
        let v = _mm512_add_ps(lo, _mm512_mul_ps(_mm512_sub_ps(hi, lo), _mm512_set1_ps(f)));
        let mut out = [0.0f32; LANES];
        _mm512_storeu_ps(out.as_mut_ptr(), v);
        out
    }

    /// The lanes `..LANES − o` (a run starting `o` values into a strip's row).
    #[inline(always)]
    fn head_mask(o: usize) -> __mmask16 {
        (((1u32 << (LANES - o)) - 1) & 0xffff) as __mmask16
    }

    /// See [`super::read_run`]: two masked loads.
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn read_run(src: *const f32, a: usize, b: usize, o: usize) -> [f32; LANES] {
        let head = head_mask(o);
        let x = _mm512_maskz_loadu_ps(head, src.add(a));
        let y = _mm512_maskz_loadu_ps(!head, src.wrapping_add(b).wrapping_sub(LANES - o));
        let mut out = [0.0f32; LANES];
        _mm512_storeu_ps(out.as_mut_ptr(), _mm512_mask_blend_ps(head, y, x));
        out
    }

    /// See [`super::write_run`]: two masked stores (`a`: lanes `..LANES − o`, `b`: the rest).
    #[inline]
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn write_run(dst: *mut f32, a: usize, b: usize, o: usize, v: &[f32; LANES]) {
        let x = _mm512_loadu_ps(v.as_ptr());
        let head = head_mask(o);
        _mm512_mask_storeu_ps(dst.add(a), head, x);
        if o > 0 {
            // Lane l ≥ LANES − o goes to b + l − (LANES − o).
            _mm512_mask_storeu_ps(dst.add(b).wrapping_sub(LANES - o), !head, x);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn vector_paths(
        l: &[f32],
        s: Strips,
        m: usize,
        i0: usize,
        written: &[f32],
    ) -> ([f32; LANES], Vec<f32>, [f32; LANES], Vec<f32>) {
        let v = lerp_run::<true>(l, s, m, i0, 0.25);
        let mut out = vec![0.0; s.len()];
        write_run::<true>(out.as_mut_ptr(), s, m, i0, &v);
        let read = read_run::<true>(l.as_ptr(), s, m, i0);
        let mut twice = written.to_vec();
        add_run::<true>(twice.as_mut_ptr(), s, m, i0, &v);
        (v, out, read, twice)
    }

    #[test]
    fn strips_round_trip_and_index() {
        for (w, h) in [(1usize, 1usize), (17, 3), (5, 40), (33, 35)] {
            let src: Vec<f32> = (0..w * h).map(|i| i as f32 + 1.0).collect();
            for shallow in [false, true] {
                let s = Strips::of_image(w, h, shallow);
                let l = plane_to_strips(&src, w, h, shallow, 0.0);
                assert_eq!(l.len(), s.len());
                for y in 0..h {
                    for x in 0..w {
                        let (m, i) = if shallow { (x, y) } else { (y, x) };
                        assert_eq!(l[s.index(m, i)], src[y * w + x]);
                    }
                }
                // Padding only where no texel is.
                assert_eq!(l.iter().filter(|&&v| v == 0.0).count(), s.len() - w * h);
                // Several planes through a per-run map; the padding is not mapped.
                let neg: Vec<f32> = src.iter().map(|v| -v).collect();
                let [p, q] = to_strips([&src, &neg], w, h, shallow, [0.0, 7.0], |[a, b]| {
                    for l in 0..LANES {
                        (a[l], b[l]) = (a[l] - b[l], 3.0 * b[l]);
                    }
                });
                for i in 0..s.len() {
                    let pad = l[i] == 0.0;
                    assert_eq!(p[i], if pad { 0.0 } else { 2.0 * l[i] });
                    assert_eq!(q[i], if pad { 7.0 } else { -3.0 * l[i] });
                }
                // Runs of LANES neighbours, read and written through both code paths.
                for m in 0..s.major {
                    for i0 in 0..s.minor.saturating_sub(LANES) {
                        let portable = lerp_run::<false>(&l, s, m, i0, 0.25);
                        let mut out = vec![0.0; s.len()];
                        unsafe { write_run::<false>(out.as_mut_ptr(), s, m, i0, &portable) };
                        for k in 0..LANES {
                            let (p, q) = (l[s.index(m, i0 + k)], l[s.index(m, i0 + k + 1)]);
                            assert_eq!(portable[k], p + (q - p) * 0.25);
                            assert_eq!(out[s.index(m, i0 + k)], portable[k]);
                        }
                        assert_eq!(out.iter().filter(|&&v| v != 0.0).count(), LANES);
                        let read = unsafe { read_run::<false>(l.as_ptr(), s, m, i0) };
                        let mut twice = out.clone();
                        unsafe { add_run::<false>(twice.as_mut_ptr(), s, m, i0, &portable) };
                        for k in 0..LANES {
                            assert_eq!(read[k], l[s.index(m, i0 + k)]);
                            assert_eq!(twice[s.index(m, i0 + k)], 2.0 * portable[k]);
                        }
                        #[cfg(target_arch = "x86_64")]
                        if std::arch::is_x86_feature_detected!("avx512f") {
                            // SAFETY: AVX-512F is available.
                            let (v, out2, read2, twice2) =
                                unsafe { vector_paths(&l, s, m, i0, &out) };
                            assert_eq!(v, portable);
                            assert_eq!(out2, out);
                            assert_eq!(read2, read);
                            assert_eq!(twice2, twice);
                        }
                    }
                }
                let back = from_strips(&[(&l, shallow), (&l, shallow)], w, h, |v| v + 0.5);
                assert!(back.iter().zip(&src).all(|(b, s)| *b == 2.0 * s + 0.5));
            }
        }
    }
}
