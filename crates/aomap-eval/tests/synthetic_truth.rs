//! The horizon method, run on an 8-bit normal map alone (height integration included), agrees
//! with ray-traced ground truth on the true heights.

use aomap::synth::Kind;
use aomap_eval::synthetic::{run_case, Case};

#[test]
fn horizon_from_8_bit_normals_tracks_the_ray_traced_truth() {
    for kind in [Kind::Bricks, Kind::Rivets] {
        let case = Case {
            kind,
            size: 128,
            seed: 3,
            radius: 16.0,
            truth_rays: 256,
            directions: 16,
        };
        let scores = run_case(&case).unwrap();
        let (_, horizon) = scores
            .methods
            .iter()
            .find(|(m, _)| *m == "horizon")
            .unwrap();
        assert!(
            horizon.pearson >= 0.95,
            "{kind}: r = {:.4}, MAE = {:.4}",
            horizon.pearson,
            horizon.mae
        );
    }
}
