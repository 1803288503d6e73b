//! Headers that claim enormous images: for every format read, a file of a few hundred bytes
//! whose header claims the largest size the format can express (up to 2³² × 2³² texels) is
//! refused from its header, without a panic and without a large allocation.
//!
//! Each file is written here by hand. The memory check counts the bytes the decoding thread
//! holds ([`crate::alloc_count`]): decoding must raise the peak by less than
//! [`MAX_PEAK_INCREASE`] over the level before the call.

use std::path::Path;

use aomap_io::{decode_normal_map, IoErrorKind, ReadOptions};

use crate::alloc_count::measure;
use crate::common::{dds_dx10, dds_legacy, png_header_only};

/// The most that decoding a crafted header may raise the peak of bytes held.
const MAX_PEAK_INCREASE: usize = 64 << 20;

/// The longest crafted file.
const MAX_FILE_LEN: usize = 512;

/// What refusing a file should report.
#[derive(Debug, Clone, Copy)]
enum Expect {
    /// [`IoErrorKind::TooManyPixels`] with these dimensions.
    TooMany(u64, u64),
    /// [`IoErrorKind::Corrupt`] whose detail contains this text: the decoder itself refuses the
    /// size before the budget is checked.
    Corrupt(&'static str),
}

/// Decodes `bytes` as the file `name`, checks the error it gives against `expect` and the
/// memory it took, and returns the peak increase in bytes.
fn refused(name: &str, bytes: &[u8], opts: &ReadOptions, expect: Expect) -> usize {
    assert!(bytes.len() <= MAX_FILE_LEN, "{name}: {} bytes", bytes.len());
    let (result, peak) = measure(|| decode_normal_map(bytes, Path::new(name), opts));
    let err = match result {
        Ok(map) => panic!(
            "{name}: decoded a {}x{} map from a {}-byte file",
            map.width(),
            map.height(),
            bytes.len()
        ),
        Err(e) => e,
    };
    eprintln!(
        "{name}: {err} (peak +{} bytes on the thread, +{} in the process)",
        peak.thread, peak.process
    );
    assert_eq!(err.path(), Path::new(name));
    // The reader turns a decoder panic into this error: none may happen here.
    assert!(
        !err.to_string()
            .contains("the decoder failed on malformed data"),
        "{name}: the decoder panicked: {err}"
    );
    let max = opts.max_pixels;
    match (expect, err.kind()) {
        (
            Expect::TooMany(w, h),
            &IoErrorKind::TooManyPixels {
                width,
                height,
                max: m,
            },
        ) => assert_eq!((width, height, m), (w, h, max), "{name}"),
        (Expect::Corrupt(detail), IoErrorKind::Corrupt(d)) => {
            assert!(d.contains(detail), "{name}: {d:?} lacks {detail:?}");
        }
        (expect, other) => panic!("{name}: expected {expect:?}, got {other:?}"),
    }
    assert!(
        peak.thread < MAX_PEAK_INCREASE,
        "{name}: decoding raised the peak by {} bytes",
        peak.thread
    );
    peak.thread
}

fn defaults() -> ReadOptions {
    ReadOptions::default()
}

#[test]
fn huge_png() {
    // PNG sizes are at most 2³¹ − 1 a side. The `png` decoder would refuse the header itself
    // (more memory than its limits allow) before telling the size; the reader reads the size
    // from the IHDR chunk first, so the refusal names it.
    let side = (1u32 << 31) - 1;
    let file = png_header_only(side, side);
    let expect = Expect::TooMany(u64::from(side), u64::from(side));
    refused("x.png", &file, &defaults(), expect);
}

/// A baseline JPEG of `width × height` RGB texels: quantisation, frame, Huffman tables and a
/// scan of two bytes, then the end-of-image marker (so that the completeness check passes).
fn jpeg_header_only(width: u16, height: u16) -> Vec<u8> {
    fn segment(out: &mut Vec<u8>, marker: u8, body: &[u8]) {
        out.extend_from_slice(&[0xFF, marker]);
        out.extend_from_slice(&(body.len() as u16 + 2).to_be_bytes());
        out.extend_from_slice(body);
    }
    let mut out = vec![0xFF, 0xD8];
    // DQT: table 0, 8-bit, all ones.
    let mut dqt = vec![0x00];
    dqt.extend_from_slice(&[1; 64]);
    segment(&mut out, 0xDB, &dqt);
    // SOF0: 8-bit samples, three components sampled 1×1, all with table 0.
    let mut sof = vec![8];
    sof.extend_from_slice(&height.to_be_bytes());
    sof.extend_from_slice(&width.to_be_bytes());
    sof.push(3);
    for id in 1..=3 {
        sof.extend_from_slice(&[id, 0x11, 0]);
    }
    segment(&mut out, 0xC0, &sof);
    // DHT: DC table 0 and AC table 0, each one code of length 1 for symbol 0.
    let mut dht = Vec::new();
    for class in [0x00, 0x10] {
        dht.push(class);
        let mut counts = [0u8; 16];
        counts[0] = 1;
        dht.extend_from_slice(&counts);
        dht.push(0);
    }
    segment(&mut out, 0xC4, &dht);
    // SOS: the three components, tables 0, full spectrum.
    let mut sos = vec![3];
    for id in 1..=3 {
        sos.extend_from_slice(&[id, 0x00]);
    }
    sos.extend_from_slice(&[0, 63, 0]);
    segment(&mut out, 0xDA, &sos);
    out.extend_from_slice(&[0x00, 0x00, 0xFF, 0xD9]);
    out
}

#[test]
fn huge_jpeg() {
    // JPEG sizes are 16-bit.
    let file = jpeg_header_only(u16::MAX, u16::MAX);
    let expect = Expect::TooMany(65535, 65535);
    refused("x.jpg", &file, &defaults(), expect);
}

#[test]
fn huge_tga() {
    // TGA sizes are 16-bit: an uncompressed top-down RGB8 header, then a few texels.
    let mut file = vec![0, 0, 2, 0, 0, 0, 0, 0, 0, 0, 0, 0];
    file.extend_from_slice(&u16::MAX.to_le_bytes());
    file.extend_from_slice(&u16::MAX.to_le_bytes());
    file.extend_from_slice(&[24, 0x20]);
    file.extend_from_slice(&[0x40; 30]);
    let expect = Expect::TooMany(65535, 65535);
    refused("x.tga", &file, &defaults(), expect);
}

/// A BMP file with a BITMAPINFOHEADER claiming `width × height` (negative: top-down) RGB8
/// texels, then a few bytes of pixel data.
fn bmp_header_only(width: i32, height: i32) -> Vec<u8> {
    let data = [0x40u8; 32];
    let mut out = b"BM".to_vec();
    out.extend_from_slice(&(54 + data.len() as u32).to_le_bytes());
    out.extend_from_slice(&[0; 4]);
    out.extend_from_slice(&54u32.to_le_bytes());
    out.extend_from_slice(&40u32.to_le_bytes());
    out.extend_from_slice(&width.to_le_bytes());
    out.extend_from_slice(&height.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&24u16.to_le_bytes());
    // No compression, image size 0 (allowed uncompressed), resolution, no palette.
    for v in [0u32, 0, 2835, 2835, 0, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&data);
    out
}

#[test]
fn huge_bmp() {
    // The largest size a BMP header holds: the `image` decoder refuses it itself (its limit is
    // 65535 a side for bottom-up images).
    let file = bmp_header_only(i32::MAX, i32::MAX);
    refused(
        "x.bmp",
        &file,
        &defaults(),
        Expect::Corrupt("Image too large"),
    );
    // The largest it accepts, bottom-up ...
    let file = bmp_header_only(65535, 65535);
    refused("x.bmp", &file, &defaults(), Expect::TooMany(65535, 65535));
    // ... and top-down, where only the width is held to 65535.
    let file = bmp_header_only(65535, -i32::MAX);
    let expect = Expect::TooMany(65535, i32::MAX as u64);
    refused("x.bmp", &file, &defaults(), expect);
}

/// A little-endian TIFF of `width × height` uncompressed RGB8 texels in one strip of 16 bytes.
fn tiff_header_only(width: u32, height: u32) -> Vec<u8> {
    const SHORT: u16 = 3;
    const LONG: u16 = 4;
    let entries: [(u16, u16, u32, u32); 10] = [
        (256, LONG, 1, width),
        (257, LONG, 1, height),
        (258, SHORT, 3, 134), // BitsPerSample: 8, 8, 8 at offset 134
        (259, SHORT, 1, 1),   // no compression
        (262, SHORT, 1, 2),   // RGB
        (273, LONG, 1, 140),  // the strip's offset
        (277, SHORT, 1, 3),   // samples per texel
        (278, LONG, 1, u32::MAX),
        (279, LONG, 1, 16), // the strip's byte count
        (284, SHORT, 1, 1), // interleaved
    ];
    let mut out = b"II".to_vec();
    out.extend_from_slice(&42u16.to_le_bytes());
    out.extend_from_slice(&8u32.to_le_bytes());
    out.extend_from_slice(&(entries.len() as u16).to_le_bytes());
    for (tag, kind, count, value) in entries {
        out.extend_from_slice(&tag.to_le_bytes());
        out.extend_from_slice(&kind.to_le_bytes());
        out.extend_from_slice(&count.to_le_bytes());
        // A single SHORT sits in the first two bytes of the value field.
        out.extend_from_slice(&value.to_le_bytes());
    }
    out.extend_from_slice(&0u32.to_le_bytes());
    assert_eq!(out.len(), 134);
    for _ in 0..3 {
        out.extend_from_slice(&8u16.to_le_bytes());
    }
    out.extend_from_slice(&[0x40; 16]);
    out
}

#[test]
fn huge_tiff() {
    let file = tiff_header_only(u32::MAX, u32::MAX);
    let expect = Expect::TooMany(u32::MAX.into(), u32::MAX.into());
    refused("x.tif", &file, &defaults(), expect);
}

/// A RIFF WebP container holding `chunks` (each a FourCC and its payload).
fn webp(chunks: &[(&[u8; 4], Vec<u8>)]) -> Vec<u8> {
    let mut body = b"WEBP".to_vec();
    for (kind, data) in chunks {
        body.extend_from_slice(*kind);
        body.extend_from_slice(&(data.len() as u32).to_le_bytes());
        body.extend_from_slice(data);
        if data.len() % 2 == 1 {
            body.push(0);
        }
    }
    let mut out = b"RIFF".to_vec();
    out.extend_from_slice(&(body.len() as u32).to_le_bytes());
    out.extend_from_slice(&body);
    out
}

/// A lossless (VP8L) bitstream header of `width × height` (at most 16384 a side), then a few
/// bytes of image data.
fn vp8l_header(width: u32, height: u32) -> Vec<u8> {
    let bits = (width - 1) | (height - 1) << 14;
    let mut out = vec![0x2F];
    out.extend_from_slice(&bits.to_le_bytes());
    out.extend_from_slice(&[0; 16]);
    out
}

#[test]
fn huge_webp() {
    // A lossless bitstream is at most 16384 a side: within the default budget, so a small one.
    let small = ReadOptions {
        max_pixels: 1 << 20,
        ..ReadOptions::default()
    };
    let file = webp(&[(b"VP8L", vp8l_header(16384, 16384))]);
    refused("x.webp", &file, &small, Expect::TooMany(16384, 16384));

    // The extended header's canvas is 24 bits a side: 2²⁴ × 2²⁴ claimed, with the default
    // budget.
    let mut vp8x = vec![0; 4];
    vp8x.extend_from_slice(&((1u32 << 24) - 1).to_le_bytes()[..3]);
    vp8x.extend_from_slice(&((1u32 << 24) - 1).to_le_bytes()[..3]);
    let file = webp(&[(b"VP8X", vp8x), (b"VP8L", vp8l_header(16384, 16384))]);
    refused(
        "x.webp",
        &file,
        &defaults(),
        Expect::Corrupt("Image too large"),
    );
}

/// A single-part scan-line OpenEXR header with float B, G and R channels, no compression and
/// the data window `(x_min, y_min)–(x_max, y_max)` (inclusive), then the start of an offset
/// table.
fn exr_header_only(x_min: i32, y_min: i32, x_max: i32, y_max: i32) -> Vec<u8> {
    fn attribute(out: &mut Vec<u8>, name: &str, kind: &str, value: &[u8]) {
        for s in [name, kind] {
            out.extend_from_slice(s.as_bytes());
            out.push(0);
        }
        out.extend_from_slice(&(value.len() as i32).to_le_bytes());
        out.extend_from_slice(value);
    }
    let mut out = vec![0x76, 0x2F, 0x31, 0x01, 2, 0, 0, 0];
    let mut channels = Vec::new();
    for name in ["B", "G", "R"] {
        channels.extend_from_slice(name.as_bytes());
        channels.push(0);
        // FLOAT, linear flag and reserved bytes, x and y sampling 1.
        channels.extend_from_slice(&2i32.to_le_bytes());
        channels.extend_from_slice(&[0; 4]);
        channels.extend_from_slice(&1i32.to_le_bytes());
        channels.extend_from_slice(&1i32.to_le_bytes());
    }
    channels.push(0);
    attribute(&mut out, "channels", "chlist", &channels);
    attribute(&mut out, "compression", "compression", &[0]);
    let window: Vec<u8> = [x_min, y_min, x_max, y_max]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    attribute(&mut out, "dataWindow", "box2i", &window);
    // An ordinary display window: only the data window sets the size of the pixels.
    let display: Vec<u8> = [0i32, 0, 1023, 1023]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    attribute(&mut out, "displayWindow", "box2i", &display);
    attribute(&mut out, "lineOrder", "lineOrder", &[0]);
    attribute(&mut out, "pixelAspectRatio", "float", &1f32.to_le_bytes());
    attribute(&mut out, "screenWindowCenter", "v2f", &[0; 8]);
    attribute(&mut out, "screenWindowWidth", "float", &1f32.to_le_bytes());
    out.push(0);
    // The first entries of the offset table (one per scan line), then nothing.
    for k in 0..4u64 {
        out.extend_from_slice(&(out.len() as u64 + 64 + k * 16).to_le_bytes());
    }
    out
}

#[test]
fn huge_exr() {
    // The whole range a box2i holds: 2³² × 2³².
    let file = exr_header_only(i32::MIN, i32::MIN, i32::MAX, i32::MAX);
    refused(
        "x.exr",
        &file,
        &defaults(),
        Expect::Corrupt("invalid data window"),
    );
    // A window from the origin to near i32::MAX.
    let file = exr_header_only(0, 0, i32::MAX - 1, i32::MAX - 1);
    refused(
        "x.exr",
        &file,
        &defaults(),
        Expect::Corrupt("invalid data window"),
    );
    // The largest window the `exr` crate accepts, as the OpenEXR library does: the corners
    // within ±(2³⁰ − 1), the end past the last texel included, so 2³¹ − 4 texels a side.
    let (lo, hi) = (-(i32::MAX / 2) + 1, i32::MAX / 2 - 2);
    let side = (i64::from(hi) - i64::from(lo) + 1) as u64;
    let file = exr_header_only(lo, lo, hi, hi);
    refused("x.exr", &file, &defaults(), Expect::TooMany(side, side));
}

#[test]
fn huge_dds() {
    let expect = Expect::TooMany(u32::MAX.into(), u32::MAX.into());
    let m = u32::MAX;
    // BC1 (the smallest blocks), uncompressed BGRA8 and a DX10 BC7 header.
    let bc1 = dds_legacy(m, m, 0x4, b"DXT1", 0, [0; 4], &[0; 64]);
    refused("x.dds", &bc1, &defaults(), expect);
    let masks = [0xFF_0000, 0xFF00, 0xFF, 0xFF00_0000];
    let bgra = dds_legacy(m, m, 0x41, &[0; 4], 32, masks, &[0; 64]);
    refused("x.dds", &bgra, &defaults(), expect);
    let bc7 = dds_dx10(m, m, 98, &[0; 64]);
    refused("x.dds", &bc7, &defaults(), expect);
}
