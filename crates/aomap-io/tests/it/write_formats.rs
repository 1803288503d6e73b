//! Every output format reads back (with the `image` crate, or the `exr` crate for OpenEXR,
//! whose single-channel files the `image` crate does not open) to exactly the quantised values.

use crate::common::*;
use aomap::{Convention, NormalMap, ScalarMap};
use aomap_io::{
    encode_normal_map, encode_scalar_map, read_normal_map, write_normal_map, write_scalar_map,
    BitDepth, Compression, OutputFormat, ReadOptions, WriteOptions, EXR_SCALAR_CHANNEL,
};
use aomap_testkit::exr::decode_exr;
use aomap_testkit::tga::read_strict_tga;
use image::DynamicImage;

/// Values across [0, 1] plus the ends and a few outside (clamped by integer formats).
fn ao_map() -> ScalarMap {
    ScalarMap::from_fn(W as usize, H as usize, |x, y| match (x, y) {
        (0, 0) => 0.0,
        (1, 0) => 1.0,
        (2, 0) => -0.25,
        (3, 0) => 1.5,
        _ => ((x * 31 + y * 7) % 101) as f32 / 100.0 + 0.000_123,
    })
    .unwrap()
}

fn opts(bits: BitDepth) -> WriteOptions {
    WriteOptions {
        bits,
        ..WriteOptions::default()
    }
}

fn read_back_image(path: &std::path::Path) -> DynamicImage {
    image::ImageReader::open(path)
        .unwrap()
        .with_guessed_format()
        .unwrap()
        .decode()
        .unwrap()
}

#[test]
fn png_tiff_tga_8bit_quantise_exactly() {
    let map = ao_map();
    let dir = tempfile::tempdir().unwrap();
    for name in ["ao.png", "ao.tif", "ao.tiff", "ao.tga", "AO.PNG"] {
        let path = dir.path().join(name);
        write_scalar_map(&map, &path, &opts(BitDepth::Eight)).unwrap();
        match read_back_image(&path) {
            DynamicImage::ImageLuma8(img) => {
                assert_eq!((img.width(), img.height()), (W, H), "{name}");
                assert_eq!(img.into_raw(), map.to_u8(), "{name}");
            }
            other => panic!("{name}: expected 8-bit grey, got {:?}", other.color()),
        }
    }
}

#[test]
fn png_tiff_16bit_quantise_exactly() {
    let map = ao_map();
    let dir = tempfile::tempdir().unwrap();
    for name in ["ao.png", "ao.tif"] {
        let path = dir.path().join(name);
        write_scalar_map(&map, &path, &opts(BitDepth::Sixteen)).unwrap();
        match read_back_image(&path) {
            DynamicImage::ImageLuma16(img) => assert_eq!(img.into_raw(), map.to_u16(), "{name}"),
            other => panic!("{name}: expected 16-bit grey, got {:?}", other.color()),
        }
    }
}

#[test]
fn png_compression_levels_all_decode_the_same() {
    let map = ao_map();
    for compression in [Compression::Fast, Compression::Default, Compression::Best] {
        for bits in [BitDepth::Eight, BitDepth::Sixteen] {
            let bytes = encode_scalar_map(
                &map,
                OutputFormat::Png,
                &WriteOptions {
                    bits,
                    compression,
                    overwrite: false,
                    dds: None,
                },
            )
            .unwrap();
            let img = image::load_from_memory(&bytes).unwrap();
            match (bits, img) {
                (BitDepth::Eight, DynamicImage::ImageLuma8(i)) => {
                    assert_eq!(i.into_raw(), map.to_u8())
                }
                (BitDepth::Sixteen, DynamicImage::ImageLuma16(i)) => {
                    assert_eq!(i.into_raw(), map.to_u16())
                }
                (_, other) => panic!("{compression:?} {bits:?}: got {:?}", other.color()),
            }
        }
    }
}

/// Reads a single-channel EXR: (channel names, sample type is f32, values).
fn read_exr_scalar(bytes: &[u8]) -> (Vec<String>, bool, Vec<f32>) {
    let back = decode_exr(bytes).unwrap();
    assert_eq!((back.width, back.height), (W as usize, H as usize));
    let is_f32 = exr_sample_types(bytes).iter().all(|&f| f);
    (back.names(), is_f32, back.f32(&back.names()[0]).unwrap())
}

/// For each channel of the OpenEXR file in `bytes`, whether its samples are 32-bit floats.
fn exr_sample_types(bytes: &[u8]) -> Vec<bool> {
    let meta = exr::meta::MetaData::read_from_buffered(std::io::Cursor::new(bytes), false).unwrap();
    meta.headers[0]
        .channels
        .list
        .iter()
        .map(|c| c.sample_type == exr::meta::attribute::SampleType::F32)
        .collect()
}

#[test]
fn exr_keeps_raw_floats_in_one_channel() {
    // Raw values, including ones no integer format could hold.
    let mut map = ao_map();
    map.data_mut()[5] = -3.5;
    map.data_mut()[6] = 1234.5678;
    map.data_mut()[7] = f32::MIN_POSITIVE;
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("height.exr");
    // The bit depth is irrelevant for EXR.
    write_scalar_map(&map, &path, &opts(BitDepth::Sixteen)).unwrap();
    let (names, is_f32, values) = read_exr_scalar(&std::fs::read(&path).unwrap());
    assert_eq!(names, vec![EXR_SCALAR_CHANNEL.to_string()]);
    assert!(is_f32, "samples are stored as 32-bit floats");
    assert_eq!(values, map.data());
}

/// Bit patterns from fixed-seed noise: NaNs with payloads, infinities, subnormals and negative
/// zero all turn up, and they do not compress.
fn noise_bits(n: usize, seed: u64) -> Vec<f32> {
    noise_bytes(4 * n, seed)
        .chunks_exact(4)
        .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
        .collect()
}

#[test]
fn exr_keeps_every_bit_at_every_size_and_compression() {
    // One block, several with a partial last block, a width of one; smooth rows (which the
    // deflate stream shrinks) and noise rows (which it cannot, so those blocks are stored).
    for (w, h) in [(1, 1), (1, 40), (37, 35), (16, 32), (64, 17)] {
        let noise = noise_bits(w * h, (w * 131 + h) as u64);
        let data: Vec<f32> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                match y % 20 {
                    0..=9 => (x as f32 * 0.37 + y as f32 * 0.11).sin() * 3.0,
                    10 => [
                        0.0,
                        -0.0,
                        f32::INFINITY,
                        f32::NEG_INFINITY,
                        f32::MIN_POSITIVE / 8.0,
                    ][x % 5],
                    _ => noise[i],
                }
            })
            .collect();
        let map = ScalarMap::from_vec(w, h, data.clone()).unwrap();
        let mut sizes = Vec::new();
        for &compression in Compression::ALL {
            let bytes = encode_scalar_map(
                &map,
                OutputFormat::Exr,
                &WriteOptions {
                    compression,
                    ..WriteOptions::default()
                },
            )
            .unwrap();
            let back = decode_exr(&bytes).unwrap();
            assert_eq!((back.width, back.height), (w, h), "{w}x{h} {compression:?}");
            assert_eq!(back.names(), [EXR_SCALAR_CHANNEL]);
            let bits: Vec<u32> = data.iter().map(|f| f.to_bits()).collect();
            assert_eq!(back.channels[0].1, bits, "{w}x{h} {compression:?}");
            sizes.push(bytes.len());
        }
        // Never larger than the values themselves plus the header and the block table.
        let raw = 4 * w * h + 8 * h.div_ceil(16) + 8 * h.div_ceil(16);
        assert!(
            sizes.iter().all(|&n| n <= raw + 400),
            "{w}x{h}: {sizes:?} for {raw}"
        );
    }
}

#[test]
fn exr_compression_levels_trade_size_for_time() {
    // A smooth 256² map of AO-like values: each level's file is no larger than the faster
    // level's.
    let map = ScalarMap::from_fn(256, 256, |x, y| {
        0.6 + 0.3 * (x as f32 * 0.05).sin() * (y as f32 * 0.031).cos()
    })
    .unwrap();
    let size = |compression| {
        let opts = WriteOptions {
            compression,
            ..WriteOptions::default()
        };
        encode_scalar_map(&map, OutputFormat::Exr, &opts)
            .unwrap()
            .len()
    };
    let (fast, default, best) = (
        size(Compression::Fast),
        size(Compression::Default),
        size(Compression::Best),
    );
    assert!(best <= default && default < fast, "{best} {default} {fast}");
    assert!(
        fast < 4 * 256 * 256,
        "the fast level still compresses: {fast}"
    );
}

#[test]
fn exr_normal_maps_store_r_g_b_by_name() {
    // Three different components, so that a channel stored in the wrong place shows.
    let map = NormalMap::from_fn(19, 21, |x, y| {
        let (a, b) = (x as f32 / 40.0 - 0.2, y as f32 / 50.0 - 0.1);
        let c = (1.0 - a * a - b * b).sqrt();
        [a, b, c]
    })
    .unwrap();
    for convention in [Convention::OpenGl, Convention::DirectX] {
        let bytes = encode_normal_map(
            &map,
            convention,
            OutputFormat::Exr,
            &WriteOptions::default(),
        )
        .unwrap();
        let back = decode_exr(&bytes).unwrap();
        assert_eq!((back.width, back.height), (19, 21));
        let channel = |name: &str| {
            back.f32(name)
                .unwrap_or_else(|| panic!("no {name} channel"))
        };
        let sign = if convention == Convention::DirectX {
            -1.0
        } else {
            1.0
        };
        let encoded = |v: f32| ((v + 1.0) / 2.0).clamp(0.0, 1.0);
        for (i, ((r, g), b)) in channel("R")
            .iter()
            .zip(channel("G"))
            .zip(channel("B"))
            .enumerate()
        {
            let want = [
                encoded(map.x()[i]),
                encoded(sign * map.y()[i]),
                encoded(map.z()[i]),
            ];
            for (got, want) in [*r, g, b].into_iter().zip(want) {
                assert!(
                    (got - want).abs() < 1e-6,
                    "{convention} texel {i}: {got} vs {want}"
                );
            }
        }
    }
}

#[test]
fn normal_maps_round_trip_in_both_conventions() {
    let rgb = rgb8_data();
    let dir = tempfile::tempdir().unwrap();
    for convention in [Convention::OpenGl, Convention::DirectX] {
        let map =
            NormalMap::from_interleaved_u8(W as usize, H as usize, 3, &rgb, convention).unwrap();
        let read_opts = ReadOptions {
            convention,
            ..ReadOptions::default()
        };
        for (name, bits) in [
            ("n.png", BitDepth::Eight),
            ("n16.png", BitDepth::Sixteen),
            ("n.tif", BitDepth::Eight),
            ("n16.tif", BitDepth::Sixteen),
            ("n.tga", BitDepth::Eight),
        ] {
            let path = dir.path().join(format!("{convention}-{name}"));
            write_normal_map(&map, convention, &path, &opts(bits)).unwrap();
            let back = read_normal_map(&path, &read_opts).unwrap();
            let expected = match bits {
                BitDepth::Eight => NormalMap::from_interleaved_u8(
                    W as usize,
                    H as usize,
                    3,
                    &map.to_rgb8(convention),
                    convention,
                ),
                BitDepth::Sixteen => NormalMap::from_interleaved_u16(
                    W as usize,
                    H as usize,
                    3,
                    &map.to_rgb16(convention),
                    convention,
                ),
            }
            .unwrap();
            assert_eq!(back, expected, "{convention} {name}");
            // 8-bit input written 8-bit is lossless.
            if bits == BitDepth::Eight {
                assert_eq!(back, map, "{convention} {name}");
            }
            // The stored samples follow the convention.
            if bits == BitDepth::Eight {
                let stored = read_back_image(&path).into_rgb8().into_raw();
                assert_eq!(stored, rgb, "{convention} {name}");
            }
        }
        let path = dir.path().join(format!("{convention}-n.exr"));
        write_normal_map(&map, convention, &path, &opts(BitDepth::Eight)).unwrap();
        let back = read_normal_map(&path, &read_opts).unwrap();
        for (a, b) in [
            (back.x(), map.x()),
            (back.y(), map.y()),
            (back.z(), map.z()),
        ] {
            for (va, vb) in a.iter().zip(b) {
                assert!((va - vb).abs() < 1e-6, "{convention} exr: {va} vs {vb}");
            }
        }
    }
}

#[test]
fn flat_normal_map_exr_reads_back_flat() {
    let map = NormalMap::flat(4, 4).unwrap();
    let bytes = encode_normal_map(
        &map,
        Convention::OpenGl,
        OutputFormat::Exr,
        &WriteOptions::default(),
    )
    .unwrap();
    let back = aomap_io::decode_normal_map(
        &bytes,
        std::path::Path::new("flat.exr"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(back, map);
}

#[test]
fn written_files_have_ordinary_permissions() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ao.png");
        write_scalar_map(&ao_map(), &path, &WriteOptions::default()).unwrap();
        let reference = dir.path().join("reference");
        std::fs::write(&reference, b"x").unwrap();
        let mode = |p: &std::path::Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&path), mode(&reference));
        assert_eq!(entries(dir.path()), vec!["ao.png", "reference"]);
    }
}

#[test]
fn the_strict_reference_reader_refuses_a_packet_crossing_a_row() {
    // 2x2 grey, RLE: one run packet of 4 texels covers both rows.
    let mut crossing = vec![0u8; 18];
    crossing[2] = 11;
    crossing[12] = 2;
    crossing[14] = 2;
    crossing[16] = 8;
    crossing[17] = 0x20;
    let mut ok = crossing.clone();
    crossing.extend_from_slice(&[0x83, 9]);
    assert!(read_strict_tga(&crossing).unwrap_err().contains("crosses"));
    ok.extend_from_slice(&[0x81, 9, 0x01, 1, 2]);
    let t = read_strict_tga(&ok).unwrap();
    assert_eq!(t.pixels, [9, 9, 1, 2]);
}

/// A map whose rows are long runs of one value (white, black, a middle grey), with a few
/// isolated texels: the runs of an encoder that ignores rows would span several rows.
fn runs_map(w: usize, h: usize) -> ScalarMap {
    ScalarMap::from_fn(w, h, |x, y| match (y / 3) % 3 {
        _ if x == 7 && y % 4 == 1 => 0.3,
        0 => 1.0,
        1 => 0.0,
        _ => 0.5,
    })
    .unwrap()
}

#[test]
fn tga_packets_never_cross_a_row() {
    let eight = opts(BitDepth::Eight);
    for (what, map) in [
        ("ramp", ao_map()),
        ("runs 300x10", runs_map(300, 10)),
        ("runs 5x40", runs_map(5, 40)),
        ("runs 1x9", runs_map(1, 9)),
        ("white", ScalarMap::from_fn(1000, 4, |_, _| 1.0).unwrap()),
    ] {
        let bytes = encode_scalar_map(&map, OutputFormat::Tga, &eight).unwrap();
        let tga = read_strict_tga(&bytes).unwrap_or_else(|e| panic!("{what}: {e}"));
        assert_eq!(
            (tga.width, tga.height),
            (map.width(), map.height()),
            "{what}"
        );
        assert_eq!(
            (tga.image_type, tga.depth, tga.channels),
            (11, 8, 1),
            "{what}"
        );
        assert_eq!(tga.pixels, map.to_u8(), "{what}");
        assert_eq!(
            tga.data_end,
            bytes.len(),
            "{what}: nothing after the pixels"
        );
    }
    // Normal maps: RGB, RLE, a flat map being one long run.
    let flat = NormalMap::from_fn(300, 3, |_, _| [0.0, 0.0, 1.0]).unwrap();
    let bytes = encode_normal_map(&flat, Convention::OpenGl, OutputFormat::Tga, &eight).unwrap();
    let tga = read_strict_tga(&bytes).unwrap();
    assert_eq!((tga.image_type, tga.depth, tga.channels), (10, 24, 3));
    assert_eq!(tga.pixels, flat.to_rgb8(Convention::OpenGl));
}

/// A killed run leaves its temporary behind; the next run removes the ones whose process is gone
/// and nothing else.
#[test]
fn stale_temporaries_of_dead_runs_are_removed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // No process has this id (beyond the kernel's largest).
    let dead = d.join(".aomap-4294967295-a1b2c3.tmp");
    let mine = d.join(format!(".aomap-{}-x.tmp", std::process::id()));
    let unnamed = d.join(".aomap-QWERTY.tmp");
    let other = d.join("notes.tmp");
    for p in [&dead, &mine, &unnamed, &other] {
        std::fs::write(p, b"partial").unwrap();
    }
    if !std::path::Path::new("/proc/self").exists() {
        assert_eq!(aomap_io::remove_stale_temporaries(d), 0);
        return;
    }
    assert_eq!(aomap_io::remove_stale_temporaries(d), 1);
    assert!(!dead.exists() && mine.exists() && unnamed.exists() && other.exists());
    // A write's own temporary carries this process's id, so a later run can tell.
    let staged = aomap_io::stage_file(&d.join("ao.png"), b"bytes").unwrap();
    let name = staged
        .path()
        .file_name()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    assert!(
        name.starts_with(&format!(".aomap-{}-", std::process::id())),
        "{name}"
    );
    assert!(name.ends_with(".tmp"));
}
