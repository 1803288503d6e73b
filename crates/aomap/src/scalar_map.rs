//! A single-channel `f32` image: AO, height, masks.

use crate::error::{Error, Result};

/// A row-major single-channel image of `f32` values.
///
/// AO maps hold values in `[0, 1]` with 1 = unoccluded; height maps hold heights in texel units.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarMap {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl ScalarMap {
    /// A `width × height` map filled with `value`.
    pub fn filled(width: usize, height: usize, value: f32) -> Result<Self> {
        check_size(width, height)?;
        Ok(Self {
            width,
            height,
            data: vec![value; width * height],
        })
    }

    /// Wraps row-major `data` (`width * height` values).
    pub fn from_vec(width: usize, height: usize, data: Vec<f32>) -> Result<Self> {
        check_size(width, height)?;
        if data.len() != width * height {
            return Err(Error::BufferSize {
                expected: width * height,
                actual: data.len(),
            });
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Builds a map from `f(x, y)` for every texel.
    pub fn from_fn(
        width: usize,
        height: usize,
        mut f: impl FnMut(usize, usize) -> f32,
    ) -> Result<Self> {
        check_size(width, height)?;
        let mut data = Vec::with_capacity(width * height);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The row-major values.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// The row-major values, mutable.
    pub fn data_mut(&mut self) -> &mut [f32] {
        &mut self.data
    }

    /// Consumes the map, returning its row-major values.
    pub fn into_vec(self) -> Vec<f32> {
        self.data
    }

    /// The value at column `x`, row `y`. Panics when out of range (a programming error).
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> f32 {
        self.data[y * self.width + x]
    }

    /// Row `y` as a slice.
    pub fn row(&self, y: usize) -> &[f32] {
        &self.data[y * self.width..(y + 1) * self.width]
    }

    /// Smallest and largest value (NaNs ignored); `(0, 0)` if every value is NaN.
    pub fn min_max(&self) -> (f32, f32) {
        let (lo, hi) = self
            .data
            .iter()
            .filter(|v| !v.is_nan())
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        if lo > hi {
            (0.0, 0.0)
        } else {
            (lo, hi)
        }
    }

    /// The map rescaled to `[0, 1]`: `(v − min) / (max − min)`; a constant map becomes 0.5.
    /// This is how height fields are stored in integer images (white = high).
    pub fn normalized(&self) -> ScalarMap {
        let (lo, hi) = self.min_max();
        let span = hi - lo;
        let mut out = self.clone();
        out.data
            .iter_mut()
            .for_each(|v| *v = if span > 0.0 { (*v - lo) / span } else { 0.5 });
        out
    }

    /// Mean value.
    pub fn mean(&self) -> f64 {
        chunked_sum(&self.data, |v| v as f64) / self.data.len() as f64
    }

    /// Standard deviation over the map, `√(mean((v − mean)²))` (population form).
    pub fn std_dev(&self) -> f64 {
        let m = self.mean();
        let var = chunked_sum(&self.data, |v| (v as f64 - m).powi(2)) / self.data.len() as f64;
        var.sqrt()
    }

    /// Quantises to 8 bits: `round(clamp(v, 0, 1) · 255)` (halves away from zero; NaN to 0).
    /// In parallel over chunks of the map.
    pub fn to_u8(&self) -> Vec<u8> {
        use rayon::prelude::*;
        self.data
            .par_iter()
            .with_min_len(QUANTIZE_CHUNK)
            .map(|&v| quantize(v, 255.0) as u8)
            .collect()
    }

    /// Quantises to 16 bits: `round(clamp(v, 0, 1) · 65535)` (halves away from zero; NaN to 0).
    /// In parallel over chunks of the map.
    pub fn to_u16(&self) -> Vec<u16> {
        use rayon::prelude::*;
        self.data
            .par_iter()
            .with_min_len(QUANTIZE_CHUNK)
            .map(|&v| quantize(v, 65535.0) as u16)
            .collect()
    }
}

/// The fewest values one task of [`ScalarMap::to_u8`] and [`ScalarMap::to_u16`] quantises.
const QUANTIZE_CHUNK: usize = 1 << 14;

/// `round(clamp(v, 0, 1) · max)` for `max < 2²⁴`, rounding halves away from zero (as
/// [`f32::round`]), NaN to 0.
///
/// Written without the library's `roundf`, so that the loops vectorise: for `x` in `[0, max]`
/// the integer part `⌊x⌋` and the fraction `x − ⌊x⌋` are exact in `f32`, and `round(x)` is the
/// integer part plus one where the fraction is at least ½. A NaN stays NaN through `clamp` and
/// the product; its conversion gives 0, and no NaN compares at least ½.
#[inline(always)]
fn quantize(v: f32, max: f32) -> i32 {
    let x = v.clamp(0.0, 1.0) * max;
    let whole = x as i32;
    whole + i32::from(x - whole as f32 >= 0.5)
}

pub(crate) fn check_size(width: usize, height: usize) -> Result<()> {
    if width == 0 || height == 0 {
        Err(Error::EmptyImage { width, height })
    } else {
        Ok(())
    }
}

/// Values per partial sum of [`chunked_sum`].
const SUM_CHUNK: usize = 1 << 16;

/// Running sums per chunk of [`chunked_sum`]: value `i` of a chunk goes to sum `i mod
/// SUM_LANES`. One running sum is a chain of dependent additions, each waiting for the one
/// before (four cycles on current cores); eight chains overlap.
const SUM_LANES: usize = 8;

/// `Σ f(v)` in `f64`: partial sums over fixed chunks of [`SUM_CHUNK`] values (each the sum, in
/// order, of its [`SUM_LANES`] running sums), in parallel, then added in order, so the result
/// does not depend on the number of threads.
fn chunked_sum(data: &[f32], f: impl Fn(f32) -> f64 + Sync) -> f64 {
    use rayon::prelude::*;
    let partial: Vec<f64> = data
        .par_chunks(SUM_CHUNK)
        .map(|c| {
            let mut sums = [0.0f64; SUM_LANES];
            let mut groups = c.chunks_exact(SUM_LANES);
            for g in &mut groups {
                for (s, &v) in sums.iter_mut().zip(g) {
                    *s += f(v);
                }
            }
            for (s, &v) in sums.iter_mut().zip(groups.remainder()) {
                *s += f(v);
            }
            sums.iter().sum::<f64>()
        })
        .collect();
    partial.iter().sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_spread_are_the_plain_sums() {
        // Sizes around the chunk and the running sums: empty remainders, partial ones, one
        // chunk and several.
        for n in [
            1usize,
            7,
            8,
            9,
            1000,
            SUM_CHUNK,
            SUM_CHUNK + 3,
            3 * SUM_CHUNK + 13,
        ] {
            let mut x = 0x2545_f491u32;
            let data: Vec<f32> = (0..n)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 17;
                    x ^= x << 5;
                    (x % 20_001) as f32 / 1000.0 - 10.0
                })
                .collect();
            let m = ScalarMap::from_vec(n, 1, data.clone()).unwrap();
            // Integers times 1/1000 summed in f64: the plain running sum.
            let plain: f64 = data.iter().map(|&v| v as f64).sum();
            let mean = plain / n as f64;
            let var: f64 = data.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n as f64;
            assert!((m.mean() - mean).abs() <= 1e-12 * (1.0 + mean.abs()), "{n}");
            assert!(
                (m.std_dev() - var.sqrt()).abs() <= 1e-12 * var.sqrt().max(1.0),
                "{n}"
            );
            // Whole numbers are summed exactly, in any order.
            let whole: Vec<f32> = data.iter().map(|v| v.round()).collect();
            let exact: f64 = whole.iter().map(|&v| v as f64).sum();
            let w = ScalarMap::from_vec(n, 1, whole).unwrap();
            assert_eq!(w.mean(), exact / n as f64, "{n}");
        }
    }

    #[test]
    fn quantisation_is_the_rounding_of_the_scaled_value() {
        // The reference: the library's rounding, as the definition states it.
        let reference = |v: f32, max: f32| (v.clamp(0.0, 1.0) * max).round() as i32;
        let next = |v: f32, ulps: i32| f32::from_bits((v.to_bits() as i32 + ulps) as u32);
        for max in [255.0f32, 65535.0] {
            let mut values = vec![
                f32::NAN,
                -f32::NAN,
                f32::INFINITY,
                f32::NEG_INFINITY,
                -0.0,
                -1.0,
                2.0,
                f32::MIN_POSITIVE,
                next(1.0, -1),
            ];
            // A dense grid, and every value a few ulps around each half step, where the
            // rounding turns.
            values.extend((0..=1 << 20).map(|k| k as f32 / (1 << 20) as f32));
            for j in 0..max as i32 {
                let half = (j as f32 + 0.5) / max;
                values.extend((-8..=8).map(|u| next(half, u)));
            }
            for v in values {
                assert_eq!(quantize(v, max), reference(v, max), "{v:e} at {max}");
            }
        }
    }

    #[test]
    fn quantisation_rounds_and_clamps() {
        let m = ScalarMap::from_vec(4, 1, vec![-0.5, 0.5, 1.5, f32::NAN]).unwrap();
        assert_eq!(m.to_u8(), vec![0, 128, 255, 0]);
        assert_eq!(m.to_u16(), vec![0, 32768, 65535, 0]);
    }

    #[test]
    fn empty_and_mismatched_buffers_are_errors() {
        assert!(matches!(
            ScalarMap::from_vec(0, 3, vec![]),
            Err(Error::EmptyImage { .. })
        ));
        assert!(matches!(
            ScalarMap::from_vec(2, 2, vec![0.0; 3]),
            Err(Error::BufferSize { .. })
        ));
    }
}
