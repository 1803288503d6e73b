//! The lines of one slice direction: which texels a line samples, where it interpolates, and
//! which texel each sample stands for (see "Lines" in the [`horizon`](super) docs).

use super::layout::{self, Strips};
use super::sweep::{self, LANES, SENTINEL};
use crate::simd::planes::Lines;
use crate::simd::Vector;
use crate::wrap::Wrap;

/// Where [`Direction::fill`] puts the samples `t_lo .. t_hi` of a line group.
pub(crate) enum FillTo<'a> {
    /// The two sweeps' buffers: `fwd` the sentinel and then the samples from the first up to
    /// the end of the image (`t < warm + M`), `bwd` the sentinel and then the samples from the
    /// last down to the start of the image (`t ≥ warm`).
    Sweeps {
        fwd: &'a mut [f32],
        bwd: &'a mut [f32],
    },
    /// One buffer for both sides ([`sweep::search_pairs`]): the sentinel, every sample in order
    /// (sample `t` at `t − t_lo + 1`), and the sentinel again at `t_hi − t_lo + 1`.
    Line(&'a mut [f32]),
}

/// The lines of one direction.
#[derive(Debug, Clone)]
pub(crate) struct Direction {
    /// Rows are the major axis (one sample per row).
    pub steep: bool,
    /// Horizontal distance between consecutive samples.
    pub step: f32,
    /// Unit horizontal direction of the forward sweep, OpenGL frame (x right, y up the image).
    pub d: [f32; 2],
    /// Major size `M` and minor size `N`.
    pub major: usize,
    pub minor: usize,
    /// Samples before the image (and after it) that warm the hull up: Repeat, one period or
    /// the radius window if that is shorter; Clamp, none.
    pub warm: usize,
    /// `1/(o·step)` over the radius window (see [`sweep::SweepSpec`]); empty when unlimited.
    pub inv_dist: Vec<f32>,
    /// The layout of the direction's planes ([`layout`]).
    pub strips: Strips,
    /// Per sample `t` (major coordinate `m = t − warm`): the major index `m mod M` it reads,
    /// `⌊s·m⌋` (reduced mod `N` for Repeat), the interpolation weight `s·m − ⌊s·m⌋`, and
    /// `round(s·m)` (reduced likewise).
    pub row: Vec<usize>,
    pub floor: Vec<isize>,
    pub frac: Vec<f32>,
    pub round: Vec<isize>,
    /// Lines: minor offsets `c_lo .. c_lo + count`.
    pub c_lo: isize,
    pub count: usize,
    pub wrap: Wrap,
}

impl Direction {
    /// Slice direction `k` of `directions` over an image of `width × height`, with occluders
    /// up to `radius` texels away.
    pub(crate) fn new(
        k: u32,
        directions: u32,
        width: usize,
        height: usize,
        wrap: Wrap,
        radius: f32,
    ) -> Self {
        let phi = std::f64::consts::PI * k as f64 / directions as f64;
        // Image step: +col = +x, +row = −y.
        let (mut dc, mut dr) = (phi.cos(), -phi.sin());
        for v in [&mut dc, &mut dr] {
            if v.abs() < 1e-12 {
                *v = 0.0;
            }
        }
        let steep = dr.abs() > dc.abs();
        let (maj, min) = if steep { (dr, dc) } else { (dc, dr) };
        let sign = if maj < 0.0 { -1.0 } else { 1.0 };
        let (dc, dr) = (dc * sign, dr * sign);
        let s = min / maj;
        let (major, minor) = if steep {
            (height, width)
        } else {
            (width, height)
        };
        let step = (1.0 + s * s).sqrt() as f32;
        let window = if radius.is_finite() {
            ((radius / step).floor() as usize).min(1 << 23)
        } else {
            usize::MAX
        };
        let warm = match wrap {
            Wrap::Repeat => major.min(window),
            Wrap::Clamp => 0,
        };
        let (m_lo, m_hi) = (-(warm as isize), (major + warm) as isize);
        let n = minor as isize;
        let reduce = |v: isize| match wrap {
            Wrap::Repeat => v.rem_euclid(n),
            Wrap::Clamp => v,
        };
        let len = (m_hi - m_lo) as usize;
        let mut row = Vec::with_capacity(len);
        let (mut floor, mut frac, mut round) = (
            Vec::with_capacity(len),
            Vec::with_capacity(len),
            Vec::with_capacity(len),
        );
        let (mut rmin, mut rmax) = (isize::MAX, isize::MIN);
        for m in m_lo..m_hi {
            let p = s * m as f64;
            let f = p.floor();
            let r = (p + 0.5).floor() as isize;
            if (0..major as isize).contains(&m) {
                rmin = rmin.min(r);
                rmax = rmax.max(r);
            }
            row.push(m.rem_euclid(major as isize) as usize);
            floor.push(reduce(f as isize));
            frac.push((p - f) as f32);
            round.push(reduce(r));
        }
        let (c_lo, count) = match wrap {
            Wrap::Repeat => (0, minor),
            Wrap::Clamp => (-rmax, (n - 1 - rmin + rmax + 1) as usize),
        };
        let norm = (dc * dc + dr * dr).sqrt();
        Self {
            steep,
            step,
            d: [(dc / norm) as f32, (-dr / norm) as f32],
            major,
            minor,
            warm,
            inv_dist: sweep::inverse_distances(step, window),
            strips: Strips { major, minor },
            row,
            floor,
            frac,
            round,
            c_lo,
            count,
            wrap,
        }
    }

    /// Number of samples in the table.
    pub(crate) fn samples(&self) -> usize {
        self.floor.len()
    }

    /// The minor index of the texel that sample `m ∈ 0..M` of line `c` stands for, if any.
    #[inline(always)]
    pub(crate) fn texel_minor(&self, m: usize, c: isize) -> Option<usize> {
        let n = self.minor as isize;
        let t = m + self.warm;
        match self.wrap {
            Wrap::Repeat if (0..n).contains(&c) => {
                let r = c + self.round[t];
                Some(if r >= n { r - n } else { r } as usize)
            }
            Wrap::Clamp if (0..n).contains(&(c + self.round[t])) => {
                Some((c + self.round[t]) as usize)
            }
            _ => None,
        }
    }

    /// The texel (index in the direction's layout) that sample `m ∈ 0..M` of line `c` stands
    /// for, if any.
    #[cfg(test)]
    pub(crate) fn texel(&self, m: usize, c: isize) -> Option<usize> {
        self.texel_minor(m, c).map(|i| self.strips.index(m, i))
    }

    /// Which line stands for each texel, for the parallel writers ([`crate::simd::planes`]).
    pub(crate) fn lines(&self) -> Lines<'_> {
        Lines {
            strips: self.strips,
            round: &self.round[self.warm..self.warm + self.major],
            repeat: self.wrap == Wrap::Repeat,
            c_lo: self.c_lo,
            count: self.count,
        }
    }

    /// Fills the sweep buffers of the lines `c0 .. c0 + LANES` (`LANES` values per sample):
    /// see [`FillTo`]. `first[m]` is the minor index of lane 0's texel
    /// at sample `m ∈ 0..M` when the lanes stand for `LANES` consecutive texels, `usize::MAX`
    /// otherwise (then [`Direction::texel_minor`] tells each lane's).
    ///
    /// `heights` is in the direction's strip layout ([`layout`]).
    ///
    /// Only the samples `samples.start .. samples.end` are taken: all of them for `Repeat`,
    /// for `Clamp` those where some lane stands for a texel ([`Direction::clamp_samples`]).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill<V: Vector>(
        &self,
        v: V,
        heights: &[f32],
        c0: isize,
        samples: std::ops::Range<usize>,
        mut to: FillTo,
        first: &mut [usize],
    ) {
        let n = self.minor as isize;
        let lanes = LANES as isize;
        let (t_lo, t_hi) = (samples.start, samples.end);
        let (warm, major) = (self.warm, self.major);
        let strips = self.strips;
        let at = |m: usize, i: isize| heights[strips.index(m, i as usize)];
        match &mut to {
            FillTo::Sweeps { fwd, bwd } => {
                fwd[..LANES].fill(SENTINEL);
                bwd[..LANES].fill(SENTINEL);
            }
            FillTo::Line(z) => {
                let end = t_hi - t_lo + 1;
                z[..LANES].fill(SENTINEL);
                z[end * LANES..(end + 1) * LANES].fill(SENTINEL);
            }
        }
        let mut run = [0.0f32; LANES];
        for t in t_lo..t_hi {
            let mm = self.row[t];
            let (fl, fr, rd) = (self.floor[t], self.frac[t], self.round[t]);
            let fast_start = match self.wrap {
                // The run need not wrap around within the lanes; lanes past the last line
                // (their output is dropped) may read anything.
                Wrap::Repeat => {
                    let i0 = c0 + fl;
                    let i0 = if i0 >= n { i0 - n } else { i0 };
                    (i0 + lanes < n).then_some(i0)
                }
                Wrap::Clamp => {
                    let i0 = c0 + fl;
                    let inside = c0 + rd >= 0 && c0 + rd + lanes - 1 < n;
                    (i0 >= 0 && i0 + lanes < n && inside).then_some(i0)
                }
            };
            if let Some(i0) = fast_start {
                run = layout::lerp_run(v, heights, strips, mm, i0 as usize, fr);
            } else {
                for (l, zl) in run.iter_mut().enumerate() {
                    let c = c0 + l as isize;
                    *zl = match self.wrap {
                        Wrap::Repeat => {
                            // Lanes past the last line repeat it; their output is dropped.
                            let mut i0 = c.min(n - 1) + fl;
                            if i0 >= n {
                                i0 -= n;
                            }
                            let i1 = if i0 + 1 == n { 0 } else { i0 + 1 };
                            let (h0, h1) = (at(mm, i0), at(mm, i1));
                            h0 + (h1 - h0) * fr
                        }
                        Wrap::Clamp => {
                            if (0..n).contains(&(c + rd)) {
                                let h0 = at(mm, (c + fl).clamp(0, n - 1));
                                let h1 = at(mm, (c + fl + 1).clamp(0, n - 1));
                                h0 + (h1 - h0) * fr
                            } else {
                                SENTINEL
                            }
                        }
                    };
                }
            }
            match &mut to {
                FillTo::Sweeps { fwd, bwd } => {
                    if t < warm + major {
                        let f = t - t_lo + 1;
                        fwd[f * LANES..(f + 1) * LANES].copy_from_slice(&run);
                    }
                    if t >= warm {
                        let b = t_hi - t;
                        bwd[b * LANES..(b + 1) * LANES].copy_from_slice(&run);
                    }
                }
                FillTo::Line(z) => {
                    let p = t - t_lo + 1;
                    z[p * LANES..(p + 1) * LANES].copy_from_slice(&run);
                }
            }
            if (warm..warm + major).contains(&t) {
                let r = c0 + rd;
                first[t - warm] = match self.wrap {
                    Wrap::Repeat if c0 + lanes <= n => {
                        let r = if r >= n { r - n } else { r };
                        if r + lanes <= n {
                            r as usize
                        } else {
                            usize::MAX
                        }
                    }
                    Wrap::Clamp if r >= 0 && r + lanes <= n => r as usize,
                    _ => usize::MAX,
                };
            }
        }
    }
}

impl Direction {
    /// The samples the lines `c_a ..= c_b` need: all of them for `Repeat`; for `Clamp` the
    /// samples where at least one of these lines stands for a texel (line `c` does at `m` when
    /// `0 ≤ c + round(s·m) < N`; `round(s·m)` is monotonic in `m`, so that is one run of
    /// samples). Near the corners of diagonal directions most lines of a group are outside the
    /// image for most of the major axis; sweeping only this run skips that work.
    pub(crate) fn clamp_samples(&self, c_a: isize, c_b: isize) -> std::ops::Range<usize> {
        if self.wrap == Wrap::Repeat {
            return 0..self.samples();
        }
        let n = self.minor as isize;
        let inside = |m: usize| (-c_b..=n - 1 - c_a).contains(&self.round[m]);
        let Some(lo) = (0..self.major).find(|&m| inside(m)) else {
            return 0..0;
        };
        let hi = (lo..self.major).rev().find(|&m| inside(m)).unwrap_or(lo);
        lo..hi + 1
    }
}
