//! A height map given beside a normal map: its depth measured against the normals, and its
//! resampling to the normal map's size.
//!
//! A height (displacement) map's values are unitless: white is high, or — in depth maps such as
//! Godot's — deep, and how many texels of relief one unit stands for is not stored anywhere.
//! The normal map of the same surface says it: its normals imply the surface's slopes in height
//! per texel ([`gradients_from_normals`]: `p = ∂h/∂x`, `q = ∂h/∂row`). If the height map `H`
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
use crate::filter::box_blur;
use crate::height::{gradients_from_normals, HeightParams};
use crate::normal_map::NormalMap;
use crate::sample::sample_scalar;
use crate::scalar_map::ScalarMap;
use crate::wrap::Wrap;

/// The result of [`fit_depth`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthFit {
    /// Texels of height per unit of the height map's values; negative when white is deep.
    pub scale: f32,
    /// Weighted Pearson correlation between the scaled height map's gradient and the normals'
    /// (0 when there was nothing to fit).
    pub r: f32,
    /// Texels that took part in the fit.
    pub texels: usize,
}

/// Radius of the box filter applied to both gradient fields before the fit.
const BLUR_RADIUS: usize = 2;
/// Huber's constant, in robust standard deviations.
const HUBER_K: f64 = 1.345;
/// Reweighting rounds after the plain least-squares start.
const ROUNDS: usize = 6;

/// Fits the depth of `height` (the normal map's size; any units) against `normals` (OpenGL
/// frame), with the slope cap of `min_nz` and the border handling of the normals'
/// [`NormalMap::wrap`]. See the module documentation for the model.
pub fn fit_depth(height: &ScalarMap, normals: &NormalMap, min_nz: f32) -> Result<DepthFit> {
    let (w, h) = (normals.width(), normals.height());
    let wrap = normals.wrap();
    if (height.width(), height.height()) != (w, h) {
        return Err(Error::SizeMismatch {
            expected: (w, h),
            found: (height.width(), height.height()),
        });
    }
    let (p, q) = gradients_from_normals(normals, min_nz)?;
    let cap = HeightParams {
        min_nz,
        ..HeightParams::default()
    }
    .slope_cap();
    // Texels at the cap carry a clamped slope: out of the fit.
    let usable: Vec<bool> = p
        .data()
        .iter()
        .zip(q.data())
        .map(|(&a, &b)| a.abs() < 0.999 * cap && b.abs() < 0.999 * cap)
        .collect();
    let (gx, gy) = central_gradient(height, wrap);
    let blur = |m: &ScalarMap| box_blur(m, BLUR_RADIUS, wrap);
    let (p, q, gx, gy) = (blur(&p), blur(&q), blur(&gx), blur(&gy));
    // Pairs (height gradient, normals' gradient) over both components.
    let mut pairs: Vec<(f64, f64)> = Vec::with_capacity(2 * w * h);
    for (i, &ok) in usable.iter().enumerate() {
        let values = [gx.data()[i], p.data()[i], gy.data()[i], q.data()[i]];
        if ok && values.iter().all(|v| v.is_finite()) {
            pairs.push((values[0] as f64, values[1] as f64));
            pairs.push((values[2] as f64, values[3] as f64));
        }
    }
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

/// `∂H/∂x` and `∂H/∂row` by central differences, one-sided at clamped borders.
fn central_gradient(map: &ScalarMap, wrap: Wrap) -> (ScalarMap, ScalarMap) {
    let (w, h) = (map.width(), map.height());
    let at = |x: isize, y: isize| map.get(wrap.index(x, w), wrap.index(y, h));
    let span = |i: isize, n: usize| -> f32 {
        match wrap {
            Wrap::Repeat => 2.0,
            // At a clamped border the neighbour beyond is the texel itself: a one-sided step.
            Wrap::Clamp => {
                if i == 0 || i as usize == n - 1 {
                    1.0
                } else {
                    2.0
                }
            }
        }
    };
    let mut gx = Vec::with_capacity(w * h);
    let mut gy = Vec::with_capacity(w * h);
    for y in 0..h as isize {
        for x in 0..w as isize {
            gx.push((at(x + 1, y) - at(x - 1, y)) / span(x, w));
            gy.push((at(x, y + 1) - at(x, y - 1)) / span(y, h));
        }
    }
    (
        ScalarMap::from_vec(w, h, gx).expect("same size"),
        ScalarMap::from_vec(w, h, gy).expect("same size"),
    )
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
/// take it.
pub fn calibrated(height: &ScalarMap, scale: f32) -> ScalarMap {
    let mean = height.mean() as f32;
    let mut out = height.clone();
    out.data_mut()
        .iter_mut()
        .for_each(|v| *v = (*v - mean) * scale);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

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
            let fit = fit_depth(&h, &normals, 0.05).unwrap();
            let error = (fit.scale - sign * truth).abs() / truth;
            assert!(
                error < 0.02,
                "{label}: scale {} vs {}",
                fit.scale,
                sign * truth
            );
            assert!(fit.r > 0.95, "{label}: r {}", fit.r);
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
        let h = calibrated(&fine, 4.0);
        assert!(h.mean().abs() < 1e-5);
        assert!((h.get(63, 0) - h.get(0, 0) - 4.0).abs() < 1e-5);
    }
}
