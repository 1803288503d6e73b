//! Texels without data (the black gaps of atlas bakes, or outside a mask) neither occlude nor
//! are occluded: the valid region's AO is what it would be with flat texels there, and the gaps
//! get the fill value.

use aomap::packed::PackedData;
use aomap::{Convention, PackedNormals, ScalarMap, Wrap};
use aomap_pipeline::{compute, compute_covered, Extras, Method, Settings};
use aomap_synth::{self as synth, Kind};

const W: usize = 96;
const H: usize = 64;

/// Bumpy 8-bit normals with columns `x >= W/2` replaced by `gap` (or flat, for `None`).
fn half_map(gap: Option<[u8; 3]>) -> PackedNormals {
    let height = synth::generate(Kind::Cobbles, W, H, 4);
    let rgb = synth::normals_from_height(&height, Wrap::Clamp).to_rgb8(Convention::OpenGl);
    let mut data = rgb.clone();
    for y in 0..H {
        for x in W / 2..W {
            let i = 3 * (y * W + x);
            match gap {
                Some(v) => data[i..i + 3].copy_from_slice(&v),
                None => data[i..i + 3].copy_from_slice(&[128, 128, 255]),
            }
        }
    }
    PackedNormals::new(W, H, 3, PackedData::U8(data), Convention::OpenGl).unwrap()
}

fn settings(method: Method) -> Settings {
    Settings {
        method,
        wrap: aomap_pipeline::OrAuto::Fixed(Wrap::Clamp),
        radius: 16.0,
        rays: 32,
        ..Settings::default()
    }
}

/// Max difference between `a` and `b` over the left half.
fn left_diff(a: &ScalarMap, b: &ScalarMap) -> f32 {
    let mut d = 0.0f32;
    for y in 0..H {
        for x in 0..W / 2 {
            d = d.max((a.get(x, y) - b.get(x, y)).abs());
        }
    }
    d
}

#[test]
fn black_texels_get_the_fill_and_do_not_darken_the_rest() {
    let black = half_map(Some([0, 0, 0]));
    let flat = half_map(None);
    for method in [
        Method::Differential,
        Method::Horizon,
        Method::Raytrace,
        Method::Combined,
    ] {
        let s = settings(method);
        let got = compute(&s, &black, Extras::default()).unwrap();
        assert_eq!(got.no_data, W / 2 * H, "{method}");
        // What the left half would get with flat texels on the right, where the normals are
        // decoded the same way (planes, not the 8-bit code of a flat normal).
        let mut planes = flat.to_normal_map();
        let (xs, ys, zs) = planes.planes_mut();
        for y in 0..H {
            for x in W / 2..W {
                let i = y * W + x;
                (xs[i], ys[i], zs[i]) = (0.0, 0.0, 1.0);
            }
        }
        let reference = compute(&s, &planes, Extras::default()).unwrap();
        let d = left_diff(&got.ao, &reference.ao);
        assert!(d <= 1e-6, "{method}: the valid half differs by {d}");
        for y in 0..H {
            for x in W / 2..W {
                assert_eq!(got.ao.get(x, y), 1.0, "{method} at ({x}, {y})");
            }
        }
    }
}

#[test]
fn a_mask_marks_gaps_and_the_fill_value_is_exact_after_the_levels() {
    let map = half_map(None);
    let mask = ScalarMap::from_fn(W, H, |x, _| if x < W / 2 { 1.0 } else { 0.0 }).unwrap();
    let mut s = settings(Method::Horizon);
    s.post.fill = 0.25;
    s.post.invert = true;
    let got = compute_covered(&s, &map, Some(&mask), Extras::default()).unwrap();
    assert_eq!(got.no_data, W / 2 * H);
    assert!(got.ao.get(W - 1, 0) == 0.25 && got.ao.get(W / 2, H - 1) == 0.25);
    let small = ScalarMap::filled(W, H - 1, 1.0).unwrap();
    let err = compute_covered(&s, &map, Some(&small), Extras::default()).unwrap_err();
    assert!(err.to_string().contains("same size"), "{err}");
}

#[test]
fn a_complete_map_is_unchanged() {
    let map = half_map(None);
    let s = settings(Method::Combined);
    let a = compute(&s, &map, Extras::default()).unwrap();
    let b = compute_covered(
        &s,
        &map,
        Some(&ScalarMap::filled(W, H, 1.0).unwrap()),
        Extras::default(),
    )
    .unwrap();
    assert_eq!(a.no_data, 0);
    assert_eq!(a.ao.data(), b.ao.data());
}

#[test]
fn aomap_height_integrates_the_gaps_as_flat() {
    let s = settings(Method::Horizon);
    let black = aomap_pipeline::compute_height(&s, &half_map(Some([0, 0, 0]))).unwrap();
    let mut planes = half_map(None).to_normal_map().with_wrap(s.fixed_wrap());
    let (xs, ys, zs) = planes.planes_mut();
    for y in 0..H {
        for x in W / 2..W {
            let i = y * W + x;
            (xs[i], ys[i], zs[i]) = (0.0, 0.0, 1.0);
        }
    }
    let flat = aomap::height::integrate_normals(&planes, &s.height_params()).unwrap();
    let d = black
        .data()
        .iter()
        .zip(flat.data())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f32, f32::max);
    assert!(d <= 1e-4, "heights differ by {d}");
}
