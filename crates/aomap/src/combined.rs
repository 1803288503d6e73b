//! The combined method: the local differential term fused with the exact-horizon term and a
//! cavity term on the height integrated from the normals.
//!
//! The ideas fail in different places. The differential method sees only how the normal changes
//! within ±step texels: it catches cracks, seams and grooves that a normal map encodes as sharp
//! normal changes, but knows nothing of large-scale depth. The horizon method integrates a height
//! field from the normals and measures real hemispherical visibility, but the fine "sprinkle" of
//! a normal map (grain, pores, crumbs, JPEG noise) integrates into a rough height whose every bump
//! occludes its neighbours, although the baked AO of the real geometry ignores it; and the depth
//! of vertical steps and deep gaps, which a normal map records only as a thin line of tilted
//! texels, is lost in the integration, so the integrated relief is too shallow.
//!
//! Five steps, each measured on real materials and on synthetic fields (`docs/combined.md`):
//!
//! 1. **Smooth before integrating.** The height terms use the normals blurred with a Gaussian of
//!    σ = [`NORMAL_SMOOTHING`] texels (renormalised), while the horizon's cosine term still uses
//!    the full-resolution normals. Texel-scale noise does not become occluders.
//! 2. **Deepen.** The integrated height is multiplied by [`RELIEF_GAIN`] (on top of the
//!    `height_scale` setting): the integration loses depth wherever the normal map cannot encode
//!    it (steps, gaps, 8-bit and JPEG-softened slopes, and the smoothing itself): the previous
//!    fusion was far brighter than the baked AO of the test materials, and twice the integrated
//!    relief matched them better (mean r 0.789 against 0.774 with the gain 1). On synthetic
//!    fields, whose normals lose no depth, it costs a little (r 0.926 against 0.944, and a
//!    darker output); the fusion is still closer to their ray-traced truth than before (0.897).
//! 3. **Detrend.** The height minus its Gaussian blur of σ = [`HIGH_PASS_PER_RADIUS`] × radius,
//!    so low-frequency drift from non-integrable normals cannot tilt whole regions into shadow
//!    ([`detrend_height`]). Within a finite radius this changed nothing measurable (every
//!    leave-one-out fold over 0, ½, 1 and 2 × radius chooses none, `docs/combined.md`); it is a
//!    guard for long radii, not a tuned constant. A tiling map's integration applies it in its
//!    spectrum ([`integrate_normals_high_pass`]), where it costs one multiplication per
//!    frequency.
//! 4. **Multi-scale differential.** The differential AO is averaged over the steps `s`, `2s`,
//!    `4s` ([`multiscale_differential`]), so grooves a few texels wide register as well as
//!    one-texel seams.
//! 5. **Cavity.** How far each texel lies below the Gaussian mean (σ = [`CAVITY_SIGMA`]) of the
//!    height around it, `c = blur(h, σ) − h` ([`cavity`]): a band-pass of the height, `≈ σ²/2 ·
//!    ∇²h` for small σ, i.e. the divergence of the slopes (positive in hollows). It marks grooves and the feet of
//!    ridges a few texels wide, which the differential term sees only at its own step and the
//!    horizon term only when they are deep.
//!
//! The fusion works on occlusion, `o = 1 − AO`. Each term's occlusion is divided by its own
//! spread over the image (its standard deviation), so that none dominates merely because of
//! its dynamic range; the weighted sum is then brought back to the horizon term's spread, which is
//! physically scaled (a flat map has no spread and so gets no invented occlusion):
//!
//! ```text
//! n'  = blur(normals, 0.75)
//! h   = detrend(RELIEF_GAIN · height_scale · integrate(n'))
//! o_d = 1 − mean_k AO_differential(step·2^k),  k = 0, 1, 2
//! o_h = 1 − AO_horizon(h, normals, radius)
//! o_c = blur(h, 8) − h
//! o   = σ_h · ((1 − c)·(w·o_d/σ_d + (1 − w)·o_h/σ_h) + c·o_c/σ_c)
//! AO  = clamp(1 − o, 0, 1)
//! ```
//!
//! with `w` = `mix` (the weight of the differential term against the horizon term, default 0.5),
//! `c` = [`CAVITY_WEIGHT`] and radius 32 texels. A term that is constant (σ = 0) contributes
//! nothing and the weights of the others are renormalised to sum to 1. A product
//! `AO_h · (1 − k·o_d)`, rank (quantile) normalisation, robust spreads (MAD, 10–90 % range), a
//! soft clip of each term, a mean over several radii and a height scale chosen per map from its
//! slope statistics were tried as well and were no better.

use crate::differential::{mean_differential_ao, DifferentialParams};
use crate::error::{Error, Result};
use crate::filter::{blur_normals, gaussian_blur, high_pass, SmoothedNormals};
use crate::height::{integrate_normals, integrate_normals_high_pass, HeightParams};
use crate::horizon::{horizon_ao, HorizonParams};
#[cfg(test)]
use crate::normal_map::NormalMap;
use crate::rows::NormalRows;
use crate::scalar_map::ScalarMap;
use crate::wrap::Wrap;
use rayon::prelude::*;

/// Default occluder radius of the horizon term, texels: the high-pass of the height is tied to
/// it, so the combined method needs a finite one.
pub const DEFAULT_RADIUS: f32 = 32.0;

/// Default weight of the differential term against the horizon term.
pub const DEFAULT_MIX: f32 = 0.5;

/// σ of the height high-pass as a multiple of the horizon radius. Measured to change nothing
/// at the default radius (the radius already bounds what drift can do), it is kept as a guard
/// for long radii.
pub const HIGH_PASS_PER_RADIUS: f32 = 2.0;

/// σ, texels, of the blur of the normals before they are integrated for the height terms.
pub const NORMAL_SMOOTHING: f32 = 0.75;

/// Factor on the integrated height of the horizon and cavity terms, on top of
/// [`HeightParams::height_scale`]: the integration understates the relief (see the module
/// documentation).
pub const RELIEF_GAIN: f32 = 2.0;

/// The differential term is the mean over the steps `s`, `2s`, `4s` (`s` = its `step`).
pub const DIFFERENTIAL_OCTAVES: u32 = 3;

/// σ, texels, of the local mean that the cavity term measures the height against.
pub const CAVITY_SIGMA: f32 = 8.0;

/// Weight `c` of the cavity term; `1 − c` goes to the differential and horizon terms.
pub const CAVITY_WEIGHT: f32 = 0.2;

/// Parameters of the combined method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CombinedParams {
    /// The differential term.
    pub differential: DifferentialParams,
    /// Height integration for the horizon and cavity terms (its `height_scale` is multiplied
    /// by [`RELIEF_GAIN`]).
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
pub fn combined_ao<N: NormalRows + ?Sized>(
    normals: &N,
    params: &CombinedParams,
) -> Result<ScalarMap> {
    params.validate()?;
    let height = combined_height(normals, params)?;
    crate::progress::stage("horizon");
    let horizon = horizon_ao(&height, normals, &params.horizon)?;
    combined_from_parts(normals, &height, &horizon, params)
}

/// The height field the horizon and cavity terms of the combined method see: the normals
/// blurred by [`NORMAL_SMOOTHING`], integrated with `params.height` and [`RELIEF_GAIN`], then
/// [`detrend_height`]. Callers that want the bent normals run
/// [`horizon_ao_with_bent_normals`](crate::horizon) on it with the full-resolution normals.
pub fn combined_height<N: NormalRows + ?Sized>(
    normals: &N,
    params: &CombinedParams,
) -> Result<ScalarMap> {
    let hp = HeightParams {
        height_scale: params.height.height_scale * RELIEF_GAIN,
        ..params.height
    };
    // The blurred normals are computed band by band as the integration reads them (the same
    // values as `blur_normals`, never stored).
    // The detrending high-pass is applied by the integration itself (in the frequency domain
    // of a periodic map; see `integrate_normals_high_pass`).
    crate::progress::stage("smooth and integrate");
    let sigma = HIGH_PASS_PER_RADIUS * params.horizon.radius;
    fn integrate<N: NormalRows + ?Sized>(
        n: &N,
        hp: &HeightParams,
        sigma: f32,
    ) -> Result<ScalarMap> {
        if sigma.is_finite() {
            integrate_normals_high_pass(n, hp, sigma)
        } else {
            integrate_normals(n, hp)
        }
    }
    match SmoothedNormals::new(normals, NORMAL_SMOOTHING)? {
        Some(smooth) => integrate(&smooth, &hp, sigma),
        None => integrate(&blur_normals(normals, NORMAL_SMOOTHING)?, &hp, sigma),
    }
}

/// The differential term of the combined method: the mean differential AO over the steps
/// `s, 2s, …` ([`DIFFERENTIAL_OCTAVES`] of them).
pub fn multiscale_differential<N: NormalRows + ?Sized>(
    normals: &N,
    params: &DifferentialParams,
) -> Result<ScalarMap> {
    let steps: Vec<DifferentialParams> = (0..DIFFERENTIAL_OCTAVES)
        .map(|octave| DifferentialParams {
            step: params.step * (1u32 << octave) as f32,
            ..*params
        })
        .collect();
    mean_differential_ao(normals, &steps)
}

/// The cavity term `c = blur(h, σ) − h` (σ = [`CAVITY_SIGMA`], addressed with `wrap`):
/// positive where a texel lies below the mean of the height around it.
pub fn cavity(height: &ScalarMap, wrap: Wrap) -> Result<ScalarMap> {
    // The blur's buffer becomes the result, in one parallel pass: `b − h` is exactly the
    // negated high pass `−(h − b)` (rounding to nearest is symmetric), but for the sign of
    // a zero.
    let mut c = gaussian_blur(height, CAVITY_SIGMA, wrap)?;
    c.data_mut()
        .par_iter_mut()
        .zip(height.data().par_iter())
        .for_each(|(b, &h)| *b -= h);
    Ok(c)
}

/// The combined AO from the normals, [`combined_height`] and a horizon AO already computed on
/// it (for callers that also want the bent normals of that sweep): runs the multi-scale
/// differential and the cavity terms and fuses.
pub fn combined_from_parts<N: NormalRows + ?Sized>(
    normals: &N,
    height: &ScalarMap,
    horizon: &ScalarMap,
    params: &CombinedParams,
) -> Result<ScalarMap> {
    params.validate()?;
    crate::progress::stage("differential");
    let differential = multiscale_differential(normals, &params.differential)?;
    crate::progress::stage("cavity");
    let cav = cavity(height, normals.wrap())?;
    crate::progress::stage("fuse");
    Ok(fuse_into(
        &differential,
        horizon,
        cav,
        params.mix,
        CAVITY_WEIGHT,
    ))
}

/// The height the horizon term of the combined method sees: `height` minus its Gaussian blur
/// of σ = [`HIGH_PASS_PER_RADIUS`] × radius, addressed with `wrap` beyond the borders (see the
/// module documentation). An unlimited radius leaves the height unchanged.
pub fn detrend_height(
    height: &ScalarMap,
    horizon: &HorizonParams,
    wrap: Wrap,
) -> Result<ScalarMap> {
    let sigma = HIGH_PASS_PER_RADIUS * horizon.radius;
    // An unlimited radius (or one so large that the filter's width overflows) keeps every
    // frequency.
    if !sigma.is_finite() {
        return Ok(height.clone());
    }
    high_pass(height, sigma, wrap)
}

/// Fuses a differential AO, a horizon AO and a cavity depth map of the same size (see the
/// module documentation): `mix` weighs the differential term against the horizon term, the
/// cavity term takes [`CAVITY_WEIGHT`].
pub fn fuse(
    differential: &ScalarMap,
    horizon: &ScalarMap,
    cavity: &ScalarMap,
    mix: f32,
) -> ScalarMap {
    fuse_weighted(differential, horizon, cavity, mix, CAVITY_WEIGHT)
}

/// [`fuse`] with the cavity weight `c` given (`0` = differential and horizon terms only).
pub fn fuse_weighted(
    differential: &ScalarMap,
    horizon: &ScalarMap,
    cavity: &ScalarMap,
    mix: f32,
    c: f32,
) -> ScalarMap {
    fuse_into(differential, horizon, cavity.clone(), mix, c)
}

/// [`fuse_weighted`], the result written over the cavity map (one plane fewer at once).
fn fuse_into(
    differential: &ScalarMap,
    horizon: &ScalarMap,
    mut cavity: ScalarMap,
    mix: f32,
    c: f32,
) -> ScalarMap {
    let (mix, c) = (mix as f64, c as f64);
    let (sd, sh, sc) = (differential.std_dev(), horizon.std_dev(), cavity.std_dev());
    // Weights of the terms that vary, renormalised to sum to 1.
    let mut w = [(1.0 - c) * mix, (1.0 - c) * (1.0 - mix), c];
    for (wi, s) in w.iter_mut().zip([sd, sh, sc]) {
        if s <= 0.0 {
            *wi = 0.0;
        }
    }
    let total: f64 = w.iter().sum();
    if total > 0.0 {
        w.iter_mut().for_each(|wi| *wi /= total);
    }
    // Occlusion of each term in units of its spread, back to the horizon's spread.
    let kd = if sd > 0.0 { w[0] * sh / sd } else { 0.0 };
    let kh = w[1];
    let kc = if sc > 0.0 { w[2] * sh / sc } else { 0.0 };
    assert_eq!(differential.data().len(), cavity.data().len(), "same size");
    assert_eq!(horizon.data().len(), cavity.data().len(), "same size");
    cavity
        .data_mut()
        .par_iter_mut()
        .zip(differential.data().par_iter())
        .zip(horizon.data().par_iter())
        .for_each(|((cv, &d), &h)| {
            let o = kd * (1.0 - d as f64) + kh * (1.0 - h as f64) + kc * *cv as f64;
            *cv = (1.0 - o).clamp(0.0, 1.0) as f32;
        });
    cavity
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
        let flat = ScalarMap::filled(4, 1, 0.0).unwrap();
        // A constant cavity term drops out and its weight goes to the others.
        assert_eq!(fuse(&d, &h, &flat, 0.0), h);
        assert_eq!(fuse_weighted(&d, &h, &flat, 0.0, 0.0), h);
        let only_d = fuse(&d, &h, &flat, 1.0);
        // Pure differential, rescaled to the horizon term's spread.
        let r = |m: &ScalarMap, i: usize, j: usize| m.data()[i] - m.data()[j];
        assert!((r(&only_d, 0, 1) / r(&only_d, 0, 2) - r(&d, 0, 1) / r(&d, 0, 2)).abs() < 1e-5);
    }

    #[test]
    fn cavity_darkens_pits_and_keeps_the_mean() {
        let d = ScalarMap::filled(4, 1, 1.0).unwrap();
        let h = ScalarMap::from_vec(4, 1, vec![0.9, 0.9, 0.7, 0.9]).unwrap();
        let c = ScalarMap::from_vec(4, 1, vec![0.0, 1.0, 0.0, -1.0]).unwrap();
        let both = fuse(&d, &h, &c, 0.5);
        let none = fuse_weighted(&d, &h, &c, 0.5, 0.0);
        assert_eq!(none, h, "a constant differential term drops out too");
        assert!(both.data()[1] < both.data()[0], "the pit is darker");
        assert!(both.data()[3] > both.data()[0], "the ridge is brighter");
        // The constant differential term drops out: the horizon keeps (1 − c)/2 / ((1 − c)/2 + c)
        // of the weight and the zero-mean cavity term does not move the mean.
        let c = CAVITY_WEIGHT as f64;
        let wh = (1.0 - c) * 0.5 / ((1.0 - c) * 0.5 + c);
        assert!((both.mean() - (1.0 - wh * (1.0 - h.mean()))).abs() < 1e-6);
    }

    #[test]
    fn cavity_is_depth_below_the_local_mean() {
        // A square pit 4 texels deep in a flat field.
        let height = ScalarMap::from_fn(64, 64, |x, y| {
            if (28..36).contains(&x) && (28..36).contains(&y) {
                -4.0
            } else {
                0.0
            }
        })
        .unwrap();
        let c = cavity(&height, Wrap::Repeat).unwrap();
        assert!(c.get(32, 32) > 1.0, "pit: {}", c.get(32, 32));
        assert!(c.get(26, 32) < 0.0, "rim: {}", c.get(26, 32));
        assert!(c.mean().abs() < 1e-4);
        let flat = ScalarMap::filled(16, 16, 3.0).unwrap();
        assert!(cavity(&flat, Wrap::Repeat)
            .unwrap()
            .data()
            .iter()
            .all(|v| v.abs() < 1e-5));
    }

    /// Periodic ridges and grooves a few texels deep: relief with occluded valleys.
    fn ridges(w: usize, h: usize) -> ScalarMap {
        let (kx, ky) = (
            2.0 * std::f32::consts::PI * 8.0 / w as f32,
            2.0 * std::f32::consts::PI * 4.0 / h as f32,
        );
        ScalarMap::from_fn(w, h, |x, y| {
            6.0 * ((kx * x as f32).sin() * (ky * y as f32).cos()).abs()
        })
        .unwrap()
    }

    #[test]
    fn output_is_in_unit_range_and_parts_agree() {
        let height = ridges(256, 128);
        let normals = crate::normals_from_height(&height, crate::Wrap::Repeat);
        let p = CombinedParams::default();
        let ao = combined_ao(&normals, &p).unwrap();
        assert!(ao.data().iter().all(|v| (0.0..=1.0).contains(v)));
        let (lo, hi) = ao.min_max();
        assert!(lo < hi - 0.05, "the grooves are occluded: {lo}..{hi}");
        let h = combined_height(&normals, &p).unwrap();
        let hor = horizon_ao(&h, &normals, &p.horizon).unwrap();
        assert_eq!(combined_from_parts(&normals, &h, &hor, &p).unwrap(), ao);
    }

    #[test]
    fn height_is_deepened_by_the_relief_gain() {
        let height = ridges(64, 64);
        let normals = crate::normals_from_height(&height, crate::Wrap::Repeat);
        let p = CombinedParams::default();
        let smooth = blur_normals(&normals, NORMAL_SMOOTHING).unwrap();
        let hp = HeightParams {
            height_scale: RELIEF_GAIN,
            ..p.height
        };
        let expected = detrend_height(
            &integrate_normals(&smooth, &hp).unwrap(),
            &p.horizon,
            Wrap::Repeat,
        )
        .unwrap();
        // The integration's spectral high-pass is the spatial one up to f32 rounding.
        let got = combined_height(&normals, &p).unwrap();
        let (lo, hi) = expected.min_max();
        for (g, e) in got.data().iter().zip(expected.data()) {
            assert!((g - e).abs() <= 1e-4 * (hi - lo), "{g} against {e}");
        }
    }

    #[test]
    fn a_wide_swell_is_detrended_away() {
        // One period of a tall sine across a wide image: no local relief.
        let (w, h) = (1024, 4);
        let k = 2.0 * std::f32::consts::PI / w as f32;
        let height = ScalarMap::from_fn(w, h, |x, _| 8.0 * (k * x as f32).sin()).unwrap();
        let hp = detrend_height(&height, &CombinedParams::default().horizon, Wrap::Repeat).unwrap();
        let (lo, hi) = hp.min_max();
        assert!(hi - lo < 0.1 * 16.0, "swell left: {lo}..{hi}");
        let unlimited = HorizonParams {
            radius: f32::INFINITY,
            ..HorizonParams::default()
        };
        assert_eq!(
            detrend_height(&height, &unlimited, Wrap::Repeat).unwrap(),
            height
        );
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
