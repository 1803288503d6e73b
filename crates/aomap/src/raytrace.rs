//! Ray-traced reference AO of a height field (see `docs/horizon.md`).
//!
//! Every texel shoots `rays` cosine-weighted rays around its unit normal and counts the
//! fraction that escape. The directions are a jittered `a × b` grid (`a = ⌊√rays⌋`,
//! `b = ⌈rays/a⌉`, the first `rays` cells) in the unit square, mapped to the hemisphere with
//! Malley's method (uniform on the disk, lifted to the hemisphere: `r = √u`, `φ = 2πv`,
//! `ω = (r cos φ, r sin φ, √(1 − u))`), rotated about the normal by a random angle per texel.
//! The random numbers are a SplitMix64 stream seeded from `seed` and the texel index, so the
//! result is deterministic and independent of the thread count.
//!
//! A ray starts `1e-3` texel above the texel's height and is marched with a step of at most
//! half a texel of horizontal travel, up to a horizontal distance of `radius` texels (the radius
//! of [`crate::horizon`] is horizontal too); it is occluded at the
//! first step where it is below the bilinear height field ([`crate::sample::sample_scalar`]).
//! With [`Wrap::Repeat`] the field tiles; with [`Wrap::Clamp`] a ray that leaves the image
//! rectangle `[−½, w − ½] × [−½, h − ½]` escapes (nothing beyond the border occludes, as in
//! [`crate::horizon`]). A ray that is not descending escapes as soon as it is above every
//! texel within its reach (the bound of `LocalTops`), since no later step can then be below
//! the field.
//!
//! ## How it is computed
//! None of the following changes a ray's answer; each only spares work:
//!
//! * A step above the highest texel that a bilinear sample starting in its tile of 8² texels
//!   can read is not sampled, and a ray that passes over a tile that high skips straight to its
//!   last step over the tile (`last_step_above`: the points of a ray are monotonic along
//!   each axis, so the steps between are over the tile and above its bound too).
//! * The texel indices through the wrap mode are tabled per axis (`AxisTexels`) rather than
//!   computed with a Euclidean remainder at every step.
//! * Each row is compiled for the CPU's [`crate::simd`] level, so that rounding a coordinate
//!   down is one instruction instead of a call: the arithmetic is the same, so the result is.
//! * The rays of a texel are set up in batches of `RAY_BATCH`, one array per quantity (the
//!   jitter, the direction, the march's length, step and step count), so that the divisions
//!   and square roots of the setup run eight at a time; then they are marched one by one.
//!   The random numbers are drawn in the same order, and each value is computed by the same
//!   operations.
//!
//! ## Unlimited radius
//! `radius = +∞` means no limit, within a bound that keeps every ray finite. The march is the
//! one of a finite radius (the same steps), with the horizontal reach set to [`unlimited_reach`]:
//!
//! * A ray that is not descending and is above the highest texel escapes (as for any radius):
//!   the bilinear field never exceeds its highest texel, so nothing can occlude it after that.
//!   (The bound within reach is that texel when the reach spans the image.)
//! * [`Wrap::Clamp`]: the reach is the diagonal of the image rectangle plus one texel, farther
//!   than any ray can travel inside it, so every ray either is occluded or leaves the image
//!   first: the result is the one of any radius at least that long, exactly.
//! * [`Wrap::Repeat`]: the reach is `max(w, h)·√2`, at least one full period along the ray's
//!   major axis in every direction (the reach of [`crate::horizon`]'s unlimited radius, whose
//!   lines are one period long). A ray that rises (or falls) fast enough to clear the field's
//!   height range within it — above the highest texel, or below the lowest and so occluded —
//!   gets the exact unlimited answer. Only a *grazing* ray, whose height changes by less than
//!   the field's relief over that travel, is cut there and counts as escaping, as at the end
//!   of a finite radius: a level ray below the highest texel of a tiling field would otherwise
//!   never end.
//!
//! Slow by design: it is the ground truth the horizon method is tested against.

use crate::error::{Error, Result};
use crate::horizon::check_inputs;
use crate::normal_map::NormalMap;
use crate::sample::{blend, Footprint};
use crate::scalar_map::ScalarMap;
use crate::simd::{Isa, Kernel, Vector};
use crate::wrap::Wrap;
use rayon::prelude::*;

/// Parameters of [`raytrace_ao`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RaytraceParams {
    /// Rays per texel (≥ 1).
    pub rays: u32,
    /// Horizontal reach of a ray, texels (> 0; `f32::INFINITY` = unlimited, see
    /// [the module docs](self#unlimited-radius)).
    pub radius: f32,
    /// Seed of the random jitter and rotations.
    pub seed: u64,
}

impl Default for RaytraceParams {
    fn default() -> Self {
        Self {
            rays: 256,
            radius: 32.0,
            seed: 0,
        }
    }
}

impl RaytraceParams {
    /// Checks `rays ≥ 1` and `radius > 0` (not NaN; `+∞` allowed).
    pub fn validate(&self) -> Result<()> {
        if self.rays == 0 {
            return Err(Error::InvalidParameter {
                name: "rays",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        if self.radius == f32::INFINITY {
            return Ok(());
        }
        crate::error::require_positive("radius", self.radius as f64)
    }
}

/// The horizontal reach, texels, that stands for `radius = +∞` on a `width × height` field
/// (see [the module docs](self#unlimited-radius)): `√(w² + h²) + 1` for [`Wrap::Clamp`],
/// `max(w, h)·√2` for [`Wrap::Repeat`].
pub fn unlimited_reach(width: usize, height: usize, wrap: Wrap) -> f32 {
    let (w, h) = (width as f32, height as f32);
    match wrap {
        Wrap::Clamp => w.hypot(h) + 1.0,
        Wrap::Repeat => w.max(h) * std::f32::consts::SQRT_2,
    }
}

/// SplitMix64 (Steele, Lea & Flood, "Fast Splittable Pseudorandom Number Generators", 2014).
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    fn next_f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 * (1.0 / (1u64 << 24) as f32)
    }
}

/// An orthonormal basis `(t, b)` completing the unit vector `n` (Duff et al., "Building an
/// Orthonormal Basis, Revisited", JCGT 2017).
fn basis(n: [f32; 3]) -> ([f32; 3], [f32; 3]) {
    let sign = 1.0f32.copysign(n[2]);
    let a = -1.0 / (sign + n[2]);
    let b = n[0] * n[1] * a;
    (
        [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]],
        [b, sign + n[1] * n[1] * a, -n[1]],
    )
}

/// Ray-traced AO of `height` around the normals of `normals`: the fraction of unoccluded
/// cosine-weighted rays per texel, in `[0, 1]`. Rays leave the image as the normals'
/// [`NormalMap::wrap`] says: they re-enter across the opposite border (`Repeat`) or escape
/// (`Clamp`).
pub fn raytrace_ao(
    height: &ScalarMap,
    normals: &NormalMap,
    params: &RaytraceParams,
) -> Result<ScalarMap> {
    params.validate()?;
    check_inputs(height, normals)?;
    let (w, h) = (height.width(), height.height());
    let unit = normals.normalized();
    let wrap = normals.wrap();
    let reach = if params.radius.is_finite() {
        params.radius
    } else {
        unlimited_reach(w, h, wrap)
    };
    let field = Field {
        height,
        tops: LocalTops::new(height, reach, wrap),
        cols: AxisTexels::new(w, reach, wrap),
        rows: AxisTexels::new(h, reach, wrap),
        reach,
        wrap,
    };
    let cols = (params.rays as f64).sqrt().floor().max(1.0) as u32;
    let rows = params.rays.div_ceil(cols);
    let isa = Isa::current();
    let mut out = vec![0.0f32; w * h];
    let rows_done = crate::progress::Counter::new(h);
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        // A cancelled computation skips the rows it has not started.
        if rows_done.cancelled() {
            return;
        }
        isa.run(TraceRow {
            field: &field,
            unit: &unit,
            params,
            grid: (cols, rows),
            y,
            row,
        });
        rows_done.add(1);
    });
    if rows_done.cancelled() {
        return Err(Error::Cancelled);
    }
    ScalarMap::from_vec(w, h, out)
}

/// What every ray of a map reads: the height field, its bounds, the texel indices along both
/// axes, the reach and the wrap mode.
struct Field<'a> {
    height: &'a ScalarMap,
    tops: LocalTops,
    cols: AxisTexels,
    rows: AxisTexels,
    reach: f32,
    wrap: Wrap,
}

/// One row of texels, every ray of each, compiled for the level it runs at (the same
/// arithmetic at every level, so the same result: the level changes only which instructions
/// round down a coordinate, and `⌊x⌋` is exact).
struct TraceRow<'a> {
    field: &'a Field<'a>,
    unit: &'a NormalMap,
    params: &'a RaytraceParams,
    /// The jitter grid, columns × rows.
    grid: (u32, u32),
    y: usize,
    row: &'a mut [f32],
}

impl Kernel for TraceRow<'_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        let TraceRow {
            field,
            unit,
            params,
            grid: (cols, rows),
            y,
            row,
        } = self;
        let (w, height) = (field.height.width(), field.height);
        for (x, o) in row.iter_mut().enumerate() {
            let idx = (y * w + x) as u64;
            let mut rng = SplitMix(params.seed ^ idx.wrapping_mul(0xD6E8_FEB8_6659_FD93));
            rng.next_u64();
            let n = unit.get(x, y);
            let (t, b) = basis(n);
            let rot = rng.next_f32() * std::f32::consts::TAU;
            let origin = [x as f32, y as f32, height.get(x, y) + 1e-3];
            let top = field.tops.at(x, y);
            let mut free = 0usize;
            // The rays in batches, each set up in arrays (so that those loops vectorise), then
            // marched one after the other. `(cu, cv)` is ray `r`'s cell of the jitter grid,
            // `(r mod cols, r div cols)`.
            let (mut cu, mut cv) = (0u32, 0u32);
            let mut r0 = 0u32;
            while r0 < params.rays {
                let count = (params.rays - r0).min(RAY_BATCH as u32) as usize;
                let mut uv = [[0.0f32; 2]; RAY_BATCH];
                // The stream's numbers in order: the jitter of u, then of v, ray after ray.
                for c in &mut uv[..count] {
                    *c = [cu as f32 + rng.next_f32(), cv as f32 + rng.next_f32()];
                    cu += 1;
                    if cu == cols {
                        (cu, cv) = (0, cv + 1);
                    }
                }
                let (mut rad, mut phi, mut lz) =
                    ([0.0f32; RAY_BATCH], [0.0; RAY_BATCH], [0.0; RAY_BATCH]);
                for i in 0..count {
                    let u = uv[i][0] / cols as f32;
                    let v = uv[i][1] / rows as f32;
                    rad[i] = u.sqrt();
                    phi[i] = std::f32::consts::TAU * v + rot;
                    lz[i] = (1.0 - u).max(0.0).sqrt();
                }
                let mut cos_sin = [[0.0f32; 2]; RAY_BATCH];
                for (cs, &p) in cos_sin[..count].iter_mut().zip(&phi) {
                    *cs = [p.cos(), p.sin()];
                }
                let mut marches = [Ray::default(); RAY_BATCH];
                for i in 0..count {
                    let (l0, l1, l2) = (rad[i] * cos_sin[i][0], rad[i] * cos_sin[i][1], lz[i]);
                    // World direction (OpenGL frame), then image steps: +col = +x, +row = −y.
                    let wd = [
                        l0 * t[0] + l1 * b[0] + l2 * n[0],
                        l0 * t[1] + l1 * b[1] + l2 * n[1],
                        l0 * t[2] + l1 * b[2] + l2 * n[2],
                    ];
                    marches[i] = Ray::new([wd[0], -wd[1], wd[2]], field.reach);
                }
                free += marches[..count]
                    .iter()
                    .filter(|ray| !march(field, origin, ray, top))
                    .count();
                r0 += count as u32;
            }
            *o = free as f32 / params.rays as f32;
        }
    }
}

/// Rays of a texel set up at once (see [`TraceRow`]).
const RAY_BATCH: usize = 64;

/// What [`march`] needs of one ray, computed for all the rays of a texel before any is
/// marched (so that those loops vectorise): its direction (per unit length), the length along
/// it that covers the horizontal reach, its step (half a texel of horizontal travel, at most
/// that length), the number of steps, and the steps per texel of travel along each axis (`+∞`
/// along an axis the ray does not move on).
#[derive(Debug, Clone, Copy, Default)]
struct Ray {
    dir: [f32; 3],
    length: f32,
    step: f32,
    steps: u32,
    per_texel: [f32; 2],
}

impl Ray {
    #[inline(always)]
    fn new(dir: [f32; 3], reach: f32) -> Self {
        let horiz = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt().max(1e-6);
        let length = reach / horiz;
        let step = (0.5 / horiz).min(length);
        Self {
            dir,
            length,
            step,
            steps: (length / step).ceil() as u32,
            per_texel: [1.0 / (step * dir[0].abs()), 1.0 / (step * dir[1].abs())],
        }
    }
}

/// The texel index of each whole coordinate a ray from the image can reach along one axis of
/// `n` texels, through the wrap mode ([`Wrap::index`]), tabled: every step of every ray looks
/// up four, and `Repeat`'s Euclidean remainder is an integer division. The table spans the
/// image and `⌈reach⌉ + 4` texels on each side (a ray travels at most `reach` from its
/// texel, and a bilinear sample reads one texel beyond the one it starts in), at most
/// `4n + 64`; an index beyond it, which only a reach longer than that meets, is computed.
struct AxisTexels {
    /// The coordinate of entry 0.
    first: isize,
    table: Vec<u32>,
    n: usize,
    wrap: Wrap,
}

impl AxisTexels {
    fn new(n: usize, reach: f32, wrap: Wrap) -> Self {
        // `as` saturates a reach too long for the integer (or infinite) at its largest.
        let margin = (reach.ceil() as usize)
            .saturating_add(4)
            .min(n.saturating_mul(4).saturating_add(64));
        let first = -(margin as isize);
        let table = (first..(n + margin) as isize)
            .map(|i| wrap.index(i, n) as u32)
            .collect();
        Self {
            first,
            table,
            n,
            wrap,
        }
    }

    /// [`Wrap::index`] of `i`.
    #[inline(always)]
    fn get(&self, i: isize) -> usize {
        match self.table.get(i.wrapping_sub(self.first) as usize) {
            Some(&t) => t as usize,
            None => self.wrap.index(i, self.n),
        }
    }
}

/// Texels a side of a tile of [`LocalTops`].
const TOP_TILE: usize = 8;

/// For every tile of [`TOP_TILE`]² texels, an upper bound of the height field over every texel
/// that a ray from the tile can sample: the largest texel within `⌈reach⌉ + 2` texels of the
/// tile on each axis (across the borders with [`Wrap::Repeat`]), raised by a margin for the
/// rounding of the bilinear blend and capped at the field's highest texel. A ray travels at
/// most `reach` horizontally and a bilinear sample reads the texels one step around it, so no
/// sample a ray from the tile takes exceeds the bound, and a rising ray above it can never be occluded:
/// [`march`] stops there with the answer it would reach by marching on. The bound is the
/// whole field's highest texel for a reach as wide as the image. It changes no result, only
/// how soon the rays that escape stop (each tile's maximum, then the maximum over the tiles in
/// reach).
struct LocalTops {
    tiles_x: usize,
    tops: Vec<f32>,
    /// Per tile, the largest texel a bilinear sample whose footprint starts in it reads (the
    /// tile and the next column and row), with the same margin: a step above it cannot be
    /// occluded, and [`march`] does not sample the field there.
    cells: Vec<f32>,
}

impl LocalTops {
    fn new(height: &ScalarMap, reach: f32, wrap: Wrap) -> Self {
        let (w, h) = (height.width(), height.height());
        let (tiles_x, tiles_y) = (w.div_ceil(TOP_TILE), h.div_ceil(TOP_TILE));
        let data = height.data();
        // Each tile's own maximum (NaN texels never occlude and are left out).
        let own: Vec<f32> = (0..tiles_x * tiles_y)
            .into_par_iter()
            .map(|t| {
                let (tx, ty) = (t % tiles_x, t / tiles_x);
                let mut m = f32::NEG_INFINITY;
                for y in ty * TOP_TILE..((ty + 1) * TOP_TILE).min(h) {
                    for &v in
                        &data[y * w + tx * TOP_TILE..(y * w + (tx + 1) * TOP_TILE).min(y * w + w)]
                    {
                        m = m.max(v);
                    }
                }
                m
            })
            .collect();
        // The tiles each tile's rays reach, per axis.
        let margin = if reach.is_finite() {
            reach.ceil() as usize + 2
        } else {
            usize::MAX
        };
        let near = |tiles: usize, n: usize| -> Vec<Vec<usize>> {
            (0..tiles)
                .map(|t| {
                    let (first, last) = (t * TOP_TILE, ((t + 1) * TOP_TILE).min(n) - 1);
                    if margin >= n {
                        return (0..tiles).collect();
                    }
                    let texels: Vec<usize> = match wrap {
                        Wrap::Clamp => {
                            (first.saturating_sub(margin)..=(last + margin).min(n - 1)).collect()
                        }
                        Wrap::Repeat => (first + n - margin..=last + n + margin)
                            .map(|i| i % n)
                            .collect(),
                    };
                    let mut out: Vec<usize> = texels.into_iter().map(|i| i / TOP_TILE).collect();
                    out.sort_unstable();
                    out.dedup();
                    out
                })
                .collect()
        };
        let (near_x, near_y) = (near(tiles_x, w), near(tiles_y, h));
        // A bilinear blend can round a few units in the last place above its largest texel, so
        // each bound stands that much higher (2⁻²⁰ of the field's largest magnitude), and never
        // above the field's highest texel, the bound the march had before: where a ray stops
        // early it can have no occluded step left, and nowhere does it stop later.
        let (lo, hi) = height.min_max();
        let slack = lo.abs().max(hi.abs()) * (1.0 / (1u32 << 20) as f32);
        let tops = (0..tiles_x * tiles_y)
            .into_par_iter()
            .map(|t| {
                let (tx, ty) = (t % tiles_x, t / tiles_x);
                let mut m = f32::NEG_INFINITY;
                for &j in &near_y[ty] {
                    for &i in &near_x[tx] {
                        m = m.max(own[j * tiles_x + i]);
                    }
                }
                (m + slack).min(hi)
            })
            .collect();
        let cells = (0..tiles_x * tiles_y)
            .into_par_iter()
            .map(|t| {
                let (tx, ty) = (t % tiles_x, t / tiles_x);
                let mut m = f32::NEG_INFINITY;
                for y in ty * TOP_TILE..=(ty + 1) * TOP_TILE {
                    let y = wrap.index(y as isize, h);
                    for x in tx * TOP_TILE..=(tx + 1) * TOP_TILE {
                        m = m.max(data[y * w + wrap.index(x as isize, w)]);
                    }
                }
                m + slack
            })
            .collect();
        Self {
            tiles_x,
            tops,
            cells,
        }
    }

    /// The bound of a bilinear sample whose footprint starts at texel `(x0, y0)`.
    #[inline]
    fn cell(&self, x0: usize, y0: usize) -> f32 {
        self.cells[(y0 / TOP_TILE) * self.tiles_x + x0 / TOP_TILE]
    }

    /// The bound for rays from texel `(x, y)`.
    fn at(&self, x: usize, y: usize) -> f32 {
        self.tops[(y / TOP_TILE) * self.tiles_x + x / TOP_TILE]
    }
}

/// [`march`] along `dir` (per unit length), set up here: the tests' entry point.
#[cfg(test)]
fn occluded(field: &Field, origin: [f32; 3], dir: [f32; 3], top: f32) -> bool {
    march(field, origin, &Ray::new(dir, field.reach), top)
}

/// Marches one ray from `origin` (column, row, height) along `ray.dir`, up to the horizontal
/// distance `field.reach` (finite), and tells whether it is occluded. `top` bounds every height
/// the ray can sample (`bounds.at`, for the ray's origin): a rising ray above it escapes. A
/// step above the bound of its own tile (`bounds.cell`) is not occluded, without a bilinear
/// sample.
#[inline(always)]
fn march(field: &Field, origin: [f32; 3], ray: &Ray, top: f32) -> bool {
    let Field {
        height,
        tops: bounds,
        cols,
        rows,
        wrap,
        ..
    } = field;
    let Ray {
        dir,
        length,
        step,
        steps,
        per_texel,
    } = *ray;
    let (w, h) = (height.width() as f32, height.height() as f32);
    // The point of step `k` (the same arithmetic at every use, so the same point).
    let point = |k: u32| {
        let s = (k as f32 * step).min(length);
        [
            origin[0] + s * dir[0],
            origin[1] + s * dir[1],
            origin[2] + s * dir[2],
        ]
    };
    let mut k = 1;
    while k <= steps {
        let p = point(k);
        if dir[2] >= 0.0 && p[2] > top {
            return false;
        }
        if *wrap == Wrap::Clamp && (p[0] < -0.5 || p[0] > w - 0.5 || p[1] < -0.5 || p[1] > h - 0.5)
        {
            return false;
        }
        // The footprint's first texel gives the tile's bound; the other three are looked up
        // only for the steps below it, the blend's (most steps stop at the bound).
        let (fu, fv) = (p[0].floor(), p[1].floor());
        let (iu, iv) = (fu as isize, fv as isize);
        let (x0, y0) = (cols.get(iu), rows.get(iv));
        let bound = bounds.cell(x0, y0);
        if p[2] > bound {
            k = last_step_above(LastStepAbove {
                k,
                steps,
                p,
                floor: (iu, iv),
                texel: (x0, y0),
                size: (height.width(), height.height()),
                dir,
                per_texel,
                bound,
                point: &point,
            }) + 1;
            continue;
        }
        // The sample of `sample_scalar(height, p[0], p[1], wrap)`, from the indices found.
        let f = Footprint {
            x0,
            x1: cols.get(iu + 1),
            y0,
            y1: rows.get(iv + 1),
            tx: p[0] - fu,
            ty: p[1] - fv,
        };
        if p[2] < blend(height.data(), height.width(), &f) {
            return true;
        }
        k += 1;
    }
    false
}

/// Where [`march`] stands: step `k` of `steps`, at point `p`, is above the bound `bound` of
/// its tile (its footprint's first texel `texel`, found from the unwrapped `floor`).
struct LastStepAbove<'a, F: Fn(u32) -> [f32; 3]> {
    k: u32,
    steps: u32,
    p: [f32; 3],
    floor: (isize, isize),
    texel: (usize, usize),
    size: (usize, usize),
    dir: [f32; 3],
    per_texel: [f32; 2],
    bound: f32,
    point: &'a F,
}

/// The last step `k' ≥ k` up to which every step's footprint starts in the same tile and is
/// above its bound, found without visiting the steps between: a ray that passes over a tile
/// high above it is not sampled there, and the march moves on to the step after `k'`.
///
/// Along the ray every coordinate of the points is monotonic in the step (`s = k·step` and
/// `origin + s·d` are rounded monotonic functions), so if step `k'` starts its footprint in
/// the tile and is above the bound, so does and is every step between `k` and `k'`. None of
/// them would have ended the march: none is occluded, a rising ray that would have escaped
/// above `top` at one of them escapes at the step after `k'` too (higher still), and a
/// clamped ray that would have left the image leaves it there too (farther out). The march's
/// answer is therefore unchanged. `k'` is estimated from the distance to the tile's far side
/// (the steps per texel of travel) and checked at its own point; where the check fails the
/// estimate moves back a step, twice at most, then `k` is returned (no skip).
#[inline(always)]
fn last_step_above<F: Fn(u32) -> [f32; 3]>(a: LastStepAbove<F>) -> u32 {
    // The unwrapped floor coordinates whose texels lie in the tile, per axis: the tile's texels
    // from `texel` on towards either side (within the image), shifted to `floor`.
    let range = |floor: isize, texel: usize, n: usize| {
        let first = texel - texel % TOP_TILE;
        let end = (first + TOP_TILE).min(n);
        (
            floor - (texel - first) as isize,
            floor + (end - 1 - texel) as isize,
        )
    };
    let rx = range(a.floor.0, a.texel.0, a.size.0);
    let ry = range(a.floor.1, a.texel.1, a.size.1);
    // Steps until the far side along one axis: from the point to the first coordinate beyond
    // the range (moving up) or to its first (moving down), at `per_texel` steps a texel; no
    // limit along an axis the ray does not move on.
    let ahead = |p: f32, d: f32, (lo, hi): (isize, isize), per: f32| -> u32 {
        if d == 0.0 {
            return u32::MAX;
        }
        let dist = if d > 0.0 {
            (hi + 1) as f32 - p
        } else {
            p - lo as f32
        };
        (dist * per) as u32
    };
    let skip = ahead(a.p[0], a.dir[0], rx, a.per_texel[0]).min(ahead(
        a.p[1],
        a.dir[1],
        ry,
        a.per_texel[1],
    ));
    let mut last = a.k.saturating_add(skip).min(a.steps);
    for _ in 0..3 {
        if last <= a.k {
            break;
        }
        let q = (a.point)(last);
        let (qu, qv) = (q[0].floor() as isize, q[1].floor() as isize);
        if (rx.0..=rx.1).contains(&qu) && (ry.0..=ry.1).contains(&qv) {
            return if q[2] > a.bound { last } else { a.k };
        }
        last -= 1;
    }
    a.k
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sample::sample_scalar;

    #[test]
    fn basis_is_orthonormal() {
        for n in [
            [0.0, 0.0, 1.0],
            [0.6, 0.0, 0.8],
            [0.0, 0.0, -1.0],
            [0.48, -0.6, 0.64],
        ] {
            let (t, b) = basis(n);
            let dot = |a: [f32; 3], c: [f32; 3]| a[0] * c[0] + a[1] * c[1] + a[2] * c[2];
            assert!(dot(t, n).abs() < 1e-6 && dot(b, n).abs() < 1e-6 && dot(t, b).abs() < 1e-6);
            assert!((dot(t, t) - 1.0).abs() < 1e-6 && (dot(b, b) - 1.0).abs() < 1e-6);
        }
    }

    /// A small field of bumps and a pit, with normals tilted both ways (some rays descend).
    fn bumpy(w: usize, h: usize) -> (ScalarMap, NormalMap) {
        let height = ScalarMap::from_fn(w, h, |x, y| {
            let (x, y) = (x as f32, y as f32);
            3.0 * (x * 0.9).sin() * (y * 0.7).cos()
                - if (x - 5.0).abs() + (y - 4.0).abs() < 2.5 {
                    4.0
                } else {
                    0.0
                }
        })
        .unwrap();
        let normals = NormalMap::from_fn(w, h, |x, y| {
            [0.4 * (x as f32).sin(), -0.3 * (y as f32).cos(), 1.0]
        })
        .unwrap();
        (height, normals)
    }

    #[test]
    fn unlimited_radius_is_the_longest_reach() {
        let (w, h) = (13, 10);
        let (height, normals) = bumpy(w, h);
        let run = |radius: f32, wrap: Wrap| {
            let p = RaytraceParams {
                rays: 64,
                radius,
                seed: 7,
            };
            raytrace_ao(&height, &normals.clone().with_wrap(wrap), &p).unwrap()
        };
        for wrap in [Wrap::Clamp, Wrap::Repeat] {
            let unlimited = run(f32::INFINITY, wrap);
            assert!(unlimited.data().iter().all(|v| (0.0..=1.0).contains(v)));
            // The same march as the finite reach that stands for it.
            assert_eq!(unlimited, run(unlimited_reach(w, h, wrap), wrap), "{wrap}");
            // Farther than any ray travels inside a clamped image: the same, exactly.
            if wrap == Wrap::Clamp {
                for far in [100.0, 1.0e4] {
                    assert_eq!(unlimited, run(far, wrap), "clamp, radius {far}");
                }
            }
            // Longer reaches only darken (more occluders), and a short one is lighter.
            let short = run(2.0, wrap);
            assert!(short.mean() > unlimited.mean(), "{wrap}");
            assert!(short.mean() < 1.0 && unlimited.mean() > 0.0);
        }
    }

    /// The march of [`occluded`] with the whole field's highest texel as the bound: what the
    /// ray tracer computed before the bounds within reach.
    fn occluded_naive(h: &ScalarMap, o: [f32; 3], d: [f32; 3], reach: f32, wrap: Wrap) -> bool {
        let horiz = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-6);
        let length = reach / horiz;
        let step = (0.5 / horiz).min(length);
        let top = h.min_max().1;
        let (w, hh) = (h.width() as f32, h.height() as f32);
        for k in 1..=(length / step).ceil() as u32 {
            let s = (k as f32 * step).min(length);
            let p = [o[0] + s * d[0], o[1] + s * d[1], o[2] + s * d[2]];
            if d[2] >= 0.0 && p[2] > top {
                return false;
            }
            if wrap == Wrap::Clamp
                && (p[0] < -0.5 || p[0] > w - 0.5 || p[1] < -0.5 || p[1] > hh - 0.5)
            {
                return false;
            }
            if p[2] < sample_scalar(h, p[0], p[1], wrap) {
                return true;
            }
        }
        false
    }

    #[test]
    fn bounds_within_reach_change_no_ray() {
        // A field with one tall spike far from most texels (the global top), relief elsewhere
        // (smooth, or blocks of texels whose heights jump, so that neighbouring tiles have
        // very different bounds), sizes that are and are not whole tiles, and rays in every
        // direction from every texel.
        for (w, h, blocks) in [(80, 64, false), (67, 45, false), (61, 38, true)] {
            let height = ScalarMap::from_fn(w, h, |x, y| {
                let (xf, yf) = (x as f32, y as f32);
                let spike = if (x, y) == (w - 3, h - 2) { 40.0 } else { 0.0 };
                let relief = if blocks {
                    // Terraces of 5² texels (across the tiles' edges) from 0 to 6 high, and a
                    // little noise on each texel.
                    let terrace = ((x / 5) * 7919 + (y / 5) * 104_729) % 13;
                    let noise = (x * 31 + y * 17) % 7;
                    terrace as f32 * 0.5 + noise as f32 * 0.02
                } else {
                    2.0 * (xf * 0.31).sin() * (yf * 0.23).cos()
                };
                relief + spike
            })
            .unwrap();
            for wrap in [Wrap::Clamp, Wrap::Repeat] {
                for reach in [3.0, 9.5, 20.0, unlimited_reach(w, h, wrap)] {
                    let field = Field {
                        height: &height,
                        tops: LocalTops::new(&height, reach, wrap),
                        cols: AxisTexels::new(w, reach, wrap),
                        rows: AxisTexels::new(h, reach, wrap),
                        reach,
                        wrap,
                    };
                    let global = height.min_max().1;
                    let (mut differ, mut tighter) = (0, 0);
                    for y in (0..h).step_by(3) {
                        for x in (0..w).step_by(2) {
                            let top = field.tops.at(x, y);
                            assert!(top <= global, "{wrap} {reach}: {top} above {global}");
                            tighter += usize::from(top < global);
                            let origin = [x as f32, y as f32, height.get(x, y) + 1e-3];
                            // Rays all around at four elevations, rising and descending, and
                            // along the axes (no travel on one of them) and next to them.
                            let around = (0..24).map(|k| {
                                let a = k as f32 * 0.2618 + 0.1;
                                let e = [0.05f32, 0.3, 0.7, -0.1][k % 4];
                                (a.cos(), a.sin(), e)
                            });
                            let axes = [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)]
                                .into_iter()
                                .chain([(1.0, 1e-7), (-1e-7, 1.0), (0.6, -0.8)])
                                .flat_map(|(a, b)| [0.2, -0.5, 0.995].map(|e| (a, b, e)));
                            for (a, b, e) in around.chain(axes) {
                                let r = (1.0 - e * e).sqrt() / f32::hypot(a, b);
                                let dir = [a * r, b * r, e];
                                let fast = occluded(&field, origin, dir, top);
                                differ += usize::from(
                                    fast != occluded_naive(&height, origin, dir, reach, wrap),
                                );
                            }
                        }
                    }
                    assert_eq!(differ, 0, "{w}x{h} {wrap} reach {reach}");
                    // The short reaches do tighten the bound (the test would prove nothing
                    // otherwise); the unlimited one is the global top.
                    if reach < 10.0 {
                        assert!(tighter > 0, "{w}x{h} {wrap} reach {reach}");
                    }
                }
            }
        }
    }

    /// The tracer as its definition reads, one ray after the other, each set up and marched
    /// on its own with [`occluded_naive`] (no bounds, no skip, no tables, no batches).
    fn raytrace_naive(height: &ScalarMap, normals: &NormalMap, p: &RaytraceParams) -> Vec<u32> {
        let (w, h) = (height.width(), height.height());
        let unit = normals.normalized();
        let wrap = normals.wrap();
        let reach = if p.radius.is_finite() {
            p.radius
        } else {
            unlimited_reach(w, h, wrap)
        };
        let cols = (p.rays as f64).sqrt().floor().max(1.0) as u32;
        let rows = p.rays.div_ceil(cols);
        let mut out = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let idx = (y * w + x) as u64;
                let mut rng = SplitMix(p.seed ^ idx.wrapping_mul(0xD6E8_FEB8_6659_FD93));
                rng.next_u64();
                let n = unit.get(x, y);
                let (t, b) = basis(n);
                let rot = rng.next_f32() * std::f32::consts::TAU;
                let origin = [x as f32, y as f32, height.get(x, y) + 1e-3];
                let mut free = 0u32;
                for r in 0..p.rays {
                    let u = ((r % cols) as f32 + rng.next_f32()) / cols as f32;
                    let v = ((r / cols) as f32 + rng.next_f32()) / rows as f32;
                    let rad = u.sqrt();
                    let phi = std::f32::consts::TAU * v + rot;
                    let (l0, l1, l2) =
                        (rad * phi.cos(), rad * phi.sin(), (1.0 - u).max(0.0).sqrt());
                    let wd: [f32; 3] = std::array::from_fn(|i| l0 * t[i] + l1 * b[i] + l2 * n[i]);
                    let dir = [wd[0], -wd[1], wd[2]];
                    free += u32::from(!occluded_naive(height, origin, dir, reach, wrap));
                }
                out.push((free as f32 / p.rays as f32).to_bits());
            }
        }
        out
    }

    #[test]
    fn the_tracer_is_its_definition_bit_for_bit() {
        // Ray counts below, at and across the batches, and grids of one column or several.
        let (height, normals) = bumpy(19, 12);
        for wrap in [Wrap::Clamp, Wrap::Repeat] {
            let normals = normals.clone().with_wrap(wrap);
            for radius in [4.5, f32::INFINITY] {
                for rays in [
                    1,
                    3,
                    RAY_BATCH as u32,
                    RAY_BATCH as u32 + 6,
                    2 * RAY_BATCH as u32 + 11,
                ] {
                    let p = RaytraceParams {
                        rays,
                        radius,
                        seed: 5,
                    };
                    let fast = raytrace_ao(&height, &normals, &p).unwrap();
                    let fast: Vec<u32> = fast.data().iter().map(|v| v.to_bits()).collect();
                    assert!(
                        fast == raytrace_naive(&height, &normals, &p),
                        "{wrap} {radius} {rays}"
                    );
                }
            }
        }
    }

    #[test]
    fn tabled_indices_are_the_wrap_modes() {
        for wrap in [Wrap::Clamp, Wrap::Repeat] {
            for n in [1, 5, 64] {
                for reach in [0.5, 3.2, 40.0, 1.0e30, f32::INFINITY] {
                    let axis = AxisTexels::new(n, reach, wrap);
                    // Inside the table, and beyond it on both sides.
                    for i in -700..700 {
                        assert_eq!(axis.get(i), wrap.index(i, n), "{wrap} n={n} {reach} i={i}");
                    }
                    for i in [isize::MIN, isize::MIN + 1, isize::MAX - 1, isize::MAX] {
                        assert_eq!(axis.get(i), wrap.index(i, n), "{wrap} n={n} {reach} i={i}");
                    }
                    assert!(axis.table.len() <= 9 * n + 128);
                }
            }
        }
    }

    #[test]
    fn every_simd_level_traces_the_same_rays() {
        use crate::simd::{with_level, SimdLevel};
        let (height, normals) = bumpy(21, 14);
        for wrap in [Wrap::Clamp, Wrap::Repeat] {
            for radius in [2.5, 9.0, f32::INFINITY] {
                let p = RaytraceParams {
                    rays: 24,
                    radius,
                    seed: 11,
                };
                let normals = normals.clone().with_wrap(wrap);
                let run = || {
                    let ao = raytrace_ao(&height, &normals, &p).unwrap();
                    ao.data().iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                };
                let scalar = with_level(SimdLevel::Scalar, run);
                // Not all unoccluded or all occluded: the rays do meet the field.
                assert!(scalar.iter().any(|&b| f32::from_bits(b) < 1.0));
                assert!(scalar.iter().any(|&b| f32::from_bits(b) > 0.0));
                for level in SimdLevel::ALL {
                    if !level.is_supported() {
                        println!("{level}: not supported by this CPU, skipped");
                        continue;
                    }
                    assert!(with_level(level, run) == scalar, "{level} {wrap} {radius}");
                }
            }
        }
    }

    #[test]
    fn radius_must_be_positive_and_not_nan() {
        let p = |radius| RaytraceParams {
            radius,
            ..Default::default()
        };
        assert!(p(f32::INFINITY).validate().is_ok());
        assert!(p(0.5).validate().is_ok());
        for bad in [0.0, -1.0, f32::NAN, f32::NEG_INFINITY] {
            assert!(p(bad).validate().is_err(), "{bad}");
        }
    }

    #[test]
    fn rays_are_cosine_distributed() {
        // Mean of cos θ under a cosine-weighted distribution is 2/3.
        let m = ScalarMap::filled(1, 1, 0.0).unwrap();
        let n = NormalMap::flat(1, 1).unwrap();
        let _ = raytrace_ao(&m, &n, &RaytraceParams::default()).unwrap();
        let (cols, rows) = (16u32, 16u32);
        let mut rng = SplitMix(3);
        let mut sum = 0.0f64;
        for r in 0..256 {
            let u = ((r % cols) as f32 + rng.next_f32()) / cols as f32;
            sum += (1.0 - u).sqrt() as f64;
        }
        let _ = rows;
        assert!((sum / 256.0 - 2.0 / 3.0).abs() < 2e-3);
    }
}
