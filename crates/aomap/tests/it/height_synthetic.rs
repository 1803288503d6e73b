//! The height integration on every synthetic kind: the central-difference normals of a known
//! field integrate back to it, up to the softening the solver's model gives at the texel scale.

use aomap::height::{integrate_normals, HeightParams};
use aomap::{normals_from_height, ScalarMap, Wrap};

/// RMS error of `got` against `truth` after removing the mean, and the truth's range.
fn rms_error(got: &ScalarMap, truth: &ScalarMap) -> (f64, f64) {
    let n = got.data().len() as f64;
    let (mg, mt) = (got.mean(), truth.mean());
    let se: f64 = got
        .data()
        .iter()
        .zip(truth.data())
        .map(|(&a, &b)| ((a as f64 - mg) - (b as f64 - mt)).powi(2))
        .sum();
    let (lo, hi) = truth.min_max();
    ((se / n).sqrt(), (hi - lo) as f64)
}

/// Central-difference normals are not what the solver models (it models texel-averaged
/// slopes): they come back with frequency `k` scaled by a mean of `cos(πk/N)` over the two
/// axes, exact for smooth relief and softened at the texel scale, so the sharp-edged kinds
/// (bricks, scratches, weave) round-trip within about 2% of their range, the smooth ones
/// within about 0.5%.
#[test]
fn every_synthetic_kind_round_trips_up_to_texel_scale_softening() {
    for kind in aomap_synth::Kind::ALL {
        let truth = aomap_synth::generate(kind, 256, 192, 11);
        let normals = normals_from_height(&truth, Wrap::Repeat);
        let got = integrate_normals(&normals, &HeightParams::default()).unwrap();
        let (rms, range) = rms_error(&got, &truth);
        assert!(rms <= 2.5e-2 * range, "{kind}: rms {rms} of range {range}");
    }
}
