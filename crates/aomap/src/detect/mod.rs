//! What a map's normals alone tell about how it was made.
//!
//! * [`convention`] — the green-channel convention (OpenGL or DirectX), from the integrability
//!   of the implied gradient field.
//! * [`tiling`] — whether the map tiles (its opposite borders continue each other), from the
//!   integrability of the implied gradient field across the seam against next to it.
//!
//! Both stream the rows of any [`NormalRows`](crate::rows::NormalRows) source once (the
//! convention detector a sample of them on large maps).

pub mod convention;
pub mod tiling;

pub use convention::{
    detect_convention, detect_convention_sampled, BandSample, ConventionEstimate, MIN_NZ,
    WEAK_CONFIDENCE,
};
pub use tiling::{detect_tiling, AxisTiling, TilingEstimate};

/// The slopes `(p, t) = (−nx/nz, ny/nz)` implied by a normal, with `nz` clamped to [`MIN_NZ`]
/// (a non-finite `nz` counts as 1) and non-finite `nx`, `ny` as 0, so a broken texel cannot
/// dominate.
#[inline(always)]
pub(crate) fn slopes(x: f32, y: f32, z: f32) -> (f32, f32) {
    let clean = |v: f32| if v.is_finite() { v } else { 0.0 };
    let nz = if z.is_finite() { z.max(MIN_NZ) } else { 1.0 };
    (-clean(x) / nz, clean(y) / nz)
}

/// The circulation terms `(A, B)` of the 2×2 cell whose corners have the slopes `(p, t)`
/// (r, c) = `a00`, (r, c+1) = `a01`, (r+1, c) = `a10`, (r+1, c+1) = `a11`:
/// `A = ½[(p₁₀ − p₀₀) + (p₁₁ − p₀₁)]` (∂p/∂r), `B = ½[(t₀₁ − t₀₀) + (t₁₁ − t₁₀)]` (∂t/∂c).
#[inline(always)]
pub(crate) fn cell(
    a00: (f32, f32),
    a01: (f32, f32),
    a10: (f32, f32),
    a11: (f32, f32),
) -> (f32, f32) {
    let a = 0.5 * ((a10.0 - a00.0) + (a11.0 - a01.0));
    let b = 0.5 * ((a01.1 - a00.1) + (a11.1 - a10.1));
    (a, b)
}
