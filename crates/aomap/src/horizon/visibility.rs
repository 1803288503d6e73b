//! The GTAO visibility of one slice of a texel from its two horizon slopes, and the slice's
//! share of the bent normal (the formulas are in "Visibility of a slice" of the
//! [`horizon`](super) docs), with the fast arctangents they use.

use std::f32::consts::FRAC_PI_2;

/// `atan x` for `|x| ≤ 1`: Abramowitz & Stegun 4.4.49, `|error| ≤ 2·10⁻⁸` (plus f32 rounding).
#[inline(always)]
#[allow(clippy::excessive_precision)] // the coefficients as published
pub(crate) fn atan_unit(x: f32) -> f32 {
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
pub(crate) fn fast_atan2_right(y: f32, x: f32) -> f32 {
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
pub(crate) fn project(nx: f32, ny: f32, nz: f32, d: [f32; 2]) -> (f32, f32, f32, f32) {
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
pub(crate) fn side(t: f32, cg: f32, sg: f32, g: f32) -> (f32, f32, f32) {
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
pub(crate) fn slice_visibility(
    minus: f32,
    plus: f32,
    nx: f32,
    ny: f32,
    nz: f32,
    d: [f32; 2],
) -> f32 {
    let (np, cg, sg, g) = project(nx, ny, nz, d);
    let (ap, _, _) = side(plus, cg, sg, g);
    let (am, _, _) = side(minus, cg, -sg, -g);
    np * (ap + am)
}

/// [`slice_visibility`] and the slice's share of the bent-normal integral (x, y, z).
#[inline(always)]
pub(crate) fn slice_visibility_bent(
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
