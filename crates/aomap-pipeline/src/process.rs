//! One file through every phase: read, decide, run, write, with a report of what was decided
//! and how long each stage took.

use std::borrow::Cow;
use std::path::Path;

use aomap::PackedNormals;
use aomap_io::OutputFormat;
use serde::Serialize;

use crate::decide::{
    convention_for, resolve_convention, ConventionDecision, DecisionCache, WrapDecision,
};
use crate::outputs::{
    check_output_files, check_output_format, check_output_formats, check_output_sizes,
    encode_ao_for, encode_height, OutputKind, OutputPaths,
};
use crate::run::{compute_height_report, mask_fits, Extras};
use crate::{evidence, files, PipelineError, Settings};

/// Reads the normal map at `input`, computes its AO and writes it to `output`.
pub fn process_file(
    settings: &Settings,
    input: &Path,
    output: &Path,
    overwrite: bool,
) -> Result<(), PipelineError> {
    let paths = OutputPaths {
        ao: output.to_path_buf(),
        ..Default::default()
    };
    process_file_with_extras(settings, input, &paths, overwrite)
}

/// What one file's run did: the decisions made automatically, the size and the time spent.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RunReport {
    /// Width of the input in texels (0 when it could not be read).
    pub width: usize,
    /// Height of the input in texels.
    pub height: usize,
    /// The convention decision, when `convention = "auto"`.
    pub convention: Option<ConventionDecision>,
    /// The wrap decision, when `wrap = "auto"`.
    pub wrap: Option<WrapDecision>,
    /// The height map used (or found and refused), when `height_map` is set.
    pub height_map: Option<crate::height_map::HeightMapReport>,
    /// What the user should know about the height map: none found for `auto`, the
    /// differential method ignoring it, a poor fit.
    pub height_note: Option<String>,
    /// Texels without data, given `post.fill` instead of an AO ([`compute_covered`]).
    pub no_data: usize,
    /// Milliseconds spent reading and decoding the input (and, for the methods that use one,
    /// the height map, read at the same time).
    pub read_ms: f64,
    /// Milliseconds spent computing (detection, method, post-processing).
    pub compute_ms: f64,
    /// Milliseconds spent encoding and writing the outputs.
    pub write_ms: f64,
    /// Milliseconds of each computing stage, in order (they add up to `compute_ms`).
    pub stages_ms: crate::stages::StageTimes,
}

/// Reads the normal map at `input`, computes its AO (and the extra maps `paths` asks for) and
/// writes them.
pub fn process_file_with_extras(
    settings: &Settings,
    input: &Path,
    paths: &OutputPaths,
    overwrite: bool,
) -> Result<(), PipelineError> {
    let mut report = RunReport::default();
    process_file_report(settings, input, paths, overwrite, &mut report)
}

/// [`process_file_with_extras`], filling `report` as it goes (so a failure still reports the
/// stages that ran).
///
/// Every output is checked before the input is read (formats, folders, existing files) and the
/// packing target's header against the input's size before any computation; the outputs are
/// then encoded in memory and written all or none ([`files::write_all_or_none`]).
pub fn process_file_report(
    settings: &Settings,
    input: &Path,
    paths: &OutputPaths,
    overwrite: bool,
    report: &mut RunReport,
) -> Result<(), PipelineError> {
    process_file_checked(settings, input, paths, overwrite, false, report)
}

/// [`process_file_report`]; with `check_content`, an input that does not look like a normal
/// map (a single-channel image, or texels failing [`evidence::NormalMapEvidence::is_normal_map`])
/// is refused with [`PipelineError::NotANormalMap`] before any computation. For files a directory
/// scan found, whose name said nothing.
pub fn process_file_checked(
    settings: &Settings,
    input: &Path,
    paths: &OutputPaths,
    overwrite: bool,
    check_content: bool,
    report: &mut RunReport,
) -> Result<(), PipelineError> {
    let ms = |t: std::time::Instant| t.elapsed().as_secs_f64() * 1e3;
    settings.validate()?;
    check_output_formats(settings, paths)?;
    check_output_files(paths, overwrite)?;
    let t = std::time::Instant::now();
    // Told to the observer (the progress bar, Python's callback) but not timed as a computing
    // stage: the report keeps the reading and writing in `ms.read` and `ms.write`.
    aomap::progress::stage("read");
    // The height map, when the method uses one, is read beside the normal map: each decoder
    // keeps a core busy that the other would leave idle. Its outcome is looked at only where
    // it was before, after the normal map's and the outputs' checks, so the error reported for
    // a file is the same.
    let (normals, height_read) = rayon::join(
        || read_input(settings, input, check_content),
        || {
            settings
                .uses_height()
                .then(|| crate::height_map::read_for(settings, input))
        },
    );
    let normals = normals?;
    report.read_ms = ms(t);
    report.width = normals.width();
    report.height = normals.height();
    check_output_sizes(settings, paths, normals.width(), normals.height())?;
    let mask = match &paths.mask {
        Some(path) => {
            let mask = aomap_io::read_mask(path, &settings.read_options())?;
            mask_fits(&mask, normals.width(), normals.height())
                .map_err(|m| PipelineError::InvalidSetting(format!("{}: {m}", path.display())))?;
            Some(mask)
        }
        None => None,
    };
    let raw_height = if let Some(height_read) = height_read {
        let (raw, note) = height_read?;
        report.height_note = note;
        match raw {
            // A map `auto` found whose shape cannot match the normal map is passed over
            // (a named one is refused by the run, in one sentence).
            Some(raw) if matches!(raw.origin, crate::height_map::Origin::Found(_)) => {
                let name = raw.name();
                let size = (raw.map.width(), raw.map.height());
                match crate::height_map::aspect_fits(&name, size, (report.width, report.height)) {
                    Ok(()) => Some(raw),
                    Err(why) => {
                        report.height_note =
                            Some(format!("{why}: {}", crate::height_map::FALLBACK));
                        None
                    }
                }
            }
            raw => raw,
        }
    } else {
        if settings.height_map != crate::settings::HeightSource::None {
            report.height_note = Some("the differential method ignores the height map".to_owned());
        }
        None
    };
    let t = std::time::Instant::now();
    let extras = Extras {
        height: paths.height.is_some(),
        bent_normals: paths.bent_normals.is_some(),
    };
    let (baked, stages) = crate::stages::timed(|| {
        bake_normals(
            settings,
            normals,
            mask.as_ref(),
            raw_height.map(Cow::Owned),
            extras,
        )
    });
    report.stages_ms = stages;
    let Baked {
        outputs: out,
        convention,
        convention_decision,
        height_map,
    } = baked?;
    report.convention = convention_decision;
    if let Some(h) = &height_map {
        if report.height_note.is_none() {
            report.height_note = h.note.clone();
        }
    }
    report.height_map = height_map;
    report.wrap = out.wrap;
    report.no_data = out.no_data;
    report.compute_ms = ms(t);
    let t = std::time::Instant::now();
    aomap::progress::stage("write");
    let mut pending = Vec::with_capacity(3);
    match &paths.pack_into {
        Some(target) => {
            let (bytes, created) = aomap_io::encode_pack(
                &out.ao,
                target,
                settings.output.pack_channel,
                settings.output.bits,
            )?;
            pending.push(files::PendingFile {
                path: target.clone(),
                bytes,
                replace: !created,
            });
        }
        None => pending.push(files::PendingFile {
            path: paths.ao.clone(),
            bytes: encode_ao_for(settings, &out.ao, &paths.ao)?,
            replace: overwrite,
        }),
    }
    if let (Some(path), Some(height)) = (&paths.height, &out.height) {
        pending.push(files::PendingFile {
            path: path.clone(),
            bytes: encode_height(settings, height, path)?,
            replace: overwrite,
        });
    }
    if let (Some(path), Some(bent)) = (&paths.bent_normals, &out.bent_normals) {
        let format = OutputFormat::from_path(path)?;
        let bytes = aomap_io::encode_normal_map(
            bent,
            convention,
            format,
            &settings.write_options(overwrite),
        )
        .map_err(|e| e.with_path(path))?;
        pending.push(files::PendingFile {
            path: path.clone(),
            bytes,
            replace: overwrite,
        });
    }
    files::write_all_or_none(&pending)?;
    report.write_ms = ms(t);
    Ok(())
}

/// What [`bake_normals`] computed, and the convention it read the normals in.
#[derive(Debug, Clone)]
pub struct Baked {
    /// The AO and the extra maps asked for.
    pub outputs: crate::Outputs,
    /// The convention the normals were read in (the bent normals are written in it).
    pub convention: aomap::Convention,
    /// The convention decision, when `convention = "auto"` and the result depends on it.
    pub convention_decision: Option<ConventionDecision>,
    /// What was done with the height map, when one was given.
    pub height_map: Option<crate::height_map::HeightMapReport>,
}

/// The *decide* and *run* phases of a file run on decoded `normals` (decoded with
/// [`Settings::read_options`]): the convention is decided when the result depends on it
/// ([`convention_for`]: the differential AO is the same in either), then the AO and `extras`
/// are computed with the texels without data (and those `mask` marks) handled as
/// [`compute_covered`] says. Every front end that has the texels in memory calls this, so
/// its AO is the bytes a file run writes.
///
/// With a `height` map (and a height-based method), its depth is fitted to the normals in
/// their decided convention and it replaces the integration ([`crate::height_map::prepare`]);
/// one given by value is consumed there.
pub fn bake_normals(
    settings: &Settings,
    normals: PackedNormals,
    mask: Option<&aomap::ScalarMap>,
    height: Option<Cow<'_, crate::height_map::RawHeight>>,
    extras: Extras,
) -> Result<Baked, PipelineError> {
    settings.validate()?;
    let (convention, convention_decision) =
        convention_for(settings, extras, &normals, &DecisionCache::default());
    let normals = normals.with_convention(convention);
    let convention = normals.convention();
    let (outputs, height_map) =
        crate::run::run_with_maps(settings, &normals, None, mask, height, extras)?;
    Ok(Baked {
        outputs,
        convention,
        convention_decision,
        height_map,
    })
}

/// `aomap height`'s computation on decoded `normals`: the convention (`auto` always decided:
/// the height's sign depends on it), then [`compute_height_report`]. Returns the height (texel
/// units, mean zero) with the convention and wrap decisions.
pub fn height_of_normals(
    settings: &Settings,
    normals: PackedNormals,
) -> Result<
    (
        aomap::ScalarMap,
        Option<ConventionDecision>,
        Option<WrapDecision>,
    ),
    PipelineError,
> {
    settings.validate()?;
    let (normals, convention) = resolve_convention(settings.convention, normals);
    let (height, wrap) = compute_height_report(settings, &normals)?;
    Ok((height, convention, wrap))
}

/// Reads the normal map at `input`; with `check_content`, refuses what does not look like one.
fn read_input(
    settings: &Settings,
    input: &Path,
    check_content: bool,
) -> Result<PackedNormals, PipelineError> {
    let not_normal = |reason: String| PipelineError::NotANormalMap {
        path: input.to_path_buf(),
        reason,
    };
    match aomap_io::read_packed_normals(input, &settings.read_options()) {
        Err(e) if check_content && matches!(e.kind(), aomap_io::IoErrorKind::SingleChannel) => Err(
            not_normal("single-channel image (a height or grey map)".to_owned()),
        ),
        Err(e) => Err(e.into()),
        Ok(normals) => {
            if check_content {
                let e = evidence::normal_map_evidence(&normals);
                if !e.is_normal_map() {
                    return Err(not_normal(e.describe()));
                }
            }
            Ok(normals)
        }
    }
}

/// `aomap height` for one file: reads the normal map at `input` (refusing what does not look
/// like one with `check_content`), integrates its height field with the settings' convention
/// (`auto` detected), wrap, `min_nz` and `height_scale`, and writes it to `output`
/// ([`encode_height`]). The output is checked before the input is read.
pub fn process_height_report(
    settings: &Settings,
    input: &Path,
    output: &Path,
    overwrite: bool,
    check_content: bool,
    report: &mut RunReport,
) -> Result<(), PipelineError> {
    let ms = |t: std::time::Instant| t.elapsed().as_secs_f64() * 1e3;
    settings.validate()?;
    check_output_format(settings, OutputKind::Height, output)?;
    aomap_io::check_destination(output, overwrite)?;
    let t = std::time::Instant::now();
    aomap::progress::stage("read");
    let normals = read_input(settings, input, check_content)?;
    report.read_ms = ms(t);
    report.width = normals.width();
    report.height = normals.height();
    let paths = OutputPaths {
        ao: output.to_path_buf(),
        ..Default::default()
    };
    check_output_sizes(settings, &paths, normals.width(), normals.height())?;
    let t = std::time::Instant::now();
    let (result, stages) = crate::stages::timed(|| height_of_normals(settings, normals));
    report.stages_ms = stages;
    let (height, convention, wrap) = result?;
    report.convention = convention;
    report.wrap = wrap;
    report.compute_ms = ms(t);
    let t = std::time::Instant::now();
    aomap::progress::stage("write");
    files::write_all_or_none(&[files::PendingFile {
        path: output.to_path_buf(),
        bytes: encode_height(settings, &height, output)?,
        replace: overwrite,
    }])?;
    report.write_ms = ms(t);
    Ok(())
}
