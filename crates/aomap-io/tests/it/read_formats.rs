//! Every input format decodes to exactly the normals the core library's decoders give for the
//! same samples (JPEG within a tolerance).

use std::path::Path;

use crate::common::*;
use aomap::{Convention, NormalMap, PackedData};
use aomap_io::{decode_normal_map, read_normal_map, read_packed_normals, ReadOptions};
use image::ImageFormat;

fn opts(convention: Convention) -> ReadOptions {
    ReadOptions {
        convention,
        ..ReadOptions::default()
    }
}

/// Writes `bytes` as `name` in a fresh directory and reads it back.
fn read_back(name: &str, bytes: &[u8], convention: Convention) -> NormalMap {
    let dir = tempfile::tempdir().unwrap();
    let path = put(dir.path(), name, bytes);
    let from_file = read_normal_map(&path, &opts(convention)).unwrap();
    let from_memory = decode_normal_map(bytes, Path::new(name), &opts(convention)).unwrap();
    assert_eq!(
        from_file, from_memory,
        "{name}: file and memory decodes differ"
    );
    from_file
}

fn assert_close(a: &NormalMap, b: &NormalMap, tol: f32, what: &str) {
    assert_eq!((a.width(), a.height()), (b.width(), b.height()), "{what}");
    for (pa, pb) in [(a.x(), b.x()), (a.y(), b.y()), (a.z(), b.z())] {
        for (i, (va, vb)) in pa.iter().zip(pb).enumerate() {
            assert!(
                (va - vb).abs() <= tol,
                "{what}: texel {i}: {va} vs {vb} (tolerance {tol})"
            );
        }
    }
}

fn expected_u8(data: &[u8], channels: usize, convention: Convention) -> NormalMap {
    NormalMap::from_interleaved_u8(W as usize, H as usize, channels, data, convention).unwrap()
}

#[test]
fn png8() {
    let data = rgb8_data();
    let bytes = encode(&rgb8_image(data.clone()), ImageFormat::Png);
    let map = read_back("n.png", &bytes, Convention::OpenGl);
    assert_eq!(map, expected_u8(&data, 3, Convention::OpenGl));
}

#[test]
fn png8_rgba_ignores_alpha() {
    let data = rgb8_data();
    let bytes = encode(&rgba8_image(&data), ImageFormat::Png);
    let map = read_back("n.png", &bytes, Convention::OpenGl);
    assert_eq!(map, expected_u8(&data, 3, Convention::OpenGl));
}

#[test]
fn png16() {
    let data = rgb16_data();
    let bytes = encode(&rgb16_image(data.clone()), ImageFormat::Png);
    let map = read_back("n.png", &bytes, Convention::OpenGl);
    let expected =
        NormalMap::from_interleaved_u16(W as usize, H as usize, 3, &data, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
}

#[test]
fn jpeg_within_tolerance() {
    let data = smooth_rgb8_data();
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 95)
        .encode_image(&rgb8_image(data.clone()))
        .unwrap();
    let map = read_back("n.jpg", &bytes, Convention::OpenGl);
    // Quality 95 on a smooth map: a few levels out of 255 at most.
    assert_close(
        &map,
        &expected_u8(&data, 3, Convention::OpenGl),
        8.0 / 127.5,
        "jpeg",
    );
}

#[test]
fn tga() {
    let data = rgb8_data();
    let bytes = encode(&rgb8_image(data.clone()), ImageFormat::Tga);
    let map = read_back("n.tga", &bytes, Convention::OpenGl);
    assert_eq!(map, expected_u8(&data, 3, Convention::OpenGl));
}

#[test]
fn tiff8_tiff16_tiff32f() {
    let data = rgb8_data();
    let bytes = encode(&rgb8_image(data.clone()), ImageFormat::Tiff);
    assert_eq!(
        read_back("n.tif", &bytes, Convention::OpenGl),
        expected_u8(&data, 3, Convention::OpenGl)
    );

    let data16 = rgb16_data();
    let bytes = encode(&rgb16_image(data16.clone()), ImageFormat::Tiff);
    assert_eq!(
        read_back("n.tiff", &bytes, Convention::OpenGl),
        NormalMap::from_interleaved_u16(W as usize, H as usize, 3, &data16, Convention::OpenGl)
            .unwrap()
    );

    for floats in [signed_f32_data(), unit_f32_data()] {
        let img: image::Rgb32FImage = image::ImageBuffer::from_raw(W, H, floats.clone()).unwrap();
        let bytes = encode(&img, ImageFormat::Tiff);
        assert_eq!(
            read_back("n.tif", &bytes, Convention::OpenGl),
            NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &floats, Convention::OpenGl)
                .unwrap()
        );
    }
}

#[test]
fn bmp() {
    let data = rgb8_data();
    let bytes = encode(&rgb8_image(data.clone()), ImageFormat::Bmp);
    let map = read_back("n.bmp", &bytes, Convention::OpenGl);
    assert_eq!(map, expected_u8(&data, 3, Convention::OpenGl));
}

#[test]
fn webp_lossless() {
    let data = rgb8_data();
    let mut bytes = Vec::new();
    image::codecs::webp::WebPEncoder::new_lossless(&mut bytes)
        .encode(&data, W, H, image::ExtendedColorType::Rgb8)
        .unwrap();
    let map = read_back("n.webp", &bytes, Convention::OpenGl);
    assert_eq!(map, expected_u8(&data, 3, Convention::OpenGl));
}

#[test]
fn exr_signed_and_unit_floats() {
    let signed = signed_f32_data();
    assert!(signed.iter().any(|&v| v < 0.0));
    let map = read_back(
        "n.exr",
        &exr_bytes(&["B", "G", "R"], &bgr(&signed)),
        Convention::OpenGl,
    );
    let expected =
        NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &signed, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
    // Signed data is taken as is.
    assert_eq!(
        map.x(),
        &signed.iter().step_by(3).copied().collect::<Vec<_>>()[..]
    );

    let unit = unit_f32_data();
    let map = read_back(
        "n.exr",
        &exr_bytes(&["B", "G", "R"], &bgr(&unit)),
        Convention::OpenGl,
    );
    let expected =
        NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &unit, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
    assert_close(
        &map,
        &NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &signed, Convention::OpenGl)
            .unwrap(),
        1e-6,
        "unit floats decode to the signed normals",
    );
}

#[test]
fn exr_with_alpha_and_half_floats() {
    let unit = unit_f32_data();
    let rgba: Vec<f32> = unit
        .chunks_exact(3)
        .flat_map(|p| [1.0, p[2], p[1], p[0]])
        .collect();
    // Alphabetical channel order: A, B, G, R.
    let map = read_back(
        "n.exr",
        &exr_bytes(&["A", "B", "G", "R"], &rgba),
        Convention::OpenGl,
    );
    let expected =
        NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &unit, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);

    let halves: Vec<f32> = unit
        .iter()
        .map(|&v| exr::prelude::f16::from_f32(v).to_f32())
        .collect();
    let map = read_back(
        "n.exr",
        &exr_f16_bytes(&["B", "G", "R"], &bgr(&unit)),
        Convention::OpenGl,
    );
    let expected =
        NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &halves, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
}

#[test]
fn exr_layered_normal_pass() {
    let unit = unit_f32_data();
    let mut six = Vec::new();
    for p in unit.chunks_exact(3) {
        // diffuse.{B,G,R} then normal.{B,G,R}, alphabetical.
        six.extend_from_slice(&[0.1, 0.1, 0.1, p[2], p[1], p[0]]);
    }
    let names = [
        "diffuse.B",
        "diffuse.G",
        "diffuse.R",
        "normal.B",
        "normal.G",
        "normal.R",
    ];
    let map = read_back("n.exr", &exr_bytes(&names, &six), Convention::OpenGl);
    let expected =
        NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &unit, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
}

#[test]
fn two_channel_exr_and_png() {
    let signed = signed_f32_data();
    let rg: Vec<f32> = signed.chunks_exact(3).flat_map(|p| [p[0], p[1]]).collect();
    let gr: Vec<f32> = rg.chunks_exact(2).flat_map(|p| [p[1], p[0]]).collect();
    let map = read_back("n.exr", &exr_bytes(&["G", "R"], &gr), Convention::OpenGl);
    let expected =
        NormalMap::from_interleaved_f32(W as usize, H as usize, 2, &rg, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
    // z is reconstructed.
    for i in 0..map.len() {
        let (x, y) = (map.x()[i], map.y()[i]);
        assert!((map.z()[i] - (1.0 - x * x - y * y).max(0.0).sqrt()).abs() < 1e-6);
    }

    let la: Vec<u8> = rgb8_data()
        .chunks_exact(3)
        .flat_map(|p| [p[0], p[1]])
        .collect();
    let bytes = encode(&la8_image(la.clone()), ImageFormat::Png);
    let map = read_back("n.png", &bytes, Convention::OpenGl);
    assert_eq!(map, expected_u8(&la, 2, Convention::OpenGl));
}

#[test]
fn directx_negates_y() {
    let data = rgb8_data();
    let bytes = encode(&rgb8_image(data.clone()), ImageFormat::Png);
    let gl = read_back("n.png", &bytes, Convention::OpenGl);
    let dx = read_back("n.png", &bytes, Convention::DirectX);
    assert_eq!(gl.x(), dx.x());
    assert_eq!(gl.z(), dx.z());
    let neg: Vec<f32> = gl.y().iter().map(|v| -v).collect();
    assert_eq!(dx.y(), &neg[..]);

    let signed = signed_f32_data();
    let bytes = exr_bytes(&["B", "G", "R"], &bgr(&signed));
    let gl = read_back("n.exr", &bytes, Convention::OpenGl);
    let dx = read_back("n.exr", &bytes, Convention::DirectX);
    let neg: Vec<f32> = gl.y().iter().map(|v| -v).collect();
    assert_eq!(dx.y(), &neg[..]);
}

#[test]
fn format_comes_from_contents_not_extension() {
    let data = rgb8_data();
    let png = encode(&rgb8_image(data.clone()), ImageFormat::Png);
    let tga = encode(&rgb8_image(data.clone()), ImageFormat::Tga);
    let expected = expected_u8(&data, 3, Convention::OpenGl);
    assert_eq!(
        read_back("really-a-png.jpg", &png, Convention::OpenGl),
        expected
    );
    assert_eq!(
        read_back("no_extension", &tga, Convention::OpenGl),
        expected
    );
    assert_eq!(read_back("tga.exr", &tga, Convention::OpenGl), expected);
}

#[test]
fn packed_keeps_the_sample_type() {
    let dir = tempfile::tempdir().unwrap();
    let o = ReadOptions::default();

    let p = put(
        dir.path(),
        "a.png",
        &encode(&rgb8_image(rgb8_data()), ImageFormat::Png),
    );
    let packed = read_packed_normals(&p, &o).unwrap();
    assert_eq!(
        (packed.width(), packed.height(), packed.channels()),
        (17, 13, 3)
    );
    assert!(matches!(packed.data(), PackedData::U8(v) if v == &rgb8_data()));

    let p = put(
        dir.path(),
        "b.png",
        &encode(&rgba8_image(&rgb8_data()), ImageFormat::Png),
    );
    let packed = read_packed_normals(&p, &o).unwrap();
    assert_eq!(packed.channels(), 4);
    assert!(matches!(packed.data(), PackedData::U8(_)));

    let p = put(
        dir.path(),
        "c.png",
        &encode(&rgb16_image(rgb16_data()), ImageFormat::Png),
    );
    let packed = read_packed_normals(&p, &o).unwrap();
    assert!(matches!(packed.data(), PackedData::U16(v) if v == &rgb16_data()));

    let p = put(
        dir.path(),
        "d.exr",
        &exr_bytes(&["B", "G", "R"], &bgr(&unit_f32_data())),
    );
    let packed = read_packed_normals(&p, &o).unwrap();
    assert_eq!(packed.channels(), 3);
    assert!(matches!(packed.data(), PackedData::F32(v) if v == &unit_f32_data()));
    assert_eq!(packed.convention(), Convention::OpenGl);
}

/// RGB-interleaved to BGR-interleaved (EXR channels are stored alphabetically).
fn bgr(rgb: &[f32]) -> Vec<f32> {
    rgb.chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect()
}

/// The largest map aomap promises to read: 16384² RGB8 (768 MiB decoded). Slow in debug builds and
/// memory-hungry (about 2.5 GiB at peak), so it runs only when asked:
/// `cargo test -p aomap-io --test read_formats -- --ignored`.
#[test]
#[ignore]
fn huge_rgb8_png() {
    const S: u32 = 16384;
    let data = [128u8, 128, 255].repeat((S * S) as usize);
    let img: image::RgbImage = image::ImageBuffer::from_raw(S, S, data).unwrap();
    let mut bytes = Vec::new();
    image::ImageEncoder::write_image(
        image::codecs::png::PngEncoder::new_with_quality(
            &mut bytes,
            image::codecs::png::CompressionType::Fast,
            image::codecs::png::FilterType::Up,
        ),
        img.as_raw(),
        S,
        S,
        image::ExtendedColorType::Rgb8,
    )
    .unwrap();
    drop(img);
    let dir = tempfile::tempdir().unwrap();
    let path = put(dir.path(), "huge.png", &bytes);
    drop(bytes);
    let packed = read_packed_normals(&path, &ReadOptions::default()).unwrap();
    assert_eq!((packed.width(), packed.height()), (S as usize, S as usize));
    match packed.data() {
        PackedData::U8(v) => assert_eq!(v.len(), (S * S * 3) as usize),
        other => panic!(
            "expected 8-bit data, got {:?}",
            std::mem::discriminant(other)
        ),
    }
}
