//! Telling whether a map tiles from its normals alone.
//!
//! ## Tiling: integrability across the seam
//!
//! A map tiles along an axis when its last column (row) continues into its first: the *seam*
//! between them is then just one more pair of neighbouring lines. A window cut out of a larger
//! surface (a crop) joins unrelated texels there instead.
//!
//! The evidence used is the same as the convention detector's ([`super::convention`]): the
//! implied slopes `p = −nx/nz`, `t = ny/nz` of a height field are curl-free. On each 2×2 cell of
//! texels the circulation is
//!
//! ```text
//! A = ½ [(p(r+1, c) − p(r, c)) + (p(r+1, c+1) − p(r, c+1))]      (∂p/∂r)
//! B = ½ [(t(r, c+1) − t(r, c)) + (t(r+1, c+1) − t(r+1, c))]      (∂t/∂c)
//! E = (A ∓ B)²                                                    (curl energy)
//! ```
//!
//! with the sign of the hypothesis (OpenGL or DirectX) that gives the smaller total energy over
//! the map, so the detector needs no convention. Genuine edges (a brick's bevel, a groove) are
//! integrable wherever they run, also along the seam; a crop's seam is not: its cells combine
//! slopes from unrelated places, and their curl energy is of the order of the slopes' own.
//!
//! For each axis the cells are grouped by the pair of lines they straddle. For the horizontal
//! axis (left–right tiling) that is each pair of columns `(c, c + 1 mod W)`, summed over the
//! rows; the seam is the pair `(W − 1, 0)`. The statistic at one scale is the ratio of the seam
//! pair's energy to the mean energy of the [`NEIGHBOURS`] interior pairs on each side of it
//! (columns `W − 1 − m … W − 2` and `0 … m − 1`),
//!
//! ```text
//! k = E(seam) / mean over the 2m neighbouring pairs of E(pair)
//! ```
//!
//! about 1 when the map tiles (the seam is a pair like its neighbours), and tens to hundreds for
//! a crop. The neighbours, rather than the whole interior, are the reference because the energy
//! of a line depends on the features it crosses: a seam through a sparse cluster of bumps is
//! compared with lines through the same bumps.
//!
//! Real maps are not exactly integrable at the texel scale (compression, resampling, authored
//! detail), and the borders of published tileable maps are often slightly worse than their
//! interior at that scale; a crop's seam stays discontinuous at every scale. So the ratio is
//! also formed on the normals box-filtered by 4 and by 16 (blocks anchored at the origin, the
//! last block of a line shorter when the size is not a multiple). The axis score is the larger
//! of the geometric mean of the available scales, each floored at 1 (a seam smoother than its
//! neighbours is no evidence either way), and the texel-scale ratio over [`FINE_DISCOUNT`]:
//!
//! ```text
//! s = max( (max(k₁, 1) · max(k₄, 1) · max(k₁₆, 1))^(1/3),  k₁ / 1.5 )
//! ```
//!
//! The second term keeps a strong texel-scale discontinuity decisive where the coarse scales
//! see nothing (a crop whose seam runs through flat brick faces is smooth once box-filtered);
//! the discount [`FINE_DISCOUNT`] covers the texel-scale imperfection of published borders
//! (`k₁` up to about 2.9 on tileable maps, synthetic and real).
//!
//! The axis tiles when `s <` [`TILING_THRESHOLD`]. Its confidence is `|log₂(s / threshold)|`;
//! scores within a factor [`WEAK_BAND`] of the threshold, or with no usable scale (a flat map,
//! fewer than [`MIN_LINES`] lines), are weak evidence.
//!
//! The core's [`Wrap`] addresses both axes alike, so the map-level decision is
//! [`Wrap::Clamp`] when some axis confidently does not tile, and [`Wrap::Repeat`] otherwise;
//! the estimate is weak (callers should warn) when `Repeat` rests on a weak axis. A crop that
//! removes only a texel or two of a period, or that cuts along a direction in which the content
//! does not change, can leave a seam that is integrable; such a map is reported as tiling (and
//! it tiles almost without a visible seam). See `docs/detection.md` for the measured confusion
//! tables.

use crate::detect::{cell, slopes};
use crate::rows::NormalRows;
use crate::wrap::Wrap;

/// Axis scores below this tile; at or above, they do not.
pub const TILING_THRESHOLD: f32 = 2.5;

/// Scores within this factor of [`TILING_THRESHOLD`] (either side) are weak evidence.
pub const WEAK_BAND: f32 = 1.25;

/// Fewest lines (rows and columns) a scale needs to be used.
pub const MIN_LINES: usize = 4;

/// The texel-scale ratio alone, divided by this, also counts as the score (see the module
/// documentation).
pub const FINE_DISCOUNT: f32 = 1.5;

/// Interior line pairs on each side of the seam its energy is compared with.
pub const NEIGHBOURS: usize = 8;

/// The box-filter factors of the scales, finest first.
pub const SCALES: [usize; 3] = [1, 4, 16];

/// The tiling evidence along one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AxisTiling {
    /// True when the opposite borders of this axis continue each other (`score` below the
    /// threshold, or no evidence).
    pub tiles: bool,
    /// True when the evidence is too weak to act on.
    pub weak: bool,
    /// The seam score `s` (the geometric mean of `scales`, each floored at 1, or the texel
    /// scale's ratio over [`FINE_DISCOUNT`], whichever is larger); NaN when no scale was usable.
    pub score: f32,
    /// `|log₂(score / TILING_THRESHOLD)|`; NaN when `score` is.
    pub confidence: f32,
    /// The seam-to-interior curl-energy ratio `k` at each of [`SCALES`]; NaN where unusable.
    pub scales: [f32; 3],
}

impl AxisTiling {
    fn from_scales(scales: [f32; 3]) -> Self {
        // A seam smoother than its neighbours (k < 1) is no evidence either way: floor at 1.
        let usable: Vec<f64> = scales
            .iter()
            .filter(|k| !k.is_nan())
            .map(|&k| f64::from(k).max(1.0))
            .collect();
        let score = if usable.is_empty() {
            f32::NAN
        } else {
            let mean_log = usable.iter().map(|k| k.ln()).sum::<f64>() / usable.len() as f64;
            let fine = if scales[0].is_nan() {
                0.0
            } else {
                scales[0] / FINE_DISCOUNT
            };
            (mean_log.exp() as f32).max(fine)
        };
        let confidence = (score / TILING_THRESHOLD).log2().abs();
        let weak = score.is_nan() || confidence < WEAK_BAND.log2();
        AxisTiling {
            tiles: score.is_nan() || score < TILING_THRESHOLD,
            weak,
            score,
            confidence,
            scales,
        }
    }
}

/// The tiling found for a map, per axis and as the addressing to use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TilingEstimate {
    /// Across the left and right borders (the seam between the last and the first column).
    pub horizontal: AxisTiling,
    /// Across the top and bottom borders (the seam between the last and the first row).
    pub vertical: AxisTiling,
    /// [`Wrap::Clamp`] when an axis confidently does not tile, else [`Wrap::Repeat`].
    pub wrap: Wrap,
}

impl TilingEstimate {
    /// True when the decision rests on weak evidence: `Repeat` with a weak axis.
    pub fn is_weak(&self) -> bool {
        self.wrap == Wrap::Repeat && (self.horizontal.weak || self.vertical.weak)
    }

    /// True when both axes tile.
    pub fn tiles(&self) -> bool {
        self.horizontal.tiles && self.vertical.tiles
    }
}

/// Curl energies of the cells straddling one pair of lines, under both sign hypotheses.
#[derive(Debug, Clone, Copy, Default)]
struct Pair {
    plus: f64,
    minus: f64,
}

impl Pair {
    #[inline]
    fn add(&mut self, a: f32, b: f32) {
        self.plus += f64::from((a - b) * (a - b));
        self.minus += f64::from((a + b) * (a + b));
    }
    fn energy(&self, plus: bool) -> f64 {
        if plus {
            self.plus
        } else {
            self.minus
        }
    }
}

/// The seam ratio `k` of a line-pair list whose last entry is the seam: its energy over the
/// mean of the [`NEIGHBOURS`] interior pairs on each side of it. NaN when there are too few
/// lines or no energy; infinite when only the seam has energy.
fn seam_ratio(pairs: &[Pair], plus: bool) -> f32 {
    let n = pairs.len();
    if n < MIN_LINES {
        return f32::NAN;
    }
    let m = NEIGHBOURS.min((n - 1) / 2);
    let interior = &pairs[..n - 1];
    let near = interior[..m].iter().chain(&interior[n - 1 - m..]);
    let reference = near.map(|p| p.energy(plus)).sum::<f64>() / (2 * m) as f64;
    let seam = pairs[n - 1].energy(plus);
    if reference > 0.0 && reference.is_finite() {
        (seam / reference) as f32
    } else if seam > 0.0 {
        f32::INFINITY
    } else {
        f32::NAN
    }
}

/// Per-pair energies of one scale: column pairs (horizontal axis) and row pairs (vertical).
struct PairSums {
    cols: Vec<Pair>,
    rows: Vec<Pair>,
    total: Pair,
}

impl PairSums {
    fn new(w: usize, h: usize) -> Self {
        Self {
            cols: vec![Pair::default(); w],
            rows: vec![Pair::default(); h],
            total: Pair::default(),
        }
    }

    /// Adds the cells between rows `r` and `r1 = r + 1 mod h` (`wraps` when `r1 == 0`).
    fn add_rows(&mut self, r: usize, s0: &[(f32, f32)], s1: &[(f32, f32)], wraps: bool) {
        let w = s0.len();
        let mut row = Pair::default();
        for c in 0..w {
            let c1 = if c + 1 == w { 0 } else { c + 1 };
            let (a, b) = cell(s0[c], s0[c1], s1[c], s1[c1]);
            if !wraps {
                self.cols[c].add(a, b);
            }
            if c1 != 0 {
                row.add(a, b);
                if !wraps {
                    self.total.add(a, b);
                }
            }
        }
        self.rows[r].plus += row.plus;
        self.rows[r].minus += row.minus;
    }

    fn ratios(&self, plus: bool) -> (f32, f32) {
        if self.cols.len() < MIN_LINES || self.rows.len() < MIN_LINES {
            return (f32::NAN, f32::NAN);
        }
        (seam_ratio(&self.cols, plus), seam_ratio(&self.rows, plus))
    }
}

/// Box-filtered normals: sums of `f × f` blocks anchored at the origin (the last block of each
/// line is shorter when the size is not a multiple of `f`).
struct Blocks {
    f: usize,
    w: usize,
    h: usize,
    width: usize,
    height: usize,
    sums: Vec<[f32; 3]>,
}

impl Blocks {
    fn new(width: usize, height: usize, f: usize) -> Self {
        let (w, h) = (width.div_ceil(f), height.div_ceil(f));
        Self {
            f,
            w,
            h,
            width,
            height,
            sums: vec![[0.0; 3]; w * h],
        }
    }

    fn add_row(&mut self, r: usize, xs: &[f32], ys: &[f32], zs: &[f32]) {
        let clean = |v: f32| if v.is_finite() { v } else { 0.0 };
        let row = &mut self.sums[(r / self.f) * self.w..(r / self.f + 1) * self.w];
        for c in 0..xs.len() {
            let s = &mut row[c / self.f];
            s[0] += clean(xs[c]);
            s[1] += clean(ys[c]);
            s[2] += clean(zs[c]);
        }
    }

    /// The blocks of `g` (a multiple of `f`) built from these.
    fn coarsen(&self, g: usize) -> Blocks {
        let k = g / self.f;
        let mut out = Blocks::new(self.width, self.height, g);
        for r in 0..self.h {
            for c in 0..self.w {
                let s = self.sums[r * self.w + c];
                let o = &mut out.sums[(r / k) * out.w + c / k];
                for i in 0..3 {
                    o[i] += s[i];
                }
            }
        }
        out
    }

    /// The per-pair energies of the block means.
    fn pair_sums(&self) -> PairSums {
        let extent = |i: usize, n: usize| (n - i * self.f).min(self.f) as f32;
        let slope_row = |r: usize| -> Vec<(f32, f32)> {
            let rh = extent(r, self.height);
            (0..self.w)
                .map(|c| {
                    let count = rh * extent(c, self.width);
                    let s = self.sums[r * self.w + c];
                    slopes(s[0] / count, s[1] / count, s[2] / count)
                })
                .collect()
        };
        let mut sums = PairSums::new(self.w, self.h);
        let first = slope_row(0);
        let mut prev = first.clone();
        for r in 0..self.h {
            let next = if r + 1 == self.h {
                first.clone()
            } else {
                slope_row(r + 1)
            };
            sums.add_rows(r, &prev, &next, r + 1 == self.h);
            prev = next;
        }
        sums
    }
}

/// Detects whether `rows` tiles along each axis and the addressing to use (see the module
/// documentation for the statistic). Any convention: the sign hypothesis is chosen from the
/// map itself. One pass over the rows; extra memory is about 0.75 byte per texel (the 4×4
/// block sums) plus a few rows.
pub fn detect_tiling<R: NormalRows + ?Sized>(rows: &R) -> TilingEstimate {
    let (w, h) = (rows.width(), rows.height());
    let (mut xs, mut ys, mut zs) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
    let mut fine = PairSums::new(w, h);
    let mut blocks = Blocks::new(w, h, SCALES[1]);
    let mut first: Vec<(f32, f32)> = Vec::new();
    let mut prev: Vec<(f32, f32)> = vec![(0.0, 0.0); w];
    let mut cur: Vec<(f32, f32)> = vec![(0.0, 0.0); w];
    for r in 0..h {
        rows.decode_row_into(r, &mut xs, &mut ys, &mut zs);
        blocks.add_row(r, &xs, &ys, &zs);
        for c in 0..w {
            cur[c] = slopes(xs[c], ys[c], zs[c]);
        }
        if r == 0 {
            first = cur.clone();
        } else {
            fine.add_rows(r - 1, &prev, &cur, false);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    if h > 0 {
        fine.add_rows(h - 1, &prev, &first, true);
    }
    // The hypothesis with the smaller interior curl (see the convention detector).
    let plus = fine.total.plus <= fine.total.minus;
    let coarse = blocks.pair_sums();
    let coarser = blocks.coarsen(SCALES[2]).pair_sums();
    let ratios = [fine.ratios(plus), coarse.ratios(plus), coarser.ratios(plus)];
    let horizontal = AxisTiling::from_scales(ratios.map(|r| r.0));
    let vertical = AxisTiling::from_scales(ratios.map(|r| r.1));
    let confidently_not = |a: &AxisTiling| !a.tiles && !a.weak;
    let wrap = if confidently_not(&horizontal) || confidently_not(&vertical) {
        Wrap::Clamp
    } else {
        Wrap::Repeat
    };
    TilingEstimate {
        horizontal,
        vertical,
        wrap,
    }
}
