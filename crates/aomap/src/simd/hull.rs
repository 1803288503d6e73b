//! The AVX-512 and AVX2 kernels of the horizon's convex-hull sweep; the algorithm, the hull
//! records and the portable kernel are in `horizon/sweep.rs`, whose results these kernels
//! reproduce bit for bit.

use super::{SimdLevel, Vector};
use crate::horizon::sweep::{SweepBuffers, SweepSpec, HULL, LANES};

// A hull record is `HULL · LANES = 64` values: the kernels' gather index is `sample << 6`.
const _: () = assert!(HULL * LANES == 64);

/// The size checks every kernel relies on: `z` holds whole samples (fewer than 2²⁴, so
/// indices are exact in `f32`), the hull scratch a record per sample, `out` a run per output,
/// and a finite window is shorter than 2²⁴ samples with its distance table.
pub(crate) fn check(z: &[f32], spec: &SweepSpec, hull: &[f32], out: &[f32]) {
    assert!(z.len() >= LANES);
    let samples = z.len() / LANES - 1;
    assert!(z.len() == (samples + 1) * LANES && samples < (1 << 24));
    assert!(hull.len() >= HULL * z.len());
    assert!(out.len() >= samples.saturating_sub(spec.skip) * LANES);
    let window = spec.window();
    assert!(window == usize::MAX || (window < (1 << 24) && spec.inv_dist.len() == window + 1));
}

/// Sweeps one group with the vector kernel of `V`'s level (see `horizon::sweep::sweep`);
/// `false`, and nothing done, for the portable token.
#[inline]
pub(crate) fn sweep<V: Vector>(
    _: V,
    z: &[f32],
    spec: SweepSpec,
    hull: &mut [f32],
    out: &mut [f32],
) -> bool {
    match V::LEVEL {
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx512 => {
            check(z, &spec, hull, out);
            // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F; the sizes
            // were checked.
            unsafe { avx512::sweep(z, spec, hull, out) };
            true
        }
        #[cfg(target_arch = "x86_64")]
        SimdLevel::Avx2 => {
            check(z, &spec, hull, out);
            // SAFETY: an AVX2 token exists only where the CPU supports AVX2; the sizes were
            // checked.
            unsafe { avx2::sweep(z, spec, hull, out) };
            true
        }
        _ => false,
    }
}

/// Sweeps `P` groups of the same length in one loop with the AVX-512 kernel; `false`, and
/// nothing done, for the other levels.
#[inline]
pub(crate) fn sweep_many<V: Vector, const P: usize>(
    _: V,
    groups: &mut [SweepBuffers<'_>; P],
    spec: SweepSpec,
) -> bool {
    #[cfg(target_arch = "x86_64")]
    if V::LEVEL == SimdLevel::Avx512 {
        for g in groups.iter() {
            assert_eq!(g.z.len(), groups[0].z.len());
            check(g.z, &spec, g.hull, g.out);
        }
        // SAFETY: an AVX-512 token exists only where the CPU supports AVX-512F; the sizes
        // were checked.
        unsafe { avx512::sweep_many(groups, spec) };
        return true;
    }
    let _ = (groups, spec);
    false
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::{SweepBuffers, SweepSpec, HULL, LANES};
    use crate::horizon::sweep::NO_HORIZON;
    use std::arch::x86_64::*;

    /// See [`super::sweep`].
    ///
    /// # Safety
    /// The sizes pass [`super::check`].
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sweep(z: &[f32], spec: SweepSpec, hull: &mut [f32], out: &mut [f32]) {
        // SAFETY: the caller checked the sizes.
        unsafe { sweep_chains::<1>([z], spec, [hull.as_mut_ptr()], [out.as_mut_ptr()]) };
    }

    /// See [`super::sweep_many`].
    ///
    /// # Safety
    /// Every group passes [`super::check`], all with the same `z.len()`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn sweep_many<const P: usize>(
        groups: &mut [SweepBuffers<'_>; P],
        spec: SweepSpec,
    ) {
        let z = groups.each_ref().map(|g| g.z);
        let hull = groups.each_mut().map(|g| g.hull.as_mut_ptr());
        let out = groups.each_mut().map(|g| g.out.as_mut_ptr());
        // SAFETY: the caller checked the sizes; the groups' buffers are distinct (each is
        // borrowed mutably on its own).
        unsafe { sweep_chains::<P>(z, spec, hull, out) };
    }

    /// A chain vertex of every lane: sample index (exact `f32`) and height.
    #[derive(Clone, Copy)]
    struct Vertex {
        f: __m512,
        z: __m512,
    }

    impl Vertex {
        #[inline]
        #[target_feature(enable = "avx512f")]
        fn select(m: __mmask16, a: Self, b: Self) -> Self {
            Self {
                f: _mm512_mask_blend_ps(m, a.f, b.f),
                z: _mm512_mask_blend_ps(m, a.z, b.z),
            }
        }
    }

    /// "Pop `j`": from sample `i` (index `fi`, height `zi`), `k` (after `j` on the chain) is
    /// seen at a strictly larger slope than `j`, the comparison of the portable kernel.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn pops(fi: __m512, zi: __m512, j: Vertex, k: Vertex) -> __mmask16 {
        let lhs = _mm512_mul_ps(_mm512_sub_ps(k.z, zi), _mm512_sub_ps(fi, j.f));
        let rhs = _mm512_mul_ps(_mm512_sub_ps(j.z, zi), _mm512_sub_ps(fi, k.f));
        _mm512_cmp_ps_mask::<_CMP_GT_OQ>(lhs, rhs)
    }

    /// The gather index of every lane's record slot 0 at sample `f`.
    #[inline]
    #[target_feature(enable = "avx512f")]
    fn record(f: __m512, lane: __m512i) -> __m512i {
        _mm512_add_epi32(_mm512_slli_epi32::<6>(_mm512_cvttps_epi32(f)), lane)
    }

    /// `P` independent groups of the same length swept in one loop: the walk of each sample
    /// waits on dependent loads, and the groups' walks overlap those waits.
    ///
    /// # Safety
    /// `z[p]`, `hull[p]` (`HULL · z.len()` values) and `outp[p]` (a run per output) are
    /// buffers of the sizes [`super::check`] accepts, `hull[p]` and `outp[p]` writable and
    /// used by nothing else meanwhile.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn sweep_chains<const P: usize>(
        z: [&[f32]; P],
        spec: SweepSpec,
        hull: [*mut f32; P],
        outp: [*mut f32; P],
    ) {
        const REC: usize = HULL * LANES;
        let samples = z[0].len() / LANES - 1;
        let window = spec.window();
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let step = _mm512_set1_ps(spec.step);
        let window_f = _mm512_set1_ps(window.min(1 << 24) as f32);
        let lo = _mm512_set1_ps(NO_HORIZON);
        let hi = _mm512_set1_ps(-NO_HORIZON);
        // Run `s` (of LANES values) of a `z` buffer: `s ≤ samples`, inside it.
        let load_z = |p: usize, s: usize| {
            debug_assert!((s + 1) * LANES <= z[p].len());
            // SAFETY: `z[p]` holds `samples + 1` runs and `s ≤ samples`.
            unsafe { _mm512_loadu_ps(z[p].as_ptr().add(s * LANES)) }
        };

        // Sample 0: the sentinel, its own horizon and grand-parent.
        let mut prev_z = std::array::from_fn::<_, P, _>(|p| load_z(p, 0));
        let zero = _mm512_setzero_ps();
        let mut b0 = [Vertex { f: zero, z: zero }; P];
        for p in 0..P {
            b0[p].z = prev_z[p];
            for slot in 0..HULL {
                let v = if slot % 2 == 0 { zero } else { prev_z[p] };
                // SAFETY: record 0 (HULL runs) lies in `hull[p]`, which holds a record per
                // sample.
                unsafe { _mm512_storeu_ps(hull[p].add(slot * LANES), v) };
            }
        }
        // The previous sample's horizon (b) and its successor (c).
        let mut b = b0;
        let mut c = b0;

        for i in 1..=samples {
            let zi = std::array::from_fn::<_, P, _>(|p| load_z(p, i));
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
                    // SAFETY: every lane's `c` is a chain vertex, a sample `< i` whose record
                    // was written (the chain only links back to written records), so
                    // `record(c) + slot·LANES` (`c·REC + slot·LANES + lane`) lies inside
                    // `hull[p]`, which holds a record per sample.
                    let g = |slot: usize| unsafe {
                        _mm512_i32gather_ps::<4>(idx[p], h.add(slot * LANES))
                    };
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
                // SAFETY: record `i ≤ samples` lies in `hull[p]`, a record per sample.
                unsafe {
                    let r = hull[p].add(i * REC);
                    _mm512_storeu_ps(r, j.f);
                    _mm512_storeu_ps(r.add(LANES), j.z);
                    _mm512_storeu_ps(r.add(2 * LANES), k.f);
                    _mm512_storeu_ps(r.add(3 * LANES), k.z);
                }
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
                    // Only a finite window has far lanes (offsets stay below 2²⁴).
                    let mut best = _mm512_set1_ps(f32::NEG_INFINITY);
                    let inv_dist = &spec.inv_dist[1..=window.min(i)];
                    for (o, &inv) in (1..).zip(inv_dist) {
                        let zo = load_z(p, i - o);
                        let inv = _mm512_set1_ps(inv);
                        best = _mm512_max_ps(best, _mm512_mul_ps(_mm512_sub_ps(zo, zi[p]), inv));
                    }
                    t = _mm512_mask_blend_ps(far, t, best);
                }
                let t = _mm512_min_ps(_mm512_max_ps(t, lo), hi);
                // SAFETY: output `i − 1 − skip` of `samples − skip`: inside `outp[p]`.
                unsafe { _mm512_storeu_ps(outp[p].add((i - 1 - spec.skip) * LANES), t) };
            }
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{SweepSpec, HULL, LANES};
    use crate::horizon::sweep::NO_HORIZON;
    use std::arch::x86_64::*;

    /// A chain vertex of eight lanes: sample index (exact `f32`) and height.
    #[derive(Clone, Copy)]
    struct Vertex {
        f: __m256,
        z: __m256,
    }

    impl Vertex {
        #[inline]
        #[target_feature(enable = "avx2")]
        fn select(m: __m256, a: Self, b: Self) -> Self {
            Self {
                f: _mm256_blendv_ps(a.f, b.f, m),
                z: _mm256_blendv_ps(a.z, b.z, m),
            }
        }
    }

    /// "Pop `j`" against `k`, as in the portable kernel (all-ones lanes where it pops).
    #[inline]
    #[target_feature(enable = "avx2")]
    fn pops(fi: __m256, zi: __m256, j: Vertex, k: Vertex) -> __m256 {
        let lhs = _mm256_mul_ps(_mm256_sub_ps(k.z, zi), _mm256_sub_ps(fi, j.f));
        let rhs = _mm256_mul_ps(_mm256_sub_ps(j.z, zi), _mm256_sub_ps(fi, k.f));
        _mm256_cmp_ps::<_CMP_GT_OQ>(lhs, rhs)
    }

    /// The walk of the AVX-512 kernel (two pops per gather round, see `horizon/sweep.rs`), on
    /// two halves of eight lanes one after the other (sixteen registers hold one half's walk).
    ///
    /// # Safety
    /// The sizes pass [`super::check`].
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
        // Eight values of run `s ≤ samples` of `z`, from lane `off`.
        let load_z = |s: usize, off: usize| {
            debug_assert!(s * LANES + off + 8 <= z.len());
            // SAFETY: `z` holds `samples + 1` runs of LANES and `off ∈ {0, 8}`.
            unsafe { _mm256_loadu_ps(zp.add(s * LANES + off)) }
        };

        // Sample 0: the sentinel, its own horizon and grand-parent.
        let mut state = [0, 8].map(|h| {
            let z0 = load_z(0, h);
            for slot in 0..HULL {
                let v = if slot % 2 == 0 { zero } else { z0 };
                // SAFETY: record 0 lies in `hull`, which holds a record per sample.
                unsafe { _mm256_storeu_ps(hp.add(slot * LANES + h), v) };
            }
            // The previous sample's height, its horizon (b) and the successor (c).
            let v = Vertex { f: zero, z: z0 };
            (z0, v, v)
        });

        for i in 1..=samples {
            let fi = _mm256_set1_ps(i as f32);
            for (h, (prev_z, b, c)) in state.iter_mut().enumerate() {
                let off = 8 * h;
                let zi = load_z(i, off);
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
                    // SAFETY: every lane's `c` is a chain vertex, a written sample `< i`, so
                    // `c·REC + slot·LANES + lane` lies inside `hull` (a record per sample).
                    let g = |slot: usize| unsafe {
                        _mm256_i32gather_ps::<4>(hp.add(slot * LANES), idx)
                    };
                    let (nb, nc) = (Vertex { f: g(0), z: g(1) }, Vertex { f: g(2), z: g(3) });
                    idx = record(nc.f, h);
                    a = Vertex::select(more, a, *c);
                    *b = Vertex::select(more, *b, nb);
                    *c = Vertex::select(more, *c, nc);
                }
                let j = Vertex::select(pop_a, a, *b);
                let k = Vertex::select(pop_a, *b, *c);
                // SAFETY: record `i ≤ samples` lies in `hull`, a record per sample.
                unsafe {
                    let r = hp.add(i * REC + off);
                    _mm256_storeu_ps(r, j.f);
                    _mm256_storeu_ps(r.add(LANES), j.z);
                    _mm256_storeu_ps(r.add(2 * LANES), k.f);
                    _mm256_storeu_ps(r.add(3 * LANES), k.z);
                }
                (*prev_z, *b, *c) = (zi, j, k);
                if i > spec.skip {
                    let dz = _mm256_sub_ps(j.z, zi);
                    let offset = _mm256_sub_ps(fi, j.f);
                    let mut t = _mm256_div_ps(dz, _mm256_mul_ps(offset, step));
                    let far = _mm256_cmp_ps::<_CMP_GT_OQ>(offset, window_f);
                    if _mm256_movemask_ps(far) != 0 {
                        // Only a finite window has far lanes (offsets stay below 2²⁴).
                        let mut best = _mm256_set1_ps(f32::NEG_INFINITY);
                        let inv_dist = &spec.inv_dist[1..=window.min(i)];
                        for (o, &inv) in (1..).zip(inv_dist) {
                            let zo = load_z(i - o, off);
                            let inv = _mm256_set1_ps(inv);
                            best = _mm256_max_ps(best, _mm256_mul_ps(_mm256_sub_ps(zo, zi), inv));
                        }
                        t = _mm256_blendv_ps(t, best, far);
                    }
                    let t = _mm256_min_ps(_mm256_max_ps(t, lo), hi);
                    // SAFETY: output `i − 1 − skip` of `samples − skip`: inside `out`.
                    unsafe { _mm256_storeu_ps(outp.add((i - 1 - spec.skip) * LANES + off), t) };
                }
            }
        }
    }
}
