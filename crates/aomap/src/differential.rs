//! The differential AO method (Li, "The Algorithm for Generating Ambient Occlusion Maps Based on
//! the Differential Algorithm", Table 1 `CalculateAO`), in the exact reading documented in
//! `docs/differential.md`.
//!
//! For a step `s > 0` (texels) and a strength `k`, with `S` the bilinear sample of the normal map
//! (not renormalised) at texel-centre coordinates `(column, row)`:
//!
//! ```text
//! n1 = S(x − s, y)   n2 = S(x + s, y)   n3 = S(x, y − s)   n4 = S(x, y + s)
//! du = (n2.x − n1.x) / 2
//! dv = (n4.y − n3.y) / 2
//! c  = normalize(cross((s, 0, k·du), (0, s, k·dv))) = normalize(−k·du·s, −k·dv·s, s²)
//! AO = (sat(c·n1) + sat(c·n2) + sat(c·n3) + sat(c·n4)) / 4,   sat(t) = clamp(t, 0, 1)
//! ```
//!
//! The implementation evaluates `c` as `normalize(−k·du, −k·dv, s)`, the same direction divided
//! by `s > 0`, which cannot overflow for huge steps.
//!
//! ## How it is computed
//! Row by row, in parallel. Each worker copies the current row of the three planes into a padded
//! buffer whose margins hold the wrapped (or clamped) texels, so every one of the four samples is
//! a contiguous slice: `S(x ± s, y)` reads the padded row shifted by `⌊s⌋` (and `⌊s⌋ + 1` for the
//! bilinear blend of a fractional step), `S(x, y ± s)` reads whole rows above and below. The
//! inner loop is then branch-free over equal-length slices and autovectorises; it is compiled
//! for every [`crate::simd`] level (AVX2+FMA, AVX-512) and runs the one chosen at the call.

use crate::error::{require_finite, require_positive, Result};
use crate::rows::{NormalRows, RowCache};
use crate::scalar_map::ScalarMap;
use crate::simd::{Isa, Kernel, Vector};
use crate::wrap::Wrap;
use rayon::prelude::*;

/// Parameters of the differential method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DifferentialParams {
    /// Differential step `s` in texels (> 0, finite). Fractional steps interpolate bilinearly.
    pub step: f32,
    /// Strength `k`: the scale of the normal differences against the step (finite). `k = 1`
    /// measures the tangents in texels; the paper's listing corresponds to `k = 1024` on a
    /// 1024² map.
    pub strength: f32,
}

impl Default for DifferentialParams {
    fn default() -> Self {
        Self {
            step: 1.0,
            strength: 1.0,
        }
    }
}

impl DifferentialParams {
    /// Checks `step > 0` and finite, `strength` finite.
    pub fn validate(&self) -> Result<()> {
        require_positive("step", self.step as f64)?;
        require_finite("strength", self.strength as f64)
    }
}

/// Computes the differential AO of `map`: one value in `[0, 1]` per texel, 1 = unoccluded.
/// Samples beyond the borders are addressed with the map's [`NormalRows::wrap`].
///
/// `map` is a [`crate::NormalMap`] (planes read in place) or a [`crate::PackedNormals`] image (rows
/// unpacked on demand, so the `f32` planes never exist in full).
pub fn differential_ao<S: NormalRows + ?Sized>(
    map: &S,
    params: &DifferentialParams,
) -> Result<ScalarMap> {
    params.validate()?;
    let (w, h) = (map.width(), map.height());
    let geometry = Geometry::new(params, map.wrap(), w, h);
    let mut out = vec![0.0f32; w * h];
    let rows_per_task = (ROWS_TASK_TEXELS / w).clamp(4, 64);
    out.par_chunks_mut(w * rows_per_task)
        .enumerate()
        .for_each_init(
            || {
                let cache = row_cache(map, cached_rows(&geometry));
                (Scratch::new(map, &geometry), cache)
            },
            |(scratch, cache), (chunk, out_rows)| {
                for (r, out_row) in out_rows.chunks_exact_mut(w).enumerate() {
                    let y = chunk * rows_per_task + r;
                    compute_row(map, &geometry, scratch, cache.as_mut(), y, out_row);
                }
            },
        );
    ScalarMap::from_vec(w, h, out)
}

/// The mean of the differential AO of `map` over several parameter sets (the combined
/// method's steps `s`, `2s`, `4s`): `Σ_k AO_k / K`, summed in the order of `params` from 0,
/// each set computed exactly as [`differential_ao`] computes it.
///
/// One pass over the rows: each task computes its rows for every set into a row buffer and
/// adds them up, so the per-set maps never exist. A packed source's rows are unpacked once for
/// all the sets: a worker's one cache holds the rows the largest step reads, which include
/// those the smaller steps read.
pub fn mean_differential_ao<S: NormalRows + ?Sized>(
    map: &S,
    params: &[DifferentialParams],
) -> Result<ScalarMap> {
    for p in params {
        p.validate()?;
    }
    let (w, h) = (map.width(), map.height());
    let geometries: Vec<Geometry> = params
        .iter()
        .map(|p| Geometry::new(p, map.wrap(), w, h))
        .collect();
    let inv = 1.0 / params.len().max(1) as f32;
    let mut out = vec![0.0f32; w * h];
    let rows_per_task = (ROWS_TASK_TEXELS / w.max(1)).clamp(4, 64);
    let capacity = geometries.iter().map(cached_rows).max().unwrap_or(0);
    out.par_chunks_mut(w * rows_per_task)
        .enumerate()
        .for_each_init(
            || {
                let scratch: Vec<Scratch> =
                    geometries.iter().map(|g| Scratch::new(map, g)).collect();
                (scratch, row_cache(map, capacity), vec![0.0f32; w])
            },
            |(scratch, cache, row), (chunk, out_rows)| {
                for (r, out_row) in out_rows.chunks_exact_mut(w).enumerate() {
                    let y = chunk * rows_per_task + r;
                    out_row.fill(0.0);
                    for (g, s) in geometries.iter().zip(scratch.iter_mut()) {
                        compute_row(map, g, s, cache.as_mut(), y, row);
                        for (o, &v) in out_row.iter_mut().zip(row.iter()) {
                            *o += v;
                        }
                    }
                    out_row.iter_mut().for_each(|o| *o *= inv);
                }
            },
        );
    ScalarMap::from_vec(w, h, out)
}

/// Texels per task of [`differential_ao`] and [`mean_differential_ao`] (whole rows, 4 to 64 of
/// them): with a packed source a task decodes the rows its band reads once each, plus those
/// of its step above and below it, so a band of many rows decodes few rows twice.
const ROWS_TASK_TEXELS: usize = 1 << 17;

/// Rows a packed source's cache holds for geometry `g`: a row reads the rows `⌊s⌋` and
/// `⌊s⌋ + 1` above and below it, so the `2⌊s⌋ + 3` rows around it are all that the next rows
/// read too; beyond [`MAX_CACHED_ROWS`] the cache holds only the five rows of one row.
fn cached_rows(g: &Geometry) -> usize {
    let span = 2 * g.iy + 3;
    if span <= MAX_CACHED_ROWS {
        span.max(5)
    } else {
        5
    }
}

/// The most rows a packed source's cache holds per step (steps up to 15 texels).
const MAX_CACHED_ROWS: usize = 33;

/// A cache of `capacity` rows for a packed source (`None` for planes read in place).
fn row_cache<S: NormalRows + ?Sized>(map: &S, capacity: usize) -> Option<RowCache> {
    map.borrowed_row(0)
        .is_none()
        .then(|| RowCache::new(map.width(), capacity))
}

/// Per-worker buffers of one step: the padded current row and, for fractional steps, the
/// twelve blended sample components.
struct Scratch {
    padded: PaddedRows,
    blend: Vec<f32>,
}

impl Scratch {
    fn new<S: NormalRows + ?Sized>(map: &S, g: &Geometry) -> Self {
        let w = map.width();
        Self {
            padded: PaddedRows::new(w, g.pad),
            blend: if g.frac == 0.0 {
                Vec::new()
            } else {
                vec![0.0; 12 * w]
            },
        }
    }
}

/// Where the four samples fall, derived once per image.
struct Geometry {
    /// Whole part of the step along x, reduced to the smallest equivalent offset.
    ix: usize,
    /// Whole part of the step along y, reduced likewise.
    iy: usize,
    /// Fractional part of the step, in `[0, 1)`.
    frac: f32,
    /// Margin of the padded rows: `ix + 1`.
    pad: usize,
    step: f32,
    strength: f32,
    wrap: Wrap,
    /// The kernels' level, read at the call.
    isa: Isa,
}

impl Geometry {
    fn new(p: &DifferentialParams, wrap: Wrap, w: usize, h: usize) -> Self {
        let whole = (p.step as f64).floor();
        let frac = (p.step as f64 - whole) as f32;
        // Offsets beyond the image repeat (Repeat) or saturate at the edge (Clamp), so reduce
        // them: the samples are identical and the padded rows stay small.
        let reduce = |n: usize| -> usize {
            match wrap {
                Wrap::Repeat => (whole % n as f64) as usize,
                Wrap::Clamp => whole.min(n as f64) as usize,
            }
        };
        let ix = reduce(w);
        Self {
            ix,
            iy: reduce(h),
            frac,
            pad: ix + 1,
            step: p.step,
            strength: p.strength,
            wrap,
            isa: Isa::current(),
        }
    }
}

/// The current row of each plane with `pad` wrapped texels on both sides.
struct PaddedRows {
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl PaddedRows {
    fn new(w: usize, pad: usize) -> Self {
        let len = w + 2 * pad;
        Self {
            x: vec![0.0; len],
            y: vec![0.0; len],
            z: vec![0.0; len],
        }
    }
}

fn fill_padded(dst: &mut [f32], row: &[f32], pad: usize, wrap: Wrap) {
    let w = row.len();
    dst[pad..pad + w].copy_from_slice(row);
    for j in 0..pad {
        dst[j] = row[wrap.index(j as isize - pad as isize, w)];
        dst[pad + w + j] = row[wrap.index((w + j) as isize, w)];
    }
}

/// Three component slices of one sample position, each exactly `w` long.
#[derive(Clone, Copy)]
struct Taps<'a> {
    x: &'a [f32],
    y: &'a [f32],
    z: &'a [f32],
}

impl<'a> Taps<'a> {
    fn shifted(p: &'a PaddedRows, start: usize, w: usize) -> Self {
        Self {
            x: &p.x[start..start + w],
            y: &p.y[start..start + w],
            z: &p.z[start..start + w],
        }
    }

    fn of([x, y, z]: [&'a [f32]; 3]) -> Self {
        Self { x, y, z }
    }
}

/// The differential AO of row `y` with geometry `g`, into `out`; a packed source's rows come
/// through `cache`.
fn compute_row<S: NormalRows + ?Sized>(
    map: &S,
    g: &Geometry,
    scratch: &mut Scratch,
    cache: Option<&mut RowCache>,
    y: usize,
    out: &mut [f32],
) {
    let (w, h) = (map.width(), map.height());
    let iy = g.iy as isize;
    let wrap_row = |offset: isize| g.wrap.index(y as isize + offset, h);
    // Rows read: the current one, and ⌊s⌋ (and ⌊s⌋ + 1 for a fractional step) above and below.
    let needed = [
        y,
        wrap_row(-iy),
        wrap_row(iy),
        wrap_row(-iy - 1),
        wrap_row(iy + 1),
    ];
    let needed = if g.frac == 0.0 {
        &needed[..3]
    } else {
        &needed[..]
    };
    let Scratch { padded, blend } = scratch;
    let cache = cache.map(|c| {
        c.ensure(map, needed);
        &*c
    });
    let row_at = |r: usize| {
        Taps::of(
            map.borrowed_row(r)
                .unwrap_or_else(|| cache.expect("packed sources have a cache").get(r)),
        )
    };
    let row = row_at(y);
    fill_padded(&mut padded.x, row.x, g.pad, g.wrap);
    fill_padded(&mut padded.y, row.y, g.pad, g.wrap);
    fill_padded(&mut padded.z, row.z, g.pad, g.wrap);
    let padded = &*padded;
    // S(x − s) blends T(x − ⌊s⌋) (weight 1 − f) and T(x − ⌊s⌋ − 1) (weight f); S(x + s) blends
    // T(x + ⌊s⌋) and T(x + ⌊s⌋ + 1) likewise; rows in the same way.
    let left0 = Taps::shifted(padded, g.pad - g.ix, w);
    let right0 = Taps::shifted(padded, g.pad + g.ix, w);
    let up0 = row_at(needed[1]);
    let down0 = row_at(needed[2]);
    let consts = Consts {
        k: g.strength,
        s: g.step,
    };
    if g.frac == 0.0 {
        g.isa.run(IntegerStepRow {
            out,
            taps: [left0, right0, up0, down0],
            c: consts,
        });
    } else {
        let left1 = Taps::shifted(padded, g.pad - g.ix - 1, w);
        let right1 = Taps::shifted(padded, g.pad + g.ix + 1, w);
        let up1 = row_at(needed[3]);
        let down1 = row_at(needed[4]);
        // Blend each sample's two texels (or rows) into contiguous buffers, then run the same
        // kernel as for whole steps: simple loops that vectorise fully.
        let mut parts = blend.chunks_exact_mut(w);
        let mut blended = |near: Taps<'_>, far: Taps<'_>| {
            let mut one = |a: &[f32], b: &[f32]| {
                let dst = parts.next().expect("twelve blend buffers");
                g.isa.run(BlendInto {
                    dst: &mut *dst,
                    near: a,
                    far: b,
                    f: g.frac,
                });
                &*dst
            };
            Taps {
                x: one(near.x, far.x),
                y: one(near.y, far.y),
                z: one(near.z, far.z),
            }
        };
        let taps = [
            blended(left0, left1),
            blended(right0, right1),
            blended(up0, up1),
            blended(down0, down1),
        ];
        g.isa.run(IntegerStepRow {
            out,
            taps,
            c: consts,
        });
    }
}

#[derive(Clone, Copy)]
struct Consts {
    k: f32,
    s: f32,
}

/// The AO of one texel from its four (already interpolated) samples.
#[inline(always)]
fn texel_ao(n1: [f32; 3], n2: [f32; 3], n3: [f32; 3], n4: [f32; 3], k: f32, s: f32) -> f32 {
    let du = (n2[0] - n1[0]) * 0.5;
    let dv = (n4[1] - n3[1]) * 0.5;
    let (a, b) = (-k * du, -k * dv);
    let inv = 1.0 / (a * a + b * b + s * s).sqrt();
    let c = [a * inv, b * inv, s * inv];
    let sat_dot = |n: [f32; 3]| (c[0] * n[0] + c[1] * n[1] + c[2] * n[2]).clamp(0.0, 1.0);
    (sat_dot(n1) + sat_dot(n2) + sat_dot(n3) + sat_dot(n4)) * 0.25
}

// Indexing a dozen equal-length slices by one counter is the clearest form of this loop, and
// the slices are cut to `w` first so the bounds checks vanish.
#[allow(clippy::needless_range_loop)]
#[inline(always)]
fn integer_step_row<'a>(out: &mut [f32], taps: [Taps<'a>; 4], c: Consts) {
    let w = out.len();
    let [l, r, u, d] = taps;
    let (lx, ly, lz) = (&l.x[..w], &l.y[..w], &l.z[..w]);
    let (rx, ry, rz) = (&r.x[..w], &r.y[..w], &r.z[..w]);
    let (ux, uy, uz) = (&u.x[..w], &u.y[..w], &u.z[..w]);
    let (dx, dy, dz) = (&d.x[..w], &d.y[..w], &d.z[..w]);
    for i in 0..w {
        out[i] = texel_ao(
            [lx[i], ly[i], lz[i]],
            [rx[i], ry[i], rz[i]],
            [ux[i], uy[i], uz[i]],
            [dx[i], dy[i], dz[i]],
            c.k,
            c.s,
        );
    }
}

/// [`integer_step_row`], compiled for the level it runs on.
struct IntegerStepRow<'a, 'o> {
    out: &'o mut [f32],
    taps: [Taps<'a>; 4],
    c: Consts,
}

impl Kernel for IntegerStepRow<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        integer_step_row(self.out, self.taps, self.c);
    }
}

/// [`blend_into`], compiled for the level it runs on.
struct BlendInto<'a> {
    dst: &'a mut [f32],
    near: &'a [f32],
    far: &'a [f32],
    f: f32,
}

impl Kernel for BlendInto<'_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, _: V) {
        blend_into(self.dst, self.near, self.far, self.f);
    }
}

/// `dst = (1 − f)·near + f·far`, element-wise: one axis of the bilinear blend.
#[inline(always)]
fn blend_into(dst: &mut [f32], near: &[f32], far: &[f32], f: f32) {
    let g = 1.0 - f;
    for ((d, &a), &b) in dst.iter_mut().zip(near).zip(far) {
        *d = g * a + f * b;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Error, NormalMap};

    #[test]
    fn flat_map_is_unoccluded() {
        let m = NormalMap::flat(5, 3).unwrap();
        let ao = differential_ao(&m, &DifferentialParams::default()).unwrap();
        assert!(ao.data().iter().all(|&v| (v - 1.0).abs() < 1e-6));
    }

    #[test]
    fn invalid_parameters_are_errors() {
        let m = NormalMap::flat(2, 2).unwrap();
        for step in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let p = DifferentialParams {
                step,
                ..Default::default()
            };
            assert!(matches!(
                differential_ao(&m, &p),
                Err(Error::InvalidParameter { name: "step", .. })
            ));
        }
        let p = DifferentialParams {
            strength: f32::NAN,
            ..Default::default()
        };
        assert!(matches!(
            differential_ao(&m, &p),
            Err(Error::InvalidParameter {
                name: "strength",
                ..
            })
        ));
    }

    /// A packed source counting the rows it unpacks.
    struct Counting {
        inner: crate::PackedNormals,
        rows: std::sync::atomic::AtomicUsize,
    }

    impl NormalRows for Counting {
        fn width(&self) -> usize {
            self.inner.width()
        }
        fn height(&self) -> usize {
            self.inner.height()
        }
        fn wrap(&self) -> Wrap {
            self.inner.wrap()
        }
        fn borrowed_row(&self, _: usize) -> Option<[&[f32]; 3]> {
            None
        }
        fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
            self.rows.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            self.inner.decode_row_into(y, xs, ys, zs);
        }
    }

    /// The steps 1, 2, 4 of the combined method unpack each row about once between them, not
    /// once per step: a task of 64 rows unpacks its rows and at most the 4 above and the 4
    /// below that the largest step reads.
    #[test]
    fn several_steps_unpack_each_row_about_once() {
        let (w, h) = (64, 256);
        let bytes = (0..w * h * 3).map(|i| (i * 37 % 251) as u8).collect();
        let inner = crate::PackedNormals::new(
            w,
            h,
            3,
            crate::PackedData::U8(bytes),
            crate::Convention::OpenGl,
        )
        .unwrap();
        let src = Counting {
            inner,
            rows: Default::default(),
        };
        let params: Vec<DifferentialParams> = [1.0, 2.0, 4.0]
            .map(|step| DifferentialParams {
                step,
                strength: 1.0,
            })
            .to_vec();
        mean_differential_ao(&src, &params).unwrap();
        let tasks = h / 64;
        let unpacked = src.rows.load(std::sync::atomic::Ordering::Relaxed);
        assert!(
            (h..=tasks * (64 + 2 * 4)).contains(&unpacked),
            "{unpacked} rows unpacked for {h}"
        );
    }
}
