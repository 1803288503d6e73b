//! The *write* phase's encoding: which file each output goes to, the checks made on output
//! paths before anything is computed, and the encoders of the AO and height outputs.

use std::path::Path;

use aomap::ScalarMap;
use aomap_io::{BitDepth, OutputFormat};

use crate::{files, Method, PipelineError, Settings};

/// Encodes an AO map in `format` with the settings' bit depth and compression.
pub fn encode_ao(
    settings: &Settings,
    ao: &ScalarMap,
    format: OutputFormat,
) -> Result<Vec<u8>, PipelineError> {
    Ok(aomap_io::encode_scalar_map(
        ao,
        format,
        &settings.write_options(false),
    )?)
}

/// Writes an AO map to `path` (format from the extension) atomically, with the settings' bit
/// depth and compression. An existing file is replaced only when `overwrite` is set.
pub fn write_ao(
    settings: &Settings,
    ao: &ScalarMap,
    path: &Path,
    overwrite: bool,
) -> Result<(), PipelineError> {
    Ok(aomap_io::write_scalar_map(
        ao,
        path,
        &settings.write_options(overwrite),
    )?)
}

/// Where a run writes its results.
#[derive(Debug, Clone, Default)]
pub struct OutputPaths {
    /// The AO map (format from the extension).
    pub ao: std::path::PathBuf,
    /// The integrated height field: EXR in texels, other formats normalised to [0, 1] at 16 bits.
    pub height: Option<std::path::PathBuf>,
    /// The bent normals, encoded in the settings' convention.
    pub bent_normals: Option<std::path::PathBuf>,
    /// Pack the AO into `output.pack_channel` of this texture (created when missing) instead of
    /// writing `ao`; see [`aomap_io::pack_into`].
    pub pack_into: Option<std::path::PathBuf>,
    /// A validity mask read with the input (white = valid, same size): texels outside it are
    /// treated as having no data ([`compute_covered`]).
    pub mask: Option<std::path::PathBuf>,
}

/// The kind of file an output path receives, for [`check_output_format`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// The AO map.
    Ao,
    /// The integrated height field.
    Height,
    /// The bent normals.
    BentNormals,
}

/// The format of an output path, refusing what its encoder would refuse with these settings:
/// an unknown extension, 16-bit TGA for the AO and the bent normals, DDS bent normals. Only the
/// path and the settings are looked at.
pub fn check_output_format(
    settings: &Settings,
    kind: OutputKind,
    path: &Path,
) -> Result<OutputFormat, PipelineError> {
    let format = OutputFormat::from_path(path)?;
    let refuse = |detail: &str| {
        Err(PipelineError::Io(aomap_io::IoError::new(
            path,
            aomap_io::IoErrorKind::UnsupportedOutput(detail.to_owned()),
        )))
    };
    let sixteen = settings.output.bits == BitDepth::Sixteen;
    match (kind, format) {
        (OutputKind::Ao, OutputFormat::Tga) if sixteen => {
            refuse("TGA has no 16-bit greyscale; use PNG or TIFF for 16-bit output")
        }
        (OutputKind::BentNormals, OutputFormat::Dds) => {
            refuse("normal maps are not written as DDS; use PNG, TIFF, TGA or EXR")
        }
        (OutputKind::BentNormals, OutputFormat::Tga) if sixteen => {
            refuse("TGA is written 8-bit only; use PNG or TIFF for 16-bit output")
        }
        _ => Ok(format),
    }
}

/// Checks everything about `paths` that the arguments alone tell: every output's format
/// ([`check_output_format`]), the extension of a packing target that does not exist yet, and
/// that bent normals come from a method that computes them.
pub fn check_output_formats(settings: &Settings, paths: &OutputPaths) -> Result<(), PipelineError> {
    match &paths.pack_into {
        Some(target) => {
            if std::fs::symlink_metadata(target).is_err() {
                let format = OutputFormat::from_path(target)?;
                if format == OutputFormat::Exr {
                    return Err(PipelineError::Io(aomap_io::IoError::new(
                        target,
                        aomap_io::IoErrorKind::UnsupportedOutput(
                            "packing creates PNG, TGA, TIFF or DDS files, not OpenEXR".to_owned(),
                        ),
                    )));
                }
            }
        }
        None => {
            check_output_format(settings, OutputKind::Ao, &paths.ao)?;
        }
    }
    if let Some(path) = &paths.height {
        check_output_format(settings, OutputKind::Height, path)?;
    }
    if let Some(path) = &paths.bent_normals {
        if !matches!(settings.method, Method::Horizon | Method::Combined) {
            return Err(PipelineError::InvalidSetting(format!(
                "bent normals come from the horizon sweep: use --method horizon or combined, \
                 not {}",
                settings.method
            )));
        }
        check_output_format(settings, OutputKind::BentNormals, path)?;
    }
    Ok(())
}

/// Checks that every output of `paths` can be written: its folder exists and, without
/// `overwrite`, it does not exist yet (a packing target is modified in place by design).
pub fn check_output_files(paths: &OutputPaths, overwrite: bool) -> Result<(), PipelineError> {
    if paths.pack_into.is_none() {
        aomap_io::check_destination(&paths.ao, overwrite)?;
    }
    for path in [&paths.height, &paths.bent_normals].into_iter().flatten() {
        aomap_io::check_destination(path, overwrite)?;
    }
    if let Some(target) = &paths.pack_into {
        let exists = std::fs::symlink_metadata(target).is_ok();
        aomap_io::check_destination(target, exists)?;
    }
    Ok(())
}

/// Checks the outputs against the input's size, before any computation: the packing target's
/// header (format, size, channel) and the formats' size limits.
pub fn check_output_sizes(
    settings: &Settings,
    paths: &OutputPaths,
    width: usize,
    height: usize,
) -> Result<(), PipelineError> {
    if let Some(target) = &paths.pack_into {
        aomap_io::check_pack_target(target, settings.output.pack_channel, width, height)?;
    }
    let ao = paths.pack_into.is_none().then_some(&paths.ao);
    for path in [ao, paths.height.as_ref(), paths.bent_normals.as_ref()]
        .into_iter()
        .flatten()
    {
        if OutputFormat::from_path(path)? == OutputFormat::Tga && width.max(height) > 65535 {
            return Err(PipelineError::Io(aomap_io::IoError::new(
                path,
                aomap_io::IoErrorKind::UnsupportedOutput(format!(
                    "{width}x{height} is too large for TGA (at most 65535 texels a side)"
                )),
            )));
        }
    }
    Ok(())
}

/// Encodes an AO map for `path` (format from the extension); errors name `path`.
pub(crate) fn encode_ao_for(
    settings: &Settings,
    ao: &ScalarMap,
    path: &Path,
) -> Result<Vec<u8>, PipelineError> {
    let format = OutputFormat::from_path(path)?;
    aomap_io::encode_scalar_map(ao, format, &settings.write_options(false))
        .map_err(|e| PipelineError::Io(e.with_path(path)))
}

/// Encodes a height field for `path`: raw texels to EXR, `(h − min)/(max − min)` at 16 bits to
/// the integer formats (8 bits for TGA, which has no 16-bit grey). Errors name `path`.
pub fn encode_height(
    settings: &Settings,
    height: &ScalarMap,
    path: &Path,
) -> Result<Vec<u8>, PipelineError> {
    let format = OutputFormat::from_path(path)?;
    let mut opts = settings.write_options(false);
    let bytes = if format == OutputFormat::Exr {
        aomap_io::encode_scalar_map(height, format, &opts)
    } else {
        opts.bits = if format == OutputFormat::Tga {
            aomap_io::BitDepth::Eight
        } else {
            aomap_io::BitDepth::Sixteen
        };
        aomap_io::encode_scalar_map(&height.normalized(), format, &opts)
    };
    bytes.map_err(|e| PipelineError::Io(e.with_path(path)))
}

/// Writes a height field (see [`encode_height`]) atomically; an existing file is replaced only
/// when `overwrite` is set.
pub fn write_height(
    settings: &Settings,
    height: &ScalarMap,
    path: &Path,
    overwrite: bool,
) -> Result<(), PipelineError> {
    aomap_io::check_destination(path, overwrite)?;
    let bytes = encode_height(settings, height, path)?;
    Ok(files::write_all_or_none(&[files::PendingFile {
        path: path.to_path_buf(),
        bytes,
        replace: overwrite,
    }])?)
}
