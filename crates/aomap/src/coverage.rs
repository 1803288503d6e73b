//! Which texels of a normal map carry a surface ("no data" handling).
//!
//! Atlas bakes and unwrapped UV layouts leave regions with no surface behind them: the baker
//! writes pure black there (bytes `0, 0, 0`, which decode to `(−1, −1, −1)`), and float maps can
//! hold zero-length or non-finite vectors. Taken as normals, such texels are wildly steep and drag
//! the AO of the real surface next to them down.
//!
//! A [`Coverage`] marks them. The rules of a run with coverage are:
//!
//! * a texel has **no data** when its decoded vector is non-finite, has a length below `10⁻³`, or
//!   is pure black (`x ≤ −0.99`, `|y| ≥ 0.99` and `z ≤ 0`: what bytes `0, 0, 0`, or `0, 0` in a
//!   two-channel map, decode to in either green convention, DirectX flipping `y` to `+1`); or
//!   when a user's mask says so;
//! * the methods see a flat normal `(0, 0, 1)` there ([`Coverage::flatten`]), so the valid
//!   region's AO is what it would be with flat texels in the gaps;
//! * the AO of a no-data texel is a fill value, 1 (unoccluded) by default ([`Coverage::fill`]),
//!   written after the post-processing so it is exactly that value in the file.

use crate::error::{Error, Result};
use crate::normal_map::NormalMap;
use crate::rows::NormalRows;
use crate::scalar_map::ScalarMap;
use rayon::prelude::*;

/// Per-texel validity of a map: `true` where a surface is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Coverage {
    width: usize,
    height: usize,
    /// One flag per texel, row-major; empty when every texel is valid (`missing == 0`), so
    /// that a map without gaps, the usual case, costs no mask.
    valid: Vec<bool>,
    missing: usize,
}

/// True when a decoded normal has no surface behind it (see the module documentation).
#[inline]
pub fn is_no_data(x: f32, y: f32, z: f32) -> bool {
    let len2 = x * x + y * y + z * z;
    !len2.is_finite() || len2 < 1e-6 || (x <= -0.99 && y.abs() >= 0.99 && z <= 0.0)
}

/// [`is_no_data`] for 8-bit RGB(A) texels, as three tables of the 256 channel values.
///
/// An 8-bit component is `t · 2/255 − 1`, whose smallest magnitude is 1/255, so a texel's
/// squared length is at least `3/255² ≈ 4.6·10⁻⁵`, above the rule's `10⁻⁶`, and finite: only
/// the pure-black test can hold, and it is one test per channel (`x ≤ −0.99`, `|y| ≥ 0.99`,
/// `z ≤ 0`, on the decoded value; the sign of a DirectX green does not change `|y|`). The
/// tables apply those tests to the decoded values themselves, and a test compares the tables
/// with [`is_no_data`] on every one of the 2²⁴ texels.
struct BlackBytes {
    x: [bool; 256],
    y: [bool; 256],
    z: [bool; 256],
}

impl BlackBytes {
    fn new() -> Self {
        let table = |test: fn(f32) -> bool| {
            std::array::from_fn(|t| test(crate::packed::decode_u8(t as u8)))
        };
        BlackBytes {
            x: table(|v| v <= -0.99),
            y: table(|v| v.abs() >= 0.99),
            z: table(|v| v <= 0.0),
        }
    }

    /// Whether the texel of channel values `(r, g, b)` has no data.
    #[inline(always)]
    fn is_black(&self, r: u8, g: u8, b: u8) -> bool {
        self.x[usize::from(r)] & self.y[usize::from(g)] & self.z[usize::from(b)]
    }

    /// Marks the texels of `bytes` (`channels` per texel) in `out`; returns how many have no
    /// data.
    fn mark(&self, bytes: &[u8], channels: usize, out: &mut [bool]) -> usize {
        let mut missing = 0;
        for (v, px) in out.iter_mut().zip(bytes.chunks_exact(channels)) {
            let black = self.is_black(px[0], px[1], px[2]);
            *v = !black;
            missing += usize::from(black);
        }
        missing
    }
}

impl Coverage {
    /// The texels of `map` that hold a surface: every texel but the non-finite, zero-length and
    /// pure-black ones.
    ///
    /// 8-bit RGB(A) rows ([`NormalRows::rgb8_row`]) are tested on their bytes, with the rule
    /// tabulated per channel value; other sources are decoded.
    pub fn of_normals<R: NormalRows + ?Sized>(map: &R) -> Coverage {
        let (w, h) = (map.width(), map.height());
        let black = BlackBytes::new();
        // Marks row `row` into `out` and counts its no-data texels.
        let mark =
            |(xs, ys, zs): &mut (Vec<f32>, Vec<f32>, Vec<f32>), row: usize, out: &mut [bool]| {
                if let Some((bytes, channels)) = map.rgb8_row(row) {
                    return black.mark(bytes, channels, out);
                }
                let [x, y, z] = match map.borrowed_row(row) {
                    Some(planes) => planes,
                    None => {
                        map.decode_row_into(row, xs, ys, zs);
                        [&xs[..], &ys[..], &zs[..]]
                    }
                };
                let mut missing = 0;
                for (i, v) in out.iter_mut().enumerate() {
                    *v = !is_no_data(x[i], y[i], z[i]);
                    missing += usize::from(!*v);
                }
                missing
            };
        let scratch = || (vec![0.0f32; w], vec![0.0f32; w], vec![0.0f32; w]);
        // Most maps have no gaps: count first, into one row per task, and build the mask only
        // for the rows that have some.
        let per_row: Vec<usize> = (0..h)
            .into_par_iter()
            .map_init(
                || (scratch(), vec![true; w]),
                |(planes, out), row| mark(planes, row, out),
            )
            .collect();
        let missing = per_row.iter().sum();
        if missing == 0 {
            return Self::complete(w, h);
        }
        let mut valid = vec![true; w * h];
        valid
            .par_chunks_mut(w.max(1))
            .zip(per_row.par_iter())
            .enumerate()
            .filter(|(_, (_, &n))| n > 0)
            .for_each_init(scratch, |planes, (row, (out, _))| {
                mark(planes, row, out);
            });
        Coverage {
            width: w,
            height: h,
            valid,
            missing,
        }
    }

    /// Coverage from a mask image (white = valid): texels above one half are valid; non-finite
    /// values are not.
    pub fn from_mask(mask: &ScalarMap) -> Coverage {
        let valid = mask.data().iter().map(|&v| v > 0.5).collect();
        Self::from_valid(mask.width(), mask.height(), valid)
    }

    fn from_valid(width: usize, height: usize, valid: Vec<bool>) -> Coverage {
        let missing = valid.iter().filter(|v| !**v).count();
        if missing == 0 {
            return Self::complete(width, height);
        }
        Coverage {
            width,
            height,
            valid,
            missing,
        }
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Every texel of a `width × height` map valid (no mask is held).
    fn complete(width: usize, height: usize) -> Coverage {
        Coverage {
            width,
            height,
            valid: Vec::new(),
            missing: 0,
        }
    }

    /// Whether texel `i` (row-major) holds a surface.
    pub fn is_valid(&self, i: usize) -> bool {
        if self.missing == 0 {
            assert!(i < self.width * self.height, "texel {i} outside the map");
            return true;
        }
        self.valid[i]
    }

    /// Number of texels without data.
    pub fn missing(&self) -> usize {
        self.missing
    }

    /// True when every texel holds a surface.
    pub fn is_complete(&self) -> bool {
        self.missing == 0
    }

    /// The texels valid in both `self` and `other`; [`Error::BufferSize`] when their sizes differ.
    pub fn intersect(&self, other: &Coverage) -> Result<Coverage> {
        self.check_size(other.width, other.height)?;
        if self.is_complete() {
            return Ok(other.clone());
        }
        if other.is_complete() {
            return Ok(self.clone());
        }
        let valid = self
            .valid
            .iter()
            .zip(&other.valid)
            .map(|(a, b)| *a && *b)
            .collect();
        Ok(Self::from_valid(self.width, self.height, valid))
    }

    /// Replaces the normals of the no-data texels by the flat `(0, 0, 1)`.
    pub fn flatten(&self, map: &mut NormalMap) -> Result<()> {
        self.check_size(map.width(), map.height())?;
        let (xs, ys, zs) = map.planes_mut();
        for (i, _) in self.valid.iter().enumerate().filter(|(_, v)| !**v) {
            (xs[i], ys[i], zs[i]) = (0.0, 0.0, 1.0);
        }
        Ok(())
    }

    /// Sets the no-data texels of `ao` to `value`.
    pub fn fill(&self, ao: &mut ScalarMap, value: f32) -> Result<()> {
        self.check_size(ao.width(), ao.height())?;
        for (v, _) in ao
            .data_mut()
            .iter_mut()
            .zip(&self.valid)
            .filter(|(_, ok)| !**ok)
        {
            *v = value;
        }
        Ok(())
    }

    fn check_size(&self, width: usize, height: usize) -> Result<()> {
        if (width, height) != (self.width, self.height) {
            return Err(Error::BufferSize {
                expected: self.width * self.height,
                actual: width * height,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Convention;

    #[test]
    fn black_zero_and_non_finite_texels_have_no_data() {
        let rgb: Vec<u8> = [[0u8, 0, 0], [128, 128, 255], [200, 90, 230], [0, 0, 0]].concat();
        let map = NormalMap::from_interleaved_u8(2, 2, 3, &rgb, Convention::OpenGl).unwrap();
        let c = Coverage::of_normals(&map);
        assert_eq!(
            (0..4).map(|i| c.is_valid(i)).collect::<Vec<_>>(),
            [false, true, true, false]
        );
        assert_eq!(c.missing(), 2);
        let dx = NormalMap::from_interleaved_u8(2, 2, 3, &rgb, Convention::DirectX).unwrap();
        assert_eq!(
            Coverage::of_normals(&dx),
            c,
            "DirectX flips black's y to +1"
        );
        let planes = NormalMap::from_fn(4, 1, |x, _| {
            [
                [0.0, 0.0, 0.0],
                [f32::NAN, 0.0, 1.0],
                [0.0, f32::INFINITY, 1.0],
                [0.1, -0.2, 0.97],
            ][x]
        })
        .unwrap();
        let c = Coverage::of_normals(&planes);
        assert_eq!(c.missing(), 3);
        assert!(c.is_valid(3));
    }

    #[test]
    fn complete_maps_hold_no_mask_and_gaps_mark_only_their_texels() {
        let flat = NormalMap::flat(3, 4).unwrap();
        let full = Coverage::of_normals(&flat);
        assert!(full.is_complete() && full.valid.is_empty());
        assert!((0..12).all(|i| full.is_valid(i)));
        assert_eq!(full, Coverage::from_valid(3, 4, vec![true; 12]));
        // Gaps in rows 1 and 3 only: the other rows' texels stay valid.
        let gaps = NormalMap::from_fn(3, 4, |x, y| match (x, y) {
            (0, 1) | (2, 3) => [0.0, 0.0, 0.0],
            _ => [0.0, 0.0, 1.0],
        })
        .unwrap();
        let part = Coverage::of_normals(&gaps);
        let expected: Vec<bool> = (0..12).map(|i| i != 3 && i != 11).collect();
        assert_eq!(part, Coverage::from_valid(3, 4, expected.clone()));
        assert_eq!(
            (0..12).map(|i| part.is_valid(i)).collect::<Vec<_>>(),
            expected
        );
        assert_eq!(part.missing(), 2);
        assert_eq!(full.intersect(&part).unwrap(), part);
        assert_eq!(part.intersect(&full).unwrap(), part);
        // Nothing to flatten or fill on a complete map.
        let mut map = gaps.clone();
        full.flatten(&mut map).unwrap();
        assert_eq!(map, gaps);
        let mut ao = ScalarMap::from_vec(3, 4, vec![0.5; 12]).unwrap();
        full.fill(&mut ao, 1.0).unwrap();
        assert!(ao.data().iter().all(|&v| v == 0.5));
        part.fill(&mut ao, 1.0).unwrap();
        assert_eq!(ao.data().iter().filter(|&&v| v == 1.0).count(), 2);
    }

    #[test]
    fn the_byte_tables_are_the_rule_on_every_8_bit_texel() {
        let black = BlackBytes::new();
        let d = crate::packed::decode_u8;
        for r in 0..=255u8 {
            for g in 0..=255u8 {
                for b in 0..=255u8 {
                    for sign in [1.0f32, -1.0] {
                        assert_eq!(
                            black.is_black(r, g, b),
                            is_no_data(d(r), d(g) * sign, d(b)),
                            "{r} {g} {b} {sign}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn packed_rows_give_the_coverage_of_their_planes() {
        // Every 8-bit layout the fast path reads, and the ones it leaves to decoding, with
        // black, nearly black and ordinary texels, in both conventions.
        let texels: [[u8; 4]; 6] = [
            [0, 0, 0, 255],
            [1, 255, 127, 0],
            [2, 0, 0, 0],
            [0, 1, 128, 9],
            [128, 128, 255, 255],
            [0, 254, 0, 1],
        ];
        for channels in [2usize, 3, 4] {
            let data: Vec<u8> = (0..36)
                .flat_map(|i| texels[(i * 7 + i / 6) % 6][..channels].to_vec())
                .collect();
            for convention in [Convention::OpenGl, Convention::DirectX] {
                let packed = crate::PackedNormals::new(
                    6,
                    6,
                    channels,
                    crate::PackedData::U8(data.clone()),
                    convention,
                )
                .unwrap();
                assert_eq!(packed.rgb8_row(0).is_some(), channels >= 3);
                let got = Coverage::of_normals(&packed);
                let want = Coverage::of_normals(&packed.to_normal_map());
                assert_eq!(got, want, "{channels} channels, {convention:?}");
                assert!(got.missing() > 0 && got.missing() < 36);
            }
        }
    }

    #[test]
    fn steep_but_real_normals_are_valid() {
        // A texel facing sideways or slightly down is a broken normal, not a gap.
        for n in [
            [-1.0, 0.0, 0.0],
            [-0.7, -0.7, 0.1],
            [0.0, -1.0, -0.2],
            [-0.98, -0.98, -0.1],
        ] {
            assert!(!is_no_data(n[0], n[1], n[2]), "{n:?}");
        }
    }

    #[test]
    fn flatten_and_fill_touch_only_the_gaps() {
        let mask = ScalarMap::from_fn(3, 2, |x, _| if x == 1 { 0.0 } else { 1.0 }).unwrap();
        let c = Coverage::from_mask(&mask);
        let mut map = NormalMap::from_fn(3, 2, |_, _| [0.6, 0.0, 0.8]).unwrap();
        c.flatten(&mut map).unwrap();
        assert_eq!(map.get(1, 0), [0.0, 0.0, 1.0]);
        assert_eq!(map.get(0, 1), [0.6, 0.0, 0.8]);
        let mut ao = ScalarMap::filled(3, 2, 0.25).unwrap();
        c.fill(&mut ao, 0.9).unwrap();
        assert_eq!(ao.data(), [0.25, 0.9, 0.25, 0.25, 0.9, 0.25]);
        let other = Coverage::from_mask(&ScalarMap::filled(2, 2, 1.0).unwrap());
        assert!(c.intersect(&other).is_err());
    }
}
