//! Post-processing of AO maps: levels (black point, white point, gamma) and invert.
//!
//! The same controls as an image editor's Levels dialog, applied in this order:
//!
//! ```text
//! t   = clamp((v − black) / (white − black), 0, 1)
//! out = t^(1/gamma)            gamma > 1 brightens the mid-tones, < 1 darkens them
//! out = 1 − out                when inverted (cavity masks, some engines' conventions)
//! ```

use crate::error::{require_positive, Error, Result};
use crate::scalar_map::ScalarMap;
use rayon::prelude::*;

/// Levels and invert settings. The default leaves values unchanged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PostProcess {
    /// Input value mapped to 0.
    pub black: f32,
    /// Input value mapped to 1.
    pub white: f32,
    /// Mid-tone gamma; `out = t^(1/gamma)`.
    pub gamma: f32,
    /// Replace `v` by `1 − v` last.
    pub invert: bool,
}

impl Default for PostProcess {
    fn default() -> Self {
        Self {
            black: 0.0,
            white: 1.0,
            gamma: 1.0,
            invert: false,
        }
    }
}

impl PostProcess {
    /// True when applying these settings changes nothing.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// Checks the settings: finite points with `white > black`, finite `gamma > 0`.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [("black point", self.black), ("white point", self.white)] {
            if !v.is_finite() {
                return Err(Error::InvalidParameter {
                    name,
                    value: v as f64,
                    reason: "must be a finite number",
                });
            }
        }
        if self.white <= self.black {
            return Err(Error::InvalidParameter {
                name: "white point",
                value: self.white as f64,
                reason: "must be greater than the black point",
            });
        }
        require_positive("gamma", self.gamma as f64)
    }

    /// Maps one value.
    #[inline]
    pub fn apply_value(&self, v: f32) -> f32 {
        let t = ((v - self.black) / (self.white - self.black)).clamp(0.0, 1.0);
        let t = if self.gamma == 1.0 {
            t
        } else {
            t.powf(1.0 / self.gamma)
        };
        if self.invert {
            1.0 - t
        } else {
            t
        }
    }

    /// Applies the settings to every value of `map` in place (in parallel).
    pub fn apply(&self, map: &mut ScalarMap) -> Result<()> {
        self.validate()?;
        if self.is_identity() {
            return Ok(());
        }
        map.data_mut()
            .par_chunks_mut(1 << 14)
            .for_each(|chunk| chunk.iter_mut().for_each(|v| *v = self.apply_value(*v)));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_changes_nothing() {
        let p = PostProcess::default();
        for v in [0.0, 0.25, 0.5, 1.0] {
            assert_eq!(p.apply_value(v), v);
        }
    }

    #[test]
    fn levels_gamma_invert() {
        let p = PostProcess {
            black: 0.2,
            white: 0.6,
            gamma: 2.0,
            invert: true,
        };
        assert_eq!(p.apply_value(0.1), 1.0);
        assert_eq!(p.apply_value(0.9), 0.0);
        assert!((p.apply_value(0.3) - (1.0 - 0.25f32.sqrt())).abs() < 1e-6);
    }

    #[test]
    fn invalid_settings_are_errors() {
        let mut m = ScalarMap::filled(2, 2, 0.5).unwrap();
        let bad = PostProcess {
            white: 0.0,
            ..Default::default()
        };
        assert!(bad.apply(&mut m).is_err());
        let bad = PostProcess {
            gamma: 0.0,
            ..Default::default()
        };
        assert!(bad.apply(&mut m).is_err());
        let bad = PostProcess {
            black: f32::NAN,
            ..Default::default()
        };
        assert!(bad.validate().is_err());
    }
}
