//! Encoding AO/height maps (and normal maps) and writing them atomically.

use std::fs;
use std::io::{self, Cursor, Write};
use std::path::{Path, PathBuf};

use aomap::{Convention, NormalMap, ScalarMap};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::codecs::tiff::TiffEncoder;
use image::{ExtendedColorType, ImageBuffer, ImageEncoder, ImageError, Luma, Rgb};

use crate::{BitDepth, Compression, IoError, OutputFormat, WriteOptions};

/// The name of the single channel of an OpenEXR scalar map.
///
/// `Y` is OpenEXR's luminance channel: the library's RGBA interface (used by Photoshop's and
/// many other plug-ins), OpenImageIO (Substance, Houdini, Katana) and Blender's loader all read a
/// lone `Y` channel as a grey image, and Nuke reads it as luminance. A lone `R` channel is, by
/// the same readers, a red image with green and blue filled with zero, which is not what an AO
/// or height map should look like when opened.
pub const EXR_SCALAR_CHANNEL: &str = "Y";

/// Extensions accepted for outputs, as listed in messages.
const OUTPUT_EXTENSIONS: &str = ".png, .tif, .tiff, .tga, .exr or .dds";

/// Stand-in file name for errors of the `encode_*` functions, which have no file.
const IN_MEMORY: &str = "(in memory)";

impl OutputFormat {
    /// The format for `path`'s extension (case-insensitive): png, tif/tiff, tga, exr.
    pub fn from_path(path: &Path) -> Result<Self, IoError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("png") => Ok(OutputFormat::Png),
            Some("tif") | Some("tiff") => Ok(OutputFormat::Tiff),
            Some("tga") => Ok(OutputFormat::Tga),
            Some("exr") => Ok(OutputFormat::Exr),
            Some("dds") => Ok(OutputFormat::Dds),
            Some(other) => Err(IoError::UnsupportedOutput {
                path: path.to_path_buf(),
                detail: format!("'.{other}' is not an output format (use {OUTPUT_EXTENSIONS})"),
            }),
            None => Err(IoError::UnsupportedOutput {
                path: path.to_path_buf(),
                detail: format!("no file extension (use {OUTPUT_EXTENSIONS})"),
            }),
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
/// crossing a row (see [`crate::tga`]). OpenEXR stores the `f32`
/// values unchanged in one channel named [`EXR_SCALAR_CHANNEL`], ZIP-compressed (lossless).
pub fn encode_scalar_map(
    map: &ScalarMap,
    format: OutputFormat,
    opts: &WriteOptions,
) -> Result<Vec<u8>, IoError> {
    let (w, h) = dimensions(map.width(), map.height(), format)?;
    let mut out = Vec::new();
    let result = match (format, opts.bits) {
        (OutputFormat::Exr, _) => return encode_exr_scalar(map),
        (OutputFormat::Dds, _) => return crate::dds::encode_dds_scalar(map, opts.dds_format()),
        (OutputFormat::Tga, BitDepth::Sixteen) => {
            return Err(IoError::UnsupportedOutput {
                path: PathBuf::from(IN_MEMORY),
                detail: "TGA has no 16-bit greyscale; use PNG or TIFF for 16-bit output"
                    .to_string(),
            })
        }
        (format, BitDepth::Eight) => {
            let buf: ImageBuffer<Luma<u8>, Vec<u8>> = ImageBuffer::from_raw(w, h, map.to_u8())
                .expect("a scalar map holds width × height values");
            encode_integer(
                &mut out,
                format,
                opts.compression,
                buf.as_raw(),
                w,
                h,
                ExtendedColorType::L8,
            )
        }
        (format, BitDepth::Sixteen) => {
            let buf: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_raw(w, h, map.to_u16())
                .expect("a scalar map holds width × height values");
            encode_buffer(&mut out, format, opts.compression, &buf)
        }
    };
    result.map_err(encode_error)?;
    Ok(out)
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
    let (w, h) = dimensions(map.width(), map.height(), format)?;
    let mut out = Vec::new();
    let result = match (format, opts.bits) {
        (OutputFormat::Exr, _) => return encode_exr_normals(map, convention),
        (OutputFormat::Dds, _) => {
            return Err(IoError::UnsupportedOutput {
                path: PathBuf::from(IN_MEMORY),
                detail: "normal maps are not written as DDS; use PNG, TIFF, TGA or EXR".to_string(),
            })
        }
        (OutputFormat::Tga, BitDepth::Sixteen) => {
            return Err(IoError::UnsupportedOutput {
                path: PathBuf::from(IN_MEMORY),
                detail: "TGA is written 8-bit only; use PNG or TIFF for 16-bit output".to_string(),
            })
        }
        (format, BitDepth::Eight) => encode_integer(
            &mut out,
            format,
            opts.compression,
            &map.to_rgb8(convention),
            w,
            h,
            ExtendedColorType::Rgb8,
        ),
        (format, BitDepth::Sixteen) => {
            let buf: ImageBuffer<Rgb<u16>, Vec<u16>> =
                ImageBuffer::from_raw(w, h, map.to_rgb16(convention))
                    .expect("a normal map holds width × height texels");
            encode_buffer(&mut out, format, opts.compression, &buf)
        }
    };
    result.map_err(encode_error)?;
    Ok(out)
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

/// Checks that the format can hold the dimensions and converts them for the encoders.
fn dimensions(width: usize, height: usize, format: OutputFormat) -> Result<(u32, u32), IoError> {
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
        Ok((width as u32, height as u32))
    } else {
        Err(IoError::UnsupportedOutput {
            path: PathBuf::from(IN_MEMORY),
            detail: format!(
                "{width}x{height} is too large for {} (at most {max} texels a side)",
                format.extension().to_ascii_uppercase()
            ),
        })
    }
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

/// Encodes 8-bit samples as PNG, TIFF or TGA.
fn encode_integer(
    out: &mut Vec<u8>,
    format: OutputFormat,
    compression: Compression,
    data: &[u8],
    w: u32,
    h: u32,
    colour: ExtendedColorType,
) -> Result<(), ImageError> {
    match format {
        OutputFormat::Png => png_encoder(out, compression).write_image(data, w, h, colour),
        OutputFormat::Tiff => TiffEncoder::new(Cursor::new(out)).write_image(data, w, h, colour),
        OutputFormat::Tga => {
            // `dimensions` has checked that TGA sizes fit 16 bits.
            let channels = usize::from(colour.channel_count());
            out.extend(crate::tga::encode(data, w as u16, h as u16, channels));
            Ok(())
        }
        OutputFormat::Exr | OutputFormat::Dds => unreachable!("encoded separately"),
    }
}

/// Encodes a 16-bit buffer as PNG or TIFF (the buffer takes care of the sample byte order).
fn encode_buffer<P>(
    out: &mut Vec<u8>,
    format: OutputFormat,
    compression: Compression,
    buf: &ImageBuffer<P, Vec<u16>>,
) -> Result<(), ImageError>
where
    P: image::Pixel<Subpixel = u16> + image::PixelWithColorType,
{
    match format {
        OutputFormat::Png => buf.write_with_encoder(png_encoder(out, compression)),
        OutputFormat::Tiff => buf.write_with_encoder(TiffEncoder::new(Cursor::new(out))),
        OutputFormat::Tga | OutputFormat::Exr | OutputFormat::Dds => {
            unreachable!("16-bit TGA is refused and OpenEXR is encoded separately")
        }
    }
}

fn encode_error(error: ImageError) -> IoError {
    IoError::UnsupportedOutput {
        path: PathBuf::from(IN_MEMORY),
        detail: format!("encoding failed: {error}"),
    }
}

fn exr_encode_error(error: exr::error::Error) -> IoError {
    IoError::UnsupportedOutput {
        path: PathBuf::from(IN_MEMORY),
        detail: format!("OpenEXR encoding failed: {error}"),
    }
}

/// One `f32` channel named [`EXR_SCALAR_CHANNEL`].
fn encode_exr_scalar(map: &ScalarMap) -> Result<Vec<u8>, IoError> {
    use exr::prelude::{Encoding, Image, SpecificChannels, Vec2, WritableImage};
    let (w, h) = (map.width(), map.height());
    let data = map.data();
    let channels = SpecificChannels::build()
        .with_channel(EXR_SCALAR_CHANNEL)
        .with_pixel_fn(|p: Vec2<usize>| (data[p.y() * w + p.x()],));
    let image = Image::from_encoded_channels((w, h), Encoding::SMALL_LOSSLESS, channels);
    let mut out = Vec::new();
    image
        .write()
        .to_buffered(Cursor::new(&mut out))
        .map_err(exr_encode_error)?;
    Ok(out)
}

/// `f32` R, G, B holding the encoded components.
fn encode_exr_normals(map: &NormalMap, convention: Convention) -> Result<Vec<u8>, IoError> {
    use exr::prelude::{Encoding, Image, SpecificChannels, Vec2, WritableImage};
    let (w, h) = (map.width(), map.height());
    let sign = convention.y_sign();
    let enc = |n: f32| ((n + 1.0) * 0.5).clamp(0.0, 1.0);
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let [x, y, z] = map.get(p.x(), p.y());
        (enc(x), enc(y * sign), enc(z))
    });
    let image = Image::from_encoded_channels((w, h), Encoding::SMALL_LOSSLESS, channels);
    let mut out = Vec::new();
    image
        .write()
        .to_buffered(Cursor::new(&mut out))
        .map_err(exr_encode_error)?;
    Ok(out)
}

/// The folder a file at `path` goes into (`.` for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Checks that a file can be written at `path`: its folder exists, and the path is free (or,
/// with `replace`, holds a file rather than a folder). Nothing is written.
pub fn check_destination(path: &Path, replace: bool) -> Result<(), IoError> {
    let not_writable = |source: io::Error| IoError::OutputNotWritable {
        path: path.to_path_buf(),
        source,
    };
    let dir = parent_dir(path);
    match fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => {}
        Ok(_) => {
            return Err(not_writable(io::Error::other(format!(
                "{} is not a directory",
                dir.display()
            ))))
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {
            return Err(IoError::OutputDirMissing {
                path: path.to_path_buf(),
            })
        }
        Err(e) => return Err(not_writable(e)),
    }
    match fs::symlink_metadata(path) {
        Ok(_) if !replace => Err(IoError::OutputExists {
            path: path.to_path_buf(),
        }),
        Ok(meta) if meta.is_dir() => {
            Err(not_writable(io::Error::other("a directory is in the way")))
        }
        _ => Ok(()),
    }
}

/// Writes `bytes` to a new temporary file in `path`'s folder, synced to disk, to be renamed onto
/// `path` (dropping it deletes it). It gets the mode an ordinary new file gets (0666 less the
/// umask) rather than the owner-only mode of temporary files.
pub fn stage_file(path: &Path, bytes: &[u8]) -> Result<tempfile::NamedTempFile, IoError> {
    let not_writable = |source: io::Error| IoError::OutputNotWritable {
        path: path.to_path_buf(),
        source,
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(".aomap-").suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(fs::Permissions::from_mode(0o666));
    }
    let mut tmp = builder.tempfile_in(parent_dir(path)).map_err(|e| {
        if e.kind() == io::ErrorKind::NotFound {
            IoError::OutputDirMissing {
                path: path.to_path_buf(),
            }
        } else {
            not_writable(e)
        }
    })?;
    // On error `tmp` is dropped here, which deletes the temporary file.
    tmp.write_all(bytes).map_err(not_writable)?;
    tmp.as_file().sync_all().map_err(not_writable)?;
    Ok(tmp)
}

/// Writes `bytes` to `path` through a temporary file in the same directory, renamed into place.
///
/// Readers of `path` see either the old file or the complete new one, never a partial write.
/// Without `overwrite` an existing file is never touched: it is checked up front, and the final
/// rename refuses to replace a file that appeared in the meantime. On any failure the temporary
/// file is removed.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<(), IoError> {
    check_destination(path, overwrite)?;
    let tmp = stage_file(path, bytes)?;
    let persisted = if overwrite {
        tmp.persist(path)
    } else {
        tmp.persist_noclobber(path)
    };
    persisted.map(|_| ()).map_err(|e| {
        // `e.file` is dropped with `e`, deleting the temporary file.
        if !overwrite && e.error.kind() == io::ErrorKind::AlreadyExists {
            IoError::OutputExists {
                path: path.to_path_buf(),
            }
        } else {
            IoError::OutputNotWritable {
                path: path.to_path_buf(),
                source: e.error,
            }
        }
    })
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
            assert!(
                matches!(f(bad), Err(IoError::UnsupportedOutput { .. })),
                "{bad}"
            );
        }
    }

    #[test]
    fn oversized_tga_is_refused() {
        assert!(dimensions(65535, 1, OutputFormat::Tga).is_ok());
        assert!(matches!(
            dimensions(65536, 1, OutputFormat::Tga),
            Err(IoError::UnsupportedOutput { .. })
        ));
    }
}
