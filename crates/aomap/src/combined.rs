//! The combined method: the local differential term fused with the exact-horizon term.
//!
//! The two ideas fail in different places. The differential method sees only how the normal
//! changes within ±step texels: it catches cracks, seams and grooves that a normal map encodes as
//! sharp normal changes, but knows nothing of large-scale depth. The horizon method integrates a
//! height field from the normals and measures real hemispherical visibility, but the fine
//! "sprinkle" of a normal map (grain, pores, crumbs, JPEG noise) integrates into a rough height
//! whose every bump occludes its neighbours, although the baked AO of the real geometry ignores
//! it; on planks and other grainy materials that alone brought the horizon term down to r ≈ 0.35.
//!
//! Three steps, each measured on real materials (`docs/combined.md`):
//!
//! 1. **Smooth before integrating.** The horizon term sweeps the height of the normals blurred
//!    with a Gaussian of σ = [`NORMAL_SMOOTHING`] texels (renormalised), while its cosine term
//!    still uses the full-resolution normals. Relief at the scale of the radius survives; the
//!    texel-scale noise does not become occluders.
//! 2. **Detrend.** The height minus its Gaussian blur of σ = [`HIGH_PASS_PER_RADIUS`] × radius,
//!    so low-frequency drift from non-integrable normals cannot tilt whole regions into shadow
//!    ([`detrend_height`]). Within a finite radius this changed nothing measurable; it is a
//!    guard for long radii, nearly free.
//! 3. **Multi-scale differential.** The differential AO is averaged over the steps `s`, `2s`,
//!    `4s` ([`multiscale_differential`]), so grooves a few texels wide register as well as
//!    one-texel seams.
//!
//! The fusion works on occlusion, `o = 1 − AO`. Each term's occlusion is divided by its own
//! spread over the image (its standard deviation), so that neither dominates merely because of
//! its dynamic range; the weighted sum is then brought back to the horizon term's spread, which is
//! physically scaled (a flat map has no spread and so gets no invented occlusion):
//!
//! ```text
//! o_d = 1 − mean_k AO_differential(step·2^k),  k = 0, 1, 2
//! o_h = 1 − AO_horizon(detrend(integrate(blur(normals, 1.5))), normals, radius)
//! o   = σ_h · (w · o_d / σ_d + (1 − w) · o_h / σ_h)
//! AO  = clamp(1 − o, 0, 1)
//! ```
//!
//! with `w` = `mix` (the weight of the differential term, default 0.5) and radius 32 texels.
//! When a term is constant (σ = 0) it contributes nothing. A product `AO_h · (1 − k·o_d)` and
//! rank (quantile) normalisation were tried instead of the sum and were no better.

use crate::differential::{differential_ao, DifferentialParams};
use crate::error::{Error, Result};
use crate::filter::{blur_normals, high_pass};
use crate::height::{integrate_normals, HeightParams};
use crate::horizon::{horizon_ao, HorizonParams};
use crate::normal_map::NormalMap;
use crate::scalar_map::ScalarMap;

/// Default occluder radius of the horizon term, texels: the high-pass of the height is tied to
/// it, so the combined method needs a finite one.
pub const DEFAULT_RADIUS: f32 = 32.0;

/// Default weight of the differential term.
pub const DEFAULT_MIX: f32 = 0.5;

/// σ of the height high-pass as a multiple of the horizon radius. Measured to change nothing
/// at the default radius (the radius already bounds what drift can do), it is kept as a guard
/// for long radii.
pub const HIGH_PASS_PER_RADIUS: f32 = 2.0;

/// σ, texels, of the blur of the normals before they are integrated for the horizon term.
pub const NORMAL_SMOOTHING: f32 = 1.5;

/// The differential term is the mean over the steps `s`, `2s`, `4s` (`s` = its `step`).
pub const DIFFERENTIAL_OCTAVES: u32 = 3;

/// Parameters of the combined method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CombinedParams {
    /// The differential term.
    pub differential: DifferentialParams,
    /// Height integration for the horizon term.
    pub height: HeightParams,
    /// The horizon term.
    pub horizon: HorizonParams,
    /// Weight `w` of the differential term in `[0, 1]`; `1 − w` goes to the horizon term.
    pub mix: f32,
}

impl Default for CombinedParams {
    fn default() -> Self {
        Self {
            differential: DifferentialParams::default(),
            height: HeightParams::default(),
            horizon: HorizonParams {
                radius: DEFAULT_RADIUS,
                ..HorizonParams::default()
            },
            mix: DEFAULT_MIX,
        }
    }
}

impl CombinedParams {
    /// Checks every part, and `mix` in `[0, 1]`.
    pub fn validate(&self) -> Result<()> {
        self.differential.validate()?;
        self.height.validate()?;
        self.horizon.validate()?;
        if !(0.0..=1.0).contains(&self.mix) {
            return Err(Error::InvalidParameter {
                name: "mix",
                value: self.mix as f64,
                reason: "must be between 0 and 1",
            });
        }
        Ok(())
    }
}

/// Computes the combined AO of `normals` (see the module documentation).
pub fn combined_ao(normals: &NormalMap, params: &CombinedParams) -> Result<ScalarMap> {
    params.validate()?;
    let height = combined_height(normals, params)?;
    let horizon = horizon_ao(&height, normals, &params.horizon)?;
    let differential = multiscale_differential(normals, &params.differential)?;
    Ok(fuse(&differential, &horizon, params.mix))
}

/// The height field the horizon term of the combined method sweeps: the normals blurred by
/// [`NORMAL_SMOOTHING`], integrated with `params.height`, then [`detrend_height`]. Callers that
/// want the bent normals run [`horizon_ao_with_bent_normals`](crate::horizon) on it with the
/// full-resolution normals.
pub fn combined_height(normals: &NormalMap, params: &CombinedParams) -> Result<ScalarMap> {
    let smooth = blur_normals(normals, NORMAL_SMOOTHING, params.height.wrap)?;
    let height = integrate_normals(&smooth, &params.height)?;
    detrend_height(&height, &params.horizon)
}

/// The differential term of the combined method: the mean differential AO over the steps
/// `s, 2s, …` ([`DIFFERENTIAL_OCTAVES`] of them).
pub fn multiscale_differential(
    normals: &NormalMap,
    params: &DifferentialParams,
) -> Result<ScalarMap> {
    let mut acc = vec![0.0f32; normals.len()];
    for octave in 0..DIFFERENTIAL_OCTAVES {
        let p = DifferentialParams {
            step: params.step * (1u32 << octave) as f32,
            ..*params
        };
        let d = differential_ao(normals, &p)?;
        acc.iter_mut().zip(d.data()).for_each(|(a, v)| *a += v);
    }
    let inv = 1.0 / DIFFERENTIAL_OCTAVES as f32;
    acc.iter_mut().for_each(|a| *a *= inv);
    ScalarMap::from_vec(normals.width(), normals.height(), acc)
}

/// The combined AO from the normals and a horizon AO already computed on
/// [`combined_height`] (for callers that also want the bent normals of that sweep): runs the
/// multi-scale differential term and fuses.
pub fn combined_from_parts(
    normals: &NormalMap,
    horizon: &ScalarMap,
    params: &CombinedParams,
) -> Result<ScalarMap> {
    params.validate()?;
    let differential = multiscale_differential(normals, &params.differential)?;
    Ok(fuse(&differential, horizon, params.mix))
}

/// The height the horizon term of the combined method sees: `height` minus its Gaussian blur
/// of σ = [`HIGH_PASS_PER_RADIUS`] × radius (see the module documentation). An unlimited
/// radius leaves the height unchanged.
pub fn detrend_height(height: &ScalarMap, horizon: &HorizonParams) -> Result<ScalarMap> {
    if !horizon.radius.is_finite() {
        return Ok(height.clone());
    }
    high_pass(height, HIGH_PASS_PER_RADIUS * horizon.radius, horizon.wrap)
}

/// Fuses a differential and a horizon AO map of the same size (see the module documentation).
pub fn fuse(differential: &ScalarMap, horizon: &ScalarMap, mix: f32) -> ScalarMap {
    let sd = std_dev(differential.data());
    let sh = std_dev(horizon.data());
    let wd = if sd > 0.0 { mix as f64 * sh / sd } else { 0.0 };
    let wh = 1.0 - mix as f64;
    let data = differential
        .data()
        .iter()
        .zip(horizon.data())
        .map(|(&d, &h)| {
            let o = wd * (1.0 - d as f64) + wh * (1.0 - h as f64);
            (1.0 - o).clamp(0.0, 1.0) as f32
        })
        .collect();
    ScalarMap::from_vec(differential.width(), differential.height(), data)
        .expect("same size as the inputs")
}

fn std_dev(v: &[f32]) -> f64 {
    let n = v.len() as f64;
    let mean = v.iter().map(|&x| x as f64).sum::<f64>() / n;
    (v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flat_map_is_unoccluded() {
        let m = NormalMap::flat(16, 8).unwrap();
        let ao = combined_ao(&m, &CombinedParams::default()).unwrap();
        assert!(ao.data().iter().all(|&v| (v - 1.0).abs() < 1e-5));
    }

    #[test]
    fn mix_extremes_reduce_to_one_term() {
        let d = ScalarMap::from_vec(4, 1, vec![1.0, 0.8, 0.6, 0.9]).unwrap();
        let h = ScalarMap::from_vec(4, 1, vec![0.9, 0.9, 0.5, 1.0]).unwrap();
        assert_eq!(fuse(&d, &h, 0.0), h);
        let only_d = fuse(&d, &h, 1.0);
        // Pure differential, rescaled to the horizon term's spread.
        let r = |m: &ScalarMap, i: usize, j: usize| m.data()[i] - m.data()[j];
        assert!((r(&only_d, 0, 1) / r(&only_d, 0, 2) - r(&d, 0, 1) / r(&d, 0, 2)).abs() < 1e-5);
    }

    #[test]
    fn output_is_in_unit_range_and_parts_agree() {
        let height = crate::synth::generate(crate::synth::Kind::Bricks, 256, 128, 3);
        let normals = crate::synth::normals_from_height(&height, crate::Wrap::Repeat);
        let p = CombinedParams::default();
        let ao = combined_ao(&normals, &p).unwrap();
        assert!(ao.data().iter().all(|v| (0.0..=1.0).contains(v)));
        let (lo, hi) = ao.min_max();
        assert!(lo < hi - 0.05, "bricks have occluded mortar: {lo}..{hi}");
        let h = combined_height(&normals, &p).unwrap();
        let hor = horizon_ao(&h, &normals, &p.horizon).unwrap();
        assert_eq!(combined_from_parts(&normals, &hor, &p).unwrap(), ao);
    }

    #[test]
    fn a_wide_swell_is_detrended_away() {
        // One period of a tall sine across a wide image: no local relief.
        let (w, h) = (1024, 4);
        let k = 2.0 * std::f32::consts::PI / w as f32;
        let height = ScalarMap::from_fn(w, h, |x, _| 8.0 * (k * x as f32).sin()).unwrap();
        let hp = detrend_height(&height, &CombinedParams::default().horizon).unwrap();
        let (lo, hi) = hp.min_max();
        assert!(hi - lo < 0.1 * 16.0, "swell left: {lo}..{hi}");
        let unlimited = HorizonParams::default();
        assert_eq!(detrend_height(&height, &unlimited).unwrap(), height);
    }

    #[test]
    fn invalid_mix_is_an_error() {
        let m = NormalMap::flat(4, 4).unwrap();
        let p = CombinedParams {
            mix: 1.5,
            ..Default::default()
        };
        assert!(combined_ao(&m, &p).is_err());
    }
}
