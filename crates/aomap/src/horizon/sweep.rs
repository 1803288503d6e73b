//! The convex-hull sweep along a group of [`LANES`] lines at once.
//!
//! Timonen & Westerholm, "Scalable Height Field Self-Shadowing" (Eurographics 2010): walking a
//! line of samples `z_0, z_1, …` (unit spacing in sample index, `step` texels apart), the
//! horizon of sample `i` — the earlier sample `j < i` of largest elevation slope
//! `(z_j − z_i) / ((i − j)·step)` — is a vertex of the upper convex hull of the samples behind.
//! The hull is kept as a linked stack: `hor[i]` is the horizon of sample `i`, and the chain
//! `i → hor[i] → hor[hor[i]] → …` is the upper hull of the samples `0..=i` seen from the right.
//! For a new sample `i` the walk starts at `j = i − 1` (always a hull vertex) and moves on to
//! `k = hor[j]` while `k` is seen at a strictly larger slope than `j`:
//!
//! ```text
//! pop j  ⇔  (z_k − z_i)·(i − j) > (z_j − z_i)·(i − k)
//! ```
//!
//! (the cross-multiplied slope comparison, both distances positive; equivalently `j` lies below
//! the segment from `k` to `i`, so it is not on the hull of the samples up to `i`). Along a hull
//! the slopes seen from `i` rise up to the tangent vertex and fall after it, so the first vertex
//! that does not pop is the horizon. Every sample is pushed once and skipped over at most once
//! per later walk that ends beyond it, and a skipped vertex never returns to the chain, so the
//! sweep is linear in the line length.
//!
//! Sample 0 of every lane is a sentinel far below every height ([`SENTINEL`]) whose horizon is
//! itself: the walk stops there (the comparison is an equality), and a sample whose horizon is
//! the sentinel has nothing behind it.
//!
//! The vector kernel runs the eight lanes in the eight slots of an AVX2 register. The two hull
//! vertices the next walk starts from (`i − 1` and its horizon) are the previous step's sample
//! and result, so they stay in registers; only walks that pop read the chain, with one gather of
//! `hor` and one of the horizon height `hz` (stored next to `hor` so the two gathers do not
//! depend on each other). The loop over pops runs until no lane pops. It performs exactly the
//! arithmetic of the scalar kernel, in the same order, so both give bit-identical results.

/// Lines swept together.
pub(crate) const LANES: usize = 8;

/// The height of the sentinel sample in front of every line, and of samples that must never
/// occlude (outside a clamped image).
pub(crate) const SENTINEL: f32 = -1.0e30;

/// The slope written where no sample occludes: a horizon 10⁻⁴ rad above the nadir, below every
/// hemisphere the visibility integral clamps to.
pub(crate) const NO_HORIZON: f32 = -1.0e4;

/// Geometry shared by all lanes of one sweep.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SweepSpec {
    /// Horizontal distance between consecutive samples, texels.
    pub step: f32,
    /// Largest sample offset `i − j` an occluder may have (`⌊R / step⌋`; `usize::MAX`: no
    /// limit). Where the hull's horizon is farther, the samples inside the window are scanned.
    pub window: usize,
    /// The first `skip` samples warm the hull up and produce no output.
    pub skip: usize,
}

/// Sweeps `z` (sample-major, `LANES` values per sample, sample 0 the sentinel) and writes, for
/// every sample `i > spec.skip`, the horizon slope `max over j of (z_j − z_i) / ((i − j)·step)`
/// over the samples `i − window ≤ j < i`, clamped to `±|NO_HORIZON|`, at
/// `out[(i − 1 − skip)·LANES + lane]`.
///
/// The hull gives the maximum over all `j < i`; when that horizon is inside the window it is
/// also the maximum over the window. Only where it is farther are the window's samples scanned
/// (one vector load, subtraction, division and maximum per offset, all lanes at once).
///
/// `hor` and `hz` are scratch of at least `z.len()` entries.
pub(crate) fn sweep(z: &[f32], spec: SweepSpec, hor: &mut [i32], hz: &mut [f32], out: &mut [f32]) {
    let samples = z.len() / LANES - 1;
    assert!(z.len() == (samples + 1) * LANES && samples < (1 << 24));
    assert!(hor.len() >= z.len() && hz.len() >= z.len());
    assert!(out.len() >= samples.saturating_sub(spec.skip) * LANES);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available; the sizes were checked above.
            unsafe { avx2::sweep(z, spec, hor, hz, out) };
            return;
        }
    }
    sweep_scalar(z, spec, hor, hz, out);
}

/// The output slope of sample `i` (height `zi`) of lane `l` whose hull horizon is `j`.
#[inline(always)]
fn horizon_slope(
    z: &[f32],
    l: usize,
    i: usize,
    zi: f32,
    j: usize,
    zj: f32,
    spec: SweepSpec,
) -> f32 {
    let t = if i - j > spec.window {
        let mut best = f32::NEG_INFINITY;
        for o in 1..=spec.window.min(i) {
            best = best.max((z[(i - o) * LANES + l] - zi) / (o as f32 * spec.step));
        }
        best
    } else {
        (zj - zi) / ((i as f32 - j as f32) * spec.step)
    };
    t.clamp(NO_HORIZON, -NO_HORIZON)
}

/// The portable kernel, one lane after the other.
pub(crate) fn sweep_scalar(
    z: &[f32],
    spec: SweepSpec,
    hor: &mut [i32],
    hz: &mut [f32],
    out: &mut [f32],
) {
    let samples = z.len() / LANES - 1;
    for l in 0..LANES {
        hor[l] = 0;
        hz[l] = z[l];
        for i in 1..=samples {
            let zi = z[i * LANES + l];
            let fi = i as f32;
            let mut j = i - 1;
            let mut zj = z[j * LANES + l];
            let mut k = hor[j * LANES + l] as usize;
            let mut zk = hz[j * LANES + l];
            while (zk - zi) * (fi - j as f32) > (zj - zi) * (fi - k as f32) {
                j = k;
                zj = zk;
                k = hor[j * LANES + l] as usize;
                zk = hz[j * LANES + l];
            }
            hor[i * LANES + l] = j as i32;
            hz[i * LANES + l] = zj;
            if i > spec.skip {
                out[(i - 1 - spec.skip) * LANES + l] = horizon_slope(z, l, i, zi, j, zj, spec);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{SweepSpec, LANES, NO_HORIZON};
    use std::arch::x86_64::*;

    /// See [`super::sweep`]; the caller checked the sizes and that AVX2 is available.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sweep(
        z: &[f32],
        spec: SweepSpec,
        hor: &mut [i32],
        hz: &mut [f32],
        out: &mut [f32],
    ) {
        let samples = z.len() / LANES - 1;
        let zp = z.as_ptr();
        let horp = hor.as_mut_ptr();
        let hzp = hz.as_mut_ptr();
        let outp = out.as_mut_ptr();
        let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
        let step = _mm256_set1_ps(spec.step);
        let window = _mm256_set1_epi32(spec.window.min(1 << 24) as i32);
        let lo = _mm256_set1_ps(NO_HORIZON);
        let hi = _mm256_set1_ps(-NO_HORIZON);

        // Sample 0: the sentinel, its own horizon.
        let mut prev_z = _mm256_loadu_ps(zp);
        let mut prev_hor = _mm256_setzero_si256();
        let mut prev_hz = prev_z;
        _mm256_storeu_si256(horp as *mut __m256i, prev_hor);
        _mm256_storeu_ps(hzp, prev_hz);

        for i in 1..=samples {
            let zi = _mm256_loadu_ps(zp.add(i * LANES));
            let fi = _mm256_set1_ps(i as f32);
            let mut j = _mm256_set1_epi32((i - 1) as i32);
            let mut fj = _mm256_set1_ps((i - 1) as f32);
            let mut zj = prev_z;
            let mut k = prev_hor;
            let mut zk = prev_hz;
            loop {
                let fk = _mm256_cvtepi32_ps(k);
                let lhs = _mm256_mul_ps(_mm256_sub_ps(zk, zi), _mm256_sub_ps(fi, fj));
                let rhs = _mm256_mul_ps(_mm256_sub_ps(zj, zi), _mm256_sub_ps(fi, fk));
                let pop = _mm256_cmp_ps::<_CMP_GT_OQ>(lhs, rhs);
                if _mm256_movemask_ps(pop) == 0 {
                    break;
                }
                let popi = _mm256_castps_si256(pop);
                j = _mm256_blendv_epi8(j, k, popi);
                fj = _mm256_blendv_ps(fj, fk, pop);
                zj = _mm256_blendv_ps(zj, zk, pop);
                let idx = _mm256_add_epi32(_mm256_slli_epi32::<3>(j), lane);
                k = _mm256_mask_i32gather_epi32::<4>(k, horp as *const i32, idx, popi);
                zk = _mm256_mask_i32gather_ps::<4>(zk, hzp as *const f32, idx, pop);
            }
            _mm256_storeu_si256(horp.add(i * LANES) as *mut __m256i, j);
            _mm256_storeu_ps(hzp.add(i * LANES), zj);
            prev_z = zi;
            prev_hor = j;
            prev_hz = zj;
            if i > spec.skip {
                let dz = _mm256_sub_ps(zj, zi);
                let d = _mm256_mul_ps(_mm256_sub_ps(fi, fj), step);
                let mut t = _mm256_div_ps(dz, d);
                let offset = _mm256_sub_epi32(_mm256_set1_epi32(i as i32), j);
                let far = _mm256_cmpgt_epi32(offset, window);
                if _mm256_movemask_epi8(far) != 0 {
                    let mut best = _mm256_set1_ps(f32::NEG_INFINITY);
                    for o in 1..=spec.window.min(i) {
                        let zo = _mm256_loadu_ps(zp.add((i - o) * LANES));
                        let s = _mm256_div_ps(
                            _mm256_sub_ps(zo, zi),
                            _mm256_set1_ps(o as f32 * spec.step),
                        );
                        best = _mm256_max_ps(best, s);
                    }
                    t = _mm256_blendv_ps(t, best, _mm256_castsi256_ps(far));
                }
                let t = _mm256_min_ps(_mm256_max_ps(t, lo), hi);
                _mm256_storeu_ps(outp.add((i - 1 - spec.skip) * LANES), t);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32) / (1u64 << 24) as f32
    }

    #[test]
    fn vector_and_scalar_kernels_agree_bit_for_bit() {
        let mut seed = 7;
        for &(n, skip, window) in &[
            (1usize, 0usize, usize::MAX),
            (300, 40, usize::MAX),
            (257, 0, 9),
        ] {
            let mut z = vec![SENTINEL; (n + 1) * LANES];
            for v in &mut z[LANES..] {
                *v = lcg(&mut seed) * 20.0;
            }
            let spec = SweepSpec {
                step: 1.25,
                window,
                skip,
            };
            let mut hor = vec![0; z.len()];
            let mut hz = vec![0.0; z.len()];
            let mut a = vec![0.0; (n - skip.min(n)) * LANES];
            let mut b = a.clone();
            sweep(&z, spec, &mut hor, &mut hz, &mut a);
            sweep_scalar(&z, spec, &mut hor, &mut hz, &mut b);
            assert_eq!(
                a.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                b.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
        }
    }
}
