//! Horizon AO against its properties and against the ray-traced reference.

use aomap::combined::CombinedParams;
use aomap::horizon::{horizon_ao, horizon_ao_with_bent_normals, HorizonParams};
use aomap::raytrace::{raytrace_ao, RaytraceParams};
use aomap::simd::{with_level, SimdLevel};
use aomap::{Error, NormalMap, ScalarMap, Wrap};
use std::f32::consts::TAU;

/// Runs `f` with the library on every SIMD level this CPU supports, printing a note for each
/// level it lacks.
fn on_every_level(f: impl Fn(SimdLevel)) {
    for level in SimdLevel::ALL {
        if level.is_supported() {
            with_level(level, || f(level));
        } else {
            println!("{level}: not supported by this CPU, skipped");
        }
    }
}

/// A periodic field of bumps, a diagonal ridge and a pit (all periods divide `n`).
fn synthetic(n: usize) -> ScalarMap {
    let p = n as f32;
    ScalarMap::from_fn(n, n, |x, y| {
        let (x, y) = (x as f32, y as f32);
        let bumps = 2.5 * (TAU * x / (p / 2.0)).sin() * (TAU * y / (p / 4.0)).cos();
        let ridge = 5.0 * (0.5 + 0.5 * (TAU * (x - y) / p).cos()).powi(6);
        let pit = -8.0
            * (0.5 + 0.5 * (TAU * (x - 0.3 * p) / p).cos()).powi(16)
            * (0.5 + 0.5 * (TAU * (y - 0.6 * p) / p).cos()).powi(16);
        bumps + ridge + pit
    })
    .unwrap()
}

/// Normals from central differences of a periodic height: `normalize(−∂h/∂x, +∂h/∂row, 1)`.
fn normals_of(h: &ScalarMap) -> NormalMap {
    let (w, ht) = (h.width(), h.height());
    NormalMap::from_fn(w, ht, |x, y| {
        let hx = (h.get((x + 1) % w, y) - h.get((x + w - 1) % w, y)) * 0.5;
        let hr = (h.get(x, (y + 1) % ht) - h.get(x, (y + ht - 1) % ht)) * 0.5;
        let l = (hx * hx + hr * hr + 1.0).sqrt();
        [-hx / l, hr / l, 1.0 / l]
    })
    .unwrap()
}

fn pearson(a: &[f32], b: &[f32]) -> f64 {
    let n = a.len() as f64;
    let ma = a.iter().map(|&v| v as f64).sum::<f64>() / n;
    let mb = b.iter().map(|&v| v as f64).sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (dx, dy) = (x as f64 - ma, y as f64 - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    sab / (saa * sbb).sqrt()
}

fn mae(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).abs())
        .sum::<f64>()
        / a.len() as f64
}

#[test]
fn flat_field_is_unoccluded_by_both_methods() {
    on_every_level(|level| {
        println!("{level}");
        let h = ScalarMap::filled(19, 11, 3.5).unwrap();
        let n = NormalMap::flat(19, 11).unwrap();
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let n = n.clone().with_wrap(wrap);
            for radius in [f32::INFINITY, 4.0] {
                let p = HorizonParams {
                    directions: 12,
                    radius,
                };
                let ao = horizon_ao(&h, &n, &p).unwrap();
                assert!(
                    ao.data().iter().all(|&v| v == 1.0),
                    "{wrap}: {:?}",
                    ao.min_max()
                );
                let (ao2, bent) = horizon_ao_with_bent_normals(&h, &n, &p).unwrap();
                assert_eq!(ao, ao2);
                for i in 0..19 * 11 {
                    let b = [bent.x()[i], bent.y()[i], bent.z()[i]];
                    assert!(b[0].abs() < 1e-6 && b[1].abs() < 1e-6 && (b[2] - 1.0).abs() < 1e-6);
                }
            }
            let rp = RaytraceParams {
                rays: 16,
                radius: 8.0,
                seed: 1,
            };
            let ao = raytrace_ao(&h, &n, &rp).unwrap();
            assert!(ao.data().iter().all(|&v| v == 1.0));
        }
    });
}

#[test]
fn a_pit_is_darker_inside_and_values_stay_in_range() {
    on_every_level(|level| {
        println!("{level}");
        let size = 33;
        let c = 16.0;
        let h = ScalarMap::from_fn(size, size, |x, y| {
            let r2 = (x as f32 - c).powi(2) + (y as f32 - c).powi(2);
            if r2 <= 4.0 {
                -6.0
            } else {
                0.0
            }
        })
        .unwrap();
        let n = NormalMap::flat(size, size).unwrap();
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let n = n.clone().with_wrap(wrap);
            let ao = horizon_ao(
                &h,
                &n,
                &HorizonParams {
                    directions: 16,
                    radius: 10.0,
                },
            )
            .unwrap();
            assert!(ao.data().iter().all(|v| (0.0..=1.0).contains(v)));
            let inside = ao.get(16, 16);
            assert!(inside < 0.3, "{wrap}: centre of the pit {inside}");
            assert_eq!(ao.get(2, 2), 1.0);
            let rt = raytrace_ao(
                &h,
                &n,
                &RaytraceParams {
                    rays: 64,
                    radius: 10.0,
                    seed: 5,
                },
            )
            .unwrap();
            assert!(rt.data().iter().all(|v| (0.0..=1.0).contains(v)));
            println!(
                "{wrap}: pit centre horizon {inside}, ray traced {}",
                rt.get(16, 16)
            );
            assert!(rt.get(16, 16) < 0.3 && rt.get(2, 2) == 1.0);
            assert!((rt.get(16, 16) - inside).abs() < 0.1);
        }
        // A trench along the columns: darker at its floor than beside it.
        let h = ScalarMap::from_fn(
            32,
            32,
            |x, _| if (15..=16).contains(&x) { -5.0 } else { 0.0 },
        )
        .unwrap();
        let n = NormalMap::flat(32, 32).unwrap();
        let ao = horizon_ao(&h, &n, &HorizonParams::default()).unwrap();
        assert!(
            ao.get(15, 7) < 0.7 && ao.get(3, 7) > 0.99,
            "{} {}",
            ao.get(15, 7),
            ao.get(3, 7)
        );
    });
}

#[test]
fn horizon_agrees_with_ray_tracing() {
    on_every_level(|level| {
        println!("{level}");
        let h = synthetic(64);
        let n = normals_of(&h);
        let radius = 16.0;
        let ao = horizon_ao(
            &h,
            &n,
            &HorizonParams {
                directions: 16,
                radius,
            },
        )
        .unwrap();
        let rt = raytrace_ao(
            &h,
            &n,
            &RaytraceParams {
                rays: 64,
                radius,
                seed: 11,
            },
        )
        .unwrap();
        let r = pearson(ao.data(), rt.data());
        let e = mae(ao.data(), rt.data());
        println!("64², 16 directions vs 64 rays: Pearson r = {r:.4}, MAE = {e:.4}");
        assert!(r >= 0.95, "Pearson r = {r}");
        assert!(e < 0.04, "MAE = {e}");
    });
}

/// The accuracy measurement quoted in `docs/horizon.md` (slow: run in release with
/// `cargo test --release -p aomap --test horizon -- --ignored --nocapture`).
#[test]
#[ignore]
fn accuracy_report() {
    let h = synthetic(128);
    let n = normals_of(&h);
    for radius in [16.0f32, 32.0] {
        let rt = raytrace_ao(
            &h,
            &n,
            &RaytraceParams {
                rays: 1024,
                radius,
                seed: 3,
            },
        )
        .unwrap();
        for directions in [8, 16, 24, 32, 64] {
            let ao = horizon_ao(&h, &n, &HorizonParams { directions, radius }).unwrap();
            println!(
                "128², radius {radius}, {directions} directions vs 1024 rays: r = {:.4}, MAE = {:.4}, mean {:.4} vs {:.4}",
                pearson(ao.data(), rt.data()),
                mae(ao.data(), rt.data()),
                ao.mean(),
                rt.mean()
            );
        }
    }
}

#[test]
fn default_radii_agree() {
    let radius = HorizonParams::default().radius;
    assert_eq!(radius, 32.0);
    assert_eq!(radius, RaytraceParams::default().radius);
    assert_eq!(radius, CombinedParams::default().horizon.radius);
    assert_eq!(radius, aomap::combined::DEFAULT_RADIUS);
}

#[test]
fn invalid_parameters_are_errors() {
    let h = ScalarMap::filled(4, 4, 0.0).unwrap();
    let n = NormalMap::flat(4, 4).unwrap();
    let bad =
        |p: HorizonParams| matches!(horizon_ao(&h, &n, &p), Err(Error::InvalidParameter { .. }));
    assert!(bad(HorizonParams {
        directions: 0,
        ..Default::default()
    }));
    for radius in [0.0, -1.0, f32::NAN, f32::NEG_INFINITY] {
        assert!(bad(HorizonParams {
            radius,
            ..Default::default()
        }));
    }
    for (rays, radius) in [(0, 4.0), (4, 0.0), (4, f32::NAN), (4, f32::NEG_INFINITY)] {
        let p = RaytraceParams {
            rays,
            radius,
            ..Default::default()
        };
        assert!(matches!(
            raytrace_ao(&h, &n, &p),
            Err(Error::InvalidParameter { .. })
        ));
    }
    // Mismatched sizes and non-finite heights.
    let n2 = NormalMap::flat(4, 5).unwrap();
    assert!(horizon_ao(&h, &n2, &HorizonParams::default()).is_err());
    assert!(raytrace_ao(&h, &n2, &RaytraceParams::default()).is_err());
    let hn = ScalarMap::from_vec(2, 1, vec![0.0, f32::NAN]).unwrap();
    let n1 = NormalMap::flat(2, 1).unwrap();
    assert!(horizon_ao(&hn, &n1, &HorizonParams::default()).is_err());
}

#[test]
fn tiny_images_do_not_panic() {
    on_every_level(|level| {
        println!("{level}");
        for (w, ht) in [(1usize, 1usize), (2, 3), (3, 2), (1, 7)] {
            let h = ScalarMap::from_fn(w, ht, |x, y| (x * 3 + y) as f32).unwrap();
            let n = normals_of(&h);
            for wrap in [Wrap::Repeat, Wrap::Clamp] {
                let n = n.clone().with_wrap(wrap);
                let p = HorizonParams {
                    directions: 7,
                    radius: 3.0,
                };
                let (ao, bent) = horizon_ao_with_bent_normals(&h, &n, &p).unwrap();
                assert!(ao.data().iter().all(|v| (0.0..=1.0).contains(v)));
                assert!(bent.z().iter().all(|v| v.is_finite()));
                let rt = raytrace_ao(
                    &h,
                    &n,
                    &RaytraceParams {
                        rays: 5,
                        radius: 3.0,
                        seed: 0,
                    },
                )
                .unwrap();
                assert!(rt.data().iter().all(|v| (0.0..=1.0).contains(v)));
            }
        }
    });
}

#[test]
fn bent_normals_lean_away_from_a_wall() {
    on_every_level(|level| {
        println!("{level}");
        // A step up towards +x: the texels at its foot see more of the sky towards −x.
        let h = ScalarMap::from_fn(32, 8, |x, _| if x >= 16 { 6.0 } else { 0.0 }).unwrap();
        let n = NormalMap::flat(32, 8).unwrap().with_wrap(Wrap::Clamp);
        let p = HorizonParams {
            directions: 16,
            radius: f32::INFINITY,
        };
        let (ao, bent) = horizon_ao_with_bent_normals(&h, &n, &p).unwrap();
        let i = 3 * 32 + 14;
        assert!(ao.data()[i] < 0.95);
        assert!(bent.x()[i] < -0.05, "bent x = {}", bent.x()[i]);
        assert!(bent.y()[i].abs() < 0.05);
    });
}

/// The horizon AO and bent normals of every level equal the scalar level's bit for bit (the
/// kernels do the same IEEE operations in the same order), and repeat exactly.
#[test]
fn every_level_matches_the_scalar_level_bit_for_bit() {
    let bits = |(ao, bent): &(ScalarMap, NormalMap)| -> Vec<u32> {
        [ao.data(), bent.x(), bent.y(), bent.z()]
            .iter()
            .flat_map(|p| p.iter().map(|v| v.to_bits()))
            .collect()
    };
    let fields = [
        synthetic(64),
        aomap_synth::generate(aomap_synth::Kind::Rock, 97, 41, 3),
        aomap_synth::generate(aomap_synth::Kind::Bricks, 33, 70, 4),
    ];
    for h in &fields {
        let n = normals_of(h);
        for wrap in [Wrap::Repeat, Wrap::Clamp] {
            let n = n.clone().with_wrap(wrap);
            for (directions, radius) in [(16, 32.0), (7, f32::INFINITY), (5, 5.5)] {
                let p = HorizonParams { directions, radius };
                let run = || horizon_ao_with_bent_normals(h, &n, &p).unwrap();
                let scalar = bits(&with_level(SimdLevel::Scalar, run));
                on_every_level(|level| {
                    let what = format!("{level}, {}x{}, {wrap}, {p:?}", h.width(), h.height());
                    assert!(bits(&run()) == scalar, "{what}: differs from scalar");
                    assert!(bits(&run()) == scalar, "{what}: not deterministic");
                });
            }
        }
    }
}
