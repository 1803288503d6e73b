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

use super::memory::{zeroed, Plane};
use super::sweep::LANES;
use crate::simd::{runs, Isa, Kernel, Vector};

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
#[cfg(test)]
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

/// [`to_strips`] for `K` planes delivered row by row: `row(y, planes)` writes image row `y` of
/// each plane (`w` values each). The rows are read once, in bands of [`LANES`] rows decoded in
/// parallel, so the source never needs to exist as planes (a packed 8-bit normal map is
/// unpacked band by band). `reuse` are planes of an earlier layout to write into instead of
/// fresh memory (their contents do not matter: every value is written); fresh planes start
/// apart ([`Plane::zeroed`], plane `k` the `k`-th). The values stored are
/// those [`to_strips`] stores for the same planes.
///
/// The values are stored as `T` ([`StripValue::store`]): `f32` unchanged, or `i16` fixed point.
/// `f` and the conversion run compiled for `isa`'s level (the same values on every level).
#[allow(clippy::too_many_arguments)]
pub(crate) fn rows_to_strips<T: StripValue, const K: usize>(
    isa: Isa,
    w: usize,
    h: usize,
    shallow: bool,
    pad: [f32; K],
    row: impl Fn(usize, &mut [&mut [f32]]) + Sync,
    f: impl Fn(&mut [[f32; LANES]; K]) + Sync,
    reuse: Option<[Plane<T>; K]>,
) -> [Plane<T>; K] {
    use rayon::prelude::*;
    let s = Strips::of_image(w, h, shallow);
    let n = s.len();
    let mut dst: [Plane<T>; K] = match reuse {
        Some(mut planes) => {
            planes.iter_mut().for_each(|p| p.fit(n));
            planes
        }
        None => std::array::from_fn(|k| Plane::zeroed(n, k)),
    };
    if n == 0 {
        return dst;
    }
    // What each band of LANES image rows writes: in the shallow layout (major = column) band
    // `b` is strip `b`; in the steep one (major = row) it is the run of its rows in every
    // strip.
    let bands = h.div_ceil(LANES);
    let mut pieces: Vec<[Vec<&mut [T]>; K]> = (0..bands)
        .map(|_| std::array::from_fn(|_| Vec::new()))
        .collect();
    for (k, plane) in dst.iter_mut().enumerate() {
        for (a, strip) in plane.chunks_exact_mut(s.strip_len()).enumerate() {
            if shallow {
                pieces[a][k].push(strip);
            } else {
                for (b, piece) in strip.chunks_mut(LANES * LANES).enumerate() {
                    pieces[b][k].push(piece);
                }
            }
        }
    }
    pieces.into_par_iter().enumerate().for_each_init(
        || vec![0.0f32; K * LANES * w],
        |buf, (b, piece)| {
            isa.run(StripBand {
                buf,
                piece,
                y0: b * LANES,
                w,
                h,
                shallow,
                pad,
                row: &row,
                f: &f,
            })
        },
    );
    dst
}

/// One band of [`LANES`] image rows of [`rows_to_strips`]: its rows decoded into `buf`
/// (`buf[k][r][x]`, plane `k`'s texel `(x, y0 + r)`), then passed through `f` a run at a time
/// and stored into the band's `piece`s. Compiled for the level it runs on, so that the runs'
/// arithmetic and their conversion to `T` are vector code.
struct StripBand<'a, 'p, T, const K: usize, R, F> {
    buf: &'a mut [f32],
    /// Shallow layout: strip `⌊y0/LANES⌋` of every plane; steep: the band's run of every
    /// strip of every plane (`piece[k][a]`, strip `a`).
    piece: [Vec<&'p mut [T]>; K],
    y0: usize,
    w: usize,
    h: usize,
    shallow: bool,
    pad: [f32; K],
    row: &'a R,
    f: &'a F,
}

impl<T, const K: usize, R, F> Kernel for StripBand<'_, '_, T, K, R, F>
where
    T: StripValue,
    R: Fn(usize, &mut [&mut [f32]]),
    F: Fn(&mut [[f32; LANES]; K]),
{
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        let StripBand {
            buf,
            mut piece,
            y0,
            w,
            h,
            shallow,
            pad,
            row,
            f,
        } = self;
        let rows = (h - y0).min(LANES);
        for r in 0..rows {
            let mut planes: Vec<&mut [f32]> = buf
                .chunks_exact_mut(LANES * w)
                .map(|p| &mut p[r * w..(r + 1) * w])
                .collect();
            row(y0 + r, &mut planes);
        }
        let buf = &*buf;
        let mut run = [[0.0f32; LANES]; K];
        if shallow {
            // buf[k][r][x] is plane k's texel (x, y0 + r).
            let at = |k: usize, r: usize, x: usize| buf[(k * LANES + r) * w + x];
            for m in 0..w {
                for (k, r_k) in run.iter_mut().enumerate() {
                    for (o, v) in r_k.iter_mut().enumerate().take(rows) {
                        *v = at(k, o, m);
                    }
                }
                f(&mut run);
                for k in 0..K {
                    run[k][rows..].fill(pad[k]);
                    store(&mut piece[k][0][m * LANES..(m + 1) * LANES], &run[k]);
                }
            }
        } else {
            // Row `r` of the band is `LANES` consecutive texels of each strip.
            for r in 0..rows {
                let src: [&[f32]; K] =
                    std::array::from_fn(|k| &buf[(k * LANES + r) * w..(k * LANES + r + 1) * w]);
                for (a, first) in (0..w).step_by(LANES).enumerate() {
                    let valid = (w - first).min(LANES);
                    for k in 0..K {
                        run[k][..valid].copy_from_slice(&src[k][first..first + valid]);
                    }
                    f(&mut run);
                    for k in 0..K {
                        run[k][valid..].fill(pad[k]);
                        store(&mut piece[k][a][r * LANES..(r + 1) * LANES], &run[k]);
                    }
                }
            }
        }
    }
}

/// `dst[l] = T::store(run[l])`.
#[inline(always)]
fn store<T: StripValue>(dst: &mut [T], run: &[f32; LANES]) {
    let dst: &mut [T; LANES] = dst.try_into().expect("a run of LANES values");
    for (d, &v) in dst.iter_mut().zip(run) {
        *d = T::store(v);
    }
}

/// How a strip layout stores its values.
pub(crate) trait StripValue: Copy + Default + Send + Sync {
    /// The stored form of `v`.
    fn store(v: f32) -> Self;
}

impl StripValue for f32 {
    #[inline(always)]
    fn store(v: f32) -> Self {
        v
    }
}

/// `i16` layouts hold values in `[−1, 1]` (the components of unit normals) in 16-bit fixed
/// point, `round(v · 32767)` ([`UNIT_STEP`]): a step of 3.1·10⁻⁵, a fiftieth of an 8-bit normal
/// map's step and about that of a 16-bit one, in 2 bytes instead of 4.
impl StripValue for i16 {
    #[inline(always)]
    fn store(v: f32) -> Self {
        // Rounded half away from zero, saturated, NaN to 0: the value of
        // `(x + 0.5f32.copysign(x)) as i16`, written out in operations that vectorise (the
        // compiler makes a saturating `as` scalar code). The clamped integral value `c` is
        // converted exactly by the bits of `c + 1.5·2²³`, whose low 16 bits are `c`'s two's
        // complement (exact for |c| ≤ 2²²).
        let x = v / UNIT_STEP;
        let t = (x + 0.5f32.copysign(x)).trunc();
        let c = t.max(f32::from(i16::MIN)).min(f32::from(i16::MAX));
        let k = (c + 12_582_912.0).to_bits() as i32 - 0x4B40_0000;
        if t.is_nan() {
            0
        } else {
            k as i16
        }
    }
}

/// The step of the fixed point of `i16` layouts: stored value `k` means `k · UNIT_STEP`.
pub(crate) const UNIT_STEP: f32 = 1.0 / 32767.0;

/// The `LANES` values at minor indices `first ..` (`first + LANES ≤ N`) of major index `m` of
/// the `i16` layout `src` (see [`UNIT_STEP`]), as `f32`: the end of one strip's row and the
/// start of the next's.
#[inline(always)]
pub(crate) fn read_unit_run<V: Vector>(
    v: V,
    src: &[i16],
    s: Strips,
    m: usize,
    first: usize,
) -> [f32; LANES] {
    let o = first % LANES;
    let at = s.index(m, first - o);
    runs::unit_run_in(v, src, at, at + s.strip_len(), o, UNIT_STEP)
}

/// The plane `src`, in the strip layout of steep (`shallow = false`) or shallow directions,
/// in the other layout, written into `dst` (resized; its contents do not matter). Each
/// `LANES × LANES` tile is a block of `LANES²` consecutive values in both layouts, transposed;
/// the padding of the result is 0. Parallel over the result's strips.
pub(crate) fn to_other_layout(
    src: &[f32],
    w: usize,
    h: usize,
    shallow: bool,
    mut dst: Plane<f32>,
) -> Plane<f32> {
    use rayon::prelude::*;
    let (from, to) = (
        Strips::of_image(w, h, shallow),
        Strips::of_image(w, h, !shallow),
    );
    assert_eq!(src.len(), from.len());
    dst.fit(to.len());
    if to.len() == 0 {
        return dst;
    }
    // Strip b of the result holds the source's major indices b·LANES ..; within it, major
    // index i (the source's minor) has the LANES values of those source majors.
    dst.par_chunks_mut(to.strip_len())
        .enumerate()
        .for_each(|(b, strip)| {
            let majors = (from.major - b * LANES).min(LANES);
            for a in 0..from.minor.div_ceil(LANES) {
                let minors = (from.minor - a * LANES).min(LANES);
                let tile = &src[a * from.strip_len() + b * LANES * LANES..][..majors * LANES];
                for il in 0..minors {
                    let out = &mut strip[(a * LANES + il) * LANES..][..LANES];
                    for (ml, o) in out.iter_mut().enumerate() {
                        *o = if ml < majors {
                            tile[ml * LANES + il]
                        } else {
                            0.0
                        };
                    }
                }
            }
        });
    dst
}

/// Whether a `w × h` image's two layouts are each other's transpose tile for tile, in the
/// same memory: a square whose side is a multiple of [`LANES`] (no padding), as
/// [`transpose_in_place`] needs.
pub(crate) fn transposes_in_place(w: usize, h: usize) -> bool {
    w == h && w.is_multiple_of(LANES)
}

/// The plane `p` of an image for which [`transposes_in_place`] holds, turned in place from
/// one strip layout into the other (either way: for a square the transposition is its own
/// inverse). Both layouts are grids of `LANES × LANES` tiles of `LANES²` consecutive values:
/// texel `(x, y)` is in the tile at grid position `(⌊x/L⌋, ⌊y/L⌋)` of the steep layout (offset
/// `⌊x/L⌋·(N·L) + ⌊y/L⌋·L²`), row `y mod L`, column `x mod L`, and in the tile at the mirrored
/// position `(⌊y/L⌋, ⌊x/L⌋)` of the shallow one, row `x mod L`, column `y mod L`. So each pair
/// of mirrored tiles is swapped and both are transposed, and each tile on the diagonal is
/// transposed where it is. Parallel over the pairs; the values are moved, never computed,
/// so the result is what [`to_other_layout`] writes, without a second plane.
pub(crate) fn transpose_in_place<T: Copy + Send>(p: &mut [T], n: usize) {
    use rayon::prelude::*;
    const TILE: usize = LANES * LANES;
    assert!(n.is_multiple_of(LANES) && p.len() == n * n);
    let tiles = n / LANES;
    // Tile (a, b) is `grid[a·tiles + b]`; each pair is taken out of the grid once.
    let mut grid: Vec<Option<&mut [T]>> = p.chunks_exact_mut(TILE).map(Some).collect();
    let mut pairs = Vec::with_capacity(tiles * (tiles + 1) / 2);
    for a in 0..tiles {
        let diagonal = grid[a * tiles + a].take().expect("each tile is taken once");
        pairs.push((diagonal, None));
        for b in a + 1..tiles {
            let t = grid[a * tiles + b].take().expect("each tile is taken once");
            let u = grid[b * tiles + a].take().expect("each tile is taken once");
            pairs.push((t, Some(u)));
        }
    }
    pairs.into_par_iter().with_min_len(64).for_each(|(t, u)| {
        let t: &mut [T; TILE] = t.try_into().expect("a tile");
        match u {
            None => transpose_tile(t),
            Some(u) => {
                let u: &mut [T; TILE] = u.try_into().expect("a tile");
                std::mem::swap(t, u);
                transpose_tile(t);
                transpose_tile(u);
            }
        }
    });
}

/// One `LANES × LANES` tile (row-major) transposed in place.
#[inline(always)]
fn transpose_tile<T: Copy>(t: &mut [T; LANES * LANES]) {
    for r in 0..LANES {
        for c in r + 1..LANES {
            t.swap(r * LANES + c, c * LANES + r);
        }
    }
}

/// One plane in the strip layout, unchanged (see [`to_strips`]).
#[cfg(test)]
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
/// (each with its `shallow` flag, see [`to_strips`]) mapped through `f`. Built in parallel,
/// in `reuse` when it holds at least `w·h` values (a plane that is done with, whose pages are
/// already mapped; its contents do not matter, and what it holds beyond `w·h` is given back),
/// else in fresh memory.
pub(crate) fn from_strips(
    parts: &[(&[f32], bool)],
    w: usize,
    h: usize,
    f: impl Fn(f32) -> f32 + Sync,
    reuse: Vec<f32>,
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
    let mut out = if reuse.len() >= w * h {
        let mut out = reuse;
        out.truncate(w * h);
        out.shrink_to_fit();
        out
    } else {
        drop(reuse);
        zeroed(w * h)
    };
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
/// in strip `⌊i0/LANES⌋` and the next), with the kernel of `v`'s level (the arithmetic is the
/// same on every level, so the result is too).
#[inline(always)]
pub(crate) fn lerp_run<V: Vector>(
    v: V,
    heights: &[f32],
    s: Strips,
    m: usize,
    i0: usize,
    f: f32,
) -> [f32; LANES] {
    let o = i0 % LANES;
    let a = s.index(m, i0 - o);
    runs::lerp_run_in(v, heights, a, a + s.strip_len(), o, f)
}

/// The `LANES` values at minor indices `first ..` (`first + LANES ≤ N`) of major index `m`
/// of the layout `src`: the end of one strip's row and the start of the next's.
#[cfg(test)]
#[inline(always)]
pub(crate) fn read_run<V: Vector>(
    v: V,
    src: &[f32],
    s: Strips,
    m: usize,
    first: usize,
) -> [f32; LANES] {
    let o = first % LANES;
    let a = s.index(m, first);
    runs::read_run(v, src, a, a - o + s.strip_len(), o)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Isa, Kernel, SimdLevel};

    /// Every interpolated and plain run of `l` at one level.
    struct Runs<'a> {
        l: &'a [f32],
        s: Strips,
    }

    impl Kernel for Runs<'_> {
        type Output = Vec<([f32; LANES], [f32; LANES])>;

        fn run<V: Vector>(self, v: V) -> Self::Output {
            let mut all = Vec::new();
            for m in 0..self.s.major {
                for i0 in 0..self.s.minor.saturating_sub(LANES) {
                    let lerp = lerp_run(v, self.l, self.s, m, i0, 0.25);
                    all.push((lerp, read_run(v, self.l, self.s, m, i0)));
                }
            }
            all
        }
    }

    /// Every fixed-point run of `l` at one level.
    struct UnitRuns<'a> {
        l: &'a [i16],
        s: Strips,
    }

    impl Kernel for UnitRuns<'_> {
        type Output = Vec<[f32; LANES]>;

        fn run<V: Vector>(self, v: V) -> Self::Output {
            let mut all = Vec::new();
            for m in 0..self.s.major {
                for i0 in 0..self.s.minor.saturating_sub(LANES) {
                    all.push(read_unit_run(v, self.l, self.s, m, i0));
                }
            }
            all
        }
    }

    #[test]
    fn fixed_point_rounds_to_the_nearest_step_and_saturates() {
        for (v, k) in [
            (0.0f32, 0i16),
            (1.0, 32767),
            (-1.0, -32767),
            (0.4 * UNIT_STEP, 0),
            (0.6 * UNIT_STEP, 1),
            (-0.6 * UNIT_STEP, -1),
            (2.0, i16::MAX),
            (-2.0, i16::MIN),
            (f32::NAN, 0),
            (-f32::NAN, 0),
            (f32::INFINITY, i16::MAX),
            (f32::NEG_INFINITY, i16::MIN),
            (1e30, i16::MAX),
            (-1e30, i16::MIN),
            (32767.4 * UNIT_STEP, i16::MAX),
            (-32768.4 * UNIT_STEP, i16::MIN),
            (-32767.6 * UNIT_STEP, i16::MIN),
        ] {
            assert_eq!(i16::store(v), k, "{v}");
        }
        // The definition, `as` rounding and saturating, on a spread of bit patterns (every
        // sign and exponent) and on the values around each step's rounding point.
        let definition = |v: f32| {
            let x = v / UNIT_STEP;
            (x + 0.5f32.copysign(x)) as i16
        };
        let spread = (0..u32::MAX).step_by(65_537).map(f32::from_bits);
        let edges = (-33_000i32..33_000).flat_map(|k| {
            let v = (k as f32 + 0.5) * UNIT_STEP;
            [v, v.next_down(), v.next_up()]
        });
        for v in spread.chain(edges) {
            assert_eq!(i16::store(v), definition(v), "{v:e}");
        }
    }

    #[test]
    fn strips_round_trip_and_index() {
        for (w, h) in [
            (1usize, 1usize),
            (17, 3),
            (5, 40),
            (33, 35),
            (40, 16),
            (16, 33),
            (16, 16),
            (48, 48),
        ] {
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
                // Runs of LANES neighbours, interpolated and read on every level.
                let mut expected = Vec::new();
                for m in 0..s.major {
                    for i0 in 0..s.minor.saturating_sub(LANES) {
                        let h = |k: usize| l[s.index(m, i0 + k)];
                        let lerp = std::array::from_fn(|k| h(k) + (h(k + 1) - h(k)) * 0.25);
                        expected.push((lerp, std::array::from_fn(h)));
                    }
                }
                for level in SimdLevel::ALL {
                    if !level.is_supported() {
                        println!("{level}: not supported by this CPU, skipped");
                        continue;
                    }
                    assert_eq!(Isa::new(level).run(Runs { l: &l, s }), expected, "{level}");
                }
                // Row by row, into fresh or reused (wrong-sized, dirty) buffers: the same values.
                // On every level, and in fixed point (saturated where out of range).
                let rows = |y: usize, planes: &mut [&mut [f32]]| {
                    planes[0].copy_from_slice(&src[y * w..(y + 1) * w]);
                    planes[1].copy_from_slice(&neg[y * w..(y + 1) * w]);
                };
                let map = |[a, b]: &mut [[f32; LANES]; 2]| {
                    for l in 0..LANES {
                        (a[l], b[l]) = (a[l] - b[l], 3.0 * b[l]);
                    }
                };
                let fixed = [&p, &q].map(|v| v.iter().map(|&v| i16::store(v)).collect::<Vec<_>>());
                for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
                    let isa = Isa::new(level);
                    // Fresh planes, or dirty ones too short or too long, starting at their
                    // buffers' starts or a few lines into them.
                    let dirty = |n: usize, k: usize| {
                        let mut plane = Plane::zeroed(n, k);
                        plane.fill(9.0);
                        plane
                    };
                    for reuse in [
                        None,
                        Some([dirty(3, 0), dirty(s.len() + 40, 1)]),
                        Some([dirty(1, 2), dirty(s.len(), 0)]),
                    ] {
                        let by_rows =
                            rows_to_strips(isa, w, h, shallow, [0.0, 7.0], rows, map, reuse);
                        let by_rows = by_rows.each_ref().map(|p| &p[..]);
                        assert_eq!(by_rows, [&p[..], &q[..]], "{w}x{h} {shallow} {level}");
                    }
                    let by_rows =
                        rows_to_strips::<i16, 2>(isa, w, h, shallow, [0.0, 7.0], rows, map, None);
                    let (by_rows, fixed) = (by_rows.each_ref(), fixed.each_ref());
                    assert_eq!(
                        by_rows.map(|p| &p[..]),
                        fixed.map(|v| &v[..]),
                        "{w}x{h} {shallow}"
                    );
                }
                // Into the other layout: what building that layout gives (padding 0).
                let other = plane_to_strips(&src, w, h, !shallow, 0.0);
                let mut dirty = Plane::zeroed(5, 1);
                dirty.fill(7.0);
                assert_eq!(&to_other_layout(&l, w, h, shallow, dirty)[..], &other[..]);
                // Fixed-point runs, read on every level: the stored values, converted.
                let units: Vec<i16> = l.iter().map(|v| i16::store(v / 4096.0)).collect();
                let mut expected = Vec::new();
                for m in 0..s.major {
                    for i0 in 0..s.minor.saturating_sub(LANES) {
                        let run: [f32; LANES] =
                            std::array::from_fn(|k| units[s.index(m, i0 + k)] as f32 * UNIT_STEP);
                        expected.push(run);
                    }
                }
                for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
                    let got = Isa::new(level).run(UnitRuns { l: &units, s });
                    assert_eq!(got, expected, "{level}");
                }
                if transposes_in_place(w, h) {
                    let mut turned = l.clone();
                    transpose_in_place(&mut turned, w);
                    assert_eq!(turned, other, "{w}x{h} shallow {shallow}");
                    let mut units_turned = units.clone();
                    transpose_in_place(&mut units_turned, w);
                    let units_other: Vec<i16> =
                        other.iter().map(|v| i16::store(v / 4096.0)).collect();
                    assert_eq!(units_turned, units_other);
                }
                // Into fresh memory, or into a plane too short or long (dirty, cut to size).
                for reuse in [Vec::new(), vec![9.0; w * h - 1], vec![9.0; w * h + 40]] {
                    let parts = [(&l[..], shallow), (&l[..], shallow)];
                    let back = from_strips(&parts, w, h, |v| v + 0.5, reuse);
                    assert_eq!(back.len(), w * h);
                    assert!(back.iter().zip(&src).all(|(b, s)| *b == 2.0 * s + 0.5));
                }
            }
        }
    }
}
