//! Scores against exact ground truth on synthetic height fields.
//!
//! For each kind of [`aomap::synth`] field: the TRUE height field gives the ground truth by ray
//! tracing (many cosine-weighted rays per texel, the exact normals of the true field); each
//! method then runs on the field's **8-bit normal map alone** (quantised as a texture would be),
//! so height integration, quantisation and the method's own approximations all count.

use aomap::combined::{combined_ao, CombinedParams};
use aomap::differential::{differential_ao, DifferentialParams};
use aomap::height::{integrate_normals, HeightParams};
use aomap::horizon::{horizon_ao, HorizonParams};
use aomap::raytrace::{raytrace_ao, RaytraceParams};
use aomap::synth::{self, Kind};
use aomap::{Convention, NormalMap, ScalarMap, Wrap};

use crate::metrics::{score, Scores};

/// One synthetic case and the settings it is scored with.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub kind: Kind,
    pub size: usize,
    pub seed: u64,
    /// Occluder distance of the truth and of the height-based methods, texels.
    pub radius: f32,
    /// Rays per texel of the ground truth.
    pub truth_rays: u32,
    /// Slice directions of the horizon method.
    pub directions: u32,
}

/// The scores of every method on one case.
#[derive(Debug, Clone)]
pub struct CaseScores {
    pub kind: Kind,
    pub methods: Vec<(&'static str, Scores)>,
}

/// The normal map a texture would store: 8-bit quantised, decoded back.
pub fn quantised_normals(height: &ScalarMap) -> NormalMap {
    let exact = synth::normals_from_height(height, Wrap::Repeat);
    let rgb = exact.to_rgb8(Convention::OpenGl);
    NormalMap::from_interleaved_u8(height.width(), height.height(), 3, &rgb, Convention::OpenGl)
        .expect("sizes match")
}

/// The ray-traced ground truth on the true heights and their exact normals.
pub fn ground_truth(height: &ScalarMap, case: &Case) -> aomap::Result<ScalarMap> {
    let exact = synth::normals_from_height(height, Wrap::Repeat);
    let p = RaytraceParams {
        rays: case.truth_rays,
        radius: case.radius,
        wrap: Wrap::Repeat,
        seed: 12345,
    };
    raytrace_ao(height, &exact, &p)
}

/// The horizon method as the tool runs it: integrate the 8-bit normals, then the sweep.
pub fn horizon_from_normals(normals: &NormalMap, case: &Case) -> aomap::Result<ScalarMap> {
    let height = integrate_normals(normals, &HeightParams::default())?;
    let p = HorizonParams {
        directions: case.directions,
        radius: case.radius,
        wrap: Wrap::Repeat,
    };
    horizon_ao(&height, normals, &p)
}

/// Scores differential, horizon and combined against the truth on one case.
pub fn run_case(case: &Case) -> aomap::Result<CaseScores> {
    let height = synth::generate(case.kind, case.size, case.size, case.seed);
    let truth = ground_truth(&height, case)?;
    let normals = quantised_normals(&height);
    let (w, h) = (case.size, case.size);
    let diff = differential_ao(&normals, &DifferentialParams::default())?;
    let hor = horizon_from_normals(&normals, case)?;
    let comb = combined_ao(
        &normals,
        &CombinedParams {
            horizon: HorizonParams {
                directions: case.directions,
                radius: case.radius,
                wrap: Wrap::Repeat,
            },
            ..Default::default()
        },
    )?;
    let s = |m: &ScalarMap| score(m.data(), truth.data(), w, h);
    Ok(CaseScores {
        kind: case.kind,
        methods: vec![
            ("differential", s(&diff)),
            ("horizon", s(&hor)),
            ("combined", s(&comb)),
        ],
    })
}
