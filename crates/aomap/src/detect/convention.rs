//! Telling a map's green-channel convention from its normals alone.
//!
//! ## Convention: integrability of the implied gradient field
//!
//! A tangent-space normal map of a height field `h` has `n ∝ (−∂h/∂x, −∂h/∂y, 1)` in the OpenGL
//! frame (x right, y *up* the image). In image coordinates (column `c`, row `r` growing down,
//! so `∂/∂r = −∂/∂y`) the implied gradient is
//!
//! * `p = ∂h/∂c = −nx/nz`,
//! * `q = ∂h/∂r = +ny/nz` when the map is OpenGL, and `q = −ny/nz` when it is DirectX
//!   (its green is stored pointing down, so the decoded `ny` has the opposite sign).
//!
//! A true gradient is curl-free: `∂p/∂r − ∂q/∂c = 0`. Only the right hypothesis makes it so;
//! the wrong one flips the sign of the second term and leaves a curl of `2 ∂q/∂c` (as large as
//! the signal itself). On every 2×2 cell of texels the curl is discretised as the circulation
//! of the cell (the mean of the two vertical differences of `p` minus the mean of the two
//! horizontal differences of `q`). Writing `A = ∂p/∂r` and `B = ∂(ny/nz)/∂c` for the two terms,
//! the curl energies of the hypotheses are `E_gl = Σ (A − B)²` and `E_dx = Σ (A + B)²`, and the
//! score
//!
//! ```text
//! s = (E_dx − E_gl) / (E_dx + E_gl) = 2 Σ AB / Σ (A² + B²)   ∈ [−1, 1]
//! ```
//!
//! is positive for OpenGL, negative for DirectX; `|s|` is the confidence (1 for an exact
//! height-field map, 0 when the evidence cancels). Real maps mix integrable shape with
//! non-integrable noise and compression artefacts at the texel scale, so the sums are also taken
//! at three coarser scales (the slopes box-filtered to 1/2, 1/4 and 1/8 resolution) and added
//! to the full-resolution ones before the ratio is formed (coarse scales have less energy, so
//! the fine scale leads where it is clean). Texels
//! whose `nz` is below [`MIN_NZ`] are clamped to it so a broken texel cannot dominate.
//!
//! A map with no evidence either way (flat, or varying along one axis only) has `s ≈ 0`; callers
//! should treat `|s|` below [`WEAK_CONFIDENCE`] as weak and keep their default.
//!
//! ## Large maps: a sample of the rows
//! The score is a ratio of sums over the whole map, and a map of several million texels holds
//! far more evidence than the decision needs. [`detect_convention`] reads the rows in bands of
//! [`BAND`] and, on maps of more than [`SAMPLE_TEXELS`], only one band in 2, 4, 8 or 16 (the
//! largest step that still reads at least [`SAMPLE_TEXELS`], spread down the whole map): a 1024²
//! map is read at a quarter, a 2048² one at a sixteenth, as are larger ones. At full
//! resolution a band's first row also makes cells with the row above it; the coarse scales are formed from the bands read, and there a cell counts
//! only where both of its rows are of one band read. Smaller maps are read whole. How closely the
//! sampled score follows the whole map's is measured in `docs/detection.md` (every phase of
//! every sample, on the synthetic and real sets); [`detect_convention_sampled`] takes the
//! sample explicitly.

use crate::convention::Convention;
use crate::detect::{cell, slopes};
use crate::rows::NormalRows;
use crate::simd::{Isa, Kernel, Vector};

/// Lower bound of `nz` when forming slopes.
pub const MIN_NZ: f32 = 0.1;

/// Convention scores with a smaller magnitude are weak evidence.
pub const WEAK_CONFIDENCE: f32 = 0.05;

/// Rows of a band: the unit in which [`detect_convention`] reads a map, and samples a large one.
pub const BAND: usize = 32;

/// Maps of more texels than this are read in a sample of their bands (see the module docs),
/// which still covers at least this many texels: a whole 512² map, four times the samples
/// that `docs/detection.md` finds deciding as their whole maps in every phase.
pub const SAMPLE_TEXELS: usize = 1 << 18;

/// The most bands a sample skips for one it reads: one band in `MAX_STRIDE`.
pub const MAX_STRIDE: usize = 16;

/// Which bands of [`BAND`] rows [`detect_convention_sampled`] reads: those whose index is
/// `phase` modulo `stride` (`stride` 1: the whole map).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BandSample {
    /// One band read in `stride` (at least 1).
    pub stride: usize,
    /// The first band read (below `stride`).
    pub phase: usize,
}

impl BandSample {
    /// Every band.
    pub const WHOLE: BandSample = BandSample {
        stride: 1,
        phase: 0,
    };

    /// The sample [`detect_convention`] reads of a `width × height` map: every band up to
    /// [`SAMPLE_TEXELS`], else one in 2, 4, 8 or 16 (the largest power of two up to
    /// [`MAX_STRIDE`] that keeps at least [`SAMPLE_TEXELS`]), from the first.
    pub fn for_size(width: usize, height: usize) -> BandSample {
        let texels = width.saturating_mul(height);
        let mut stride = 1;
        while stride < MAX_STRIDE && texels / (2 * stride) >= SAMPLE_TEXELS {
            stride *= 2;
        }
        BandSample { stride, phase: 0 }
    }

    /// Whether the band holding row `r` is read.
    fn reads(self, r: usize) -> bool {
        (r / BAND) % self.stride.max(1) == self.phase
    }
}

/// The convention found for a map, with its evidence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConventionEstimate {
    /// The more integrable hypothesis (OpenGL when the score is exactly 0).
    pub convention: Convention,
    /// The signed score in [−1, 1]: positive means OpenGL.
    pub score: f32,
    /// `|score|`.
    pub confidence: f32,
    /// The score at each scale (full, 1/2, 1/4, 1/8 resolution); NaN where the map is too small.
    pub scales: [f32; 4],
}

impl ConventionEstimate {
    /// True when the evidence is too weak to act on.
    pub fn is_weak(&self) -> bool {
        self.confidence.is_nan() || self.confidence < WEAK_CONFIDENCE
    }
}

/// Sums of one scale: `Σ AB` and `Σ (A² + B²)`.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    ab: f64,
    energy: f64,
}

impl Sums {
    fn score(self) -> f32 {
        if self.energy > 0.0 {
            (2.0 * self.ab / self.energy) as f32
        } else {
            f32::NAN
        }
    }
}

/// Lanes of the partial sums of [`add_cells`].
const CELL_LANES: usize = 8;

/// Adds the cells of two consecutive rows of slopes `p` and `t = ny/nz` to `sums`.
///
/// Cell `c` goes to the partial sum `c mod 8` (in `f64`); the eight partial sums are then
/// added in order. A fixed order, so the result does not depend on the level or the threads,
/// and one that vectorises.
#[inline(always)]
fn add_cells(sums: &mut Sums, p0: &[f32], p1: &[f32], t0: &[f32], t1: &[f32]) {
    // A row of fewer than two texels (a coarse scale of a map one to three texels wide) has
    // no cell.
    if p0.len() < 2 {
        return;
    }
    let cells = p0.len() - 1;
    let (p0, p1, t0, t1) = (
        &p0[..cells + 1],
        &p1[..cells + 1],
        &t0[..cells + 1],
        &t1[..cells + 1],
    );
    let mut ab = [0.0f64; CELL_LANES];
    let mut energy = [0.0f64; CELL_LANES];
    let mut c0 = 0;
    while c0 < cells {
        let n = CELL_LANES.min(cells - c0);
        let (mut a, mut b) = ([0.0f32; CELL_LANES], [0.0f32; CELL_LANES]);
        for l in 0..n {
            let c = c0 + l;
            (a[l], b[l]) = cell(
                (p0[c], t0[c]),
                (p0[c + 1], t0[c + 1]),
                (p1[c], t1[c]),
                (p1[c + 1], t1[c + 1]),
            );
        }
        // Lanes past the row's end hold a = b = 0 and add nothing.
        for l in 0..CELL_LANES {
            ab[l] += f64::from(a[l] * b[l]);
            energy[l] += f64::from(a[l] * a[l] + b[l] * b[l]);
        }
        c0 += n;
    }
    sums.ab += ab.iter().sum::<f64>();
    sums.energy += energy.iter().sum::<f64>();
}

/// One band of rows of [`detect_convention`]: the sums of its cells row by row (each row
/// with the one above it), and its rows' contribution to the half-resolution slope planes
/// `half`. Compiled for the level it runs on.
struct Band<'a, R: ?Sized> {
    rows: &'a R,
    r0: usize,
    r1: usize,
    half: (&'a mut [f32], &'a mut [f32]),
}

impl<R: NormalRows + ?Sized> Kernel for Band<'_, R> {
    type Output = Vec<Sums>;

    #[inline(always)]
    fn run<V: Vector>(self, _: V) -> Vec<Sums> {
        let Band {
            rows,
            r0,
            r1,
            half: (hp, ht),
        } = self;
        let w = rows.width();
        let (hw, hh) = (w / 2, rows.height() / 2);
        let (mut xs, mut ys, mut zs) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
        let (mut p_prev, mut t_prev) = (vec![0.0f32; w], vec![0.0f32; w]);
        let (mut p_cur, mut t_cur) = (vec![0.0f32; w], vec![0.0f32; w]);
        let mut sums = Vec::with_capacity(r1 - r0);
        for r in r0.saturating_sub(1)..r1 {
            rows.decode_row_into(r, &mut xs, &mut ys, &mut zs);
            for c in 0..w {
                (p_cur[c], t_cur[c]) = slopes(xs[c], ys[c], zs[c]);
            }
            if r >= r0 {
                if r > 0 {
                    let mut s = Sums::default();
                    add_cells(&mut s, &p_prev, &p_cur, &t_prev, &t_cur);
                    sums.push(s);
                }
                if r / 2 < hh {
                    let o = (r / 2 - r0 / 2) * hw;
                    let (row, trow) = (&mut hp[o..o + hw], &mut ht[o..o + hw]);
                    for c in 0..hw {
                        row[c] += 0.25 * (p_cur[2 * c] + p_cur[2 * c + 1]);
                        trow[c] += 0.25 * (t_cur[2 * c] + t_cur[2 * c + 1]);
                    }
                }
            }
            std::mem::swap(&mut p_prev, &mut p_cur);
            std::mem::swap(&mut t_prev, &mut t_cur);
        }
        sums
    }
}

/// Detects the convention of `rows`, decoded with `decoded_as` (the convention their rows were
/// decoded with): the result is the convention of the stored data. Large maps are read in a
/// sample of their rows ([`BandSample::for_size`]; see the module docs).
pub fn detect_convention<R: NormalRows + ?Sized>(
    rows: &R,
    decoded_as: Convention,
) -> ConventionEstimate {
    let sample = BandSample::for_size(rows.width(), rows.height());
    detect_convention_sampled(rows, decoded_as, sample)
}

/// [`detect_convention`] reading the bands of `sample` only (every band with
/// [`BandSample::WHOLE`]). A sample that reads no band (a phase past the last band) has no
/// evidence: a weak estimate.
pub fn detect_convention_sampled<R: NormalRows + ?Sized>(
    rows: &R,
    decoded_as: Convention,
    sample: BandSample,
) -> ConventionEstimate {
    use rayon::prelude::*;
    let isa = Isa::current();
    let (w, h) = (rows.width(), rows.height());
    let (hw, hh) = (w / 2, h / 2);
    // Half-resolution slope planes, built while streaming the rows: bands of BAND rows in
    // parallel, each with the sums of its cells row by row; the rows' sums are then added in
    // order, as a single pass down the map would. A band the sample skips is not read.
    // The half-resolution planes hold the rows of the bands read, one after the other (the
    // whole map's planes when every band is read).
    let bands = h.div_ceil(BAND);
    let read: Vec<usize> = (0..bands).filter(|&b| sample.reads(b * BAND)).collect();
    // Band b's half-resolution rows: those of its rows r with r / 2 < hh.
    let half_rows_of = |b: usize| {
        let r1 = ((b + 1) * BAND).min(h);
        r1.div_ceil(2).min(hh).saturating_sub(b * BAND / 2)
    };
    let compact_rows: usize = read.iter().map(|&b| half_rows_of(b)).sum();
    let mut half_p = vec![0.0f32; hw * compact_rows];
    let mut half_t = vec![0.0f32; hw * compact_rows];
    let mut half_bands: Vec<(usize, &mut [f32], &mut [f32])> = Vec::with_capacity(read.len());
    let (mut rest_p, mut rest_t) = (&mut half_p[..], &mut half_t[..]);
    for &b in &read {
        let n = half_rows_of(b) * hw;
        let (bp, tp) = std::mem::take(&mut rest_p).split_at_mut(n);
        let (bt, tt) = std::mem::take(&mut rest_t).split_at_mut(n);
        half_bands.push((b, bp, bt));
        (rest_p, rest_t) = (tp, tt);
    }
    let row_sums: Vec<Vec<Sums>> = half_bands
        .into_par_iter()
        .map(|(band, hp, ht)| {
            let (r0, r1) = (band * BAND, ((band + 1) * BAND).min(h));
            isa.run(Band {
                rows,
                r0,
                r1,
                half: (hp, ht),
            })
        })
        .collect();
    let mut sums = [Sums::default(); 4];
    for s in row_sums.iter().flatten() {
        sums[0].ab += s.ab;
        sums[0].energy += s.energy;
    }
    let (mut p, mut t, mut lw, mut lh) = (half_p, half_t, hw, compact_rows);
    for (level, s) in sums.iter_mut().enumerate().skip(1) {
        // At this scale a band has BAND >> level rows (the last one maybe fewer); two rows of
        // the planes are neighbours in the map when every band is read, else when they are of
        // one band.
        let per_band = BAND >> level;
        let neighbours = |r: usize| sample.stride == 1 || (r - 1) / per_band == r / per_band;
        for r in 1..lh {
            if !neighbours(r) {
                continue;
            }
            let (a, b) = ((r - 1) * lw..r * lw, r * lw..(r + 1) * lw);
            add_cells(s, &p[a.clone()], &p[b.clone()], &t[a], &t[b]);
        }
        let (np, nw, nh) = halve(&p, lw, lh);
        t = halve(&t, lw, lh).0;
        (p, lw, lh) = (np, nw, nh);
    }
    finish(sums, decoded_as)
}

/// Halves a plane with a 2×2 box filter (odd last rows and columns are dropped).
fn halve(v: &[f32], w: usize, h: usize) -> (Vec<f32>, usize, usize) {
    let (nw, nh) = (w / 2, h / 2);
    let mut out = Vec::with_capacity(nw * nh);
    for r in 0..nh {
        for c in 0..nw {
            let i = 2 * r * w + 2 * c;
            out.push(0.25 * (v[i] + v[i + 1] + v[i + w] + v[i + w + 1]));
        }
    }
    (out, nw, nh)
}

fn finish(sums: [Sums; 4], decoded_as: Convention) -> ConventionEstimate {
    let scales = sums.map(Sums::score);
    let total = sums.iter().fold(Sums::default(), |acc, s| Sums {
        ab: acc.ab + s.ab,
        energy: acc.energy + s.energy,
    });
    let score = if total.energy > 0.0 {
        total.score()
    } else {
        0.0
    };
    let as_decoded = score >= 0.0;
    let convention = match (as_decoded, decoded_as) {
        (true, c) => c,
        (false, Convention::OpenGl) => Convention::DirectX,
        (false, Convention::DirectX) => Convention::OpenGl,
    };
    // Report the score in absolute terms: positive = OpenGL.
    let sign = if decoded_as == Convention::OpenGl {
        1.0
    } else {
        -1.0
    };
    ConventionEstimate {
        convention,
        score: score * sign,
        confidence: score.abs(),
        scales: scales.map(|s| s * sign),
    }
}
