//! Exact-horizon, cosine-weighted ambient occlusion from a height field (see `docs/horizon.md`).
//!
//! For `D` slice directions `φ_k = k·π/D` the horizon of every texel is found exactly, on both
//! sides of the slice, by the convex-hull sweep of Timonen & Westerholm ("Scalable Height Field
//! Self-Shadowing", Eurographics 2010) along sheared lines of texels ([`sweep`]). The visibility
//! of each slice is the cosine-weighted integral of GTAO (Jimenez et al., "Practical Realtime
//! Strategies for Accurate Indirect Occlusion", 2016) around the normal map's own normal, and
//! the AO is its mean over the slices.
//!
//! ## Lines
//! A direction with image step `(Δcol, Δrow)` is *shallow* when `|Δcol| ≥ |Δrow|`: its major
//! axis is the column, and line `c` samples, at every column `m`, the height at minor (row)
//! coordinate `c + s·m` (`s = Δrow/Δcol`, `|s| ≤ 1`), linearly interpolated between rows
//! `⌊c + s·m⌋` and `⌊c + s·m⌋ + 1`. Steep directions swap rows and columns. The sample stands
//! for the texel `(m, c + round(s·m))`; for a fixed `m` that is a bijection between lines and
//! minor indices, so the lines of a direction cover the image exactly once. Consecutive samples
//! are `step = √(1 + s²)` texels apart.
//!
//! * [`Wrap::Repeat`]: the minor index wraps, and every line starts one full period (`M`
//!   samples, the major size) before the image, so the first texels see the far side (and ends
//!   one period after it, for the other side). With a finite radius the warm-up shrinks to the
//!   `⌊R/step⌋` samples that can still occlude, when that is shorter: the same result.
//! * [`Wrap::Clamp`]: a line holds only the samples whose texel is inside the image; nothing
//!   outside occludes (interpolation at the very edge reads the edge texel twice).
//!
//! The sweep forwards along the line gives the horizon behind (side `−d`), the sweep backwards
//! (over the reversed samples) the side `+d`, `d` being the forward direction of the line.
//!
//! ## Radius
//! Only samples within the horizontal distance `R` of a texel occlude it: the horizon of sample
//! `i` is the exact maximum slope over the samples `j` with `(i − j)·step ≤ R`. The hull sweep
//! stays as it is (linear, over the whole line behind) and gives the unlimited horizon; when
//! that one lies within `R` it is also the answer within `R`. Only where it lies farther are
//! the `⌊R/step⌋` samples of the window scanned, sixteen lines at a time. So the cost is the
//! linear sweep plus `O(R)` per texel whose unlimited horizon is beyond `R`; `R = ∞` is the pure
//! sweep (the default is `R = 32`).
//!
//! ## Visibility of a slice (GTAO)
//! With `n` the unit normal, `n_d = n·d`, `n_z = max(n.z, 0)`, the normal projected on the slice
//! plane has length `|n_p| = √(n_d² + n_z²)` and signed angle `γ = atan2(n_d, n_z)` from the
//! zenith, positive towards `+d`. A horizon of elevation slope `t` lies at zenith angle
//! `h = π/2 − atan t`. On the side `+d` the visible directions run from the zenith to
//! `h₊ = min(h₊, γ + π/2)` (the hemisphere of `n_p`); on the side `−d`, mirrored, the same holds
//! with `γ → −γ`. With
//!
//! ```text
//! â(h, γ) = ¼·(−cos(2h − γ) + cos γ + 2h·sin γ)  =  ∫₀ʰ cos(θ − γ)·sin θ dθ
//! V_slice = |n_p|·(â(h₊, γ) + â(h₋, −γ))
//! AO      = clamp(mean over slices of V_slice, 0, 1)
//! ```
//!
//! (GTAO's `â(h₁) + â(h₂)` with `h₁ = −h₋` signed: `â(−h, γ) = â(h, −γ)`). A flat field with
//! normals `(0, 0, 1)` has `h = π/2`, `γ = 0` and `V = ½ + ½ = 1` in every slice.
//!
//! The bent normal is the cosine-weighted mean visible direction,
//! `Σ |n_p| ∫ ω(θ)·cos(θ − γ)·|sin θ| dθ` normalised, with per side (`c = cos γ_s`,
//! `s = sin γ_s`):
//!
//! ```text
//! X_s = c·sin³h/3 + s·(2/3 − cos h + cos³h/3)      (along ±d)
//! Z_s = c·(1 − cos³h)/3 + s·sin³h/3                 (along z)
//! ```

mod layout;
mod memory;
mod sweep;

use crate::error::{Error, Result};
use crate::normal_map::{unit_or, NormalMap};
use crate::scalar_map::ScalarMap;
use crate::wrap::Wrap;
use layout::{from_strips, to_strips, Strips};
use memory::zeroed;
use rayon::prelude::*;
use std::f32::consts::FRAC_PI_2;
use sweep::{SweepSpec, LANES, SENTINEL};

/// Parameters of [`horizon_ao`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorizonParams {
    /// Number of slice directions over `[0, π)`; each slice covers both of its sides
    /// (1 ..= 4096).
    pub directions: u32,
    /// Maximum horizontal distance of an occluder, texels (> 0; `f32::INFINITY` = unlimited).
    /// The default is 32, as for [`crate::raytrace::RaytraceParams`] and
    /// [`crate::combined::CombinedParams`].
    pub radius: f32,
    /// Addressing beyond the border: tiling or nothing beyond the border.
    pub wrap: Wrap,
}

impl Default for HorizonParams {
    fn default() -> Self {
        Self {
            directions: 16,
            radius: 32.0,
            wrap: Wrap::Repeat,
        }
    }
}

impl HorizonParams {
    /// Checks `1 ≤ directions ≤ 4096` and `radius > 0` (not NaN; `+∞` allowed).
    pub fn validate(&self) -> Result<()> {
        if self.directions == 0 || self.directions > 4096 {
            return Err(Error::InvalidParameter {
                name: "directions",
                value: self.directions as f64,
                reason: "must be between 1 and 4096",
            });
        }
        if self.radius.is_nan() || self.radius <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "radius",
                value: self.radius as f64,
                reason: "must be greater than zero",
            });
        }
        Ok(())
    }
}

/// Checks that the normal map matches the height field and every height is finite.
pub(crate) fn check_inputs(height: &ScalarMap, normals: &NormalMap) -> Result<()> {
    if normals.width() != height.width() {
        return Err(Error::InvalidParameter {
            name: "normals.width",
            value: normals.width() as f64,
            reason: "the normal map must have the size of the height field",
        });
    }
    if normals.height() != height.height() {
        return Err(Error::InvalidParameter {
            name: "normals.height",
            value: normals.height() as f64,
            reason: "the normal map must have the size of the height field",
        });
    }
    if let Some(&v) = height
        .data()
        .iter()
        .find(|v| !v.is_finite() || v.abs() > 1e20)
    {
        return Err(Error::InvalidParameter {
            name: "height",
            value: v as f64,
            reason: "heights must be finite (and below 1e20 in magnitude)",
        });
    }
    Ok(())
}

/// Exact-horizon AO of `height` (texel units, +height out of the surface), with the cosine term
/// taken around the (renormalised) normals of `normals`: one value in `[0, 1]` per texel,
/// 1 = unoccluded.
pub fn horizon_ao(
    height: &ScalarMap,
    normals: &NormalMap,
    params: &HorizonParams,
) -> Result<ScalarMap> {
    let (ao, _) = compute(height, normals, params, false)?;
    Ok(ao)
}

/// [`horizon_ao`] and, from the same pass, the bent normals: the cosine-weighted mean visible
/// direction of every texel (unit length, OpenGL frame).
pub fn horizon_ao_with_bent_normals(
    height: &ScalarMap,
    normals: &NormalMap,
    params: &HorizonParams,
) -> Result<(ScalarMap, NormalMap)> {
    let (ao, bent) = compute(height, normals, params, true)?;
    Ok((ao, bent.expect("bent normals were requested")))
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
    fn samples(&self) -> usize {
        self.floor.len()
    }

    /// The texel (index in the direction's layout) that sample `m ∈ 0..M` of line `c` stands
    /// for, if any.
    fn texel(&self, m: usize, c: isize) -> Option<usize> {
        let n = self.minor as isize;
        let t = m + self.warm;
        match self.wrap {
            Wrap::Repeat if (0..n).contains(&c) => {
                let r = c + self.round[t];
                Some(
                    self.strips
                        .index(m, if r >= n { r - n } else { r } as usize),
                )
            }
            Wrap::Clamp if (0..n).contains(&(c + self.round[t])) => {
                Some(self.strips.index(m, (c + self.round[t]) as usize))
            }
            _ => None,
        }
    }

    /// Fills the sweep buffers of the lines `c0 .. c0 + LANES`: `fwd` with the sentinel and
    /// then the samples from the first up to the end of the image (`t < warm + M`), `bwd` with
    /// the sentinel and then the samples from the last down to the start of the image
    /// (`t ≥ warm`), `LANES` values per sample. `first[m]` is the minor index of lane 0's texel
    /// at sample `m ∈ 0..M` when the lanes stand for `LANES` consecutive texels, `usize::MAX`
    /// otherwise (then [`Direction::texel`] tells each lane's).
    ///
    /// `heights` is in the direction's strip layout ([`layout`]). `VECTOR`: AVX-512F is
    /// enabled in the caller.
    ///
    /// Only the samples `samples.start .. samples.end` are taken: all of them for `Repeat`,
    /// for `Clamp` those where some lane stands for a texel ([`Direction::clamp_samples`]).
    #[inline(always)]
    fn fill<const VECTOR: bool>(
        &self,
        heights: &[f32],
        c0: isize,
        samples: std::ops::Range<usize>,
        fwd: &mut [f32],
        bwd: &mut [f32],
        first: &mut [usize],
    ) {
        let n = self.minor as isize;
        let lanes = LANES as isize;
        let (t_lo, t_hi) = (samples.start, samples.end);
        let (warm, major) = (self.warm, self.major);
        let strips = self.strips;
        let at = |m: usize, i: isize| heights[strips.index(m, i as usize)];
        fwd[..LANES].fill(SENTINEL);
        bwd[..LANES].fill(SENTINEL);
        let mut v = [0.0f32; LANES];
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
                v = layout::lerp_run::<VECTOR>(heights, strips, mm, i0 as usize, fr);
            } else {
                for (l, zl) in v.iter_mut().enumerate() {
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
            if t < warm + major {
                let f = t - t_lo + 1;
                fwd[f * LANES..(f + 1) * LANES].copy_from_slice(&v);
            }
            if t >= warm {
                let b = t_hi - t;
                bwd[b * LANES..(b + 1) * LANES].copy_from_slice(&v);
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
    fn clamp_samples(&self, c_a: isize, c_b: isize) -> std::ops::Range<usize> {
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

/// Line groups a task sweeps together (their dependent loads overlap).
const TOGETHER: usize = 2;

/// How many samples ahead [`process_groups`] prefetches the normals and accumulators.
const PREFETCH: usize = 16;

/// Hints that the cache line at `p` will be used soon (no effect on results; any address).
#[inline(always)]
fn prefetch(p: *const f32) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch never faults and reads nothing observable.
    unsafe {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        _mm_prefetch::<_MM_HINT_T0>(p as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Per-worker buffers of one line group.
struct Scratch {
    fwd: Vec<f32>,
    bwd: Vec<f32>,
    /// The hull records ([`sweep`]).
    hull: Vec<f32>,
    /// Outputs of the forward and the backward sweep.
    out_f: Vec<f32>,
    out_b: Vec<f32>,
    first: Vec<usize>,
}

impl Scratch {
    fn new(dir: &Direction) -> Self {
        let mut s = Self {
            fwd: Vec::new(),
            bwd: Vec::new(),
            hull: Vec::new(),
            out_f: Vec::new(),
            out_b: Vec::new(),
            first: Vec::new(),
        };
        s.fit(dir);
        s
    }

    /// Grows the buffers to what `dir` needs. Their contents are left as they are: every
    /// value is written before it is read.
    fn fit(&mut self, dir: &Direction) {
        let len = (dir.warm + dir.major + 1) * LANES;
        let out = dir.major * LANES;
        for (v, n) in [
            (&mut self.fwd, len),
            (&mut self.bwd, len),
            (&mut self.hull, sweep::HULL * len),
            (&mut self.out_f, out),
            (&mut self.out_b, out),
        ] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
        if self.first.len() < dir.major {
            self.first.resize(dir.major, 0);
        }
    }

    /// The samples of the forward or backward sweep (`len` values) and the sweep's scratch and
    /// output.
    fn sweep_buffers(&mut self, forward: bool, len: usize) -> sweep::SweepBuffers<'_> {
        let (z, out) = if forward {
            (&self.fwd, &mut self.out_f)
        } else {
            (&self.bwd, &mut self.out_b)
        };
        sweep::SweepBuffers {
            z: &z[..len],
            hull: &mut self.hull,
            out,
        }
    }
}

/// A slice shared by workers that write disjoint indices.
#[derive(Clone, Copy)]
struct Shared {
    ptr: *mut f32,
    len: usize,
}

// SAFETY: `Shared` is only used to write indices that no other worker writes (each texel belongs
// to exactly one line of a direction) while the owning buffer outlives the parallel loop.
unsafe impl Send for Shared {}
unsafe impl Sync for Shared {}

impl Shared {
    fn new(v: &mut [f32]) -> Self {
        Self {
            ptr: v.as_mut_ptr(),
            len: v.len(),
        }
    }

    /// # Safety
    /// No other thread may access index `i` during the parallel loop.
    #[inline]
    unsafe fn write(self, i: usize, v: f32) {
        assert!(i < self.len);
        *self.ptr.add(i) = v;
    }

    /// # Safety
    /// As for [`Shared::write`].
    #[inline]
    unsafe fn add(self, i: usize, v: f32) {
        assert!(i < self.len);
        *self.ptr.add(i) += v;
    }
}

/// Where the horizons of a direction go.
#[derive(Clone, Copy)]
enum Sink<'a> {
    /// The two horizon planes, side `−d` and side `+d`, in the direction's layout.
    #[cfg_attr(not(test), allow(dead_code))]
    Planes { minus: Shared, plus: Shared },
    /// The slice's visibility (and bent-normal integral), added to the layout's accumulators
    /// right away, so the horizons never travel through memory.
    Visibility {
        normals: [&'a [f32]; 3],
        acc: Shared,
        bent: Option<[Shared; 3]>,
        d: [f32; 2],
    },
}

/// Everything a task does for the groups `g0 .. g0 + count` (up to [`TOGETHER`], swept
/// together):
/// fill, sweep forwards and backwards, hand the horizons to `sink`. `VECTOR`: AVX-512F is
/// enabled in the caller.
#[inline(always)]
fn process_groups<const VECTOR: bool>(
    heights: &[f32],
    dir: &Direction,
    g0: usize,
    count: usize,
    s: &mut [Scratch; TOGETHER],
    sink: Sink,
) {
    let c0 = |p: usize| dir.c_lo + ((g0 + p) * LANES) as isize;
    let last_line = (c0(count - 1) + LANES as isize - 1).min(dir.c_lo + dir.count as isize - 1);
    let samples = dir.clamp_samples(c0(0), last_line);
    if samples.is_empty() {
        return;
    }
    // Samples per sweep (the same both ways) and outputs per sweep; output r of the forward
    // sweep is m = m_lo + r, of the backward sweep m = m_lo + outputs − 1 − r.
    let swept = samples.end.min(dir.warm + dir.major) - samples.start;
    let outputs = swept - dir.warm;
    let m_lo = samples.start;
    let len = (swept + 1) * LANES;
    for (p, s) in s[..count].iter_mut().enumerate() {
        let range = samples.clone();
        dir.fill::<VECTOR>(heights, c0(p), range, &mut s.fwd, &mut s.bwd, &mut s.first);
    }
    let spec = SweepSpec {
        step: dir.step,
        inv_dist: &dir.inv_dist,
        skip: dir.warm,
    };
    // Forward: the horizons behind (side −d). Backward: the horizons ahead (side +d).
    for forward in [true, false] {
        if count == TOGETHER {
            let groups = s.each_mut().map(|s| s.sweep_buffers(forward, len));
            sweep::sweep_many(groups, spec);
        } else {
            for s in &mut s[..count] {
                let b = s.sweep_buffers(forward, len);
                sweep::sweep(b.z, spec, b.hull, b.out);
            }
        }
    }
    for (p, s) in s[..count].iter().enumerate() {
        for r in 0..outputs {
            let m = m_lo + r;
            let (minus, plus) = (lanes_of(&s.out_f, r), lanes_of(&s.out_b, outputs - 1 - r));
            let at = Texels {
                dir,
                c0: c0(p),
                m,
                first: s.first[m],
            };
            match sink {
                Sink::Planes {
                    minus: dm,
                    plus: dp,
                } => {
                    scatter::<VECTOR>(dm, at, minus);
                    scatter::<VECTOR>(dp, at, plus);
                }
                Sink::Visibility {
                    normals,
                    acc,
                    bent,
                    d,
                } => {
                    if let Some(&f) = s.first.get(m + PREFETCH) {
                        for plane in normals {
                            prefetch_run(plane.as_ptr(), dir.strips, m + PREFETCH, f);
                        }
                        prefetch_run(acc.ptr, dir.strips, m + PREFETCH, f);
                    }
                    accumulate::<VECTOR>(at, minus, plus, normals, acc, bent, d);
                }
            }
        }
    }
}

/// The `LANES` values of sample `r` of a sample-major buffer.
#[inline(always)]
fn lanes_of(v: &[f32], r: usize) -> &[f32; LANES] {
    v[r * LANES..(r + 1) * LANES]
        .try_into()
        .expect("LANES values")
}

/// [`process_groups`] with AVX-512F enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn process_groups_avx512(
    heights: &[f32],
    dir: &Direction,
    g0: usize,
    count: usize,
    s: &mut [Scratch; TOGETHER],
    sink: Sink,
) {
    process_groups::<true>(heights, dir, g0, count, s, sink);
}

/// [`process_groups`] compiled for AVX2 and FMA (the portable code, vectorised by the
/// compiler).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn process_groups_avx2(
    heights: &[f32],
    dir: &Direction,
    g0: usize,
    count: usize,
    s: &mut [Scratch; TOGETHER],
    sink: Sink,
) {
    process_groups::<false>(heights, dir, g0, count, s, sink);
}

/// The texels of the lanes of one sample of a group.
#[derive(Clone, Copy)]
struct Texels<'a> {
    dir: &'a Direction,
    /// The group's first line.
    c0: isize,
    /// The sample's major index.
    m: usize,
    /// Lane 0's minor index when the lanes' texels are consecutive, else `usize::MAX`.
    first: usize,
}

/// Prefetches the run of `LANES` minor indices from `first` at major index `m` of the layout
/// behind `p` (nothing for `usize::MAX`).
#[inline(always)]
fn prefetch_run(p: *const f32, strips: Strips, m: usize, first: usize) {
    if first < strips.minor {
        let at = strips.index(m, first);
        prefetch(p.wrapping_add(at));
        prefetch(p.wrapping_add(at - first % LANES + strips.strip_len()));
    }
}

/// Writes the lanes' values to their texels.
#[inline(always)]
fn scatter<const VECTOR: bool>(dst: Shared, at: Texels, v: &[f32; LANES]) {
    let strips = at.dir.strips;
    if at.first != usize::MAX {
        assert!(dst.len >= strips.len() && at.first + LANES <= strips.minor);
        // SAFETY: the layout fits in `dst`; these texels are this group's (one line per
        // texel).
        unsafe { layout::write_run::<VECTOR>(dst.ptr, strips, at.m, at.first, v) };
        return;
    }
    for (l, &x) in v.iter().enumerate() {
        if let Some(t) = at.dir.texel(at.m, at.c0 + l as isize) {
            // SAFETY: as above.
            unsafe { dst.write(t, x) };
        }
    }
}

/// Adds the slice's visibility `|n_p|·(â₊ + â₋)` (and the bent-normal integral) of the lanes
/// of one sample to the accumulators.
#[inline(always)]
fn accumulate<const VECTOR: bool>(
    at: Texels,
    minus: &[f32; LANES],
    plus: &[f32; LANES],
    normals: [&[f32]; 3],
    acc: Shared,
    bent: Option<[Shared; 3]>,
    d: [f32; 2],
) {
    let strips = at.dir.strips;
    if at.first != usize::MAX {
        assert!(at.first + LANES <= strips.minor);
        assert!(normals.iter().all(|p| p.len() >= strips.len()) && acc.len >= strips.len());
        assert!(bent.is_none_or(|b| b.iter().all(|p| p.len >= strips.len())));
        let (m, first) = (at.m, at.first);
        // SAFETY: the normals are read-only and hold the layout; the accumulators hold the
        // layout and these texels are this group's alone (one line per texel).
        unsafe {
            let read = |p: &[f32]| layout::read_run::<VECTOR>(p.as_ptr(), strips, m, first);
            let (nx, ny, nz) = (read(normals[0]), read(normals[1]), read(normals[2]));
            match bent {
                None => {
                    // A plain loop (not `array::from_fn`) so the lanes stay inlined and
                    // vectorised.
                    let mut v = [0.0f32; LANES];
                    for l in 0..LANES {
                        v[l] = slice_visibility(minus[l], plus[l], nx[l], ny[l], nz[l], d);
                    }
                    layout::add_run::<VECTOR>(acc.ptr, strips, m, first, &v);
                }
                Some(b) => {
                    let mut v = [[0.0f32; LANES]; 4];
                    for l in 0..LANES {
                        let (a, [x, y, z]) =
                            slice_visibility_bent(minus[l], plus[l], nx[l], ny[l], nz[l], d);
                        (v[0][l], v[1][l], v[2][l], v[3][l]) = (a, x, y, z);
                    }
                    layout::add_run::<VECTOR>(acc.ptr, strips, m, first, &v[0]);
                    for (plane, v) in b.iter().zip(&v[1..]) {
                        layout::add_run::<VECTOR>(plane.ptr, strips, m, first, v);
                    }
                }
            }
        }
        return;
    }
    for l in 0..LANES {
        let Some(t) = at.dir.texel(at.m, at.c0 + l as isize) else {
            continue;
        };
        let (nx, ny, nz) = (normals[0][t], normals[1][t], normals[2][t]);
        // SAFETY: texel `t` is this group's alone.
        unsafe {
            match bent {
                None => acc.add(t, slice_visibility(minus[l], plus[l], nx, ny, nz, d)),
                Some(b) => {
                    let (a, xyz) = slice_visibility_bent(minus[l], plus[l], nx, ny, nz, d);
                    acc.add(t, a);
                    for (plane, v) in b.iter().zip(xyz) {
                        plane.add(t, v);
                    }
                }
            }
        }
    }
}

/// The horizon slopes of every texel for one direction: `minus` (side `−d`, from the forward
/// sweep) and `plus` (side `+d`), all three in the direction's layout (see
/// [`Direction::fill`]).
#[cfg(test)]
pub(crate) fn direction_horizons(
    heights: &[f32],
    dir: &Direction,
    minus: &mut [f32],
    plus: &mut [f32],
) {
    let sink = Sink::Planes {
        minus: Shared::new(minus),
        plus: Shared::new(plus),
    };
    run_direction(heights, dir, sink, &ScratchPool::default());
}

/// Scratch buffers kept from one direction to the next: allocating them per task would fault
/// fresh pages in, and free them, for every direction.
type ScratchPool = std::sync::Mutex<Vec<[Scratch; TOGETHER]>>;

/// A worker's scratch, taken from the pool and given back when the worker is done.
struct PooledScratch<'a> {
    scratch: Option<[Scratch; TOGETHER]>,
    pool: &'a ScratchPool,
}

impl<'a> PooledScratch<'a> {
    fn take(pool: &'a ScratchPool, dir: &Direction) -> Self {
        let taken = pool.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let scratch = match taken {
            Some(mut s) => {
                s.iter_mut().for_each(|s| s.fit(dir));
                s
            }
            None => std::array::from_fn(|_| Scratch::new(dir)),
        };
        Self {
            scratch: Some(scratch),
            pool,
        }
    }
}

impl Drop for PooledScratch<'_> {
    fn drop(&mut self) {
        if let Some(s) = self.scratch.take() {
            self.pool.lock().unwrap_or_else(|p| p.into_inner()).push(s);
        }
    }
}

/// Sweeps every line of `dir` over `heights` (in the direction's layout), in parallel, and
/// hands the horizons to `sink`.
fn run_direction(heights: &[f32], dir: &Direction, sink: Sink, pool: &ScratchPool) {
    let groups = dir.count.div_ceil(LANES);
    #[cfg(target_arch = "x86_64")]
    let (avx512, avx2) = (
        std::arch::is_x86_feature_detected!("avx512f"),
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma"),
    );
    (0..groups.div_ceil(TOGETHER))
        .into_par_iter()
        .for_each_init(
            || PooledScratch::take(pool, dir),
            |pooled, task| {
                let s = pooled.scratch.as_mut().expect("taken until dropped");
                let g0 = TOGETHER * task;
                let count = (groups - g0).min(TOGETHER);
                #[cfg(target_arch = "x86_64")]
                {
                    if avx512 {
                        // SAFETY: AVX-512F is available.
                        unsafe { process_groups_avx512(heights, dir, g0, count, s, sink) };
                        return;
                    }
                    if avx2 {
                        // SAFETY: AVX2 and FMA are available.
                        unsafe { process_groups_avx2(heights, dir, g0, count, s, sink) };
                        return;
                    }
                }
                process_groups::<false>(heights, dir, g0, count, s, sink);
            },
        );
}

/// The accumulators and inputs of one layout (the image, or its transpose).
struct Layout {
    heights: Vec<f32>,
    normals: [Vec<f32>; 3],
    acc: Vec<f32>,
    bent: Option<[Vec<f32>; 3]>,
}

impl Layout {
    /// The heights and the unit normals (renormalised on the way, `(0, 0, 1)` where a normal
    /// has no direction) in the layout of steep or `shallow` directions, and zeroed
    /// accumulators.
    fn new(height: &ScalarMap, normals: &NormalMap, shallow: bool, bent: bool) -> Self {
        let (w, h) = (height.width(), height.height());
        let ((heights, normals), (acc, bent)) = rayon::join(
            || {
                rayon::join(
                    || layout::plane_to_strips(height.data(), w, h, shallow, 0.0),
                    || {
                        let planes = [normals.x(), normals.y(), normals.z()];
                        to_strips(planes, w, h, shallow, [0.0, 0.0, 1.0], unit_normals)
                    },
                )
            },
            || {
                let n = Strips::of_image(w, h, shallow).len();
                (zeroed(n), bent.then(|| [zeroed(n), zeroed(n), zeroed(n)]))
            },
        );
        Self {
            heights,
            normals,
            acc,
            bent,
        }
    }
}

/// A run of `LANES` normals (`[x, y, z]` planes) scaled to unit length in place, `(0, 0, 1)`
/// where one has no direction (as [`NormalMap::normalized`]).
#[inline(always)]
fn unit_normals([x, y, z]: &mut [[f32; LANES]; 3]) {
    // A plain loop, so it vectorises.
    for l in 0..LANES {
        [x[l], y[l], z[l]] = unit_or([x[l], y[l], z[l]], UP);
    }
}

/// The normal of a flat surface.
const UP: [f32; 3] = [0.0, 0.0, 1.0];

fn compute(
    height: &ScalarMap,
    normals: &NormalMap,
    params: &HorizonParams,
    bent: bool,
) -> Result<(ScalarMap, Option<NormalMap>)> {
    params.validate()?;
    check_inputs(height, normals)?;
    let (w, h) = (height.width(), height.height());
    let dirs: Vec<Direction> = (0..params.directions)
        .map(|k| Direction::new(k, params.directions, w, h, params.wrap, params.radius))
        .collect();
    // Steep directions run in the image's layout, shallow ones in the transpose.
    let (mut image, mut transposed) = rayon::join(
        || {
            dirs.iter()
                .any(|d| d.steep)
                .then(|| Layout::new(height, normals, false, bent))
        },
        || {
            dirs.iter()
                .any(|d| !d.steep)
                .then(|| Layout::new(height, normals, true, bent))
        },
    );
    let pool = ScratchPool::default();
    for dir in &dirs {
        let l = if dir.steep {
            image.as_mut().expect("steep layout")
        } else {
            transposed.as_mut().expect("shallow layout")
        };
        let Layout {
            heights,
            normals,
            acc,
            bent,
        } = l;
        let sink = Sink::Visibility {
            normals: [&normals[0], &normals[1], &normals[2]],
            acc: Shared::new(acc),
            bent: bent
                .as_mut()
                .map(|[x, y, z]| [x, y, z].map(|p| Shared::new(p))),
            d: dir.d,
        };
        run_direction(heights, dir, sink, &pool);
    }
    drop(pool);
    let layouts: Vec<(&Layout, bool)> = [(&image, false), (&transposed, true)]
        .into_iter()
        .filter_map(|(l, shallow)| l.as_ref().map(|l| (l, shallow)))
        .collect();
    let plane = |f: &dyn Fn(&Layout) -> &[f32]| -> Vec<(&[f32], bool)> {
        layouts
            .iter()
            .map(|&(l, shallow)| (f(l), shallow))
            .collect()
    };
    let inv = 1.0 / params.directions as f32;
    let acc = plane(&|l| &l.acc);
    let ao = from_strips(&acc, w, h, |a| (a * inv).clamp(0.0, 1.0));
    let ao = ScalarMap::from_vec(w, h, ao)?;
    if !bent {
        return Ok((ao, None));
    }
    let [mut bx, mut by, mut bz] = [0, 1, 2].map(|c| {
        let parts = plane(&|l| &l.bent.as_ref().expect("bent normals were requested")[c]);
        from_strips(&parts, w, h, |v| v)
    });
    // Where no direction is visible at all, the bent normal is the texel's own normal.
    for i in 0..w * h {
        let b = unit_or([bx[i], by[i], bz[i]], [0.0; 3]);
        [bx[i], by[i], bz[i]] = if b == [0.0; 3] {
            unit_or(normals.get(i % w, i / w), UP)
        } else {
            b
        };
    }
    Ok((ao, Some(NormalMap::from_planes(w, h, bx, by, bz)?)))
}

/// `atan x` for `|x| ≤ 1`: Abramowitz & Stegun 4.4.49, `|error| ≤ 2·10⁻⁸` (plus f32 rounding).
#[inline(always)]
#[allow(clippy::excessive_precision)] // the coefficients as published
fn atan_unit(x: f32) -> f32 {
    // Horner's rule with fused multiply-adds (one rounding per step; native on x86-64 with
    // FMA, i.e. every CPU the vector paths run on, and on ARMv8).
    let x2 = x * x;
    let p = 0.0028662257f32.mul_add(x2, -0.0161657367);
    let p = p.mul_add(x2, 0.0429096138);
    let p = p.mul_add(x2, -0.0752896400);
    let p = p.mul_add(x2, 0.1065626393);
    let p = p.mul_add(x2, -0.1420889944);
    let p = p.mul_add(x2, 0.1999355085);
    let p = p.mul_add(x2, -0.3333314528);
    let p = p.mul_add(x2, 1.0);
    x * p
}

/// `atan2(y, x)` for `x ≥ 0` (0 when both are 0), with one division:
/// `atan(min/max)`, reflected about `π/4` when `|y| > x`.
#[inline(always)]
fn fast_atan2_right(y: f32, x: f32) -> f32 {
    let a = y.abs();
    let big = a > x;
    let (num, den) = if big { (x, a) } else { (a, x) };
    let r = if den > 0.0 { num / den } else { 0.0 };
    let p = atan_unit(r);
    let p = if big { FRAC_PI_2 - p } else { p };
    p.copysign(y)
}

/// The slice quantities of one texel: `|n_p|`, `cos γ`, `sin γ`, `γ`.
#[inline(always)]
fn project(nx: f32, ny: f32, nz: f32, d: [f32; 2]) -> (f32, f32, f32, f32) {
    let nd = nx * d[0] + ny * d[1];
    let nzc = nz.max(0.0);
    let np2 = nd * nd + nzc * nzc;
    let ok = np2 > 1e-24;
    let np = np2.sqrt();
    let inv = if ok { 1.0 / np } else { 0.0 };
    let cg = if ok { nzc * inv } else { 1.0 };
    let sg = nd * inv;
    let gamma = if ok { fast_atan2_right(nd, nzc) } else { 0.0 };
    (np, cg, sg, gamma)
}

/// One side of a slice: the horizon slope `t`, and `γ_s` with its cosine and sine. Returns
/// `(â, sin h, cos h)` for the clamped horizon angle `h`.
///
/// One division serves both `1/(1 + t²)` and, for `|t| > 1`, the `1/|t|` of the arctangent.
#[inline(always)]
fn side(t: f32, cg: f32, sg: f32, g: f32) -> (f32, f32, f32) {
    let hmax = g + FRAC_PI_2;
    let t2 = t * t;
    let a = t.abs();
    let big = a > 1.0;
    let den = 1.0 + t2;
    // big: r = 1/(|t|·(1 + t²)), q = r·|t|, 1/|t| = r·(1 + t²); else r = q = 1/(1 + t²).
    let r = 1.0 / if big { a * den } else { den };
    let q = if big { r * a } else { r };
    let p = atan_unit(if big { r * den } else { a });
    let atan_t = if big { FRAC_PI_2 - p } else { p }.copysign(t);
    let h_free = FRAC_PI_2 - atan_t;
    let clamped = h_free > hmax;
    let h = if clamped { hmax } else { h_free };
    // Zenith angle h: sin h = 1/√(1+t²), cos h = t/√(1+t²).
    let cos_2h_g = (t2 - 1.0) * q * cg + 2.0 * t * q * sg;
    let cos_2h_g = if clamped { -cg } else { cos_2h_g };
    let a = 0.25 * (-cos_2h_g + cg + 2.0 * h * sg);
    let sh_free = q.sqrt();
    let sh = if clamped { cg } else { sh_free };
    let ch = if clamped { -sg } else { t * sh_free };
    (a, sh, ch)
}

/// One slice's visibility `|n_p|·(â₊ + â₋)` of a texel with unit normal `(nx, ny, nz)` and
/// horizon slopes `minus` (side `−d`) and `plus` (side `+d`).
#[inline(always)]
fn slice_visibility(minus: f32, plus: f32, nx: f32, ny: f32, nz: f32, d: [f32; 2]) -> f32 {
    let (np, cg, sg, g) = project(nx, ny, nz, d);
    let (ap, _, _) = side(plus, cg, sg, g);
    let (am, _, _) = side(minus, cg, -sg, -g);
    np * (ap + am)
}

/// [`slice_visibility`] and the slice's share of the bent-normal integral (x, y, z).
#[inline(always)]
fn slice_visibility_bent(
    minus: f32,
    plus: f32,
    nx: f32,
    ny: f32,
    nz: f32,
    d: [f32; 2],
) -> (f32, [f32; 3]) {
    const THIRD: f32 = 1.0 / 3.0;
    let xz = |sh: f32, ch: f32, c: f32, s: f32| {
        let sh3 = sh * sh * sh;
        let ch3 = ch * ch * ch;
        (
            (c * sh3 + s * (2.0 - 3.0 * ch + ch3)) * THIRD,
            (c * (1.0 - ch3) + s * sh3) * THIRD,
        )
    };
    let (np, cg, sg, g) = project(nx, ny, nz, d);
    let (ap, shp, chp) = side(plus, cg, sg, g);
    let (am, shm, chm) = side(minus, cg, -sg, -g);
    let (xp, zp) = xz(shp, chp, cg, sg);
    let (xm, zm) = xz(shm, chm, cg, -sg);
    let x = np * (xp - xm);
    (np * (ap + am), [x * d[0], x * d[1], np * (zp + zm)])
}

#[cfg(test)]
mod tests;
