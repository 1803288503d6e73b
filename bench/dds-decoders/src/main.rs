//! Decode-speed comparison of `texture2ddecoder` (what `aomap-io` uses) and `image_dds`
//! for the BCn formats aomap reads from DDS files.
//!
//! Run from the repository root (the crate is standalone, not a workspace member):
//!
//! ```text
//! CARGO_TARGET_DIR=/work/dds-target cargo run --release \
//!     --manifest-path bench/dds-decoders/Cargo.toml
//! ```
//!
//! An optional first argument sets the number of timed runs per decoder (default 7).
//!
//! What it does:
//! 1. Generates a deterministic 2048×2048 RGBA8 normal-map-like image: a smooth height field
//!    made of sines plus a little hash noise, turned into tangent-space normals encoded in
//!    [0, 255] (RGB), with the height itself in alpha so the BC3/BC7 alpha paths do real work.
//! 2. Encodes it to BC1, BC3, BC5 and BC7 with `image_dds` (Intel ISPC texture compressor,
//!    `Quality::Fast`). Encoding is not timed.
//! 3. Times decoding of mip 0 to a fresh RGBA8 buffer with
//!    (a) `texture2ddecoder`, block by block with the B,G,R,A → R,G,B,A swizzle, exactly as
//!    `crates/aomap-io/src/formats/dds.rs` does it, and
//!    (b) `image_dds::Surface::decode_rgba8`,
//!    plus a copy of the same number of bytes into a fresh buffer as the memory baseline.
//!    Each is run N times interleaved in the same process; the median is reported.
//! 4. Checks that both decoders agree: the maximum absolute difference per channel over the
//!    whole image.
//!
//! Output: a markdown table on stdout.

use std::hint::black_box;
use std::time::Instant;

use image_dds::{ImageFormat, Mipmaps, Quality, Surface, SurfaceRgba8};

const SIZE: usize = 2048;

/// A small integer hash (deterministic, platform independent) mapped to [-1, 1].
fn hash_noise(x: u32, y: u32) -> f32 {
    let mut h = x.wrapping_mul(0x9E37_79B1) ^ y.wrapping_mul(0x85EB_CA77);
    h ^= h >> 15;
    h = h.wrapping_mul(0x2C1B_3C6D);
    h ^= h >> 12;
    h = h.wrapping_mul(0x297A_2D39);
    h ^= h >> 15;
    (h as f32 / u32::MAX as f32) * 2.0 - 1.0
}

/// Smooth height field in roughly [-1, 1].
fn height(x: f32, y: f32) -> f32 {
    let tau = std::f32::consts::TAU;
    let u = x / SIZE as f32;
    let v = y / SIZE as f32;
    0.5 * (tau * 3.0 * u).sin() * (tau * 2.0 * v).cos()
        + 0.3 * (tau * (7.0 * u + 5.0 * v)).sin()
        + 0.2 * (tau * 17.0 * u).cos() * (tau * 13.0 * v).sin()
}

/// Deterministic synthetic normal map, RGBA8, row-major.
fn synth_normal_map() -> Vec<u8> {
    let mut out = vec![0u8; SIZE * SIZE * 4];
    let strength = 40.0; // scales the slopes so normals tilt noticeably
    let to_u8 = |c: f32| ((c * 0.5 + 0.5) * 255.0).round().clamp(0.0, 255.0) as u8;
    for y in 0..SIZE {
        for x in 0..SIZE {
            let (fx, fy) = (x as f32, y as f32);
            let noise = 0.02 * hash_noise(x as u32, y as u32);
            let dx = (height(fx + 1.0, fy) - height(fx - 1.0, fy)) * 0.5 * strength + noise;
            let dy = (height(fx, fy + 1.0) - height(fx, fy - 1.0)) * 0.5 * strength
                - 0.02 * hash_noise(y as u32, x as u32);
            let (nx, ny, nz) = (-dx, -dy, 1.0f32);
            let len = (nx * nx + ny * ny + nz * nz).sqrt();
            let o = (y * SIZE + x) * 4;
            out[o] = to_u8(nx / len);
            out[o + 1] = to_u8(ny / len);
            out[o + 2] = to_u8(nz / len);
            out[o + 3] = to_u8(height(fx, fy).clamp(-1.0, 1.0));
        }
    }
    out
}

/// A `texture2ddecoder` block decoder: one block in, 16 packed B,G,R,A texels out.
type BlockDecoder = fn(&[u8], &mut [u32]);

/// Decoding as `aomap-io` does it: per block with `texture2ddecoder`, swizzled to RGBA8.
fn decode_t2d(data: &[u8], w: usize, h: usize, format: ImageFormat) -> Vec<u8> {
    let (decode, block_bytes): (BlockDecoder, usize) = match format {
        ImageFormat::BC1RgbaUnorm => (texture2ddecoder::decode_bc1_block, 8),
        ImageFormat::BC3RgbaUnorm => (texture2ddecoder::decode_bc3_block, 16),
        ImageFormat::BC5RgUnorm => (texture2ddecoder::decode_bc5_block, 16),
        ImageFormat::BC7RgbaUnorm => (texture2ddecoder::decode_bc7_block, 16),
        other => panic!("unsupported format {other:?}"),
    };
    let (bw, bh) = (w.div_ceil(4), h.div_ceil(4));
    let mut rgba = vec![0u8; w * h * 4];
    let mut texels = [0u32; 16];
    for by in 0..bh {
        for bx in 0..bw {
            let at = (by * bw + bx) * block_bytes;
            texels.fill(0xFF00_0000);
            decode(&data[at..at + block_bytes], &mut texels);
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
    rgba
}

fn decode_image_dds(data: &[u8], w: usize, h: usize, format: ImageFormat) -> Vec<u8> {
    let surface = Surface {
        width: w as u32,
        height: h as u32,
        depth: 1,
        layers: 1,
        mipmaps: 1,
        image_format: format,
        data,
    };
    surface.decode_rgba8().expect("image_dds decode").data
}

fn median_ms(mut samples: Vec<f64>) -> f64 {
    samples.sort_by(|a, b| a.partial_cmp(b).unwrap());
    samples[samples.len() / 2]
}

fn max_abs_diff(a: &[u8], b: &[u8]) -> [u8; 4] {
    assert_eq!(a.len(), b.len());
    let mut m = [0u8; 4];
    for (pa, pb) in a.chunks_exact(4).zip(b.chunks_exact(4)) {
        for c in 0..4 {
            m[c] = m[c].max(pa[c].abs_diff(pb[c]));
        }
    }
    m
}

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .map(|s| s.parse().expect("runs must be a number"))
        .unwrap_or(7);

    let t = Instant::now();
    let rgba = synth_normal_map();
    eprintln!(
        "synthesised {SIZE}x{SIZE} in {:.0} ms",
        t.elapsed().as_secs_f64() * 1e3
    );
    let source = SurfaceRgba8 {
        width: SIZE as u32,
        height: SIZE as u32,
        depth: 1,
        layers: 1,
        mipmaps: 1,
        data: &rgba[..],
    };

    let formats = [
        ("BC1", ImageFormat::BC1RgbaUnorm),
        ("BC3", ImageFormat::BC3RgbaUnorm),
        ("BC5", ImageFormat::BC5RgUnorm),
        ("BC7", ImageFormat::BC7RgbaUnorm),
    ];

    println!(
        "Decode of mip 0, {SIZE}x{SIZE} to RGBA8 ({} MiB), median of {runs} runs",
        (SIZE * SIZE * 4) >> 20
    );
    println!();
    println!("| format | texture2ddecoder ms | image_dds ms | memcpy ms | image_dds / texture2ddecoder | max abs diff (R,G,B,A) |");
    println!("|---|---:|---:|---:|---:|---|");

    for (name, format) in formats {
        let t = Instant::now();
        let encoded = source
            .encode(format, Quality::Fast, Mipmaps::Disabled)
            .expect("encode");
        eprintln!(
            "encoded {name}: {} bytes in {:.0} ms",
            encoded.data.len(),
            t.elapsed().as_secs_f64() * 1e3
        );
        let data = &encoded.data[..];

        // Correctness first (also warms caches and the allocator).
        let a = decode_t2d(data, SIZE, SIZE, format);
        let b = decode_image_dds(data, SIZE, SIZE, format);
        let diff = max_abs_diff(&a, &b);
        let bytes = a.len();
        let src = a.clone();

        let (mut ta, mut tb, mut tm) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..runs {
            let t = Instant::now();
            black_box(decode_t2d(black_box(data), SIZE, SIZE, format));
            ta.push(t.elapsed().as_secs_f64() * 1e3);

            let t = Instant::now();
            black_box(decode_image_dds(black_box(data), SIZE, SIZE, format));
            tb.push(t.elapsed().as_secs_f64() * 1e3);

            // Same byte count copied into a freshly allocated buffer, like the decoders' output.
            let t = Instant::now();
            let mut dst = Vec::<u8>::with_capacity(bytes);
            dst.extend_from_slice(black_box(&src));
            black_box(dst);
            tm.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let (ma, mb, mm) = (median_ms(ta), median_ms(tb), median_ms(tm));
        println!(
            "| {name} | {ma:.1} | {mb:.1} | {mm:.1} | {:.2} | {},{},{},{} |",
            mb / ma,
            diff[0],
            diff[1],
            diff[2],
            diff[3]
        );
    }
}
