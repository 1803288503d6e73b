//! Every failure yields its own `IoErrorKind`, naming the file, and writes never leave
//! partial or temporary files behind.

use std::path::Path;

use crate::common::*;
use aomap::ScalarMap;
use aomap_io::{
    decode_normal_map, read_normal_map, read_packed_normals, write_scalar_map, BitDepth, IoError,
    IoErrorKind, OutputFormat, ReadOptions, WriteOptions, DEFAULT_MAX_PIXELS,
};
use image::ImageFormat;

fn read(path: &Path) -> Result<aomap::NormalMap, IoError> {
    read_normal_map(path, &ReadOptions::default())
}

fn ao() -> ScalarMap {
    ScalarMap::from_fn(8, 8, |x, y| (x + y) as f32 / 14.0).unwrap()
}

/// True when permission bits do not stop this process (running as root, say).
fn permissions_ignored(dir: &Path) -> bool {
    let probe = dir.join(".probe");
    let ignored = std::fs::write(&probe, b"x").is_ok();
    let _ = std::fs::remove_file(&probe);
    ignored
}

#[test]
fn missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nope.png");
    let err = read(&path).unwrap_err();
    assert!(matches!(err.kind(), IoErrorKind::NotFound), "{err:?}");
    assert!(err.to_string().contains("nope.png"), "{err}");
    assert_eq!(err.path(), path);
}

#[test]
fn directory_is_unreadable() {
    let dir = tempfile::tempdir().unwrap();
    let err = read(dir.path()).unwrap_err();
    assert!(matches!(err.kind(), IoErrorKind::Unreadable(_)), "{err:?}");
}

#[test]
fn permission_denied_is_unreadable() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = put(
            dir.path(),
            "locked.png",
            &encode(&rgb8_image(rgb8_data()), ImageFormat::Png),
        );
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o000)).unwrap();
        if std::fs::read(&path).is_ok() {
            eprintln!("skipping: permission bits do not stop reads here (running as root?)");
            return;
        }
        let err = read(&path).unwrap_err();
        assert!(matches!(err.kind(), IoErrorKind::Unreadable(_)), "{err:?}");
    }
}

#[test]
fn not_an_image() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bytes) in [
        ("notes.png", &b"just some text, certainly not pixels\n"[..]),
        ("empty.png", &b""[..]),
        ("short.tga", &b"\0\0\x02"[..]),
    ] {
        let path = put(dir.path(), name, bytes);
        let err = read(&path).unwrap_err();
        assert!(
            matches!(err.kind(), IoErrorKind::NotAnImage),
            "{name}: {err:?}"
        );
        assert!(err.to_string().contains(name), "{err}");
    }
}

#[test]
fn truncated_and_corrupt() {
    let dir = tempfile::tempdir().unwrap();
    let png = encode(&rgb8_image(rgb8_data()), ImageFormat::Png);
    let path = put(dir.path(), "cut.png", &png[..png.len() / 2]);
    let err = read(&path).unwrap_err();
    assert!(matches!(err.kind(), IoErrorKind::Corrupt(_)), "{err:?}");
    assert!(err.to_string().contains("cut.png"), "{err}");

    let tiff = encode(&rgb8_image(rgb8_data()), ImageFormat::Tiff);
    let path = put(dir.path(), "cut.tif", &tiff[..tiff.len() / 2]);
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::Corrupt(_))
    ));

    let exr = exr_bytes(&["B", "G", "R"], &unit_f32_data());
    let path = put(dir.path(), "cut.exr", &exr[..exr.len() / 2]);
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::Corrupt(_))
    ));

    // A PNG whose IDAT has been overwritten (the CRC no longer matches).
    let mut bad = png.clone();
    let idat = bad.windows(4).position(|w| w == b"IDAT").unwrap();
    for b in &mut bad[idat + 4..idat + 20] {
        *b ^= 0x5A;
    }
    let path = put(dir.path(), "bad.png", &bad);
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::Corrupt(_))
    ));
}

#[test]
fn unsupported_formats() {
    let dir = tempfile::tempdir().unwrap();
    let gif = b"GIF89a\x01\x00\x01\x00\x80\x00\x00\xff\xff\xff\x00\x00\x00!\xf9\x04\x00\x00\x00\x00\x00,\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02D\x01\x00;";
    let path = put(dir.path(), "anim.gif", gif);
    let err = read(&path).unwrap_err();
    assert!(
        matches!(err.kind(), IoErrorKind::UnsupportedFormat(_)),
        "{err:?}"
    );
    assert!(err.to_string().contains("GIF"), "{err}");

    // An EXR with channels that are not a colour image.
    let uv: Vec<f32> = (0..W * H * 2).map(|i| i as f32 / 1000.0).collect();
    let path = put(dir.path(), "uv.exr", &exr_bytes(&["U", "V"], &uv));
    let err = read(&path).unwrap_err();
    assert!(
        matches!(err.kind(), IoErrorKind::UnsupportedFormat(_)),
        "{err:?}"
    );
    assert!(err.to_string().contains("U, V"), "{err}");
}

#[test]
fn single_channel_and_grey_rgb() {
    let dir = tempfile::tempdir().unwrap();
    let grey = l8_image();
    let path = put(dir.path(), "height.png", &encode(&grey, ImageFormat::Png));
    let err = read(&path).unwrap_err();
    assert!(matches!(err.kind(), IoErrorKind::SingleChannel), "{err:?}");
    assert!(err.to_string().contains("height.png"), "{err}");

    let grey16: image::ImageBuffer<image::Luma<u16>, Vec<u16>> =
        image::ImageBuffer::from_fn(W, H, |x, y| image::Luma([(x * 999 + y) as u16]));
    let path = put(
        dir.path(),
        "height16.png",
        &encode(&grey16, ImageFormat::Png),
    );
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::SingleChannel)
    ));

    // A grey map saved as RGB (and as RGBA, alpha ignored).
    let rgb = image::DynamicImage::ImageLuma8(grey.clone()).into_rgb8();
    let path = put(dir.path(), "grey-rgb.png", &encode(&rgb, ImageFormat::Png));
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::SingleChannel)
    ));
    let rgba = image::DynamicImage::ImageLuma8(grey.clone()).into_rgba8();
    let path = put(
        dir.path(),
        "grey-rgba.tga",
        &encode(&rgba, ImageFormat::Tga),
    );
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::SingleChannel)
    ));
    let path = put(dir.path(), "grey.jpg", &encode(&grey, ImageFormat::Jpeg));
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::SingleChannel)
    ));

    // OpenEXR: a lone luminance channel, a lone R channel, and equal R, G, B.
    let lum: Vec<f32> = (0..W * H).map(|i| i as f32 / 300.0).collect();
    for names in [&["Y"][..], &["R"][..], &["A", "Y"][..]] {
        let data: Vec<f32> = lum.iter().flat_map(|&v| vec![v; names.len()]).collect();
        let path = put(dir.path(), "lum.exr", &exr_bytes(names, &data));
        let err = read(&path).unwrap_err();
        assert!(
            matches!(err.kind(), IoErrorKind::SingleChannel),
            "{names:?}: {err:?}"
        );
    }
    let data: Vec<f32> = lum.iter().flat_map(|&v| [v, v, v]).collect();
    let path = put(dir.path(), "grey.exr", &exr_bytes(&["B", "G", "R"], &data));
    assert!(matches!(
        read(&path).map_err(IoError::into_kind),
        Err(IoErrorKind::SingleChannel)
    ));
}

#[test]
fn too_many_pixels_from_the_header() {
    let huge = png_header_only(100_000, 100_000);
    let err = decode_normal_map(&huge, Path::new("huge.png"), &ReadOptions::default()).unwrap_err();
    assert_eq!(err.path(), Path::new("huge.png"));
    match *err.kind() {
        IoErrorKind::TooManyPixels { width, height, max } => {
            assert_eq!((width, height, max), (100_000, 100_000, DEFAULT_MAX_PIXELS));
        }
        ref other => panic!("expected TooManyPixels, got {other:?}"),
    }
    // The message names no front end's option.
    assert_eq!(
        err.to_string(),
        format!(
            "huge.png: too many pixels: 100000x100000 exceeds the limit of {DEFAULT_MAX_PIXELS} \
             texels"
        )
    );

    // A small budget refuses ordinary files of every kind, EXR included.
    let dir = tempfile::tempdir().unwrap();
    let small = ReadOptions {
        max_pixels: 100,
        ..ReadOptions::default()
    };
    for (name, bytes) in [
        ("a.png", encode(&rgb8_image(rgb8_data()), ImageFormat::Png)),
        ("a.tga", encode(&rgb8_image(rgb8_data()), ImageFormat::Tga)),
        ("a.jpg", encode(&rgb8_image(rgb8_data()), ImageFormat::Jpeg)),
        ("a.exr", exr_bytes(&["B", "G", "R"], &unit_f32_data())),
    ] {
        let path = put(dir.path(), name, &bytes);
        let err = read_packed_normals(&path, &small).unwrap_err();
        assert!(
            matches!(
                err.kind(),
                IoErrorKind::TooManyPixels {
                    width: 17,
                    height: 13,
                    max: 100,
                }
            ),
            "{name}: {err:?}"
        );
        // Exactly at the budget is fine.
        let exact = ReadOptions {
            max_pixels: u64::from(W * H),
            ..ReadOptions::default()
        };
        assert!(read_packed_normals(&path, &exact).is_ok(), "{name}");
    }
}

#[test]
fn unsupported_output_extension() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["ao.jpg", "ao", "ao.webp"] {
        let path = dir.path().join(name);
        let err = write_scalar_map(&ao(), &path, &WriteOptions::default()).unwrap_err();
        assert!(
            matches!(err.kind(), IoErrorKind::UnsupportedOutput(_)),
            "{name}: {err:?}"
        );
        assert!(err.to_string().contains(name), "{err}");
    }
    assert!(entries(dir.path()).is_empty());
    assert!(OutputFormat::from_path(Path::new("x.bmp")).is_err());
}

#[test]
fn tga_16_bit_is_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ao.tga");
    let opts = WriteOptions {
        bits: BitDepth::Sixteen,
        ..WriteOptions::default()
    };
    let err = write_scalar_map(&ao(), &path, &opts).unwrap_err();
    assert!(
        matches!(err.kind(), IoErrorKind::UnsupportedOutput(_)),
        "{err:?}"
    );
    let message = err.to_string();
    assert!(
        message.contains("ao.tga") && message.contains("16-bit"),
        "{message}"
    );
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn existing_output_is_kept_without_overwrite() {
    let dir = tempfile::tempdir().unwrap();
    let path = put(dir.path(), "ao.png", b"precious bytes");
    let err = write_scalar_map(&ao(), &path, &WriteOptions::default()).unwrap_err();
    assert!(matches!(err.kind(), IoErrorKind::OutputExists), "{err:?}");
    assert!(err.to_string().contains("ao.png"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), b"precious bytes");
    assert_eq!(entries(dir.path()), vec!["ao.png"]);
}

#[test]
fn overwrite_replaces() {
    let dir = tempfile::tempdir().unwrap();
    let path = put(dir.path(), "ao.png", b"old contents");
    let opts = WriteOptions {
        overwrite: true,
        ..WriteOptions::default()
    };
    write_scalar_map(&ao(), &path, &opts).unwrap();
    let img = image::open(&path).unwrap().into_luma8();
    assert_eq!(img.into_raw(), ao().to_u8());
    assert_eq!(entries(dir.path()), vec!["ao.png"]);
}

#[test]
fn missing_output_directory() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/ao.png");
    let err = write_scalar_map(&ao(), &path, &WriteOptions::default()).unwrap_err();
    assert!(
        matches!(err.kind(), IoErrorKind::OutputDirMissing),
        "{err:?}"
    );
    assert!(err.to_string().contains("ao.png"), "{err}");
    assert!(entries(dir.path()).is_empty());
}

#[test]
fn output_in_a_read_only_directory_leaves_nothing() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let locked = dir.path().join("locked");
        std::fs::create_dir(&locked).unwrap();
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o555)).unwrap();
        let path = locked.join("ao.png");
        let result = write_scalar_map(&ao(), &path, &WriteOptions::default());
        let ignored = permissions_ignored(&locked);
        std::fs::set_permissions(&locked, std::fs::Permissions::from_mode(0o755)).unwrap();
        if ignored {
            eprintln!(
                "skipping the read-only assertion: permission bits do not stop writes here \
                 (running as root?)"
            );
            assert!(result.is_ok());
            assert_eq!(entries(&locked), vec!["ao.png"]);
            return;
        }
        let err = result.unwrap_err();
        assert!(
            matches!(err.kind(), IoErrorKind::OutputNotWritable(_)),
            "{err:?}"
        );
        assert!(entries(&locked).is_empty(), "{:?}", entries(&locked));
    }
}

#[test]
fn a_directory_in_the_way_is_not_writable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ao.png");
    std::fs::create_dir(&path).unwrap();
    let opts = WriteOptions {
        overwrite: true,
        ..WriteOptions::default()
    };
    let err = write_scalar_map(&ao(), &path, &opts).unwrap_err();
    assert!(
        matches!(err.kind(), IoErrorKind::OutputNotWritable(_)),
        "{err:?}"
    );
    assert_eq!(entries(dir.path()), vec!["ao.png"]);
    // Without overwrite it simply exists.
    let err = write_scalar_map(&ao(), &path, &WriteOptions::default()).unwrap_err();
    assert!(matches!(err.kind(), IoErrorKind::OutputExists), "{err:?}");
}

/// A 96×64 JPEG of a textured normal map (large enough that most of the file is scan data).
fn jpeg_bytes() -> Vec<u8> {
    let img: image::RgbImage = image::ImageBuffer::from_fn(96, 64, |x, y| {
        image::Rgb([
            (x * 2 + (y * 7) % 13) as u8,
            (255 - y * 3 - (x * 5) % 11) as u8,
            (200 + (x ^ y) % 50) as u8,
        ])
    });
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90)
        .encode_image(&img)
        .unwrap();
    bytes
}

#[test]
fn truncated_jpeg_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let jpeg = jpeg_bytes();
    assert_eq!(&jpeg[jpeg.len() - 2..], b"\xff\xd9", "ends with EOI");
    let mut cuts: Vec<usize> = [30, 60, 90].iter().map(|p| jpeg.len() * p / 100).collect();
    // The last byte of the EOI marker, and the whole marker (the borderline case: the scan data
    // may be complete, but nothing tells it from a file cut at the end of its scan data).
    cuts.extend([jpeg.len() - 1, jpeg.len() - 2]);
    for cut in cuts {
        let path = put(dir.path(), "cut.jpg", &jpeg[..cut]);
        let err = read(&path).unwrap_err();
        assert!(
            matches!(err.kind(), IoErrorKind::Corrupt(_)),
            "cut at {cut}: {err:?}"
        );
        let msg = err.to_string();
        assert!(msg.contains("cut.jpg"), "{msg}");
        assert!(
            msg.contains("the JPEG data ends before the image is complete"),
            "cut at {cut}: {msg}"
        );
        // In-memory decoding applies the same check.
        assert!(matches!(
            decode_normal_map(&jpeg[..cut], Path::new("cut.jpg"), &ReadOptions::default())
                .map_err(IoError::into_kind),
            Err(IoErrorKind::Corrupt(_))
        ));
    }
}

#[test]
fn every_truncation_of_a_jpeg_is_an_error() {
    let jpeg = jpeg_bytes();
    for cut in 0..jpeg.len() {
        let result = decode_normal_map(&jpeg[..cut], Path::new("cut.jpg"), &ReadOptions::default());
        assert!(result.is_err(), "cut at {cut} of {} decoded", jpeg.len());
    }
}

#[test]
fn complete_jpeg_with_trailing_bytes_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let jpeg = jpeg_bytes();
    let whole = read(&put(dir.path(), "whole.jpg", &jpeg)).unwrap();
    for (name, tail) in [
        ("junk.jpg", &b"\x00\x11 some trailing junk \xff\xd8\xff"[..]),
        ("zeros.jpg", &[0u8; 300][..]),
        ("ff.jpg", &[0xffu8; 7][..]),
    ] {
        let mut bytes = jpeg.clone();
        bytes.extend_from_slice(tail);
        let map = read(&put(dir.path(), name, &bytes)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(map, whole, "{name}");
    }
}
