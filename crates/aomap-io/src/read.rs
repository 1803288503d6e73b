//! Decoding normal maps from files and in-memory bytes: format sniffing and dispatch.
//!
//! The pipeline is the same for every source:
//!
//! 1. the format is recognised from the first bytes ([`crate::detect`]);
//! 2. its module in [`crate::formats`] reads the header and checks the dimensions against
//!    [`ReadOptions::max_pixels`], before the pixel buffer is allocated;
//! 3. the pixels are decoded into one buffer of the file's own sample type (8-bit stays `u8`,
//!    16-bit stays `u16`, float stays `f32`) with no colour conversion and no sRGB decoding:
//!    normal maps are linear data;
//! 4. single-channel data, and RGB data whose three channels are equal everywhere (a grey map
//!    saved as RGB), are refused; the rest becomes [`PackedNormals`].

use std::io::{BufRead, BufReader, Cursor, Seek};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use aomap::{NormalMap, PackedNormals};
use image::ImageFormat;

use crate::detect::{detect_reader, format_name, Detected};
use crate::error::{IoError, IoErrorKind};
use crate::files::open_input;
use crate::formats::{dds, exr, jpeg, png, raster, tga};
use crate::options::ReadOptions;
use crate::raw::RawImage;

/// File extensions (lowercase) recognised as normal-map inputs when scanning directories.
pub const INPUT_EXTENSIONS: &[&str] = &[
    "png", "jpg", "jpeg", "tga", "tif", "tiff", "bmp", "webp", "exr", "dds",
];

/// True when `path` has one of [`INPUT_EXTENSIONS`] (case-insensitive).
pub fn is_supported_input(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .map(|e| INPUT_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
        .unwrap_or(false)
}

/// Read-buffer size for files: large enough that decoders issue few system calls.
const FILE_BUFFER: usize = 1 << 20;

/// Reads the normal map at `path`, keeping the decoded image's compact interleaved buffer
/// (the memory-lean form the differential method streams from).
pub fn read_packed_normals(path: &Path, opts: &ReadOptions) -> Result<PackedNormals, IoError> {
    let file = open_input(path)?;
    decode_from(BufReader::with_capacity(FILE_BUFFER, file), opts)
        .map_err(|kind| IoError::new(path, kind))
}

/// Decodes in-memory file contents into [`PackedNormals`]; `name` is used in error messages.
pub fn decode_packed_normals(
    bytes: &[u8],
    name: &Path,
    opts: &ReadOptions,
) -> Result<PackedNormals, IoError> {
    decode_from(Cursor::new(bytes), opts).map_err(|kind| IoError::new(name, kind))
}

/// Reads and decodes the normal map at `path` into `f32` planes.
pub fn read_normal_map(path: &Path, opts: &ReadOptions) -> Result<NormalMap, IoError> {
    read_packed_normals(path, opts).map(|p| p.to_normal_map())
}

/// Decodes a normal map from in-memory file contents (format detected from the bytes).
/// `name` is used in error messages.
pub fn decode_normal_map(
    bytes: &[u8],
    name: &Path,
    opts: &ReadOptions,
) -> Result<NormalMap, IoError> {
    decode_packed_normals(bytes, name, opts).map(|p| p.to_normal_map())
}

/// Detects the format of `reader`'s contents and decodes them.
///
/// Decoders are run under `catch_unwind`: should one panic on malformed data, the caller gets
/// [`IoErrorKind::Corrupt`] rather than a crashed program.
fn decode_from<R: BufRead + Seek + Send>(
    mut reader: R,
    opts: &ReadOptions,
) -> Result<PackedNormals, IoErrorKind> {
    let format = match detect_reader(&mut reader).map_err(IoErrorKind::reading)? {
        Detected::Supported(format) => format,
        Detected::Unsupported(format) => {
            return Err(IoErrorKind::UnsupportedFormat(format!(
                "{} files are not read (supported: PNG, JPEG, TGA, TIFF, BMP, WebP, OpenEXR, DDS)",
                format_name(format)
            )))
        }
        Detected::Unknown => return Err(IoErrorKind::NotAnImage),
    };
    let max = opts.max_pixels;
    let decoded = catch_unwind(AssertUnwindSafe(|| -> Result<RawImage, IoErrorKind> {
        match format {
            ImageFormat::OpenExr => exr::decode(reader, max),
            ImageFormat::Dds => dds::decode(reader, max),
            ImageFormat::Jpeg => jpeg::decode(reader, max),
            ImageFormat::Tga => tga::decode(reader, max),
            ImageFormat::Png => png::decode(reader, max),
            format => raster::decode(reader, format, max),
        }
    }));
    let raw = match decoded {
        Ok(result) => result?,
        Err(_) => {
            return Err(IoErrorKind::Corrupt(
                "the decoder failed on malformed data".to_string(),
            ))
        }
    };
    raw.into_packed(opts.convention)
}
