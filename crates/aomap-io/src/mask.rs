//! Validity masks: a grey image (white = the surface is there) read as a [`ScalarMap`] in [0, 1].

use std::io::{BufRead, BufReader, Seek};
use std::path::Path;

use aomap::ScalarMap;
use image::{DynamicImage, ImageDecoder, ImageFormat, ImageReader};

use crate::detect::{detect_reader, format_name, Detected};
use crate::error::{IoError, IoErrorKind};
use crate::files::open_input;
use crate::formats::raster::{check_png, decode_limits, image_error};
use crate::options::ReadOptions;
use crate::raw::check_pixels;

/// Reads the mask image at `path` (PNG, TGA, TIFF, BMP, WebP or JPEG, any bit depth; colour
/// images by their luminance, alpha ignored) as values in [0, 1]. The header's size is checked
/// against the pixel budget before decoding.
pub fn read_mask(path: &Path, opts: &ReadOptions) -> Result<ScalarMap, IoError> {
    let reader = BufReader::new(open_input(path)?);
    decode_mask(reader, opts.max_pixels).map_err(|kind| IoError::new(path, kind))
}

/// Decodes a mask from in-memory file contents, as [`read_mask`] reads a file; `name` is used
/// in error messages.
pub fn decode_mask_bytes(
    bytes: &[u8],
    name: &Path,
    opts: &ReadOptions,
) -> Result<ScalarMap, IoError> {
    decode_mask(std::io::Cursor::new(bytes), opts.max_pixels)
        .map_err(|kind| IoError::new(name, kind))
}

/// Reads the height (displacement) map at `path`: the formats of [`read_mask`] (integer
/// images as values in [0, 1], colour ones by their luminance, float TIFF as stored) and
/// OpenEXR (one channel, values as stored). The size is checked against the pixel budget before
/// decoding.
pub fn read_height_map(path: &Path, opts: &ReadOptions) -> Result<ScalarMap, IoError> {
    let reader = BufReader::new(open_input(path)?);
    decode_height(reader, opts.max_pixels).map_err(|kind| IoError::new(path, kind))
}

/// Decodes a height map from in-memory file contents, as [`read_height_map`] reads a file;
/// `name` is used in error messages.
pub fn decode_grey_map(
    bytes: &[u8],
    name: &Path,
    opts: &ReadOptions,
) -> Result<ScalarMap, IoError> {
    decode_height(std::io::Cursor::new(bytes), opts.max_pixels)
        .map_err(|kind| IoError::new(name, kind))
}

fn decode_height<R: BufRead + Seek>(
    mut reader: R,
    max_pixels: u64,
) -> Result<ScalarMap, IoErrorKind> {
    let exr = matches!(
        detect_reader(&mut reader).map_err(IoErrorKind::reading)?,
        Detected::Supported(ImageFormat::OpenExr)
    );
    if exr {
        // The decoder runs under `catch_unwind`, as every decoder does: malformed data is an
        // error, not a crash.
        let (w, h, data) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            crate::formats::exr::decode_scalar(reader, max_pixels)
        }))
        .map_err(|_| IoErrorKind::Corrupt("the decoder failed on malformed data".to_string()))??;
        ScalarMap::from_vec(w, h, data).map_err(|e| IoErrorKind::Corrupt(e.to_string()))
    } else {
        decode_mask(reader, max_pixels)
    }
}

fn decode_mask<R: BufRead + Seek>(
    mut reader: R,
    max_pixels: u64,
) -> Result<ScalarMap, IoErrorKind> {
    let format = match detect_reader(&mut reader).map_err(IoErrorKind::reading)? {
        Detected::Supported(
            f @ (ImageFormat::Png
            | ImageFormat::Tga
            | ImageFormat::Tiff
            | ImageFormat::Bmp
            | ImageFormat::WebP
            | ImageFormat::Jpeg),
        ) => f,
        Detected::Supported(f) | Detected::Unsupported(f) => {
            return Err(IoErrorKind::UnsupportedFormat(format!(
                "{} masks are not read (use PNG, TGA, TIFF, BMP, WebP or JPEG)",
                format_name(f)
            )))
        }
        Detected::Unknown => return Err(IoErrorKind::NotAnImage),
    };
    if format == ImageFormat::Png {
        check_png(&mut reader, max_pixels)?;
    }
    let mut image_reader = ImageReader::with_format(reader, format);
    image_reader.limits(decode_limits(max_pixels));
    let decoder = image_reader.into_decoder().map_err(image_error)?;
    let (w, h) = decoder.dimensions();
    check_pixels(w.into(), h.into(), max_pixels)?;
    let decoded = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        DynamicImage::from_decoder(decoder)
    }))
    .map_err(|_| IoErrorKind::Corrupt("the decoder failed on malformed data".to_string()))?
    .map_err(image_error)?;
    let luma = decoded.to_luma32f().into_raw();
    ScalarMap::from_vec(w as usize, h as usize, luma)
        .map_err(|e| IoErrorKind::Corrupt(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_and_colour_masks_read_as_luminance() {
        let dir = tempfile::tempdir().unwrap();
        let grey = dir.path().join("m.png");
        image::GrayImage::from_fn(4, 2, |x, _| image::Luma([if x < 2 { 255 } else { 0 }]))
            .save(&grey)
            .unwrap();
        let m = read_mask(&grey, &ReadOptions::default()).unwrap();
        assert_eq!((m.width(), m.height()), (4, 2));
        assert_eq!(m.row(0), [1.0, 1.0, 0.0, 0.0]);
        let rgb = dir.path().join("m.tga");
        image::RgbImage::from_pixel(3, 3, image::Rgb([255, 255, 255]))
            .save(&rgb)
            .unwrap();
        let m = read_mask(&rgb, &ReadOptions::default()).unwrap();
        assert!(m.data().iter().all(|&v| (v - 1.0).abs() < 1e-6));
        let e = read_mask(&dir.path().join("missing.png"), &ReadOptions::default()).unwrap_err();
        assert!(matches!(e.kind(), IoErrorKind::NotFound), "{e}");
    }
}
