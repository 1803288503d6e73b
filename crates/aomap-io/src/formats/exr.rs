//! OpenEXR files, read and written with the `exr` crate directly.
//!
//! ## Reading
//!
//! The `image` crate's EXR decoder insists on R, G and B channels and copies the pixels once
//! more after decoding. Reading the channels ourselves lets an RG-only file (a two-channel
//! normal map) decode, recognises a luminance-only file as a grey map, and fills our own buffer
//! with exactly the channels needed.
//!
//! Channel selection: the first non-deep part with `R` and `G` channels (with `B` if present;
//! alpha is ignored), or failing that with `<layer>.R` and `<layer>.G` for some layer name
//! (multi-layer renders such as `normal.R`); a layer whose name contains "normal" is preferred.
//! The pixels are those of the data window. Half, float and integer samples are all read as
//! `f32`.
//!
//! ## Writing
//!
//! Scalar maps are one `f32` channel named [`EXR_SCALAR_CHANNEL`], normal maps `f32` R, G and B;
//! both ZIP-compressed (lossless), the values stored unchanged. The writer is this module's own
//! ([`encode`]): the blocks are deflated in parallel, at the zlib level of the output's
//! [`Compression`].

use std::io::{BufRead, Seek, SeekFrom};

use aomap::PackedData;
use exr::prelude::{read, ReadChannels, ReadLayers, ReadSpecificChannel, Vec2};

use rayon::prelude::*;

use crate::error::IoErrorKind;
use crate::options::Compression;
use crate::raw::{check_pixels, RawImage};

/// The name of the single channel of an OpenEXR scalar map.
///
/// `Y` is OpenEXR's luminance channel: the library's RGBA interface (used by Photoshop's and
/// many other plug-ins), OpenImageIO (Substance, Houdini, Katana) and Blender's loader all read a
/// lone `Y` channel as a grey image, and Nuke reads it as luminance. A lone `R` channel is, by
/// the same readers, a red image with green and blue filled with zero, which is not what an AO
/// or height map should look like when opened.
pub const EXR_SCALAR_CHANNEL: &str = "Y";

/// The channels to read from one part of the file.
struct Selection {
    red: String,
    green: String,
    blue: Option<String>,
    width: usize,
    height: usize,
}

/// Decodes an OpenEXR stream into interleaved `f32` RG or RGB data.
///
/// Decompression runs on the calling thread: the `exr` crate's parallel mode decompresses on a
/// thread pool where a panic on a malformed block would abort the whole process instead of
/// unwinding to our `catch_unwind`.
pub(crate) fn decode<R: BufRead + Seek>(
    mut reader: R,
    max_pixels: u64,
) -> Result<RawImage, IoErrorKind> {
    let start = reader.stream_position().map_err(IoErrorKind::reading)?;
    let meta = exr::meta::MetaData::read_from_buffered(&mut reader, false).map_err(exr_error)?;
    let selection = select(&meta.headers)?;
    check_pixels(selection.width as u64, selection.height as u64, max_pixels)?;
    reader
        .seek(SeekFrom::Start(start))
        .map_err(IoErrorKind::reading)?;

    let (w, h) = (selection.width, selection.height);
    let channels;
    let (size, data) = if let Some(blue) = &selection.blue {
        channels = 3;
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required(selection.red.as_str())
            .required(selection.green.as_str())
            .required(blue.as_str())
            .collect_pixels(
                |size: Vec2<usize>, _| vec![0f32; size.area() * 3],
                move |buf: &mut Vec<f32>, pos: Vec2<usize>, (r, g, b): (f32, f32, f32)| {
                    let i = (pos.y() * w + pos.x()) * 3;
                    if let Some(px) = buf.get_mut(i..i + 3) {
                        px.copy_from_slice(&[r, g, b]);
                    }
                },
            )
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_buffered(reader)
            .map_err(exr_error)?;
        (image.layer_data.size, image.layer_data.channel_data.pixels)
    } else {
        channels = 2;
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required(selection.red.as_str())
            .required(selection.green.as_str())
            .collect_pixels(
                |size: Vec2<usize>, _| vec![0f32; size.area() * 2],
                move |buf: &mut Vec<f32>, pos: Vec2<usize>, (r, g): (f32, f32)| {
                    let i = (pos.y() * w + pos.x()) * 2;
                    if let Some(px) = buf.get_mut(i..i + 2) {
                        px.copy_from_slice(&[r, g]);
                    }
                },
            )
            .first_valid_layer()
            .all_attributes()
            .non_parallel()
            .from_buffered(reader)
            .map_err(exr_error)?;
        (image.layer_data.size, image.layer_data.channel_data.pixels)
    };
    if size.width() != w || size.height() != h || data.len() != w * h * channels {
        return Err(IoErrorKind::Corrupt(
            "the layer read does not match the header".to_string(),
        ));
    }
    Ok(RawImage {
        width: w,
        height: h,
        channels,
        data: PackedData::F32(data),
    })
}

/// Decodes one channel of an OpenEXR stream as a scalar map (a height map): the channel aomap
/// writes ([`EXR_SCALAR_CHANNEL`]), else `Y`, else `R`, else the first one, of the first flat
/// layer; values as stored.
pub(crate) fn decode_scalar<R: BufRead + Seek>(
    mut reader: R,
    max_pixels: u64,
) -> Result<(usize, usize, Vec<f32>), IoErrorKind> {
    let start = reader.stream_position().map_err(IoErrorKind::reading)?;
    let meta = exr::meta::MetaData::read_from_buffered(&mut reader, false).map_err(exr_error)?;
    let Some(header) = meta.headers.iter().find(|h| !h.deep) else {
        return Err(IoErrorKind::UnsupportedFormat(
            "OpenEXR deep data is not supported".to_string(),
        ));
    };
    let names: Vec<String> = header
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let channel = [EXR_SCALAR_CHANNEL, "Y", "R"]
        .iter()
        .find_map(|want| names.iter().find(|n| last_segment(n) == *want))
        .or_else(|| names.first())
        .cloned()
        .ok_or_else(|| IoErrorKind::Corrupt("an OpenEXR layer without channels".to_string()))?;
    let (w, h) = (header.layer_size.width(), header.layer_size.height());
    check_pixels(w as u64, h as u64, max_pixels)?;
    reader
        .seek(SeekFrom::Start(start))
        .map_err(IoErrorKind::reading)?;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required(channel.as_str())
        .collect_pixels(
            |size: Vec2<usize>, _| vec![0f32; size.area()],
            move |buf: &mut Vec<f32>, pos: Vec2<usize>, (v,): (f32,)| {
                if let Some(px) = buf.get_mut(pos.y() * w + pos.x()) {
                    *px = v;
                }
            },
        )
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(reader)
        .map_err(exr_error)?;
    let size = image.layer_data.size;
    let data = image.layer_data.channel_data.pixels;
    if size.width() != w || size.height() != h || data.len() != w * h {
        return Err(IoErrorKind::Corrupt(
            "the layer read does not match the header".to_string(),
        ));
    }
    Ok((w, h, data))
}

/// Picks the channels to read, or says why the file is not a normal map.
fn select(headers: &[exr::meta::header::Header]) -> Result<Selection, IoErrorKind> {
    let flat: Vec<_> = headers.iter().filter(|h| !h.deep).collect();
    let Some(first) = flat.first() else {
        return Err(IoErrorKind::UnsupportedFormat(
            "OpenEXR deep data is not supported".to_string(),
        ));
    };
    for header in &flat {
        let names: Vec<String> = header
            .channels
            .list
            .iter()
            .map(|c| c.name.to_string())
            .collect();
        if let Some((prefix, has_blue)) = find_rgb(&names) {
            let size = header.layer_size;
            return Ok(Selection {
                red: format!("{prefix}R"),
                green: format!("{prefix}G"),
                blue: has_blue.then(|| format!("{prefix}B")),
                width: size.width(),
                height: size.height(),
            });
        }
    }
    let names: Vec<String> = first
        .channels
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let colour: Vec<&String> = names.iter().filter(|n| last_segment(n) != "A").collect();
    let luminance_only = colour.iter().all(|n| last_segment(n) == "Y");
    if colour.len() <= 1 || luminance_only {
        return Err(IoErrorKind::SingleChannel);
    }
    Err(IoErrorKind::UnsupportedFormat(format!(
        "OpenEXR without R and G channels (channels: {})",
        names.join(", ")
    )))
}

/// The part of a channel name after its last `.` (the channel within a layer).
fn last_segment(name: &str) -> &str {
    name.rsplit('.').next().unwrap_or(name)
}

/// Finds a layer prefix (`""` or `"<layer>."`) with R and G channels; also says whether it has B.
fn find_rgb(names: &[String]) -> Option<(String, bool)> {
    let has = |n: &str| names.iter().any(|c| c == n);
    if has("R") && has("G") {
        return Some((String::new(), has("B")));
    }
    let mut prefixes: Vec<String> = names
        .iter()
        .filter_map(|n| n.strip_suffix(".R"))
        .filter(|p| has(&format!("{p}.G")))
        .map(|p| format!("{p}."))
        .collect();
    // Prefer a layer named like a normal pass, then the first in the (sorted) channel list.
    prefixes.sort_by_key(|p| !p.to_ascii_lowercase().contains("normal"));
    prefixes.into_iter().next().map(|p| {
        let blue = has(&format!("{p}B"));
        (p, blue)
    })
}

/// The reason for an `exr` decoding error.
fn exr_error(error: exr::error::Error) -> IoErrorKind {
    use exr::error::Error;
    match error {
        Error::Io(e) => IoErrorKind::reading(e),
        Error::NotSupported(what) => {
            IoErrorKind::UnsupportedFormat(format!("OpenEXR feature not supported: {what}"))
        }
        Error::Invalid(what) => IoErrorKind::Corrupt(format!("invalid OpenEXR data: {what}")),
        Error::Aborted => IoErrorKind::Corrupt("OpenEXR decoding aborted".to_string()),
    }
}

/// Scan lines per chunk of OpenEXR's `ZIP_COMPRESSION`.
const ZIP_LINES: usize = 16;

/// The zlib level of each compression setting: 1 for [`Compression::Fast`], the OpenEXR
/// library's and the `exr` crate's 4 for [`Compression::Default`], 9 for [`Compression::Best`].
fn zlib_level(compression: Compression) -> u8 {
    match compression {
        Compression::Fast => 1,
        Compression::Default => 4,
        Compression::Best => 9,
    }
}

/// Encodes `f32` texels: one channel as [`EXR_SCALAR_CHANNEL`], three as R, G and B.
///
/// The file is a single-part scan-line image with `ZIP_COMPRESSION` (blocks of
/// [`ZIP_LINES`] lines, lossless), written here rather than by the `exr` crate so that the
/// zlib level follows `compression` and the blocks are compressed in parallel. The layout
/// (OpenEXR's "File Layout" document): the magic number and version 2, the header's
/// attributes (`channels`, `compression`, `dataWindow`, `displayWindow`, `lineOrder`,
/// `pixelAspectRatio`, `screenWindowCenter`, `screenWindowWidth`), a null byte, the table of
/// the blocks' file offsets, then each block as its first line (`i32`), its size (`i32`) and
/// its data. A block's data are its lines one after the other, each line the channels in the
/// order of their names (B, G, R), each channel `width` little-endian `f32` values. ZIP splits
/// those bytes into the even-indexed and the odd-indexed ones, one half after the other,
/// replaces each byte after the first by its difference to the one before plus 128 (mod 256),
/// and deflates the result into a zlib stream. A block whose stream would not be smaller than
/// its data is stored as the data, which readers tell by its size.
pub(crate) fn encode(
    data: &[f32],
    w: usize,
    h: usize,
    channels: usize,
    compression: Compression,
) -> Result<Vec<u8>, IoErrorKind> {
    assert_eq!(data.len(), w * h * channels, "{w}x{h}x{channels} texels");
    // Stored in the order of their names; `order[k]` is the interleaved index of channel k.
    let (names, order): (&[&str], &[usize]) = match channels {
        1 => (&[EXR_SCALAR_CHANNEL], &[0]),
        3 => (&["B", "G", "R"], &[2, 1, 0]),
        n => unreachable!("OpenEXR is written with 1 or 3 channels, not {n}"),
    };
    let too_long = || {
        IoErrorKind::UnsupportedOutput(format!(
            "OpenEXR cannot hold {w}x{h} texels of {channels} channels"
        ))
    };
    // The data window's ends are `i32`, and so is a block's size in bytes.
    if w == 0
        || h == 0
        || i32::try_from(ZIP_LINES * w * channels * 4).is_err()
        || h > i32::MAX as usize
    {
        return Err(too_long());
    }
    let level = zlib_level(compression);
    let count = h.div_ceil(ZIP_LINES);
    let header = header(names, w, h);
    // The offset table is filled in once the blocks' sizes are known. No block is larger than
    // its raw bytes, so the file's largest size is reserved at once (pages are only touched as
    // they are written) and the vector is never copied to grow.
    let table = header.len();
    let mut out = Vec::with_capacity(table + 16 * count + 4 * data.len());
    out.extend_from_slice(&header);
    out.resize(table + 8 * count, 0);
    // A few blocks per thread at a time, so that only those are held twice (compressed and
    // copied into the file) rather than the whole image.
    let batch = 4 * rayon::current_num_threads().max(1);
    for first in (0..count).step_by(batch) {
        let blocks: Vec<Vec<u8>> = (first..(first + batch).min(count))
            .into_par_iter()
            .map(|b| {
                let y0 = b * ZIP_LINES;
                let lines = &data[y0 * w * channels..(y0 + ZIP_LINES).min(h) * w * channels];
                if channels == 1 {
                    return zip_block(lines, level);
                }
                let mut values = Vec::with_capacity(lines.len());
                for row in lines.chunks_exact(w * channels) {
                    for &c in order {
                        values.extend(row.iter().skip(c).step_by(channels));
                    }
                }
                zip_block(&values, level)
            })
            .collect();
        for (k, block) in blocks.iter().enumerate() {
            let b = first + k;
            let at = out.len() as u64;
            out[table + 8 * b..table + 8 * b + 8].copy_from_slice(&at.to_le_bytes());
            out.extend_from_slice(&((b * ZIP_LINES) as i32).to_le_bytes());
            // Never more than the block's raw bytes, which fit an `i32` (checked above).
            out.extend_from_slice(&(block.len() as i32).to_le_bytes());
            out.extend_from_slice(block);
        }
    }
    Ok(out)
}

/// One block of `ZIP_COMPRESSION` holding `values` (in the file's order) as little-endian
/// bytes: reordered, differenced and deflated at `level`, or the bytes themselves where that
/// is not smaller (see [`encode`]).
fn zip_block(values: &[f32], level: u8) -> Vec<u8> {
    // Byte `4k + j` of the data is value `k`'s byte `j`: the even bytes (j = 0, 2) go to the
    // first half, the odd ones (j = 1, 3) to the second.
    let n = values.len();
    let mut t = vec![0u8; 4 * n];
    let (even, odd) = t.split_at_mut(2 * n);
    for ((v, e), o) in values
        .iter()
        .zip(even.chunks_exact_mut(2))
        .zip(odd.chunks_exact_mut(2))
    {
        let [b0, b1, b2, b3] = v.to_le_bytes();
        e.copy_from_slice(&[b0, b2]);
        o.copy_from_slice(&[b1, b3]);
    }
    // Each byte after the first becomes its difference to the one before, plus 128: from the
    // end, so that every byte read is still the original.
    for i in (1..t.len()).rev() {
        t[i] = t[i].wrapping_sub(t[i - 1]).wrapping_add(128);
    }
    let packed = miniz_oxide::deflate::compress_to_vec_zlib(&t, level);
    if packed.len() < t.len() {
        packed
    } else {
        values.iter().flat_map(|v| v.to_le_bytes()).collect()
    }
}

/// The magic number, the version field and the header of a single-part scan-line file of
/// `f32` channels `names` (sorted) and `w × h` texels with `ZIP_COMPRESSION`.
fn header(names: &[&str], w: usize, h: usize) -> Vec<u8> {
    fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
        out.extend_from_slice(name.as_bytes());
        out.push(0);
        out.extend_from_slice(kind.as_bytes());
        out.push(0);
        out.extend_from_slice(&(value.len() as i32).to_le_bytes());
        out.extend_from_slice(value);
    }
    let ints = |v: &[i32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let floats = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let mut out = vec![0x76, 0x2f, 0x31, 0x01];
    // Version 2, no flags: single part, scan lines, short names.
    out.extend_from_slice(&2u32.to_le_bytes());
    let mut list = Vec::new();
    for name in names {
        list.extend_from_slice(name.as_bytes());
        list.push(0);
        // Pixel type 2 (FLOAT), not perceptually linear, three reserved bytes, sampling 1 × 1.
        list.extend_from_slice(&2i32.to_le_bytes());
        list.extend_from_slice(&[0, 0, 0, 0]);
        list.extend_from_slice(&ints(&[1, 1]));
    }
    list.push(0);
    attribute(&mut out, "channels", "chlist", &list);
    // 3 = ZIP_COMPRESSION.
    attribute(&mut out, "compression", "compression", &[3]);
    let window = ints(&[0, 0, w as i32 - 1, h as i32 - 1]);
    attribute(&mut out, "dataWindow", "box2i", &window);
    attribute(&mut out, "displayWindow", "box2i", &window);
    // 0 = INCREASING_Y.
    attribute(&mut out, "lineOrder", "lineOrder", &[0]);
    attribute(&mut out, "pixelAspectRatio", "float", &floats(&[1.0]));
    attribute(&mut out, "screenWindowCenter", "v2f", &floats(&[0.0, 0.0]));
    attribute(&mut out, "screenWindowWidth", "float", &floats(&[1.0]));
    out.push(0);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn channel_selection() {
        assert_eq!(
            find_rgb(&names(&["A", "B", "G", "R"])),
            Some((String::new(), true))
        );
        assert_eq!(find_rgb(&names(&["G", "R"])), Some((String::new(), false)));
        assert_eq!(
            find_rgb(&names(&[
                "diffuse.B",
                "diffuse.G",
                "diffuse.R",
                "normal.B",
                "normal.G",
                "normal.R"
            ])),
            Some(("normal.".to_string(), true))
        );
        assert_eq!(
            find_rgb(&names(&["layer.G", "layer.R"])),
            Some(("layer.".to_string(), false))
        );
        assert_eq!(find_rgb(&names(&["Y"])), None);
        assert_eq!(find_rgb(&names(&["R", "B"])), None);
    }
}
