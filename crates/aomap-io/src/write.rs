//! Encoding AO/height maps (and normal maps): the output format from the path, the samples the
//! format takes, and dispatch to the format's encoder; then the atomic write ([`crate::files`]).

use std::path::Path;

use aomap::{Convention, NormalMap, PackedData, ScalarMap};

use crate::error::{IoError, IoErrorKind};
use crate::files::write_atomic;
use crate::formats::raster::{self, Encoder};
use crate::formats::{dds, exr, tga};
use crate::options::{BitDepth, WriteOptions};
use crate::raw::{RawImage, Samples};

/// Extensions accepted for outputs, as listed in messages.
const OUTPUT_EXTENSIONS: &str = ".png, .tif, .tiff, .tga, .exr or .dds";

/// Stand-in file name for errors of the `encode_*` functions, which have no file.
const IN_MEMORY: &str = "(in memory)";

/// Output container, chosen from the output path's extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputFormat {
    Png,
    Tiff,
    Tga,
    Exr,
    /// DirectDraw Surface with a full mip chain, BC4 or uncompressed R8/R16
    /// ([`DdsFormat`](crate::DdsFormat)).
    Dds,
}

impl OutputFormat {
    /// The format for `path`'s extension (case-insensitive): png, tif/tiff, tga, exr, dds.
    pub fn from_path(path: &Path) -> Result<Self, IoError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        let refuse = |detail| Err(IoError::new(path, IoErrorKind::UnsupportedOutput(detail)));
        match ext.as_deref() {
            Some("png") => Ok(OutputFormat::Png),
            Some("tif") | Some("tiff") => Ok(OutputFormat::Tiff),
            Some("tga") => Ok(OutputFormat::Tga),
            Some("exr") => Ok(OutputFormat::Exr),
            Some("dds") => Ok(OutputFormat::Dds),
            Some(other) => refuse(format!(
                "'.{other}' is not an output format (use {OUTPUT_EXTENSIONS})"
            )),
            None => refuse(format!("no file extension (use {OUTPUT_EXTENSIONS})")),
        }
    }

    /// The usual extension of the format, without the dot.
    pub fn extension(self) -> &'static str {
        match self {
            OutputFormat::Png => "png",
            OutputFormat::Tiff => "tif",
            OutputFormat::Tga => "tga",
            OutputFormat::Exr => "exr",
            OutputFormat::Dds => "dds",
        }
    }
}

/// Encodes a scalar map (values in [0, 1] for integer formats; EXR keeps the raw floats).
///
/// Integer formats are grey: 8-bit is `round(clamp(v, 0, 1) · 255)`, 16-bit the same with
/// 65535 (PNG and TIFF; TGA has no 16-bit grey and is refused). TIFF is written uncompressed,
/// the one layout every TIFF reader accepts; TGA is run-length encoded, top-down, with no packet
/// crossing a row (see [`crate::formats::tga`]). OpenEXR stores the `f32` values unchanged in
/// one channel named [`EXR_SCALAR_CHANNEL`](crate::EXR_SCALAR_CHANNEL), ZIP-compressed
/// (lossless). DDS is described in [`crate::formats::dds`].
pub fn encode_scalar_map(
    map: &ScalarMap,
    format: OutputFormat,
    opts: &WriteOptions,
) -> Result<Vec<u8>, IoError> {
    encode_scalar(map, format, opts).map_err(|kind| IoError::new(IN_MEMORY, kind))
}

fn encode_scalar(
    map: &ScalarMap,
    format: OutputFormat,
    opts: &WriteOptions,
) -> Result<Vec<u8>, IoErrorKind> {
    check_dimensions(map.width(), map.height(), format)?;
    let raw = |samples| RawImage::from_scalar(map, samples);
    match (format, opts.bits) {
        // The map's own values, without a copy.
        (OutputFormat::Exr, _) => {
            exr::encode(map.data(), map.width(), map.height(), 1, opts.compression)
        }
        (OutputFormat::Dds, _) => dds::encode(raw(Samples::F32), opts.dds_format()),
        (OutputFormat::Tga, BitDepth::Sixteen) => Err(IoErrorKind::UnsupportedOutput(
            "TGA has no 16-bit greyscale; use PNG or TIFF for 16-bit output".to_string(),
        )),
        (format, bits) => encode_integer(&raw(integer_samples(bits)), format, opts),
    }
}

/// Writes a scalar map to `path` (format from the extension), atomically.
pub fn write_scalar_map(map: &ScalarMap, path: &Path, opts: &WriteOptions) -> Result<(), IoError> {
    let format = OutputFormat::from_path(path)?;
    let bytes = encode_scalar_map(map, format, opts).map_err(|e| e.with_path(path))?;
    write_atomic(path, &bytes, opts.overwrite)
}

/// Encodes a normal map as RGB in the given convention (PNG/TIFF/TGA 8/16-bit, EXR float).
///
/// Integer formats use `v = round((n + 1) / 2 · max)` (see [`NormalMap::to_rgb8`]); TGA is
/// 8-bit only. OpenEXR stores `f32` `c = clamp((n + 1) / 2, 0, 1)`, encoded like the integer
/// formats rather than signed: a signed map with no negative component (a flat map, say) could
/// not be told from an encoded one when read back, whereas encoded floats always can.
pub fn encode_normal_map(
    map: &NormalMap,
    convention: Convention,
    format: OutputFormat,
    opts: &WriteOptions,
) -> Result<Vec<u8>, IoError> {
    encode_normals(map, convention, format, opts).map_err(|kind| IoError::new(IN_MEMORY, kind))
}

fn encode_normals(
    map: &NormalMap,
    convention: Convention,
    format: OutputFormat,
    opts: &WriteOptions,
) -> Result<Vec<u8>, IoErrorKind> {
    check_dimensions(map.width(), map.height(), format)?;
    let raw = |samples| RawImage::from_normals(map, convention, samples);
    match (format, opts.bits) {
        (OutputFormat::Exr, _) => {
            let raw = raw(Samples::F32);
            let PackedData::F32(data) = &raw.data else {
                unreachable!("asked for f32 samples")
            };
            exr::encode(data, raw.width, raw.height, raw.channels, opts.compression)
        }
        (OutputFormat::Dds, _) => Err(IoErrorKind::UnsupportedOutput(
            "normal maps are not written as DDS; use PNG, TIFF, TGA or EXR".to_string(),
        )),
        (OutputFormat::Tga, BitDepth::Sixteen) => Err(IoErrorKind::UnsupportedOutput(
            "TGA is written 8-bit only; use PNG or TIFF for 16-bit output".to_string(),
        )),
        (format, bits) => encode_integer(&raw(integer_samples(bits)), format, opts),
    }
}

/// Writes a normal map to `path` (format from the extension), atomically.
pub fn write_normal_map(
    map: &NormalMap,
    convention: Convention,
    path: &Path,
    opts: &WriteOptions,
) -> Result<(), IoError> {
    let format = OutputFormat::from_path(path)?;
    let bytes = encode_normal_map(map, convention, format, opts).map_err(|e| e.with_path(path))?;
    write_atomic(path, &bytes, opts.overwrite)
}

fn integer_samples(bits: BitDepth) -> Samples {
    match bits {
        BitDepth::Eight => Samples::U8,
        BitDepth::Sixteen => Samples::U16,
    }
}

/// Encodes 8- or 16-bit samples as PNG, TIFF or (8-bit) TGA.
fn encode_integer(
    raw: &RawImage,
    format: OutputFormat,
    opts: &WriteOptions,
) -> Result<Vec<u8>, IoErrorKind> {
    match format {
        OutputFormat::Png => raster::encode(raw, Encoder::Png(opts.compression)),
        OutputFormat::Tiff => raster::encode(raw, Encoder::Tiff),
        OutputFormat::Tga => tga::encode(raw),
        OutputFormat::Exr | OutputFormat::Dds => unreachable!("encoded from f32 values"),
    }
}

/// Checks that the format can hold the dimensions.
fn check_dimensions(width: usize, height: usize, format: OutputFormat) -> Result<(), IoErrorKind> {
    let max: u64 = match format {
        OutputFormat::Tga => u16::MAX.into(),
        // PNG's limit; TIFF and the `image` encoders take u32 dimensions.
        OutputFormat::Png => (1 << 31) - 1,
        OutputFormat::Tiff => u32::MAX.into(),
        OutputFormat::Exr => i32::MAX as u64,
        OutputFormat::Dds => u32::MAX.into(),
    };
    let fits = |v: usize| (v as u64) <= max;
    if fits(width) && fits(height) {
        Ok(())
    } else {
        Err(IoErrorKind::UnsupportedOutput(format!(
            "{width}x{height} is too large for {} (at most {max} texels a side)",
            format.extension().to_ascii_uppercase()
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn output_format_from_extension() {
        let f = |p: &str| OutputFormat::from_path(Path::new(p));
        assert_eq!(f("a.png").unwrap(), OutputFormat::Png);
        assert_eq!(f("a.PNG").unwrap(), OutputFormat::Png);
        assert_eq!(f("dir.x/a.Tif").unwrap(), OutputFormat::Tiff);
        assert_eq!(f("a.tiff").unwrap(), OutputFormat::Tiff);
        assert_eq!(f("a.TGA").unwrap(), OutputFormat::Tga);
        assert_eq!(f("a.exr").unwrap(), OutputFormat::Exr);
        assert_eq!(f("a.DDS").unwrap(), OutputFormat::Dds);
        for bad in ["a.jpg", "a", "a.png.bak", ".png"] {
            let e = f(bad).unwrap_err();
            assert!(
                matches!(e.kind(), IoErrorKind::UnsupportedOutput(_)),
                "{bad}"
            );
            assert_eq!(e.path(), Path::new(bad));
        }
    }

    #[test]
    fn oversized_tga_is_refused() {
        assert!(check_dimensions(65535, 1, OutputFormat::Tga).is_ok());
        assert!(matches!(
            check_dimensions(65536, 1, OutputFormat::Tga),
            Err(IoErrorKind::UnsupportedOutput(_))
        ));
    }

    #[test]
    fn encoder_errors_name_no_file_until_written() {
        let map = ScalarMap::from_vec(1, 1, vec![0.5]).unwrap();
        let opts = WriteOptions {
            bits: BitDepth::Sixteen,
            ..Default::default()
        };
        let e = encode_scalar_map(&map, OutputFormat::Tga, &opts).unwrap_err();
        assert_eq!(e.path(), Path::new(IN_MEMORY));
        let e = write_scalar_map(&map, Path::new("nowhere/ao.tga"), &opts).unwrap_err();
        assert_eq!(e.path(), Path::new("nowhere/ao.tga"));
    }
}
