use super::direction::{Direction, FillTo};
use super::driver::direction_horizons;
use super::layout::{plane_to_strips, StripValue, UNIT_STEP};
use super::sweep::{NO_HORIZON, SENTINEL};
use super::visibility::{atan_poly, slice_visibility, slice_visibility_bent};
use super::*;
use crate::simd::{Isa, Portable, SimdLevel};
use crate::Wrap;

/// Runs `f` with every level this CPU supports (a note for each one it lacks).
fn on_every_level(mut f: impl FnMut(Isa)) {
    for level in SimdLevel::ALL {
        if level.is_supported() {
            f(Isa::new(level));
        } else {
            println!("{level}: not supported by this CPU, skipped");
        }
    }
}

fn random_field(w: usize, h: usize, seed: u64, amp: f32) -> ScalarMap {
    let mut s = seed;
    ScalarMap::from_fn(w, h, |_, _| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 40) as f32 / (1u64 << 24) as f32) * amp
    })
    .unwrap()
}

/// The height field in the direction's layout.
fn layout_of(height: &ScalarMap, dir: &Direction) -> Vec<f32> {
    plane_to_strips(
        height.data(),
        height.width(),
        height.height(),
        !dir.steep,
        0.0,
    )
}

/// The sample table of the lines `c0 .. c0 + LANES` (`z[t·LANES + l]`, every sample `t` of the
/// direction) and the texel of every output sample (`texel[m·LANES + l]`), from
/// [`Direction::fill`].
fn table(dir: &Direction, heights: &[f32], c0: isize) -> (Vec<f32>, Vec<Option<usize>>) {
    let total = dir.samples();
    let len = (dir.warm + dir.major + 1) * LANES;
    let (mut fwd, mut bwd) = (vec![0.0; len], vec![0.0; len]);
    let mut first = vec![0; dir.major];
    let to = FillTo::Sweeps {
        fwd: &mut fwd,
        bwd: &mut bwd,
    };
    dir.fill(Portable, heights, c0, 0..total, to, &mut first);
    // The one-buffer fill holds the same samples in order, between two sentinels.
    let mut line = vec![f32::NAN; (total + 2) * LANES];
    let mut first_line = vec![0; dir.major];
    let to = FillTo::Line(&mut line);
    dir.fill(Portable, heights, c0, 0..total, to, &mut first_line);
    assert_eq!(first_line, first);
    assert!(line[..LANES].iter().all(|&v| v == SENTINEL));
    assert!(line[(total + 1) * LANES..].iter().all(|&v| v == SENTINEL));
    let mut z = vec![f32::NAN; total * LANES];
    for t in 0..total {
        let src = if t < dir.warm + dir.major {
            &fwd[(t + 1) * LANES..(t + 2) * LANES]
        } else {
            &bwd[(total - t) * LANES..(total - t + 1) * LANES]
        };
        z[t * LANES..(t + 1) * LANES].copy_from_slice(src);
        assert_eq!(src, &line[(t + 1) * LANES..(t + 2) * LANES]);
        if t >= dir.warm {
            // Both buffers hold the samples of the image.
            let b = &bwd[(total - t) * LANES..(total - t + 1) * LANES];
            assert_eq!(src, b);
        }
    }
    let mut texel = vec![None; dir.major * LANES];
    for m in 0..dir.major {
        for l in 0..LANES {
            let t = dir.texel(m, c0 + l as isize);
            if first[m] != usize::MAX {
                assert_eq!(
                    t,
                    Some(dir.strips.index(m, first[m] + l)),
                    "contiguous run at m={m}"
                );
            }
            texel[m * LANES + l] = t;
        }
    }
    (z, texel)
}

/// Brute force along the sampled lines of `dir`: for every texel, the largest slope over all
/// samples behind (forward side) and ahead (backward side) within `radius`.
fn brute_force(height: &ScalarMap, dir: &Direction, radius: f32) -> (Vec<f32>, Vec<f32>) {
    let layout = layout_of(height, dir);
    let mut minus = vec![f32::NAN; layout.len()];
    let mut plus = vec![f32::NAN; layout.len()];
    let total = dir.samples();
    let mut c0 = dir.c_lo;
    while c0 < dir.c_lo + dir.count as isize {
        let (z, texel) = table(dir, &layout, c0);
        for l in 0..LANES {
            let zl: Vec<f32> = (0..total).map(|t| z[t * LANES + l]).collect();
            for m in 0..dir.major {
                let Some(p) = texel[m * LANES + l] else {
                    continue;
                };
                let t = dir.warm + m;
                let best = |range: &mut dyn Iterator<Item = usize>| {
                    let mut best = (f32::NEG_INFINITY, 0.0f32);
                    for u in range {
                        if zl[u] == SENTINEL {
                            continue;
                        }
                        let d = (t as f32 - u as f32).abs() * dir.step;
                        if d > radius * (1.0 + 1e-6) {
                            continue;
                        }
                        let dz = zl[u] - zl[t];
                        if dz / d > best.0 {
                            best = (dz / d, d);
                        }
                    }
                    if best.0 == f32::NEG_INFINITY {
                        NO_HORIZON
                    } else {
                        best.0.clamp(NO_HORIZON, -NO_HORIZON)
                    }
                };
                // Forward sweep: from the first sample (Repeat: one period before) to t.
                minus[p] = best(&mut (0..t));
                // Backward: everything after t up to the end of the table.
                plus[p] = best(&mut (t + 1..total));
            }
        }
        c0 += LANES as isize;
    }
    (minus, plus)
}

#[test]
fn hull_sweep_matches_brute_force() {
    for (w, h) in [(37usize, 29usize), (16, 40), (45, 21)] {
        let field = random_field(w, h, (w * h) as u64, 12.0);
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            for (k, dirs) in [
                (0, 8),
                (1, 8),
                (2, 8),
                (3, 8),
                (5, 8),
                (7, 12),
                (4, 8),
                (1, 7),
            ] {
                // The brute force always reads a full period of warm-up (Repeat), so it also
                // checks that the shorter warm-up of a finite radius loses nothing.
                let full = Direction::new(k, dirs, w, h, wrap, f32::INFINITY);
                // Radius 1 leaves the diagonals a window of no sample at all.
                for radius in [f32::INFINITY, 6.0, 2.5, 1.0] {
                    let dir = Direction::new(k, dirs, w, h, wrap, radius);
                    let layout = layout_of(&field, &dir);
                    let (bm, bp) = brute_force(&field, &full, radius);
                    let mut scalar = None;
                    on_every_level(|isa| {
                        let mut minus = vec![f32::NAN; layout.len()];
                        let mut plus = vec![f32::NAN; layout.len()];
                        direction_horizons(isa, &layout, &dir, &mut minus, &mut plus);
                        for (a, b) in minus.iter().zip(&bm).chain(plus.iter().zip(&bp)) {
                            if a.is_nan() && b.is_nan() {
                                continue; // row padding: no texel
                            }
                            assert!(
                                (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                                "{wrap} k={k}/{dirs} r={radius} {}: sweep {a}, brute force {b}",
                                isa.level()
                            );
                        }
                        // Every level's horizons are the scalar level's, bit for bit.
                        let bits: Vec<u32> =
                            minus.iter().chain(&plus).map(|v| v.to_bits()).collect();
                        let scalar = scalar.get_or_insert_with(|| bits.clone());
                        assert!(
                            *scalar == bits,
                            "{wrap} k={k}/{dirs} r={radius} {}",
                            isa.level()
                        );
                    });
                }
            }
        }
    }
}

#[test]
fn every_texel_is_covered_once_per_direction() {
    for wrap in [Wrap::Repeat, Wrap::Clamp] {
        for (w, h) in [(1usize, 1usize), (2, 3), (13, 5), (5, 13), (40, 19)] {
            for k in 0..10 {
                for radius in [f32::INFINITY, 3.0] {
                    let dir = Direction::new(k, 10, w, h, wrap, radius);
                    let heights = plane_to_strips(&vec![0.0; w * h], w, h, !dir.steep, 0.0);
                    let is_texel = plane_to_strips(&vec![1.0; w * h], w, h, !dir.steep, 0.0);
                    let mut seen = vec![0u32; heights.len()];
                    let mut c0 = dir.c_lo;
                    while c0 < dir.c_lo + dir.count as isize {
                        let (_, texel) = table(&dir, &heights, c0);
                        for t in texel.into_iter().flatten() {
                            seen[t] += 1;
                        }
                        c0 += LANES as isize;
                    }
                    // Every texel once, the padding never.
                    assert!(
                        seen.iter().zip(&is_texel).all(|(&s, &t)| s as f32 == t),
                        "{wrap} {w}x{h} k={k}: {seen:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn the_arctangent_polynomial_is_accurate() {
    // `atan x = x·P(x²)` on `|x| ≤ 1`, the ratios the visibility takes it of.
    let mut worst = 0.0f64;
    for i in -100_000..=100_000 {
        let x = i as f32 * 1e-5;
        worst = worst.max(((x * atan_poly(x * x)) as f64 - (x as f64).atan()).abs());
    }
    assert!(worst < 2e-7, "max error {worst}");
}

/// The horizon slopes of the slice tests: none to overhead.
const SLICE_SLOPES: [f32; 12] = [
    NO_HORIZON, -40.0, -3.0, -1.0, -0.6, -0.1, 0.0, 0.2, 0.9, 1.0, 1.7, 30.0,
];

/// The unit normals of the slice tests: facing along, across and away from a slice, below the
/// horizon, and almost perpendicular to the slices along x (`|n_p|` about 10⁻⁷).
fn slice_normals() -> impl Iterator<Item = [f32; 3]> {
    [
        (0.0f32, 0.0f32, 1.0f32),
        (0.3, -0.2, 0.93),
        (-0.7, 0.1, 0.7),
        (0.9, 0.4, 0.17),
        (1.0, 0.0, 0.0),
        (0.0, -1.0, 0.0),
        (0.6, 0.0, -0.8),
        (0.0, 0.0, -1.0),
        (1.0e-7, 1.0, 0.0),
        (1.0e-7, -1.0, 1.0e-7),
    ]
    .into_iter()
    .map(|(x, y, z)| {
        let l = (x * x + y * y + z * z).sqrt();
        [x / l, y / l, z / l]
    })
}

/// A slice's share of the bent-normal integral against the definition, by quadrature in
/// `f64`: per side, `|n_p|·∫₀ʰ ω(θ)·cos(θ − γ_s)·sin θ dθ` with `ω = (sin θ, cos θ)` in the
/// slice plane's `(d, z)` axes and `h` the horizon angle from the zenith clamped to the
/// normal's hemisphere; the side `−d` mirrored.
#[test]
fn slice_bent_integral_matches_quadrature() {
    use std::f64::consts::FRAC_PI_2 as HALF_PI;
    let reference = |minus: f64, plus: f64, n: [f64; 3], d: [f64; 2]| {
        let nd = n[0] * d[0] + n[1] * d[1];
        let nz = n[2].max(0.0);
        let np = (nd * nd + nz * nz).sqrt();
        let g = nd.atan2(nz);
        // (∫ sin θ·w, ∫ cos θ·w) with w = cos(θ − γ_s)·sin θ, by the midpoint rule.
        let side = |t: f64, g: f64| {
            let h = (HALF_PI - t.atan()).min(g + HALF_PI);
            let steps = 4_000;
            let (mut x, mut z) = (0.0, 0.0);
            for i in 0..steps {
                let th = (i as f64 + 0.5) / steps as f64 * h;
                let w = (th - g).cos() * th.sin() * h / steps as f64;
                (x, z) = (x + th.sin() * w, z + th.cos() * w);
            }
            (x, z)
        };
        let ((xp, zp), (xm, zm)) = (side(plus, g), side(minus, -g));
        let x = np * (xp - xm);
        [x * d[0], x * d[1], np * (zp + zm)]
    };
    for n in slice_normals() {
        for k in 0..4 {
            let phi = k as f32 * std::f32::consts::PI / 4.0 + 0.3;
            let d = [phi.cos(), phi.sin()];
            for &minus in &SLICE_SLOPES {
                for &plus in &SLICE_SLOPES {
                    let (_, got) = slice_visibility_bent(minus, plus, n[0], n[1], n[2], d);
                    let want = reference(
                        minus as f64,
                        plus as f64,
                        n.map(|c| c as f64),
                        d.map(|c| c as f64),
                    );
                    for c in 0..3 {
                        assert!(
                            (got[c] as f64 - want[c]).abs() < 1e-5,
                            "n={n:?} d={d:?} t=({minus}, {plus}): {got:?} vs {want:?}"
                        );
                    }
                }
            }
        }
    }
}

/// A slice's visibility against the definition, in `f64`: the normal projected on the slice
/// plane, its angle `γ` from the zenith, each side's horizon clamped to the normal's
/// hemisphere, and `|n_p|·Σ ¼·(−cos(2h − γ_s) + cos γ_s + 2h·sin γ_s)`; normals facing along,
/// across and away from the slice, below the horizon, and horizons from none to overhead.
#[test]
fn slice_visibility_matches_its_definition() {
    let reference = |minus: f64, plus: f64, n: [f64; 3], d: [f64; 2]| {
        let nd = n[0] * d[0] + n[1] * d[1];
        let nz = n[2].max(0.0);
        let np = (nd * nd + nz * nz).sqrt();
        if np == 0.0 {
            return 0.0;
        }
        let g = nd.atan2(nz);
        let side = |t: f64, g: f64| {
            let h = (std::f64::consts::FRAC_PI_2 - t.atan()).min(g + std::f64::consts::FRAC_PI_2);
            0.25 * (-(2.0 * h - g).cos() + g.cos() + 2.0 * h * g.sin())
        };
        np * (side(plus, g) + side(minus, -g))
    };
    let mut worst = 0.0f64;
    for n in slice_normals() {
        for k in 0..8 {
            let phi = k as f32 * std::f32::consts::PI / 8.0;
            let d = [phi.cos(), phi.sin()];
            for &minus in &SLICE_SLOPES {
                for &plus in &SLICE_SLOPES {
                    let got = slice_visibility(minus, plus, n[0], n[1], n[2], d) as f64;
                    let want = reference(
                        minus as f64,
                        plus as f64,
                        n.map(|c| c as f64),
                        d.map(|c| c as f64),
                    );
                    let err = (got - want).abs();
                    worst = worst.max(err);
                    assert!(
                        err < 2e-6,
                        "n={n:?} d={d:?} t=({minus}, {plus}): {got} vs {want}"
                    );
                    // With the bent normals asked for, the same visibility.
                    let (with_bent, _) = slice_visibility_bent(minus, plus, n[0], n[1], n[2], d);
                    assert_eq!(with_bent, got as f32);
                }
            }
        }
    }
    println!("largest difference from the definition: {worst:e}");
}

/// The fused pass (visibility added per line group) against the horizon planes with the
/// visibility integral applied texel by texel afterwards.
#[test]
fn fused_visibility_matches_the_planes() {
    // The first size rebuilds the second layout; the second, a square of whole strips,
    // transposes the first one's planes in place.
    for (w, h) in [(45usize, 38usize), (48, 48)] {
        let field = random_field(w, h, 11, 6.0);
        let normals = NormalMap::from_fn(w, h, |x, y| {
            let a = (x as f32 * 0.7).sin() * 0.5;
            let b = (y as f32 * 0.4).cos() * 0.4;
            [a, b, 1.0]
        })
        .unwrap()
        .normalized();
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            for radius in [f32::INFINITY, 5.0] {
                let params = HorizonParams {
                    directions: 7,
                    radius,
                };
                let normals = normals.clone().with_wrap(wrap);
                let mut acc = vec![0.0f32; w * h];
                // The same with the normals as given, before the layout's fixed point.
                let mut exact = vec![0.0f32; w * h];
                let mut bent = [
                    vec![0.0f32; w * h],
                    vec![0.0f32; w * h],
                    vec![0.0f32; w * h],
                ];
                for k in 0..params.directions {
                    let dir = Direction::new(k, params.directions, w, h, wrap, radius);
                    let layout = layout_of(&field, &dir);
                    let mut minus = vec![f32::NAN; layout.len()];
                    let mut plus = vec![f32::NAN; layout.len()];
                    direction_horizons(
                        Isa::new(SimdLevel::Scalar),
                        &layout,
                        &dir,
                        &mut minus,
                        &mut plus,
                    );
                    for y in 0..h {
                        for x in 0..w {
                            let (m, i) = if dir.steep { (y, x) } else { (x, y) };
                            let t = dir.strips.index(m, i);
                            let given = normals.get(x, y);
                            let (a, _) = slice_visibility_bent(
                                minus[t], plus[t], given[0], given[1], given[2], dir.d,
                            );
                            exact[y * w + x] += a;
                            // The layout stores the renormalised normal in 16-bit fixed point.
                            let [nx, ny, nz] = crate::normal_map::unit_or(given, [0.0, 0.0, 1.0])
                                .map(|c| <i16 as StripValue>::store(c) as f32 * UNIT_STEP);
                            let (a, b) =
                                slice_visibility_bent(minus[t], plus[t], nx, ny, nz, dir.d);
                            acc[y * w + x] += a;
                            for (p, v) in bent.iter_mut().zip(b) {
                                p[y * w + x] += v;
                            }
                        }
                    }
                }
                let inv = 1.0 / params.directions as f32;
                let expected: Vec<f32> = acc.iter().map(|a| (a * inv).clamp(0.0, 1.0)).collect();
                on_every_level(|isa| {
                    let (ao, (ao2, bn)) = crate::simd::with_level(isa.level(), || {
                        (
                            horizon_ao(&field, &normals, &params).unwrap(),
                            horizon_ao_with_bent_normals(&field, &normals, &params).unwrap(),
                        )
                    });
                    for (i, e) in expected.iter().enumerate() {
                        let (x, y) = (i % w, i / w);
                        assert!(
                            (ao.get(x, y) - e).abs() < 1e-6,
                            "{w}x{h} {wrap} r={radius} ({x},{y})"
                        );
                        assert!(
                            (ao2.get(x, y) - e).abs() < 1e-6,
                            "{w}x{h} {wrap} r={radius} ({x},{y})"
                        );
                        // The fixed point moves the AO by about its own step (3.1·10⁻⁵), what a
                        // 16-bit normal map's quantisation does too; a hundredth of an 8-bit
                        // output's step.
                        let unquantised = (exact[i] * inv).clamp(0.0, 1.0);
                        assert!(
                            (ao.get(x, y) - unquantised).abs() < 4e-5,
                            "{wrap} r={radius} ({x},{y}): {} against {unquantised}",
                            ao.get(x, y)
                        );
                        let l = bent.iter().map(|p| p[i] * p[i]).sum::<f32>().sqrt();
                        let got = bn.get(x, y);
                        for c in 0..3 {
                            assert!(
                                (got[c] - bent[c][i] / l).abs() < 1e-5,
                                "{wrap} bent ({x},{y})"
                            );
                        }
                    }
                });
            }
        }
    }
}

#[test]
fn the_first_bad_height_in_the_map_is_the_one_reported() {
    // Three of the check's chunks of 65 536 values and a part: bad values in the second,
    // third and fourth chunks (the first of them is the one reported), and a field with
    // only a NaN, at its very end.
    let (w, h) = (600, 400);
    let normals = NormalMap::flat(w, h).unwrap();
    let reported = |field: &ScalarMap| match check_inputs(field, &normals) {
        Err(Error::InvalidParameter { name, value, .. }) => {
            assert_eq!(name, "height");
            value
        }
        other => panic!("expected an error about the height, got {other:?}"),
    };
    let mut field = random_field(w, h, 5, 3.0);
    assert!(check_inputs(&field, &normals).is_ok());
    field.data_mut()[100_000] = 3e20;
    field.data_mut()[150_000] = f32::INFINITY;
    field.data_mut()[200_000] = f32::NAN;
    assert_eq!(reported(&field), 3e20f32 as f64);
    let mut field = random_field(w, h, 6, 3.0);
    field.data_mut()[w * h - 1] = f32::NAN;
    assert!(reported(&field).is_nan());
}
