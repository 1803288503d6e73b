//! Synthetic, tileable height fields with exact ground truth.
//!
//! Each generator returns a [`ScalarMap`] of heights **in texel units** (a height of 10 means ten
//! texel widths above the zero level), periodic over the image in both directions so the
//! texture tiles without a seam. They are deterministic: the same size, parameters and seed give
//! bit-identical maps on every platform (a small self-contained `splitmix64` hash drives all
//! randomness).
//!
//! Their use is testing and evaluation: [`normals_from_height`] (the core's) turns a height field into the normal map a baker
//! would produce, and every method that works from normals (AO, height integration) can then be
//! compared against the known heights.
//!
//! Lengths and heights in the parameter structs are given **for a 512 × 512 image** and scale
//! with the shorter side of the requested image, so a material has the same look and the same
//! slopes at any resolution. Feature counts across the image are rounded to integers (that is
//! what makes the fields periodic); cells are then stretched slightly to fill the image exactly.
//! Defaults keep most slopes below 60° and reliefs between a few and a few tens of texels at
//! 512², like a real material texture.

pub use aomap::normals::normals_from_height;
use aomap::ScalarMap;
use rayon::prelude::*;
use std::f32::consts::PI;
use std::fmt;
use std::str::FromStr;

/// The reference size the parameter lengths are expressed at.
const REFERENCE: f32 = 512.0;

/// The family of a synthetic material.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Running-bond bricks with bevelled edges and recessed grout ([`BrickParams`]).
    Bricks,
    /// Rounded cobbles on a periodic Voronoi diagram ([`CobbleParams`]).
    Cobbles,
    /// Crossing V- and U-shaped scratches on a plate ([`ScratchParams`]).
    Scratches,
    /// Raised panels with rows of rivets along their borders ([`RivetParams`]).
    Rivets,
    /// Fractal (fBm) rock from periodic gradient noise, partly ridged ([`RockParams`]).
    Rock,
    /// Plain over-under weave of rounded threads ([`WeaveParams`]).
    Weave,
}

impl Kind {
    /// Every kind, in a fixed order.
    pub const ALL: [Kind; 6] = [
        Kind::Bricks,
        Kind::Cobbles,
        Kind::Scratches,
        Kind::Rivets,
        Kind::Rock,
        Kind::Weave,
    ];

    /// The lowercase name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Bricks => "bricks",
            Kind::Cobbles => "cobbles",
            Kind::Scratches => "scratches",
            Kind::Rivets => "rivets",
            Kind::Rock => "rock",
            Kind::Weave => "weave",
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Kind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.to_ascii_lowercase();
        Kind::ALL
            .into_iter()
            .find(|k| k.name() == lower)
            .ok_or_else(|| {
                let names: Vec<_> = Kind::ALL.iter().map(|k| k.name()).collect();
                format!(
                    "unknown synthetic kind '{s}' (expected one of {})",
                    names.join(", ")
                )
            })
    }
}

/// Generates `kind` with its default parameters at `width × height` (both ≥ 1) from `seed`.
///
/// Panics if `width` or `height` is zero.
pub fn generate(kind: Kind, width: usize, height: usize, seed: u64) -> ScalarMap {
    match kind {
        Kind::Bricks => BrickParams::default().generate(width, height, seed),
        Kind::Cobbles => CobbleParams::default().generate(width, height, seed),
        Kind::Scratches => ScratchParams::default().generate(width, height, seed),
        Kind::Rivets => RivetParams::default().generate(width, height, seed),
        Kind::Rock => RockParams::default().generate(width, height, seed),
        Kind::Weave => WeaveParams::default().generate(width, height, seed),
    }
}

// ---------------------------------------------------------------------------------------------
// Randomness and shared shapes.

/// The `splitmix64` finaliser (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A hash of a lattice point and a seed, for per-cell random values.
#[inline]
fn hash3(a: i64, b: i64, seed: u64) -> u64 {
    mix64(
        seed.wrapping_add(0x9e37_79b9_7f4a_7c15)
            ^ mix64((a as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ (b as u64).rotate_left(32)),
    )
}

/// A uniform value in `[0, 1)` from the top 24 bits of a hash.
#[inline]
fn unit(h: u64) -> f32 {
    (h >> 40) as f32 / (1u64 << 24) as f32
}

/// A sequential `splitmix64` generator for drawing a handful of feature parameters.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        mix64(self.0)
    }
    fn next_f32(&mut self) -> f32 {
        unit(self.next_u64())
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }
}

/// `3t² − 2t³` on `t` clamped to `[0, 1]`: slope 1.5 at its steepest.
#[inline]
fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Periodic 2-D gradient noise (Perlin's, with the quintic fade) on a lattice of `px × py` cells
/// wrapped onto a torus; `(x, y)` are lattice coordinates. Values lie in about `[−0.7, 0.7]`.
fn gradient_noise(x: f32, y: f32, px: i64, py: i64, seed: u64) -> f32 {
    let (xf, yf) = (x.floor(), y.floor());
    let (fx, fy) = (x - xf, y - yf);
    let (ix, iy) = (xf as i64, yf as i64);
    let corner = |dx: i64, dy: i64| {
        let h = hash3((ix + dx).rem_euclid(px), (iy + dy).rem_euclid(py), seed);
        let a = unit(h) * 2.0 * PI;
        let (gx, gy) = (a.cos(), a.sin());
        gx * (fx - dx as f32) + gy * (fy - dy as f32)
    };
    let fade = |t: f32| t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
    let (u, v) = (fade(fx), fade(fy));
    let a = corner(0, 0) + u * (corner(1, 0) - corner(0, 0));
    let b = corner(0, 1) + u * (corner(1, 1) - corner(0, 1));
    a + v * (b - a)
}

/// Signed distance from `(x, y)` to a rectangle centred at the origin with half sizes `(hx, hy)`
/// and corners rounded with radius `r`: negative inside.
#[inline]
fn rounded_box(x: f32, y: f32, hx: f32, hy: f32, r: f32) -> f32 {
    let r = r.min(hx).min(hy).max(0.0);
    let qx = x.abs() - (hx - r);
    let qy = y.abs() - (hy - r);
    let outside = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt();
    outside + qx.max(qy).min(0.0) - r
}

/// Scale of a 512²-reference length at this size: the shorter side over 512.
fn scale_of(width: usize, height: usize) -> f32 {
    width.min(height) as f32 / REFERENCE
}

/// Number of cells of `size` texels across `extent` texels: at least 1.
fn cells(extent: usize, size: f32) -> usize {
    ((extent as f32 / size.max(1e-6)).round() as usize).max(1)
}

/// Evaluates `f(column, row)` for every texel, rows in parallel.
fn render(width: usize, height: usize, f: impl Fn(usize, usize) -> f32 + Sync) -> ScalarMap {
    assert!(
        width > 0 && height > 0,
        "synthetic maps need a non-empty size"
    );
    let mut data = vec![0.0f32; width * height];
    data.par_chunks_mut(width)
        .enumerate()
        .for_each(|(row, out)| {
            for (x, v) in out.iter_mut().enumerate() {
                *v = f(x, row);
            }
        });
    ScalarMap::from_vec(width, height, data).expect("size checked above")
}

/// Fine periodic roughness: a two-octave gradient noise of amplitude ≈ `amp` texels, on cells of
/// about `cell` texels.
fn roughness(
    width: usize,
    height: usize,
    cell: f32,
    seed: u64,
) -> impl Fn(usize, usize) -> f32 + Sync {
    let nx = cells(width, cell) as i64;
    let ny = cells(height, cell) as i64;
    let (sx, sy) = (nx as f32 / width as f32, ny as f32 / height as f32);
    move |x, row| {
        let (u, v) = ((x as f32 + 0.5) * sx, (row as f32 + 0.5) * sy);
        gradient_noise(u, v, nx, ny, seed)
            + 0.5 * gradient_noise(2.0 * u, 2.0 * v, 2 * nx, 2 * ny, seed ^ 1)
    }
}

// ---------------------------------------------------------------------------------------------
// (1) Bricks.

/// Running-bond bricks: every other course is offset by half a brick. Each brick is a rounded
/// rectangle whose edge falls to the grout over a smooth bevel (`smoothstep`, steepest slope
/// `1.5 · depth / bevel`); bricks vary slightly in height and tilt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrickParams {
    /// Brick length along x, grout included (texels at 512²).
    pub brick_width: f32,
    /// Course height along rows, grout included (texels at 512²).
    pub brick_height: f32,
    /// Width of the grout joints (texels at 512²).
    pub mortar: f32,
    /// Width of the bevel from the brick face down to the grout (texels at 512²).
    pub bevel: f32,
    /// Height of a brick face above the grout (texels at 512²).
    pub depth: f32,
    /// Random per-brick height offset, ± this much (texels at 512²).
    pub height_jitter: f32,
    /// Random per-brick tilt, ± this slope in x and in y.
    pub tilt_jitter: f32,
    /// Amplitude of the surface roughness (texels at 512²).
    pub roughness: f32,
}

impl Default for BrickParams {
    fn default() -> Self {
        Self {
            brick_width: 100.0,
            brick_height: 50.0,
            mortar: 6.0,
            bevel: 8.0,
            depth: 6.0,
            height_jitter: 1.0,
            tilt_jitter: 0.01,
            roughness: 0.3,
        }
    }
}

impl BrickParams {
    /// Generates the brick wall at `width × height` from `seed`.
    pub fn generate(&self, width: usize, height: usize, seed: u64) -> ScalarMap {
        let s = scale_of(width, height);
        let cols = cells(width, self.brick_width * s);
        let mut rows = cells(height, self.brick_height * s);
        if rows > 1 && rows % 2 == 1 {
            rows += 1; // an even number of courses keeps the running bond across the seam
        }
        let (bw, bh) = (width as f32 / cols as f32, height as f32 / rows as f32);
        let (mortar, bevel, depth) = (self.mortar * s, self.bevel * s, self.depth * s);
        let (hj, tj, rough_amp) = (self.height_jitter * s, self.tilt_jitter, self.roughness * s);
        let rough = roughness(width, height, 6.0 * s, seed ^ 0x5eed);
        render(width, height, |x, row| {
            let (px, py) = (x as f32 + 0.5, row as f32 + 0.5);
            let course = (py / bh).floor();
            let offset = if (course as i64).rem_euclid(2) == 1 {
                0.5 * bw
            } else {
                0.0
            };
            let bx = ((px - offset) / bw).floor();
            let (lx, ly) = (px - offset - (bx + 0.5) * bw, py - (course + 0.5) * bh);
            let id_x = (bx as i64).rem_euclid(cols as i64);
            let id_y = (course as i64).rem_euclid(rows as i64);
            let hsh = hash3(id_x, id_y, seed);
            let inside = -rounded_box(
                lx,
                ly,
                0.5 * (bw - mortar),
                0.5 * (bh - mortar),
                0.5 * bevel,
            );
            let top = depth
                + hj * (2.0 * unit(hsh) - 1.0)
                + tj * (2.0 * unit(mix64(hsh ^ 1)) - 1.0) * lx
                + tj * (2.0 * unit(mix64(hsh ^ 2)) - 1.0) * ly;
            let face = top * smoothstep(inside / bevel.max(1e-6));
            face + rough_amp * rough(x, row)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// (2) Cobbles.

/// Cobbles on a periodic Voronoi diagram: one jittered site per grid cell, the cells wrapped onto
/// a torus. With `d` the exact distance to the cell's border (the nearest bisector), a stone is
/// `H · (1 − (1 − t)²)`, `t = min((d − gap/2) / rounding, 1)`: a dome of steepest slope
/// `2H / rounding` with a flat crown, separated from its neighbours by a gap at height 0. `d` is
/// taken as a smooth minimum over the bisectors (softness `rounding / 4`), which rounds the
/// ridges a plain minimum would leave along the cell's medial axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CobbleParams {
    /// Mean distance between stone centres (texels at 512²).
    pub cell: f32,
    /// How far sites move from the cell centres, as a fraction of the cell (0 = square grid).
    pub jitter: f32,
    /// Width of the gap between stones (texels at 512²).
    pub gap: f32,
    /// Height of a stone's crown above the gap (texels at 512²).
    pub dome_height: f32,
    /// Distance from the stone's edge over which it rises to its crown (texels at 512²).
    pub rounding: f32,
    /// Random per-stone height variation, as a fraction of `dome_height`.
    pub height_jitter: f32,
    /// Amplitude of the surface roughness (texels at 512²).
    pub roughness: f32,
}

impl Default for CobbleParams {
    fn default() -> Self {
        Self {
            cell: 64.0,
            jitter: 0.8,
            gap: 4.0,
            dome_height: 10.0,
            rounding: 24.0,
            height_jitter: 0.25,
            roughness: 0.5,
        }
    }
}

impl CobbleParams {
    /// Generates the cobbles at `width × height` from `seed`.
    pub fn generate(&self, width: usize, height: usize, seed: u64) -> ScalarMap {
        let s = scale_of(width, height);
        let (nx, ny) = (
            cells(width, self.cell * s) as i64,
            cells(height, self.cell * s) as i64,
        );
        let (cw, ch) = (width as f32 / nx as f32, height as f32 / ny as f32);
        let jitter = self.jitter.clamp(0.0, 1.0);
        let site = |i: i64, j: i64| {
            let hsh = hash3(i.rem_euclid(nx), j.rem_euclid(ny), seed);
            let jx = jitter * (unit(hsh) - 0.5);
            let jy = jitter * (unit(mix64(hsh ^ 7)) - 0.5);
            ((i as f32 + 0.5 + jx) * cw, (j as f32 + 0.5 + jy) * ch, hsh)
        };
        let (half_gap, rounding) = (0.5 * self.gap * s, (self.rounding * s).max(1e-6));
        let dome = self.dome_height * s;
        let soft = 0.25 * rounding;
        let hj = self.height_jitter;
        let rough_amp = self.roughness * s;
        let rough = roughness(width, height, 8.0 * s, seed ^ 0xc0b);
        render(width, height, |x, row| {
            let (px, py) = (x as f32 + 0.5, row as f32 + 0.5);
            let (ci, cj) = ((px / cw).floor() as i64, (py / ch).floor() as i64);
            // Nearest site among the 3×3 neighbouring cells (sites stay inside their cells).
            let mut best = (f32::INFINITY, 0.0, 0.0, 0u64);
            for dj in -1..=1 {
                for di in -1..=1 {
                    let (sx, sy, hsh) = site(ci + di, cj + dj);
                    let d2 = (sx - px).powi(2) + (sy - py).powi(2);
                    if d2 < best.0 {
                        best = (d2, sx, sy, hsh);
                    }
                }
            }
            let (_, ax, ay, hsh) = best;
            // Distance to the nearest bisector, over a 5×5 neighbourhood, as a smooth minimum
            // `−k·ln Σ exp(−d/k)` so the crown is rounded rather than a faceted pyramid.
            let mut sum = 0.0f32;
            for dj in -2..=2 {
                for di in -2..=2 {
                    let (bx, by, _) = site(ci + di, cj + dj);
                    let (ex, ey) = (ax - bx, ay - by);
                    let len = (ex * ex + ey * ey).sqrt();
                    if len < 1e-6 {
                        continue;
                    }
                    let (mx, my) = (0.5 * (ax + bx), 0.5 * (ay + by));
                    let d = ((px - mx) * ex + (py - my) * ey) / len;
                    sum += (-(d / soft).min(80.0)).exp();
                }
            }
            let edge = -soft * sum.ln();
            let t = ((edge - half_gap) / rounding).clamp(0.0, 1.0);
            let stone = dome * (1.0 + hj * (2.0 * unit(mix64(hsh ^ 3)) - 1.0));
            stone * (1.0 - (1.0 - t) * (1.0 - t)) + rough_amp * rough(x, row)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// (3) Scratches.

/// Crossing straight grooves on a plate. A groove follows a closed line on the torus,
/// `a·x/W + b·row/H ≡ c (mod 1)` with coprime integers `(a, b)`, which tiles by construction;
/// its profile across is a V (`depth · (1 − d/w)`) or a U (`depth · (1 − (d/w)²)`) of half width
/// `w`, its depth fades in and out along it so grooves start and end. Grooves combine by taking
/// the deepest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScratchParams {
    /// Number of grooves.
    pub count: usize,
    /// Number of distinct directions they follow.
    pub directions: usize,
    /// Smallest and largest groove half width (texels at 512²).
    pub half_width: (f32, f32),
    /// Groove depth as a fraction of its half width (≤ 1 keeps V walls under 45°).
    pub depth_ratio: (f32, f32),
    /// Amplitude of the brushed texture of the plate (texels at 512²).
    pub brushing: f32,
}

impl Default for ScratchParams {
    fn default() -> Self {
        Self {
            count: 14,
            directions: 3,
            half_width: (2.0, 7.0),
            depth_ratio: (0.3, 0.8),
            brushing: 0.15,
        }
    }
}

/// Coprime direction vectors `(a, b)` a groove can follow.
const DIRECTIONS: [(i64, i64); 12] = [
    (1, 0),
    (0, 1),
    (1, 1),
    (1, -1),
    (2, 1),
    (1, 2),
    (2, -1),
    (1, -2),
    (3, 1),
    (1, 3),
    (3, -1),
    (1, -3),
];

struct Groove {
    a: f32,
    b: f32,
    c: f32,
    inv_grad: f32,
    half_width: f32,
    depth: f32,
    v_shaped: bool,
    fade_freq: f32,
    fade_phase: f32,
}

impl ScratchParams {
    /// Generates the scratched plate at `width × height` from `seed`.
    pub fn generate(&self, width: usize, height: usize, seed: u64) -> ScalarMap {
        let s = scale_of(width, height);
        let (wf, hf) = (width as f32, height as f32);
        let mut rng = SplitMix(seed ^ 0x5c7a_7c4e);
        let ndir = self.directions.clamp(1, DIRECTIONS.len());
        let mut dirs = DIRECTIONS.to_vec();
        for i in 0..ndir {
            let j = i + (rng.next_u64() % (dirs.len() - i) as u64) as usize;
            dirs.swap(i, j);
        }
        let grooves: Vec<Groove> = (0..self.count)
            .map(|_| {
                let (a, b) = dirs[(rng.next_u64() % ndir as u64) as usize];
                let (a, b) = (a as f32, b as f32);
                let grad = ((a / wf).powi(2) + (b / hf).powi(2)).sqrt();
                let half_width = rng.range(self.half_width.0, self.half_width.1) * s;
                let v_shaped = rng.next_f32() < 0.5;
                let ratio = rng.range(self.depth_ratio.0, self.depth_ratio.1);
                // A U of the same depth is twice as steep at its rim: keep it as steep as the V.
                let depth = half_width * ratio * if v_shaped { 1.0 } else { 0.5 };
                Groove {
                    a,
                    b,
                    c: rng.next_f32(),
                    inv_grad: 1.0 / grad,
                    half_width: half_width.max(1e-6),
                    depth,
                    v_shaped,
                    fade_freq: (1 + rng.next_u64() % 3) as f32,
                    fade_phase: rng.next_f32(),
                }
            })
            .collect();
        let brush = self.brushing * s;
        let (bx, by) = (
            cells(width, 128.0 * s) as i64,
            cells(height, 4.0 * s) as i64,
        );
        render(width, height, |x, row| {
            let (u, v) = ((x as f32 + 0.5) / wf, (row as f32 + 0.5) / hf);
            let mut h = brush * gradient_noise(u * bx as f32, v * by as f32, bx, by, seed);
            let mut deepest = 0.0f32;
            for g in &grooves {
                let phase = g.a * u + g.b * v - g.c;
                let d = (phase - phase.round()).abs() * g.inv_grad / g.half_width;
                if d >= 1.0 {
                    continue;
                }
                let along = -g.b * u + g.a * v;
                let fade = smoothstep(
                    ((2.0 * PI * (g.fade_freq * along + g.fade_phase)).sin() + 0.3) / 0.6,
                );
                let profile = if g.v_shaped { 1.0 - d } else { 1.0 - d * d };
                deepest = deepest.max(g.depth * fade * profile);
            }
            h -= deepest;
            h
        })
    }
}

// ---------------------------------------------------------------------------------------------
// (4) Rivets.

/// Riveted plates: a grid of raised panels (rounded rectangles with a smooth bevel down to the
/// seams) with a row of rivets along each panel border. A rivet is a spherical cap of base radius
/// `r` and height `hc` (sphere radius `R = (r² + hc²) / 2hc`, steepest slope `r / (R − hc)`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RivetParams {
    /// Panel size (texels at 512²).
    pub panel: f32,
    /// Height of a panel above the seams (texels at 512²).
    pub panel_height: f32,
    /// Width of the bevel from a panel down to the seam (texels at 512²).
    pub bevel: f32,
    /// Distance of the rivet rows from the panel border (texels at 512²).
    pub inset: f32,
    /// Distance between rivets along a row (texels at 512²).
    pub spacing: f32,
    /// Rivet base radius (texels at 512²).
    pub radius: f32,
    /// Rivet height (texels at 512²); at most `radius`.
    pub rivet_height: f32,
    /// Amplitude of the plate's surface roughness (texels at 512²).
    pub roughness: f32,
}

impl Default for RivetParams {
    fn default() -> Self {
        Self {
            panel: 256.0,
            panel_height: 3.0,
            bevel: 8.0,
            inset: 20.0,
            spacing: 40.0,
            radius: 8.0,
            rivet_height: 4.0,
            roughness: 0.1,
        }
    }
}

impl RivetParams {
    /// Generates the riveted plates at `width × height` from `seed`.
    pub fn generate(&self, width: usize, height: usize, seed: u64) -> ScalarMap {
        let s = scale_of(width, height);
        let (nx, ny) = (cells(width, self.panel * s), cells(height, self.panel * s));
        let (pw, ph) = (width as f32 / nx as f32, height as f32 / ny as f32);
        let (bevel, panel_h) = ((self.bevel * s).max(1e-6), self.panel_height * s);
        let r = (self.radius * s).max(1e-6);
        let hc = (self.rivet_height * s).clamp(1e-6, r);
        let big_r = (r * r + hc * hc) / (2.0 * hc);
        let inset_x = (self.inset * s).min(0.5 * pw);
        let inset_y = (self.inset * s).min(0.5 * ph);
        // Rivet positions along the panel's local x and y (centred coordinates).
        let positions = |extent: f32, inset: f32| -> Vec<f32> {
            let span = extent - 2.0 * inset;
            let n = ((span / (self.spacing * s).max(1e-6)).round() as usize).max(1);
            (0..=n)
                .map(|i| -0.5 * extent + inset + span * i as f32 / n as f32)
                .collect()
        };
        let (xs, ys) = (positions(pw, inset_x), positions(ph, inset_y));
        let rough_amp = self.roughness * s;
        let rough = roughness(width, height, 10.0 * s, seed ^ 0x71e7);
        render(width, height, |x, row| {
            let (px, py) = (x as f32 + 0.5, row as f32 + 0.5);
            let (lx, ly) = (
                px - ((px / pw).floor() + 0.5) * pw,
                py - ((py / ph).floor() + 0.5) * ph,
            );
            let inside = -rounded_box(lx, ly, 0.5 * pw, 0.5 * ph, 1.5 * bevel);
            let mut h = panel_h * smoothstep(inside / bevel);
            // Nearest rivet: on the two vertical rows (x = ±(pw/2 − inset)) or the two horizontal
            // ones (row = ±(ph/2 − inset)).
            let nearest = |v: f32, list: &[f32]| {
                list.iter()
                    .map(|&c| (v - c).abs())
                    .fold(f32::INFINITY, f32::min)
            };
            let ex = (lx.abs() - (0.5 * pw - inset_x)).abs();
            let ey = (ly.abs() - (0.5 * ph - inset_y)).abs();
            let d_vertical = (ex * ex + nearest(ly, &ys).powi(2)).sqrt();
            let d_horizontal = (ey * ey + nearest(lx, &xs).powi(2)).sqrt();
            let d = d_vertical.min(d_horizontal);
            if d < r {
                h += (big_r * big_r - d * d).sqrt() - (big_r - hc);
            }
            h + rough_amp * rough(x, row)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// (5) Rock.

/// Fractal rock: fBm of periodic gradient noise, `Σ_o gain^o · noise(2^o · x)` over `octaves`,
/// the lattice period doubling with each octave so every octave tiles; blended with a ridged
/// variant `Σ gain^o · (1 − 2|noise|)` that gives sharp crests and creases.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RockParams {
    /// Size of the coarsest noise cell (texels at 512²).
    pub feature: f32,
    /// Number of octaves.
    pub octaves: usize,
    /// Amplitude ratio between successive octaves.
    pub gain: f32,
    /// Weight of the ridged variant, 0 (smooth) to 1 (fully ridged).
    pub ridged: f32,
    /// Overall relief: the amplitude of the coarsest octave (texels at 512²).
    pub amplitude: f32,
}

impl Default for RockParams {
    fn default() -> Self {
        Self {
            feature: 128.0,
            octaves: 6,
            gain: 0.5,
            ridged: 0.5,
            amplitude: 14.0,
        }
    }
}

impl RockParams {
    /// Generates the rock at `width × height` from `seed`.
    pub fn generate(&self, width: usize, height: usize, seed: u64) -> ScalarMap {
        let s = scale_of(width, height);
        let (nx, ny) = (
            cells(width, self.feature * s) as i64,
            cells(height, self.feature * s) as i64,
        );
        let (sx, sy) = (nx as f32 / width as f32, ny as f32 / height as f32);
        let amp0 = self.amplitude * s;
        let (octaves, gain, ridged) = (self.octaves.max(1), self.gain, self.ridged.clamp(0.0, 1.0));
        render(width, height, |x, row| {
            let (u, v) = ((x as f32 + 0.5) * sx, (row as f32 + 0.5) * sy);
            let (mut smooth, mut ridge, mut amp) = (0.0f32, 0.0f32, 1.0f32);
            for o in 0..octaves {
                let f = (1i64 << o.min(30)) as f32;
                let k = 1i64 << o.min(30);
                let n = gradient_noise(u * f, v * f, nx * k, ny * k, seed.wrapping_add(o as u64));
                smooth += amp * n;
                ridge += amp * (0.7 - 2.0 * n.abs());
                amp *= gain;
            }
            amp0 * ((1.0 - ridged) * smooth + ridged * ridge)
        })
    }
}

// ---------------------------------------------------------------------------------------------
// (6) Weave.

/// A plain weave: warp threads along rows and weft threads along columns pass alternately over
/// and under each other. A thread's axis undulates as `±u · cos(π · s/T)` (over at one crossing,
/// under at the next), its cross-section is a parabola `t · (1 − (2d/w)²)` of width `w`; where
/// threads overlap the upper one shows. Thread counts are even so the pattern tiles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WeaveParams {
    /// Distance between neighbouring threads (texels at 512²).
    pub period: f32,
    /// Thread width as a fraction of the period (< 1 leaves gaps).
    pub thread_width: f32,
    /// Height of a thread's cross-section (texels at 512²).
    pub thickness: f32,
    /// Amplitude of the over-under undulation (texels at 512²).
    pub undulation: f32,
    /// Amplitude of the twisted-ply stripes on each thread (texels at 512²).
    pub ply: f32,
}

impl Default for WeaveParams {
    fn default() -> Self {
        Self {
            period: 32.0,
            thread_width: 0.86,
            thickness: 4.0,
            undulation: 2.0,
            ply: 0.3,
        }
    }
}

impl WeaveParams {
    /// Generates the weave at `width × height` from `seed`.
    pub fn generate(&self, width: usize, height: usize, seed: u64) -> ScalarMap {
        let s = scale_of(width, height);
        let even = |n: usize| if n % 2 == 1 { n + 1 } else { n };
        let (nx, ny) = (
            even(cells(width, self.period * s)),
            even(cells(height, self.period * s)),
        );
        let (tx, ty) = (width as f32 / nx as f32, height as f32 / ny as f32);
        let half_w = 0.5 * self.thread_width.clamp(0.05, 1.0);
        let (thick, und, ply) = (self.thickness * s, self.undulation * s, self.ply * s);
        let floor = -(und + 0.5 * thick);
        render(width, height, |x, row| {
            let (a, b) = ((x as f32 + 0.5) / tx, (row as f32 + 0.5) / ty);
            let (i, j) = (a.floor(), b.floor());
            let (ii, jj) = (i as i64, j as i64);
            // Warp thread i runs along rows (vertical), weft thread j along columns.
            let warp_jit = unit(hash3(ii.rem_euclid(nx as i64), -1, seed));
            let weft_jit = unit(hash3(-1, jj.rem_euclid(ny as i64), seed));
            let da = (a - i - 0.5) / half_w; // across the warp thread, in half widths
            let db = (b - j - 0.5) / half_w; // across the weft thread
            let phase = (i + j) as i64 % 2;
            let sign = if phase == 0 { 1.0 } else { -1.0 };
            // cos(π(b − j − 0.5)) peaks at the crossing centre: warp over when i + j is even.
            let warp_axis = sign * und * (PI * (b - j - 0.5)).cos();
            let weft_axis = -sign * und * (PI * (a - i - 0.5)).cos();
            let section = |d: f32| 1.0 - d * d;
            let mut h = floor;
            if da.abs() < 1.0 {
                let stripes = ply * (2.0 * PI * (4.0 * b + 1.5 * da + warp_jit)).sin();
                h = h.max(
                    warp_axis + thick * (0.9 + 0.2 * warp_jit) * section(da) - 0.5 * thick
                        + stripes * section(da),
                );
            }
            if db.abs() < 1.0 {
                let stripes = ply * (2.0 * PI * (4.0 * a + 1.5 * db + weft_jit)).sin();
                h = h.max(
                    weft_axis + thick * (0.9 + 0.2 * weft_jit) * section(db) - 0.5 * thick
                        + stripes * section(db),
                );
            }
            h
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aomap::Wrap;

    #[test]
    fn plane_gives_exact_constant_normal() {
        let (a, b) = (0.3f32, -0.7f32);
        let h = ScalarMap::from_fn(9, 7, |x, y| a * x as f32 + b * y as f32).unwrap();
        let n = normals_from_height(&h, Wrap::Clamp);
        let len = (a * a + b * b + 1.0).sqrt();
        let expected = [-a / len, b / len, 1.0 / len];
        // Interior texels (the border of a clamped plane halves the difference).
        for y in 1..6 {
            for x in 1..8 {
                let got = n.get(x, y);
                for c in 0..3 {
                    assert!(
                        (got[c] - expected[c]).abs() < 1e-6,
                        "{got:?} vs {expected:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn normal_points_away_from_the_rise() {
        // Height grows down the image (with row): the surface faces up the image, +y.
        let h = ScalarMap::from_fn(5, 5, |_, y| y as f32).unwrap();
        let n = normals_from_height(&h, Wrap::Clamp);
        assert!(n.get(2, 2)[1] > 0.5);
        let h = ScalarMap::from_fn(5, 5, |x, _| x as f32).unwrap();
        assert!(normals_from_height(&h, Wrap::Clamp).get(2, 2)[0] < -0.5);
    }

    #[test]
    fn names_round_trip() {
        for k in Kind::ALL {
            assert_eq!(k.name().parse::<Kind>().unwrap(), k);
            assert_eq!(k.to_string().to_uppercase().parse::<Kind>().unwrap(), k);
        }
        assert!("marble".parse::<Kind>().is_err());
    }

    #[test]
    fn deterministic_and_seeded() {
        for k in Kind::ALL {
            let a = generate(k, 64, 48, 7);
            assert_eq!(a, generate(k, 64, 48, 7), "{k}");
            assert_ne!(a, generate(k, 64, 48, 8), "{k}: seed has no effect");
        }
    }

    /// The steepest local slope and the slope across the seams, over the whole map.
    fn slopes(h: &ScalarMap) -> (Vec<f32>, f32, f32) {
        let (w, hh) = (h.width(), h.height());
        let mut all = Vec::with_capacity(w * hh);
        let (mut interior, mut seam) = (0.0f32, 0.0f32);
        for y in 0..hh {
            for x in 0..w {
                let dx = h.get((x + 1) % w, y) - h.get(x, y);
                let dy = h.get(x, (y + 1) % hh) - h.get(x, y);
                all.push((dx * dx + dy * dy).sqrt());
                let (sx, sy) = (dx.abs(), dy.abs());
                if x + 1 == w {
                    seam = seam.max(sx);
                } else {
                    interior = interior.max(sx);
                }
                if y + 1 == hh {
                    seam = seam.max(sy);
                } else {
                    interior = interior.max(sy);
                }
            }
        }
        (all, interior, seam)
    }

    #[test]
    fn realistic_relief_and_tileable() {
        let tan60 = 3f32.sqrt();
        for k in Kind::ALL {
            for (w, h) in [(512, 512), (384, 256)] {
                let map = generate(k, w, h, 3);
                assert!(map.data().iter().all(|v| v.is_finite()), "{k}");
                let (lo, hi) = map.min_max();
                let range = (hi - lo) * 512.0 / w.min(h) as f32;
                assert!((3.0..=60.0).contains(&range), "{k} {w}x{h}: relief {range}");
                let (all, interior, seam) = slopes(&map);
                let steep = all.iter().filter(|&&s| s > tan60).count() as f32 / all.len() as f32;
                assert!(
                    steep < 0.02,
                    "{k} {w}x{h}: {:.1}% steeper than 60°",
                    steep * 100.0
                );
                // No seam: the step across the wrap is no larger than steps inside the image.
                assert!(
                    seam <= interior * 1.01 + 1e-4,
                    "{k} {w}x{h}: seam {seam} > {interior}"
                );
            }
        }
    }

    #[test]
    fn tiny_sizes_do_not_panic() {
        for k in Kind::ALL {
            for (w, h) in [(1, 1), (2, 3), (3, 2), (7, 1), (1, 9), (17, 5)] {
                let m = generate(k, w, h, 1);
                assert_eq!((m.width(), m.height()), (w, h));
                assert!(m.data().iter().all(|v| v.is_finite()), "{k} {w}x{h}");
                let n = normals_from_height(&m, Wrap::Repeat);
                assert!(n.z().iter().all(|&z| z > 0.0 && z <= 1.0));
            }
        }
    }
}
