//! A height map given beside a normal map: its depth measured against the normals, and its
//! resampling to the normal map's size.
//!
//! A height (displacement) map's values are unitless: white is high, or — in depth maps such as
//! Godot's — deep, and how many texels of relief one unit stands for is not stored anywhere.
//! The normal map of the same surface says it: its normals imply the surface's slopes in height
//! per texel ([`gradients_from_normals`](crate::height::gradients_from_normals): `p = ∂h/∂x`, `q = ∂h/∂row`). If the height map `H`
//! describes that surface, its gradient `g = (∂H/∂x, ∂H/∂row)` is proportional to them,
//!
//! ```text
//! (p, q) ≈ s · (gx, gy)
//! ```
//!
//! with one scale `s` in texels per unit of `H`, negative for a depth map. [`fit_depth`] finds
//! `s` by least squares through the origin over both components, made robust for what real
//! pairs of maps hold:
//!
//! * the fit runs on a regular grid of at most about [`FIT_TEXELS`] texels (all of them up to
//!   512²), each with its own window of the filter below, so it costs the same at any size and
//!   makes no full-size plane;
//! * both gradient fields are box-blurred with the same 5×5 filter first (a linear filter keeps
//!   the proportion): it removes JPEG noise and the fine detail a normal map often has and its
//!   height map lacks;
//! * texels whose normal is steeper than the integrator's slope cap (`min_nz`) are left out:
//!   their implied slope is clamped, not measured;
//! * iteratively reweighted least squares with Huber weights (`k = 1.345 σ`, σ from the median
//!   absolute residual) keeps steps, seams and texels where the maps disagree from dominating.
//!
//! The fit's quality is the Pearson correlation `r` between `s·g` and `(p, q)` with the final
//! weights: near 1 when both maps describe the same relief, low when the height map is a
//! blurred mask or another surface.

use crate::error::{Error, Result};
use crate::height::{gradient_rows, HeightParams};
use crate::rows::NormalRows;
use crate::sample::sample_scalar;
use crate::scalar_map::ScalarMap;
use crate::simd::Isa;
use crate::wrap::Wrap;
use rayon::prelude::*;

/// The result of [`fit_depth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthFit {
    /// Texels of height per unit of the height map's values; negative when white is deep.
    pub scale: f32,
    /// Weighted Pearson correlation between the scaled height map's gradient and the normals'
    /// (0 when there was nothing to fit).
    pub r: f32,
    /// Texels that took part in the fit (of the grid it samples, see [`FIT_TEXELS`]).
    pub texels: usize,
}

/// Radius of the box filter applied to both gradient fields before the fit.
const BLUR_RADIUS: usize = 2;
/// Huber's constant, in robust standard deviations.
const HUBER_K: f64 = 1.345;
/// Reweighting rounds after the plain least-squares start.
const ROUNDS: usize = 6;

/// Most texels [`fit_depth`] samples: a regular grid of about this many (one texel in
/// `stride²`, `stride = ⌈√(texels / FIT_TEXELS)⌉`), so the fit costs the same at 8K as at 512².
/// The box filter makes neighbouring texels' gradients nearly equal, so a grid of a quarter of
/// a million loses little (measured in docs/height.md, "The cost of the fit").
pub const FIT_TEXELS: usize = 1 << 18;

/// Fits the depth of `height` (the normal map's size; any units) against `normals` (OpenGL
/// frame), with the slope cap of `min_nz` and the border handling of the normals'
/// [`NormalRows::wrap`]. See the module documentation for the model.
///
/// The fit runs over a regular grid of at most about [`FIT_TEXELS`] texels; at each, both
/// gradient fields are averaged over the filter's window right there, so no full-size plane is
/// made.
pub fn fit_depth<N: NormalRows + ?Sized>(
    height: &ScalarMap,
    normals: &N,
    min_nz: f32,
) -> Result<DepthFit> {
    fit_depth_sampled(height, normals, min_nz, FIT_TEXELS)
}

/// [`fit_depth`] over a grid of at most about `max_texels` texels.
fn fit_depth_sampled<N: NormalRows + ?Sized>(
    height: &ScalarMap,
    normals: &N,
    min_nz: f32,
    max_texels: usize,
) -> Result<DepthFit> {
    let (w, h) = (normals.width(), normals.height());
    let wrap = normals.wrap();
    if (height.width(), height.height()) != (w, h) {
        return Err(Error::SizeMismatch {
            expected: (w, h),
            found: (height.width(), height.height()),
        });
    }
    let params = HeightParams {
        min_nz,
        ..HeightParams::default()
    };
    params.validate()?;
    let cap = params.slope_cap();
    let isa = Isa::current();
    let stride = ((w * h) as f64 / max_texels.max(1) as f64)
        .sqrt()
        .ceil()
        .max(1.0) as usize;
    let grid = |n: usize| (stride / 2..n).step_by(stride).collect::<Vec<usize>>();
    let (xs, ys) = (grid(w), grid(h));
    let r = BLUR_RADIUS as isize;
    let k = 2 * BLUR_RADIUS + 1;
    let window = (k * k) as f64;
    // Pairs (height gradient, normals' gradient) over both components, row of samples by row.
    let rows: Vec<Vec<(f64, f64)>> = ys
        .par_iter()
        .map_init(
            || std::array::from_fn::<Vec<f32>, 5, _>(|_| Vec::new()),
            |[buf, p, q, gx, gy], &y| {
                // Both gradients of the window's rows (addressed with the wrap), whole rows.
                for v in [&mut *p, &mut *q, &mut *gx, &mut *gy] {
                    v.resize(k * w, 0.0);
                }
                let wy = |j: usize| wrap.index(y as isize + j as isize - r, h);
                for j in 0..k {
                    let rows = j * w..(j + 1) * w;
                    let (pr, qr) = (&mut p[rows.clone()], &mut q[rows.clone()]);
                    gradient_rows(isa, normals, wy(j), min_nz, cap, buf, pr, qr);
                    central_gradient_row(height, wy(j), wrap, &mut gx[rows.clone()], &mut gy[rows]);
                }
                let mut out = Vec::with_capacity(2 * xs.len());
                for &x in &xs {
                    // A texel at the cap carries a clamped slope: out of the fit.
                    let centre = BLUR_RADIUS * w + x;
                    if !(p[centre].abs() < 0.999 * cap && q[centre].abs() < 0.999 * cap) {
                        continue;
                    }
                    let [mut sp, mut sq, mut sgx, mut sgy] = [0.0f64; 4];
                    for j in 0..k {
                        for i in -r..=r {
                            let tx = wrap.index(x as isize + i, w);
                            let t = j * w + tx;
                            sp += p[t] as f64;
                            sq += q[t] as f64;
                            sgx += gx[t] as f64;
                            sgy += gy[t] as f64;
                        }
                    }
                    let values = [sgx, sp, sgy, sq].map(|v| v / window);
                    if values.iter().all(|v| v.is_finite()) {
                        out.push((values[0], values[1]));
                        out.push((values[2], values[3]));
                    }
                }
                out
            },
        )
        .collect();
    let pairs = rows.concat();
    let texels = pairs.len() / 2;
    let mut weights = vec![1.0f64; pairs.len()];
    let mut scale = weighted_slope(&pairs, &weights);
    // One residual buffer and one scratch copy for the median, reused by every round.
    let mut residuals = vec![0.0f64; pairs.len()];
    let mut scratch = Vec::with_capacity(pairs.len());
    for _ in 0..ROUNDS {
        let Some(s) = scale else { break };
        for (r, &(g, n)) in residuals.iter_mut().zip(&pairs) {
            *r = (n - s * g).abs();
        }
        scratch.clear();
        scratch.extend_from_slice(&residuals);
        let sigma = 1.4826 * median(&mut scratch);
        if sigma <= 1e-12 {
            break;
        }
        let k = HUBER_K * sigma;
        for (wt, &r) in weights.iter_mut().zip(&residuals) {
            *wt = if r <= k { 1.0 } else { k / r };
        }
        scale = weighted_slope(&pairs, &weights);
    }
    let Some(scale) = scale else {
        return Ok(DepthFit {
            scale: 0.0,
            r: 0.0,
            texels,
        });
    };
    let r = weighted_correlation(&pairs, &weights) * scale.signum();
    Ok(DepthFit {
        scale: scale as f32,
        r: r as f32,
        texels,
    })
}

/// `∂H/∂x` and `∂H/∂row` along row `y` by central differences (neighbours addressed with
/// `wrap`), one-sided at clamped borders, into `gx` and `gy`.
fn central_gradient_row(map: &ScalarMap, y: usize, wrap: Wrap, gx: &mut [f32], gy: &mut [f32]) {
    let (w, h) = (map.width(), map.height());
    // At a clamped border the neighbour beyond is the texel itself: a one-sided step.
    let span = |i: usize, n: usize| match wrap {
        Wrap::Clamp if i == 0 || i + 1 == n => 1.0,
        _ => 2.0,
    };
    let row = map.row(y);
    let (up, down) = (
        map.row(wrap.index(y as isize - 1, h)),
        map.row(wrap.index(y as isize + 1, h)),
    );
    let sy = span(y, h);
    for x in 0..w {
        let (l, r) = if x > 0 && x + 1 < w {
            (row[x - 1], row[x + 1])
        } else {
            let at = |x: isize| row[wrap.index(x, w)];
            (at(x as isize - 1), at(x as isize + 1))
        };
        gx[x] = (r - l) / span(x, w);
        gy[x] = (down[x] - up[x]) / sy;
    }
}

/// The weighted least-squares slope through the origin of `n ≈ s·g`; `None` when the height
/// gradient is (nearly) zero everywhere.
fn weighted_slope(pairs: &[(f64, f64)], weights: &[f64]) -> Option<f64> {
    let (mut gg, mut gn, mut nn) = (0.0, 0.0, 0.0);
    for (&(g, n), &wt) in pairs.iter().zip(weights) {
        gg += wt * g * g;
        gn += wt * g * n;
        nn += wt * n * n;
    }
    (gg > 1e-12 * nn.max(1e-30) && gg > 0.0).then(|| gn / gg)
}

/// The weighted Pearson correlation of the pairs.
fn weighted_correlation(pairs: &[(f64, f64)], weights: &[f64]) -> f64 {
    let total: f64 = weights.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    let (mut mg, mut mn) = (0.0, 0.0);
    for (&(g, n), &wt) in pairs.iter().zip(weights) {
        mg += wt * g;
        mn += wt * n;
    }
    mg /= total;
    mn /= total;
    let (mut sgn, mut sgg, mut snn) = (0.0, 0.0, 0.0);
    for (&(g, n), &wt) in pairs.iter().zip(weights) {
        sgn += wt * (g - mg) * (n - mn);
        sgg += wt * (g - mg) * (g - mg);
        snn += wt * (n - mn) * (n - mn);
    }
    if sgg <= 0.0 || snn <= 0.0 {
        0.0
    } else {
        sgn / (sgg * snn).sqrt()
    }
}

fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mid = values.len() / 2;
    let (_, m, _) = values.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    *m
}

/// `height` resampled to `width × height_out` texels by bilinear interpolation, texel centres
/// aligned (`u = (x + ½)·W/w − ½`), borders addressed through `wrap`. The same size returns a
/// copy.
pub fn resample(map: &ScalarMap, width: usize, height: usize, wrap: Wrap) -> Result<ScalarMap> {
    if (map.width(), map.height()) == (width, height) {
        return Ok(map.clone());
    }
    let sx = map.width() as f32 / width as f32;
    let sy = map.height() as f32 / height as f32;
    ScalarMap::from_fn(width, height, |x, y| {
        let u = (x as f32 + 0.5) * sx - 0.5;
        let v = (y as f32 + 0.5) * sy - 0.5;
        sample_scalar(map, u, v, wrap)
    })
}

/// `scale · (H − mean(H))`: the height map in texels, mean zero, as the height-based methods
/// take it (in place: the map is taken and given back).
pub fn calibrated(mut height: ScalarMap, scale: f32) -> ScalarMap {
    let mean = height.mean() as f32;
    height
        .data_mut()
        .iter_mut()
        .for_each(|v| *v = (*v - mean) * scale);
    height
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::NormalMap;

    /// A tileable relief and its normal map made the way a bake makes it: heights at 4× the
    /// resolution, normals taken there and box-averaged down (not the central difference the
    /// fit uses).
    fn surface(n: usize, depth: f32) -> (ScalarMap, NormalMap) {
        let fine = 4 * n;
        let t = std::f32::consts::TAU / fine as f32;
        let hf = |x: f32, y: f32| {
            (t * (3.0 * x + y)).sin() * 0.6
                + (t * (x - 5.0 * y)).cos() * 0.3
                + (t * (9.0 * x + 4.0 * y)).sin() * 0.1
        };
        let slope = |x: f32, y: f32| {
            let e = 0.25;
            (
                (hf(x + e, y) - hf(x - e, y)) / (2.0 * e),
                (hf(x, y + e) - hf(x, y - e)) / (2.0 * e),
            )
        };
        let mut nx = vec![0.0; n * n];
        let mut ny = vec![0.0; n * n];
        let mut nz = vec![0.0; n * n];
        for y in 0..n {
            for x in 0..n {
                let (mut ax, mut ay, mut az) = (0.0, 0.0, 0.0);
                for j in 0..4 {
                    for i in 0..4 {
                        let (fx, fy) = ((4 * x + i) as f32 + 0.5, (4 * y + j) as f32 + 0.5);
                        // Height in coarse texels: depth · hf, slopes per coarse texel.
                        let (dx, dy) = slope(fx, fy);
                        let (dx, dy) = (dx * depth * 4.0, dy * depth * 4.0);
                        let len = (dx * dx + dy * dy + 1.0).sqrt();
                        ax += -dx / len;
                        ay += dy / len;
                        az += 1.0 / len;
                    }
                }
                let len = (ax * ax + ay * ay + az * az).sqrt();
                nx[y * n + x] = ax / len;
                ny[y * n + x] = ay / len;
                nz[y * n + x] = az / len;
            }
        }
        let height = ScalarMap::from_fn(n, n, |x, y| {
            hf(4.0 * x as f32 + 2.0, 4.0 * y as f32 + 2.0) * 0.5 + 0.5
        })
        .unwrap();
        (height, NormalMap::from_planes(n, n, nx, ny, nz).unwrap())
    }

    fn quantised(map: &ScalarMap, levels: f32) -> ScalarMap {
        let mut out = map.clone();
        out.data_mut()
            .iter_mut()
            .for_each(|v| *v = (*v * levels).round() / levels);
        out
    }

    /// Deterministic noise in [−a, a].
    fn noisy(map: &ScalarMap, a: f32) -> ScalarMap {
        let mut state = 0x2545_f491u32;
        let mut out = map.clone();
        out.data_mut().iter_mut().for_each(|v| {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            *v += a * ((state as f32 / u32::MAX as f32) * 2.0 - 1.0);
        });
        out
    }

    #[test]
    fn the_fit_recovers_scale_and_sign_within_two_percent() {
        let depth = 6.0;
        let (height01, normals) = surface(96, depth);
        // The map's values span [0, 1] for 2 units of hf: the true scale is 2·depth.
        let truth = 2.0 * depth;
        for (label, h, sign) in [
            ("16-bit", quantised(&height01, 65535.0), 1.0),
            ("8-bit", quantised(&height01, 255.0), 1.0),
            (
                "8-bit noisy",
                noisy(&quantised(&height01, 255.0), 2.0 / 255.0),
                1.0,
            ),
            (
                "16-bit depth map",
                quantised(
                    &ScalarMap::from_fn(96, 96, |x, y| 1.0 - height01.get(x, y)).unwrap(),
                    65535.0,
                ),
                -1.0,
            ),
        ] {
            // Every texel, and one in 3 × 3 (what a map above FIT_TEXELS gets).
            for (max, texels) in [(FIT_TEXELS, 96 * 96), (96 * 96 / 9, 32 * 32)] {
                let fit = fit_depth_sampled(&h, &normals, 0.05, max).unwrap();
                let error = (fit.scale - sign * truth).abs() / truth;
                assert!(
                    error < 0.02,
                    "{label} ({max}): scale {} vs {}",
                    fit.scale,
                    sign * truth
                );
                assert!(fit.r > 0.95, "{label} ({max}): r {}", fit.r);
                assert!(
                    fit.texels <= texels && fit.texels > texels * 9 / 10,
                    "{label}"
                );
            }
        }
    }

    #[test]
    fn an_unrelated_or_flat_height_map_fits_poorly() {
        let (_, normals) = surface(64, 4.0);
        let other = ScalarMap::from_fn(64, 64, |x, y| {
            ((x as f32 * 0.7).sin() * (y as f32 * 0.3).cos()) * 0.5 + 0.5
        })
        .unwrap();
        let fit = fit_depth(&other, &normals, 0.05).unwrap();
        assert!(fit.r.abs() < 0.3, "{fit:?}");
        let flat = ScalarMap::filled(64, 64, 0.5).unwrap();
        let fit = fit_depth(&flat, &normals, 0.05).unwrap();
        assert_eq!((fit.scale, fit.r), (0.0, 0.0));
        let small = ScalarMap::filled(32, 32, 0.5).unwrap();
        let fit = fit_depth(
            &small,
            &NormalMap::flat(32, 32).unwrap().with_wrap(Wrap::Clamp),
            0.05,
        )
        .unwrap();
        assert_eq!(fit.scale, 0.0);
        assert!(matches!(
            fit_depth(
                &flat,
                &NormalMap::flat(32, 16).unwrap().with_wrap(Wrap::Clamp),
                0.05
            ),
            Err(Error::SizeMismatch { .. })
        ));
    }

    #[test]
    fn resampling_keeps_smooth_maps_and_sizes() {
        let fine = ScalarMap::from_fn(64, 32, |x, _| x as f32 / 63.0).unwrap();
        let up = resample(&fine, 128, 64, Wrap::Clamp).unwrap();
        assert_eq!((up.width(), up.height()), (128, 64));
        // A linear ramp stays linear between the centres.
        assert!((up.get(64, 10) - fine.get(32, 5) + 0.5 / 63.0 * 0.5).abs() < 0.02);
        let same = resample(&fine, 64, 32, Wrap::Clamp).unwrap();
        assert_eq!(same, fine);
        let h = calibrated(fine, 4.0);
        assert!(h.mean().abs() < 1e-5);
        assert!((h.get(63, 0) - h.get(0, 0) - 4.0).abs() < 1e-5);
    }
}
