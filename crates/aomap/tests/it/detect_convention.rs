//! The convention detector on every synthetic kind, in both conventions.

use aomap::detect::*;
use aomap::normals_from_height;
use aomap::Wrap;
use aomap::{Convention, NormalMap};
use aomap_synth::{generate, Kind};

fn flipped(map: &NormalMap) -> NormalMap {
    let y: Vec<f32> = map.y().iter().map(|v| -v).collect();
    NormalMap::from_planes(
        map.width(),
        map.height(),
        map.x().to_vec(),
        y,
        map.z().to_vec(),
    )
    .unwrap()
}

#[test]
fn every_synthetic_kind_in_both_conventions() {
    for kind in Kind::ALL {
        for seed in [1, 2] {
            let height = generate(kind, 96, 64, seed);
            let gl = normals_from_height(&height, Wrap::Repeat);
            let e = detect_convention(&gl, Convention::OpenGl);
            assert_eq!(e.convention, Convention::OpenGl, "{kind:?} {e:?}");
            assert!(!e.is_weak(), "{kind:?} {e:?}");
            // The same map stored as DirectX (green flipped), read as OpenGL.
            let dx = flipped(&gl);
            let e = detect_convention(&dx, Convention::OpenGl);
            assert_eq!(e.convention, Convention::DirectX, "{kind:?} {e:?}");
            assert!(e.score < 0.0);
            // Rows decoded as DirectX that are consistent: the stored data is DirectX.
            let e = detect_convention(&gl, Convention::DirectX);
            assert_eq!(e.convention, Convention::DirectX, "{kind:?} {e:?}");
            assert!(e.score < 0.0);
        }
    }
}

#[test]
fn flat_maps_are_weak() {
    let flat = NormalMap::from_planes(8, 8, vec![0.0; 64], vec![0.0; 64], vec![1.0; 64]).unwrap();
    let e = detect_convention(&flat, Convention::OpenGl);
    assert!(e.is_weak());
    assert_eq!(e.convention, Convention::OpenGl);
    let tiny = NormalMap::from_planes(1, 1, vec![0.0], vec![0.0], vec![1.0]).unwrap();
    assert!(detect_convention(&tiny, Convention::OpenGl).is_weak());
}
