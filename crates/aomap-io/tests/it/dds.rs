//! DDS input and output: every supported surface type decodes to the texels an independent
//! decode of the same blocks gives, and the AO computed from the DDS equals the AO computed from
//! those texels stored uncompressed; DDS AO outputs decode back within a small error.

use std::path::Path;

use crate::common::*;
use aomap::differential::{differential_ao, DifferentialParams};
use aomap::{Convention, PackedData, PackedNormals, ScalarMap};
use aomap_io::{
    decode_packed_normals, encode_bc4_block, encode_scalar_map, BitDepth, DdsFormat, IoError,
    IoErrorKind, OutputFormat, ReadOptions, WriteOptions,
};

fn read(bytes: &[u8]) -> Result<PackedNormals, IoError> {
    decode_packed_normals(bytes, Path::new("t.dds"), &ReadOptions::default())
}

/// Decodes blocks with texture2ddecoder's per-block functions into RGBA8 rows.
fn reference_rgba(
    data: &[u8],
    w: usize,
    h: usize,
    block_bytes: usize,
    f: fn(&[u8], &mut [u32]),
) -> Vec<[u8; 4]> {
    let mut out = vec![[0u8; 4]; w * h];
    let bw = w.div_ceil(4);
    for (i, block) in data.chunks_exact(block_bytes).enumerate() {
        let (bx, by) = (i % bw, i / bw);
        let mut texels = [0xFF00_0000u32; 16];
        f(block, &mut texels);
        for (t, v) in texels.iter().enumerate() {
            let (x, y) = (bx * 4 + t % 4, by * 4 + t / 4);
            if x < w && y < h {
                let [b, g, r, a] = v.to_le_bytes();
                out[y * w + x] = [r, g, b, a];
            }
        }
    }
    out
}

/// The AO of a DDS equals the AO of `expected` (interleaved 8-bit, `channels` per texel).
fn assert_same_ao(dds: &PackedNormals, expected: Vec<u8>, channels: usize) {
    let plain = PackedNormals::new(
        dds.width(),
        dds.height(),
        channels,
        PackedData::U8(expected.clone()),
        Convention::OpenGl,
    )
    .unwrap();
    assert_eq!(dds.channels(), channels);
    assert_eq!(dds.data(), &PackedData::U8(expected));
    let params = DifferentialParams {
        strength: 3.0,
        ..DifferentialParams::default()
    };
    assert_eq!(
        differential_ao(dds, &params).unwrap(),
        differential_ao(&plain, &params).unwrap()
    );
}

fn blocks(w: usize, h: usize, bytes: usize) -> usize {
    w.div_ceil(4) * h.div_ceil(4) * bytes
}

#[test]
fn bc1_hand_built_blocks_decode_to_their_endpoints() {
    // One 4×4 block: colour 0 = pure 565 (31, 32, 16), colour 1 = (0, 63, 31), c0 > c1, and
    // texels alternating between them.
    let c0: u16 = (31 << 11) | (32 << 5) | 16;
    let c1: u16 = 63 << 5 | 31;
    let mut block = c0.to_le_bytes().to_vec();
    block.extend_from_slice(&c1.to_le_bytes());
    block.extend_from_slice(&0x4444_4444u32.to_le_bytes()); // indices 0,1,0,1...
    let p = read(&dds_legacy(4, 4, 0x4, b"DXT1", 0, [0; 4], &block)).unwrap();
    let e0 = [255u8, 130, 132];
    let e1 = [0u8, 255, 255];
    let expected: Vec<u8> = (0..16)
        .flat_map(|i| if i % 2 == 0 { e0 } else { e1 })
        .collect();
    assert_same_ao(&p, expected, 3);
}

#[test]
fn bc1_bc3_bc7_match_an_independent_decode() {
    let (w, h) = (W as usize, H as usize);
    type Case = (&'static str, usize, fn(&[u8], &mut [u32]));
    let cases: [Case; 4] = [
        ("bc1", 8, texture2ddecoder::decode_bc1_block),
        ("bc2", 16, texture2ddecoder::decode_bc2_block),
        ("bc3", 16, texture2ddecoder::decode_bc3_block),
        ("bc7", 16, texture2ddecoder::decode_bc7_block),
    ];
    for (seed, (name, bytes, f)) in cases.into_iter().enumerate() {
        let data = noise_bytes(blocks(w, h, bytes), seed as u64 + 7);
        let file = match name {
            "bc1" => dds_legacy(W, H, 0x4, b"DXT1", 0, [0; 4], &data),
            "bc2" => dds_dx10(W, H, 74, &data),
            "bc3" => dds_legacy(W, H, 0x4, b"DXT5", 0, [0; 4], &data),
            _ => dds_dx10(W, H, 98, &data),
        };
        let rgba = reference_rgba(&data, w, h, bytes, f);
        let expected: Vec<u8> = rgba.iter().flat_map(|p| [p[0], p[1], p[2]]).collect();
        let p = read(&file).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_same_ao(&p, expected, 3);
        // The sRGB and DX10 forms read the same.
        if name == "bc7" {
            assert_eq!(read(&dds_dx10(W, H, 99, &data)).unwrap(), p);
        }
    }
}

#[test]
fn bc5_is_two_channels_with_z_reconstructed() {
    let (w, h) = (W as usize, H as usize);
    let data = noise_bytes(blocks(w, h, 16), 99);
    let rgba = reference_rgba(&data, w, h, 16, texture2ddecoder::decode_bc5_block);
    let expected: Vec<u8> = rgba.iter().flat_map(|p| [p[0], p[1]]).collect();
    for file in [
        dds_legacy(W, H, 0x4, b"ATI2", 0, [0; 4], &data),
        dds_legacy(W, H, 0x4, b"BC5U", 0, [0; 4], &data),
        dds_dx10(W, H, 83, &data),
    ] {
        let p = read(&file).unwrap();
        assert_same_ao(&p, expected.clone(), 2);
        let n = p.to_normal_map();
        let [x, y, z] = n.get(3, 2);
        assert!((x * x + y * y + z * z - 1.0).abs() < 1e-4 || x * x + y * y >= 1.0);
    }
}

/// BC3 blocks whose colour part is constant (red 255, blue 0) and whose alpha varies.
fn dxt5nm_blocks(w: usize, h: usize) -> Vec<u8> {
    let noise = noise_bytes(blocks(w, h, 16), 5);
    let mut out = Vec::new();
    for b in noise.chunks_exact(16) {
        out.extend_from_slice(&b[..8]); // alpha: random BC4-style block
        let c: u16 = (31 << 11) | ((b[9] as u16 & 63) << 5); // R = 31, G varies, B = 0
        out.extend_from_slice(&c.to_le_bytes());
        out.extend_from_slice(&c.to_le_bytes());
        out.extend_from_slice(&[0; 4]);
    }
    out
}

#[test]
fn dxt5nm_is_detected_by_content_and_by_flag() {
    let (w, h) = (W as usize, H as usize);
    let data = dxt5nm_blocks(w, h);
    let rgba = reference_rgba(&data, w, h, 16, texture2ddecoder::decode_bc3_block);
    let expected: Vec<u8> = rgba.iter().flat_map(|p| [p[3], p[1]]).collect();
    let p = read(&dds_legacy(W, H, 0x4, b"DXT5", 0, [0; 4], &data)).unwrap();
    assert_same_ao(&p, expected.clone(), 2);
    // A varying red channel is not DXT5nm by content...
    let plain = noise_bytes(blocks(w, h, 16), 6);
    assert_eq!(
        read(&dds_legacy(W, H, 0x4, b"DXT5", 0, [0; 4], &plain))
            .unwrap()
            .channels(),
        3
    );
    // ...but is when the header says so (NVIDIA's normal flag or a swizzle code).
    let rgba = reference_rgba(&plain, w, h, 16, texture2ddecoder::decode_bc3_block);
    let expected: Vec<u8> = rgba.iter().flat_map(|p| [p[3], p[1]]).collect();
    let flagged = read(&dds_legacy(W, H, 0x8000_0004, b"DXT5", 0, [0; 4], &plain)).unwrap();
    assert_same_ao(&flagged, expected.clone(), 2);
    let swizzle = u32::from_le_bytes(*b"xGxR");
    let coded = read(&dds_legacy(W, H, 0x4, b"DXT5", swizzle, [0; 4], &plain)).unwrap();
    assert_same_ao(&coded, expected, 2);
}

#[test]
fn uncompressed_layouts() {
    let rgb = rgb8_data();
    let n = (W * H) as usize;
    // BGRA8 legacy masks.
    let bgra: Vec<u8> = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0], 200])
        .collect();
    let masks = [0xFF_0000, 0xFF00, 0xFF, 0xFF00_0000];
    let p = read(&dds_legacy(W, H, 0x41, &[0; 4], 32, masks, &bgra)).unwrap();
    assert_same_ao(&p, rgb.clone(), 3);
    // RGBA8 through DX10, and BGRA8 through DX10.
    let rgba: Vec<u8> = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 9])
        .collect();
    assert_same_ao(&read(&dds_dx10(W, H, 28, &rgba)).unwrap(), rgb.clone(), 3);
    assert_same_ao(&read(&dds_dx10(W, H, 87, &bgra)).unwrap(), rgb.clone(), 3);
    // 24-bit RGB (R in the low byte).
    let p = read(&dds_legacy(
        W,
        H,
        0x40,
        &[0; 4],
        24,
        [0xFF, 0xFF00, 0xFF_0000, 0],
        &rgb,
    ))
    .unwrap();
    assert_same_ao(&p, rgb.clone(), 3);
    // RG8: two channels.
    let rg: Vec<u8> = rgb.chunks_exact(3).flat_map(|p| [p[0], p[1]]).collect();
    let p = read(&dds_legacy(
        W,
        H,
        0x40,
        &[0; 4],
        16,
        [0xFF, 0xFF00, 0, 0],
        &rg,
    ))
    .unwrap();
    assert_same_ao(&p, rg, 2);
    assert_eq!(n, p.width() * p.height());
}

#[test]
fn mips_and_arrays_use_the_first_surface() {
    let rgb = rgb8_data();
    let rgba: Vec<u8> = rgb
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1], p[2], 255])
        .collect();
    let mut file = dds_dx10(W, H, 28, &rgba);
    // Mip count 5 and an array of 3: trailing data that must be ignored.
    file[28..32].copy_from_slice(&5u32.to_le_bytes());
    file[128 + 12..128 + 16].copy_from_slice(&3u32.to_le_bytes());
    file.extend(noise_bytes(rgba.len() * 3, 1));
    assert_same_ao(&read(&file).unwrap(), rgb, 3);
}

#[test]
fn one_channel_and_unknown_formats_are_refused() {
    let data = noise_bytes(1024, 3);
    for file in [
        dds_legacy(8, 8, 0x4, b"ATI1", 0, [0; 4], &data),
        dds_dx10(8, 8, 80, &data),
        dds_dx10(8, 8, 61, &data),
        dds_legacy(8, 8, 0x2_0000, &[0; 4], 8, [0xFF, 0, 0, 0], &data),
    ] {
        assert!(
            matches!(
                read(&file).map_err(IoError::into_kind),
                Err(IoErrorKind::SingleChannel)
            ),
            "{:?}",
            read(&file)
        );
    }
    for file in [
        dds_dx10(8, 8, 95, &data), // BC6H
        dds_legacy(8, 8, 0x4, b"ABCD", 0, [0; 4], &data),
    ] {
        let e = read(&file).unwrap_err();
        assert!(
            matches!(e.kind(), IoErrorKind::UnsupportedFormat(_)),
            "{e:?}"
        );
        assert!(e.to_string().contains("DDS"), "{e}");
    }
}

#[test]
fn header_dimensions_are_checked_before_allocation() {
    let file = dds_legacy(1 << 20, 1 << 20, 0x4, b"DXT1", 0, [0; 4], &[0; 64]);
    let opts = ReadOptions {
        max_pixels: 1 << 20,
        ..ReadOptions::default()
    };
    let e = decode_packed_normals(&file, Path::new("big.dds"), &opts).unwrap_err();
    assert!(
        matches!(e.kind(), IoErrorKind::TooManyPixels { .. }),
        "{e:?}"
    );
    let e = read(&dds_legacy(
        u32::MAX,
        u32::MAX,
        0x4,
        b"DXT1",
        0,
        [0; 4],
        &[],
    ))
    .unwrap_err();
    assert!(
        matches!(e.kind(), IoErrorKind::TooManyPixels { .. }),
        "{e:?}"
    );
}

#[test]
fn every_truncation_is_an_error() {
    let data = noise_bytes(blocks(8, 8, 16), 4);
    let file = dds_dx10(8, 8, 98, &data);
    for cut in 0..file.len() {
        assert!(read(&file[..cut]).is_err(), "cut at {cut}");
    }
    assert!(read(&file).is_ok());
}

// ---------------------------------------------------------------------------------------------
// Output

fn ramp(w: usize, h: usize) -> ScalarMap {
    let data = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            0.5 + 0.5 * (x * 0.37).sin() * (y * 0.21).cos()
        })
        .collect();
    ScalarMap::from_vec(w, h, data).unwrap()
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().unwrap())
}

/// Decodes mip 0 of a BC4 DDS with texture2ddecoder.
fn decode_bc4_level0(file: &[u8], w: usize, h: usize) -> Vec<u8> {
    let data = &file[148..148 + blocks(w, h, 8)];
    reference_rgba(data, w, h, 8, texture2ddecoder::decode_bc4_block)
        .iter()
        .map(|p| p[0])
        .collect()
}

#[test]
fn bc4_output_decodes_within_a_small_error_and_has_mips() {
    let (w, h) = (37, 21);
    let map = ramp(w, h);
    let file = encode_scalar_map(&map, OutputFormat::Dds, &WriteOptions::default()).unwrap();
    assert_eq!(&file[..4], b"DDS ");
    assert_eq!(u32_at(&file, 84), u32::from_le_bytes(*b"DX10"));
    assert_eq!(u32_at(&file, 128), 80, "BC4_UNORM");
    assert_eq!((u32_at(&file, 16), u32_at(&file, 12)), (37, 21));
    let mips = u32_at(&file, 28);
    assert_eq!(mips, 6); // 37 → 18 → 9 → 4 → 2 → 1
    let mut total = 0;
    let (mut lw, mut lh) = (w, h);
    for _ in 0..mips {
        total += blocks(lw, lh, 8);
        (lw, lh) = ((lw / 2).max(1), (lh / 2).max(1));
    }
    assert_eq!(file.len(), 148 + total);
    let decoded = decode_bc4_level0(&file, w, h);
    let mut max_err = 0.0f32;
    let mut sum = 0.0f32;
    for (d, v) in decoded.iter().zip(map.data()) {
        let e = (*d as f32 / 255.0 - v).abs();
        max_err = max_err.max(e);
        sum += e;
    }
    // BC4's palette steps are 1/7 of a block's range; this map's blocks span up to ~0.5.
    let mean = sum / (w * h) as f32;
    assert!(max_err < 10.0 / 255.0, "max error {max_err}");
    assert!(mean < 3.5 / 255.0, "mean error {mean}");
    eprintln!(
        "BC4 error: max {:.2}/255, mean {:.2}/255",
        max_err * 255.0,
        mean * 255.0
    );
}

#[test]
fn bc4_blocks_are_near_optimal() {
    for seed in 0..200u64 {
        let texels: [u8; 16] = noise_bytes(16, seed).try_into().unwrap();
        let block = encode_bc4_block(&texels);
        let mut out = [0u32; 16];
        texture2ddecoder::decode_bc4_block(&block, &mut out);
        let (lo, hi) = (*texels.iter().min().unwrap(), *texels.iter().max().unwrap());
        let bound = (hi - lo) as f32 / 14.0 + 1.0;
        for (o, t) in out.iter().zip(texels) {
            let d = o.to_le_bytes()[2];
            assert!(((d as f32) - t as f32).abs() <= bound, "seed {seed}");
        }
    }
}

#[test]
fn uncompressed_outputs_hold_the_quantised_values() {
    let (w, h) = (9, 5);
    let map = ramp(w, h);
    let r8 = encode_scalar_map(
        &map,
        OutputFormat::Dds,
        &WriteOptions {
            dds: Some(DdsFormat::R8),
            ..WriteOptions::default()
        },
    )
    .unwrap();
    assert_eq!(u32_at(&r8, 128), 61);
    assert_eq!(&r8[148..148 + w * h], map.to_u8().as_slice());
    // --bits 16 picks R16.
    let r16 = encode_scalar_map(
        &map,
        OutputFormat::Dds,
        &WriteOptions {
            bits: BitDepth::Sixteen,
            ..WriteOptions::default()
        },
    )
    .unwrap();
    assert_eq!(u32_at(&r16, 128), 56);
    let level0: Vec<u16> = r16[148..148 + w * h * 2]
        .chunks_exact(2)
        .map(|b| u16::from_le_bytes([b[0], b[1]]))
        .collect();
    assert_eq!(level0, map.to_u16());
    // 9x5 → 4x2 → 2x1 → 1x1: the last level is the mean of its 2x1 parent.
    assert_eq!(u32_at(&r16, 28), 4);
    assert_eq!(r16.len(), 148 + 2 * (45 + 8 + 2 + 1));
}

/// Decode time of a 2048² BC5 and BC7 surface (run with `--release -- --ignored --nocapture`).
#[test]
#[ignore]
fn decode_speed_2048() {
    let n = 2048usize;
    for (name, file) in [
        (
            "BC5",
            dds_dx10(2048, 2048, 83, &noise_bytes(blocks(n, n, 16), 1)),
        ),
        (
            "BC7",
            dds_dx10(2048, 2048, 98, &noise_bytes(blocks(n, n, 16), 2)),
        ),
    ] {
        let t = std::time::Instant::now();
        let runs = 5;
        for _ in 0..runs {
            read(&file).unwrap();
        }
        eprintln!(
            "{name} 2048²: {:.1} ms per decode",
            t.elapsed().as_secs_f64() * 1e3 / runs as f64
        );
    }
}
