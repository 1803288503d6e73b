//! What the fuzz targets share: the decoding check, and the small rewrites that steer an input
//! to one format's decoder (its magic number in front, PNG chunk checksums made right, a TGA
//! header made plausible, a DDS header built from a few bytes).
//!
//! Every rewrite keeps inputs that are already of the format unchanged, so seed files of the
//! format are used as they are, and it only produces inputs a user could send: whatever it
//! writes, the sniffer of `aomap_io` still has to recognise.

use std::path::Path;

use aomap_io::ReadOptions;

/// A budget small enough that a header claiming more is refused before allocation.
pub const MAX_PIXELS: u64 = 1 << 20;

/// Decodes `data` as a normal map (`aomap_io::decode_packed_normals`) and as a height map
/// (`aomap_io::decode_grey_map`) under [`MAX_PIXELS`]: no panic, a decoded map within the
/// budget, finite normals.
pub fn check_decode(data: &[u8]) {
    let opts = ReadOptions {
        max_pixels: MAX_PIXELS,
        ..Default::default()
    };
    if let Ok(map) = aomap_io::decode_packed_normals(data, Path::new("fuzz"), &opts) {
        assert!((map.width() * map.height()) as u64 <= MAX_PIXELS);
        let planes = map.to_normal_map();
        assert!(planes
            .x()
            .iter()
            .chain(planes.y())
            .chain(planes.z())
            .all(|v| v.is_finite()));
    }
    if let Ok(map) = aomap_io::decode_grey_map(data, Path::new("fuzz"), &opts) {
        assert!((map.width() * map.height()) as u64 <= MAX_PIXELS);
    }
}

/// `data` with `magic` in front, unless it starts with one of `known` already.
pub fn with_magic(data: &[u8], magic: &[u8], known: &[&[u8]]) -> Vec<u8> {
    if known.iter().any(|m| data.starts_with(m)) {
        return data.to_vec();
    }
    let mut out = Vec::with_capacity(magic.len() + data.len());
    out.extend_from_slice(magic);
    out.extend_from_slice(data);
    out
}

const PNG_SIGNATURE: &[u8] = b"\x89PNG\r\n\x1a\n";

/// A PNG file: the signature in front when missing, and every complete chunk's CRC rewritten
/// to match its type and data (the decoder refuses a wrong CRC before it looks at the data).
pub fn png(data: &[u8]) -> Vec<u8> {
    let mut out = with_magic(data, PNG_SIGNATURE, &[PNG_SIGNATURE]);
    let mut at = PNG_SIGNATURE.len();
    while at + 8 <= out.len() {
        let len = u32::from_be_bytes([out[at], out[at + 1], out[at + 2], out[at + 3]]) as usize;
        let Some(end) = (at + 8).checked_add(len).filter(|&e| e + 4 <= out.len()) else {
            break;
        };
        let crc = crc32(&out[at + 4..end]);
        out[end..end + 4].copy_from_slice(&crc.to_be_bytes());
        at = end + 4;
    }
    out
}

/// The CRC-32 of PNG (and zlib): polynomial 0xEDB88320, bit by bit.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

/// A JPEG file: start-of-image and the first marker's `FF` in front when missing.
pub fn jpeg(data: &[u8]) -> Vec<u8> {
    with_magic(data, b"\xff\xd8\xff", &[b"\xff\xd8\xff"])
}

/// A TIFF file: a little-endian header in front unless there is one of either byte order.
pub fn tiff(data: &[u8]) -> Vec<u8> {
    with_magic(data, b"II*\0", &[b"II*\0", b"MM\0*"])
}

/// A BMP file: `BM` in front when missing.
pub fn bmp(data: &[u8]) -> Vec<u8> {
    with_magic(data, b"BM", &[b"BM"])
}

/// An OpenEXR file: the magic number in front when missing.
pub fn exr(data: &[u8]) -> Vec<u8> {
    with_magic(data, b"v/1\x01", &[b"v/1\x01"])
}

/// A WebP file: `RIFF`, the size and `WEBP` in front unless they are there.
pub fn webp(data: &[u8]) -> Vec<u8> {
    if data.len() >= 12 && &data[..4] == b"RIFF" && &data[8..12] == b"WEBP" {
        return data.to_vec();
    }
    let mut out = Vec::with_capacity(12 + data.len());
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(4 + data.len() as u32).to_le_bytes());
    out.extend_from_slice(b"WEBP");
    out.extend_from_slice(data);
    out
}

/// A TGA file: TGA has no magic number, so the header fields the sniffer checks (colour-map
/// type, image type, colour-map entry size, dimensions, depth, descriptor) are each replaced by
/// a plausible value when they are not one already. Inputs shorter than the header stay as they
/// are.
pub fn tga(data: &[u8]) -> Vec<u8> {
    let mut h = data.to_vec();
    if h.len() < 18 {
        return h;
    }
    const TYPES: [u8; 6] = [1, 2, 3, 9, 10, 11];
    const ENTRY_BITS: [u8; 4] = [15, 16, 24, 32];
    const DEPTHS: [u8; 5] = [8, 15, 16, 24, 32];
    if !TYPES.contains(&h[2]) {
        h[2] = TYPES[h[2] as usize % TYPES.len()];
    }
    if h[1] > 1 || matches!(h[2], 1 | 9) {
        h[1] = 1;
    }
    if h[1] == 1 && !ENTRY_BITS.contains(&h[7]) {
        h[7] = ENTRY_BITS[h[7] as usize % ENTRY_BITS.len()];
    }
    for at in [12, 14] {
        if h[at] == 0 && h[at + 1] == 0 {
            h[at] = 1;
        }
    }
    if !DEPTHS.contains(&h[16]) {
        h[16] = DEPTHS[h[16] as usize % DEPTHS.len()];
    }
    h[17] &= 0x3F;
    h
}

/// The pixel formats [`dds`] writes headers for: a legacy FourCC, a DX10 DXGI format, or
/// uncompressed masks (bits per texel, R, G, B, A masks).
#[derive(Clone, Copy)]
enum DdsFormat {
    FourCc(&'static [u8; 4]),
    Dxgi(u32),
    Masks(u32, [u32; 4]),
}

const DDS_FORMATS: &[DdsFormat] = &[
    DdsFormat::FourCc(b"DXT1"),
    DdsFormat::FourCc(b"DXT3"),
    DdsFormat::FourCc(b"DXT5"),
    DdsFormat::FourCc(b"ATI2"),
    DdsFormat::FourCc(b"BC5U"),
    DdsFormat::FourCc(b"ATI1"),
    DdsFormat::Dxgi(71), // BC1_UNORM
    DdsFormat::Dxgi(74), // BC2_UNORM
    DdsFormat::Dxgi(77), // BC3_UNORM
    DdsFormat::Dxgi(80), // BC4_UNORM
    DdsFormat::Dxgi(83), // BC5_UNORM
    DdsFormat::Dxgi(95), // BC6H_UF16 (refused)
    DdsFormat::Dxgi(98), // BC7_UNORM
    DdsFormat::Dxgi(99), // BC7_UNORM_SRGB
    DdsFormat::Dxgi(28), // R8G8B8A8_UNORM
    DdsFormat::Dxgi(87), // B8G8R8A8_UNORM
    DdsFormat::Dxgi(88), // B8G8R8X8_UNORM
    DdsFormat::Dxgi(49), // R8G8_UNORM
    DdsFormat::Dxgi(61), // R8_UNORM
    DdsFormat::Masks(32, [0xFF_0000, 0xFF00, 0xFF, 0xFF00_0000]),
    DdsFormat::Masks(32, [0xFF, 0xFF00, 0xFF_0000, 0]),
    DdsFormat::Masks(24, [0xFF_0000, 0xFF00, 0xFF, 0]),
    DdsFormat::Masks(16, [0xFF, 0xFF00, 0, 0]),
];

/// A DDS file. An input that starts with `DDS ` is used as it is (the header parser's
/// territory); any other is a small surface: byte 0 picks the pixel format (every BC variant,
/// the uncompressed ones and a few refused ones), bytes 1 and 2 the width and height (1 to 64),
/// bit 0 of byte 3 sets the DXT5nm flag, and the rest is the surface data.
pub fn dds(data: &[u8]) -> Vec<u8> {
    if data.starts_with(b"DDS ") || data.len() < 4 {
        return with_magic(data, b"DDS ", &[b"DDS "]);
    }
    let format = DDS_FORMATS[data[0] as usize % DDS_FORMATS.len()];
    let width = 1 + (data[1] % 64) as u32;
    let height = 1 + (data[2] % 64) as u32;
    let normal_flag = data[3] & 1 != 0;
    let mut head = vec![0u8; 128];
    let put = |h: &mut [u8], at: usize, v: u32| h[at..at + 4].copy_from_slice(&v.to_le_bytes());
    head[..4].copy_from_slice(b"DDS ");
    put(&mut head, 4, 124);
    put(&mut head, 8, 0x1007); // CAPS | HEIGHT | WIDTH | PIXELFORMAT
    put(&mut head, 12, height);
    put(&mut head, 16, width);
    put(&mut head, 76, 32);
    let normal = if normal_flag { 0x8000_0000 } else { 0 };
    let mut dx10 = None;
    match format {
        DdsFormat::FourCc(code) => {
            put(&mut head, 80, 0x4 | normal);
            head[84..88].copy_from_slice(code);
        }
        DdsFormat::Dxgi(dxgi) => {
            put(&mut head, 80, 0x4 | normal);
            head[84..88].copy_from_slice(b"DX10");
            dx10 = Some(dxgi);
        }
        DdsFormat::Masks(bits, masks) => {
            let alpha = if masks[3] != 0 { 0x1 } else { 0 };
            put(&mut head, 80, 0x40 | alpha | normal);
            put(&mut head, 88, bits);
            for (k, m) in masks.iter().enumerate() {
                put(&mut head, 92 + 4 * k, *m);
            }
        }
    }
    put(&mut head, 108, 0x1000); // TEXTURE
    if let Some(dxgi) = dx10 {
        let mut ext = [0u8; 20];
        ext[..4].copy_from_slice(&dxgi.to_le_bytes());
        ext[4..8].copy_from_slice(&3u32.to_le_bytes()); // TEXTURE2D
        ext[12..16].copy_from_slice(&1u32.to_le_bytes()); // one array element
        head.extend_from_slice(&ext);
    }
    head.extend_from_slice(&data[4..]);
    head
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc_of_iend() {
        assert_eq!(crc32(b"IEND"), 0xAE42_6082);
    }

    #[test]
    fn files_of_the_format_are_kept() {
        let t = b"II*\0\x08\0\0\0";
        assert_eq!(tiff(t), t);
        assert_eq!(&tiff(b"xyz")[..4], b"II*\0");
        let w = b"RIFF\x10\0\0\0WEBPVP8L";
        assert_eq!(webp(w), w);
    }

    #[test]
    fn tga_headers_become_plausible() {
        let h = tga(&[0xFF; 18]);
        assert_eq!((h[1], h[2], h[7], h[16], h[17]), (1, 9, 32, 8, 0x3F));
    }
}
