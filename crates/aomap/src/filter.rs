//! Separable low-level filters on [`ScalarMap`]s and [`NormalMap`]s: box and Gaussian blur,
//! high-pass.
//!
//! * [`box_blur`] — the mean over a `(2r + 1) × (2r + 1)` window, as two 1-D running sums (cost
//!   independent of `r`).
//! * [`gaussian_blur`] — for `σ ≥ 2`, three box passes whose widths are chosen so that their
//!   combined variance equals `σ²` (Kovesi, "Fast Almost-Gaussian Filtering", DICTA 2010): a
//!   piecewise-quadratic kernel within a few percent of the Gaussian, at a cost of six running
//!   sums per texel whatever `σ`. Below 2 texels odd box widths are too coarse to hit `σ`, and a
//!   sampled Gaussian kernel (truncated at 3σ, normalised) is applied directly.
//! * [`high_pass`] — `m − gaussian_blur(m, σ)`: removes the structure wider than about `σ`.
//! * [`blur_normals`] — the three planes blurred and the result renormalised.
//!
//! Samples beyond the border follow [`Wrap`]: `Repeat` tiles (windows wider than the image wrap
//! around as often as needed), `Clamp` repeats the edge texel. The box passes filter blocks of
//! 32 lanes in parallel (a strip of columns, or a band of rows transposed), each box a running
//! `f64` window sum vectorised across the lanes and compiled for the [`crate::simd`] level.
//! The sampled kernel filters rows in parallel; for its vertical pass the columns are gathered a
//! slice of the image at a time into a buffer where each is contiguous (`columns_pass`), so it is
//! a row pass as well, without a transposed copy of the whole plane. [`blur_transfer`] gives
//! the blur's eigenvalues on a periodic axis (the height integration applies a high-pass in its
//! spectrum with them).

use crate::columns;
use crate::error::{require_finite, Result};
use crate::normal_map::NormalMap;
use crate::rows::NormalRows;
use crate::scalar_map::ScalarMap;
use crate::simd::{Isa, Kernel, Vector};
use crate::wrap::Wrap;
use rayon::prelude::*;

/// Mean over the `(2r + 1) × (2r + 1)` window around every texel.
pub fn box_blur(map: &ScalarMap, radius: usize, wrap: Wrap) -> ScalarMap {
    separable(map, &[radius], wrap)
}

/// Gaussian blur of standard deviation `sigma` texels (three box passes, see the module
/// documentation). `sigma ≤ 0` returns a copy; non-finite `sigma` is an error.
pub fn gaussian_blur(map: &ScalarMap, sigma: f32, wrap: Wrap) -> Result<ScalarMap> {
    require_finite("sigma", sigma as f64)?;
    if sigma >= 2.0 {
        return Ok(separable(map, &box_radii(sigma as f64), wrap));
    }
    if sigma <= 0.0 {
        return Ok(map.clone());
    }
    let (r, k) = sampled_kernel(sigma);
    let (w, h) = (map.width(), map.height());
    let conv = |data: &mut [f32], n: usize| {
        data.par_chunks_mut(n)
            .for_each_init(Vec::new, |ext, row| convolve_row(row, &k, r, wrap, ext))
    };
    let mut data = map.data().to_vec();
    conv(&mut data, w);
    columns_pass(&mut data, w, h, |col, ext| {
        convolve_row(col, &k, r, wrap, ext)
    });
    ScalarMap::from_vec(w, h, data)
}

/// The transfer function of [`gaussian_blur`] of `sigma` along a periodic axis of `n` texels:
/// the blur's eigenvalue `B(k)` at each frequency `k` of `0..n` (the DFT of its kernel; the
/// blur is a real, symmetric circular convolution, so `B` is real).
///
/// For `σ ≥ 2` the product over the three boxes of radius `r` of the Dirichlet kernel
/// `sin((2r + 1)πk/n) / ((2r + 1)·sin(πk/n))` (1 at `k = 0`), for smaller σ the sampled
/// kernel's `Σ_t k_t·cos(2πtk/n)`, for `σ ≤ 0` (no blur) 1. Windows wider than the axis
/// wrap as the spatial filter's do. Computed in `f64`.
pub fn blur_transfer(n: usize, sigma: f32) -> Vec<f32> {
    let angle = |k: usize, t: f64| 2.0 * std::f64::consts::PI * t * k as f64 / n as f64;
    (0..n)
        .map(|k| {
            let b = if sigma >= 2.0 {
                box_radii(sigma as f64)
                    .into_iter()
                    .map(|r| {
                        let width = (2 * r + 1) as f64;
                        let half = std::f64::consts::PI * k as f64 / n as f64;
                        if k == 0 || half.sin() == 0.0 {
                            1.0
                        } else {
                            (width * half).sin() / (width * half.sin())
                        }
                    })
                    .product::<f64>()
            } else if sigma > 0.0 {
                let (r, kernel) = sampled_kernel(sigma);
                kernel
                    .iter()
                    .enumerate()
                    .map(|(i, &kt)| kt as f64 * angle(k, i as f64 - r as f64).cos())
                    .sum::<f64>()
            } else {
                1.0
            };
            b as f32
        })
        .collect()
}

/// `map − gaussian_blur(map, sigma)`: the structure finer than about `sigma` texels.
pub fn high_pass(map: &ScalarMap, sigma: f32, wrap: Wrap) -> Result<ScalarMap> {
    // The blur's buffer becomes the result.
    let mut out = gaussian_blur(map, sigma, wrap)?;
    out.data_mut()
        .par_iter_mut()
        .zip(map.data().par_iter())
        .for_each(|(l, &v)| *l = v - *l);
    Ok(out)
}

/// The normal map with each plane Gaussian-blurred (`sigma` texels, addressed with the map's
/// [`NormalRows::wrap`]) and every normal renormalised (a zero result becomes `(0, 0, 1)`); the
/// result keeps the wrap.
///
/// Below σ = 2 the blur is computed band by band ([`SmoothedNormals`]), so no full-size
/// temporary exists beside the result.
pub fn blur_normals<N: NormalRows + ?Sized>(map: &N, sigma: f32) -> Result<NormalMap> {
    let (w, h) = (map.width(), map.height());
    let wrap = map.wrap();
    if let Some(smooth) = SmoothedNormals::new(map, sigma)? {
        let (mut x, mut y, mut z) = (
            vec![0.0f32; w * h],
            vec![0.0f32; w * h],
            vec![0.0f32; w * h],
        );
        let band = w.max(1) * BAND_ROWS;
        x.par_chunks_mut(band)
            .zip(y.par_chunks_mut(band))
            .zip(z.par_chunks_mut(band))
            .enumerate()
            .for_each(|(b, ((xs, ys), zs))| smooth.decode_rows_into(b * BAND_ROWS, xs, ys, zs));
        return Ok(NormalMap::from_planes(w, h, x, y, z)?.with_wrap(wrap));
    }
    // The planes, decoded from the rows in one pass, then each blurred in turn.
    let (mut x, mut y, mut z) = (
        vec![0.0f32; w * h],
        vec![0.0f32; w * h],
        vec![0.0f32; w * h],
    );
    let row = w.max(1);
    x.par_chunks_mut(row)
        .zip(y.par_chunks_mut(row))
        .zip(z.par_chunks_mut(row))
        .enumerate()
        .for_each(|(r, ((xs, ys), zs))| map.decode_row_into(r, xs, ys, zs));
    let blur = |p: Vec<f32>| -> Result<Vec<f32>> {
        let m = ScalarMap::from_vec(w, h, p)?;
        Ok(gaussian_blur(&m, sigma, wrap)?.into_vec())
    };
    let (mut x, mut y, mut z) = (blur(x)?, blur(y)?, blur(z)?);
    x.par_iter_mut()
        .zip(y.par_iter_mut())
        .zip(z.par_iter_mut())
        .for_each(|((x, y), z)| [*x, *y, *z] = unit_normal([*x, *y, *z]));
    Ok(NormalMap::from_planes(w, h, x, y, z)?.with_wrap(wrap))
}

/// Rows a band of [`SmoothedNormals`] covers when a whole map is made from it.
const BAND_ROWS: usize = 64;

/// The renormalisation of a blurred normal (as [`NormalMap::normalized`]).
#[inline(always)]
fn unit_normal(n: [f32; 3]) -> [f32; 3] {
    crate::normal_map::unit_or(n, [0.0, 0.0, 1.0])
}

/// A normal source blurred by the sampled Gaussian of σ < 2 texels and renormalised, computed
/// as it is read: [`blur_normals`]'s values (bit for bit), without storing them.
///
/// A band of rows `y0 .. y0 + n` is made from the `n + 2r` source rows around it (`r = ⌈3σ⌉`,
/// addressed with the source's wrap), each convolved along the row, then the column sums
/// taken row against row, in the same order as [`gaussian_blur`] takes them:
///
/// ```text
/// b(x, y) = Σ_j k_j Σ_i k_i n(x + i − r, y + j − r),   n' = b / |b|
/// ```
///
/// So a consumer that reads the map in bands (the integration of the normals reads bands of
/// up to 64 rows) pays `2r / n` extra row passes, and holds `(n + 2r)` rows of scratch instead
/// of 12 bytes per texel.
pub struct SmoothedNormals<'a, N: ?Sized> {
    map: &'a N,
    r: usize,
    kernel: Vec<f32>,
    /// The level of the band kernel, read when the source is made.
    isa: Isa,
}

impl<'a, N: NormalRows + ?Sized> SmoothedNormals<'a, N> {
    /// `map` blurred by `sigma`, or `None` for σ ≥ 2 (the three-box blur, which needs whole
    /// columns: [`blur_normals`] stores it). σ ≤ 0 is no blur (the normals renormalised);
    /// non-finite σ is an error.
    pub fn new(map: &'a N, sigma: f32) -> Result<Option<Self>> {
        require_finite("sigma", sigma as f64)?;
        if sigma >= 2.0 {
            return Ok(None);
        }
        let (r, kernel) = if sigma > 0.0 {
            sampled_kernel(sigma)
        } else {
            (0, vec![1.0])
        };
        Ok(Some(Self {
            map,
            r,
            kernel,
            isa: Isa::current(),
        }))
    }
}

impl<N: NormalRows + ?Sized> NormalRows for SmoothedNormals<'_, N> {
    fn width(&self) -> usize {
        self.map.width()
    }
    fn height(&self) -> usize {
        self.map.height()
    }
    fn wrap(&self) -> Wrap {
        self.map.wrap()
    }
    fn borrowed_row(&self, _y: usize) -> Option<[&[f32]; 3]> {
        None
    }
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        self.decode_rows_into(y, xs, ys, zs)
    }
    fn decode_rows_into(&self, y0: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        self.isa.run(SmoothedBand {
            src: self,
            y0,
            out: [xs, ys, zs],
        })
    }
}

/// One band of rows of [`SmoothedNormals`], compiled for the level it runs on.
struct SmoothedBand<'a, 's, N: ?Sized> {
    src: &'s SmoothedNormals<'a, N>,
    y0: usize,
    out: [&'s mut [f32]; 3],
}

impl<N: NormalRows + ?Sized> Kernel for SmoothedBand<'_, '_, N> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        let SmoothedBand {
            src,
            y0,
            out: [xs, ys, zs],
        } = self;
        let (w, h, wrap, r) = (src.width(), src.height(), src.wrap(), src.r);
        if w == 0 || h == 0 {
            return;
        }
        let n = xs.len() / w;
        let span = n + 2 * r;
        // Source rows y0 − r .. y0 + n + r, each convolved along the row.
        let mut rows = Vec::new();
        let [rx, ry, rz] = crate::rows::band_planes(&mut rows, span * w);
        let mut ext = Vec::new();
        for (j, ((x, y), z)) in rx
            .chunks_exact_mut(w)
            .zip(ry.chunks_exact_mut(w))
            .zip(rz.chunks_exact_mut(w))
            .enumerate()
        {
            let at = wrap.index(y0 as isize + j as isize - r as isize, h);
            src.map.decode_row_into(at, x, y, z);
            for plane in [x, y, z] {
                convolve_row(plane, &src.kernel, r, wrap, &mut ext);
            }
        }
        // Down the columns: output row i sums source rows i .. i + 2r of the band, tap by tap,
        // a run of `RUN` texels at a time in registers (the same sums in the same order).
        const RUN: usize = 32;
        for (out, rows) in [(&mut *xs, &*rx), (&mut *ys, &*ry), (&mut *zs, &*rz)] {
            for (i, o) in out.chunks_exact_mut(w).enumerate() {
                let mut runs = o.chunks_exact_mut(RUN);
                for (k, o) in (&mut runs).enumerate() {
                    let mut acc = [-0.0f32; RUN];
                    for (t, &kt) in src.kernel.iter().enumerate() {
                        let at = (i + t) * w + k * RUN;
                        let row: &[f32; RUN] = rows[at..at + RUN].try_into().expect("a run");
                        for (a, &v) in acc.iter_mut().zip(row) {
                            *a += kt * v;
                        }
                    }
                    o.copy_from_slice(&acc);
                }
                let o = runs.into_remainder();
                let x0 = w - o.len();
                o.fill(-0.0);
                for (t, &kt) in src.kernel.iter().enumerate() {
                    let row = &rows[(i + t) * w + x0..(i + t + 1) * w];
                    for (o, &v) in o.iter_mut().zip(row) {
                        *o += kt * v;
                    }
                }
            }
        }
        for ((x, y), z) in xs.iter_mut().zip(ys.iter_mut()).zip(zs.iter_mut()) {
            [*x, *y, *z] = unit_normal([*x, *y, *z]);
        }
    }
}

/// `row[x] = Σ_t k[t]·row[x + t − r]` (addressed with `wrap`), summed in the order of `t` from
/// −0.0 (as `Iterator::sum` does), one tap at a time over the whole row so that it vectorises.
#[inline(always)]
fn convolve_row(row: &mut [f32], k: &[f32], r: usize, wrap: Wrap, ext: &mut Vec<f32>) {
    let n = row.len();
    extended(row, r, wrap, ext);
    row.fill(-0.0);
    for (t, &kt) in k.iter().enumerate() {
        for (o, &v) in row.iter_mut().zip(&ext[t..t + n]) {
            *o += kt * v;
        }
    }
}

/// Radii of the three boxes whose variances add up to `sigma²` as closely as odd widths allow.
fn box_radii(sigma: f64) -> Vec<usize> {
    if sigma <= 0.0 {
        return Vec::new();
    }
    const N: f64 = 3.0;
    let ideal = (12.0 * sigma * sigma / N + 1.0).sqrt();
    let mut wl = ideal.floor() as i64;
    if wl % 2 == 0 {
        wl -= 1;
    }
    let wl = wl.max(1);
    let wlf = wl as f64;
    let m = ((12.0 * sigma * sigma - N * wlf * wlf - 4.0 * N * wlf - 3.0 * N) / (-4.0 * wlf - 4.0))
        .round()
        .clamp(0.0, N) as usize;
    (0..3)
        .map(|i| if i < m { wl } else { wl + 2 })
        .map(|width| (width as usize - 1) / 2)
        .collect()
}

/// Applies the boxes of `radii` along rows, then along columns.
///
/// Both passes run over blocks of [`BLOCK`] lanes: for the columns a strip of neighbouring
/// columns copied row segment by row segment, for the rows a band of rows transposed (each
/// position of the block holds one column of the band). Along the block's length every box is
/// a running window sum in `f64`, vectorised across the lanes ([`box_block`]).
fn separable(map: &ScalarMap, radii: &[usize], wrap: Wrap) -> ScalarMap {
    let (w, h) = (map.width(), map.height());
    let radii: Vec<usize> = radii.iter().copied().filter(|&r| r > 0).collect();
    if radii.is_empty() || w == 0 || h == 0 {
        return map.clone();
    }
    let isa = Isa::current();
    let mut data = map.data().to_vec();
    rows_pass(isa, &mut data, w, &radii, wrap);
    columns_box_pass(isa, &mut data, w, h, &radii, wrap);
    ScalarMap::from_vec(w, h, data).expect("same size as the input")
}

/// Lanes of the blocks [`separable`] filters at a time: 32 `f32` (two cache lines) per
/// position, so a block of a 4096-texel line and its partner (512 KiB each) stay near the
/// core.
const BLOCK: usize = 32;

/// Positions of a band that [`rows_pass`] transposes at a time.
const TILE: usize = 16;

/// Per-worker buffers of [`separable`]: the block, its ping-pong partner and the running sums.
#[derive(Default)]
struct BlockScratch {
    a: Vec<f32>,
    b: Vec<f32>,
    sums: Vec<f64>,
}

/// Box-filters every row (length `w`) of `data` once per radius: bands of up to [`BLOCK`]
/// rows transposed into a block, filtered, and transposed back, in parallel.
fn rows_pass(isa: Isa, data: &mut [f32], w: usize, radii: &[usize], wrap: Wrap) {
    data.par_chunks_mut(w * BLOCK)
        .for_each_init(BlockScratch::default, |s, band| {
            isa.run(RowBand {
                band,
                w,
                s,
                radii,
                wrap,
            })
        });
}

/// One band of [`rows_pass`], compiled for the level it runs on.
struct RowBand<'a> {
    band: &'a mut [f32],
    w: usize,
    s: &'a mut BlockScratch,
    radii: &'a [usize],
    wrap: Wrap,
}

impl Kernel for RowBand<'_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        let RowBand {
            band,
            w,
            s,
            radii,
            wrap,
        } = self;
        let lanes = band.len() / w;
        s.a.resize(w * lanes, 0.0);
        // Transposed in tiles of TILE positions by every lane (a few KiB), both ways.
        for x0 in (0..w).step_by(TILE) {
            let x1 = (x0 + TILE).min(w);
            for (r, row) in band.chunks_exact(w).enumerate() {
                for (x, &v) in (x0..x1).zip(&row[x0..x1]) {
                    s.a[x * lanes + r] = v;
                }
            }
        }
        box_block(s, w, lanes, radii, wrap);
        for x0 in (0..w).step_by(TILE) {
            let x1 = (x0 + TILE).min(w);
            for (r, row) in band.chunks_exact_mut(w).enumerate() {
                for (x, v) in (x0..x1).zip(&mut row[x0..x1]) {
                    *v = s.a[x * lanes + r];
                }
            }
        }
    }
}

/// Box-filters every column (length `h`) of `data` once per radius: strips of up to
/// [`BLOCK`] columns copied into blocks (row segment by row segment) and filtered in parallel,
/// then copied back in parallel over bands of rows; a few strips per worker at a time.
fn columns_box_pass(isa: Isa, data: &mut [f32], w: usize, h: usize, radii: &[usize], wrap: Wrap) {
    let strips = w.div_ceil(BLOCK);
    let at_once = (2 * rayon::current_num_threads()).min(strips);
    let mut blocks: Vec<BlockScratch> = (0..at_once).map(|_| BlockScratch::default()).collect();
    let rows_per_task = (h / (rayon::current_num_threads() * 8)).clamp(1, 64);
    for first in (0..strips).step_by(at_once) {
        let these = at_once.min(strips - first);
        let src = &*data;
        blocks[..these]
            .par_iter_mut()
            .enumerate()
            .for_each(|(k, s)| {
                let x0 = (first + k) * BLOCK;
                let lanes = BLOCK.min(w - x0);
                s.a.resize(h * lanes, 0.0);
                for (y, seg) in s.a.chunks_exact_mut(lanes).enumerate() {
                    seg.copy_from_slice(&src[y * w + x0..y * w + x0 + lanes]);
                }
                isa.run(BoxBlock {
                    s,
                    len: h,
                    lanes,
                    radii,
                    wrap,
                });
            });
        let blocks = &blocks[..these];
        data.par_chunks_mut(w * rows_per_task)
            .enumerate()
            .for_each(|(t, band)| {
                for (r, row) in band.chunks_exact_mut(w).enumerate() {
                    let y = t * rows_per_task + r;
                    for (k, s) in blocks.iter().enumerate() {
                        let x0 = (first + k) * BLOCK;
                        let lanes = BLOCK.min(w - x0);
                        row[x0..x0 + lanes].copy_from_slice(&s.a[y * lanes..(y + 1) * lanes]);
                    }
                }
            });
    }
}

/// `sums[l] = Σ_{t = −r..r} block[wrap(t)][l]`: the first window of [`box_block`], `at(i)` the
/// lanes of position `i`.
///
/// Term by term when the window is at most about twice the block's length; a wider window
/// (a radius beyond the block's length) is counted instead, in `O(len)`: with `Repeat` every
/// position `q = (2r + 1) div len` times plus once for the `(2r + 1) mod len` positions from
/// `wrap(−r)`, with `Clamp` the first position `r` extra times and the last `r − (len − 1)`
/// extra times. So no radius, however large, makes the filter loop for long.
#[inline(always)]
fn window_sums<'a>(
    sums: &mut [f64],
    len: usize,
    lanes: usize,
    r: usize,
    wrap: Wrap,
    at: &impl Fn(isize) -> &'a [f32],
) {
    let add = |sums: &mut [f64], i: isize, times: f64| {
        for (s, &v) in sums.iter_mut().zip(at(i)) {
            *s += times * v as f64;
        }
    };
    sums[..lanes].fill(0.0);
    if r <= len {
        for t in -(r as isize)..=r as isize {
            add(sums, t, 1.0);
        }
        return;
    }
    match wrap {
        Wrap::Repeat => {
            let total = 2 * r as u128 + 1;
            let (q, rem) = ((total / len as u128) as f64, (total % len as u128) as usize);
            for i in 0..len {
                add(sums, i as isize, q);
            }
            let start = wrap.index(-(r as isize), len);
            for u in 0..rem {
                add(sums, ((start + u) % len) as isize, 1.0);
            }
        }
        Wrap::Clamp => {
            add(sums, 0, r as f64);
            for i in 0..len {
                add(sums, i as isize, 1.0);
            }
            add(sums, len as isize - 1, (r - (len - 1)) as f64);
        }
    }
}

/// [`box_block`] compiled for the level it runs on.
struct BoxBlock<'a> {
    s: &'a mut BlockScratch,
    len: usize,
    lanes: usize,
    radii: &'a [usize],
    wrap: Wrap,
}

impl Kernel for BoxBlock<'_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        box_block(self.s, self.len, self.lanes, self.radii, self.wrap)
    }
}

/// The boxes of `radii`, in turn, along a block of `len` positions by `lanes` lanes (`s.a`,
/// position-major), addressed with `wrap`; the result is left in `s.a`.
///
/// Box `r`: `out[i] = Σ_{t = −r..r} in[wrap(i + t)] / (2r + 1)`, as a running sum in `f64`
/// (each step adds the entering value and subtracts the leaving one), which holds its error
/// near `f64` rounding over any length.
#[inline(always)]
fn box_block(s: &mut BlockScratch, len: usize, lanes: usize, radii: &[usize], wrap: Wrap) {
    s.b.resize(len * lanes, 0.0);
    s.sums.resize(lanes, 0.0);
    for &r in radii {
        let (src, dst, sums) = (
            &s.a[..len * lanes],
            &mut s.b[..len * lanes],
            &mut s.sums[..],
        );
        // Inside the block the position is its own index: only the windows' ends beyond it
        // need the wrap's (a division for `Repeat`, which would otherwise be paid twice per
        // position).
        let at = |i: isize| {
            let p = if (0..len as isize).contains(&i) {
                i as usize
            } else {
                wrap.index(i, len)
            } * lanes;
            &src[p..p + lanes]
        };
        window_sums(sums, len, lanes, r, wrap, &at);
        let inv = 1.0 / (2 * r + 1) as f64;
        for (i, out) in dst.chunks_exact_mut(lanes).enumerate() {
            for (o, &s) in out.iter_mut().zip(sums.iter()) {
                *o = (s * inv) as f32;
            }
            let (enter, leave) = (at(i as isize + r as isize + 1), at(i as isize - r as isize));
            for ((s, &e), &l) in sums.iter_mut().zip(enter).zip(leave) {
                *s += e as f64 - l as f64;
            }
        }
        std::mem::swap(&mut s.a, &mut s.b);
    }
}

/// The Gaussian of standard deviation `sigma` sampled at the integers `−r ..= r`,
/// `r = ⌈3σ⌉`, normalised to sum 1: `(r, kernel)`.
fn sampled_kernel(sigma: f32) -> (usize, Vec<f32>) {
    let r = (3.0 * sigma).ceil() as isize;
    let k: Vec<f32> = (-r..=r)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f32 = k.iter().sum();
    (r as usize, k.iter().map(|v| v / total).collect())
}

/// `ext[i] = row[wrap.index(i − r, n)]` for `i` in `0 .. n + 2r`: the row with `r` samples
/// beyond each end, copied in runs where the row is at least `r` long.
fn extended(row: &[f32], r: usize, wrap: Wrap, ext: &mut Vec<f32>) {
    let n = row.len();
    ext.clear();
    if n == 0 || r > n {
        ext.extend((0..n + 2 * r).map(|i| row[wrap.index(i as isize - r as isize, n)]));
        return;
    }
    match wrap {
        Wrap::Repeat => {
            ext.extend_from_slice(&row[n - r..]);
            ext.extend_from_slice(row);
            ext.extend_from_slice(&row[..r]);
        }
        Wrap::Clamp => {
            ext.extend(std::iter::repeat_n(row[0], r));
            ext.extend_from_slice(row);
            ext.extend(std::iter::repeat_n(row[n - 1], r));
        }
    }
}

/// Runs `f` over every column of the row-major `w × h` plane `data`, in place, as if it were a
/// row (`f` gets the column's `h` values and a scratch of its own).
///
/// The columns are gathered a slice of the image at a time (about an eighth of the columns)
/// into a buffer where each is contiguous, filtered in
/// parallel and put back: the vertical pass of a separable filter without a transposed copy of
/// the whole plane.
fn columns_pass<S: Default + Send>(
    data: &mut [f32],
    w: usize,
    h: usize,
    f: impl Fn(&mut [f32], &mut S) + Sync,
) {
    if w == 0 || h == 0 {
        return;
    }
    let per_slice = w.div_ceil(8);
    let rows_per_task = (h / (rayon::current_num_threads() * 8)).clamp(1, 64);
    let mut buf = vec![0.0f32; per_slice.min(w) * h];
    let mut cols = Vec::with_capacity(per_slice);
    for x0 in (0..w).step_by(per_slice) {
        cols.clear();
        cols.extend(x0..(x0 + per_slice).min(w));
        let buf = &mut buf[..cols.len() * h];
        columns::gather(data, w, h, &cols, buf);
        buf.par_chunks_mut(h)
            .for_each_init(S::default, |scratch, col| f(col, scratch));
        columns::scatter(buf, &cols, data, w, h, rows_per_task);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(w: usize, h: usize) -> ScalarMap {
        ScalarMap::from_fn(w, h, |x, y| ((x * 7 + y * 13) % 17) as f32 / 17.0).unwrap()
    }

    #[test]
    fn extended_rows_match_the_wrap_index() {
        for n in [1usize, 2, 3, 7, 20] {
            let row: Vec<f32> = (0..n).map(|i| i as f32 * 1.5 - 2.0).collect();
            for r in [0usize, 1, 2, 3, 7, 25] {
                for wrap in [Wrap::Repeat, Wrap::Clamp] {
                    let mut ext = vec![99.0; 3];
                    extended(&row, r, wrap, &mut ext);
                    let expected: Vec<f32> = (0..n + 2 * r)
                        .map(|i| row[wrap.index(i as isize - r as isize, n)])
                        .collect();
                    assert_eq!(ext, expected, "n {n} r {r} {wrap:?}");
                }
            }
        }
    }

    #[test]
    fn small_gaussians_are_the_sampled_kernel_bit_for_bit() {
        // The direct form: each output the kernel's dot product with its window, summed in
        // tap order (the kernel is the production one: what is checked is the convolution).
        let naive = |m: &ScalarMap, sigma: f32, wrap: Wrap| -> Vec<f32> {
            let (r, k) = sampled_kernel(sigma);
            let r = r as isize;
            let (w, h) = (m.width() as isize, m.height() as isize);
            let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
                let mut out = vec![0.0; src.len()];
                for y in 0..h {
                    for x in 0..w {
                        let at = |t: isize| {
                            let (xx, yy) = if horizontal {
                                (wrap.index(x + t, w as usize) as isize, y)
                            } else {
                                (x, wrap.index(y + t, h as usize) as isize)
                            };
                            src[(yy * w + xx) as usize]
                        };
                        out[(y * w + x) as usize] = k
                            .iter()
                            .enumerate()
                            .map(|(i, kv)| kv * at(i as isize - r))
                            .sum();
                    }
                }
                out
            };
            pass(&pass(m.data(), true), false)
        };
        let m = ramp(23, 9);
        for sigma in [0.5f32, 0.75, 1.9] {
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                let fast = gaussian_blur(&m, sigma, wrap).unwrap();
                let slow = naive(&m, sigma, wrap);
                let bits = |v: &[f32]| v.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(fast.data()), bits(&slow), "sigma {sigma} {wrap:?}");
            }
        }
    }

    #[test]
    fn streamed_normal_blur_is_the_planes_blurred_one_by_one() {
        // The reference: each plane through `gaussian_blur` (checked against the direct form
        // above), then every normal renormalised.
        let reference = |m: &NormalMap, sigma: f32| -> Vec<[u32; 3]> {
            let (w, h) = (m.width(), m.height());
            let plane = |p: &[f32]| {
                let s = ScalarMap::from_vec(w, h, p.to_vec()).unwrap();
                gaussian_blur(&s, sigma, m.wrap()).unwrap().into_vec()
            };
            let (x, y, z) = (plane(m.x()), plane(m.y()), plane(m.z()));
            (0..w * h)
                .map(|i| unit_normal([x[i], y[i], z[i]]).map(f32::to_bits))
                .collect()
        };
        let bits = |m: &NormalMap| -> Vec<[u32; 3]> {
            (0..m.x().len())
                .map(|i| [m.x()[i], m.y()[i], m.z()[i]].map(f32::to_bits))
                .collect()
        };
        for (w, h) in [(23usize, 9usize), (5, 2), (70, 131)] {
            let normals = NormalMap::from_fn(w, h, |x, y| {
                let a = ((x * 7 + y * 13) % 17) as f32 / 17.0 - 0.5;
                let b = ((x * 3 + y * 5) % 11) as f32 / 11.0 - 0.5;
                [a, b, 0.6]
            })
            .unwrap();
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                let m = normals.clone().with_wrap(wrap);
                for sigma in [0.0f32, 0.5, 0.75, 1.9] {
                    let want = reference(&m, sigma);
                    assert_eq!(
                        bits(&blur_normals(&m, sigma).unwrap()),
                        want,
                        "{w}x{h} {sigma}"
                    );
                    // Read in uneven bands, and a row at a time: the same values.
                    let smooth = SmoothedNormals::new(&m, sigma).unwrap().unwrap();
                    let (mut x, mut y, mut z) =
                        (vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]);
                    let mut y0 = 0;
                    for band in [1usize, 3, 7, 1000].iter().cycle() {
                        if y0 >= h {
                            break;
                        }
                        let n = (*band).min(h - y0);
                        let r = y0 * w..(y0 + n) * w;
                        smooth.decode_rows_into(
                            y0,
                            &mut x[r.clone()],
                            &mut y[r.clone()],
                            &mut z[r],
                        );
                        y0 += n;
                    }
                    let banded = NormalMap::from_planes(w, h, x, y, z).unwrap();
                    assert_eq!(bits(&banded), want, "{w}x{h} {sigma} in bands");
                }
            }
        }
        assert!(SmoothedNormals::new(&NormalMap::flat(2, 2).unwrap(), 2.0)
            .unwrap()
            .is_none());
        assert!(SmoothedNormals::new(&NormalMap::flat(2, 2).unwrap(), f32::NAN).is_err());
    }

    #[test]
    fn box_blur_matches_a_direct_window_mean() {
        let m = ramp(9, 5);
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let b = box_blur(&m, 2, wrap);
            for y in 0..5 {
                for x in 0..9 {
                    let mut s = 0.0;
                    for dy in -2..=2isize {
                        for dx in -2..=2isize {
                            let xx = wrap.index(x as isize + dx, 9);
                            let yy = wrap.index(y as isize + dy, 5);
                            s += m.get(xx, yy);
                        }
                    }
                    assert!((b.get(x, y) - s / 25.0).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn three_boxes_match_direct_window_means() {
        // The direct form: each box the plain mean over its window, addressed with the wrap,
        // along every row and then every column; sizes around the block width, and windows
        // wider than the image.
        let naive = |m: &ScalarMap, radii: &[usize], wrap: Wrap| -> Vec<f64> {
            let (w, h) = (m.width(), m.height());
            let mut v: Vec<f64> = m.data().iter().map(|&x| x as f64).collect();
            for horizontal in [true, false] {
                for &r in radii {
                    let r = r as isize;
                    let src = v.clone();
                    for y in 0..h {
                        for x in 0..w {
                            let mut s = 0.0;
                            for t in -r..=r {
                                s += if horizontal {
                                    src[y * w + wrap.index(x as isize + t, w)]
                                } else {
                                    src[wrap.index(y as isize + t, h) * w + x]
                                };
                            }
                            v[y * w + x] = s / (2 * r + 1) as f64;
                        }
                    }
                }
            }
            v
        };
        for (w, h) in [(1usize, 1usize), (5, 3), (31, 33), (70, 9), (9, 70)] {
            let m = ScalarMap::from_fn(w, h, |x, y| ((x * 31 + y * 17) % 23) as f32 - 9.5).unwrap();
            for radii in [vec![1usize], vec![2, 3, 3], vec![40, 41, 41]] {
                for wrap in [Wrap::Repeat, Wrap::Clamp] {
                    let got = separable(&m, &radii, wrap);
                    let want = naive(&m, &radii, wrap);
                    for (i, (&g, &e)) in got.data().iter().zip(&want).enumerate() {
                        assert!(
                            (g as f64 - e).abs() < 1e-5,
                            "{w}x{h} {radii:?} {wrap:?} texel {i}: {g} against {e}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn transfer_function_is_the_blur_in_the_frequency_domain() {
        // The blur of a pure cosine along a periodic axis is that cosine times B(k): checked
        // against the spatial filter, for boxes, the sampled kernel and windows wider than
        // the axis.
        for (n, sigma) in [(64usize, 5.0f32), (50, 1.2), (30, 40.0), (17, 2.5)] {
            let b = blur_transfer(n, sigma);
            for k in [0usize, 1, 3, n / 2, n - 1] {
                let wave =
                    |x: usize| (2.0 * std::f64::consts::PI * (k * x) as f64 / n as f64).cos();
                let m = ScalarMap::from_fn(n, 1, |x, _| wave(x) as f32).unwrap();
                let blurred = gaussian_blur(&m, sigma, Wrap::Repeat).unwrap();
                // A 1-row map: the vertical pass keeps the row (its window wraps onto itself).
                for x in 0..n {
                    let want = b[k] as f64 * wave(x);
                    let got = blurred.get(x, 0) as f64;
                    assert!(
                        (got - want).abs() < 2e-5,
                        "n {n} σ {sigma} k {k} x {x}: {got} against {want}"
                    );
                }
            }
        }
        assert!(blur_transfer(8, 0.0).iter().all(|&v| v == 1.0));
    }

    #[test]
    fn any_radius_finishes_and_tends_to_the_limit() {
        // A window far wider than the image: the mean with Repeat, the mean of the two edge
        // texels with Clamp (each side's window is almost all edge), along each axis.
        let m = ScalarMap::from_fn(7, 5, |x, y| (x * 3 + y * 11) as f32).unwrap();
        let r = 1usize << 50;
        let rep = separable(&m, &[r], Wrap::Repeat);
        let mean = m.mean() as f32;
        assert!(
            rep.data().iter().all(|v| (v - mean).abs() < 1e-3),
            "{:?}",
            rep.data()
        );
        let cl = separable(&m, &[r], Wrap::Clamp);
        let corners = (m.get(0, 0) + m.get(6, 0) + m.get(0, 4) + m.get(6, 4)) / 4.0;
        assert!(
            cl.data().iter().all(|v| (v - corners).abs() < 1e-3),
            "{:?}",
            cl.data()
        );
        // Just past the direct form's limit the counted window equals the direct sum.
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            for r in [7usize, 8, 9, 23] {
                let b = box_blur(&m, r, wrap);
                for y in 0..5 {
                    for x in 0..7 {
                        let mut s = 0.0f64;
                        for dy in -(r as isize)..=r as isize {
                            for dx in -(r as isize)..=r as isize {
                                s += m.get(
                                    wrap.index(x as isize + dx, 7),
                                    wrap.index(y as isize + dy, 5),
                                ) as f64;
                            }
                        }
                        let want = s / ((2 * r + 1) * (2 * r + 1)) as f64;
                        assert!((b.get(x, y) as f64 - want).abs() < 1e-4, "{wrap:?} r {r}");
                    }
                }
            }
        }
    }

    #[test]
    fn every_level_blurs_alike() {
        let m = ramp(77, 45);
        let blur = |level| {
            crate::simd::with_level(level, || gaussian_blur(&m, 5.0, Wrap::Repeat).unwrap())
        };
        let reference = blur(crate::simd::SimdLevel::Scalar);
        for level in crate::simd::SimdLevel::ALL {
            assert_eq!(blur(level), reference, "{level:?}");
        }
    }

    #[test]
    fn blur_keeps_constants_and_the_periodic_mean() {
        let c = ScalarMap::filled(10, 6, 0.25).unwrap();
        let b = gaussian_blur(&c, 3.0, Wrap::Clamp).unwrap();
        assert!(b.data().iter().all(|&v| (v - 0.25).abs() < 1e-6));
        let m = ramp(40, 24);
        // Windows far wider than the image still wrap correctly.
        for sigma in [0.7, 2.0, 9.0, 60.0] {
            let b = gaussian_blur(&m, sigma, Wrap::Repeat).unwrap();
            assert!((b.mean() - m.mean()).abs() < 1e-5, "sigma {sigma}");
        }
    }

    #[test]
    fn box_radii_give_the_requested_variance() {
        for sigma in [2.0f64, 2.5, 8.0, 32.0] {
            let var: f64 = box_radii(sigma)
                .iter()
                .map(|&r| {
                    let w = (2 * r + 1) as f64;
                    (w * w - 1.0) / 12.0
                })
                .sum();
            assert!(
                (var.sqrt() - sigma).abs() / sigma < 0.1,
                "sigma {sigma}: {var}"
            );
        }
        assert!(box_radii(0.0).is_empty());
    }

    #[test]
    fn high_pass_removes_a_wide_sine_and_keeps_a_fine_one() {
        let (w, h) = (256, 8);
        let wide = |x: usize| (2.0 * std::f32::consts::PI * x as f32 / 256.0).sin();
        let fine = |x: usize| (2.0 * std::f32::consts::PI * x as f32 / 4.0).sin();
        let m = ScalarMap::from_fn(w, h, |x, _| wide(x) + fine(x)).unwrap();
        let hp = high_pass(&m, 4.0, Wrap::Repeat).unwrap();
        let err: f32 = (0..w).map(|x| (hp.get(x, 3) - fine(x)).abs()).sum::<f32>() / w as f32;
        assert!(err < 0.05, "{err}");
    }

    #[test]
    fn blurred_normals_are_unit_and_flat_stays_flat() {
        let flat = NormalMap::flat(12, 7).unwrap();
        let b = blur_normals(&flat, 2.0).unwrap();
        assert!(b.z().iter().all(|&z| (z - 1.0).abs() < 1e-6));
        let tilted = NormalMap::from_fn(12, 7, |x, _| {
            let a = x as f32 * 0.3;
            [a.sin() * 0.5, 0.0, 1.0]
        })
        .unwrap()
        .with_wrap(Wrap::Clamp);
        let b = blur_normals(&tilted, 1.5).unwrap();
        assert_eq!(b.wrap(), Wrap::Clamp, "the blurred map keeps the wrap");
        for i in 0..b.len() {
            let l = b.x()[i].powi(2) + b.y()[i].powi(2) + b.z()[i].powi(2);
            assert!((l - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn small_sigma_uses_the_sampled_kernel() {
        // An impulse blurred with σ = 1 has the Gaussian's variance along a row.
        let mut m = ScalarMap::filled(33, 1, 0.0).unwrap();
        m.data_mut()[16] = 1.0;
        let b = gaussian_blur(&m, 1.0, Wrap::Repeat).unwrap();
        let var: f32 = (0..33)
            .map(|x| b.get(x, 0) * (x as f32 - 16.0).powi(2))
            .sum();
        assert!((var - 1.0).abs() < 0.02, "{var}");
        assert!((b.data().iter().sum::<f32>() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn non_finite_sigma_is_an_error() {
        assert!(gaussian_blur(&ramp(4, 4), f32::NAN, Wrap::Repeat).is_err());
    }
}
