//! Golden tests: the library's differential method against a deliberately naive `f64`
//! reference written here from the specification in `docs/differential.md` (per-texel loops,
//! no code shared with the library).

use aomap::differential::{differential_ao, DifferentialParams};
use aomap::{Convention, NormalMap, PackedData, PackedNormals, WithWrap, Wrap};

/// Deterministic pseudo-random numbers (SplitMix64), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// `n` random bytes.
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| (self.next_u64() & 0xff) as u8).collect()
    }
}

/// A random, not normalised normal map: x, y in [−1, 1], z in [0, 1].
fn random_map(w: usize, h: usize, seed: u64) -> NormalMap {
    let mut rng = Rng(seed);
    NormalMap::from_fn(w, h, |_, _| {
        [
            rng.range(-1.0, 1.0) as f32,
            rng.range(-1.0, 1.0) as f32,
            rng.range(0.0, 1.0) as f32,
        ]
    })
    .unwrap()
}

// ---------------------------------------------------------------------------------------------
// The naive reference.
// ---------------------------------------------------------------------------------------------

fn address(i: i64, n: usize, wrap: Wrap) -> usize {
    let n = n as i64;
    let j = match wrap {
        Wrap::Repeat => ((i % n) + n) % n,
        Wrap::Clamp => i.max(0).min(n - 1),
    };
    j as usize
}

fn texel(map: &NormalMap, col: i64, row: i64, wrap: Wrap) -> [f64; 3] {
    let c = address(col, map.width(), wrap);
    let r = address(row, map.height(), wrap);
    let n = map.get(c, r);
    [n[0] as f64, n[1] as f64, n[2] as f64]
}

/// Bilinear sample at texel-centre coordinates (u = column, v = row).
fn bilinear(map: &NormalMap, u: f64, v: f64, wrap: Wrap) -> [f64; 3] {
    let (u0, v0) = (u.floor(), v.floor());
    let (tx, ty) = (u - u0, v - v0);
    let (c0, r0) = (u0 as i64, v0 as i64);
    let mut out = [0.0; 3];
    for (dc, dr, wgt) in [
        (0, 0, (1.0 - tx) * (1.0 - ty)),
        (1, 0, tx * (1.0 - ty)),
        (0, 1, (1.0 - tx) * ty),
        (1, 1, tx * ty),
    ] {
        let t = texel(map, c0 + dc, r0 + dr, wrap);
        for k in 0..3 {
            out[k] += wgt * t[k];
        }
    }
    out
}

fn reference_ao(map: &NormalMap, step: f64, strength: f64, wrap: Wrap) -> Vec<f64> {
    let mut out = Vec::new();
    for row in 0..map.height() {
        for col in 0..map.width() {
            let (x, y) = (col as f64, row as f64);
            let n1 = bilinear(map, x - step, y, wrap);
            let n2 = bilinear(map, x + step, y, wrap);
            let n3 = bilinear(map, x, y - step, wrap);
            let n4 = bilinear(map, x, y + step, wrap);
            let du = (n2[0] - n1[0]) / 2.0;
            let dv = (n4[1] - n3[1]) / 2.0;
            // cross((s, 0, k·du), (0, s, k·dv))
            let a = [step, 0.0, strength * du];
            let b = [0.0, step, strength * dv];
            let cross = [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ];
            let len = (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt();
            let c = [cross[0] / len, cross[1] / len, cross[2] / len];
            let sat = |n: [f64; 3]| (c[0] * n[0] + c[1] * n[1] + c[2] * n[2]).clamp(0.0, 1.0);
            out.push((sat(n1) + sat(n2) + sat(n3) + sat(n4)) / 4.0);
        }
    }
    out
}

fn assert_matches_reference(map: &NormalMap, step: f32, strength: f32, wrap: Wrap) {
    let params = DifferentialParams { step, strength };
    let got = differential_ao(&WithWrap::new(map, wrap), &params).unwrap();
    let want = reference_ao(map, step as f64, strength as f64, wrap);
    assert_eq!(got.data().len(), want.len());
    for (i, (&g, &r)) in got.data().iter().zip(&want).enumerate() {
        assert!(
            (g as f64 - r).abs() <= 1e-5,
            "{}x{} step {step} strength {strength} {wrap}: texel {} (col {}, row {}) got {g}, reference {r}",
            map.width(),
            map.height(),
            i,
            i % map.width(),
            i / map.width()
        );
    }
}

const STEPS: [f32; 5] = [0.5, 1.0, 1.5, 3.0, 7.25];
const SIZES: [(usize, usize); 7] = [(1, 1), (2, 3), (3, 2), (5, 5), (16, 9), (9, 16), (33, 17)];

#[test]
fn matches_reference_on_random_maps() {
    let mut seed = 1;
    for (w, h) in SIZES {
        for step in STEPS {
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                for strength in [1.0, 2.5] {
                    seed += 1;
                    assert_matches_reference(&random_map(w, h, seed), step, strength, wrap);
                }
            }
        }
    }
}

#[test]
fn matches_reference_with_steps_larger_than_the_image() {
    for (w, h) in [(3, 2), (4, 7), (1, 5)] {
        for step in [8.0, 11.5, 100.25, 1000.0] {
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                assert_matches_reference(&random_map(w, h, 77), step, 1.0, wrap);
            }
        }
    }
}

#[test]
fn matches_reference_with_the_listing_strength() {
    // k = 1024 reproduces the paper's listing on a 1024² texture (see docs/differential.md).
    assert_matches_reference(&random_map(24, 20, 5), 1.0, 1024.0, Wrap::Repeat);
    assert_matches_reference(&random_map(24, 20, 6), 2.0, -3.0, Wrap::Clamp);
}

#[test]
fn matches_reference_on_decoded_8_bit_data() {
    let (w, h) = (31, 23);
    let bytes = Rng(99).bytes(w * h * 3);
    let map = NormalMap::from_interleaved_u8(w, h, 3, &bytes, Convention::OpenGl).unwrap();
    for step in STEPS {
        assert_matches_reference(&map, step, 1.0, Wrap::Repeat);
    }
}

#[test]
fn packed_rows_give_exactly_the_plane_result() {
    let mut rng = Rng(3);
    let (w, h) = (37, 29);
    for channels in [2usize, 3, 4] {
        let bytes: Vec<u16> = (0..w * h * channels)
            .map(|_| (rng.next_u64() & 0xffff) as u16)
            .collect();
        for conv in [Convention::OpenGl, Convention::DirectX] {
            let packed =
                PackedNormals::new(w, h, channels, PackedData::U16(bytes.clone()), conv).unwrap();
            let planes = packed.to_normal_map();
            for step in STEPS {
                for wrap in [Wrap::Repeat, Wrap::Clamp] {
                    let p = DifferentialParams {
                        step,
                        strength: 1.0,
                    };
                    assert_eq!(
                        differential_ao(&packed.clone().with_wrap(wrap), &p).unwrap(),
                        differential_ao(&planes.clone().with_wrap(wrap), &p).unwrap(),
                        "{channels} channels, {conv}, step {step}, {wrap}"
                    );
                }
            }
        }
    }
}

/// The multi-step mean over a packed map (rows decoded into each worker's cache, tasks of
/// bands of rows) against the same mean over its planes (rows read in place), on a map tall
/// enough for several tasks, with steps whose rows the cache must keep from row to row, and
/// steps too large for it.
#[test]
fn packed_rows_give_the_plane_result_for_several_steps_and_bands() {
    use aomap::differential::mean_differential_ao;
    let (w, h) = (40, 333);
    let bytes = Rng(11).bytes(w * h * 3);
    let packed = PackedNormals::new(w, h, 3, PackedData::U8(bytes), Convention::OpenGl).unwrap();
    let planes = packed.to_normal_map();
    for steps in [
        &[1.0f32, 2.0, 4.0][..],
        &[1.5, 3.0, 6.0],
        &[0.5, 16.0, 21.5],
    ] {
        let params: Vec<DifferentialParams> = steps
            .iter()
            .map(|&step| DifferentialParams {
                step,
                strength: 1.0,
            })
            .collect();
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            assert_eq!(
                mean_differential_ao(&packed.clone().with_wrap(wrap), &params).unwrap(),
                mean_differential_ao(&planes.clone().with_wrap(wrap), &params).unwrap(),
                "steps {steps:?}, {wrap}"
            );
        }
    }
}

/// Every SIMD level this CPU supports gives the scalar level's AO bit for bit (the row kernels
/// are the same code compiled per level, IEEE arithmetic in the same order), for whole and
/// fractional steps, plane and packed sources; a level the CPU lacks is skipped with a note.
#[test]
fn every_simd_level_matches_the_scalar_level_bit_for_bit() {
    use aomap::simd::{with_level, SimdLevel};
    let map = random_map(45, 23, 17);
    let bytes: Vec<u8> = (0..45 * 23 * 3).map(|i| (i * 37 % 251) as u8).collect();
    let packed = PackedNormals::new(45, 23, 3, PackedData::U8(bytes), Convention::OpenGl).unwrap();
    for wrap in [Wrap::Repeat, Wrap::Clamp] {
        for step in [1.0f32, 2.5, 7.0] {
            let p = DifferentialParams {
                step,
                ..DifferentialParams::default()
            };
            let run = || {
                let a = differential_ao(&WithWrap::new(&map, wrap), &p).unwrap();
                let b = differential_ao(&WithWrap::new(&packed, wrap), &p).unwrap();
                let bits =
                    |m: &aomap::ScalarMap| m.data().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
                (bits(&a), bits(&b))
            };
            let scalar = with_level(SimdLevel::Scalar, run);
            for level in SimdLevel::ALL {
                if !level.is_supported() {
                    println!("{level}: not supported by this CPU, skipped");
                    continue;
                }
                assert!(
                    with_level(level, run) == scalar,
                    "{level}, {wrap}, step {step}"
                );
            }
        }
    }
}
