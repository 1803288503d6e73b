//! The height-based methods, run on an 8-bit normal map alone (height integration included),
//! agree with ray-traced ground truth on the true heights, and stay stable under what real maps
//! add: texel-scale noise, and being tiled.

use aomap::{NormalMap, ScalarMap};
use aomap_eval::synthetic::{
    horizon_from_normals, quantised, run_case, surface, with_code_noise, Bake, Case,
};
use aomap_synth::Kind;

fn case(kind: Kind, bake: Bake) -> Case {
    Case {
        kind,
        size: 128,
        seed: 3,
        bake,
        radius: 16.0,
        truth_rays: 256,
        directions: 16,
    }
}

fn horizon_scores(case: &Case) -> (f64, f64) {
    let scores = run_case(case).unwrap();
    let (_, s) = scores
        .methods
        .iter()
        .find(|(m, _)| *m == "horizon")
        .unwrap();
    (s.pearson, s.mae)
}

#[test]
fn horizon_from_8_bit_central_difference_normals_tracks_the_ray_traced_truth() {
    for kind in [Kind::Bricks, Kind::Rivets] {
        let (r, mae) = horizon_scores(&case(kind, Bake::Central));
        assert!(r >= 0.95, "{kind}: r = {r:.4}, MAE = {mae:.4}");
    }
}

/// Normals made as a baker makes them (averaged over each texel's footprint at 4× resolution)
/// are not the inverse of any finite difference; real maps are made this way.
#[test]
fn horizon_from_8_bit_baked_normals_tracks_the_ray_traced_truth() {
    for kind in [Kind::Bricks, Kind::Rivets, Kind::Cobbles] {
        let (r, mae) = horizon_scores(&case(kind, Bake::Supersampled));
        assert!(
            r >= 0.97 && mae <= 0.02,
            "{kind}: r = {r:.4}, MAE = {mae:.4}"
        );
    }
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

/// A 2 × 2 tiling of a tileable map gives four copies of the map's own AO.
#[test]
fn each_tile_of_a_tiled_map_gets_the_map_s_own_ao() {
    let c = Case {
        size: 256,
        ..case(Kind::Rock, Bake::Supersampled)
    };
    let normals = with_code_noise(&quantised(&surface(&c).normals), 1, 7);
    let (w, h) = (normals.width(), normals.height());
    let tiled = NormalMap::from_fn(2 * w, 2 * h, |x, y| {
        let i = (y % h) * w + x % w;
        [normals.x()[i], normals.y()[i], normals.z()[i]]
    })
    .unwrap();
    let one = horizon_from_normals(&normals, &c).unwrap();
    let four = horizon_from_normals(&tiled, &c).unwrap();
    for (tx, ty) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
        let copy = ScalarMap::from_fn(w, h, |x, y| four.data()[(ty * h + y) * 2 * w + tx * w + x])
            .unwrap();
        let d = max_abs_diff(copy.data(), one.data());
        assert!(
            d <= 1.0 / 255.0,
            "tile ({tx}, {ty}): up to {:.1}/255",
            d * 255.0
        );
    }
}

/// One code value of noise (what another JPEG decoder or a re-encode changes) moves the AO by
/// little: it is texel-scale noise, and the integration must not amplify it.
#[test]
fn one_code_value_of_noise_changes_the_ao_by_little() {
    let c = Case {
        size: 512,
        ..case(Kind::Rock, Bake::Supersampled)
    };
    let clean = quantised(&surface(&c).normals);
    let noisy = with_code_noise(&clean, 1, 11);
    let a = horizon_from_normals(&clean, &c).unwrap();
    let b = horizon_from_normals(&noisy, &c).unwrap();
    let d = max_abs_diff(a.data(), b.data());
    let mean = a
        .data()
        .iter()
        .zip(b.data())
        .map(|(x, y)| (x - y).abs())
        .sum::<f32>()
        / a.data().len() as f32;
    assert!(
        d <= 2.0 / 255.0 && mean <= 0.5 / 255.0,
        "max {:.1}/255, mean {:.2}/255",
        d * 255.0,
        mean * 255.0
    );
}
