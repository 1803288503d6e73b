//! OpenEXR normal maps, read with the `exr` crate directly.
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

use std::io::{BufRead, Seek, SeekFrom};
use std::path::Path;

use aomap::PackedData;
use exr::prelude::{read, ReadChannels, ReadLayers, ReadSpecificChannel, Vec2};

use crate::read::{check_pixels, read_io_error, RawImage};
use crate::IoError;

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
pub(crate) fn decode_exr<R: BufRead + Seek>(
    mut reader: R,
    path: &Path,
    max_pixels: u64,
) -> Result<RawImage, IoError> {
    let start = reader
        .stream_position()
        .map_err(|e| read_io_error(path, e))?;
    let meta = exr::meta::MetaData::read_from_buffered(&mut reader, false)
        .map_err(|e| exr_error(path, e))?;
    let selection = select(&meta.headers, path)?;
    check_pixels(
        path,
        selection.width as u64,
        selection.height as u64,
        max_pixels,
    )?;
    reader
        .seek(SeekFrom::Start(start))
        .map_err(|e| read_io_error(path, e))?;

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
            .map_err(|e| exr_error(path, e))?;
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
            .map_err(|e| exr_error(path, e))?;
        (image.layer_data.size, image.layer_data.channel_data.pixels)
    };
    if size.width() != w || size.height() != h || data.len() != w * h * channels {
        return Err(IoError::Corrupt {
            path: path.to_path_buf(),
            detail: "the layer read does not match the header".to_string(),
        });
    }
    Ok(RawImage {
        width: w,
        height: h,
        channels,
        data: PackedData::F32(data),
    })
}

/// Picks the channels to read, or says why the file is not a normal map.
fn select(headers: &[exr::meta::header::Header], path: &Path) -> Result<Selection, IoError> {
    let flat: Vec<_> = headers.iter().filter(|h| !h.deep).collect();
    let Some(first) = flat.first() else {
        return Err(IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: "OpenEXR deep data is not supported".to_string(),
        });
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
        return Err(IoError::SingleChannel {
            path: path.to_path_buf(),
        });
    }
    Err(IoError::UnsupportedFormat {
        path: path.to_path_buf(),
        detail: format!(
            "OpenEXR without R and G channels (channels: {})",
            names.join(", ")
        ),
    })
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

/// Maps an `exr` error to the variant that says what went wrong.
fn exr_error(path: &Path, error: exr::error::Error) -> IoError {
    use exr::error::Error;
    match error {
        Error::Io(e) => read_io_error(path, e),
        Error::NotSupported(what) => IoError::UnsupportedFormat {
            path: path.to_path_buf(),
            detail: format!("OpenEXR feature not supported: {what}"),
        },
        Error::Invalid(what) => IoError::Corrupt {
            path: path.to_path_buf(),
            detail: format!("invalid OpenEXR data: {what}"),
        },
        Error::Aborted => IoError::Corrupt {
            path: path.to_path_buf(),
            detail: "OpenEXR decoding aborted".to_string(),
        },
    }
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
