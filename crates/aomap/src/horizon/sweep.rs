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
//! ## Hull records
//! Every sample `i` leaves a record of [`HULL`] runs of `LANES` values: its horizon `hor[i]`
//! (a sample index, stored as an exact `f32`), the height there, the horizon's own horizon
//! `hor[hor[i]]`, and the height there. The chain never changes once written, so the
//! grand-parent stored with a sample stays right.
//!
//! ## Kernels
//! The sixteen lanes of a group are sixteen neighbouring lines, so the sixteen samples of one
//! step are one contiguous run of memory (one cache line of heights, one of output). The
//! kernels give bit-identical results (the same pop tests in the same arithmetic decide the
//! same horizon):
//!
//! * AVX-512, two pops per dependent load: the walk of sample `i` starts with three chain
//!   vertices in registers, `a = i − 1`, `b = hor[i − 1]` and `c = hor[b]` (the previous
//!   step's result and its successor). It tests "pop `a`" (against `b`) and "pop `b`"
//!   (against `c`) at once; only lanes that pop both need the next two vertices, which are one
//!   record away (`hor[c]`, `hor[hor[c]]`): four gathers from one index. On measured fields
//!   the most pops of any of sixteen lanes is about 2 per sample, which this walk mostly
//!   settles without any gather (0.8 rounds on average against 2 for one pop per round). The
//!   next round's index comes from the gathered grand-parent, not from the pop tests, so the
//!   loads run ahead of the comparisons. Several groups can be swept in one loop
//!   ([`sweep_many`]) so that one's dependent loads overlap the other's.
//! * AVX2: the same walk on two halves of eight lanes, one after the other.
//! * scalar: one pop at a time, one lane after the other (the reference, and the fallback).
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

/// Runs of `LANES` values per sample in the hull records: horizon, its height, the horizon's
/// horizon, its height.
pub(crate) const HULL: usize = 4;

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
/// `hull` is scratch of at least `HULL · z.len()` values (the records, see the module docs).
pub(crate) fn sweep(z: &[f32], spec: SweepSpec, hull: &mut [f32], out: &mut [f32]) {
    check(z, &spec, hull, out);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: AVX-512F is available; the sizes were checked above.
            unsafe { avx512::sweep(z, spec, hull, out) };
            return;
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: AVX2 is available; the sizes were checked above.
            unsafe { avx2::sweep(z, spec, hull, out) };
            return;
        }
    }
    sweep_scalar(z, spec, hull, out);
}

/// The buffers of one group's sweep (see [`sweep`]).
pub(crate) struct SweepBuffers<'a> {
    pub z: &'a [f32],
    pub hull: &'a mut [f32],
    pub out: &'a mut [f32],
}

/// [`sweep`] of `P` groups of the same length at once (the same results; on AVX-512 the
/// groups' walks overlap each other's waits).
pub(crate) fn sweep_many<const P: usize>(groups: [SweepBuffers; P], spec: SweepSpec) {
    for g in &groups {
        assert_eq!(g.z.len(), groups[0].z.len());
        check(g.z, &spec, g.hull, g.out);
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
        sweep(g.z, spec, g.hull, g.out);
    }
}

/// The size checks every kernel relies on.
fn check(z: &[f32], spec: &SweepSpec, hull: &[f32], out: &[f32]) {
    let samples = z.len() / LANES - 1;
    assert!(z.len() == (samples + 1) * LANES && samples < (1 << 24));
    assert!(hull.len() >= HULL * z.len());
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

/// The portable kernel, one lane after the other, one pop at a time.
pub(crate) fn sweep_scalar(z: &[f32], spec: SweepSpec, hull: &mut [f32], out: &mut [f32]) {
    check(z, &spec, hull, out);
    let samples = z.len() / LANES - 1;
    // Record slots of sample `i`, lane `l`: horizon and its height.
    let hor = |i: usize, l: usize| i * HULL * LANES + l;
    let hz = |i: usize, l: usize| i * HULL * LANES + LANES + l;
    for l in 0..LANES {
        hull[hor(0, l)] = 0.0;
        hull[hz(0, l)] = z[l];
        for i in 1..=samples {
            let zi = z[i * LANES + l];
            let fi = i as f32;
            let mut j = i - 1;
            let mut zj = z[j * LANES + l];
            let mut k = hull[hor(j, l)] as usize;
            let mut zk = hull[hz(j, l)];
            while (zk - zi) * (fi - j as f32) > (zj - zi) * (fi - k as f32) {
                j = k;
                zj = zk;
                k = hull[hor(j, l)] as usize;
                zk = hull[hz(j, l)];
            }
            hull[hor(i, l)] = j as f32;
            hull[hz(i, l)] = zj;
            if i > spec.skip {
                out[(i - 1 - spec.skip) * LANES + l] = horizon_slope(z, l, i, zi, j, zj, spec);
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{SweepBuffers, SweepSpec, HULL, LANES, NO_HORIZON};
    use std::arch::x86_64::*;

    /// See [`super::sweep`]; the caller checked the sizes and that AVX-512F is available.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sweep(z: &[f32], spec: SweepSpec, hull: &mut [f32], out: &mut [f32]) {
        sweep_chains::<1>([z], spec, [hull.as_mut_ptr()], [out.as_mut_ptr()]);
    }

    /// See [`super::sweep_many`]; the caller checked the sizes and that AVX-512F is available.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sweep_many<const P: usize>(groups: [SweepBuffers; P], spec: SweepSpec) {
        let z = groups.each_ref().map(|g| g.z);
        let mut groups = groups;
        let hull = groups.each_mut().map(|g| g.hull.as_mut_ptr());
        let out = groups.each_mut().map(|g| g.out.as_mut_ptr());
        sweep_chains::<P>(z, spec, hull, out);
    }

    /// A chain vertex of every lane: sample index (exact `f32`) and height.
    #[derive(Clone, Copy)]
    struct Vertex {
        f: __m512,
        z: __m512,
    }

    impl Vertex {
        #[inline(always)]
        unsafe fn select(m: __mmask16, a: Self, b: Self) -> Self {
            Self {
                f: _mm512_mask_blend_ps(m, a.f, b.f),
                z: _mm512_mask_blend_ps(m, a.z, b.z),
            }
        }
    }

    /// "Pop `j`": from sample `i` (index `fi`, height `zi`), `k` (after `j` on the chain) is
    /// seen at a strictly larger slope than `j`, the comparison of [`super::sweep_scalar`].
    #[inline(always)]
    unsafe fn pops(fi: __m512, zi: __m512, j: Vertex, k: Vertex) -> __mmask16 {
        let lhs = _mm512_mul_ps(_mm512_sub_ps(k.z, zi), _mm512_sub_ps(fi, j.f));
        let rhs = _mm512_mul_ps(_mm512_sub_ps(j.z, zi), _mm512_sub_ps(fi, k.f));
        _mm512_cmp_ps_mask::<_CMP_GT_OQ>(lhs, rhs)
    }

    /// The gather index of every lane's record slot 0 at sample `f`.
    #[inline(always)]
    unsafe fn record(f: __m512, lane: __m512i) -> __m512i {
        _mm512_add_epi32(_mm512_slli_epi32::<6>(_mm512_cvttps_epi32(f)), lane)
    }

    /// `P` independent groups of the same length swept in one loop: the walk of each sample
    /// waits on dependent loads, and the groups' walks overlap those waits.
    /// The scratch and output pointers belong to buffers whose sizes the caller checked.
    #[inline(always)]
    unsafe fn sweep_chains<const P: usize>(
        z: [&[f32]; P],
        spec: SweepSpec,
        hull: [*mut f32; P],
        outp: [*mut f32; P],
    ) {
        const REC: usize = HULL * LANES;
        let samples = z[0].len() / LANES - 1;
        let window = spec.window();
        let zp = z.map(|z| z.as_ptr());
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let step = _mm512_set1_ps(spec.step);
        let window_f = _mm512_set1_ps(window.min(1 << 24) as f32);
        let lo = _mm512_set1_ps(NO_HORIZON);
        let hi = _mm512_set1_ps(-NO_HORIZON);

        // Sample 0: the sentinel, its own horizon and grand-parent.
        let mut prev_z = zp.map(|zp| _mm512_loadu_ps(zp));
        let zero = _mm512_setzero_ps();
        let mut b0 = [Vertex { f: zero, z: zero }; P];
        for p in 0..P {
            b0[p].z = prev_z[p];
            for slot in 0..HULL {
                let v = if slot % 2 == 0 { zero } else { prev_z[p] };
                _mm512_storeu_ps(hull[p].add(slot * LANES), v);
            }
        }
        // The previous sample's horizon (b) and its successor (c).
        let mut b = b0;
        let mut c = b0;

        for i in 1..=samples {
            let zi = zp.map(|zp| _mm512_loadu_ps(zp.add(i * LANES)));
            let fi = _mm512_set1_ps(i as f32);
            let mut a = [Vertex { f: zero, z: zero }; P];
            let mut idx = [_mm512_setzero_si512(); P];
            for p in 0..P {
                a[p] = Vertex {
                    f: _mm512_set1_ps((i - 1) as f32),
                    z: prev_z[p],
                };
                idx[p] = record(c[p].f, lane);
            }
            let mut pop_a = [0 as __mmask16; P];
            loop {
                let mut more = [0 as __mmask16; P];
                for p in 0..P {
                    pop_a[p] = pops(fi, zi[p], a[p], b[p]);
                    more[p] = pop_a[p] & pops(fi, zi[p], b[p], c[p]);
                }
                if more.iter().all(|&m| m == 0) {
                    break;
                }
                for p in 0..P {
                    // The record of c: its horizon and grand-parent (unmasked: every lane's
                    // c is a written sample, and the lanes that stay ignore the values).
                    let h = hull[p] as *const f32;
                    let g = |slot: usize| _mm512_i32gather_ps::<4>(idx[p], h.add(slot * LANES));
                    let (nb, nc) = (Vertex { f: g(0), z: g(1) }, Vertex { f: g(2), z: g(3) });
                    idx[p] = record(nc.f, lane);
                    a[p] = Vertex::select(more[p], a[p], c[p]);
                    b[p] = Vertex::select(more[p], b[p], nb);
                    c[p] = Vertex::select(more[p], c[p], nc);
                }
            }
            for p in 0..P {
                // The horizon is a unless a pops (then b, since b stays), and the vertex after
                // it is b or c.
                let j = Vertex::select(pop_a[p], a[p], b[p]);
                let k = Vertex::select(pop_a[p], b[p], c[p]);
                let r = hull[p].add(i * REC);
                _mm512_storeu_ps(r, j.f);
                _mm512_storeu_ps(r.add(LANES), j.z);
                _mm512_storeu_ps(r.add(2 * LANES), k.f);
                _mm512_storeu_ps(r.add(3 * LANES), k.z);
                b[p] = j;
                c[p] = k;
            }
            prev_z = zi;
            if i <= spec.skip {
                continue;
            }
            for p in 0..P {
                let j = b[p];
                let dz = _mm512_sub_ps(j.z, zi[p]);
                let offset = _mm512_sub_ps(fi, j.f);
                let mut t = _mm512_div_ps(dz, _mm512_mul_ps(offset, step));
                let far = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(offset, window_f);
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
    use super::{SweepSpec, HULL, LANES, NO_HORIZON};
    use std::arch::x86_64::*;

    /// A chain vertex of eight lanes: sample index (exact `f32`) and height.
    #[derive(Clone, Copy)]
    struct Vertex {
        f: __m256,
        z: __m256,
    }

    impl Vertex {
        #[inline(always)]
        unsafe fn select(m: __m256, a: Self, b: Self) -> Self {
            Self {
                f: _mm256_blendv_ps(a.f, b.f, m),
                z: _mm256_blendv_ps(a.z, b.z, m),
            }
        }
    }

    /// "Pop `j`" against `k`, as in [`super::sweep_scalar`] (all-ones lanes where it pops).
    #[inline(always)]
    unsafe fn pops(fi: __m256, zi: __m256, j: Vertex, k: Vertex) -> __m256 {
        let lhs = _mm256_mul_ps(_mm256_sub_ps(k.z, zi), _mm256_sub_ps(fi, j.f));
        let rhs = _mm256_mul_ps(_mm256_sub_ps(j.z, zi), _mm256_sub_ps(fi, k.f));
        _mm256_cmp_ps::<_CMP_GT_OQ>(lhs, rhs)
    }

    /// The walk of the AVX-512 kernel (two pops per gather round, see the module docs), on
    /// two halves of eight lanes one after the other (sixteen registers hold one half's walk).
    /// See [`super::sweep`]; the caller checked the sizes and that AVX2 is available.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn sweep(z: &[f32], spec: SweepSpec, hull: &mut [f32], out: &mut [f32]) {
        const REC: usize = HULL * LANES;
        let samples = z.len() / LANES - 1;
        let window = spec.window();
        let zp = z.as_ptr();
        let hp = hull.as_mut_ptr();
        let outp = out.as_mut_ptr();
        let lanes = [
            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            _mm256_setr_epi32(8, 9, 10, 11, 12, 13, 14, 15),
        ];
        let step = _mm256_set1_ps(spec.step);
        let window_f = _mm256_set1_ps(window.min(1 << 24) as f32);
        let lo = _mm256_set1_ps(NO_HORIZON);
        let hi = _mm256_set1_ps(-NO_HORIZON);
        let zero = _mm256_setzero_ps();
        let record = |f: __m256, h: usize| {
            _mm256_add_epi32(_mm256_slli_epi32::<6>(_mm256_cvttps_epi32(f)), lanes[h])
        };

        // Sample 0: the sentinel, its own horizon and grand-parent.
        let mut state = [0, 8].map(|h| {
            let z0 = _mm256_loadu_ps(zp.add(h));
            for slot in 0..HULL {
                let v = if slot % 2 == 0 { zero } else { z0 };
                _mm256_storeu_ps(hp.add(slot * LANES + h), v);
            }
            // The previous sample's height, its horizon (b) and the successor (c).
            let v = Vertex { f: zero, z: z0 };
            (z0, v, v)
        });

        for i in 1..=samples {
            let fi = _mm256_set1_ps(i as f32);
            for (h, (prev_z, b, c)) in state.iter_mut().enumerate() {
                let off = 8 * h;
                let zi = _mm256_loadu_ps(zp.add(i * LANES + off));
                let mut a = Vertex {
                    f: _mm256_set1_ps((i - 1) as f32),
                    z: *prev_z,
                };
                let mut idx = record(c.f, h);
                let mut pop_a;
                loop {
                    pop_a = pops(fi, zi, a, *b);
                    let more = _mm256_and_ps(pop_a, pops(fi, zi, *b, *c));
                    if _mm256_movemask_ps(more) == 0 {
                        break;
                    }
                    let g = |slot: usize| _mm256_i32gather_ps::<4>(hp.add(slot * LANES), idx);
                    let (nb, nc) = (Vertex { f: g(0), z: g(1) }, Vertex { f: g(2), z: g(3) });
                    idx = record(nc.f, h);
                    a = Vertex::select(more, a, *c);
                    *b = Vertex::select(more, *b, nb);
                    *c = Vertex::select(more, *c, nc);
                }
                let j = Vertex::select(pop_a, a, *b);
                let k = Vertex::select(pop_a, *b, *c);
                let r = hp.add(i * REC + off);
                _mm256_storeu_ps(r, j.f);
                _mm256_storeu_ps(r.add(LANES), j.z);
                _mm256_storeu_ps(r.add(2 * LANES), k.f);
                _mm256_storeu_ps(r.add(3 * LANES), k.z);
                (*prev_z, *b, *c) = (zi, j, k);
                if i > spec.skip {
                    let dz = _mm256_sub_ps(j.z, zi);
                    let offset = _mm256_sub_ps(fi, j.f);
                    let mut t = _mm256_div_ps(dz, _mm256_mul_ps(offset, step));
                    let far = _mm256_cmp_ps::<_CMP_GT_OQ>(offset, window_f);
                    if _mm256_movemask_ps(far) != 0 {
                        let mut best = _mm256_set1_ps(f32::NEG_INFINITY);
                        for o in 1..=window.min(i) {
                            let zo = _mm256_loadu_ps(zp.add((i - o) * LANES + off));
                            let inv = _mm256_set1_ps(*spec.inv_dist.get_unchecked(o));
                            best = _mm256_max_ps(best, _mm256_mul_ps(_mm256_sub_ps(zo, zi), inv));
                        }
                        t = _mm256_blendv_ps(t, best, far);
                    }
                    let t = _mm256_min_ps(_mm256_max_ps(t, lo), hi);
                    _mm256_storeu_ps(outp.add((i - 1 - spec.skip) * LANES + off), t);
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
            let mut hull = vec![0.0; HULL * z.len()];
            let mut expected = vec![0.0; (n - skip.min(n)) * LANES];
            sweep_scalar(&z, spec, &mut hull, &mut expected);
            let mut got = expected.clone();
            sweep(&z, spec, &mut hull, &mut got);
            assert_eq!(bits(&got), bits(&expected));
            // Paired with another line group (reversed samples), both come out the same.
            let mut z2 = z.clone();
            z2[LANES..].reverse();
            let mut expected2 = vec![0.0; expected.len()];
            sweep_scalar(&z2, spec, &mut hull, &mut expected2);
            let mut hull2 = hull.clone();
            let (mut a, mut b) = (vec![0.0; expected.len()], vec![0.0; expected.len()]);
            sweep_many(
                [
                    SweepBuffers {
                        z: &z,
                        hull: &mut hull,
                        out: &mut a,
                    },
                    SweepBuffers {
                        z: &z2,
                        hull: &mut hull2,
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
                unsafe { avx2::sweep(&z, spec, &mut hull, &mut got) };
                assert_eq!(bits(&got), bits(&expected), "AVX2 kernel");
            }
        }
    }
}
