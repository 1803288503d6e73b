//! The convention detector on every synthetic kind, in both conventions, whole and sampled.

use aomap::detect::convention::SAMPLE_TEXELS;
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

#[test]
fn large_maps_are_read_in_a_sample_of_bands() {
    let whole = |w, h| BandSample::for_size(w, h) == BandSample::WHOLE;
    assert!(whole(512, 512) && whole(724, 724) && whole(1, 1) && whole(0, 5));
    assert_eq!(BandSample::for_size(800, 800).stride, 2);
    for (w, h, stride) in [
        (1024, 1024, 4),
        (1448, 1448, 4),
        (1500, 1500, 8),
        (2048, 2048, 16),
        (2048, 4096, 16),
        (4096, 4096, 16),
        (16384, 16384, 16),
        (1 << 24, 1, 16),
    ] {
        let s = BandSample::for_size(w, h);
        assert_eq!(s, BandSample { stride, phase: 0 }, "{w}x{h}");
        // At least SAMPLE_TEXELS read, as long as the map has them.
        assert!(w * h / stride >= SAMPLE_TEXELS, "{w}x{h}");
    }
}

#[test]
fn every_phase_of_a_sample_decides_as_the_whole_map() {
    // 512 rows: sixteen bands, four read by each phase (the last band short, 500 rows).
    for kind in Kind::ALL {
        let gl = normals_from_height(&generate(kind, 256, 500, 3), Wrap::Repeat);
        for map in [&gl, &flipped(&gl)] {
            let whole = detect_convention_sampled(map, Convention::OpenGl, BandSample::WHOLE);
            assert_eq!(
                whole,
                detect_convention(map, Convention::OpenGl),
                "{kind:?}"
            );
            for phase in 0..4 {
                let sample = BandSample { stride: 4, phase };
                let e = detect_convention_sampled(map, Convention::OpenGl, sample);
                assert_eq!(e.convention, whole.convention, "{kind:?} {phase}: {e:?}");
                assert!(!e.is_weak(), "{kind:?} {phase}: {e:?}");
                assert!(
                    (e.score - whole.score).abs() < 0.1,
                    "{kind:?} {phase}: {e:?}"
                );
                assert_ne!(
                    e.score, whole.score,
                    "{kind:?} {phase}: a sample reads less"
                );
            }
        }
    }
    // A phase past the last band reads nothing: no evidence.
    let small = normals_from_height(&generate(Kind::Bricks, 64, 40, 1), Wrap::Repeat);
    let none = BandSample {
        stride: 4,
        phase: 3,
    };
    assert!(detect_convention_sampled(&small, Convention::OpenGl, none).is_weak());
}

#[test]
fn maps_one_to_a_few_texels_wide_or_high_have_an_estimate() {
    // Each coarser scale halves the size: a map 1 to 3 texels wide has scales 0 texels wide.
    for (w, h) in [
        (1, 1),
        (1, 7),
        (7, 1),
        (2, 9),
        (3, 1000),
        (1000, 3),
        (5, 2),
        (1, 64),
    ] {
        let height = generate(Kind::ALL[0], w, h, 1);
        let map = normals_from_height(&height, Wrap::Repeat);
        for decoded_as in [Convention::OpenGl, Convention::DirectX] {
            let e = detect_convention(&map, decoded_as);
            assert!(
                e.score.is_nan() || (-1.0..=1.0).contains(&e.score),
                "{w}x{h} {e:?}"
            );
            let whole = detect_convention_sampled(&map, decoded_as, BandSample::WHOLE);
            assert_eq!(e.convention, whole.convention, "{w}x{h}");
        }
    }
}
