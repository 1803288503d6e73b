//! Decoding normal maps from files and in-memory bytes.
//!
//! The pipeline is the same for every source:
//!
//! 1. the format is recognised from the first bytes ([`crate::detect`]);
//! 2. the header is read and its dimensions are checked against [`ReadOptions::max_pixels`],
//!    before the pixel buffer is allocated;
//! 3. the pixels are decoded into one buffer of the file's own sample type (8-bit stays `u8`,
//!    16-bit stays `u16`, float stays `f32`) with no colour conversion and no sRGB decoding:
//!    normal maps are linear data;
//! 4. single-channel data, and RGB data whose three channels are equal everywhere (a grey map
//!    saved as RGB), are refused; the rest becomes [`PackedNormals`].

use std::fs::File;
use std::io::{self, BufRead, BufReader, Cursor, Seek};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use aomap::{Convention, NormalMap, PackedData, PackedNormals};
use image::error::{ImageError, LimitErrorKind};
use image::{ColorType, DynamicImage, ImageDecoder, ImageFormat, ImageReader, Limits};

use crate::detect::{detect_reader, format_name, Detected};
use crate::{IoError, ReadOptions};

/// Bytes of decoder allocations allowed per texel of the pixel budget: the largest decoded
/// texel (RGBA `f32`, 16 bytes) plus as much again for decoder intermediates (TIFF strips, PNG
/// rows, JPEG planes).
const ALLOC_BYTES_PER_TEXEL: u64 = 32;

/// Allocation headroom on top of the per-texel budget, for metadata and small images.
const ALLOC_HEADROOM: u64 = 64 << 20;

/// Read-buffer size for files: large enough that decoders issue few system calls.
const FILE_BUFFER: usize = 1 << 20;

/// Reads the normal map at `path`, keeping the decoded image's compact interleaved buffer
/// (the memory-lean form the differential method streams from).
pub fn read_packed_normals(path: &Path, opts: &ReadOptions) -> Result<PackedNormals, IoError> {
    let file = open_input(path)?;
    decode_from(BufReader::with_capacity(FILE_BUFFER, file), path, opts)
}

/// Decodes in-memory file contents into [`PackedNormals`]; `name` is used in error messages.
pub fn decode_packed_normals(
    bytes: &[u8],
    name: &Path,
    opts: &ReadOptions,
) -> Result<PackedNormals, IoError> {
    decode_from(Cursor::new(bytes), name, opts)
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

/// Opens an input file, telling a missing file from one that cannot be read.
pub(crate) fn open_input(path: &Path) -> Result<File, IoError> {
    let file = File::open(path).map_err(|e| {
        if e.kind() == io::ErrorKind::NotFound {
            IoError::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            IoError::Unreadable {
                path: path.to_path_buf(),
                source: e,
            }
        }
    })?;
    // Opening a directory succeeds on Unix; reading it would fail with a less clear message.
    match file.metadata() {
        Ok(meta) if meta.is_dir() => Err(IoError::Unreadable {
            path: path.to_path_buf(),
            source: io::Error::other("is a directory"),
        }),
        Ok(_) => Ok(file),
        Err(e) => Err(IoError::Unreadable {
            path: path.to_path_buf(),
            source: e,
        }),
    }
}

/// Detects the format of `reader`'s contents and decodes them.
///
/// Decoders are run under `catch_unwind`: should one panic on malformed data, the caller gets
/// [`IoError::Corrupt`] rather than a crashed program.
fn decode_from<R: BufRead + Seek>(
    mut reader: R,
    path: &Path,
    opts: &ReadOptions,
) -> Result<PackedNormals, IoError> {
    let detected = detect_reader(&mut reader).map_err(|e| read_io_error(path, e))?;
    let format = match detected {
        Detected::Supported(format) => format,
        Detected::Unsupported(format) => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!(
                "{} files are not read (supported: PNG, JPEG, TGA, TIFF, BMP, WebP, OpenEXR, DDS)",
                format_name(format)
            ),
            })
        }
        Detected::Unknown => {
            return Err(IoError::NotAnImage {
                path: path.to_path_buf(),
            })
        }
    };
    let decoded = catch_unwind(AssertUnwindSafe(|| {
        if format == ImageFormat::OpenExr {
            crate::exr_read::decode_exr(reader, path, opts.max_pixels)
        } else if format == ImageFormat::Dds {
            crate::dds::decode_dds(reader, path, opts.max_pixels)
        } else if format == ImageFormat::Jpeg {
            decode_jpeg(reader, path, opts.max_pixels)
        } else {
            decode_with_image(reader, format, path, opts.max_pixels)
        }
    }));
    let raw = match decoded {
        Ok(result) => result?,
        Err(_) => {
            return Err(IoError::Corrupt {
                path: path.to_path_buf(),
                detail: "the decoder failed on malformed data".to_string(),
            })
        }
    };
    raw.into_packed(path, opts.convention)
}

/// Decoded texels before the normal-map checks.
pub(crate) struct RawImage {
    pub(crate) width: usize,
    pub(crate) height: usize,
    pub(crate) channels: usize,
    pub(crate) data: PackedData,
}

impl RawImage {
    /// Refuses grey data and wraps the rest as [`PackedNormals`].
    fn into_packed(self, path: &Path, convention: Convention) -> Result<PackedNormals, IoError> {
        if self.channels == 1 || is_grey(&self.data, self.channels) {
            return Err(IoError::SingleChannel {
                path: path.to_path_buf(),
            });
        }
        PackedNormals::new(
            self.width,
            self.height,
            self.channels,
            self.data,
            convention,
        )
        .map_err(|source| match source {
            aomap::Error::SingleChannel => IoError::SingleChannel {
                path: path.to_path_buf(),
            },
            source => IoError::Invalid {
                path: path.to_path_buf(),
                source,
            },
        })
    }
}

/// True when data with three or more channels has R = G = B in every texel: a grey (height,
/// AO, roughness) map saved as RGB. A real normal map differs in its first texel, so the scan
/// almost always stops at once.
fn is_grey(data: &PackedData, channels: usize) -> bool {
    fn all_equal<T: PartialEq>(v: &[T], channels: usize) -> bool {
        v.chunks_exact(channels)
            .all(|px| px[0] == px[1] && px[1] == px[2])
    }
    if channels < 3 {
        return false;
    }
    match data {
        PackedData::U8(v) => all_equal(v, channels),
        PackedData::U16(v) => all_equal(v, channels),
        PackedData::F32(v) => all_equal(v, channels),
    }
}

/// Refuses dimensions over the pixel budget.
pub(crate) fn check_pixels(path: &Path, width: u64, height: u64, max: u64) -> Result<(), IoError> {
    if width.saturating_mul(height) > max {
        Err(IoError::TooManyPixels {
            path: path.to_path_buf(),
            width,
            height,
            max,
        })
    } else {
        Ok(())
    }
}

/// Decoder limits derived from the pixel budget.
///
/// The `image` crate's default (512 MiB in all) refuses large maps that fit the budget, such as
/// a 16384² RGB8 PNG (768 MiB decoded); no limit at all would let a malformed file make a
/// decoder allocate without bound. The dimensions themselves are checked separately, against
/// the header, before anything is allocated.
pub(crate) fn decode_limits(max_pixels: u64) -> Limits {
    let mut limits = Limits::no_limits();
    limits.max_alloc = Some(
        max_pixels
            .saturating_mul(ALLOC_BYTES_PER_TEXEL)
            .saturating_add(ALLOC_HEADROOM),
    );
    limits
}

/// Decodes a JPEG with the `image` crate after checking that the file is complete.
///
/// The decoder fills a truncated image with grey and succeeds, so the structure is checked
/// first ([`crate::jpeg`]). The decoder reads the whole file into memory anyway; reading it here
/// first costs one more copy of the compressed data.
fn decode_jpeg<R: BufRead>(
    mut reader: R,
    path: &Path,
    max_pixels: u64,
) -> Result<RawImage, IoError> {
    let mut bytes = Vec::new();
    reader
        .read_to_end(&mut bytes)
        .map_err(|e| read_io_error(path, e))?;
    crate::jpeg::check_complete(&bytes).map_err(|reason| IoError::Corrupt {
        path: path.to_path_buf(),
        detail: reason.to_string(),
    })?;
    decode_with_image(
        Cursor::new(bytes.as_slice()),
        ImageFormat::Jpeg,
        path,
        max_pixels,
    )
}

/// Decodes PNG, JPEG, TGA, TIFF, BMP and WebP with the `image` crate.
fn decode_with_image<R: BufRead + Seek>(
    reader: R,
    format: ImageFormat,
    path: &Path,
    max_pixels: u64,
) -> Result<RawImage, IoError> {
    let mut image_reader = ImageReader::with_format(reader, format);
    image_reader.limits(decode_limits(max_pixels));
    // Building the decoder reads the header only.
    let decoder = image_reader
        .into_decoder()
        .map_err(|e| image_error(path, e))?;
    let (w, h) = decoder.dimensions();
    check_pixels(path, w.into(), h.into(), max_pixels)?;
    let channels = match decoder.color_type() {
        ColorType::L8 | ColorType::L16 => 1,
        ColorType::La8 | ColorType::La16 => 2,
        ColorType::Rgb8 | ColorType::Rgb16 | ColorType::Rgb32F => 3,
        ColorType::Rgba8 | ColorType::Rgba16 | ColorType::Rgba32F => 4,
        other => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!("pixel type {other:?}"),
            })
        }
    };
    if channels == 1 {
        // Refused before decoding: no need to spend the time or the memory.
        return Err(IoError::SingleChannel {
            path: path.to_path_buf(),
        });
    }
    let image = DynamicImage::from_decoder(decoder).map_err(|e| image_error(path, e))?;
    let data = match image {
        DynamicImage::ImageLumaA8(b) => PackedData::U8(b.into_raw()),
        DynamicImage::ImageRgb8(b) => PackedData::U8(b.into_raw()),
        DynamicImage::ImageRgba8(b) => PackedData::U8(b.into_raw()),
        DynamicImage::ImageLumaA16(b) => PackedData::U16(b.into_raw()),
        DynamicImage::ImageRgb16(b) => PackedData::U16(b.into_raw()),
        DynamicImage::ImageRgba16(b) => PackedData::U16(b.into_raw()),
        DynamicImage::ImageRgb32F(b) => PackedData::F32(b.into_raw()),
        DynamicImage::ImageRgba32F(b) => PackedData::F32(b.into_raw()),
        other => {
            return Err(IoError::UnsupportedFormat {
                path: path.to_path_buf(),
                detail: format!("pixel type {:?}", other.color()),
            })
        }
    };
    Ok(RawImage {
        width: w as usize,
        height: h as usize,
        channels,
        data,
    })
}

/// Maps an `image` decoding error to the variant that says what went wrong.
pub(crate) fn image_error(path: &Path, error: ImageError) -> IoError {
    let path_buf = path.to_path_buf();
    match error {
        ImageError::IoError(e) => read_io_error(path, e),
        ImageError::Unsupported(e) => IoError::UnsupportedFormat {
            path: path_buf,
            detail: e.to_string(),
        },
        ImageError::Limits(e) => IoError::Corrupt {
            path: path_buf,
            detail: match e.kind() {
                LimitErrorKind::InsufficientMemory => {
                    "decoding would need more memory than the pixel budget allows".to_string()
                }
                _ => e.to_string(),
            },
        },
        other => IoError::Corrupt {
            path: path_buf,
            detail: other.to_string(),
        },
    }
}

/// Maps an I/O error met while reading: running out of data, or data a decoder rejects through
/// `std::io`, is a truncated or corrupt file; anything else is the file being unreadable.
pub(crate) fn read_io_error(path: &Path, error: io::Error) -> IoError {
    match error.kind() {
        io::ErrorKind::UnexpectedEof => IoError::Corrupt {
            path: path.to_path_buf(),
            detail: "unexpected end of file (truncated)".to_string(),
        },
        io::ErrorKind::InvalidData | io::ErrorKind::InvalidInput | io::ErrorKind::Other => {
            IoError::Corrupt {
                path: path.to_path_buf(),
                detail: error.to_string(),
            }
        }
        _ => IoError::Unreadable {
            path: path.to_path_buf(),
            source: error,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_detection() {
        assert!(is_grey(&PackedData::U8(vec![1, 1, 1, 9, 9, 9]), 3));
        assert!(is_grey(&PackedData::U8(vec![1, 1, 1, 0, 9, 9, 9, 255]), 4));
        assert!(!is_grey(&PackedData::U8(vec![1, 1, 1, 9, 9, 8]), 3));
        assert!(!is_grey(&PackedData::U16(vec![5, 5]), 2));
        assert!(is_grey(&PackedData::F32(vec![0.5; 6]), 3));
        assert!(!is_grey(&PackedData::F32(vec![0.5, 0.5, f32::NAN]), 3));
    }

    #[test]
    fn pixel_budget() {
        let p = Path::new("x.png");
        assert!(check_pixels(p, 4, 4, 16).is_ok());
        assert!(matches!(
            check_pixels(p, 5, 4, 16),
            Err(IoError::TooManyPixels {
                width: 5,
                height: 4,
                max: 16,
                ..
            })
        ));
        assert!(check_pixels(p, u64::MAX, u64::MAX, u64::MAX).is_ok());
        assert!(check_pixels(p, u64::MAX, 2, u64::MAX - 1).is_err());
    }

    #[test]
    fn limits_scale_with_budget() {
        assert_eq!(
            decode_limits(1 << 30).max_alloc,
            Some((32u64 << 30) + (64 << 20))
        );
        assert_eq!(decode_limits(u64::MAX).max_alloc, Some(u64::MAX));
    }
}
