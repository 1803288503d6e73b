//! The GTAO visibility of one slice of a texel from its two horizon slopes, and the slice's
//! share of the bent normal (the formulas are in "Visibility of a slice" of the
//! [`horizon`](super) docs), with the arctangent polynomial the visibility uses.

use std::f32::consts::{FRAC_PI_2, PI};

/// The polynomial `P` of `atan x = x·P(x²)` for `|x| ≤ 1` (Abramowitz & Stegun 4.4.49,
/// `|error| ≤ 2·10⁻⁸` plus f32 rounding), at `x2 = x²`.
///
/// Evaluated by Estrin's scheme: the pairs `c₂ₖ + c₂ₖ₊₁·x²` are formed together and joined
/// with `x⁴` and `x⁸`, so the longest chain is four fused multiply-adds after `x⁸`, not eight
/// one after the other as with Horner's rule. The visibility waits on this chain for every
/// texel and slice. One rounding per fused step; fused multiply-adds are native on x86-64
/// with FMA, which every CPU the vector paths run on has, and on ARMv8.
#[inline(always)]
#[allow(clippy::excessive_precision)] // the coefficients as published
pub(crate) fn atan_poly(x2: f32) -> f32 {
    let x4 = x2 * x2;
    let x8 = x4 * x4;
    let c01 = (-0.3333314528f32).mul_add(x2, 1.0);
    let c23 = (-0.1420889944f32).mul_add(x2, 0.1999355085);
    let c45 = (-0.0752896400f32).mul_add(x2, 0.1065626393);
    let c67 = (-0.0161657367f32).mul_add(x2, 0.0429096138);
    let c03 = c23.mul_add(x4, c01);
    let c47 = c67.mul_add(x4, c45);
    let c07 = c47.mul_add(x8, c03);
    (0.0028662257f32 * x8).mul_add(x8, c07)
}

/// The slice quantities of one texel: `|n_p|`, `cos γ`, `sin γ`.
#[inline(always)]
pub(crate) fn project(nx: f32, ny: f32, nz: f32, d: [f32; 2]) -> (f32, f32, f32) {
    let nd = nx * d[0] + ny * d[1];
    let nzc = nz.max(0.0);
    let np2 = nd * nd + nzc * nzc;
    let ok = np2 > 1e-24;
    let np = np2.sqrt();
    let inv = if ok { 1.0 / np } else { 0.0 };
    let cg = if ok { nzc * inv } else { 1.0 };
    let sg = nd * inv;
    (np, cg, sg)
}

/// One slice's visibility `|n_p|·(â₊ + â₋)` of a texel with unit normal `(nx, ny, nz)` and
/// horizon slopes `minus` (side `−d`) and `plus` (side `+d`).
///
/// Written without `|n_p|`, `cos γ` and `sin γ`: with `a = |n_p|·cos γ = n_z` and
/// `b = |n_p|·sin γ = n_d`, and for the free horizon `h = π/2 − atan t`, where
/// `cos 2h = (t² − 1)/(1 + t²)` and `sin 2h = 2t/(1 + t²)`,
///
/// ```text
/// |n_p|·â(h, γ) = ¼·(a·(1 − cos 2h) + b·(2h − sin 2h))  =  ½·(a·q + b·(h − t·q)),  q = 1/(1 + t²)
/// ```
///
/// and for the clamped one, `h = γ + π/2` (which is where `atan(−t) > γ`, that is `−t·a > b`),
/// `½·(a + b·(γ + π/2))`, which is the free form at the tangent plane's own slope `t = −b/a`.
///
/// So each side is the free form of a horizon direction `(c, s)`, `(1, t)` when free and
/// `(a, −b)` when clamped, and is invariant to the direction's length: with `N = c² + s²`,
/// `q = c²/N`, `t·q = c·s/N` and `atan t = θ = atan2(s, c)`. On the side `−d`, `b` changes
/// sign, so the two `b·π/2` cancel and the arctangents meet as a difference:
///
/// ```text
/// V = ½·( c₊·(a·c₊ − b·s₊)/N₊ + c₋·(a·c₋ + b·s₋)/N₋ + b·(θ₋ − θ₊) ),
/// θ₋ − θ₊ = atan2(s₋·c₊ − s₊·c₋, c₋·c₊ + s₋·s₊)
/// ```
///
/// (the angle of `(c₋ + i·s₋)·conj(c₊ + i·s₊)`, inside `(−π, π)` since both `c ≥ 0`). Two
/// divisions, `1/(N₊·N₋)` for both `1/N` and `min(|x|, |y|)/max(|x|, |y|)` for the arctangent
/// `atan2(y, x)`, and one polynomial `P` give it. The reflections of the arctangent fold
/// into the factors around the polynomial, `atan2(y, x) = ±(o + k·r·P(r²))` with
/// `o ∈ {0, π/2, π}` and `k = ±1` by octant. So `V = c₁·P + c₀` is one fused step after it,
/// and the chain of dependent operations stays short: the pass waits on that chain more than
/// on the number of operations. A side whose `|n_p|² = a² + b²` is below
/// [`CLAMP_MIN_NP2`] is taken as free: its share is at most `π·|n_p|/2` either way, and
/// `N₊·N₋` stays a normal `f32`.
#[inline(always)]
pub(crate) fn slice_visibility(
    minus: f32,
    plus: f32,
    nx: f32,
    ny: f32,
    nz: f32,
    d: [f32; 2],
) -> f32 {
    let b = nx * d[0] + ny * d[1];
    let a = nz.max(0.0);
    let may_clamp = a * a + b * b >= CLAMP_MIN_NP2;
    // The horizon direction of each side: the slope's, or the tangent plane's where that is
    // higher (`−t·a > b_s`, b_s = ±b).
    let (cp, sp) = if may_clamp && -plus * a > b {
        (a, -b)
    } else {
        (1.0, plus)
    };
    let (cm, sm) = if may_clamp && -minus * a > -b {
        (a, b)
    } else {
        (1.0, minus)
    };
    let (np, nm) = (cp * cp + sp * sp, cm * cm + sm * sm);
    let (x, y) = (cm * cp + sm * sp, sm * cp - sp * cm);
    let (ax, ay) = (x.abs(), y.abs());
    let big = ay > ax;
    // `min` and `max`, not a choice by `big`: the compiler turns `if big { ax / ay } else
    // { ay / ax }` into both divisions and both polynomials, then picks one. (Neither is NaN:
    // a free side's direction is `(1, t)`, a clamped one's is at least 10⁻⁶ long.)
    let (num, den) = (ax.min(ay), ax.max(ay));
    // The two divisions need only the two directions, so they run side by side, and beside
    // the arctangent's octant logic.
    let inv_nn = 1.0 / (np * nm);
    let ratio = num / den;
    let poly = atan_poly(ratio * ratio);
    // atan2(y, x) = ±(o + k·ratio·P), signed like y: o = π/2, k = −1 for |y| > |x| (the
    // reflection about π/4), then o → π − o, k → −k for x < 0.
    let off = if big {
        FRAC_PI_2
    } else if x < 0.0 {
        PI
    } else {
        0.0
    };
    let half_b = if y.is_sign_negative() {
        -0.5 * b
    } else {
        0.5 * b
    };
    let slope = if big != (x < 0.0) { -half_b } else { half_b } * ratio;
    let free = cp * (a * cp - b * sp) * (nm * inv_nn) + cm * (a * cm + b * sm) * (np * inv_nn);
    // V = ½·free + ½·b·atan2(y, x): everything but the polynomial is ready before it.
    slope.mul_add(poly, 0.5 * free + half_b * off)
}

/// The smallest `|n_p|² = a² + b²` for which a side's horizon may be clamped to the tangent
/// plane in [`slice_visibility`]: the product `N₊·N₋ ≥ 10⁻²⁴` stays a normal `f32` (whose
/// smallest is 1.2·10⁻³⁸), and so does the ratio's divisor `max(|x|, |y|) ≥ 10⁻¹²/√2`; the
/// sides below it (`|n_p| < 10⁻⁶`) contribute at most `π/2·10⁻⁶` whichever form they take.
pub(crate) const CLAMP_MIN_NP2: f32 = 1e-12;

/// [`slice_visibility`] and the slice's share of the bent-normal integral (x, y, z).
///
/// Each side needs only `sin h` and `cos h` of its horizon angle: `1/√(1 + t²)` and
/// `t/√(1 + t²)` for the free horizon, `cos γ_s` and `−sin γ_s` where it is clamped to the
/// tangent plane. Whether it is clamped is decided as [`slice_visibility`] decides it
/// (`−t·a > b_s`, no arctangent), so the two agree side by side.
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
    let (np, cg, sg) = project(nx, ny, nz, d);
    let (a, b) = (nz.max(0.0), nx * d[0] + ny * d[1]);
    let may_clamp = a * a + b * b >= CLAMP_MIN_NP2;
    // `(sin h, cos h)` of the side whose slope is `t`, `b_s = ±b`, `sin γ_s = ±sin γ`.
    let side = |t: f32, b_s: f32, sg_s: f32| {
        if may_clamp && -t * a > b_s {
            (cg, -sg_s)
        } else {
            let sh = (1.0 / (1.0 + t * t)).sqrt();
            (sh, t * sh)
        }
    };
    let (shp, chp) = side(plus, b, sg);
    let (shm, chm) = side(minus, -b, -sg);
    let (xp, zp) = xz(shp, chp, cg, sg);
    let (xm, zm) = xz(shm, chm, cg, -sg);
    let x = np * (xp - xm);
    // The visibility as `slice_visibility` computes it, so that asking for the bent normals
    // changes no AO.
    let v = slice_visibility(minus, plus, nx, ny, nz, d);
    (v, [x * d[0], x * d[1], np * (zp + zm)])
}
