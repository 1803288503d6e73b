//! DirectDraw Surface (DDS) files: normal maps in, AO maps out.
//!
//! ## Reading
//!
//! The container is parsed here (a 128-byte header, optionally followed by the 20-byte DX10
//! extension); BCn blocks are decoded with `texture2ddecoder`. Only the first surface is read:
//! **mip level 0 of the first array layer** (or the first cube face, or the first slice of a
//! volume), which DDS always stores first. Smaller mips and further layers are ignored.
//!
//! | stored as | decoded as |
//! | --- | --- |
//! | uncompressed 16/24/32-bit RGB(A) with byte-aligned 8-bit masks (RGBA8, BGRA8, BGRX8, RGB8, RG8) | 3 channels (RGB; alpha ignored), or 2 (RG, z reconstructed) when there is no blue mask |
//! | DXGI `R8G8B8A8`, `B8G8R8A8`, `B8G8R8X8`, `R8G8` (UNORM and sRGB) | the same |
//! | BC1 (`DXT1`), BC2 (`DXT3`), BC3 (`DXT5`), BC7 | RGB (alpha ignored) |
//! | BC3 holding a DXT5nm map | RG from alpha and green (x = A, y = G), z reconstructed |
//! | BC5 (`ATI2`, `BC5U`, DXGI `BC5_UNORM`) | RG (x = R, y = G), z reconstructed |
//! | BC4, R8, L8 and other one-channel formats | refused as single-channel (a grey map) |
//!
//! sRGB variants are read like the UNORM ones: normal maps are linear data whatever the flag
//! says. Signed (`SNORM`), float, BC6H and other formats are refused as unsupported.
//!
//! **DXT5nm rule.** A BC3 surface is taken as DXT5nm (x in alpha, y in green) when its header
//! says so — the `DDPF_NORMAL` pixel-format flag (`0x8000_0000`, written by NVIDIA's tools) or
//! a swizzle code `xGxR`, `xGBR`, `RxGB` or `xRBG` in the bit-count field — or, failing that,
//! when its decoded texels say so: red constant over the whole surface, blue constant, and alpha
//! not constant. An ordinary BC3 normal map with a real alpha mask has varying red and blue, so
//! it stays RGB.
//!
//! The header's dimensions go through the same [`crate::ReadOptions::max_pixels`] check as every
//! other format before anything is allocated, and the surface's byte size is computed from them
//! with overflow checks; a truncated file is [`IoErrorKind::Corrupt`], never a panic.
//!
//! ## Writing
//!
//! AO maps are written with a DX10 header (read by DirectXTex/texconv, Unreal, Unity, NVTT and
//! the Intel and NVIDIA Photoshop plug-ins) and a full mip chain, each level the 2×2 box filter
//! of the one above (odd sizes repeat their last row or column), down to 1×1:
//!
//! * [`DdsFormat::Bc4`] (`BC4_UNORM`, the default): one channel, 8 bytes per 4×4 block, with the
//!   encoder below;
//! * [`DdsFormat::R8`] (`R8_UNORM`) and [`DdsFormat::R16`] (`R16_UNORM`): uncompressed.
//!
//! ## Packing
//!
//! An AO map is packed into one channel of an existing uncompressed 8-bit DDS (RGBA8, BGRA8,
//! BGRX8, RGB8) in place: only that channel's bytes of mip 0 of the first layer change. New
//! packed files are `R8G8B8A8_UNORM` with a DX10 header and no mips.

use std::io::Read;

use aomap::{PackedData, ScalarMap};

use super::{check_size, no_channel, Packable};
use crate::error::IoErrorKind;
use crate::options::{Channel, DdsFormat};
use crate::raw::{check_pixels, RawImage};

/// Size of the header after the 4-byte magic.
const HEADER_LEN: usize = 124;
/// Size of the DX10 extension header.
const DX10_LEN: usize = 20;

const DDPF_FOURCC: u32 = 0x4;
const DDPF_RGB: u32 = 0x40;
const DDPF_LUMINANCE: u32 = 0x2_0000;
/// NVIDIA's flag for a normal map (set on DXT5nm files by its exporters).
const DDPF_NORMAL: u32 = 0x8000_0000;

const DXGI_R16_UNORM: u32 = 56;
const DXGI_R8_UNORM: u32 = 61;
const DXGI_BC4_UNORM: u32 = 80;

/// The block codecs the reader decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Block {
    Bc1,
    Bc2,
    Bc3,
    Bc5,
    Bc7,
}

impl Block {
    fn bytes(self) -> usize {
        match self {
            Block::Bc1 => 8,
            _ => 16,
        }
    }
}

/// Byte offsets of the channels inside an uncompressed texel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Uncompressed {
    bytes_per_texel: usize,
    r: usize,
    g: usize,
    b: Option<usize>,
    a: Option<usize>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Layout {
    Block(Block),
    Raw(Uncompressed),
}

/// What the header says about the first surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Header {
    width: u32,
    height: u32,
    layout: Layout,
    /// The header marks a BC3 surface as DXT5nm.
    dxt5nm_flag: bool,
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn fourcc_name(code: u32) -> String {
    code.to_le_bytes()
        .iter()
        .map(|&c| if c.is_ascii_graphic() { c as char } else { '?' })
        .collect()
}

/// Decodes the DDS file in `reader` (positioned at its magic number).
pub(crate) fn decode<R: Read>(mut reader: R, max_pixels: u64) -> Result<RawImage, IoErrorKind> {
    let mut head = [0u8; 4 + HEADER_LEN];
    reader.read_exact(&mut head).map_err(IoErrorKind::reading)?;
    let corrupt = IoErrorKind::Corrupt;
    if &head[..4] != b"DDS " {
        return Err(IoErrorKind::NotAnImage);
    }
    let header = parse_header(&head, &mut reader)?;
    if header.width == 0 || header.height == 0 {
        return Err(corrupt(format!(
            "DDS header claims a {}x{} surface",
            header.width, header.height
        )));
    }
    check_pixels(header.width.into(), header.height.into(), max_pixels)?;
    let (w, h) = (header.width as usize, header.height as usize);
    let size = match header.layout {
        Layout::Block(b) => w
            .div_ceil(4)
            .checked_mul(h.div_ceil(4))
            .and_then(|n| n.checked_mul(b.bytes())),
        Layout::Raw(u) => w
            .checked_mul(h)
            .and_then(|n| n.checked_mul(u.bytes_per_texel)),
    }
    // The decoded RGBA8 buffer of block formats is 4 bytes a texel.
    .filter(|_| w.checked_mul(h).and_then(|n| n.checked_mul(4)).is_some())
    .ok_or_else(|| corrupt(format!("DDS surface of {w}x{h} texels is too large")))?;
    let mut data = Vec::new();
    let read = (&mut reader)
        .take(size as u64)
        .read_to_end(&mut data)
        .map_err(IoErrorKind::reading)?;
    if read < size {
        return Err(corrupt(format!(
            "unexpected end of file (truncated): the first DDS surface needs {size} bytes, \
             the file holds {read}"
        )));
    }
    match header.layout {
        Layout::Raw(u) => Ok(decode_raw(&data, w, h, u)),
        Layout::Block(block) => decode_blocks(&data, w, h, block, header.dxt5nm_flag),
    }
}

/// Parses the header (and the DX10 extension, read from `reader`, when there is one).
fn parse_header<R: Read>(
    head: &[u8; 4 + HEADER_LEN],
    reader: &mut R,
) -> Result<Header, IoErrorKind> {
    let unsupported = IoErrorKind::UnsupportedFormat;
    let single = || IoErrorKind::SingleChannel;
    let height = u32_at(head, 12);
    let width = u32_at(head, 16);
    let pf_flags = u32_at(head, 80);
    let fourcc = u32_at(head, 84);
    let bit_count = u32_at(head, 88);
    let masks = [
        u32_at(head, 92),
        u32_at(head, 96),
        u32_at(head, 100),
        u32_at(head, 104),
    ];
    let header = |layout, dxt5nm_flag| Header {
        width,
        height,
        layout,
        dxt5nm_flag,
    };
    if pf_flags & DDPF_FOURCC != 0 {
        let swizzled = matches!(
            &bit_count.to_le_bytes(),
            b"xGxR" | b"xGBR" | b"RxGB" | b"xRBG"
        );
        let nm = pf_flags & DDPF_NORMAL != 0 || swizzled;
        let block = |b| Ok(header(Layout::Block(b), nm && b == Block::Bc3));
        return match &fourcc.to_le_bytes() {
            b"DXT1" => block(Block::Bc1),
            b"DXT2" | b"DXT3" => block(Block::Bc2),
            b"DXT4" | b"DXT5" => block(Block::Bc3),
            b"ATI2" | b"BC5U" => block(Block::Bc5),
            b"ATI1" | b"BC4U" => Err(single()),
            b"DX10" => {
                let mut ext = [0u8; DX10_LEN];
                reader.read_exact(&mut ext).map_err(IoErrorKind::reading)?;
                let dxgi = u32_at(&ext, 0);
                let raw = |bytes_per_texel, r, g, b, a| {
                    Ok(header(
                        Layout::Raw(Uncompressed {
                            bytes_per_texel,
                            r,
                            g,
                            b,
                            a,
                        }),
                        false,
                    ))
                };
                match dxgi {
                    // R8G8B8A8_UNORM, _SRGB
                    28 | 29 => raw(4, 0, 1, Some(2), Some(3)),
                    // B8G8R8A8_UNORM, B8G8R8X8_UNORM, and their _SRGB forms
                    87 | 91 => raw(4, 2, 1, Some(0), Some(3)),
                    88 | 93 => raw(4, 2, 1, Some(0), None),
                    // R8G8_UNORM
                    49 => raw(2, 0, 1, None, None),
                    70..=72 => block(Block::Bc1),
                    73..=75 => block(Block::Bc2),
                    76..=78 => block(Block::Bc3),
                    82 | 83 => block(Block::Bc5),
                    97..=99 => block(Block::Bc7),
                    // R8, A8, R16, BC4 and other one-channel formats
                    56 | 60..=65 | 79..=81 => Err(single()),
                    other => Err(unsupported(format!(
                        "DDS with DXGI format {other} (supported: RGBA8, BGRA8, BGRX8, RG8, \
                         BC1, BC2, BC3, BC5, BC7)"
                    ))),
                }
            }
            _ => Err(unsupported(format!(
                "DDS with FourCC '{}' (supported: DXT1, DXT3, DXT5, ATI2/BC5U, DX10)",
                fourcc_name(fourcc)
            ))),
        };
    }
    if pf_flags & DDPF_RGB != 0 || pf_flags & DDPF_LUMINANCE != 0 {
        let bytes_per_texel = (bit_count / 8) as usize;
        // Each used mask must be one whole byte of the texel.
        let byte_of = |mask: u32| -> Option<usize> {
            (0..bytes_per_texel).find(|&k| k < 4 && mask == 0xFF << (8 * k))
        };
        if bit_count & 7 != 0 || !(1..=4).contains(&bytes_per_texel) {
            return Err(unsupported(format!("DDS with {bit_count}-bit texels")));
        }
        let is_rgb = pf_flags & DDPF_RGB != 0;
        if !is_rgb || masks[1] == 0 {
            return Err(single());
        }
        let (r, g) = match (byte_of(masks[0]), byte_of(masks[1])) {
            (Some(r), Some(g)) if r != g => (r, g),
            _ => {
                return Err(unsupported(format!(
                    "DDS with channel masks {:#x}/{:#x}/{:#x} (only 8-bit channels are read)",
                    masks[0], masks[1], masks[2]
                )))
            }
        };
        let b = if masks[2] == 0 {
            None
        } else {
            match byte_of(masks[2]) {
                Some(b) if b != r && b != g => Some(b),
                _ => {
                    return Err(unsupported(format!(
                        "DDS with blue mask {:#x} (only 8-bit channels are read)",
                        masks[2]
                    )))
                }
            }
        };
        let a =
            byte_of(masks[3]).filter(|&a| pf_flags & 0x1 != 0 && Some(a) != b && a != r && a != g);
        return Ok(header(
            Layout::Raw(Uncompressed {
                bytes_per_texel,
                r,
                g,
                b,
                a,
            }),
            false,
        ));
    }
    Err(single_or_unsupported(pf_flags))
}

/// Alpha-only surfaces are single-channel; anything else is an unknown pixel format.
fn single_or_unsupported(pf_flags: u32) -> IoErrorKind {
    if pf_flags & 0x2 != 0 {
        IoErrorKind::SingleChannel
    } else {
        IoErrorKind::UnsupportedFormat(format!("DDS pixel format flags {pf_flags:#x}"))
    }
}

/// Gathers the used bytes of uncompressed texels.
fn decode_raw(data: &[u8], w: usize, h: usize, u: Uncompressed) -> RawImage {
    let channels = if u.b.is_some() { 3 } else { 2 };
    let mut out = Vec::with_capacity(w * h * channels);
    for px in data.chunks_exact(u.bytes_per_texel) {
        out.push(px[u.r]);
        out.push(px[u.g]);
        if let Some(b) = u.b {
            out.push(px[b]);
        }
    }
    RawImage {
        width: w,
        height: h,
        channels,
        data: PackedData::U8(out),
    }
}

/// Decodes the blocks of the first surface into RGBA8, then keeps the channels that hold the
/// normals.
fn decode_blocks(
    data: &[u8],
    w: usize,
    h: usize,
    block: Block,
    dxt5nm_flag: bool,
) -> Result<RawImage, IoErrorKind> {
    let decode: fn(&[u8], &mut [u32]) = match block {
        Block::Bc1 => texture2ddecoder::decode_bc1_block,
        Block::Bc2 => texture2ddecoder::decode_bc2_block,
        Block::Bc3 => texture2ddecoder::decode_bc3_block,
        Block::Bc5 => texture2ddecoder::decode_bc5_block,
        Block::Bc7 => texture2ddecoder::decode_bc7_block,
    };
    let (bw, bh) = (w.div_ceil(4), h.div_ceil(4));
    // RGBA8, row-major.
    let mut rgba = vec![0u8; w * h * 4];
    let mut texels = [0u32; 16];
    for by in 0..bh {
        for bx in 0..bw {
            let at = (by * bw + bx) * block.bytes();
            texels.fill(0xFF00_0000);
            decode(&data[at..at + block.bytes()], &mut texels);
            for ty in 0..4.min(h - by * 4) {
                let row = (by * 4 + ty) * w;
                for tx in 0..4.min(w - bx * 4) {
                    // texture2ddecoder packs texels as little-endian B, G, R, A.
                    let [b, g, r, a] = texels[ty * 4 + tx].to_le_bytes();
                    let o = (row + bx * 4 + tx) * 4;
                    rgba[o..o + 4].copy_from_slice(&[r, g, b, a]);
                }
            }
        }
    }
    let two = |cx: usize, cy: usize| -> Vec<u8> {
        rgba.chunks_exact(4).flat_map(|p| [p[cx], p[cy]]).collect()
    };
    let (channels, out) = match block {
        Block::Bc5 => (2, two(0, 1)),
        Block::Bc3 if dxt5nm_flag || looks_like_dxt5nm(&rgba) => (2, two(3, 1)),
        _ => (
            3,
            rgba.chunks_exact(4)
                .flat_map(|p| [p[0], p[1], p[2]])
                .collect(),
        ),
    };
    Ok(RawImage {
        width: w,
        height: h,
        channels,
        data: PackedData::U8(out),
    })
}

/// The content rule for DXT5nm: red and blue constant over the surface, alpha not.
fn looks_like_dxt5nm(rgba: &[u8]) -> bool {
    let first = &rgba[..4];
    let mut alpha_varies = false;
    for p in rgba.chunks_exact(4) {
        if p[0] != first[0] || p[2] != first[2] {
            return false;
        }
        alpha_varies |= p[3] != first[3];
    }
    alpha_varies
}

// ---------------------------------------------------------------------------------------------
// Packing

/// An uncompressed DDS surface's layout, for writing one channel in place: the byte offset of
/// mip 0, the bytes per texel, and the byte of each of R, G, B, A within a texel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct RawLayout {
    width: usize,
    height: usize,
    data_offset: usize,
    bytes_per_texel: usize,
    channels: [Option<usize>; 4],
}

impl RawLayout {
    /// How many of R, G, B, A the texels hold.
    fn count(&self) -> usize {
        self.channels.iter().filter(|c| c.is_some()).count()
    }
}

/// The layout of an uncompressed 8-bit DDS in `bytes`, or why it cannot be packed into.
fn raw_layout(bytes: &[u8]) -> Result<RawLayout, IoErrorKind> {
    if bytes.len() < 4 + HEADER_LEN || &bytes[..4] != b"DDS " {
        return Err(IoErrorKind::Corrupt(
            "not a complete DDS header".to_string(),
        ));
    }
    let head: &[u8; 4 + HEADER_LEN] = bytes[..4 + HEADER_LEN].try_into().expect("length checked");
    let mut rest = &bytes[4 + HEADER_LEN..];
    let before = rest.len();
    let header = parse_header(head, &mut rest)?;
    let data_offset = 4 + HEADER_LEN + (before - rest.len());
    match header.layout {
        Layout::Raw(u) => {
            let (w, h) = (header.width as usize, header.height as usize);
            let end = w
                .checked_mul(h)
                .and_then(|n| n.checked_mul(u.bytes_per_texel))
                .and_then(|n| n.checked_add(data_offset));
            if !matches!(end, Some(end) if end <= bytes.len()) || w == 0 || h == 0 {
                return Err(IoErrorKind::Corrupt(
                    "unexpected end of file (truncated)".to_string(),
                ));
            }
            Ok(RawLayout {
                width: w,
                height: h,
                data_offset,
                bytes_per_texel: u.bytes_per_texel,
                channels: [Some(u.r), Some(u.g), u.b, u.a],
            })
        }
        Layout::Block(_) => Err(IoErrorKind::UnsupportedOutput(
            "cannot pack into a block-compressed DDS (re-encoding would change the other \
             channels); use an uncompressed RGBA8/BGRA8 DDS"
                .to_string(),
        )),
    }
}

/// What an existing DDS offers for packing, from its header.
pub(crate) fn packable(bytes: &[u8]) -> Result<Packable, IoErrorKind> {
    let layout = raw_layout(bytes)?;
    Ok(Packable {
        width: layout.width,
        height: layout.height,
        count: layout.count(),
        channels: layout.channels.map(|c| c.is_some()),
    })
}

/// Writes `ao` into `channel` of mip 0 of the uncompressed 8-bit DDS `bytes`, in place.
pub(crate) fn pack(
    ao: &ScalarMap,
    mut bytes: Vec<u8>,
    channel: Channel,
) -> Result<Vec<u8>, IoErrorKind> {
    let layout = raw_layout(&bytes)?;
    check_size(layout.width, layout.height, ao)?;
    let offset =
        layout.channels[channel.index()].ok_or_else(|| no_channel(channel, layout.count()))?;
    let values = ao.to_u8();
    for (i, v) in values.iter().enumerate() {
        bytes[layout.data_offset + i * layout.bytes_per_texel + offset] = *v;
    }
    Ok(bytes)
}

/// A new uncompressed `R8G8B8A8_UNORM` DDS (DX10 header, no mips) holding 8-bit RGBA texels.
pub(crate) fn encode_rgba8(raw: &RawImage) -> Vec<u8> {
    let PackedData::U8(rgba) = &raw.data else {
        unreachable!("packed DDS files are 8-bit")
    };
    let (w, h) = (raw.width as u32, raw.height as u32);
    let mut out = Vec::with_capacity(4 + HEADER_LEN + DX10_LEN + rgba.len());
    write_header(&mut out, w, h, 1, 28, w.saturating_mul(4));
    out.extend_from_slice(rgba);
    out
}

// ---------------------------------------------------------------------------------------------
// Writing

/// Encodes a 4×4 block of 8-bit values (row-major) as BC4 (`BC4_UNORM`).
///
/// BC4 stores two 8-bit endpoints and a 3-bit index per texel. With `e0 > e1` the palette is the
/// two endpoints and six values evenly between them. The encoder starts from the block's
/// minimum and maximum and refines them: every endpoint pair whose low end lies within 0–3 of
/// the minimum and high end within 0–3 of the maximum is tried, each texel takes its nearest
/// palette value, and the pair with the smallest squared error wins (moving the endpoints
/// inwards can put palette values closer to clusters of texels). A flat block is stored with
/// both endpoints equal.
pub fn encode_bc4_block(texels: &[u8; 16]) -> [u8; 8] {
    let lo = *texels.iter().min().expect("16 texels");
    let hi = *texels.iter().max().expect("16 texels");
    if lo == hi {
        return [hi, lo, 0, 0, 0, 0, 0, 0];
    }
    let mut best = (u32::MAX, [0u8; 8]);
    for dl in 0..=3u8 {
        for dh in 0..=3u8 {
            let (l, h) = (lo.saturating_add(dl), hi.saturating_sub(dh));
            if h <= l {
                continue;
            }
            let palette = bc4_palette(h, l);
            let mut err = 0u32;
            let mut bits = 0u64;
            for (i, &t) in texels.iter().enumerate() {
                let (k, e) = palette
                    .iter()
                    .enumerate()
                    .map(|(k, &p)| (k, (i32::from(p) - i32::from(t)).unsigned_abs()))
                    .min_by_key(|&(_, e)| e)
                    .expect("8 palette entries");
                err += e * e;
                bits |= (k as u64) << (3 * i);
            }
            if err < best.0 {
                let mut block = [0u8; 8];
                block[0] = h;
                block[1] = l;
                block[2..].copy_from_slice(&bits.to_le_bytes()[..6]);
                best = (err, block);
            }
        }
    }
    best.1
}

/// The eight-value BC4 palette for `e0 > e1` (values rounded to the nearest integer).
fn bc4_palette(e0: u8, e1: u8) -> [u8; 8] {
    let (a, b) = (u32::from(e0), u32::from(e1));
    let mut p = [e0, e1, 0, 0, 0, 0, 0, 0];
    for (i, v) in p.iter_mut().enumerate().skip(2) {
        let i = i as u32;
        *v = (((8 - i) * a + (i - 1) * b + 3) / 7) as u8;
    }
    p
}

/// Halves a map with a 2×2 box filter (a lone last row or column is averaged with itself).
fn downsample(map: &[f32], w: usize, h: usize) -> (Vec<f32>, usize, usize) {
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = Vec::with_capacity(nw * nh);
    for y in 0..nh {
        let (y0, y1) = ((2 * y).min(h - 1), (2 * y + 1).min(h - 1));
        for x in 0..nw {
            let (x0, x1) = ((2 * x).min(w - 1), (2 * x + 1).min(w - 1));
            out.push(
                (map[y0 * w + x0] + map[y0 * w + x1] + map[y1 * w + x0] + map[y1 * w + x1]) * 0.25,
            );
        }
    }
    (out, nw, nh)
}

fn quantise_u8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

fn quantise_u16(v: f32) -> u16 {
    (v.clamp(0.0, 1.0) * 65535.0).round() as u16
}

/// Encodes one mip level's values (already in [0, 1]).
fn encode_level(out: &mut Vec<u8>, values: &[f32], w: usize, h: usize, format: DdsFormat) {
    match format {
        DdsFormat::R8 => out.extend(values.iter().map(|&v| quantise_u8(v))),
        DdsFormat::R16 => out.extend(values.iter().flat_map(|&v| quantise_u16(v).to_le_bytes())),
        DdsFormat::Bc4 => {
            for by in 0..h.div_ceil(4) {
                for bx in 0..w.div_ceil(4) {
                    let mut block = [0u8; 16];
                    for (i, t) in block.iter_mut().enumerate() {
                        // Texels past the edge repeat the last row or column.
                        let x = (bx * 4 + i % 4).min(w - 1);
                        let y = (by * 4 + i / 4).min(h - 1);
                        *t = quantise_u8(values[y * w + x]);
                    }
                    out.extend_from_slice(&encode_bc4_block(&block));
                }
            }
        }
    }
}

/// Number of levels of a full mip chain down to 1×1.
fn mip_count(w: usize, h: usize) -> u32 {
    usize::BITS - w.max(h).leading_zeros()
}

/// Writes the magic, the 124-byte header and the DX10 extension for a 2D texture.
fn write_header(out: &mut Vec<u8>, w: u32, h: u32, mips: u32, dxgi: u32, pitch_or_size: u32) {
    let compressed = dxgi == DXGI_BC4_UNORM;
    let mut header = [0u32; HEADER_LEN / 4];
    header[0] = HEADER_LEN as u32;
    // CAPS | HEIGHT | WIDTH | PIXELFORMAT | MIPMAPCOUNT | LINEARSIZE or PITCH
    header[1] = 0x1 | 0x2 | 0x4 | 0x1000 | 0x2_0000 | if compressed { 0x8_0000 } else { 0x8 };
    header[2] = h;
    header[3] = w;
    header[4] = pitch_or_size;
    header[6] = mips;
    header[18] = 32; // pixel format size
    header[19] = DDPF_FOURCC;
    header[20] = u32::from_le_bytes(*b"DX10");
    // TEXTURE, plus COMPLEX | MIPMAP when there are mips.
    header[26] = 0x1000 | if mips > 1 { 0x8 | 0x40_0000 } else { 0 };
    out.extend_from_slice(b"DDS ");
    out.extend(header.iter().flat_map(|v| v.to_le_bytes()));
    // DXGI format, TEXTURE2D, no flags, one array element, alpha mode unknown.
    for v in [dxgi, 3, 0, 1, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
}

/// Encodes one channel of `f32` values as a DDS file with a full mip chain (see the module
/// documentation); values are clamped to [0, 1].
pub(crate) fn encode(raw: RawImage, format: DdsFormat) -> Result<Vec<u8>, IoErrorKind> {
    let PackedData::F32(mut level) = raw.data else {
        unreachable!("DDS AO maps are encoded from f32 values")
    };
    let (w, h) = (raw.width, raw.height);
    if w > u32::MAX as usize || h > u32::MAX as usize {
        return Err(IoErrorKind::UnsupportedOutput(format!(
            "{w}x{h} is too large for DDS"
        )));
    }
    let mips = mip_count(w, h);
    let (dxgi, first) = match format {
        DdsFormat::Bc4 => (DXGI_BC4_UNORM, w.div_ceil(4) * h.div_ceil(4) * 8),
        DdsFormat::R8 => (DXGI_R8_UNORM, w),
        DdsFormat::R16 => (DXGI_R16_UNORM, w * 2),
    };
    let mut out = Vec::with_capacity(4 + HEADER_LEN + DX10_LEN + w * h * 3);
    write_header(
        &mut out,
        w as u32,
        h as u32,
        mips,
        dxgi,
        first.min(u32::MAX as usize) as u32,
    );
    for v in &mut level {
        *v = v.clamp(0.0, 1.0);
    }
    let (mut lw, mut lh) = (w, h);
    for i in 0..mips {
        encode_level(&mut out, &level, lw, lh, format);
        if i + 1 < mips {
            (level, lw, lh) = downsample(&level, lw, lh);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mip_counts() {
        assert_eq!(mip_count(1, 1), 1);
        assert_eq!(mip_count(4, 4), 3);
        assert_eq!(mip_count(5, 3), 3);
        assert_eq!(mip_count(2048, 16), 12);
    }

    #[test]
    fn bc4_flat_and_ramp() {
        let flat = encode_bc4_block(&[77; 16]);
        assert_eq!(&flat[..2], &[77, 77]);
        let mut ramp = [0u8; 16];
        for (i, v) in ramp.iter_mut().enumerate() {
            *v = (i * 17) as u8;
        }
        let b = encode_bc4_block(&ramp);
        assert!(b[0] > b[1]);
    }

    #[test]
    fn box_filter_handles_odd_sizes() {
        let (m, w, h) = downsample(&[0.0, 1.0, 0.5, 0.0, 1.0, 0.5], 3, 2);
        assert_eq!((w, h), (1, 1));
        assert_eq!(m, vec![0.5]);
    }
}
