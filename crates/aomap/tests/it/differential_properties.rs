//! Property tests of the differential method's invariants.

use aomap::differential::{differential_ao, DifferentialParams};
use aomap::{Error, NormalMap, Wrap};
use proptest::prelude::*;

/// Either wrap: the border rule is a property of the map.
fn wrap() -> impl Strategy<Value = Wrap> {
    prop_oneof![Just(Wrap::Repeat), Just(Wrap::Clamp)]
}

/// A random normal map of 1..=12 × 1..=12 texels, components in [−1, 1] (z in [0, 1]), with
/// either wrap.
fn normal_map() -> impl Strategy<Value = NormalMap> {
    (1usize..=12, 1usize..=12, wrap()).prop_flat_map(|(w, h, wrap)| {
        prop::collection::vec((-1.0f32..=1.0, -1.0f32..=1.0, 0.0f32..=1.0), w * h).prop_map(
            move |v| {
                NormalMap::from_fn(w, h, |x, y| {
                    let (a, b, c) = v[y * w + x];
                    [a, b, c]
                })
                .unwrap()
                .with_wrap(wrap)
            },
        )
    })
}

fn params() -> impl Strategy<Value = DifferentialParams> {
    (0.05f32..20.0, -50.0f32..50.0)
        .prop_map(|(step, strength)| DifferentialParams { step, strength })
}

fn transpose(map: &NormalMap) -> NormalMap {
    // Mirror across the main diagonal: texel (x, y) ← (y, x), normal (x, y) ← (−y, −x).
    NormalMap::from_fn(map.height(), map.width(), |x, y| {
        let [nx, ny, nz] = map.get(y, x);
        [-ny, -nx, nz]
    })
    .unwrap()
    .with_wrap(map.wrap())
}

proptest! {
    #[test]
    fn flat_map_gives_one(w in 1usize..20, h in 1usize..20, p in params(), wrap in wrap()) {
        let ao = differential_ao(&NormalMap::flat(w, h).unwrap().with_wrap(wrap), &p).unwrap();
        prop_assert!(ao.data().iter().all(|&v| (v - 1.0).abs() < 1e-6));
    }

    #[test]
    fn output_is_in_unit_interval(map in normal_map(), p in params()) {
        let ao = differential_ao(&map, &p).unwrap();
        prop_assert!(ao.data().iter().all(|&v| (0.0..=1.0).contains(&v)));
    }

    #[test]
    fn green_flip_leaves_the_result_unchanged(map in normal_map(), p in params()) {
        // Flipping y in the samples flips it in the derived normal too: every dot product is kept.
        let flipped = NormalMap::from_fn(map.width(), map.height(), |x, y| {
            let [a, b, c] = map.get(x, y);
            [a, -b, c]
        }).unwrap().with_wrap(map.wrap());
        let a = differential_ao(&map, &p).unwrap();
        let b = differential_ao(&flipped, &p).unwrap();
        for (u, v) in a.data().iter().zip(b.data()) {
            prop_assert!((u - v).abs() <= 1e-6, "{u} vs {v}");
        }
    }

    #[test]
    fn transposing_the_input_transposes_the_output(map in normal_map(), p in params()) {
        let a = differential_ao(&map, &p).unwrap();
        let b = differential_ao(&transpose(&map), &p).unwrap();
        for y in 0..map.height() {
            for x in 0..map.width() {
                let (u, v) = (a.get(x, y), b.get(y, x));
                prop_assert!((u - v).abs() <= 1e-6, "texel ({x}, {y}): {u} vs {v}");
            }
        }
    }

    #[test]
    fn invalid_steps_are_errors(step in prop_oneof![Just(0.0f32), Just(f32::NAN), Just(f32::INFINITY), -1e6f32..=0.0]) {
        let p = DifferentialParams { step, ..Default::default() };
        let is_param_error = matches!(
            differential_ao(&NormalMap::flat(3, 3).unwrap(), &p),
            Err(Error::InvalidParameter { name: "step", .. })
        );
        prop_assert!(is_param_error);
    }
}

#[test]
fn non_finite_strength_is_an_error() {
    for strength in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        let p = DifferentialParams {
            strength,
            ..Default::default()
        };
        assert!(matches!(
            differential_ao(&NormalMap::flat(2, 2).unwrap(), &p),
            Err(Error::InvalidParameter {
                name: "strength",
                ..
            })
        ));
    }
}

#[test]
fn empty_images_cannot_be_built() {
    assert!(matches!(
        NormalMap::flat(0, 4),
        Err(Error::EmptyImage { .. })
    ));
    assert!(matches!(
        NormalMap::from_fn(3, 0, |_, _| [0.0, 0.0, 1.0]),
        Err(Error::EmptyImage { .. })
    ));
}
