//! Channel packing: writing an AO map into one channel of an RGB(A) texture (glTF's ORM maps,
//! engine mask maps) and leaving the other channels bit-exact.
//!
//! * **Existing file**: PNG, TGA, TIFF (8 or 16 bits a channel, RGB or RGBA) and uncompressed 8-bit
//!   DDS (RGBA8, BGRA8, BGRX8, RGB8). The format, bit depth, layout and every other channel are
//!   kept; the AO is quantised to the file's depth. A TGA (24- or 32-bit true colour) keeps its
//!   header as it was: image type (uncompressed or RLE), origin and direction, pixel depth, alpha
//!   bits, image ID; see [`crate::tga::pack`]. It must have the AO's dimensions and the
//!   requested channel (asking for `a` in an RGB file is refused rather than adding a channel).
//!   For DDS only mip 0 of the first layer is rewritten; any smaller mips and layers keep their
//!   old bytes. The file is replaced atomically: packing into an existing file is the point, so
//!   this never needs `--overwrite`.
//! * **New file** (the path does not exist): an RGBA image in the extension's format (PNG, TGA,
//!   TIFF; 8 bits, or 16 with `bits = 16` for PNG/TIFF; DDS `R8G8B8A8_UNORM` without mips), with
//!   the glTF ORM defaults in the other channels: R (occlusion) = 1, G (roughness) = 1,
//!   B (metallic) = 0, A = 1.
//! * JPEG and WebP targets are refused: a lossy re-encode would change the other channels.

use std::fmt;
use std::io::Cursor;
use std::path::Path;
use std::str::FromStr;

use aomap::ScalarMap;
use image::{DynamicImage, ImageBuffer, ImageFormat};

use crate::detect::{detect, format_name, Detected};
use crate::write::write_atomic;
use crate::{BitDepth, IoError, OutputFormat};

/// One channel of an RGBA texture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Channel {
    #[default]
    R,
    G,
    B,
    A,
}

impl Channel {
    /// The channel's index in RGBA order.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The lowercase name: r, g, b, a.
    pub fn name(self) -> &'static str {
        ["r", "g", "b", "a"][self.index()]
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Channel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "r" | "red" => Ok(Channel::R),
            "g" | "green" => Ok(Channel::G),
            "b" | "blue" => Ok(Channel::B),
            "a" | "alpha" => Ok(Channel::A),
            other => Err(format!("unknown channel '{other}' (expected r, g, b or a)")),
        }
    }
}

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
    let bytes = match read_target(path)? {
        Some(b) => b,
        None => return Ok((new_file(ao, path, channel, new_bits)?, true)),
    };
    let out = match target_format(&bytes, path)? {
        ImageFormat::Dds => pack_dds(ao, bytes, path, channel)?,
        ImageFormat::Tga => crate::tga::pack(ao, &bytes, path, channel)?,
        f => pack_image(ao, &bytes, f, path, channel)?,
    };
    Ok((out, false))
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
    let bytes = match read_target(path)? {
        Some(b) => b,
        None => return new_file_format(path).map(|_| ()),
    };
    let mismatch = |w: usize, h: usize| IoError::UnsupportedOutput {
        path: path.to_path_buf(),
        detail: format!("is {w}x{h} but the AO map is {width}x{height}: packing needs equal sizes"),
    };
    match target_format(&bytes, path)? {
        ImageFormat::Dds => {
            let layout = crate::dds::raw_layout(&bytes, path)?;
            if (layout.width, layout.height) != (width, height) {
                return Err(mismatch(layout.width, layout.height));
            }
            let present = layout.channels.iter().filter(|c| c.is_some()).count();
            if layout.channels[channel.index()].is_none() {
                return Err(no_channel(path, channel, present));
            }
        }
        format => {
            use image::ImageDecoder;
            let decoder = image::ImageReader::with_format(Cursor::new(&bytes[..]), format)
                .into_decoder()
                .map_err(|e| IoError::Corrupt {
                    path: path.to_path_buf(),
                    detail: e.to_string(),
                })?;
            let (w, h) = decoder.dimensions();
            if (w as usize, h as usize) != (width, height) {
                return Err(mismatch(w as usize, h as usize));
            }
            let colour = decoder.color_type();
            let fits = match colour {
                image::ColorType::Rgb8 | image::ColorType::Rgb16 => channel.index() < 3,
                image::ColorType::Rgba8 | image::ColorType::Rgba16 => true,
                _ => false,
            };
            if !fits {
                return Err(no_channel(path, channel, colour.channel_count().into()));
            }
        }
    }
    Ok(())
}

/// The packing target's bytes, `None` when it does not exist.
fn read_target(path: &Path) -> Result<Option<Vec<u8>>, IoError> {
    match std::fs::read(path) {
        Ok(b) => Ok(Some(b)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(IoError::Unreadable {
            path: path.to_path_buf(),
            source: e,
        }),
    }
}

/// The format of an existing packing target: DDS, PNG, TGA or TIFF; the others are refused.
fn target_format(bytes: &[u8], path: &Path) -> Result<ImageFormat, IoError> {
    let refuse = |detail: String| IoError::UnsupportedOutput {
        path: path.to_path_buf(),
        detail,
    };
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
        Detected::Unknown => Err(IoError::NotAnImage {
            path: path.to_path_buf(),
        }),
    }
}

/// The format of a new packing target, from its extension (OpenEXR is refused).
fn new_file_format(path: &Path) -> Result<OutputFormat, IoError> {
    match OutputFormat::from_path(path)? {
        OutputFormat::Exr => Err(IoError::UnsupportedOutput {
            path: path.to_path_buf(),
            detail: "packing creates PNG, TGA, TIFF or DDS files, not OpenEXR".to_string(),
        }),
        f => Ok(f),
    }
}

pub(crate) fn size_mismatch(path: &Path, w: usize, h: usize, ao: &ScalarMap) -> IoError {
    IoError::UnsupportedOutput {
        path: path.to_path_buf(),
        detail: format!(
            "is {w}x{h} but the AO map is {}x{}: packing needs equal sizes",
            ao.width(),
            ao.height()
        ),
    }
}

pub(crate) fn no_channel(path: &Path, channel: Channel, channels: usize) -> IoError {
    IoError::UnsupportedOutput {
        path: path.to_path_buf(),
        detail: format!("has {channels} channels, no '{channel}' channel to pack into"),
    }
}

fn pack_dds(
    ao: &ScalarMap,
    mut bytes: Vec<u8>,
    path: &Path,
    channel: Channel,
) -> Result<Vec<u8>, IoError> {
    let layout = crate::dds::raw_layout(&bytes, path)?;
    if (layout.width, layout.height) != (ao.width(), ao.height()) {
        return Err(size_mismatch(path, layout.width, layout.height, ao));
    }
    let present = layout.channels.iter().filter(|c| c.is_some()).count();
    let offset =
        layout.channels[channel.index()].ok_or_else(|| no_channel(path, channel, present))?;
    let values = ao.to_u8();
    for (i, v) in values.iter().enumerate() {
        bytes[layout.data_offset + i * layout.bytes_per_texel + offset] = *v;
    }
    Ok(bytes)
}

fn pack_image(
    ao: &ScalarMap,
    bytes: &[u8],
    format: ImageFormat,
    path: &Path,
    channel: Channel,
) -> Result<Vec<u8>, IoError> {
    let corrupt = |e: image::ImageError| IoError::Corrupt {
        path: path.to_path_buf(),
        detail: e.to_string(),
    };
    let img = image::load_from_memory_with_format(bytes, format).map_err(corrupt)?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    if (w, h) != (ao.width(), ao.height()) {
        return Err(size_mismatch(path, w, h, ao));
    }
    let c = channel.index();
    let img = match img {
        DynamicImage::ImageRgb8(b) if c < 3 => DynamicImage::ImageRgb8(set8(b, 3, c, ao)),
        DynamicImage::ImageRgba8(b) => DynamicImage::ImageRgba8(set8(b, 4, c, ao)),
        DynamicImage::ImageRgb16(b) if c < 3 => DynamicImage::ImageRgb16(set16(b, 3, c, ao)),
        DynamicImage::ImageRgba16(b) => DynamicImage::ImageRgba16(set16(b, 4, c, ao)),
        other => {
            return Err(no_channel(
                path,
                channel,
                other.color().channel_count().into(),
            ))
        }
    };
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), format)
        .map_err(|e| IoError::UnsupportedOutput {
            path: path.to_path_buf(),
            detail: format!("encoding failed: {e}"),
        })?;
    Ok(out)
}

fn set8<P: image::Pixel<Subpixel = u8>>(
    buf: ImageBuffer<P, Vec<u8>>,
    channels: usize,
    c: usize,
    ao: &ScalarMap,
) -> ImageBuffer<P, Vec<u8>> {
    let (w, h) = buf.dimensions();
    let mut raw = buf.into_raw();
    for (px, v) in raw.chunks_exact_mut(channels).zip(ao.to_u8()) {
        px[c] = v;
    }
    ImageBuffer::from_raw(w, h, raw).expect("same size")
}

fn set16<P: image::Pixel<Subpixel = u16>>(
    buf: ImageBuffer<P, Vec<u16>>,
    channels: usize,
    c: usize,
    ao: &ScalarMap,
) -> ImageBuffer<P, Vec<u16>> {
    let (w, h) = buf.dimensions();
    let mut raw = buf.into_raw();
    for (px, v) in raw.chunks_exact_mut(channels).zip(ao.to_u16()) {
        px[c] = v;
    }
    ImageBuffer::from_raw(w, h, raw).expect("same size")
}

/// A new RGBA file with the ORM defaults and the AO in `channel`.
fn new_file(
    ao: &ScalarMap,
    path: &Path,
    channel: Channel,
    bits: BitDepth,
) -> Result<Vec<u8>, IoError> {
    let format = new_file_format(path)?;
    let (w, h) = (ao.width() as u32, ao.height() as u32);
    let c = channel.index();
    let eight = || -> Vec<u8> {
        let defaults = NEW_FILE_DEFAULTS.map(|v| (v * 255.0) as u8);
        ao.to_u8()
            .into_iter()
            .flat_map(|v| {
                let mut px = defaults;
                px[c] = v;
                px
            })
            .collect()
    };
    let image_format = match format {
        OutputFormat::Dds => return Ok(crate::dds::encode_rgba8_dds(w, h, &eight())),
        OutputFormat::Tga => {
            let too_large = || IoError::UnsupportedOutput {
                path: path.to_path_buf(),
                detail: format!("{w}x{h} is too large for TGA (at most 65535 texels a side)"),
            };
            let tw = u16::try_from(w).map_err(|_| too_large())?;
            let th = u16::try_from(h).map_err(|_| too_large())?;
            return Ok(crate::tga::encode(&eight(), tw, th, 4));
        }
        OutputFormat::Png => ImageFormat::Png,
        OutputFormat::Tiff => ImageFormat::Tiff,
        OutputFormat::Exr => {
            return Err(IoError::UnsupportedOutput {
                path: path.to_path_buf(),
                detail: "packing creates PNG, TGA, TIFF or DDS files, not OpenEXR".to_string(),
            })
        }
    };
    let img = if bits == BitDepth::Sixteen {
        let defaults = NEW_FILE_DEFAULTS.map(|v| (v * 65535.0) as u16);
        let raw: Vec<u16> = ao
            .to_u16()
            .into_iter()
            .flat_map(|v| {
                let mut px = defaults;
                px[c] = v;
                px
            })
            .collect();
        DynamicImage::ImageRgba16(ImageBuffer::from_raw(w, h, raw).expect("size"))
    } else {
        DynamicImage::ImageRgba8(ImageBuffer::from_raw(w, h, eight()).expect("size"))
    };
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), image_format)
        .map_err(|e| IoError::UnsupportedOutput {
            path: path.to_path_buf(),
            detail: format!("encoding failed: {e}"),
        })?;
    Ok(out)
}
