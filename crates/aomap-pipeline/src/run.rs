//! The *run* phase: the method and the post-processing on a decoded normal map, with texels
//! without data handled the same way for every method.

use aomap::combined::{combined_from_parts, combined_height, detrend_height, RELIEF_GAIN};
use aomap::coverage::Coverage;
use aomap::differential::differential_ao;
use aomap::height::integrate_normals;
use aomap::horizon::{horizon_ao, horizon_ao_with_bent_normals};
use aomap::raytrace::raytrace_ao;
use aomap::{NormalMap, NormalRows, PackedNormals, ScalarMap, WithWrap, Wrap};

use crate::decide::{resolve_wrap, WrapDecision};
use crate::{Method, PipelineError, Settings};

/// Extra maps a run can produce from the same pass as the AO.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Extras {
    /// Keep the height field integrated from the normals (in texels).
    pub height: bool,
    /// Compute the bent normals (horizon and combined methods only).
    pub bent_normals: bool,
}

/// The results of one run.
#[derive(Debug, Clone)]
pub struct Outputs {
    /// The post-processed AO map.
    pub ao: ScalarMap,
    /// The integrated height field, when asked for.
    pub height: Option<ScalarMap>,
    /// The bent normals (OpenGL frame), when asked for.
    pub bent_normals: Option<NormalMap>,
    /// The wrap decision, when `wrap = "auto"`.
    pub wrap: Option<WrapDecision>,
    /// Texels without data (see [`compute_covered`]), given the fill value.
    pub no_data: usize,
}

/// Computes the AO map of `normals`: the chosen method, then the post-processing.
/// The settings are validated first; `wrap = "auto"` is resolved on `normals`.
pub fn compute_ao(
    settings: &Settings,
    normals: &PackedNormals,
) -> Result<ScalarMap, PipelineError> {
    Ok(compute(settings, normals, Extras::default())?.ao)
}

/// Computes the AO map and the requested extra maps; `wrap = "auto"` is resolved on `normals`
/// first ([`resolve_wrap`]) and its decision returned. Texels without data are handled as
/// [`compute_covered`] says.
pub fn compute<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    extras: Extras,
) -> Result<Outputs, PipelineError> {
    compute_covered(settings, normals, None, extras)
}

/// [`compute`] with an optional validity `mask` (white = valid, the normal map's size).
///
/// Texels without data ([`aomap::coverage`]: pure black, zero-length or non-finite vectors,
/// and those the mask marks) are computed as flat normals, so the valid region's AO is what it
/// would be with flat texels there, and get the settings' `post.fill` value in the AO after the
/// post-processing. A map with no such texel runs unchanged.
pub fn compute_covered<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    mask: Option<&ScalarMap>,
    extras: Extras,
) -> Result<Outputs, PipelineError> {
    covered(settings, normals, mask, extras, None, None)
}

/// [`compute_covered`] with the height the height-based methods sweep given (in texels, the
/// normal map's size: a height map brought to depth by [`crate::height_map::prepare`]) instead
/// of integrated from the normals. The differential method ignores it.
pub fn compute_with_height<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    mask: Option<&ScalarMap>,
    height: Option<ScalarMap>,
    extras: Extras,
) -> Result<Outputs, PipelineError> {
    covered(settings, normals, mask, extras, None, height)
}

/// The *run* phase with a file run's optional maps: the validity `mask` and a raw height map
/// `height`, fitted here to `normals` (in their decided convention) as `aomap --height` fits
/// it — its depth by [`crate::height_map::prepare`], over the fixed wrap or, for `auto`,
/// clamped borders — and used by the height-based methods (differential ignores it). `wrap`
/// is the decided wrap, or `None` to resolve the settings' own. Returns the outputs and, when
/// a height map was fitted, its report. A height map given by value is consumed by the fit
/// (see [`crate::height_map::prepare`]), so that its raw values are gone before the sweep.
pub fn run_with_maps(
    settings: &Settings,
    normals: &PackedNormals,
    wrap: Option<Wrap>,
    mask: Option<&ScalarMap>,
    height: Option<std::borrow::Cow<'_, crate::height_map::RawHeight>>,
    extras: Extras,
) -> Result<(Outputs, Option<crate::height_map::HeightMapReport>), PipelineError> {
    match height {
        Some(raw) if settings.uses_height() => {
            // The fit reads the packed rows under the fit's wrap (the method's own wrap is
            // decided below).
            let fit_wrap = crate::height_map::fit_wrap(settings);
            let lent = WithWrap::new(normals, fit_wrap);
            aomap::progress::stage("height map");
            let (given, report) = crate::height_map::prepare(settings, raw, &lent)?;
            let outputs = covered(settings, &lent, mask, extras, wrap, given)?;
            Ok((outputs, Some(report)))
        }
        _ => Ok((covered(settings, normals, mask, extras, wrap, None)?, None)),
    }
}

/// The *run* phase on decided inputs: the AO of `normals` (already in their decided
/// convention) with the decided `wrap` (nothing is detected here), post-processed, texels
/// without data handled as in [`compute_covered`].
pub fn run_decided<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    wrap: Wrap,
) -> Result<ScalarMap, PipelineError> {
    Ok(covered(settings, normals, None, Extras::default(), Some(wrap), None)?.ao)
}

/// [`compute_covered`], with the wrap decided already when `wrap` is given.
fn covered<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    mask: Option<&ScalarMap>,
    extras: Extras,
    wrap: Option<Wrap>,
    given: Option<ScalarMap>,
) -> Result<Outputs, PipelineError> {
    settings.validate()?;
    if let Some(h) = &given {
        mask_fits(h, normals.width(), normals.height()).map_err(PipelineError::InvalidSetting)?;
    }
    let mut coverage = Coverage::of_normals(normals);
    if let Some(mask) = mask {
        mask_fits(mask, normals.width(), normals.height())
            .map_err(PipelineError::InvalidSetting)?;
        coverage = coverage
            .intersect(&Coverage::from_mask(mask))
            .map_err(PipelineError::Compute)?;
    }
    if coverage.is_complete() {
        return compute_complete(settings, normals, extras, wrap, given);
    }
    let mut planes = normals.planes().into_owned();
    coverage
        .flatten(&mut planes)
        .map_err(PipelineError::Compute)?;
    let mut out = compute_complete(settings, &planes, extras, wrap, given)?;
    coverage
        .fill(&mut out.ao, settings.post.fill as f32)
        .map_err(PipelineError::Compute)?;
    out.no_data = coverage.missing();
    Ok(out)
}

/// Checks that a validity mask has the normal map's size; the error is the sentence to report.
pub fn mask_fits(mask: &ScalarMap, width: usize, height: usize) -> Result<(), String> {
    if (mask.width(), mask.height()) == (width, height) {
        return Ok(());
    }
    Err(format!(
        "the mask is {}x{} but the normal map is {width}x{height}: they must have the same size",
        mask.width(),
        mask.height()
    ))
}

/// A normal map the pipeline takes: packed texels as read from a file, or decoded planes.
pub trait NormalSource: aomap::NormalRows {
    /// The normals as planes: a copy for packed data, a borrow for planes.
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap>;
}

impl NormalSource for PackedNormals {
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap> {
        std::borrow::Cow::Owned(self.to_normal_map())
    }
}

impl NormalSource for NormalMap {
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap> {
        std::borrow::Cow::Borrowed(self)
    }
}

/// A source lent under another wrap: its planes carry that wrap (copied only when it differs
/// from the planes' own).
impl<N: NormalSource + ?Sized> NormalSource for WithWrap<'_, N> {
    fn planes(&self) -> std::borrow::Cow<'_, NormalMap> {
        let planes = self.inner().planes();
        if planes.wrap() == self.wrap() {
            planes
        } else {
            std::borrow::Cow::Owned(planes.into_owned().with_wrap(self.wrap()))
        }
    }
}

/// The method and post-processing on a map whose every texel holds data.
fn compute_complete<N: NormalSource>(
    settings: &Settings,
    normals: &N,
    extras: Extras,
    decided: Option<Wrap>,
    given: Option<ScalarMap>,
) -> Result<Outputs, PipelineError> {
    let (wrap, wrap_decision) = match decided {
        Some(w) => (w, None),
        None => resolve_wrap(settings.wrap, normals),
    };
    // From here on the wrap is the normals' own: every method reads it from them.
    let normals = &WithWrap::new(normals, wrap);
    let err = PipelineError::Compute;
    if extras.bent_normals && !matches!(settings.method, Method::Horizon | Method::Combined) {
        return Err(PipelineError::InvalidSetting(format!(
            "bent normals come from the horizon sweep: use --method horizon or combined, not {}",
            settings.method
        )));
    }
    let mut height_out = None;
    let mut bent_out = None;
    let stage = aomap::progress::stage;
    let mut ao = if settings.method == Method::Differential && !extras.height {
        stage("differential");
        differential_ao(normals, &settings.differential_params()).map_err(err)?
    } else {
        // The methods read the normals row by row (packed maps are unpacked as they go);
        // only the ray tracer takes them as planes.
        // The plain integration: what horizon and raytrace sweep and `--height-out` writes
        // (the combined method integrates its own smoothed, deepened height).
        // A given height map (already in texels) replaces the integration.
        let given_height = given.is_some();
        let mut height = if given_height {
            given
        } else if matches!(settings.method, Method::Horizon | Method::Raytrace) || extras.height {
            stage("integrate");
            Some(integrate_normals(normals, &settings.height_params()).map_err(err)?)
        } else {
            None
        };
        let horizon = |height: &ScalarMap,
                       want_bent: bool|
         -> Result<(ScalarMap, Option<NormalMap>), PipelineError> {
            stage("horizon");
            if want_bent {
                let (ao, bent) =
                    horizon_ao_with_bent_normals(height, normals, &settings.horizon_params())
                        .map_err(err)?;
                Ok((ao, Some(bent)))
            } else {
                Ok((
                    horizon_ao(height, normals, &settings.horizon_params()).map_err(err)?,
                    None,
                ))
            }
        };
        let ao = match settings.method {
            Method::Differential => {
                stage("differential");
                differential_ao(normals, &settings.differential_params()).map_err(err)?
            }
            Method::Horizon => {
                let plain = height.as_ref().expect("integrated for this method");
                let (ao, bent) = horizon(plain, extras.bent_normals)?;
                bent_out = bent;
                ao
            }
            Method::Raytrace => {
                stage("raytrace");
                let plain = height.as_ref().expect("integrated for this method");
                raytrace_ao(plain, &normals.planes(), &settings.raytrace_params()).map_err(err)?
            }
            Method::Combined => {
                // The horizon and cavity terms see the deepened height of the smoothed
                // normals (see `aomap::combined`); `--height-out` still gets the plain
                // integration.
                let params = settings.combined_params();
                let smooth_height = if given_height {
                    // A height map holds the steps the normals' integration flattens; the
                    // combined method deepens it by the same RELIEF_GAIN as the integrated
                    // height and detrends it the same way (see docs/QUALITY.md, "Height maps").
                    // It is taken over (copied only when `--height-out` writes it too), so
                    // that it is gone before the sweep.
                    stage("detrend");
                    let mut deeper = if extras.height {
                        height.clone()
                    } else {
                        height.take()
                    }
                    .expect("given");
                    deeper.data_mut().iter_mut().for_each(|v| *v *= RELIEF_GAIN);
                    detrend_height(&deeper, &params.horizon, wrap).map_err(err)?
                } else {
                    combined_height(normals, &params).map_err(err)?
                };
                let (hor, bent) = horizon(&smooth_height, extras.bent_normals)?;
                bent_out = bent;
                combined_from_parts(normals, &smooth_height, &hor, &params).map_err(err)?
            }
        };
        if extras.height {
            height_out = height;
        }
        ao
    };
    stage("post");
    settings.post.post_process().apply(&mut ao).map_err(err)?;
    Ok(Outputs {
        ao,
        height: height_out,
        bent_normals: bent_out,
        wrap: wrap_decision,
        no_data: 0,
    })
}

/// Integrates the height field of `normals` with the settings' wrap (`auto` resolved on
/// `normals`), `min_nz` and `height_scale` (texel units, mean zero).
pub fn compute_height(
    settings: &Settings,
    normals: &PackedNormals,
) -> Result<ScalarMap, PipelineError> {
    Ok(compute_height_report(settings, normals)?.0)
}

/// [`compute_height`] with the wrap decision, when `wrap = "auto"`.
pub fn compute_height_report(
    settings: &Settings,
    normals: &PackedNormals,
) -> Result<(ScalarMap, Option<WrapDecision>), PipelineError> {
    let invalid = |e: aomap::Error| PipelineError::InvalidSetting(e.to_string());
    settings.height_params().validate().map_err(invalid)?;
    let (wrap, decision) = resolve_wrap(settings.wrap, normals);
    // Texels without data integrate as flat, as in every AO method (see [`compute_covered`]):
    // only then are the normals unpacked into planes to be patched; otherwise the integration
    // reads the packed rows, as the AO methods do.
    let coverage = Coverage::of_normals(normals);
    let params = settings.height_params();
    let height = if coverage.is_complete() {
        aomap::progress::stage("integrate");
        integrate_normals(&WithWrap::new(normals, wrap), &params)
    } else {
        let mut planes = normals.to_normal_map().with_wrap(wrap);
        coverage
            .flatten(&mut planes)
            .map_err(PipelineError::Compute)?;
        aomap::progress::stage("integrate");
        integrate_normals(&planes, &params)
    };
    Ok((height.map_err(PipelineError::Compute)?, decision))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decide::{resolve_convention, resolve_wrap};
    use crate::settings::OrAuto;
    use aomap::{Convention, PackedData, Wrap};
    /// A tileable synthetic map (`crop = None`) or a window cut out of it, 8-bit.
    fn synthetic(crop: Option<(usize, usize)>) -> PackedNormals {
        use aomap_synth::{generate, normals_from_height, Kind};
        let map = normals_from_height(&generate(Kind::Rock, 160, 128, 4), Wrap::Repeat);
        let (w, h) = crop.unwrap_or((160, 128));
        let map = match crop {
            Some(_) => NormalMap::from_fn(w, h, |x, y| map.get(x + 13, y + 7)).unwrap(),
            None => map,
        };
        PackedNormals::new(
            w,
            h,
            3,
            PackedData::U8(map.to_rgb8(Convention::OpenGl)),
            Convention::OpenGl,
        )
        .unwrap()
    }

    #[test]
    fn auto_wrap_repeats_tiles_and_clamps_crops() {
        let (w, d) = resolve_wrap(OrAuto::Auto, &synthetic(None));
        let d = d.unwrap();
        assert_eq!(
            (w, d.wrap, d.fallback),
            (Wrap::Repeat, "repeat", false),
            "{d:?}"
        );
        assert!(d.horizontal.tiles && d.vertical.tiles);
        let (w, d) = resolve_wrap(OrAuto::Auto, &synthetic(Some((110, 100))));
        let d = d.unwrap();
        assert_eq!(
            (w, d.wrap, d.detected),
            (Wrap::Clamp, "clamp", "clamp"),
            "{d:?}"
        );
        assert_eq!(
            resolve_wrap(OrAuto::Fixed(Wrap::Clamp), &synthetic(None)),
            (Wrap::Clamp, None)
        );
        // A flat map has no evidence: repeat, flagged as the fallback.
        let flat = NormalMap::flat(32, 32).unwrap();
        let (w, d) = resolve_wrap(OrAuto::Auto, &flat);
        assert_eq!((w, d.unwrap().fallback), (Wrap::Repeat, true));
    }

    #[test]
    fn compute_runs_with_the_resolved_wrap() {
        let crop = synthetic(Some((110, 100)));
        for method in Method::ALL.iter().copied() {
            let auto = Settings {
                method,
                wrap: OrAuto::Auto,
                rays: 16,
                directions: 4,
                radius: 8.0,
                ..Settings::default()
            };
            let out = compute(&auto, &crop, Extras::default()).unwrap();
            assert_eq!(out.wrap.unwrap().wrap, "clamp", "{method}");
            let clamp = compute_ao(&auto.with_wrap(Wrap::Clamp), &crop).unwrap();
            assert_eq!(out.ao, clamp, "{method}");
            let repeat = compute_ao(&auto.with_wrap(Wrap::Repeat), &crop).unwrap();
            assert_ne!(out.ao, repeat, "{method}");
        }
        let auto = Settings {
            wrap: OrAuto::Auto,
            ..Settings::default()
        };
        let (height, d) = compute_height_report(&auto, &crop).unwrap();
        assert_eq!(d.unwrap().wrap, "clamp");
        assert_eq!(
            height,
            compute_height(&auto.with_wrap(Wrap::Clamp), &crop).unwrap()
        );
    }

    #[test]
    fn auto_convention_detects_a_directx_map() {
        use aomap_synth::{generate, normals_from_height, Kind};
        let map = normals_from_height(&generate(Kind::Cobbles, 64, 48, 1), Wrap::Repeat);
        let packed = |c: Convention| {
            PackedNormals::new(
                64,
                48,
                3,
                PackedData::U8(map.to_rgb8(c)),
                Convention::OpenGl,
            )
            .unwrap()
        };
        let (normals, dx) = (packed(Convention::OpenGl), packed(Convention::DirectX));
        let (_, d) = resolve_convention(OrAuto::Auto, normals);
        assert_eq!(d.unwrap().convention, "opengl");
        let (resolved, d) = resolve_convention(OrAuto::Auto, dx);
        let d = d.unwrap();
        assert_eq!((d.convention, d.fallback), ("directx", false), "{d:?}");
        assert_eq!(resolved.convention(), Convention::DirectX);
        let (fixed, d) = resolve_convention(OrAuto::Fixed(Convention::OpenGl), resolved);
        assert!(d.is_none());
        assert_eq!(fixed.convention(), Convention::OpenGl);
    }

    fn bumpy(w: usize, h: usize) -> PackedNormals {
        let mut rgb = Vec::with_capacity(w * h * 3);
        for y in 0..h {
            for x in 0..w {
                let nx = (x as f32 * 0.9).sin() * 0.5;
                let ny = (y as f32 * 0.7).cos() * 0.4;
                let nz = (1.0 - nx * nx - ny * ny).sqrt();
                for c in [nx, ny, nz] {
                    rgb.push(((c * 0.5 + 0.5) * 255.0).round() as u8);
                }
            }
        }
        PackedNormals::new(w, h, 3, PackedData::U8(rgb), Convention::OpenGl).unwrap()
    }

    #[test]
    fn compute_ao_is_the_method_then_post() {
        let normals = bumpy(9, 7);
        let mut s = Settings {
            method: Method::Differential,
            strength: 3.0,
            ..Settings::default()
        };
        let plain = compute_ao(&s, &normals).unwrap();
        let direct = differential_ao(&normals.to_normal_map(), &s.differential_params()).unwrap();
        assert_eq!(plain, direct);
        assert!(plain.data().iter().any(|&v| v < 0.999));

        s.post.invert = true;
        s.post.gamma = 2.0;
        let post = compute_ao(&s, &normals).unwrap();
        let mut expected = direct.clone();
        s.post.post_process().apply(&mut expected).unwrap();
        assert_eq!(post, expected);
    }

    #[test]
    fn compute_ao_validates() {
        let s = Settings {
            step: 0.0,
            ..Settings::default()
        };
        assert!(matches!(
            compute_ao(&s, &bumpy(2, 2)),
            Err(PipelineError::InvalidSetting(_))
        ));
    }
}
