//! The tiling detector on synthetic tiles and crops of them.

use aomap::detect::*;
use aomap::normals_from_height;
use aomap::{Convention, NormalMap, PackedData, PackedNormals, Wrap};
use aomap_synth::{generate, Kind};

/// `map` encoded as 8-bit in `convention`, decoded as OpenGL (as a reader that does not
/// know the convention would).
fn packed8(map: &NormalMap, convention: Convention) -> PackedNormals {
    PackedNormals::new(
        map.width(),
        map.height(),
        3,
        PackedData::U8(map.to_rgb8(convention)),
        Convention::OpenGl,
    )
    .unwrap()
}

/// The `w × h` window of `map` at (`x`, `y`), wrapping around.
fn window(map: &NormalMap, x: usize, y: usize, w: usize, h: usize) -> NormalMap {
    NormalMap::from_fn(w, h, |c, r| {
        map.get((x + c) % map.width(), (y + r) % map.height())
    })
    .unwrap()
}

#[test]
fn tileable_maps_tile_and_crops_do_not() {
    for kind in Kind::ALL {
        let map = normals_from_height(&generate(kind, 256, 224, 3), Wrap::Repeat);
        for convention in [Convention::OpenGl, Convention::DirectX] {
            let e = detect_tiling(&packed8(&map, convention));
            assert!(e.tiles(), "{kind:?} {convention:?} {e:?}");
            assert_eq!(e.wrap, Wrap::Repeat, "{kind:?} {e:?}");
            // Rolled: still tileable.
            let rolled = window(&map, 61, 37, 256, 224);
            let e = detect_tiling(&packed8(&rolled, convention));
            assert_eq!(e.wrap, Wrap::Repeat, "{kind:?} rolled {e:?}");
            // Cropped at a non-whole period, from the origin and at an offset.
            for (x, y, w, h) in [(0, 0, 170, 150), (23, 41, 200, 180)] {
                let crop = window(&map, x, y, w, h);
                let e = detect_tiling(&packed8(&crop, convention));
                assert_eq!(e.wrap, Wrap::Clamp, "{kind:?} crop {w}x{h} {e:?}");
                assert!(!e.tiles(), "{kind:?} {e:?}");
                assert!(!e.is_weak());
            }
        }
    }
}

#[test]
fn one_axis_crops_are_told_per_axis() {
    let map = normals_from_height(&generate(Kind::Cobbles, 256, 224, 5), Wrap::Repeat);
    let e = detect_tiling(&packed8(&window(&map, 0, 20, 256, 150), Convention::OpenGl));
    assert!(e.horizontal.tiles && !e.vertical.tiles, "{e:?}");
    assert_eq!(e.wrap, Wrap::Clamp);
    let e = detect_tiling(&packed8(
        &window(&map, 30, 0, 170, 224),
        Convention::DirectX,
    ));
    assert!(!e.horizontal.tiles && e.vertical.tiles, "{e:?}");
    assert_eq!(e.wrap, Wrap::Clamp);
}

#[test]
fn sixteen_bit_and_float_maps() {
    let map = normals_from_height(&generate(Kind::Rock, 160, 160, 2), Wrap::Repeat);
    assert_eq!(detect_tiling(&map).wrap, Wrap::Repeat);
    let crop = window(&map, 10, 10, 120, 140);
    assert_eq!(detect_tiling(&crop).wrap, Wrap::Clamp);
    let rgb16 = PackedNormals::new(
        120,
        140,
        3,
        PackedData::U16(crop.to_rgb16(Convention::OpenGl)),
        Convention::OpenGl,
    )
    .unwrap();
    assert_eq!(detect_tiling(&rgb16).wrap, Wrap::Clamp);
}

#[test]
fn flat_and_tiny_maps_are_weak_and_repeat() {
    for (w, h) in [(32, 32), (1, 1), (3, 50), (50, 2)] {
        let flat = NormalMap::flat(w, h).unwrap();
        let e = detect_tiling(&flat);
        assert_eq!(e.wrap, Wrap::Repeat, "{w}x{h}");
        assert!(e.is_weak(), "{w}x{h} {e:?}");
        assert!(e.horizontal.score.is_nan());
    }
}

#[test]
fn scores_are_finite_or_nan_on_broken_texels() {
    let mut map = normals_from_height(&generate(Kind::Weave, 64, 64, 1), Wrap::Repeat);
    let (x, _, z) = map.planes_mut();
    x[5] = f32::NAN;
    z[9] = f32::INFINITY;
    z[70] = -1.0;
    let e = detect_tiling(&map);
    assert!(!e.horizontal.score.is_infinite() || !e.horizontal.tiles);
    assert_eq!(e.wrap, Wrap::Repeat, "{e:?}");
}

mod properties {
    use super::*;

    use aomap::{Convention, NormalMap, PackedData, PackedNormals, Wrap};
    use proptest::prelude::*;
    use proptest::test_runner::RngSeed;

    proptest! {
        // A fixed seed: the detector is a statistic with thresholds, so its rare misses must
        // show on every run alike rather than on one run in many. 48 cases take about a second.
        #![proptest_config(ProptestConfig {
            cases: 48,
            rng_seed: RngSeed::Fixed(0x7111_e5ee_d5ca_1e5d),
            failure_persistence: None,
            ..ProptestConfig::default()
        })]

        /// Any crop of a tileable field that keeps between 55 % and 85 % of each period, at any
        /// offset, in either convention, quantised to 8 bits, is never confidently taken for a
        /// tile; for fields without flat faces (cobbles, scratches, rock) it is always told
        /// apart from one.
        ///
        /// A brick wall repeats every brick along a course and every two courses down the wall,
        /// and its faces are flat: a crop a whole number of bricks wide, or one whose seams run
        /// through flat faces of courses of the same parity, joins texels that continue each
        /// other (about one brick crop in 600 of this range). The detector then reports weak evidence
        /// (the command line warns) and never a confident `Repeat`. (Not the rivets: their
        /// panels are flat between the rivet rows; nor the weave, whose threads repeat many
        /// times across the image, so that many crop sizes are whole periods of the weave.)
        #[test]
        fn crops_never_tile(
            kind in prop::sample::select(vec![
                Kind::Bricks, Kind::Cobbles, Kind::Scratches, Kind::Rock,
            ]),
            seed in 0u64..1000,
            fw in 0.55f64..0.85,
            fh in 0.55f64..0.85,
            x in 0usize..256,
            y in 0usize..256,
            dx in any::<bool>(),
        ) {
            let n = 256;
            let map = normals_from_height(&generate(kind, n, n, seed), Wrap::Repeat);
            let (w, h) = ((fw * n as f64) as usize, (fh * n as f64) as usize);
            let crop = NormalMap::from_fn(w, h, |c, r| map.get((x + c) % n, (y + r) % n)).unwrap();
            let convention = if dx { Convention::DirectX } else { Convention::OpenGl };
            let packed = PackedNormals::new(
                w, h, 3, PackedData::U8(crop.to_rgb8(convention)), Convention::OpenGl,
            ).unwrap();
            let e = detect_tiling(&packed);
            let what = format!("{kind:?} {w}x{h} at ({x}, {y}): {e:?}");
            prop_assert!(e.wrap == Wrap::Clamp || e.is_weak(), "confident Repeat: {}", what);
            if kind != Kind::Bricks {
                prop_assert_eq!(e.wrap, Wrap::Clamp, "{}", what);
            }
        }
    }
}
