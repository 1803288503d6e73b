//! Height from normals by least-squares (Poisson) integration.
//!
//! A normal `n = (nx, ny, nz)` (OpenGL frame, `y` up the image) of the surface `z = h(x, row)` gives
//! its gradient, in texel units:
//!
//! ```text
//! p = ∂h/∂x   = −nx / nz
//! q = ∂h/∂row = +ny / nz        (row grows down the image, y up: ∂h/∂row = −∂h/∂y)
//! ```
//!
//! Measured gradients are never exactly integrable, so the height is the least-squares fit
//! `min Σ (Dx h − p)² + (Dy h − q)²`, solved exactly with fast transforms:
//!
//! * [`Wrap::Repeat`] (tiling textures): a Fourier solution of the Frankot–Chellappa family
//!   (Frankot & Chellappa, "A method for enforcing integrability in shape from shading
//!   algorithms", IEEE PAMI 10(4), 1988). `D` is the **half-sample** difference
//!   `(Dh)(x) = h(x + ½) − h(x − ½)`: the surface's slope averaged over the texel, which is what
//!   a baked normal measures (the baker averages the surface's normals over each texel's
//!   footprint). Its DFT eigenvalue is `i·s(k)` with `s(k) = 2·sin(πk/N)`, `k` taken signed in
//!   `(−N/2, N/2]`, and `|D|² = 4·sin²(πk/N) = 2 − 2·cos(2πk/N)`, the 5-point Laplacian's:
//!
//!   ```text
//!   Ĥ = (−i·sx·P̂ − i·sy·Q̂) / (4 sin²(π kx / W) + 4 sin²(π ky / H))
//!   ```
//!
//!   with `Ĥ = 0` at the mean (`k = 0`). On even sizes the Nyquist frequency `k = N/2` has no
//!   half-sample phase that real samples can express, so its gradient term is dropped (`s = 0`)
//!   while its `|D|² = 4` stays in the denominator. The gain from gradient to height is
//!   `1 / (2·sin(π|k|/N))`: `≈ N/(2π|k|)` for smooth relief, and at most `½` at the highest
//!   frequencies, so texel-scale noise (JPEG blocks, 8-bit steps, a bake's texel averages) is
//!   never amplified. A central difference `(h(x + 1) − h(x − 1)) / 2`, whose eigenvalue
//!   `i·sin(2πk/N)` vanishes at Nyquist, would amplify that noise up to `~N/2π` times into a
//!   one-texel checkerboard; `docs/height.md` has the measurements. The 2π matters: the
//!   widespread listing that divides by `kx² + ky²` with `k` in cycles per image returns heights
//!   too small by a factor of 2π·(size); here heights come out in texels. Normals made by
//!   central differences ([`normals_from_height`](crate::normals_from_height)) integrate
//!   back with their frequency `k` scaled by `cos(πk/N)`: exact for smooth relief, softened
//!   near the texel scale.
//!
//! * [`Wrap::Clamp`] (non-tiling images): the Neumann-boundary least squares of Simchony,
//!   Chellappa & Shao ("Direct analytical methods for solving Poisson equations in computer
//!   vision problems", IEEE PAMI 12(5), 1990). The gradients are placed on the staggered grid
//!   between texel centres, `gx(x + ½) = (p(x) + p(x + 1)) / 2`, fitted by forward differences
//!   `h(x + 1) − h(x)` over the pairs inside the image only (no wrap-around, no ghost texels).
//!   The normal equations are the discrete Poisson equation `Δh = div g` with
//!
//!   ```text
//!   div g (x, row) = gx(x + ½) − gx(x − ½) + gy(row + ½) − gy(row − ½),   g = 0 outside the image
//!   ```
//!
//!   and the 5-point Laplacian with reflecting (Neumann) borders, which the DCT-II diagonalises
//!   with eigenvalues `2cos(πkx/W) − 2 + 2cos(πky/H) − 2`. Forward DCT-II, divide, inverse.
//!
//! Steep or broken texels (real maps contain `nz ≤ 0`, zero vectors, NaNs) are tamed before any of
//! this: the normal is normalised (a zero or non-finite one counts as flat), `nz` is clamped from
//! below to `min_nz`, and `|p|`, `|q|` are capped at `sqrt(1 − min_nz²) / min_nz`, the slope of a
//! unit normal whose `nz = min_nz` (≈ 20, i.e. 87°, for the default 0.05).
//!
//! The output has mean zero and is multiplied by `height_scale`.
//!
//! ## How it is computed
//! Each 2-D transform is 1-D transforms over rows (in parallel with rayon, one plan per size from
//! a shared `rustfft` planner, scratch per task), a cache-blocked parallel transpose (32 × 32
//! tiles), rows again, and a transpose back. Real-input tricks halve the work: `p + i·q` is packed
//! into one complex image (its two real spectra are separated in the frequency domain, where the
//! filter needs both anyway), and each DCT-II of a real row is one complex FFT of the same length
//! after Makhoul's even/odd reordering (Makhoul, "A fast cosine transform in one and two
//! dimensions", IEEE ASSP 28(1), 1980), with two rows packed into the real and imaginary parts.
//! That DCT was measured against `rustdct` 0.7's `plan_dct2` (one complex FFT per real row) on
//! 4096 rows of 4096, one thread, release build: 0.04–0.08 s of CPU time against 0.07–0.15 s
//! over three runs on a shared machine, so the DCT is built on `rustfft` directly.

use crate::columns;
use crate::error::{require_finite, Error, Result};
#[cfg(test)]
use crate::normal_map::NormalMap;
use crate::rows::{band_planes, NormalRows};
use crate::scalar_map::ScalarMap;
use crate::simd::{Isa, Kernel, Vector};
use crate::wrap::Wrap;
use rayon::prelude::*;
use realfft::{ComplexToReal, RealFftPlanner};
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::f64::consts::PI;
use std::sync::{Arc, Mutex, OnceLock};

type C32 = Complex<f32>;

/// Parameters of [`integrate_normals`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeightParams {
    /// Lower bound on the normalised `nz` (in `(0, 1]`); also sets the slope cap
    /// `sqrt(1 − min_nz²) / min_nz`.
    pub min_nz: f32,
    /// Multiplier of the result (finite; 1 = consistent with the normals, in texels).
    pub height_scale: f32,
}

impl Default for HeightParams {
    fn default() -> Self {
        Self {
            min_nz: 0.05,
            height_scale: 1.0,
        }
    }
}

impl HeightParams {
    /// Checks `0 < min_nz ≤ 1` and `height_scale` finite.
    pub fn validate(&self) -> Result<()> {
        let m = self.min_nz as f64;
        if !m.is_finite() || m <= 0.0 || m > 1.0 {
            return Err(Error::InvalidParameter {
                name: "min_nz",
                value: m,
                reason: "must be in (0, 1]",
            });
        }
        require_finite("height_scale", self.height_scale as f64)
    }

    /// The cap on `|p|` and `|q|`: `sqrt(1 − min_nz²) / min_nz`.
    pub fn slope_cap(&self) -> f32 {
        slope_cap(self.min_nz)
    }
}

fn slope_cap(min_nz: f32) -> f32 {
    (1.0 - min_nz * min_nz).max(0.0).sqrt() / min_nz
}

/// The gradient `(p, q) = (−nx/nz, +ny/nz)` of one texel after normalising, clamping `nz` to at
/// least `min_nz` and capping both slopes at `cap`. Zero or non-finite normals are flat.
#[inline(always)]
fn texel_gradient(nx: f32, ny: f32, nz: f32, min_nz: f32, cap: f32) -> (f32, f32) {
    // Branch-free (selects, not jumps) so the row loops vectorise.
    let len2 = nx * nx + ny * ny + nz * nz;
    let ok = len2 > 1e-24 && len2 < f32::INFINITY;
    let inv = if ok { 1.0 / len2.sqrt() } else { 0.0 };
    let (x, y) = if ok { (nx * inv, ny * inv) } else { (0.0, 0.0) };
    let rz = 1.0 / if ok { (nz * inv).max(min_nz) } else { 1.0 };
    ((-x * rz).clamp(-cap, cap), (y * rz).clamp(-cap, cap))
}

/// [`texel_gradient`] of every texel of `rows`, into [`GradientsTo`], compiled for the level it
/// runs on (the same operations at every level, so the same bits).
struct Gradients<'a> {
    rows: [&'a [f32]; 3],
    min_nz: f32,
    cap: f32,
    to: GradientsTo<'a>,
}

/// Where [`Gradients`] writes.
enum GradientsTo<'a> {
    /// `p + i·q`, the periodic solver's input.
    Complex(&'a mut [C32]),
    /// `p` and `q` apart.
    Split(&'a mut [f32], &'a mut [f32]),
}

impl Kernel for Gradients<'_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        let [xs, ys, zs] = self.rows;
        let (min_nz, cap) = (self.min_nz, self.cap);
        match self.to {
            GradientsTo::Complex(dst) => {
                let n = dst.len();
                let (xs, ys, zs) = (&xs[..n], &ys[..n], &zs[..n]);
                for (i, d) in dst.iter_mut().enumerate() {
                    let (p, q) = texel_gradient(xs[i], ys[i], zs[i], min_nz, cap);
                    *d = C32::new(p, q);
                }
            }
            GradientsTo::Split(p, q) => {
                let n = p.len();
                let (xs, ys, zs, q) = (&xs[..n], &ys[..n], &zs[..n], &mut q[..n]);
                for (i, p) in p.iter_mut().enumerate() {
                    (*p, q[i]) = texel_gradient(xs[i], ys[i], zs[i], min_nz, cap);
                }
            }
        }
    }
}

/// The gradient maps `(p, q)` of a normal map, with the normalisation, `nz` clamp and slope cap
/// described in the module documentation.
pub fn gradients_from_normals<N: NormalRows + ?Sized>(
    map: &N,
    min_nz: f32,
) -> Result<(ScalarMap, ScalarMap)> {
    HeightParams {
        min_nz,
        ..HeightParams::default()
    }
    .validate()?;
    let cap = slope_cap(min_nz);
    let isa = Isa::current();
    let (w, h) = (map.width(), map.height());
    let mut p = vec![0.0f32; w * h];
    let mut q = vec![0.0f32; w * h];
    let rows = rows_per_task(h);
    let band = w.max(1) * rows;
    p.par_chunks_mut(band)
        .zip(q.par_chunks_mut(band))
        .enumerate()
        .for_each_init(Vec::new, |buf, (b, (pr, qr))| {
            gradient_rows(isa, map, b * rows, min_nz, cap, buf, pr, qr)
        });
    Ok((ScalarMap::from_vec(w, h, p)?, ScalarMap::from_vec(w, h, q)?))
}

/// Integrates a normal map into a height map (texel units × `height_scale`, mean zero), with
/// the boundary handling of the map's [`NormalRows::wrap`]: `Repeat` = periodic (FFT), `Clamp`
/// = Neumann (DCT).
pub fn integrate_normals<N: NormalRows + ?Sized>(
    map: &N,
    params: &HeightParams,
) -> Result<ScalarMap> {
    integrate(map, params, None)
}

/// [`integrate_normals`] followed by the high-pass [`filter::high_pass`](crate::filter::high_pass)
/// of `sigma` texels (the height minus its Gaussian blur), as the combined method detrends its
/// height.
///
/// With [`Wrap::Repeat`] the high-pass is applied in the frequency domain of the integration,
/// where it costs one multiplication per frequency: the blur is a circular convolution, so its
/// transfer function `Bx(kx)·By(ky)` ([`filter::blur_transfer`](crate::filter::blur_transfer))
/// multiplies the spectrum by `1 − Bx·By`. The result is the spatial high-pass of the
/// integrated height up to `f32` rounding. With [`Wrap::Clamp`] (a DCT, which does not
/// diagonalise the clamped blur) the spatial filter runs after the integration.
pub fn integrate_normals_high_pass<N: NormalRows + ?Sized>(
    map: &N,
    params: &HeightParams,
    sigma: f32,
) -> Result<ScalarMap> {
    require_finite("sigma", sigma as f64)?;
    match map.wrap() {
        Wrap::Repeat => {
            let (w, h) = (map.width(), map.height());
            let bx = crate::filter::blur_transfer(w, sigma);
            let by = crate::filter::blur_transfer(h, sigma);
            integrate(map, params, Some((&bx, &by)))
        }
        Wrap::Clamp => {
            let height = integrate(map, params, None)?;
            crate::filter::high_pass(&height, sigma, Wrap::Clamp)
        }
    }
}

/// The integration, with the periodic solver's spectrum multiplied by `1 − Bx(kx)·By(ky)`
/// when `blur` gives the transfer functions (`Repeat` only).
fn integrate<N: NormalRows + ?Sized>(
    map: &N,
    params: &HeightParams,
    blur: Option<(&[f32], &[f32])>,
) -> Result<ScalarMap> {
    params.validate()?;
    let (w, h) = (map.width(), map.height());
    let (cap, min_nz) = (params.slope_cap(), params.min_nz);
    let isa = Isa::current();
    let out = match map.wrap() {
        Wrap::Repeat => solve_periodic(w, h, params.height_scale, blur, |y0, dst, buf| {
            let rows = rows_of(map, y0, dst.len() / w.max(1), buf);
            isa.run(Gradients {
                rows,
                min_nz,
                cap,
                to: GradientsTo::Complex(dst),
            });
        }),
        Wrap::Clamp => {
            let div = neumann_divergence(w, h, |y0, pr, qr, buf| {
                gradient_rows(isa, map, y0, min_nz, cap, buf, pr, qr)
            });
            solve_poisson_neumann(w, h, div, params.height_scale)
        }
    };
    ScalarMap::from_vec(w, h, out)
}

/// The gradients `(p, q)` of the band of rows of `map` from `y0` (as many as `pr` holds), with
/// the kernels of `isa`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn gradient_rows<N: NormalRows + ?Sized>(
    isa: Isa,
    map: &N,
    y0: usize,
    min_nz: f32,
    cap: f32,
    buf: &mut Vec<f32>,
    pr: &mut [f32],
    qr: &mut [f32],
) {
    let rows = rows_of(map, y0, pr.len() / map.width().max(1), buf);
    isa.run(Gradients {
        rows,
        min_nz,
        cap,
        to: GradientsTo::Split(pr, qr),
    });
}

/// Rows `y0 .. y0 + n` of `map` as `[x, y, z]` slices (row after row): borrowed when it is one
/// row of a source that stores planes, else decoded into `buf` ([`NormalRows::decode_rows_into`],
/// so a source that filters its rows does the band at once).
fn rows_of<'a, N: NormalRows + ?Sized>(
    map: &'a N,
    y0: usize,
    n: usize,
    buf: &'a mut Vec<f32>,
) -> [&'a [f32]; 3] {
    if n == 1 {
        if let Some(row) = map.borrowed_row(y0) {
            return row;
        }
    }
    let [xs, ys, zs] = band_planes(buf, map.width() * n);
    map.decode_rows_into(y0, xs, ys, zs);
    [&*xs, &*ys, &*zs]
}

/// Integrates gradient maps `p = ∂h/∂x`, `q = ∂h/∂row` (texel units, given at texel centres) into
/// a mean-zero height map, with the boundary handling of `wrap` (see the module documentation).
///
/// `p` and `q` must have the same size ([`Error::BufferSize`] otherwise). Non-finite gradients
/// count as 0.
pub fn integrate_gradients(p: &ScalarMap, q: &ScalarMap, wrap: Wrap) -> Result<ScalarMap> {
    let (w, h) = (p.width(), p.height());
    if (q.width(), q.height()) != (w, h) {
        return Err(Error::BufferSize {
            expected: w * h,
            actual: q.width() * q.height(),
        });
    }
    let finite = |v: f32| if v.is_finite() { v } else { 0.0 };
    let out = match wrap {
        Wrap::Repeat => solve_periodic(w, h, 1.0, None, |y0, dst, _| {
            let band = y0 * w..y0 * w + dst.len();
            let (p, q) = (&p.data()[band.clone()], &q.data()[band]);
            for ((d, &a), &b) in dst.iter_mut().zip(p).zip(q) {
                *d = C32::new(finite(a), finite(b));
            }
        }),
        Wrap::Clamp => {
            let div = neumann_divergence(w, h, |y0, pr, qr, _| {
                let band = y0 * w..y0 * w + pr.len();
                for (d, &v) in pr.iter_mut().zip(&p.data()[band.clone()]) {
                    *d = finite(v);
                }
                for (d, &v) in qr.iter_mut().zip(&q.data()[band]) {
                    *d = finite(v);
                }
            });
            solve_poisson_neumann(w, h, div, 1.0)
        }
    };
    ScalarMap::from_vec(w, h, out)
}

// ---------------------------------------------------------------------------------------------
// Shared machinery: FFT plans, row passes, transposes.

fn plans(len: usize) -> (Arc<dyn Fft<f32>>, Arc<dyn Fft<f32>>) {
    static PLANNER: OnceLock<Mutex<FftPlanner<f32>>> = OnceLock::new();
    let mut planner = PLANNER
        .get_or_init(|| Mutex::new(FftPlanner::new()))
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    (planner.plan_fft_forward(len), planner.plan_fft_inverse(len))
}

/// The inverse real transform of length `len` (a spectrum of `len/2 + 1` values in, `len` real
/// values out, unnormalised like [`plans`]' inverse), planned once per length.
fn real_inverse_plan(len: usize) -> Arc<dyn ComplexToReal<f32>> {
    static PLANNER: OnceLock<Mutex<RealFftPlanner<f32>>> = OnceLock::new();
    PLANNER
        .get_or_init(|| Mutex::new(RealFftPlanner::new()))
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .plan_fft_inverse(len)
}

/// Rows per rayon task: enough tasks to balance, few enough to amortise the scratch.
fn rows_per_task(rows: usize) -> usize {
    (rows / (rayon::current_num_threads() * 8)).clamp(1, 64)
}

const TILE: usize = 32;

/// `dst[c][r] = src[r][c]` for a `rows × cols` row-major `src`, in 32 × 32 tiles, parallel over
/// bands of destination rows.
fn transpose<T: Copy + Send + Sync>(src: &[T], rows: usize, cols: usize, dst: &mut [T]) {
    debug_assert_eq!(src.len(), rows * cols);
    debug_assert_eq!(dst.len(), rows * cols);
    dst.par_chunks_mut(TILE * rows)
        .enumerate()
        .for_each(|(band, out)| {
            let c0 = band * TILE;
            let nc = out.len() / rows;
            for r0 in (0..rows).step_by(TILE) {
                let r1 = (r0 + TILE).min(rows);
                for c in 0..nc {
                    let o = &mut out[c * rows + r0..c * rows + r1];
                    for (k, v) in o.iter_mut().enumerate() {
                        *v = src[(r0 + k) * cols + c0 + c];
                    }
                }
            }
        });
}

// ---------------------------------------------------------------------------------------------
// Periodic solver (FFT).

/// `s(k) = 2·sin(πk̃/n)` for `k` in `0..n`, with `k̃` the signed frequency (`k − n` above `n/2`):
/// the half-sample difference's eigenvalue is `i·s(k)`. Exactly 0 at `k = 0` and, on even sizes,
/// at the Nyquist frequency `k = n/2`, where the half-sample shift has no defined sign.
fn half_sample_eigen(n: usize) -> Vec<f32> {
    (0..n)
        .map(|k| {
            if k == 0 || 2 * k == n {
                0.0
            } else {
                let signed = if 2 * k > n {
                    k as f64 - n as f64
                } else {
                    k as f64
                };
                (2.0 * (PI * signed / n as f64).sin()) as f32
            }
        })
        .collect()
}

/// `|D(k)|² = 4·sin²(πk/n) = 2 − 2·cos(2πk/n)` for `k` in `0..n`: 0 only at `k = 0`, 4 at Nyquist.
fn half_sample_power(n: usize) -> Vec<f32> {
    (0..n)
        .map(|k| {
            let s = (PI * k as f64 / n as f64).sin();
            (4.0 * s * s) as f32
        })
        .collect()
}

/// A zeroed buffer, written in parallel so its pages are first touched by several threads.
fn zeroed<T: Default + Send>(n: usize) -> Vec<T> {
    (0..n).into_par_iter().map(|_| T::default()).collect()
}

/// The periodic least-squares height, times `scale`, for gradients delivered band by band as
/// `p + i·q` by `fill(y0, rows, buf)` (rows `y0 ..`, as many as `rows` holds; `buf` is scratch
/// space the calling worker keeps from band to band).
///
/// Passes: fill and FFT the rows of `a` (`h × w`); then, a few hundred columns at a time, gather
/// the pairs of columns `kx`, `−kx` into a small buffer, FFT them, apply the filter to column
/// `kx` and inverse FFT it while it is in cache, and put it back; then inverse the rows with a
/// real transform. The height is real, so its spectrum is Hermitian,
/// `Ĥ(−kx, −ky) = conj Ĥ(kx, ky)`: the columns `0 ..= w/2` hold all of it, and the mirrors are
/// needed only as the forward transform's input (for `Z̄m`), never filtered, inverted or put back.
/// The columns are gathered a slice of the image at a time instead of transposing the whole of
/// `a` (which would need a second `8·w·h`-byte buffer): the FFTs see the same values.
fn solve_periodic(
    w: usize,
    h: usize,
    scale: f32,
    blur: Option<(&[f32], &[f32])>,
    fill: impl Fn(usize, &mut [C32], &mut Vec<f32>) + Sync,
) -> Vec<f32> {
    let (fwd_w, _) = plans(w);
    let inv_w = real_inverse_plan(w);
    let (fwd_h, inv_h) = plans(h);
    let n = w * h;
    let mut a: Vec<C32> = zeroed(n);
    if n == 0 {
        return Vec::new();
    }
    let rpt = rows_per_task(h);
    // Each worker's buffers serve all its bands: a band's rows of the input are megabytes
    // (three planes of 64 rows of 4096 texels are 3 MiB), and a fresh buffer per band was
    // allocated and zeroed again each time.
    a.par_chunks_mut(w * rpt).enumerate().for_each_init(
        || {
            let scratch = vec![C32::default(); fwd_w.get_inplace_scratch_len()];
            (Vec::new(), scratch)
        },
        |(buf, scratch), (t, chunk)| {
            fill(t * rpt, chunk, buf);
            fwd_w.process_with_scratch(chunk, scratch);
        },
    );
    // With Z = P + iQ and Z̄m = conj(Z(−k)): P = (Z + Z̄m)/2, Q = (Z − Z̄m)/2i and
    // conj(D)·X = −i·s·X, so Ĥ = −i [(sx − i·sy)·Z + (sx + i·sy)·Z̄m] / (2 (ex + ey)),
    // ex = |Dx|², ey = |Dy|².
    let (sx, sy) = (half_sample_eigen(w), half_sample_eigen(h));
    let (ex, ey) = (half_sample_power(w), half_sample_power(h));
    let gain = 0.5 * scale / n as f32; // the unnormalised inverse FFTs multiply by w·h
    let isa = Isa::current();
    // Without a high-pass every frequency is kept with the factor 1 (exactly: bx = 0).
    let (no_bx, no_by) = (vec![0.0f32; w], vec![0.0f32; h]);
    let (bx, by) = blur.unwrap_or((&no_bx, &no_by));
    let filter = |kx: usize, z: &[C32], zm: &[C32], out: &mut [C32]| {
        isa.run(SpectralFilter {
            sx: sx[kx],
            ex: ex[kx],
            sy: &sy,
            ey: &ey,
            bx: bx[kx],
            by,
            gain,
            z,
            zm,
            out,
        })
    };
    let scratch_len = fwd_h
        .get_inplace_scratch_len()
        .max(inv_h.get_inplace_scratch_len());
    // Pairs (kx, −kx) for kx in 0 ..= w/2; about an eighth of the image's columns at a time.
    let pairs = w / 2 + 1;
    let per_slice = pairs.div_ceil(8);
    let mut cols = Vec::new();
    // Sized once for the largest slice (its columns and their mirrors), its pages first
    // touched in parallel: growing it slice by slice moved it once more.
    let mut whole_buf: Vec<C32> = zeroed((2 * per_slice).min(w) * h);
    for k0 in (0..pairs).step_by(per_slice) {
        let k1 = (k0 + per_slice).min(pairs);
        // The slice's columns: kx ascending, then the mirrors that are other columns.
        cols.clear();
        cols.extend(k0..k1);
        cols.extend((k0..k1).map(|k| (w - k) % w).filter(|&m| m >= k1 || m < k0));
        let buf = &mut whole_buf[..cols.len() * h];
        columns::gather(&a, w, h, &cols, buf);
        let slice = &cols;
        column_pairs(buf, h, &slice[..k1 - k0], w)
            .into_par_iter()
            .enumerate()
            .for_each_init(
                || (vec![C32::default(); scratch_len], vec![C32::default(); h]),
                |(scratch, filtered), (i, (col, mirror))| {
                    let kx = slice[i];
                    fwd_h.process_with_scratch(col, scratch);
                    match mirror {
                        Some(m) => {
                            fwd_h.process_with_scratch(m, scratch);
                            filter(kx, col, m, filtered);
                        }
                        None => filter(kx, col, col, filtered),
                    }
                    inv_h.process_with_scratch(filtered, scratch);
                    col.copy_from_slice(filtered);
                },
            );
        // Only the columns `kx ≤ w/2` go back; the mirrors' places are not read again.
        let own = k1 - k0;
        columns::scatter(&buf[..own * h], &slice[..own], &mut a, w, h, rpt);
    }
    drop(whole_buf);
    // Each row's first `w/2 + 1` values are the row's half spectrum. Its values at 0 and (even
    // `w`) at w/2 are real up to rounding; the real transform takes them as real.
    let half = w / 2 + 1;
    let mut out = vec![0.0f32; n];
    out.par_chunks_mut(w * rpt)
        .zip(a.par_chunks_mut(w * rpt))
        .for_each_init(
            || vec![C32::default(); inv_w.get_scratch_len()],
            |scratch, (o, chunk)| {
                for (row, spectrum) in o.chunks_exact_mut(w).zip(chunk.chunks_exact_mut(w)) {
                    let spectrum = &mut spectrum[..half];
                    spectrum[0].im = 0.0;
                    if w.is_multiple_of(2) {
                        spectrum[half - 1].im = 0.0;
                    }
                    // Lengths are the plan's and the imaginary parts it needs zero are zero,
                    // so this cannot fail.
                    let done = inv_w.process_with_scratch(spectrum, row, scratch);
                    debug_assert!(done.is_ok(), "{done:?}");
                }
            },
        );
    out
}

/// The periodic solver's filter of one column `kx` of the spectrum (see [`solve_periodic`]):
/// `out[ky] = −i·[(sx − i·sy)·z[ky] + (sx + i·sy)·conj(zm[−ky])]·gain / (ex + ey)·(1 − bx·by[ky])`,
/// and 0 where `ex + ey = 0` (the mean). Compiled for the level it runs on.
struct SpectralFilter<'a> {
    sx: f32,
    ex: f32,
    sy: &'a [f32],
    ey: &'a [f32],
    bx: f32,
    by: &'a [f32],
    gain: f32,
    z: &'a [C32],
    zm: &'a [C32],
    out: &'a mut [C32],
}

impl Kernel for SpectralFilter<'_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        let h = self.out.len();
        let (sy, ey, z, zm) = (&self.sy[..h], &self.ey[..h], &self.z[..h], &self.zm[..h]);
        let by = &self.by[..h];
        let one = |ky: usize, zbar: C32| {
            let den = self.ex + ey[ky];
            let sum = C32::new(self.sx, -sy[ky]) * z[ky] + C32::new(self.sx, sy[ky]) * zbar;
            let f = self.gain / den * (1.0 - self.bx * by[ky]);
            // A select, not a branch, so the loop vectorises.
            if den > 0.0 {
                C32::new(sum.im * f, -sum.re * f) // −i·sum·f
            } else {
                C32::default()
            }
        };
        if h == 0 {
            return;
        }
        // `conj(zm[−ky])` first, into `out`, so that the filter itself is a loop over
        // aligned indices that vectorises (the reversed reads would not let it).
        let out = &mut self.out[..h];
        out[0] = zm[0].conj();
        for (o, m) in out[1..].iter_mut().zip(zm[1..].iter().rev()) {
            *o = m.conj();
        }
        for (ky, o) in out.iter_mut().enumerate() {
            *o = one(ky, *o);
        }
    }
}

/// The columns of a slice gathered by [`solve_periodic`] (rows of `len` values of `data`: the
/// columns `kxs` of a `w`-wide image, then the mirrors `w − kx` that are other columns, in the
/// same order) as the pairs `(kx, −kx)`, with `kx = 0` and `kx = w/2` (even `w`) alone.
fn column_pairs<'a, T>(
    data: &'a mut [T],
    len: usize,
    kxs: &[usize],
    w: usize,
) -> Vec<(&'a mut [T], Option<&'a mut [T]>)> {
    let (firsts, mirrors) = data.split_at_mut(kxs.len() * len);
    let mut mirrors = mirrors.chunks_mut(len);
    firsts
        .chunks_mut(len)
        .zip(kxs)
        .map(|(col, &kx)| {
            let alone = (w - kx) % w == kx;
            (col, if alone { None } else { mirrors.next() })
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Neumann solver (DCT).

/// Twiddles `e^{−iπk/(2n)}` of Makhoul's DCT-II.
fn dct_twiddles(n: usize) -> Vec<C32> {
    (0..n)
        .map(|k| {
            let a = -PI * k as f64 / (2.0 * n as f64);
            C32::new(a.cos() as f32, a.sin() as f32)
        })
        .collect()
}

/// In-place DCT-II / its exact inverse along `n`-long rows, two real rows per complex FFT.
struct RowDct {
    n: usize,
    fwd: Arc<dyn Fft<f32>>,
    inv: Arc<dyn Fft<f32>>,
    tw: Vec<C32>,
}

impl RowDct {
    fn new(n: usize) -> Self {
        let (fwd, inv) = plans(n);
        Self {
            n,
            fwd,
            inv,
            tw: dct_twiddles(n),
        }
    }

    /// Makhoul's reordering: `u(j) = v(2j)` for the first `⌈n/2⌉`, `u(n − 1 − j) = v(2j + 1)`.
    #[inline]
    fn reorder_index(&self, i: usize) -> usize {
        if i & 1 == 0 {
            i / 2
        } else {
            self.n - 1 - i / 2
        }
    }

    /// `V(k) = Σ v(i) cos(πk(i + ½)/n)` of `a` and (if given) `b`, in place.
    fn forward_pair(
        &self,
        a: &mut [f32],
        b: Option<&mut [f32]>,
        buf: &mut [C32],
        scratch: &mut [C32],
    ) {
        let n = self.n;
        match &b {
            Some(b) => {
                for i in 0..n {
                    buf[self.reorder_index(i)] = C32::new(a[i], b[i]);
                }
            }
            None => {
                for i in 0..n {
                    buf[self.reorder_index(i)] = C32::new(a[i], 0.0);
                }
            }
        }
        self.fwd.process_with_scratch(buf, scratch);
        // Separate the spectra of the two real inputs: Ya = (Z(k) + conj Z(n−k))/2,
        // Yb = (Z(k) − conj Z(n−k))/2i; then V(k) = Re(tw(k)·Y(k)).
        let mut b = b;
        for k in 0..n {
            let z = buf[k];
            let zc = buf[(n - k) % n].conj();
            let ya = (z + zc) * 0.5;
            a[k] = (self.tw[k] * ya).re;
            if let Some(b) = b.as_deref_mut() {
                let d = (z - zc) * 0.5; // = i·Yb
                let yb = C32::new(d.im, -d.re);
                b[k] = (self.tw[k] * yb).re;
            }
        }
    }

    /// The exact inverse of [`forward_pair`]: `Y(k) = conj(tw(k))·(V(k) − i·V(n − k))`,
    /// `V(n) = 0`; `u = IFFT(Y)/n`, undo the reordering.
    fn inverse_pair(
        &self,
        a: &mut [f32],
        b: Option<&mut [f32]>,
        buf: &mut [C32],
        scratch: &mut [C32],
    ) {
        let n = self.n;
        let spectrum = |v: &[f32], k: usize| {
            let vm = if k == 0 { 0.0 } else { v[n - k] };
            self.tw[k].conj() * C32::new(v[k], -vm)
        };
        for (k, slot) in buf.iter_mut().enumerate().take(n) {
            let ya = spectrum(a, k);
            *slot = match &b {
                Some(b) => {
                    let yb = spectrum(b, k);
                    ya + C32::new(-yb.im, yb.re) // ya + i·yb
                }
                None => ya,
            };
        }
        self.inv.process_with_scratch(buf, scratch);
        let inv_n = 1.0 / n as f32;
        for i in 0..n {
            a[i] = buf[self.reorder_index(i)].re * inv_n;
        }
        if let Some(b) = b {
            for i in 0..n {
                b[i] = buf[self.reorder_index(i)].im * inv_n;
            }
        }
    }

    /// For every row `k` of `data` (in pairs, in parallel): forward DCT, multiply coefficient `j`
    /// by `gain(k, j)`, inverse DCT — one pass while the rows are in cache.
    fn filter_rows(&self, data: &mut [f32], gain: impl Fn(usize, usize) -> f32 + Sync) {
        let n = self.n;
        let scratch_len = self
            .fwd
            .get_inplace_scratch_len()
            .max(self.inv.get_inplace_scratch_len());
        data.par_chunks_mut(2 * n).enumerate().for_each_init(
            || (vec![C32::default(); n], vec![C32::default(); scratch_len]),
            |(buf, scratch), (pair, chunk)| {
                let (a, b) = chunk.split_at_mut(n);
                let mut b = if b.is_empty() { None } else { Some(b) };
                self.forward_pair(a, b.as_deref_mut(), buf, scratch);
                for (j, v) in a.iter_mut().enumerate() {
                    *v *= gain(2 * pair, j);
                }
                if let Some(b) = b.as_deref_mut() {
                    for (j, v) in b.iter_mut().enumerate() {
                        *v *= gain(2 * pair + 1, j);
                    }
                }
                self.inverse_pair(a, b, buf, scratch);
            },
        );
    }

    /// Applies the forward or inverse transform to every row of `data`, in parallel.
    fn rows(&self, data: &mut [f32], inverse: bool) {
        let n = self.n;
        let rows = data.len() / n;
        let pairs_per_task = rows_per_task(rows.div_ceil(2));
        data.par_chunks_mut(2 * n * pairs_per_task)
            .for_each(|chunk| {
                let mut buf = vec![C32::default(); n];
                let scratch_len = self
                    .fwd
                    .get_inplace_scratch_len()
                    .max(self.inv.get_inplace_scratch_len());
                let mut scratch = vec![C32::default(); scratch_len];
                for pair in chunk.chunks_mut(2 * n) {
                    let (a, b) = pair.split_at_mut(n);
                    let b = if b.is_empty() { None } else { Some(b) };
                    if inverse {
                        self.inverse_pair(a, b, &mut buf, &mut scratch);
                    } else {
                        self.forward_pair(a, b, &mut buf, &mut scratch);
                    }
                }
            });
    }
}

/// `2cos(πk/n) − 2` for `k` in `0..n`: the eigenvalues of the Neumann second difference.
fn neumann_eigen(n: usize) -> Vec<f32> {
    (0..n)
        .map(|k| (2.0 * (PI * k as f64 / n as f64).cos() - 2.0) as f32)
        .collect()
}

/// `div g` of the staggered gradients `gx(x + ½) = (p(x) + p(x + 1)) / 2` (and likewise `gy`
/// from `q`), zero outside the image. Inside it reduces to a central difference,
/// `gx(x + ½) − gx(x − ½) = (p(x + 1) − p(x − 1)) / 2`; on the first and last texel only the
/// inner half-step remains: `+(p(0) + p(1)) / 2` and `−(p(W − 2) + p(W − 1)) / 2`.
///
/// The gradients come band by band from `gradients(y0, p, q, buf)` (rows `y0 ..`, as many as
/// the slices hold; `buf` is scratch space the calling worker keeps from band to band), so they
/// never exist as whole planes.
fn neumann_divergence(
    w: usize,
    h: usize,
    gradients: impl Fn(usize, &mut [f32], &mut [f32], &mut Vec<f32>) + Sync,
) -> Vec<f32> {
    let diff = |prev: Option<f32>, cur: f32, next: Option<f32>| match (prev, next) {
        (Some(a), Some(b)) => 0.5 * (b - a),
        (None, Some(b)) => 0.5 * (cur + b),
        (Some(a), None) => -0.5 * (a + cur),
        (None, None) => 0.0,
    };
    let mut div = vec![0.0f32; w * h];
    if w == 0 {
        return div;
    }
    let rpt = rows_per_task(h);
    div.par_chunks_mut(w * rpt).enumerate().for_each_init(
        || (Vec::new(), Vec::new(), Vec::new()),
        |(pb, qb, scratch), (band, out)| {
            // The band's rows and one more on each side (for the vertical difference).
            let y0 = band * rpt;
            let rows = out.len() / w;
            let lo = y0.saturating_sub(1);
            let hi = (y0 + rows + 1).min(h);
            pb.resize((hi - lo) * w, 0.0);
            qb.resize((hi - lo) * w, 0.0);
            gradients(lo, pb, qb, scratch);
            let p_row = |y: usize| &pb[(y - lo) * w..(y - lo + 1) * w];
            let q_row = |y: usize| &qb[(y - lo) * w..(y - lo + 1) * w];
            for (r, d) in out.chunks_exact_mut(w).enumerate() {
                let row = y0 + r;
                let pr = p_row(row);
                if w >= 3 {
                    for x in 1..w - 1 {
                        d[x] = 0.5 * (pr[x + 1] - pr[x - 1]);
                    }
                }
                d[0] = diff(None, pr[0], pr.get(1).copied());
                if w > 1 {
                    d[w - 1] = diff(pr.get(w.wrapping_sub(2)).copied(), pr[w - 1], None);
                }
                // `diff` down the column, one loop per case so that each vectorises.
                let cur = q_row(row);
                match (row > 0, row + 1 < h) {
                    (true, true) => {
                        let (up, down) = (q_row(row - 1), q_row(row + 1));
                        for ((d, &a), &b) in d.iter_mut().zip(up).zip(down) {
                            *d += 0.5 * (b - a);
                        }
                    }
                    (false, true) => {
                        for ((d, &c), &b) in d.iter_mut().zip(cur).zip(q_row(row + 1)) {
                            *d += 0.5 * (c + b);
                        }
                    }
                    (true, false) => {
                        for ((d, &a), &c) in d.iter_mut().zip(q_row(row - 1)).zip(cur) {
                            *d += -0.5 * (a + c);
                        }
                    }
                    // (Adding the zero keeps the sign rule of the sum: −0 + 0 = +0.)
                    (false, false) => d.iter_mut().for_each(|d| *d += 0.0),
                }
            }
        },
    );
    div
}

/// Solves `Δh = div` (5-point Laplacian, Neumann borders) for the mean-zero `h`, times `scale`:
/// DCT-II along rows, transpose, one fused pass per pair of rows (DCT-II along columns, divide
/// by `λx + λy`, inverse), transpose back, inverse DCT along rows.
fn solve_poisson_neumann(w: usize, h: usize, mut div: Vec<f32>, scale: f32) -> Vec<f32> {
    let (dct_w, dct_h) = (RowDct::new(w), RowDct::new(h));
    dct_w.rows(&mut div, false);
    let mut t: Vec<f32> = zeroed(w * h);
    transpose(&div, h, w, &mut t); // t: w rows (kx) × h columns (ky)
    let (lx, ly) = (neumann_eigen(w), neumann_eigen(h));
    dct_h.filter_rows(&mut t, |kx, ky| {
        if kx == 0 && ky == 0 {
            0.0
        } else {
            scale / (lx[kx] + ly[ky])
        }
    });
    transpose(&t, w, h, &mut div);
    drop(t);
    dct_w.rows(&mut div, true);
    div
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::normals_from_height;

    /// The least-squares height whose forward differences best match `gx(x, row) ≈ h(x + 1, row)
    /// − h(x, row)` (last column ignored) and `gy(x, row) ≈ h(x, row + 1) − h(x, row)` (last row
    /// ignored).
    fn solve_staggered(w: usize, h: usize, gx: &[f32], gy: &[f32]) -> Vec<f32> {
        let mut div = vec![0.0f32; w * h];
        for row in 0..h {
            for x in 0..w {
                let i = row * w + x;
                let mut d = 0.0;
                if x + 1 < w {
                    d += gx[i];
                }
                if x > 0 {
                    d -= gx[i - 1];
                }
                if row + 1 < h {
                    d += gy[i];
                }
                if row > 0 {
                    d -= gy[i - w];
                }
                div[i] = d;
            }
        }
        solve_poisson_neumann(w, h, div, 1.0)
    }

    /// RMS of the difference after removing both means, and the range of `truth`.
    fn rms_error(got: &ScalarMap, truth: &ScalarMap) -> (f64, f64) {
        let (mg, mt) = (got.mean(), truth.mean());
        let se: f64 = got
            .data()
            .iter()
            .zip(truth.data())
            .map(|(&a, &b)| ((a as f64 - mg) - (b as f64 - mt)).powi(2))
            .sum();
        let (lo, hi) = truth.min_max();
        ((se / got.data().len() as f64).sqrt(), (hi - lo) as f64)
    }

    fn sines(w: usize, h: usize) -> impl Fn(f64, f64) -> f64 {
        let (wf, hf) = (w as f64, h as f64);
        move |x, y| {
            let t = 2.0 * PI;
            6.0 * (t * x / wf).sin()
                + 4.0 * (t * (2.0 * x / wf + 3.0 * y / hf) + 0.4).cos()
                + 2.5 * (t * 5.0 * y / hf).sin()
                + 1.0 * (t * (7.0 * x / wf - 4.0 * y / hf)).sin()
        }
    }

    fn sample(w: usize, h: usize, f: impl Fn(f64, f64) -> f64) -> ScalarMap {
        ScalarMap::from_fn(w, h, |x, y| f(x as f64, y as f64) as f32).unwrap()
    }

    /// Unit normals whose slopes are the half-sample differences of `f`:
    /// `p = f(x + ½, y) − f(x − ½, y)`, `q = f(x, y + ½) − f(x, y − ½)`.
    fn texel_averaged_normals(w: usize, h: usize, f: impl Fn(f64, f64) -> f64) -> NormalMap {
        NormalMap::from_fn(w, h, |x, y| {
            let (x, y) = (x as f64, y as f64);
            let p = f(x + 0.5, y) - f(x - 0.5, y);
            let q = f(x, y + 0.5) - f(x, y - 0.5);
            let l = (p * p + q * q + 1.0).sqrt();
            [(-p / l) as f32, (q / l) as f32, (1.0 / l) as f32]
        })
        .unwrap()
    }

    #[test]
    fn periodic_field_from_its_texel_averaged_slopes() {
        for (w, h) in [(256, 256), (200, 120), (97, 64)] {
            let truth = sample(w, h, sines(w, h));
            let normals = texel_averaged_normals(w, h, sines(w, h));
            let got = integrate_normals(&normals, &HeightParams::default()).unwrap();
            let (rms, range) = rms_error(&got, &truth);
            assert!(rms <= 1e-4 * range, "{w}x{h}: rms {rms} of range {range}");
            assert!(got.mean().abs() < 1e-4);
        }
    }

    /// Texel-scale noise in the slopes (what JPEG blocks and 8-bit steps add) stays texel-scale
    /// noise in the height: the 5-point Laplacian of the height is bounded by the slopes'
    /// size, `|4 sin²(ω/2)| · |Ĝ| / |2 sin(ω/2)| ≤ 2 |Ĝ|` per axis. An integrator whose
    /// difference vanishes at Nyquist amplifies it into a checkerboard instead.
    #[test]
    fn texel_noise_in_the_slopes_is_not_amplified() {
        for (w, h) in [(256, 256), (190, 128)] {
            let noise = |i: usize, salt: u64| {
                let z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ salt;
                let z = (z ^ (z >> 31)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
                ((z >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 0.02
            };
            let p: Vec<f32> = (0..w * h).map(|i| noise(i, 1)).collect();
            let q: Vec<f32> = (0..w * h).map(|i| noise(i, 2)).collect();
            let rms_g = (p.iter().chain(&q).map(|v| v * v).sum::<f32>() / (w * h) as f32).sqrt();
            let (p, q) = (
                ScalarMap::from_vec(w, h, p).unwrap(),
                ScalarMap::from_vec(w, h, q).unwrap(),
            );
            let got = integrate_gradients(&p, &q, Wrap::Repeat).unwrap();
            let at = |x: usize, y: usize| got.data()[(y % h) * w + x % w];
            let mut sum = 0.0f32;
            for y in 0..h {
                for x in 0..w {
                    let lap = at(x + 1, y) + at(x + w - 1, y) + at(x, y + 1) + at(x, y + h - 1)
                        - 4.0 * at(x, y);
                    sum += lap * lap;
                }
            }
            let rms_lap = (sum / (w * h) as f32).sqrt();
            assert!(
                rms_lap <= 2.0 * rms_g,
                "{w}x{h}: Laplacian rms {rms_lap} against slopes' rms {rms_g}"
            );
        }
    }

    #[test]
    fn periodic_field_from_analytic_normals() {
        // Low frequencies: the central difference's sin(ω) is within 0.1% of ω.
        let (w, h) = (512, 384);
        let (wf, hf, t) = (w as f64, h as f64, 2.0 * PI);
        let f = |x: f64, y: f64| 20.0 * (t * x / wf).sin() + 12.0 * (t * (x / wf + y / hf)).cos();
        let truth = sample(w, h, f);
        let normals = NormalMap::from_fn(w, h, |x, y| {
            let (x, y) = (x as f64, y as f64);
            let p =
                20.0 * t / wf * (t * x / wf).cos() - 12.0 * t / wf * (t * (x / wf + y / hf)).sin();
            let q = -12.0 * t / hf * (t * (x / wf + y / hf)).sin();
            let l = (p * p + q * q + 1.0).sqrt();
            [(-p / l) as f32, (q / l) as f32, (1.0 / l) as f32]
        })
        .unwrap();
        let got = integrate_normals(&normals, &HeightParams::default()).unwrap();
        let (rms, range) = rms_error(&got, &truth);
        assert!(rms <= 1e-3 * range, "rms {rms} of range {range}");
    }

    /// A non-periodic field: a Gaussian bump plus a tilted plane, and its exact gradient.
    type Field = Box<dyn Fn(f64, f64) -> f64>;
    type Gradient = Box<dyn Fn(f64, f64) -> (f64, f64)>;

    fn bump(w: usize, h: usize) -> (Field, Gradient) {
        let (cx, cy, s, a) = (0.4 * w as f64, 0.6 * h as f64, 0.15 * w.min(h) as f64, 25.0);
        let (tx, ty) = (0.08, -0.05);
        let f = move |x: f64, y: f64| {
            a * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp() + tx * x + ty * y
        };
        let g = move |x: f64, y: f64| {
            let e = a * (-((x - cx).powi(2) + (y - cy).powi(2)) / (2.0 * s * s)).exp();
            (-e * (x - cx) / (s * s) + tx, -e * (y - cy) / (s * s) + ty)
        };
        (Box::new(f), Box::new(g))
    }

    #[test]
    fn clamp_is_exact_for_staggered_differences() {
        for (w, h) in [(128, 96), (65, 33), (2, 3)] {
            let (f, _) = bump(w, h);
            let truth = sample(w, h, &f);
            let mut gx = vec![0.0f32; w * h];
            let mut gy = vec![0.0f32; w * h];
            for y in 0..h {
                for x in 0..w {
                    let c = f(x as f64, y as f64);
                    if x + 1 < w {
                        gx[y * w + x] = (f(x as f64 + 1.0, y as f64) - c) as f32;
                    }
                    if y + 1 < h {
                        gy[y * w + x] = (f(x as f64, y as f64 + 1.0) - c) as f32;
                    }
                }
            }
            let got = ScalarMap::from_vec(w, h, solve_staggered(w, h, &gx, &gy)).unwrap();
            let (rms, range) = rms_error(&got, &truth);
            assert!(
                rms <= 1e-5 * range.max(1.0),
                "{w}x{h}: rms {rms} of range {range}"
            );
        }
    }

    #[test]
    fn clamp_recovers_non_periodic_field_from_analytic_normals() {
        for (w, h) in [(256, 256), (300, 180)] {
            let (f, g) = bump(w, h);
            let truth = sample(w, h, &f);
            let normals = NormalMap::from_fn(w, h, |x, y| {
                // ∂h/∂row is the gradient's second component; n = normalize(−p, +q, 1).
                let (p, q) = g(x as f64, y as f64);
                let l = (p * p + q * q + 1.0).sqrt();
                [(-p / l) as f32, (q / l) as f32, (1.0 / l) as f32]
            })
            .unwrap();
            let got = integrate_normals(
                &normals.clone().with_wrap(Wrap::Clamp),
                &HeightParams::default(),
            )
            .unwrap();
            let (rms, range) = rms_error(&got, &truth);
            assert!(rms <= 1e-3 * range, "{w}x{h}: rms {rms} of range {range}");
        }
    }

    #[test]
    fn flat_map_gives_zero_height() {
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let flat = NormalMap::flat(33, 20).unwrap();
            let got =
                integrate_normals(&flat.clone().with_wrap(wrap), &HeightParams::default()).unwrap();
            assert!(got.data().iter().all(|v| v.abs() < 1e-6), "{wrap}");
        }
    }

    #[test]
    fn odd_and_tiny_sizes_do_not_panic() {
        for (w, h) in [
            (1, 1),
            (2, 3),
            (3, 2),
            (1, 7),
            (7, 1),
            (5, 5),
            (17, 9),
            (64, 3),
        ] {
            let normals = normals_from_height(&sample(w, h, sines(w, h)), Wrap::Repeat);
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                let got =
                    integrate_normals(&normals.clone().with_wrap(wrap), &HeightParams::default())
                        .unwrap();
                assert_eq!((got.width(), got.height()), (w, h));
                assert!(got.data().iter().all(|v| v.is_finite()), "{w}x{h} {wrap}");
                assert!(got.mean().abs() < 1e-4, "{w}x{h} {wrap}");
            }
        }
    }

    #[test]
    fn broken_texels_stay_finite_and_bounded() {
        let vals = [
            [0.0, 0.0, 0.0],
            [f32::NAN, 0.0, 1.0],
            [1.0, 0.0, -0.5],
            [0.0, -1.0, 0.0],
            [0.3, 0.2, 0.9],
            [f32::INFINITY, 1.0, 1.0],
        ];
        let map = NormalMap::from_fn(24, 16, |x, y| vals[(x + 3 * y) % vals.len()]).unwrap();
        let (p, q) = gradients_from_normals(&map, 0.05).unwrap();
        let cap = slope_cap(0.05);
        assert!(p
            .data()
            .iter()
            .chain(q.data())
            .all(|v| v.is_finite() && v.abs() <= cap));
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let got =
                integrate_normals(&map.clone().with_wrap(wrap), &HeightParams::default()).unwrap();
            assert!(got.data().iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn invalid_parameters_are_typed_errors() {
        let map = NormalMap::flat(4, 4).unwrap();
        for min_nz in [0.0, -0.1, 1.5, f32::NAN] {
            let params = HeightParams {
                min_nz,
                ..HeightParams::default()
            };
            assert!(matches!(
                integrate_normals(&map, &params),
                Err(Error::InvalidParameter { name: "min_nz", .. })
            ));
        }
        let params = HeightParams {
            height_scale: f32::INFINITY,
            ..HeightParams::default()
        };
        assert!(matches!(
            integrate_normals(&map, &params),
            Err(Error::InvalidParameter {
                name: "height_scale",
                ..
            })
        ));
        let p = ScalarMap::filled(4, 4, 0.0).unwrap();
        let q = ScalarMap::filled(4, 3, 0.0).unwrap();
        assert!(matches!(
            integrate_gradients(&p, &q, Wrap::Repeat),
            Err(Error::BufferSize { .. })
        ));
    }

    #[test]
    fn height_scale_is_linear() {
        let normals = normals_from_height(&sample(64, 64, sines(64, 64)), Wrap::Repeat);
        let one = integrate_normals(&normals, &HeightParams::default()).unwrap();
        let params = HeightParams {
            height_scale: -2.5,
            ..HeightParams::default()
        };
        let scaled = integrate_normals(&normals, &params).unwrap();
        for (a, b) in one.data().iter().zip(scaled.data()) {
            assert!((a * -2.5 - b).abs() < 1e-4);
        }
    }

    /// The periodic solver against its formula evaluated with naive f64 DFTs: `Ĥ = −i·(sx·P̂ +
    /// sy·Q̂) / (|Dx|² + |Dy|²)`, `Ĥ(0) = 0`, for even and odd sizes (the Nyquist columns and
    /// rows, the half spectrum the inverse rows take).
    #[test]
    fn periodic_solver_matches_naive_transforms() {
        use std::f64::consts::PI;
        let dft = |data: &[(f64, f64)], w: usize, h: usize, sign: f64| {
            let mut out = vec![(0.0, 0.0); w * h];
            for ky in 0..h {
                for kx in 0..w {
                    let (mut re, mut im) = (0.0, 0.0);
                    for y in 0..h {
                        for x in 0..w {
                            let a = sign
                                * 2.0
                                * PI
                                * ((kx * x) as f64 / w as f64 + (ky * y) as f64 / h as f64);
                            let (c, s) = (a.cos(), a.sin());
                            let (dr, di) = data[y * w + x];
                            re += dr * c - di * s;
                            im += dr * s + di * c;
                        }
                    }
                    out[ky * w + kx] = (re, im);
                }
            }
            out
        };
        // `2·sin(π·k̃/n)` for the signed frequency k̃: the sine's sign flips above n/2
        // (sin(π(k − n)/n) = −sin(πk/n)), and at Nyquist the shift has no sign (0).
        let signed_sin = |k: usize, n: usize| {
            let s = 2.0 * (PI * k as f64 / n as f64).sin();
            match (2 * k).cmp(&n) {
                std::cmp::Ordering::Less => s,
                std::cmp::Ordering::Greater => -s,
                std::cmp::Ordering::Equal => 0.0,
            }
        };
        let power = |k: usize, n: usize| 4.0 * (PI * k as f64 / n as f64).sin().powi(2);
        let mut seed = 3u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((seed >> 40) as f64 / (1u64 << 24) as f64) - 0.5
        };
        for (w, h) in [(1usize, 1usize), (2, 3), (5, 4), (6, 7), (8, 8), (9, 6)] {
            let p: Vec<f32> = (0..w * h).map(|_| next() as f32).collect();
            let q: Vec<f32> = (0..w * h).map(|_| next() as f32).collect();
            let pf = dft(
                &p.iter().map(|&v| (v as f64, 0.0)).collect::<Vec<_>>(),
                w,
                h,
                -1.0,
            );
            let qf = dft(
                &q.iter().map(|&v| (v as f64, 0.0)).collect::<Vec<_>>(),
                w,
                h,
                -1.0,
            );
            let mut spectrum = vec![(0.0, 0.0); w * h];
            for ky in 0..h {
                for kx in 0..w {
                    let den = power(kx, w) + power(ky, h);
                    if den == 0.0 {
                        continue;
                    }
                    let (sx, sy) = (signed_sin(kx, w), signed_sin(ky, h));
                    let i = ky * w + kx;
                    let (re, im) = (sx * pf[i].0 + sy * qf[i].0, sx * pf[i].1 + sy * qf[i].1);
                    spectrum[i] = (im / den, -re / den); // −i·(re + i·im) / den
                }
            }
            let want = dft(&spectrum, w, h, 1.0);
            let got = integrate_gradients(
                &ScalarMap::from_vec(w, h, p).unwrap(),
                &ScalarMap::from_vec(w, h, q).unwrap(),
                Wrap::Repeat,
            )
            .unwrap();
            for (g, &(re, im)) in got.data().iter().zip(&want) {
                let (re, im) = (re / (w * h) as f64, im / (w * h) as f64);
                assert!(im.abs() < 1e-9, "{w}×{h}: the reference is real");
                assert!((*g as f64 - re).abs() < 2e-5, "{w}×{h}: {g} vs {re}");
            }
        }
    }

    #[test]
    fn integrate_gradients_matches_integrate_normals() {
        let truth = sample(48, 40, sines(48, 40));
        let normals = normals_from_height(&truth, Wrap::Repeat);
        let (p, q) = gradients_from_normals(&normals, 0.05).unwrap();
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let a = integrate_gradients(&p, &q, wrap).unwrap();
            let b = integrate_normals(&normals.clone().with_wrap(wrap), &HeightParams::default())
                .unwrap();
            for (x, y) in a.data().iter().zip(b.data()) {
                assert!((x - y).abs() < 1e-4);
            }
        }
    }

    #[test]
    fn dct_matches_the_definition_and_inverts() {
        for n in 1..=12 {
            let dct = RowDct::new(n);
            let rows: Vec<f32> = (0..3 * n)
                .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.3)
                .collect();
            let mut data = rows.clone();
            dct.rows(&mut data, false);
            for r in 0..3 {
                for k in 0..n {
                    let want: f64 = (0..n)
                        .map(|i| {
                            rows[r * n + i] as f64
                                * (PI * k as f64 * (i as f64 + 0.5) / n as f64).cos()
                        })
                        .sum();
                    assert!(
                        (data[r * n + k] as f64 - want).abs() < 1e-4,
                        "n={n} r={r} k={k}"
                    );
                }
            }
            dct.rows(&mut data, true);
            for (a, b) in data.iter().zip(&rows) {
                assert!((a - b).abs() < 1e-5, "n={n}");
            }
        }
    }

    #[test]
    fn transpose_non_square() {
        let (r, c) = (37, 70);
        let src: Vec<u32> = (0..(r * c) as u32).collect();
        let mut dst = vec![0u32; r * c];
        transpose(&src, r, c, &mut dst);
        for i in 0..r {
            for j in 0..c {
                assert_eq!(dst[j * r + i], src[i * c + j]);
            }
        }
    }
}
