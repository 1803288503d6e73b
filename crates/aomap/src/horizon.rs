//! Exact-horizon, cosine-weighted ambient occlusion from a height field (see `docs/horizon.md`).
//!
//! For `D` slice directions `φ_k = k·π/D` the horizon of every texel is found exactly, on both
//! sides of the slice, by the convex-hull sweep of Timonen & Westerholm ("Scalable Height Field
//! Self-Shadowing", Eurographics 2010) along sheared lines of texels (`sweep`). The visibility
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
//! * [`Wrap::Repeat`](crate::Wrap::Repeat): the minor index wraps, and every line starts one full period (`M`
//!   samples, the major size) before the image, so the first texels see the far side (and ends
//!   one period after it, for the other side). With a finite radius the warm-up shrinks to the
//!   `⌊R/step⌋` samples that can still occlude, when that is shorter: the same result.
//! * [`Wrap::Clamp`](crate::Wrap::Clamp): a line holds only the samples whose texel is inside the image; nothing
//!   outside occludes (interpolation at the very edge reads the edge texel twice).
//!
//! The sweep forwards along the line gives the horizon behind (side `−d`), the sweep backwards
//! (over the reversed samples) the side `+d`, `d` being the forward direction of the line. (A
//! short window is searched both ways from one buffer of the line, which gives the same bits.)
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
//!
//! ## Modules
//! * `direction`: the lines of one direction ([`Wrap`](crate::Wrap), warm-up, interpolation, texels).
//! * `layout`: the strip layout of the planes the sweeps read and write.
//! * `sweep`: the convex-hull sweep along a group of lines (kernels in [`crate::simd`]).
//! * `driver`: one direction's line groups swept in parallel, the horizons handed on.
//! * `visibility`: the visibility of a slice and the bent-normal integral (the formulas above).
//! * `memory`: the large planes' allocation.
//!
//! The kernels run on the [`crate::simd`] level read at the call ([`crate::simd::current`]:
//! `AOMAP_SIMD`, [`crate::simd::with_level`]); every level gives the same bits.

mod direction;
mod driver;
pub(crate) mod layout;
mod memory;
pub(crate) mod sweep;
mod visibility;

use crate::error::{Error, Result};
use crate::normal_map::{unit_or, NormalMap};
use crate::rows::NormalRows;
use crate::scalar_map::ScalarMap;
use crate::simd::Isa;
use direction::Direction;
use driver::{run_direction, ScratchPool, Sink};
use layout::{from_strips, Strips};
use memory::Plane;
use rayon::prelude::*;
use sweep::LANES;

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
}

impl Default for HorizonParams {
    fn default() -> Self {
        Self {
            directions: 16,
            radius: 32.0,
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
pub(crate) fn check_inputs<N: NormalRows + ?Sized>(height: &ScalarMap, normals: &N) -> Result<()> {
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
    // Chunks scanned in parallel (a serial scan of a large field holds one core while the
    // other waits), each by a plain loop: rayon's `find_first` over the values themselves
    // consults its shared state at every value, which costs far more than the scan
    // (docs/BENCHMARKS.md). The first bad value of the first bad chunk is the one a serial
    // scan reports.
    let bad = |v: &f32| !v.is_finite() || v.abs() > 1e20;
    if let Some(&v) = height
        .data()
        .par_chunks(1 << 16)
        .find_first(|c| c.iter().any(bad))
        .and_then(|c| c.iter().find(|v| bad(v)))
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
/// 1 = unoccluded. Beyond the borders the height is addressed with the normals'
/// [`NormalRows::wrap`]: the height is the surface the normals describe.
pub fn horizon_ao<N: NormalRows + ?Sized>(
    height: &ScalarMap,
    normals: &N,
    params: &HorizonParams,
) -> Result<ScalarMap> {
    let (ao, _) = compute(height, normals, params, false)?;
    Ok(ao)
}

/// [`horizon_ao`] and, from the same pass, the bent normals: the cosine-weighted mean visible
/// direction of every texel (unit length, OpenGL frame).
pub fn horizon_ao_with_bent_normals<N: NormalRows + ?Sized>(
    height: &ScalarMap,
    normals: &N,
    params: &HorizonParams,
) -> Result<(ScalarMap, NormalMap)> {
    let (ao, bent) = compute(height, normals, params, true)?;
    Ok((ao, bent.expect("bent normals were requested")))
}

/// The inputs of one layout (the image, or its transpose): the heights, and the unit normals
/// in 16-bit fixed point ([`layout::UNIT_STEP`]: a numerical change of at most 1.5·10⁻⁵ per component,
/// below the step of any 8- or 16-bit normal map, for 6 bytes per texel instead of 12).
struct Layout {
    heights: Plane<f32>,
    normals: [Plane<i16>; 3],
}

/// The input planes of a layout that is done, to build the next one in (no fresh pages).
type Spare = (Plane<f32>, [Plane<i16>; 3]);

/// The accumulators of the directions swept so far (the visibility, and the bent-normal
/// integral when asked for) and whether they are in the transposed (shallow) layout.
type Sums = (Plane<f32>, Option<[Plane<f32>; 3]>, bool);

/// Where the accumulator starts among a call's planes ([`Plane::zeroed`]), the normals being
/// planes 0, 1 and 2 (the heights, read at other times, plane 0 too): it is read and written
/// with them.
const ACCUMULATOR_PLANE: usize = 3;

/// The first of the three bent-normal sums' planes, read and written with the accumulator.
const BENT_PLANE: usize = 4;

impl Layout {
    /// The heights and the unit normals (renormalised on the way, `(0, 0, 1)` where a normal
    /// has no direction) in the layout of steep or `shallow` directions, written into `spare`
    /// when given.
    fn new<N: NormalRows + ?Sized>(
        isa: Isa,
        height: &ScalarMap,
        normals: &N,
        shallow: bool,
        spare: Option<Spare>,
    ) -> Self {
        let (w, h) = (height.width(), height.height());
        let (spare_heights, spare_normals) = match spare {
            Some((a, b)) => (Some([a]), Some(b)),
            None => (None, None),
        };
        let (heights, normals) = rayon::join(
            || {
                let [p] = layout::rows_to_strips(
                    isa,
                    w,
                    h,
                    shallow,
                    [0.0],
                    |y, out| out[0].copy_from_slice(height.row(y)),
                    |_| {},
                    spare_heights,
                );
                p
            },
            || {
                layout::rows_to_strips(
                    isa,
                    w,
                    h,
                    shallow,
                    [0.0, 0.0, 1.0],
                    |y, out| match out {
                        [xs, ys, zs] => normals.decode_row_into(y, xs, ys, zs),
                        _ => unreachable!("three planes"),
                    },
                    unit_normals,
                    spare_normals,
                )
            },
        );
        Self { heights, normals }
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

fn compute<N: NormalRows + ?Sized>(
    height: &ScalarMap,
    normals: &N,
    params: &HorizonParams,
    bent: bool,
) -> Result<(ScalarMap, Option<NormalMap>)> {
    params.validate()?;
    check_inputs(height, normals)?;
    let isa = Isa::current();
    let (w, h) = (height.width(), height.height());
    let dirs: Vec<Direction> = (0..params.directions)
        .map(|k| Direction::new(k, params.directions, w, h, normals.wrap(), params.radius))
        .collect();
    // Steep directions run in the image's layout, shallow ones in the transpose: one layout
    // at a time. When the first one is done, its sums are carried over into the second
    // layout (transposed into the first one's height plane), and the second one's heights
    // are built in the first one's accumulator, its normals in the first one's normals: no
    // fresh pages, and only one layout's planes at any time. Where the two layouts are each
    // other's transpose tile for tile (`layout::transposes_in_place`: the common square
    // texture), every plane is transposed where it is instead, which moves the values the
    // rebuild would write without decoding the normals again.
    let pool = ScratchPool::default();
    let n_of = |shallow| Strips::of_image(w, h, shallow).len();
    let mut spare: Option<Spare> = None;
    let mut sums: Option<Sums> = None;
    let mut swept = 0;
    for shallow in [false, true] {
        let these: Vec<&Direction> = dirs.iter().filter(|d| d.steep != shallow).collect();
        if these.is_empty() {
            continue;
        }
        let (
            mut acc,
            mut bent_sums,
            Layout {
                heights,
                normals: unit,
            },
        ) = match (sums.take(), spare.take()) {
            // A square image whose side is a multiple of the strip width: every plane
            // of the first layout is turned into the second one where it is.
            (Some((mut acc, mut bent_sums, _)), Some((mut heights, mut unit)))
                if layout::transposes_in_place(w, h) =>
            {
                let planes = [&mut acc[..], &mut heights[..]].into_iter();
                let planes = planes.chain(bent_sums.iter_mut().flatten().map(|p| &mut p[..]));
                planes.for_each(|p| layout::transpose_in_place(p, w));
                unit.iter_mut()
                    .for_each(|p| layout::transpose_in_place(p, w));
                (
                    acc,
                    bent_sums,
                    Layout {
                        heights,
                        normals: unit,
                    },
                )
            }
            (Some((acc, bent_sums, was_shallow)), Some((heights, unit))) => {
                let carried = layout::to_other_layout(&acc, w, h, was_shallow, heights);
                let bent_sums = bent_sums.map(|planes| {
                    let mut k = BENT_PLANE;
                    planes.map(|p| {
                        let fresh = Plane::zeroed(n_of(shallow), k);
                        k += 1;
                        layout::to_other_layout(&p, w, h, was_shallow, fresh)
                    })
                });
                let built = Layout::new(isa, height, normals, shallow, Some((acc, unit)));
                (carried, bent_sums, built)
            }
            _ => {
                let n = n_of(shallow);
                (
                    Plane::zeroed(n, ACCUMULATOR_PLANE),
                    bent.then(|| std::array::from_fn(|i| Plane::zeroed(n, BENT_PLANE + i))),
                    Layout::new(isa, height, normals, shallow, None),
                )
            }
        };
        for dir in these {
            if crate::progress::cancelled() {
                return Err(Error::Cancelled);
            }
            crate::progress::report(swept as f32 / dirs.len() as f32);
            swept += 1;
            let sink = Sink::Visibility {
                normals: unit.each_ref().map(|p| &p[..]),
                bent: bent_sums.is_some(),
                d: dir.d,
            };
            // The accumulator, then the bent-normal planes (see `Sink::Visibility`).
            let mut planes: Vec<&mut [f32]> = vec![&mut acc];
            if let Some(b) = &mut bent_sums {
                planes.extend(b.iter_mut().map(|p| &mut p[..]));
            }
            run_direction(isa, &heights, dir, sink, &mut planes, &pool);
        }
        spare = Some((heights, unit));
        sums = Some((acc, bent_sums, shallow));
    }
    drop(pool);
    // The results are written into planes that are done with: the AO into the heights, each
    // bent-normal component into the plane the one before it was read from.
    let (heights, unit) = spare.expect("at least one direction");
    drop(unit);
    let (acc, bent_sums, shallow) = sums.expect("at least one direction");
    let inv = 1.0 / params.directions as f32;
    let ao = from_strips(
        &[(&acc, shallow)],
        w,
        h,
        |a| (a * inv).clamp(0.0, 1.0),
        heights.into_buffer(),
    );
    let ao = ScalarMap::from_vec(w, h, ao)?;
    let Some(bent_sums) = bent_sums else {
        return Ok((ao, None));
    };
    let mut free = acc.into_buffer();
    let [mut bx, mut by, mut bz] = bent_sums.map(|p| {
        let c = from_strips(&[(&p, shallow)], w, h, |v| v, std::mem::take(&mut free));
        free = p.into_buffer();
        c
    });
    drop(free);
    // Where no direction is visible at all, the bent normal is the texel's own normal.
    let (mut xs, mut ys, mut zs) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
    for y in 0..h {
        let mut decoded = false;
        for x in 0..w {
            let i = y * w + x;
            let b = unit_or([bx[i], by[i], bz[i]], [0.0; 3]);
            [bx[i], by[i], bz[i]] = if b == [0.0; 3] {
                if !decoded {
                    normals.decode_row_into(y, &mut xs, &mut ys, &mut zs);
                    decoded = true;
                }
                unit_or([xs[x], ys[x], zs[x]], UP)
            } else {
                b
            };
        }
    }
    Ok((ao, Some(NormalMap::from_planes(w, h, bx, by, bz)?)))
}

#[cfg(test)]
mod tests;
