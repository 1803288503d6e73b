//! TGA files: reading through the `image` crate, writing here, and packing an AO map into an
//! existing file.
//!
//! TGA files are written here rather than by the `image` crate, whose run-length encoder lets
//! packets run on from one row into the next. Truevision's TGA 2.0 specification forbids that
//! ("run-length packets may never encode pixels from more than one scan line"), and strict
//! readers (Pillow, for one) refuse such files. Here every packet, run or raw, holds at most
//! 128 texels of a single row.
//!
//! Reading TGA is left to `image` ([`super::raster`]), which also accepts files whose packets
//! cross rows, as many writers produce them.

use std::io::{BufRead, Seek};

use aomap::{PackedData, ScalarMap};
use image::ImageFormat;

use super::{check_size, no_channel, raster};
use crate::error::IoErrorKind;
use crate::options::Channel;
use crate::raw::RawImage;

/// Length of the fixed TGA header.
const HEADER_LEN: usize = 18;

/// The most texels one packet holds (a 7-bit count, plus one).
const MAX_PACKET: usize = 128;

/// Image descriptor bits 0–3: attribute (alpha) bits per texel.
const DESC_ALPHA_BITS: u8 = 0x0F;
/// Image descriptor bit 4: texels run right to left within a row.
const DESC_RIGHT_TO_LEFT: u8 = 0x10;
/// Image descriptor bit 5: the first row stored is the top one (otherwise the bottom one).
const DESC_TOP_DOWN: u8 = 0x20;

/// Image types.
const TYPE_RAW_COLOUR_MAPPED: u8 = 1;
const TYPE_RAW_TRUE_COLOUR: u8 = 2;
const TYPE_RAW_GREY: u8 = 3;
const TYPE_RLE_COLOUR_MAPPED: u8 = 9;
const TYPE_RLE_TRUE_COLOUR: u8 = 10;
const TYPE_RLE_GREY: u8 = 11;

/// The fields of the 18-byte header this module uses.
struct Header {
    id_length: u8,
    colour_map_type: u8,
    image_type: u8,
    colour_map_length: u16,
    colour_map_entry_bits: u8,
    width: u16,
    height: u16,
    depth: u8,
    descriptor: u8,
}

impl Header {
    fn parse(b: &[u8]) -> Option<Header> {
        let b = b.get(..HEADER_LEN)?;
        let u16_at = |i: usize| u16::from_le_bytes([b[i], b[i + 1]]);
        Some(Header {
            id_length: b[0],
            colour_map_type: b[1],
            image_type: b[2],
            colour_map_length: u16_at(5),
            colour_map_entry_bits: b[7],
            width: u16_at(12),
            height: u16_at(14),
            depth: b[16],
            descriptor: b[17],
        })
    }

    /// Where the pixel data starts: after the header, the image ID and the colour map.
    fn data_offset(&self) -> usize {
        let map = if self.colour_map_type == 1 {
            usize::from(self.colour_map_length)
                * usize::from(self.colour_map_entry_bits).div_ceil(8)
        } else {
            0
        };
        HEADER_LEN + usize::from(self.id_length) + map
    }
}

/// Decodes a TGA file (see [`raster::decode`]).
pub(crate) fn decode<R: BufRead + Seek>(
    reader: R,
    max_pixels: u64,
) -> Result<RawImage, IoErrorKind> {
    raster::decode(reader, ImageFormat::Tga, max_pixels)
}

/// Encodes 8-bit texels (grey, grey + alpha, RGB or RGBA) as a run-length encoded TGA stored
/// top-down, with no image ID. TGA sizes are 16-bit; larger images are refused.
pub(crate) fn encode(raw: &RawImage) -> Result<Vec<u8>, IoErrorKind> {
    let PackedData::U8(data) = &raw.data else {
        unreachable!("TGA is written 8-bit only")
    };
    let (w, h) = (raw.width, raw.height);
    let too_large = || {
        IoErrorKind::UnsupportedOutput(format!(
            "{w}x{h} is too large for TGA (at most 65535 texels a side)"
        ))
    };
    let width = u16::try_from(w).map_err(|_| too_large())?;
    let height = u16::try_from(h).map_err(|_| too_large())?;
    Ok(encode_u8(data, width, height, raw.channels))
}

/// [`encode`] for `width · height` texels of `channels` (1..=4) samples in `data`.
fn encode_u8(data: &[u8], width: u16, height: u16, channels: usize) -> Vec<u8> {
    let grey = channels <= 2;
    let alpha_bits: u8 = if channels & 1 == 0 { 8 } else { 0 };
    let mut out = Vec::with_capacity(HEADER_LEN + data.len() / 2);
    out.extend_from_slice(&[
        0, // no image ID
        0, // no colour map
        if grey {
            TYPE_RLE_GREY
        } else {
            TYPE_RLE_TRUE_COLOUR
        },
        0,
        0,
        0,
        0,
        0, // colour map specification: none
        0,
        0,
        0,
        0, // x and y origin
    ]);
    out.extend_from_slice(&width.to_le_bytes());
    out.extend_from_slice(&height.to_le_bytes());
    out.push(8 * channels as u8);
    out.push((alpha_bits & DESC_ALPHA_BITS) | DESC_TOP_DOWN);
    if grey {
        write_rle(&mut out, data, usize::from(width), channels);
    } else {
        // TGA stores colour texels as BGR(A).
        let mut bgr = data.to_vec();
        for px in bgr.chunks_exact_mut(channels) {
            px.swap(0, 2);
        }
        write_rle(&mut out, &bgr, usize::from(width), channels);
    }
    out
}

/// Appends `pixels` (texels of `bpp` bytes, rows of `width` texels in file order) as
/// run-length packets, none of which crosses a row or holds more than [`MAX_PACKET`] texels.
///
/// A run of two or more equal texels becomes a run packet (three or more for one-byte texels,
/// where a run of two saves nothing over a raw packet); everything else goes into raw packets.
fn write_rle(out: &mut Vec<u8>, pixels: &[u8], width: usize, bpp: usize) {
    if width == 0 || bpp == 0 {
        return;
    }
    let min_run = if bpp == 1 { 3 } else { 2 };
    for row in pixels.chunks_exact(width * bpp) {
        let texel = |i: usize| &row[i * bpp..(i + 1) * bpp];
        // The length of the run of equal texels starting at `i`, at most `limit`.
        let run_at = |i: usize, limit: usize| {
            let mut n = 1;
            while n < limit && i + n < width && texel(i + n) == texel(i) {
                n += 1;
            }
            n
        };
        let mut i = 0;
        while i < width {
            let run = run_at(i, MAX_PACKET);
            if run >= min_run {
                out.push(0x80 | (run - 1) as u8);
                out.extend_from_slice(texel(i));
                i += run;
                continue;
            }
            let start = i;
            i += 1;
            while i < width && i - start < MAX_PACKET && run_at(i, min_run) < min_run {
                i += 1;
            }
            out.push((i - start - 1) as u8);
            out.extend_from_slice(&row[start * bpp..i * bpp]);
        }
    }
}

/// Writes `ao` into `channel` of the TGA file `bytes`, keeping the file as it is otherwise.
///
/// True-colour files of 24 or 32 bits are accepted. The header (image type, origin and
/// direction, pixel depth, alpha bits), the image ID and any colour map are kept byte for byte,
/// and so are the other channels.
///
/// * An uncompressed file is edited in place: only the channel's bytes change, and anything
///   after the pixel data (a TGA 2.0 extension area, developer area and footer) is kept.
/// * A run-length encoded file is decoded (packets that cross rows, as some writers make them,
///   are accepted) and re-encoded with packets that do not. What follows its pixel data is
///   dropped: the TGA 2.0 extension area and footer hold absolute file offsets (and possibly a
///   scan-line table) that describe the old packets, so kept as they were they would be wrong.
pub(crate) fn pack(ao: &ScalarMap, bytes: &[u8], channel: Channel) -> Result<Vec<u8>, IoErrorKind> {
    let corrupt = |detail: &str| IoErrorKind::Corrupt(detail.to_string());
    let refuse = IoErrorKind::UnsupportedOutput;
    let truncated = || corrupt("unexpected end of file (truncated)");
    let header = Header::parse(bytes).ok_or_else(truncated)?;
    let rle = match header.image_type {
        TYPE_RAW_TRUE_COLOUR => false,
        TYPE_RLE_TRUE_COLOUR => true,
        TYPE_RAW_GREY | TYPE_RLE_GREY => {
            return Err(no_channel(channel, usize::from(header.depth / 8)))
        }
        TYPE_RAW_COLOUR_MAPPED | TYPE_RLE_COLOUR_MAPPED => {
            return Err(refuse(
                "cannot pack into a colour-mapped TGA: its palette cannot hold arbitrary AO \
                 values (use a true-colour TGA)"
                    .to_string(),
            ))
        }
        other => return Err(corrupt(&format!("unknown TGA image type {other}"))),
    };
    let channels = match header.depth {
        24 => 3,
        32 => 4,
        depth => {
            return Err(refuse(format!(
                "cannot pack into a {depth}-bit TGA (use a 24- or 32-bit true-colour TGA)"
            )))
        }
    };
    let (w, h) = (usize::from(header.width), usize::from(header.height));
    check_size(w, h, ao)?;
    if channel.index() >= channels {
        return Err(no_channel(channel, channels));
    }
    let start = header.data_offset();
    let len = w * h * channels;
    // Uncompressed: the file itself, edited in place. RLE: the decoded texels, re-encoded below.
    let (mut texels, texels_at) = if rle {
        let (pixels, _end) = decode_rle(bytes, start, len, channels).ok_or_else(truncated)?;
        (pixels, 0)
    } else {
        if bytes.len() < start + len {
            return Err(truncated());
        }
        (bytes.to_vec(), start)
    };
    // TGA stores B, G, R, A.
    let offset = [2, 1, 0, 3][channel.index()];
    let top_down = header.descriptor & DESC_TOP_DOWN != 0;
    let right_to_left = header.descriptor & DESC_RIGHT_TO_LEFT != 0;
    let values = ao.to_u8();
    for y in 0..h {
        let fy = if top_down { y } else { h - 1 - y };
        for x in 0..w {
            let fx = if right_to_left { w - 1 - x } else { x };
            texels[texels_at + (fy * w + fx) * channels + offset] = values[y * w + x];
        }
    }
    if !rle {
        return Ok(texels);
    }
    let mut file = bytes[..start].to_vec();
    write_rle(&mut file, &texels, w, channels);
    Ok(file)
}

/// Decodes `len` bytes of run-length encoded texels of `bpp` bytes starting at `start`; returns
/// them and where the packets ended, or `None` when the data runs out first. A packet may cross
/// rows; one that runs past the end of the image is cut there.
fn decode_rle(bytes: &[u8], start: usize, len: usize, bpp: usize) -> Option<(Vec<u8>, usize)> {
    let mut pixels = Vec::with_capacity(len);
    let mut pos = start;
    while pixels.len() < len {
        let head = *bytes.get(pos)?;
        pos += 1;
        let count = usize::from(head & 0x7F) + 1;
        let want = (count * bpp).min(len - pixels.len());
        if head & 0x80 != 0 {
            let texel = bytes.get(pos..pos + bpp)?;
            pos += bpp;
            pixels.extend(texel.iter().cycle().take(want));
        } else {
            pixels.extend_from_slice(bytes.get(pos..pos + want)?);
            pos += count * bpp;
        }
    }
    Some((pixels, pos))
}

/// Reads the descriptor's alpha bits (for tests of the header this module writes).
#[cfg(test)]
fn alpha_bits(file: &[u8]) -> u8 {
    file[17] & DESC_ALPHA_BITS
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Splits packets into (is_run, count, texel bytes).
    fn packets(data: &[u8], bpp: usize) -> Vec<(bool, usize, Vec<u8>)> {
        let mut out = Vec::new();
        let mut pos = 0;
        while pos < data.len() {
            let head = data[pos];
            let count = usize::from(head & 0x7F) + 1;
            let run = head & 0x80 != 0;
            let n = if run { bpp } else { count * bpp };
            out.push((run, count, data[pos + 1..pos + 1 + n].to_vec()));
            pos += 1 + n;
        }
        out
    }

    #[test]
    fn packets_stay_within_rows() {
        // Rows of 5 grey texels: a run across the row boundary must be split there.
        let data = [7u8; 15];
        let mut out = Vec::new();
        write_rle(&mut out, &data, 5, 1);
        assert_eq!(out, [0x84, 7, 0x84, 7, 0x84, 7]);
        // Raw texels too: one raw packet a row.
        let data: Vec<u8> = (0..10).collect();
        let mut out = Vec::new();
        write_rle(&mut out, &data, 5, 1);
        assert_eq!(
            packets(&out, 1),
            [
                (false, 5, vec![0, 1, 2, 3, 4]),
                (false, 5, vec![5, 6, 7, 8, 9])
            ]
        );
    }

    #[test]
    fn packets_hold_at_most_128_texels() {
        let mut data = vec![3u8; 300];
        data.extend((0..300).map(|i| (i % 251) as u8));
        let mut out = Vec::new();
        write_rle(&mut out, &data, 600, 1);
        let p = packets(&out, 1);
        assert!(p.iter().all(|(_, n, _)| *n <= MAX_PACKET));
        assert_eq!(p.iter().map(|(_, n, _)| n).sum::<usize>(), 600);
        assert_eq!(
            &p[..3].iter().map(|p| p.1).collect::<Vec<_>>(),
            &[128, 128, 44]
        );
    }

    #[test]
    fn mixed_runs_round_trip() {
        let row: Vec<u8> = [1u8, 2, 2, 3, 3, 3, 4, 5, 5, 5, 5, 6]
            .iter()
            .flat_map(|&v| [v, v / 2, 200])
            .collect();
        let data = [row.clone(), row.clone()].concat();
        let mut out = Vec::new();
        write_rle(&mut out, &data, 12, 3);
        let (back, end) = decode_rle(&out, 0, data.len(), 3).unwrap();
        assert_eq!(back, data);
        assert_eq!(end, out.len());
        // One-byte texels: a pair stays inside a raw packet.
        let mut out = Vec::new();
        write_rle(&mut out, &[1, 2, 2, 3, 4, 4, 4, 4], 8, 1);
        assert_eq!(out, [3, 1, 2, 2, 3, 0x83, 4]);
    }

    #[test]
    fn header_of_new_files() {
        let f = encode_u8(&[1, 2, 3, 4, 5, 6, 7, 8], 2, 1, 4);
        assert_eq!(f[2], TYPE_RLE_TRUE_COLOUR);
        assert_eq!(f[16], 32);
        assert_eq!(alpha_bits(&f), 8);
        assert_eq!(f[17] & DESC_TOP_DOWN, DESC_TOP_DOWN);
        assert_eq!(&f[HEADER_LEN..], [1, 3, 2, 1, 4, 7, 6, 5, 8]);
        let g = encode_u8(&[9, 9], 1, 2, 1);
        assert_eq!((g[2], g[16], alpha_bits(&g)), (TYPE_RLE_GREY, 8, 0));
    }

    #[test]
    fn sizes_past_16_bits_are_refused() {
        let raw = |width| RawImage {
            width,
            height: 1,
            channels: 1,
            data: PackedData::U8(vec![7; width]),
        };
        assert!(encode(&raw(65535)).is_ok());
        let e = encode(&raw(65536)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unsupported output: 65536x1 is too large for TGA (at most 65535 texels a side)"
        );
    }

    #[test]
    fn truncated_rle_data_is_none() {
        assert!(decode_rle(&[0x81], 0, 6, 3).is_none());
        assert!(decode_rle(&[0x02, 1, 2], 0, 3, 1).is_none());
        assert_eq!(decode_rle(&[0x85, 4], 0, 3, 1), Some((vec![4, 4, 4], 2)));
    }
}
