//! The combined method: the local differential term fused with the exact-horizon term.
//!
//! The two ideas fail in different places. The differential method sees only how the normal
//! changes within ±step texels: it catches cracks, seams and grooves that a normal map encodes as
//! sharp normal changes, but knows nothing of large-scale depth. The horizon method integrates a
//! height field from the normals and measures real hemispherical visibility, but a normal map
//! loses depth at vertical steps and carries low-frequency drift where it is not integrable, so
//! on planks or tiles its heights (and its AO) can be wrong at large scale.
//!
//! The fusion works on occlusion, `o = 1 − AO`. Each term's occlusion is divided by its own
//! spread over the image (its standard deviation), so that neither dominates merely because of
//! its dynamic range; the weighted sum is then brought back to the horizon term's spread, which is
//! physically scaled (a flat map has no spread and so gets no invented occlusion):
//!
//! ```text
//! o_d = 1 − AO_differential          o_h = 1 − AO_horizon
//! o   = σ_h · (w · o_d / σ_d + (1 − w) · o_h / σ_h)
//! AO  = clamp(1 − o, 0, 1)
//! ```
//!
//! with `w` = `mix` (the weight of the differential term). When a term is constant (σ = 0) it
//! contributes nothing. The evidence for the defaults is in `docs/QUALITY.md`.

use crate::differential::{differential_ao, DifferentialParams};
use crate::error::{Error, Result};
use crate::height::{integrate_normals, HeightParams};
use crate::horizon::{horizon_ao, HorizonParams};
use crate::normal_map::NormalMap;
use crate::scalar_map::ScalarMap;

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
            horizon: HorizonParams::default(),
            mix: 0.5,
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
    let height = integrate_normals(normals, &params.height)?;
    let horizon = horizon_ao(&height, normals, &params.horizon)?;
    let differential = differential_ao(normals, &params.differential)?;
    Ok(fuse(&differential, &horizon, params.mix))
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
    fn invalid_mix_is_an_error() {
        let m = NormalMap::flat(4, 4).unwrap();
        let p = CombinedParams {
            mix: 1.5,
            ..Default::default()
        };
        assert!(combined_ao(&m, &p).is_err());
    }
}
