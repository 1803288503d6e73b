//! Test images generated in memory: nothing is read from outside the test's temporary dirs.

pub use aomap_testkit::{entries, put};

use std::io::Cursor;

use image::{ImageBuffer, ImageFormat, Luma, LumaA, Pixel, PixelWithColorType, Rgb, Rgba};

/// Odd sizes catch stride mistakes.
pub const W: u32 = 17;
pub const H: u32 = 13;

/// Interleaved RGB8 texels with every channel different and no grey texel.
pub fn rgb8_data() -> Vec<u8> {
    (0..W * H)
        .flat_map(|i| {
            let (x, y) = (i % W, i / W);
            [
                (x * 15 + y * 3) as u8,
                (255 - y * 19 - x) as u8,
                (128 + x * 7 + y * 5) as u8,
            ]
        })
        .collect()
}

/// Interleaved RGB16 texels using the full 16-bit range.
pub fn rgb16_data() -> Vec<u16> {
    (0..W * H)
        .flat_map(|i| {
            let (x, y) = (i % W, i / W);
            [
                (x * 3851 + y * 17) as u16,
                (65535 - y * 5003 - x * 3) as u16,
                (32768 + x * 1021 + y * 999) as u16,
            ]
        })
        .collect()
}

/// A smooth map (JPEG-friendly): a gentle bump.
pub fn smooth_rgb8_data() -> Vec<u8> {
    (0..W * H)
        .flat_map(|i| {
            let (x, y) = ((i % W) as f32, (i / W) as f32);
            let nx = ((x - 8.0) / 20.0).clamp(-1.0, 1.0);
            let ny = ((6.0 - y) / 20.0).clamp(-1.0, 1.0);
            let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
            [nx, ny, nz].map(|n| ((n + 1.0) * 0.5 * 255.0).round() as u8)
        })
        .collect()
}

/// Signed float normals in [-1, 1] (some negative), three channels.
pub fn signed_f32_data() -> Vec<f32> {
    (0..W * H)
        .flat_map(|i| {
            let (x, y) = (i % W, i / W);
            let nx = x as f32 / (W - 1) as f32 * 1.6 - 0.8;
            let ny = 0.7 - y as f32 / (H - 1) as f32 * 1.3;
            let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
            [nx, ny, nz]
        })
        .collect()
}

/// Encoded float normals in [0, 1].
pub fn unit_f32_data() -> Vec<f32> {
    signed_f32_data()
        .into_iter()
        .map(|n| (n + 1.0) * 0.5)
        .collect()
}

/// Encodes an image buffer with the `image` crate.
pub fn encode<P>(buf: &ImageBuffer<P, Vec<P::Subpixel>>, format: ImageFormat) -> Vec<u8>
where
    P: Pixel + PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
{
    let mut out = Cursor::new(Vec::new());
    buf.write_to(&mut out, format).expect("encode test image");
    out.into_inner()
}

pub fn rgb8_image(data: Vec<u8>) -> ImageBuffer<Rgb<u8>, Vec<u8>> {
    ImageBuffer::from_raw(W, H, data).unwrap()
}

pub fn rgb16_image(data: Vec<u16>) -> ImageBuffer<Rgb<u16>, Vec<u16>> {
    ImageBuffer::from_raw(W, H, data).unwrap()
}

pub fn rgba8_image(rgb: &[u8]) -> ImageBuffer<Rgba<u8>, Vec<u8>> {
    let data = rgb
        .chunks_exact(3)
        .enumerate()
        .flat_map(|(i, p)| [p[0], p[1], p[2], (i * 7) as u8])
        .collect();
    ImageBuffer::from_raw(W, H, data).unwrap()
}

pub fn la8_image(data: Vec<u8>) -> ImageBuffer<LumaA<u8>, Vec<u8>> {
    ImageBuffer::from_raw(W, H, data).unwrap()
}

pub fn l8_image() -> ImageBuffer<Luma<u8>, Vec<u8>> {
    ImageBuffer::from_fn(W, H, |x, y| Luma([(x * 9 + y * 4) as u8]))
}

/// An OpenEXR file with the given `f32` channels (names must be in alphabetical order),
/// `data` interleaved in the same order, written with the `exr` crate.
pub fn exr_bytes(names: &[&str], data: &[f32]) -> Vec<u8> {
    use exr::prelude::*;
    let c = names.len();
    let (w, h) = (W as usize, H as usize);
    let channels: Vec<AnyChannel<FlatSamples>> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let samples: Vec<f32> = (0..w * h).map(|i| data[i * c + k]).collect();
            AnyChannel::new(*name, FlatSamples::F32(samples))
        })
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut out = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .expect("encode test EXR");
    out.into_inner()
}

/// Like [`exr_bytes`] but with half-float samples.
pub fn exr_f16_bytes(names: &[&str], data: &[f32]) -> Vec<u8> {
    use exr::prelude::*;
    let c = names.len();
    let (w, h) = (W as usize, H as usize);
    let channels: Vec<AnyChannel<FlatSamples>> = names
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let samples: Vec<f16> = (0..w * h).map(|i| f16::from_f32(data[i * c + k])).collect();
            AnyChannel::new(*name, FlatSamples::F16(samples))
        })
        .collect();
    let layer = Layer::new(
        (w, h),
        LayerAttributes::default(),
        Encoding::FAST_LOSSLESS,
        AnyChannels::sort(SmallVec::from_vec(channels)),
    );
    let mut out = Cursor::new(Vec::new());
    Image::from_layer(layer)
        .write()
        .to_buffered(&mut out)
        .expect("encode test EXR");
    out.into_inner()
}

/// CRC-32 (ISO-HDLC, as PNG chunks use).
pub fn crc32(data: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFFu32;
    for &b in data {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A PNG file of the given chunks (type and data) after the signature, each with its length
/// and CRC.
pub fn png_file(chunks: &[(&[u8; 4], &[u8])]) -> Vec<u8> {
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    for (kind, data) in chunks {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    }
    out
}

/// A PNG signature and an IHDR chunk (RGB8) claiming `width × height`, with a correct CRC,
/// followed by an empty IDAT and IEND: the header of a huge image with no pixel data.
pub fn png_header_only(width: u32, height: u32) -> Vec<u8> {
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]);
    png_file(&[(b"IHDR", &ihdr), (b"IDAT", &[]), (b"IEND", &[])])
}

/// A DDS file with a legacy header: `fourcc` (or zero), pixel-format flags, bit count, channel
/// masks and the surface bytes that follow.
pub fn dds_legacy(
    w: u32,
    h: u32,
    pf_flags: u32,
    fourcc: &[u8; 4],
    bit_count: u32,
    masks: [u32; 4],
    data: &[u8],
) -> Vec<u8> {
    let mut hd = [0u32; 31];
    hd[0] = 124;
    hd[1] = 0x1 | 0x2 | 0x4 | 0x1000;
    hd[2] = h;
    hd[3] = w;
    hd[6] = 1;
    hd[18] = 32;
    hd[19] = pf_flags;
    hd[20] = u32::from_le_bytes(*fourcc);
    hd[21] = bit_count;
    hd[22..26].copy_from_slice(&masks);
    hd[26] = 0x1000;
    let mut out = b"DDS ".to_vec();
    out.extend(hd.iter().flat_map(|v| v.to_le_bytes()));
    out.extend_from_slice(data);
    out
}

/// A DDS file with a DX10 header of DXGI format `dxgi`, then `data`.
pub fn dds_dx10(w: u32, h: u32, dxgi: u32, data: &[u8]) -> Vec<u8> {
    let mut out = dds_legacy(w, h, 0x4, b"DX10", 0, [0; 4], &[]);
    for v in [dxgi, 3, 0, 1, 0] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(data);
    out
}

/// Deterministic pseudo-random bytes (xorshift), for block data.
pub fn noise_bytes(n: usize, seed: u64) -> Vec<u8> {
    let mut s = seed | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 24) as u8
        })
        .collect()
}
