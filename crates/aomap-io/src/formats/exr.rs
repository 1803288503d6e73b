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
//! both ZIP-compressed (lossless), the values stored unchanged.

use std::io::{BufRead, Cursor, Seek, SeekFrom};

use aomap::PackedData;
use exr::prelude::{read, ReadChannels, ReadLayers, ReadSpecificChannel, Vec2};

use crate::error::IoErrorKind;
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

/// Encodes `f32` texels: one channel as [`EXR_SCALAR_CHANNEL`], three as R, G and B.
pub(crate) fn encode(raw: &RawImage) -> Result<Vec<u8>, IoErrorKind> {
    use exr::prelude::{Encoding, Image, SpecificChannels, WritableImage};
    let PackedData::F32(data) = &raw.data else {
        unreachable!("OpenEXR is written as f32")
    };
    let (w, h) = (raw.width, raw.height);
    let mut out = Vec::new();
    let written = if raw.channels == 1 {
        let channels = SpecificChannels::build()
            .with_channel(EXR_SCALAR_CHANNEL)
            .with_pixel_fn(|p: Vec2<usize>| (data[p.y() * w + p.x()],));
        Image::from_encoded_channels((w, h), Encoding::SMALL_LOSSLESS, channels)
            .write()
            .to_buffered(Cursor::new(&mut out))
    } else {
        let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
            let i = (p.y() * w + p.x()) * 3;
            (data[i], data[i + 1], data[i + 2])
        });
        Image::from_encoded_channels((w, h), Encoding::SMALL_LOSSLESS, channels)
            .write()
            .to_buffered(Cursor::new(&mut out))
    };
    written.map_err(|e| IoErrorKind::UnsupportedOutput(format!("OpenEXR encoding failed: {e}")))?;
    Ok(out)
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
