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
//! The vector kernels are in [`crate::simd::hull`]; [`sweep`] runs the one of the level it is
//! given.
//!
//! ## Radius
//! With a finite window of `W` samples the output of sample `i` is the largest slope over
//! `i − W ≤ j < i`. The hull's horizon is the largest over all `j < i`; when it lies inside the
//! window it is the answer, and only where it lies farther are the `W` samples of the window
//! scanned (one load, subtraction, multiplication by the precomputed `1/(o·step)` and maximum
//! per offset `o`, all lanes at once).
//!
//! A window of at most [`DIRECT_WINDOW`] samples (the default radius of 32 texels is 22 to 32)
//! skips the hull altogether: every sample's window is searched directly (`sweep_window`
//! defines it), which costs more arithmetic than the hull's walk but none of its dependent gathers, and is
//! about 1.5× faster for the whole horizon stage at the default radius. The horizon stage
//! searches both sides of a line at once, one slope per pair of samples ([`search_pairs`]).

use crate::simd::{self, Vector};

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
    pub(crate) fn window(&self) -> usize {
        inverse_distances_window(self.inv_dist)
    }
}

/// The window `W` that a table of [`inverse_distances`] covers (`usize::MAX`: unlimited).
pub(crate) fn inverse_distances_window(inv_dist: &[f32]) -> usize {
    if inv_dist.is_empty() {
        usize::MAX
    } else {
        inv_dist.len() - 1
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
/// `±|NO_HORIZON|`, at `out[(i − 1 − skip)·LANES + lane]`, with the kernel of `v`'s level.
///
/// `hull` is scratch of at least `HULL · z.len()` values (the records, see the module docs).
#[inline(always)]
pub(crate) fn sweep<V: Vector>(
    v: V,
    z: &[f32],
    spec: SweepSpec,
    hull: &mut [f32],
    out: &mut [f32],
) {
    if !simd::hull::sweep(v, z, spec, hull, out) {
        sweep_scalar(z, spec, hull, out);
    }
}

/// The longest finite window searched directly ([`search_pairs`]) instead of swept along the
/// hull ([`sweep`]):
/// a search costs a subtraction, a multiplication and a maximum per offset and sample, with no
/// dependent loads, and beats the hull's walk (its gathers, and its scan of the window
/// whenever the hull's horizon lies beyond it) up to about this length (BENCHMARKS.md,
/// "The horizon sweep").
pub(crate) const DIRECT_WINDOW: usize = 96;

/// The direct search of one side of a line, by its definition (the oracle of the tests): for a
/// finite window of `W ≤` [`DIRECT_WINDOW`] samples and every sample `i > spec.skip`,
///
/// ```text
/// out[(i − 1 − skip)·LANES + lane] = clamp(max over o = 1 ..= min(W, i) of (z_{i−o} − z_i)·inv_dist[o]) + 0
/// ```
///
/// (`z_0` is the sentinel; `+ 0` makes a zero slope `+0`), the same maximum that [`sweep`]'s
/// hull finds, each slope rounded as a product with the tabled `1/(o·step)` (the hull's own
/// tangent is a quotient, which can differ in the last bit), one sample and lane after the
/// other. The horizon stage searches both sides of a line at once ([`search_pairs`]), which
/// gives these bits.
#[cfg(test)]
pub(crate) fn sweep_window(z: &[f32], spec: SweepSpec, out: &mut [f32]) {
    let window = spec.window();
    assert!(window <= DIRECT_WINDOW && spec.inv_dist.len() == window + 1);
    assert!(z.len() >= LANES && z.len().is_multiple_of(LANES));
    let samples = z.len() / LANES - 1;
    assert!(out.len() >= samples.saturating_sub(spec.skip) * LANES);
    for i in spec.skip + 1..=samples {
        for l in 0..LANES {
            let zi = z[i * LANES + l];
            let mut best = f32::NEG_INFINITY;
            for (o, &inv) in spec.inv_dist[..=window.min(i)].iter().enumerate().skip(1) {
                let t = (z[(i - o) * LANES + l] - zi) * inv;
                best = if t > best { t } else { best };
            }
            out[(i - 1 - spec.skip) * LANES + l] = best.clamp(NO_HORIZON, -NO_HORIZON) + 0.0;
        }
    }
}

/// Samples held by the rings of [`search_pairs`]: more than the samples searched at once plus
/// the window.
pub(crate) const RING: usize = 256;

/// The two rings of a line's [`search_pairs`], `RING` runs of `LANES` values each, sample `s`
/// in slot `s mod RING`: the horizon slope behind each sample, and the least slope
/// `(z_s − z_i)·inv_dist[i − s]` over the later samples `i` searched so far (minus the
/// horizon slope ahead, once every `i` within the window has been searched).
pub(crate) struct PairRings {
    pub behind: Vec<f32>,
    pub low: Vec<f32>,
}

impl Default for PairRings {
    fn default() -> Self {
        Self {
            behind: vec![0.0; RING * LANES],
            low: vec![0.0; RING * LANES],
        }
    }
}

impl PairRings {
    /// The horizon slopes of sample `s` behind (towards sample 0) and ahead (towards the
    /// end), once [`search_pairs`] has searched every sample up to `s + W` or to the closing
    /// sentinel: the same bits as `sweep_window` over the samples in order, and over them
    /// reversed.
    #[inline(always)]
    pub(crate) fn horizons(&self, s: usize) -> (&[f32; LANES], [f32; LANES]) {
        let at = (s % RING) * LANES..(s % RING + 1) * LANES;
        let behind = self.behind[at.clone()].try_into().expect("LANES values");
        let low: &[f32; LANES] = self.low[at].try_into().expect("LANES values");
        // `0 − x` is `−x` exactly, and `+0` for a zero either way.
        (
            behind,
            low.map(|x| (0.0 - x).clamp(NO_HORIZON, -NO_HORIZON)),
        )
    }
}

/// The direct search of a line (sample-major, `LANES` values per sample, sample 0 the
/// sentinel, `W = inv_dist.len() − 1 ≤` [`DIRECT_WINDOW`]) for the samples `lo ..= hi`,
/// with the kernels of `v`'s level: every pair of samples `j < i` with `lo ≤ i ≤ hi` and
/// `i − j ≤ W` gives the slope `t = (z_j − z_i)·inv_dist[i − j]`, which is the slope of `j`
/// seen from `i` and, negated exactly, that of `i` seen from `j`. So each sample `i` gets its
/// horizon behind (the largest `t`, clamped, as `sweep_window`) in the ring `behind`, and
/// each earlier sample `j` the least `t` so far in `low` (a sample's own slot starts at `+∞`
/// when it is searched).
///
/// A line is searched in order, each call's `lo` the previous call's `hi + 1`. The results of
/// sample `s` are complete once the samples up to `s + W` (or to the closing sentinel) are
/// searched, and stay in the rings until sample `s + RING` is: take them
/// ([`PairRings::horizons`]) in between.
#[inline(always)]
pub(crate) fn search_pairs<V: Vector>(
    v: V,
    z: &[f32],
    inv_dist: &[f32],
    lo: usize,
    hi: usize,
    rings: &mut PairRings,
) {
    assert!(inverse_distances_window(inv_dist) <= DIRECT_WINDOW);
    let (behind, low) = (&mut rings.behind, &mut rings.low);
    if !simd::search::search_pairs(v, z, inv_dist, lo, hi, behind, low) {
        search_pairs_portable(z, inv_dist, lo, hi, behind, low);
    }
}

/// The portable kernel of [`search_pairs`], one sample and lane after the other.
fn search_pairs_portable(
    z: &[f32],
    inv_dist: &[f32],
    lo: usize,
    hi: usize,
    behind: &mut [f32],
    low: &mut [f32],
) {
    assert!(lo >= 1 && (hi + 1) * LANES <= z.len() && !inv_dist.is_empty());
    let w = inv_dist.len() - 1;
    let slot = |s: usize| (s % RING) * LANES;
    for i in lo..=hi {
        for l in 0..LANES {
            low[slot(i) + l] = f32::INFINITY;
            let zi = z[i * LANES + l];
            let mut best = f32::NEG_INFINITY;
            for j in i.saturating_sub(w)..i {
                let t = (z[j * LANES + l] - zi) * inv_dist[i - j];
                best = if t > best { t } else { best };
                let am = &mut low[slot(j) + l];
                *am = if t < *am { t } else { *am };
            }
            behind[slot(i) + l] = best.clamp(NO_HORIZON, -NO_HORIZON) + 0.0;
        }
    }
}

/// The buffers of one group's sweep (see [`sweep`]).
pub(crate) struct SweepBuffers<'a> {
    pub z: &'a [f32],
    pub hull: &'a mut [f32],
    pub out: &'a mut [f32],
}

/// [`sweep`] of `P` groups of the same length at once (the same results; on AVX-512 the
/// groups' walks overlap each other's waits).
#[inline(always)]
pub(crate) fn sweep_many<V: Vector, const P: usize>(
    v: V,
    mut groups: [SweepBuffers; P],
    spec: SweepSpec,
) {
    if !simd::hull::sweep_many(v, &mut groups, spec) {
        for g in groups {
            sweep(v, g.z, spec, g.hull, g.out);
        }
    }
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
    simd::hull::check(z, &spec, hull, out);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Isa, Kernel, SimdLevel};

    fn lcg(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32) / (1u64 << 24) as f32
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|v| v.to_bits()).collect()
    }

    /// [`sweep`] of one group, then [`sweep_many`] of the group and `z2`, at one level.
    struct Sweeps<'a> {
        z: &'a [f32],
        z2: &'a [f32],
        spec: SweepSpec<'a>,
        outputs: usize,
    }

    impl Kernel for Sweeps<'_> {
        type Output = (Vec<f32>, Vec<f32>, Vec<f32>);

        fn run<V: Vector>(self, v: V) -> Self::Output {
            let (mut hull, mut hull2) = (
                vec![0.0; HULL * self.z.len()],
                vec![0.0; HULL * self.z.len()],
            );
            let mut one = vec![0.0; self.outputs];
            sweep(v, self.z, self.spec, &mut hull, &mut one);
            let (mut a, mut b) = (vec![0.0; self.outputs], vec![0.0; self.outputs]);
            sweep_many(
                v,
                [
                    SweepBuffers {
                        z: self.z,
                        hull: &mut hull,
                        out: &mut a,
                    },
                    SweepBuffers {
                        z: self.z2,
                        hull: &mut hull2,
                        out: &mut b,
                    },
                ],
                self.spec,
            );
            (one, a, b)
        }
    }

    #[test]
    fn every_level_agrees_with_the_scalar_kernel_bit_for_bit() {
        let mut seed = 7;
        for &(n, skip, window) in &[
            (1usize, 0usize, usize::MAX),
            (300, 40, usize::MAX),
            (257, 0, 120),
            (400, 130, 130),
            (300, 32, 22),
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
            let outputs = (n - skip.min(n)) * LANES;
            let mut hull = vec![0.0; HULL * z.len()];
            let mut expected = vec![0.0; outputs];
            sweep_scalar(&z, spec, &mut hull, &mut expected);
            // Paired with another line group (reversed samples).
            let mut z2 = z.clone();
            z2[LANES..].reverse();
            let mut expected2 = vec![0.0; outputs];
            sweep_scalar(&z2, spec, &mut hull, &mut expected2);
            for level in SimdLevel::ALL {
                if !level.is_supported() {
                    println!("{level}: not supported by this CPU, skipped");
                    continue;
                }
                let sweeps = Sweeps {
                    z: &z,
                    z2: &z2,
                    spec,
                    outputs,
                };
                let (one, a, b) = Isa::new(level).run(sweeps);
                assert_eq!(bits(&one), bits(&expected), "{level}, n={n}");
                assert_eq!(bits(&a), bits(&expected), "{level}, n={n}: pair, first");
                assert_eq!(bits(&b), bits(&expected2), "{level}, n={n}: pair, second");
            }
        }
    }

    #[test]
    fn direct_search_finds_the_hulls_horizon() {
        let mut seed = 11;
        // Lines shorter and longer than the window, with and without warm-up samples, and
        // windows of one sample, of the diagonal's default (32 texels at step √2) and the
        // longest searched directly.
        for &(n, skip, window, step) in &[
            (1usize, 0usize, 1usize, 1.0f32),
            (5, 0, 22, std::f32::consts::SQRT_2),
            (300, 0, 22, std::f32::consts::SQRT_2),
            (300, 32, 32, 1.0),
            (97, 9, 9, 1.25),
            (40, 40, DIRECT_WINDOW, 1.0),
            (500, 0, DIRECT_WINDOW, 1.1),
        ] {
            let mut z = vec![SENTINEL; (n + 1) * LANES];
            for v in &mut z[LANES..] {
                *v = lcg(&mut seed) * 20.0;
            }
            // A plateau: equal heights give slopes of exactly zero.
            for v in &mut z[LANES * (n / 2 + 1)..LANES * (n / 2 + 1 + n.min(8) / 2)] {
                *v = 3.0;
            }
            let inv = inverse_distances(step, window);
            let spec = SweepSpec {
                step,
                inv_dist: &inv,
                skip,
            };
            let outputs = n.saturating_sub(skip) * LANES;
            let mut expected = vec![0.0; outputs];
            sweep_window(&z, spec, &mut expected);
            // The hull (an independent algorithm) finds the same horizon; its tangent is a
            // quotient, the search's a product with the tabled reciprocal.
            let mut hull = vec![0.0; HULL * z.len()];
            let mut by_hull = vec![0.0; outputs];
            sweep_scalar(&z, spec, &mut hull, &mut by_hull);
            for (k, (&a, &b)) in expected.iter().zip(&by_hull).enumerate() {
                assert!(
                    (a - b).abs() <= 4.0 * f32::EPSILON * b.abs().max(1e-3),
                    "n={n} window={window} output {k}: search {a}, hull {b}"
                );
            }
        }
    }

    /// [`search_pairs`] of a whole line (`z`, samples `first ..= end`, `end` the closing
    /// sentinel) in calls of `chunk` samples at one level, each sample's horizons taken once
    /// its window ahead is searched, as the driver does.
    struct Pairs<'a> {
        z: &'a [f32],
        inv: &'a [f32],
        first: usize,
        chunk: usize,
        /// Search with [`simd::search::search_pairs_in_blocks_of_eight`] instead of the
        /// level's kernel (the level must be AVX2).
        blocks_of_eight: bool,
    }

    impl Kernel for Pairs<'_> {
        type Output = (Vec<f32>, Vec<f32>);

        fn run<V: Vector>(self, v: V) -> Self::Output {
            let end = self.z.len() / LANES - 1;
            let w = self.inv.len() - 1;
            let mut rings = PairRings::default();
            // Stale values in the rings must not matter.
            rings.behind.fill(f32::NAN);
            rings.low.fill(-7.0);
            let (mut behind, mut ahead) = (Vec::new(), Vec::new());
            let (mut next, mut due) = (self.first, self.first);
            while due < end {
                let hi = (next + self.chunk - 1).min(end);
                if self.blocks_of_eight {
                    let (behind, low) = (&mut rings.behind, &mut rings.low);
                    let done = simd::search::search_pairs_in_blocks_of_eight(
                        self.z, self.inv, next, hi, behind, low,
                    );
                    assert!(done, "AVX2 is supported");
                } else {
                    search_pairs(v, self.z, self.inv, next, hi, &mut rings);
                }
                next = hi + 1;
                let ready = if hi == end {
                    end - 1
                } else {
                    hi.saturating_sub(w)
                };
                for s in due..=ready {
                    let (b, a) = rings.horizons(s);
                    behind.extend_from_slice(b);
                    ahead.extend_from_slice(&a);
                }
                due = due.max(ready + 1);
            }
            (behind, ahead)
        }
    }

    #[test]
    fn the_pair_search_finds_both_sides_as_the_two_sweeps() {
        let mut seed = 5;
        for &(n, window, step, first) in &[
            (1usize, 1usize, 1.0f32, 1usize),
            (40, 0, std::f32::consts::SQRT_2, 1),
            (7, 22, std::f32::consts::SQRT_2, 1),
            (300, 22, std::f32::consts::SQRT_2, 1),
            (300, 32, 1.0, 33),
            (300, 3, 1.0, 1),
            (61, DIRECT_WINDOW, 1.1, 1),
            (700, DIRECT_WINDOW, 1.0, 97),
        ] {
            // Samples 1 ..= n between the sentinels at 0 and n + 1.
            let mut z = vec![SENTINEL; (n + 2) * LANES];
            for v in &mut z[LANES..(n + 1) * LANES] {
                *v = lcg(&mut seed) * 20.0 - 25.0;
            }
            // Two plateaus above everything else, whose samples' horizons are slopes of zero:
            // one of +0 and −0 (a zero slope of either sign), one of equal heights.
            for (t, v) in z[LANES * (n / 2 + 1)..LANES * (n / 2 + 1 + n.min(8) / 2)]
                .iter_mut()
                .enumerate()
            {
                *v = if t % 3 == 0 { -0.0 } else { 0.0 };
            }
            for v in &mut z[LANES * (n / 5 + 1)..LANES * (n / 5 + 1 + n.min(6) / 2)] {
                *v = 3.0;
            }
            let inv = inverse_distances(step, window);
            let spec = SweepSpec {
                step,
                inv_dist: &inv,
                skip: first - 1,
            };
            // The definition, both ways: forwards over 0 ..= n, backwards over the reversed
            // samples.
            let outputs = (n + 1 - first) * LANES;
            let mut behind = vec![0.0; outputs];
            sweep_window(&z[..(n + 1) * LANES], spec, &mut behind);
            let mut reversed = vec![SENTINEL; (n + 1) * LANES];
            for t in 1..=n {
                let src = &z[(n + 1 - t) * LANES..(n + 2 - t) * LANES];
                reversed[t * LANES..(t + 1) * LANES].copy_from_slice(src);
            }
            let mut ahead_reversed = vec![0.0; n * LANES];
            let all = SweepSpec { skip: 0, ..spec };
            sweep_window(&reversed, all, &mut ahead_reversed);
            let ahead: Vec<f32> = ahead_reversed
                .chunks(LANES)
                .rev()
                .flatten()
                .skip((first - 1) * LANES)
                .copied()
                .collect();
            // Calls of one sample, of a block, of odd lengths and of the driver's length.
            for chunk in [1, 6, 8, 13, 48, RING - window.max(1)] {
                // Every level, and the AVX-512 kernel's blocks on AVX2 (so that they are run
                // where AVX-512 is not).
                let runs = SimdLevel::ALL
                    .into_iter()
                    .map(|level| (level, false))
                    .chain([(SimdLevel::Avx2, true)]);
                for (level, blocks_of_eight) in runs {
                    if !level.is_supported() {
                        continue;
                    }
                    let pairs = Pairs {
                        z: &z,
                        inv: &inv,
                        first,
                        chunk,
                        blocks_of_eight,
                    };
                    let (b, a) = Isa::new(level).run(pairs);
                    let what = format!(
                        "{level}{}, n={n}, window={window}, chunk={chunk}",
                        if blocks_of_eight {
                            " (blocks of eight)"
                        } else {
                            ""
                        }
                    );
                    assert_eq!(bits(&b), bits(&behind), "{what}: behind");
                    assert_eq!(bits(&a), bits(&ahead), "{what}: ahead");
                }
            }
        }
    }
}
