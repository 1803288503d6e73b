//! Inputs no fuzzer reaches by chance: degenerate shapes and non-finite or zero vectors, for
//! every method. The AO is always the input's size, finite and in [0, 1].

use aomap::{Convention, PackedData, PackedNormals};
use aomap_pipeline::{compute_ao, Method, Settings};

const METHODS: [Method; 4] = [
    Method::Differential,
    Method::Horizon,
    Method::Raytrace,
    Method::Combined,
];

fn settings(method: Method) -> Settings {
    Settings {
        method,
        rays: 8,
        directions: 4,
        ..Settings::default()
    }
}

/// Bumpy 8-bit RGB texels from a deterministic hash.
fn bumpy(w: usize, h: usize) -> PackedNormals {
    let mut data = Vec::with_capacity(w * h * 3);
    for i in 0..w * h {
        let z = (i as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        data.extend([100 + (z >> 58) as u8, 100 + ((z >> 52) & 63) as u8, 240]);
    }
    PackedNormals::new(w, h, 3, PackedData::U8(data), Convention::OpenGl).unwrap()
}

fn check(ao: &aomap::ScalarMap, w: usize, h: usize, what: &str) {
    assert_eq!((ao.width(), ao.height()), (w, h), "{what}");
    assert!(
        ao.data()
            .iter()
            .all(|v| v.is_finite() && (0.0..=1.0).contains(v)),
        "{what}: {:?}",
        &ao.data()[..ao.data().len().min(8)]
    );
}

#[test]
fn degenerate_shapes_work_with_every_method() {
    for (w, h) in [(1, 1), (1, 7), (7, 1), (2, 2), (65535, 1), (1, 4099)] {
        let normals = bumpy(w, h);
        for method in METHODS {
            for wrap in ["repeat", "clamp", "auto"] {
                let mut s = settings(method);
                s.apply("wrap", &aomap_pipeline::Value::Text(wrap.into()))
                    .unwrap();
                let ao = compute_ao(&s, &normals)
                    .unwrap_or_else(|e| panic!("{w}x{h} {method} {wrap}: {e}"));
                check(&ao, w, h, &format!("{w}x{h} {method} {wrap}"));
            }
        }
    }
}

#[test]
fn nan_infinite_and_zero_vectors_never_reach_the_output() {
    let (w, h) = (24, 16);
    let specials = [
        [f32::NAN, 0.0, 1.0],
        [f32::INFINITY, 0.0, 1.0],
        [0.0, f32::NEG_INFINITY, 1.0],
        [0.0, 0.0, f32::NAN],
        [0.0, 0.0, 0.0],
        [1e30, -1e30, 1e-30],
        [-1.0, -1.0, -1.0],
    ];
    let mut data = Vec::with_capacity(w * h * 3);
    for i in 0..w * h {
        let t = i as f32 * 0.37;
        data.extend(if i % 5 == 0 {
            specials[i / 5 % specials.len()]
        } else {
            [0.3 * t.sin(), 0.3 * t.cos(), 0.9]
        });
    }
    let normals = PackedNormals::new(w, h, 3, PackedData::F32(data), Convention::OpenGl).unwrap();
    for method in METHODS {
        let ao = compute_ao(&settings(method), &normals).unwrap();
        check(&ao, w, h, &format!("{method}"));
        let with_height = Settings {
            height_scale: 1e6,
            ..settings(method)
        };
        let ao = compute_ao(&with_height, &normals).unwrap();
        check(&ao, w, h, &format!("{method}, height scale 1e6"));
    }
}
