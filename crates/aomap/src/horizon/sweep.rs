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
//! ## Kernels
//! The sixteen lanes of a group are sixteen neighbouring lines, so the sixteen samples of one
//! step are one contiguous run of memory (one cache line of heights, one of output). Three
//! kernels perform exactly the same arithmetic in the same order and give bit-identical
//! results:
//!
//! * AVX-512: the sixteen lanes in one register, comparisons into a mask register; several groups
//!   can be swept in one loop ([`sweep_many`]) so that one's dependent loads overlap the
//!   other's.
//! * AVX2: two independent halves of eight lanes, interleaved in one loop so that the latency of
//!   one half's dependent loads overlaps the other's work.
//! * scalar: one lane after the other (the reference, and the fallback).
//!
//! In the vector kernels the two hull vertices the next walk starts from (`i − 1` and its
//! horizon) are the previous step's sample and result, so they stay in registers; only walks
//! that pop read the chain, with one gather of `hor` and one of the horizon height `hz` (stored
//! next to `hor` so the two gathers do not depend on each other). The loop over pops runs until
//! no lane pops.
//!
//! ## Radius
//! With a finite window of `W` samples the output of sample `i` is the largest slope over
//! `i − W ≤ j < i`. The hull's horizon is the largest over all `j < i`; when it lies inside the
//! window it is the answer, and only where it lies farther are the `W` samples of the window
//! scanned (one load, subtraction, multiplication by the precomputed `1/(o·step)` and maximum
//! per offset `o`, all lanes at once).

/// Lines swept together.
pub(crate) const LANES: usize = 16;

/// The height of the sentinel sample in front of every line, and of samples that must never
/// occlude (outside a clamped image).
pub(crate) const SENTINEL: f32 = -1.0e30;

/// The slope written where no sample occludes: a horizon 10⁻⁴ rad above the nadir, below every
/// hemisphere the visibility integral clamps to.
pub(crate) const NO_HORIZON: f32 = -1.0e4;

/// Geometry shared by all lanes of one sweep.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SweepSpec<'a> {
    /// Horizontal distance between consecutive samples, texels.
    pub step: f32,
    /// `inv_dist[o] = 1 / (o·step)` for the offsets `1 ..= W` of a finite window of `W`
    /// samples; empty when the window is unlimited.
    pub inv_dist: &'a [f32],
    /// The first `skip` samples warm the hull up and produce no output.
    pub skip: usize,
}

impl SweepSpec<'_> {
    /// The window `W` in samples (`usize::MAX`: unlimited).
    fn window(&self) -> usize {
        if self.inv_dist.is_empty() {
            usize::MAX
        } else {
            self.inv_dist.len() - 1
        }
    }
}

/// `1 / (o·step)` for `o = 0 ..= window` (entry 0 unused), or nothing for an unlimited window.
pub(crate) fn inverse_distances(step: f32, window: usize) -> Vec<f32> {
    if window == usize::MAX {
        return Vec::new();
    }
    (0..=window)
        .map(|o| if o == 0 { 0.0 } else { 1.0 / (o as f32 * step) })
        .collect()
}

/// Sweeps `z` (sample-major, `LANES` values per sample, sample 0 the sentinel) and writes, for
/// every sample `i > spec.skip`, the horizon slope `max over j of (z_j − z_i) / ((i − j)·step)`
/// over the samples `i − W ≤ j < i` (all `j < i` for an unlimited window), clamped to
/// `±|NO_HORIZON|`, at `out[(i − 1 − skip)·LANES + lane]`.
///
/// `hor` and `hz` are scratch of at least `z.len()` entries.
pub(crate) fn sweep(z: &[f32], spec: SweepSpec, hor: &mut [i32], hz: &mut [f32], out: &mut [f32]) {
    check(z, &spec, hor, hz, out);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F is available; the sizes were checked above.
            unsafe { avx512::sweep(z, spec, hor, hz, out) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available; the sizes were checked above.
            unsafe { avx2::sweep(z, spec, hor, hz, out) };
            return;
        }
    }
    sweep_scalar(z, spec, hor, hz, out);
}

/// The buffers of one group's sweep (see [`sweep`]).
pub(crate) struct SweepBuffers<'a> {
    pub z: &'a [f32],
    pub hor: &'a mut [i32],
    pub hz: &'a mut [f32],
    pub out: &'a mut [f32],
}

/// [`sweep`] of `P` groups of the same length at once (the same results; on AVX-512 the
/// groups' walks overlap each other's waits).
pub(crate) fn sweep_many<const P: usize>(groups: [SweepBuffers; P], spec: SweepSpec) {
    for g in &groups {
        assert_eq!(g.z.len(), groups[0].z.len());
        check(g.z, &spec, g.hor, g.hz, g.out);
    }
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F is available; the sizes were checked above.
            unsafe { avx512::sweep_many(groups, spec) };
            return;
        }
    }
    for g in groups {
        sweep(g.z, spec, g.hor, g.hz, g.out);
    }
}

/// The size checks every kernel relies on.
fn check(z: &[f32], spec: &SweepSpec, hor: &[i32], hz: &[f32], out: &[f32]) {
    let samples = z.len() / LANES - 1;
    assert!(z.len() == (samples + 1) * LANES && samples < (1 << 24));
    assert!(hor.len() >= z.len() && hz.len() >= z.len());
    assert!(out.len() >= samples.saturating_sub(spec.skip) * LANES);
    assert!(spec.window() == usize::MAX || spec.window() < (1 << 24));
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
    let t = if i - j > spec.window() {
        let mut best = f32::NEG_INFINITY;
        for o in 1..=spec.window().min(i) {
            best = best.max((z[(i - o) * LANES + l] - zi) * spec.inv_dist[o]);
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
    check(z, &spec, hor, hz, out);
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
mod avx512 {
    use super::{SweepBuffers, SweepSpec, LANES, NO_HORIZON};
    use std::arch::x86_64::*;

    /// See [`super::sweep`]; the caller checked the sizes and that AVX-512F is available.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sweep(
        z: &[f32],
        spec: SweepSpec,
        hor: &mut [i32],
        hz: &mut [f32],
        out: &mut [f32],
    ) {
        sweep_chains::<1>(
            [z],
            spec,
            [hor.as_mut_ptr()],
            [hz.as_mut_ptr()],
            [out.as_mut_ptr()],
        );
    }

    /// See [`super::sweep_many`]; the caller checked the sizes and that AVX-512F is available.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sweep_many<const P: usize>(groups: [SweepBuffers; P], spec: SweepSpec) {
        let z = groups.each_ref().map(|g| g.z);
        let mut groups = groups;
        let hor = groups.each_mut().map(|g| g.hor.as_mut_ptr());
        let hz = groups.each_mut().map(|g| g.hz.as_mut_ptr());
        let out = groups.each_mut().map(|g| g.out.as_mut_ptr());
        sweep_chains::<P>(z, spec, hor, hz, out);
    }

    /// `P` independent groups of the same length swept in one loop: the walk of each sample
    /// waits on dependent loads, and the groups' walks overlap those waits.
    /// The scratch and output pointers belong to buffers whose sizes the caller checked.
    #[inline(always)]
    unsafe fn sweep_chains<const P: usize>(
        z: [&[f32]; P],
        spec: SweepSpec,
        horp: [*mut i32; P],
        hzp: [*mut f32; P],
        outp: [*mut f32; P],
    ) {
        let samples = z[0].len() / LANES - 1;
        let window = spec.window();
        let zp = z.map(|z| z.as_ptr());
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let step = _mm512_set1_ps(spec.step);
        let window_v = _mm512_set1_epi32(window.min(1 << 24) as i32);
        let lo = _mm512_set1_ps(NO_HORIZON);
        let hi = _mm512_set1_ps(-NO_HORIZON);

        // Sample 0: the sentinel, its own horizon.
        let mut prev_z = zp.map(|zp| _mm512_loadu_ps(zp));
        let mut prev_hor = [_mm512_setzero_si512(); P];
        let mut prev_hz = prev_z;
        for p in 0..P {
            _mm512_storeu_si512(horp[p] as *mut _, prev_hor[p]);
            _mm512_storeu_ps(hzp[p], prev_hz[p]);
        }

        for i in 1..=samples {
            let zi = zp.map(|zp| _mm512_loadu_ps(zp.add(i * LANES)));
            let fi = _mm512_set1_ps(i as f32);
            let mut j = [_mm512_set1_epi32((i - 1) as i32); P];
            let mut fj = [_mm512_set1_ps((i - 1) as f32); P];
            let mut zj = prev_z;
            let mut k = prev_hor;
            let mut zk = prev_hz;
            loop {
                let mut pop = [0 as __mmask16; P];
                let mut fk = [_mm512_setzero_ps(); P];
                for p in 0..P {
                    fk[p] = _mm512_cvtepi32_ps(k[p]);
                    let lhs = _mm512_mul_ps(_mm512_sub_ps(zk[p], zi[p]), _mm512_sub_ps(fi, fj[p]));
                    let rhs = _mm512_mul_ps(_mm512_sub_ps(zj[p], zi[p]), _mm512_sub_ps(fi, fk[p]));
                    pop[p] = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(lhs, rhs);
                }
                if pop.iter().all(|&m| m == 0) {
                    break;
                }
                for p in 0..P {
                    j[p] = _mm512_mask_blend_epi32(pop[p], j[p], k[p]);
                    fj[p] = _mm512_mask_blend_ps(pop[p], fj[p], fk[p]);
                    zj[p] = _mm512_mask_blend_ps(pop[p], zj[p], zk[p]);
                    let idx = _mm512_add_epi32(_mm512_slli_epi32::<4>(j[p]), lane);
                    k[p] = _mm512_mask_i32gather_epi32::<4>(k[p], pop[p], idx, horp[p] as *const _);
                    zk[p] = _mm512_mask_i32gather_ps::<4>(zk[p], pop[p], idx, hzp[p] as *const _);
                }
            }
            for p in 0..P {
                _mm512_storeu_si512(horp[p].add(i * LANES) as *mut _, j[p]);
                _mm512_storeu_ps(hzp[p].add(i * LANES), zj[p]);
            }
            prev_z = zi;
            prev_hor = j;
            prev_hz = zj;
            if i <= spec.skip {
                continue;
            }
            for p in 0..P {
                let dz = _mm512_sub_ps(zj[p], zi[p]);
                let d = _mm512_mul_ps(_mm512_sub_ps(fi, fj[p]), step);
                let mut t = _mm512_div_ps(dz, d);
                let offset = _mm512_sub_epi32(_mm512_set1_epi32(i as i32), j[p]);
                let far = _mm512_cmpgt_epi32_mask(offset, window_v);
                if far != 0 {
                    let mut best = _mm512_set1_ps(f32::NEG_INFINITY);
                    for o in 1..=window.min(i) {
                        let zo = _mm512_loadu_ps(zp[p].add((i - o) * LANES));
                        let inv = _mm512_set1_ps(*spec.inv_dist.get_unchecked(o));
                        best = _mm512_max_ps(best, _mm512_mul_ps(_mm512_sub_ps(zo, zi[p]), inv));
                    }
                    t = _mm512_mask_blend_ps(far, t, best);
                }
                let t = _mm512_min_ps(_mm512_max_ps(t, lo), hi);
                _mm512_storeu_ps(outp[p].add((i - 1 - spec.skip) * LANES), t);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{SweepSpec, LANES, NO_HORIZON};
    use std::arch::x86_64::*;

    /// Eight lanes of the walk state.
    #[derive(Clone, Copy)]
    struct Half {
        j: __m256i,
        fj: __m256,
        zj: __m256,
        k: __m256i,
        zk: __m256,
    }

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
        let window = spec.window();
        let zp = z.as_ptr();
        let horp = hor.as_mut_ptr();
        let hzp = hz.as_mut_ptr();
        let outp = out.as_mut_ptr();
        let lanes = [
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            _mm256_setr_epi32(8, 9, 10, 11, 12, 13, 14, 15),
        ];
        let step = _mm256_set1_ps(spec.step);
        let window_v = _mm256_set1_epi32(window.min(1 << 24) as i32);
        let lo = _mm256_set1_ps(NO_HORIZON);
        let hi = _mm256_set1_ps(-NO_HORIZON);

        // Sample 0: the sentinel, its own horizon.
        let mut prev = [0, 8].map(|h| {
            let z0 = _mm256_loadu_ps(zp.add(h));
            let hor0 = _mm256_setzero_si256();
            _mm256_storeu_si256(horp.add(h) as *mut __m256i, hor0);
            _mm256_storeu_ps(hzp.add(h), z0);
            (z0, hor0, z0)
        });

        for i in 1..=samples {
            let zi = [0, 8].map(|h| _mm256_loadu_ps(zp.add(i * LANES + h)));
            let fi = _mm256_set1_ps(i as f32);
            let j0 = _mm256_set1_epi32((i - 1) as i32);
            let fj0 = _mm256_set1_ps((i - 1) as f32);
            let mut s = [0, 1].map(|h| Half {
                j: j0,
                fj: fj0,
                zj: prev[h].0,
                k: prev[h].1,
                zk: prev[h].2,
            });
            loop {
                let pops = [0, 1].map(|h| {
                    let Half { fj, zj, k, zk, .. } = s[h];
                    let fk = _mm256_cvtepi32_ps(k);
                    let lhs = _mm256_mul_ps(_mm256_sub_ps(zk, zi[h]), _mm256_sub_ps(fi, fj));
                    let rhs = _mm256_mul_ps(_mm256_sub_ps(zj, zi[h]), _mm256_sub_ps(fi, fk));
                    (_mm256_cmp_ps::<_CMP_GT_OQ>(lhs, rhs), fk)
                });
                if _mm256_movemask_ps(_mm256_or_ps(pops[0].0, pops[1].0)) == 0 {
                    break;
                }
                for h in 0..2 {
                    let (pop, fk) = pops[h];
                    let popi = _mm256_castps_si256(pop);
                    let st = &mut s[h];
                    st.j = _mm256_blendv_epi8(st.j, st.k, popi);
                    st.fj = _mm256_blendv_ps(st.fj, fk, pop);
                    st.zj = _mm256_blendv_ps(st.zj, st.zk, pop);
                    let idx = _mm256_add_epi32(_mm256_slli_epi32::<4>(st.j), lanes[h]);
                    st.k = _mm256_mask_i32gather_epi32::<4>(st.k, horp as *const i32, idx, popi);
                    st.zk = _mm256_mask_i32gather_ps::<4>(st.zk, hzp as *const f32, idx, pop);
                }
            }
            for h in 0..2 {
                let Half { j, fj, zj, .. } = s[h];
                let at = i * LANES + 8 * h;
                _mm256_storeu_si256(horp.add(at) as *mut __m256i, j);
                _mm256_storeu_ps(hzp.add(at), zj);
                prev[h] = (zi[h], j, zj);
                if i > spec.skip {
                    let dz = _mm256_sub_ps(zj, zi[h]);
                    let d = _mm256_mul_ps(_mm256_sub_ps(fi, fj), step);
                    let mut t = _mm256_div_ps(dz, d);
                    let offset = _mm256_sub_epi32(_mm256_set1_epi32(i as i32), j);
                    let far = _mm256_cmpgt_epi32(offset, window_v);
                    if _mm256_movemask_epi8(far) != 0 {
                        let mut best = _mm256_set1_ps(f32::NEG_INFINITY);
                        for o in 1..=window.min(i) {
                            let zo = _mm256_loadu_ps(zp.add((i - o) * LANES + 8 * h));
                            let inv = _mm256_set1_ps(*spec.inv_dist.get_unchecked(o));
                            best =
                                _mm256_max_ps(best, _mm256_mul_ps(_mm256_sub_ps(zo, zi[h]), inv));
                        }
                        t = _mm256_blendv_ps(t, best, _mm256_castsi256_ps(far));
                    }
                    let t = _mm256_min_ps(_mm256_max_ps(t, lo), hi);
                    _mm256_storeu_ps(outp.add((i - 1 - spec.skip) * LANES + 8 * h), t);
                }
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

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn vector_and_scalar_kernels_agree_bit_for_bit() {
        let mut seed = 7;
        for &(n, skip, window) in &[
            (1usize, 0usize, usize::MAX),
            (300, 40, usize::MAX),
            (257, 0, 9),
            (200, 30, 30),
        ] {
            let mut z = vec![SENTINEL; (n + 1) * LANES];
            for v in &mut z[LANES..] {
                *v = lcg(&mut seed) * 20.0;
            }
            let inv = inverse_distances(1.25, window);
            let spec = SweepSpec {
                step: 1.25,
                inv_dist: &inv,
                skip,
            };
            let mut hor = vec![0; z.len()];
            let mut hz = vec![0.0; z.len()];
            let mut expected = vec![0.0; (n - skip.min(n)) * LANES];
            sweep_scalar(&z, spec, &mut hor, &mut hz, &mut expected);
            let mut got = expected.clone();
            sweep(&z, spec, &mut hor, &mut hz, &mut got);
            assert_eq!(bits(&got), bits(&expected));
            // Paired with another line group (reversed samples), both come out the same.
            let mut z2 = z.clone();
            z2[LANES..].reverse();
            let mut expected2 = vec![0.0; expected.len()];
            sweep_scalar(&z2, spec, &mut hor, &mut hz, &mut expected2);
            let (mut hor2, mut hz2) = (hor.clone(), hz.clone());
            let (mut a, mut b) = (vec![0.0; expected.len()], vec![0.0; expected.len()]);
            sweep_many(
                [
                    SweepBuffers {
                        z: &z,
                        hor: &mut hor,
                        hz: &mut hz,
                        out: &mut a,
                    },
                    SweepBuffers {
                        z: &z2,
                        hor: &mut hor2,
                        hz: &mut hz2,
                        out: &mut b,
                    },
                ],
                spec,
            );
            assert_eq!(bits(&a), bits(&expected), "pair, first");
            assert_eq!(bits(&b), bits(&expected2), "pair, second");
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                let mut got = vec![0.0; expected.len()];
                // SAFETY: AVX2 is available; `check` holds for these sizes.
                unsafe { avx2::sweep(&z, spec, &mut hor, &mut hz, &mut got) };
                assert_eq!(bits(&got), bits(&expected), "AVX2 kernel");
            }
        }
    }
}
