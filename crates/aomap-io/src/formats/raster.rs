//! The formats the `image` crate reads and writes: PNG, TIFF, BMP, WebP, and the decoding of TGA
//! and JPEG (whose own modules add what `image` lacks).
//!
//! * Decoding keeps the samples as stored (no sRGB decoding, no conversion between depths), and
//!   checks the header's dimensions against the pixel budget before the pixels are decoded.
//! * PNG is written with the adaptive row filter at the chosen [`Compression`]; TIFF
//!   uncompressed, the one layout every TIFF reader accepts. Both take 8- and 16-bit grey, RGB
//!   and RGBA.
//! * Packing edits an existing PNG, TGA or TIFF by decoding it, replacing one channel and
//!   encoding it again with the `image` crate's default settings.

use std::io::{self, BufRead, Cursor, Read, Seek, SeekFrom};

use aomap::{PackedData, ScalarMap};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::codecs::tiff::TiffEncoder;
use image::error::{ImageError, LimitErrorKind};
use image::{
    ColorType, DynamicImage, ExtendedColorType, ImageBuffer, ImageDecoder, ImageEncoder,
    ImageFormat, ImageReader, Limits, Luma, LumaA, Rgb, Rgba,
};

use super::{check_size, no_channel, Packable};
use crate::error::IoErrorKind;
use crate::options::{Channel, Compression};
use crate::raw::{check_pixels, RawImage};

/// Bytes of decoder allocations allowed per texel of the pixel budget: the largest decoded
/// texel (RGBA `f32`, 16 bytes) plus as much again for decoder intermediates (TIFF strips, PNG
/// rows, JPEG planes).
const ALLOC_BYTES_PER_TEXEL: u64 = 32;

/// Allocation headroom on top of the per-texel budget, for metadata and small images.
const ALLOC_HEADROOM: u64 = 64 << 20;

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

/// Decodes PNG, JPEG, TGA, TIFF, BMP or WebP data with the `image` crate. Single-channel images
/// are refused from the header, before decoding.
pub(crate) fn decode<R: BufRead + Seek>(
    mut reader: R,
    format: ImageFormat,
    max_pixels: u64,
) -> Result<RawImage, IoErrorKind> {
    if format == ImageFormat::Png {
        check_png(&mut reader, max_pixels)?;
    }
    let mut image_reader = ImageReader::with_format(reader, format);
    image_reader.limits(decode_limits(max_pixels));
    // Building the decoder reads the header only.
    let decoder = image_reader.into_decoder().map_err(image_error)?;
    let (w, h) = decoder.dimensions();
    check_pixels(w.into(), h.into(), max_pixels)?;
    let channels = match decoder.color_type() {
        ColorType::L8 | ColorType::L16 => 1,
        ColorType::La8 | ColorType::La16 => 2,
        ColorType::Rgb8 | ColorType::Rgb16 | ColorType::Rgb32F => 3,
        ColorType::Rgba8 | ColorType::Rgba16 | ColorType::Rgba32F => 4,
        other => {
            return Err(IoErrorKind::UnsupportedFormat(format!(
                "pixel type {other:?}"
            )))
        }
    };
    if channels == 1 {
        // Refused before decoding: no need to spend the time or the memory.
        return Err(IoErrorKind::SingleChannel);
    }
    let image = DynamicImage::from_decoder(decoder).map_err(image_error)?;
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
            return Err(IoErrorKind::UnsupportedFormat(format!(
                "pixel type {:?}",
                other.color()
            )))
        }
    };
    Ok(RawImage {
        width: w as usize,
        height: h as usize,
        channels,
        data,
    })
}

/// What the `png` crate checks too late or not at all, read from the chunks before the image
/// data (the reader is returned to where it was), for every path that decodes a PNG:
/// * the size in the IHDR chunk against `max_pixels`: the decoder checks its memory limit
///   before it tells the size, so a header claiming too many texels is refused with its size;
/// * a palette (PLTE chunk) that is not a whole number of RGB entries, which the PNG
///   specification forbids and the crate's palette expansion does not check (it panics).
pub(crate) fn check_png<R: BufRead + Seek>(
    reader: &mut R,
    max_pixels: u64,
) -> Result<(), IoErrorKind> {
    if let Ok(head) = reader.fill_buf() {
        if head.len() >= 24 && &head[12..16] == b"IHDR" {
            let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
            check_pixels(
                be(&head[16..20]).into(),
                be(&head[20..24]).into(),
                max_pixels,
            )?;
        }
    }
    check_png_palette(reader)
}

/// The palette half of [`check_png`].
fn check_png_palette<R: Read + Seek>(reader: &mut R) -> Result<(), IoErrorKind> {
    let start = reader.stream_position().map_err(IoErrorKind::reading)?;
    let bad = uneven_palette(reader);
    reader
        .seek(SeekFrom::Start(start))
        .map_err(IoErrorKind::reading)?;
    match bad {
        Some(len) => Err(IoErrorKind::Corrupt(format!(
            "the PNG palette (PLTE chunk) has {len} bytes, not a whole number of RGB entries"
        ))),
        None => Ok(()),
    }
}

/// The length of the PNG's palette chunk when it is not a multiple of 3. Only the first
/// palette counts (the decoder refuses a second one), and only before the image data; a file
/// that ends early is left to the decoder.
fn uneven_palette<R: Read>(reader: &mut R) -> Option<u32> {
    let mut head = [0u8; 8];
    // The signature.
    reader.read_exact(&mut head).ok()?;
    loop {
        reader.read_exact(&mut head).ok()?;
        let len = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
        match &head[4..] {
            b"PLTE" => return (len % 3 != 0).then_some(len),
            b"IDAT" | b"IEND" => return None,
            // The chunk's data and CRC, read rather than skipped: no seek empties a buffer.
            _ => {
                io::copy(
                    &mut reader.by_ref().take(u64::from(len) + 4),
                    &mut io::sink(),
                )
                .ok()?;
            }
        }
    }
}

/// The reason for an `image` decoding error.
pub(crate) fn image_error(error: ImageError) -> IoErrorKind {
    match error {
        ImageError::IoError(e) => IoErrorKind::reading(e),
        ImageError::Unsupported(e) => IoErrorKind::UnsupportedFormat(e.to_string()),
        ImageError::Limits(e) => IoErrorKind::Corrupt(match e.kind() {
            LimitErrorKind::InsufficientMemory => {
                "decoding would need more memory than the pixel budget allows".to_string()
            }
            _ => e.to_string(),
        }),
        other => IoErrorKind::Corrupt(other.to_string()),
    }
}

/// The formats [`encode`] writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Encoder {
    /// PNG with the adaptive row filter at the given effort.
    Png(Compression),
    /// Uncompressed TIFF.
    Tiff,
}

/// Encodes 8- or 16-bit grey, RGB or RGBA texels as PNG or TIFF.
pub(crate) fn encode(raw: &RawImage, encoder: Encoder) -> Result<Vec<u8>, IoErrorKind> {
    let (w, h) = (raw.width as u32, raw.height as u32);
    let mut out = Vec::new();
    let result = match &raw.data {
        PackedData::U8(data) => {
            let colour = match raw.channels {
                1 => ExtendedColorType::L8,
                2 => ExtendedColorType::La8,
                3 => ExtendedColorType::Rgb8,
                _ => ExtendedColorType::Rgba8,
            };
            match encoder {
                Encoder::Png(c) => png_encoder(&mut out, c).write_image(data, w, h, colour),
                Encoder::Tiff => {
                    TiffEncoder::new(Cursor::new(&mut out)).write_image(data, w, h, colour)
                }
            }
        }
        // The buffers take care of the sample byte order.
        PackedData::U16(data) => match raw.channels {
            1 => encode_u16::<Luma<u16>>(&mut out, encoder, data, w, h),
            2 => encode_u16::<LumaA<u16>>(&mut out, encoder, data, w, h),
            3 => encode_u16::<Rgb<u16>>(&mut out, encoder, data, w, h),
            _ => encode_u16::<Rgba<u16>>(&mut out, encoder, data, w, h),
        },
        PackedData::F32(_) => unreachable!("PNG and TIFF outputs are written as integers"),
    };
    result.map_err(encode_error)?;
    Ok(out)
}

/// The PNG encoder for a compression setting. The adaptive filter picks the best row filter
/// for each row; it costs little next to deflate and keeps smooth AO gradients small.
fn png_encoder(out: &mut Vec<u8>, compression: Compression) -> PngEncoder<&mut Vec<u8>> {
    let level = match compression {
        Compression::Fast => CompressionType::Fast,
        Compression::Default => CompressionType::Default,
        Compression::Best => CompressionType::Best,
    };
    PngEncoder::new_with_quality(out, level, FilterType::Adaptive)
}

/// Encodes 16-bit samples through an [`ImageBuffer`] of pixel type `P`.
fn encode_u16<P>(
    out: &mut Vec<u8>,
    encoder: Encoder,
    data: &[u16],
    w: u32,
    h: u32,
) -> Result<(), ImageError>
where
    P: image::Pixel<Subpixel = u16> + image::PixelWithColorType,
{
    let buf: ImageBuffer<P, &[u16]> =
        ImageBuffer::from_raw(w, h, data).expect("a raw image holds width × height texels");
    match encoder {
        Encoder::Png(c) => buf.write_with_encoder(png_encoder(out, c)),
        Encoder::Tiff => buf.write_with_encoder(TiffEncoder::new(Cursor::new(out))),
    }
}

fn encode_error(error: ImageError) -> IoErrorKind {
    IoErrorKind::UnsupportedOutput(format!("encoding failed: {error}"))
}

/// Encodes 8- or 16-bit RGBA texels as a new PNG or TIFF with the `image` crate's default
/// encoder settings (the files [`crate::pack_into`] creates).
pub(crate) fn encode_rgba_default(
    raw: RawImage,
    format: ImageFormat,
) -> Result<Vec<u8>, IoErrorKind> {
    let (w, h) = (raw.width as u32, raw.height as u32);
    let img = match raw.data {
        PackedData::U16(v) => {
            DynamicImage::ImageRgba16(ImageBuffer::from_raw(w, h, v).expect("size"))
        }
        PackedData::U8(v) => {
            DynamicImage::ImageRgba8(ImageBuffer::from_raw(w, h, v).expect("size"))
        }
        PackedData::F32(_) => unreachable!("packed files are written as integers"),
    };
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), format)
        .map_err(encode_error)?;
    Ok(out)
}

/// What an existing PNG, TGA or TIFF offers for packing, from its header.
pub(crate) fn packable(bytes: &[u8], format: ImageFormat) -> Result<Packable, IoErrorKind> {
    let decoder = ImageReader::with_format(Cursor::new(bytes), format)
        .into_decoder()
        .map_err(|e| IoErrorKind::Corrupt(e.to_string()))?;
    let (w, h) = decoder.dimensions();
    let colour = decoder.color_type();
    let channels = match colour {
        ColorType::Rgb8 | ColorType::Rgb16 => [true, true, true, false],
        ColorType::Rgba8 | ColorType::Rgba16 => [true; 4],
        _ => [false; 4],
    };
    Ok(Packable {
        width: w as usize,
        height: h as usize,
        count: colour.channel_count().into(),
        channels,
    })
}

/// Writes `ao` into `channel` of the PNG, TGA or TIFF file `bytes`, keeping its format, depth
/// and other channels.
pub(crate) fn pack(
    ao: &ScalarMap,
    bytes: &[u8],
    format: ImageFormat,
    channel: Channel,
) -> Result<Vec<u8>, IoErrorKind> {
    if format == ImageFormat::Png {
        check_png(&mut Cursor::new(bytes), u64::MAX)?;
    }
    let img = image::load_from_memory_with_format(bytes, format)
        .map_err(|e| IoErrorKind::Corrupt(e.to_string()))?;
    let (w, h) = (img.width() as usize, img.height() as usize);
    check_size(w, h, ao)?;
    let c = channel.index();
    let img = match img {
        DynamicImage::ImageRgb8(b) if c < 3 => DynamicImage::ImageRgb8(set8(b, 3, c, ao)),
        DynamicImage::ImageRgba8(b) => DynamicImage::ImageRgba8(set8(b, 4, c, ao)),
        DynamicImage::ImageRgb16(b) if c < 3 => DynamicImage::ImageRgb16(set16(b, 3, c, ao)),
        DynamicImage::ImageRgba16(b) => DynamicImage::ImageRgba16(set16(b, 4, c, ao)),
        other => return Err(no_channel(channel, other.color().channel_count().into())),
    };
    let mut out = Vec::new();
    img.write_to(&mut Cursor::new(&mut out), format)
        .map_err(encode_error)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_scale_with_budget() {
        assert_eq!(
            decode_limits(1 << 30).max_alloc,
            Some((32u64 << 30) + (64 << 20))
        );
        assert_eq!(decode_limits(u64::MAX).max_alloc, Some(u64::MAX));
    }

    #[test]
    fn eight_and_sixteen_bit_round_trip() {
        for (data, channels) in [
            (PackedData::U8(vec![0, 128, 255, 7, 8, 9]), 1),
            (PackedData::U16(vec![0, 1, 65535, 300, 40000, 2]), 3),
        ] {
            let raw = RawImage {
                width: 6 / channels,
                height: 1,
                channels,
                data,
            };
            for encoder in [Encoder::Png(Compression::Fast), Encoder::Tiff] {
                let bytes = encode(&raw, encoder).unwrap();
                let format = image::guess_format(&bytes).unwrap();
                let back = image::load_from_memory_with_format(&bytes, format).unwrap();
                let samples = match &raw.data {
                    PackedData::U8(v) => v.iter().map(|&s| u16::from(s) * 257).collect(),
                    PackedData::U16(v) => v.clone(),
                    PackedData::F32(_) => unreachable!(),
                };
                let back16: Vec<u16> = if channels == 1 {
                    back.to_luma16().into_raw()
                } else {
                    back.to_rgb16().into_raw()
                };
                assert_eq!(back16, samples, "{encoder:?}");
            }
        }
    }
}
