//! Channel packing: writing an AO map into one channel of an RGB(A) texture (glTF's ORM maps,
//! engine mask maps) and leaving the other channels bit-exact.
//!
//! * **Existing file**: PNG, TGA, TIFF (8 or 16 bits a channel, RGB or RGBA) and uncompressed 8-bit
//!   DDS (RGBA8, BGRA8, BGRX8, RGB8). The format, bit depth, layout and every other channel are
//!   kept; the AO is quantised to the file's depth. A TGA (24- or 32-bit true colour) keeps its
//!   header as it was: image type (uncompressed or RLE), origin and direction, pixel depth, alpha
//!   bits, image ID; see [`crate::formats::tga`]. It must have the AO's dimensions and the
//!   requested channel (asking for `a` in an RGB file is refused rather than adding a channel).
//!   For DDS only mip 0 of the first layer is rewritten; any smaller mips and layers keep their
//!   old bytes. The file is replaced atomically: packing into an existing file is the point, so
//!   this never needs [`WriteOptions::overwrite`](crate::WriteOptions::overwrite).
//! * **New file** (the path does not exist): an RGBA image in the extension's format (PNG, TGA,
//!   TIFF; 8 bits, or 16 with `bits = 16` for PNG/TIFF; DDS `R8G8B8A8_UNORM` without mips), with
//!   the glTF ORM defaults in the other channels: R (occlusion) = 1, G (roughness) = 1,
//!   B (metallic) = 0, A = 1.
//! * JPEG and WebP targets are refused: a lossy re-encode would change the other channels.

use std::path::Path;

use aomap::{PackedData, ScalarMap};
use image::ImageFormat;

use crate::detect::{detect, format_name, Detected};
use crate::error::{IoError, IoErrorKind};
use crate::files::{read_if_exists, write_atomic};
use crate::formats::{dds, no_channel, raster, size_mismatch, tga, Packable};
use crate::options::{BitDepth, Channel};
use crate::raw::RawImage;
use crate::write::OutputFormat;

/// Values of the channels a new packed file starts with (glTF ORM: occlusion, roughness,
/// metallic, alpha), in [0, 1].
pub const NEW_FILE_DEFAULTS: [f32; 4] = [1.0, 1.0, 0.0, 1.0];

/// Writes `ao` into `channel` of the image at `path` (created when missing); returns true when a
/// new file was created. See the module documentation for the rules.
pub fn pack_into(
    ao: &ScalarMap,
    path: &Path,
    channel: Channel,
    new_bits: BitDepth,
) -> Result<bool, IoError> {
    let (out, created) = encode_pack(ao, path, channel, new_bits)?;
    // A new file must not replace one that appeared meanwhile; an existing one is replaced.
    write_atomic(path, &out, !created)?;
    Ok(created)
}

/// The bytes [`pack_into`] would write to `path`, and whether they make a new file (the path
/// does not exist); nothing is written.
pub fn encode_pack(
    ao: &ScalarMap,
    path: &Path,
    channel: Channel,
    new_bits: BitDepth,
) -> Result<(Vec<u8>, bool), IoError> {
    let error = |kind| IoError::new(path, kind);
    let Some(bytes) = read_if_exists(path)? else {
        let format = new_file_format(path)?;
        return Ok((
            new_file(ao, format, channel, new_bits).map_err(error)?,
            true,
        ));
    };
    let out = match target_format(&bytes).map_err(error)? {
        ImageFormat::Dds => dds::pack(ao, bytes, channel),
        ImageFormat::Tga => tga::pack(ao, &bytes, channel),
        f => raster::pack(ao, &bytes, f, channel),
    };
    Ok((out.map_err(error)?, false))
}

/// Checks, from the headers only, that [`pack_into`] would accept `path` for an AO map of
/// `width` × `height`: an existing file's format, size and channels, or a missing one's
/// extension. Directory and permission problems are left to the write.
pub fn check_pack_target(
    path: &Path,
    channel: Channel,
    width: usize,
    height: usize,
) -> Result<(), IoError> {
    let error = |kind| IoError::new(path, kind);
    let Some(bytes) = read_if_exists(path)? else {
        return new_file_format(path).map(|_| ());
    };
    let target: Packable = match target_format(&bytes).map_err(error)? {
        ImageFormat::Dds => dds::packable(&bytes),
        format => raster::packable(&bytes, format),
    }
    .map_err(error)?;
    if (target.width, target.height) != (width, height) {
        return Err(error(size_mismatch(
            target.width,
            target.height,
            width,
            height,
        )));
    }
    if !target.channels[channel.index()] {
        return Err(error(no_channel(channel, target.count)));
    }
    Ok(())
}

/// The format of an existing packing target: DDS, PNG, TGA or TIFF; the others are refused.
fn target_format(bytes: &[u8]) -> Result<ImageFormat, IoErrorKind> {
    let refuse = IoErrorKind::UnsupportedOutput;
    match detect(&bytes[..bytes.len().min(32)]) {
        Detected::Supported(
            f @ (ImageFormat::Dds | ImageFormat::Png | ImageFormat::Tga | ImageFormat::Tiff),
        ) => Ok(f),
        Detected::Supported(f @ (ImageFormat::Jpeg | ImageFormat::WebP)) => Err(refuse(format!(
            "cannot pack into a {} file: lossy re-encoding would change the other channels \
             (use PNG, TGA, TIFF or uncompressed DDS)",
            format_name(f)
        ))),
        Detected::Supported(f) | Detected::Unsupported(f) => Err(refuse(format!(
            "cannot pack into a {} file (use PNG, TGA, TIFF or uncompressed DDS)",
            format_name(f)
        ))),
        Detected::Unknown => Err(IoErrorKind::NotAnImage),
    }
}

/// The format of a new packing target, from its extension (OpenEXR is refused).
fn new_file_format(path: &Path) -> Result<OutputFormat, IoError> {
    match OutputFormat::from_path(path)? {
        OutputFormat::Exr => Err(IoError::new(
            path,
            IoErrorKind::UnsupportedOutput(
                "packing creates PNG, TGA, TIFF or DDS files, not OpenEXR".to_string(),
            ),
        )),
        f => Ok(f),
    }
}

/// A new RGBA file with the ORM defaults and the AO in `channel`: 8 bits a channel, or 16 for
/// PNG and TIFF with `bits` = 16.
fn new_file(
    ao: &ScalarMap,
    format: OutputFormat,
    channel: Channel,
    bits: BitDepth,
) -> Result<Vec<u8>, IoErrorKind> {
    let c = channel.index();
    let rgba = |data| RawImage {
        width: ao.width(),
        height: ao.height(),
        channels: 4,
        data,
    };
    let eight = || {
        let defaults = NEW_FILE_DEFAULTS.map(|v| (v * 255.0) as u8);
        let texels = ao
            .to_u8()
            .into_iter()
            .flat_map(|v| {
                let mut px = defaults;
                px[c] = v;
                px
            })
            .collect();
        rgba(PackedData::U8(texels))
    };
    let sixteen = || {
        let defaults = NEW_FILE_DEFAULTS.map(|v| (v * 65535.0) as u16);
        let texels = ao
            .to_u16()
            .into_iter()
            .flat_map(|v| {
                let mut px = defaults;
                px[c] = v;
                px
            })
            .collect();
        rgba(PackedData::U16(texels))
    };
    let image_format = match format {
        OutputFormat::Dds => return Ok(dds::encode_rgba8(&eight())),
        OutputFormat::Tga => return tga::encode(&eight()),
        OutputFormat::Png => ImageFormat::Png,
        OutputFormat::Tiff => ImageFormat::Tiff,
        OutputFormat::Exr => unreachable!("refused by new_file_format"),
    };
    let texels = match bits {
        BitDepth::Sixteen => sixteen(),
        BitDepth::Eight => eight(),
    };
    raster::encode_rgba_default(texels, image_format)
}
