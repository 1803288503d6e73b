//! Scores against exact ground truth on synthetic height fields.
//!
//! For each kind of [`aomap_synth`] field: the TRUE height field gives the ground truth by ray
//! tracing (many cosine-weighted rays per texel); each method then runs on the field's **8-bit
//! normal map alone** (quantised as a texture would be), so height integration, quantisation and
//! the method's own approximations all count.
//!
//! The normal map is made one of two ways ([`Bake`]):
//!
//! * [`Bake::Central`] — central differences of the heights at the map's own resolution. This is
//!   the exact inverse of a central-difference integrator, so it cannot show that integrator's
//!   errors; it is kept as the idealised case.
//! * [`Bake::Supersampled`] — the way a baker makes a normal map: the field is generated at
//!   [`SUPERSAMPLE`]× the resolution, its normals are taken there and averaged over each output
//!   texel's 4 × 4 footprint, then renormalised. The true heights are the same footprint's mean
//!   height (in output texels). Real normal maps are surface normals averaged over a texel, not
//!   differences of texel heights; this is the case that decides how well a method works on them.
//!
//! The methods run through [`aomap_pipeline::compute`] with [`method_settings`]: what the
//! `aomap` command computes with the case's directions and radius, `repeat` wrap and every other
//! setting at its default. Only the ground truth is traced here, independently of the pipeline.

use aomap::raytrace::{raytrace_ao, RaytraceParams};
use aomap::{Convention, NormalMap, ScalarMap, Wrap};
use aomap_pipeline::{Extras, Method, OrAuto, PipelineError, Settings};
use aomap_synth::{self as synth, Kind};

use crate::metrics::{score, Scores};

/// Resolution factor of the supersampled bake.
pub const SUPERSAMPLE: usize = 4;

/// How a synthetic case's normal map is made from its heights (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bake {
    /// Central differences at the map's resolution (the integrator's exact inverse).
    Central,
    /// Normals at [`SUPERSAMPLE`]× resolution, box-averaged down, like a baker.
    Supersampled,
}

impl Bake {
    /// The name used in tables and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Bake::Central => "central",
            Bake::Supersampled => "supersampled",
        }
    }
}

/// One synthetic case and the settings it is scored with.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub kind: Kind,
    pub size: usize,
    pub seed: u64,
    /// How the normal map is made.
    pub bake: Bake,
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

/// A synthetic surface: its true heights (texel units) and its exact (unquantised) normals.
#[derive(Debug, Clone)]
pub struct Surface {
    pub height: ScalarMap,
    pub normals: NormalMap,
}

/// The true surface of a case, its normals made as [`Case::bake`] says.
pub fn surface(case: &Case) -> Surface {
    let n = case.size;
    match case.bake {
        Bake::Central => {
            let height = synth::generate(case.kind, n, n, case.seed);
            let normals = synth::normals_from_height(&height, Wrap::Repeat);
            Surface { height, normals }
        }
        Bake::Supersampled => {
            let s = SUPERSAMPLE;
            let fine = synth::generate(case.kind, n * s, n * s, case.seed);
            let fine_normals = synth::normals_from_height(&fine, Wrap::Repeat);
            supersampled(&fine, &fine_normals, s)
        }
    }
}

/// Box-averages a fine surface down by `s`: mean heights (divided by `s`, into coarse texels)
/// and the renormalised sum of the unit normals of each `s × s` footprint.
fn supersampled(fine: &ScalarMap, normals: &NormalMap, s: usize) -> Surface {
    let (w, h) = (fine.width() / s, fine.height() / s);
    let fw = fine.width();
    let mut heights = vec![0.0f32; w * h];
    let (mut xs, mut ys, mut zs) = (vec![0.0; w * h], vec![0.0; w * h], vec![0.0; w * h]);
    for row in 0..h {
        for col in 0..w {
            let (mut hs, mut nx, mut ny, mut nz) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
            for dy in 0..s {
                for dx in 0..s {
                    let i = (row * s + dy) * fw + col * s + dx;
                    hs += fine.data()[i] as f64;
                    nx += normals.x()[i] as f64;
                    ny += normals.y()[i] as f64;
                    nz += normals.z()[i] as f64;
                }
            }
            let o = row * w + col;
            heights[o] = (hs / (s * s) as f64 / s as f64) as f32;
            let len = (nx * nx + ny * ny + nz * nz).sqrt();
            (xs[o], ys[o], zs[o]) = ((nx / len) as f32, (ny / len) as f32, (nz / len) as f32);
        }
    }
    Surface {
        height: ScalarMap::from_vec(w, h, heights).expect("sizes match"),
        normals: NormalMap::from_planes(w, h, xs, ys, zs).expect("sizes match"),
    }
}

/// The normal map a texture would store: 8-bit quantised, decoded back ([`with_code_noise`]
/// without noise).
pub fn quantised(normals: &NormalMap) -> NormalMap {
    with_code_noise(normals, 0, 0)
}

/// `normals` stored at 8 bits with every code value moved by up to `amplitude` (a hash of the
/// texel, the channel and `seed` picks the offset in `−amplitude..=amplitude`), then decoded: the
/// texel-scale noise that JPEG compression or another decoder adds to a real normal map.
pub fn with_code_noise(normals: &NormalMap, amplitude: u8, seed: u64) -> NormalMap {
    let mut rgb = normals.to_rgb8(Convention::OpenGl);
    let span = 2 * amplitude as u64 + 1;
    for (i, v) in rgb.iter_mut().enumerate() {
        let mut z = (i as u64 ^ seed.rotate_left(32)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        let offset = ((z ^ (z >> 31)) % span) as i32 - amplitude as i32;
        *v = (*v as i32 + offset).clamp(0, 255) as u8;
    }
    NormalMap::from_interleaved_u8(
        normals.width(),
        normals.height(),
        3,
        &rgb,
        Convention::OpenGl,
    )
    .expect("sizes match")
}

/// The 8-bit normal map of a height field made by central differences ([`Bake::Central`]).
pub fn quantised_normals(height: &ScalarMap) -> NormalMap {
    quantised(&synth::normals_from_height(height, Wrap::Repeat))
}

/// The ray-traced ground truth on the true heights and their exact normals.
pub fn ground_truth(surface: &Surface, case: &Case) -> aomap::Result<ScalarMap> {
    let p = RaytraceParams {
        rays: case.truth_rays,
        radius: case.radius,
        seed: 12345,
    };
    raytrace_ao(&surface.height, &surface.normals, &p)
}

/// The settings a case scores `method` with: the case's directions and radius, `repeat` wrap
/// (the synthetic fields tile), every other setting at its default.
pub fn method_settings(method: Method, case: &Case) -> Settings {
    Settings {
        method,
        directions: case.directions,
        radius: f64::from(case.radius),
        wrap: OrAuto::Fixed(Wrap::Repeat),
        ..Settings::default()
    }
}

/// The AO of `method` on `normals` as the tool computes it: [`aomap_pipeline::compute`] with
/// [`method_settings`] (the method, then the post-processing).
pub fn method_ao(
    method: Method,
    normals: &NormalMap,
    case: &Case,
) -> Result<ScalarMap, PipelineError> {
    let settings = method_settings(method, case);
    Ok(aomap_pipeline::compute(&settings, normals, Extras::default())?.ao)
}

/// The horizon method as the tool runs it ([`method_ao`]): integrate the 8-bit normals, then
/// the sweep.
pub fn horizon_from_normals(normals: &NormalMap, case: &Case) -> Result<ScalarMap, PipelineError> {
    method_ao(Method::Horizon, normals, case)
}

/// The methods [`run_case`] scores, in table order.
pub const SCORED_METHODS: [Method; 3] = [Method::Differential, Method::Horizon, Method::Combined];

/// Scores differential, horizon and combined ([`SCORED_METHODS`], each through the pipeline)
/// against the truth on one case.
pub fn run_case(case: &Case) -> Result<CaseScores, PipelineError> {
    let surface = surface(case);
    let truth = ground_truth(&surface, case).map_err(PipelineError::Compute)?;
    let normals = quantised(&surface.normals);
    let (w, h) = (case.size, case.size);
    let methods = SCORED_METHODS
        .iter()
        .map(|&method| {
            let ao = method_ao(method, &normals, case)?;
            Ok((method.name(), score(ao.data(), truth.data(), w, h)))
        })
        .collect::<Result<Vec<_>, PipelineError>>()?;
    let mut methods = methods;
    let given = horizon_with_height_map(&surface.height, &normals, case)?;
    methods.push((HEIGHT_MAP_ROW, score(given.data(), truth.data(), w, h)));
    Ok(CaseScores {
        kind: case.kind,
        methods,
    })
}

/// The row of [`horizon_with_height_map`] in the tables.
pub const HEIGHT_MAP_ROW: &str = "horizon, true height as --height (16-bit)";

/// The horizon method given the true height as a height map, as `aomap --height FILE` runs it:
/// the heights normalised to [0, 1] and stored at 16 bits (what a height file holds), their
/// depth fitted to the 8-bit `normals` ([`aomap_pipeline::height_map::prepare`]), then the
/// sweep.
pub fn horizon_with_height_map(
    height: &ScalarMap,
    normals: &NormalMap,
    case: &Case,
) -> Result<ScalarMap, PipelineError> {
    use aomap_pipeline::height_map::{Origin, RawHeight};
    let mut unit = height.normalized();
    unit.data_mut()
        .iter_mut()
        .for_each(|v| *v = (*v * 65535.0).round() / 65535.0);
    let raw = RawHeight {
        map: unit,
        origin: Origin::Memory,
    };
    let settings = Settings {
        convention: OrAuto::Fixed(Convention::OpenGl),
        ..method_settings(Method::Horizon, case)
    };
    let packed = aomap::PackedNormals::new(
        normals.width(),
        normals.height(),
        3,
        aomap::PackedData::U8(normals.to_rgb8(Convention::OpenGl)),
        Convention::OpenGl,
    )
    .map_err(PipelineError::Compute)?;
    let baked = aomap_pipeline::bake_normals(
        &settings,
        packed,
        None,
        Some(std::borrow::Cow::Owned(raw)),
        Extras::default(),
    )?;
    Ok(baked.outputs.ao)
}
