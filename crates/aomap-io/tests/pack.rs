//! Packing AO into one channel keeps every other channel bit-exact, in each target format.

mod common;

use aomap::ScalarMap;
use aomap_io::{pack_into, BitDepth, Channel, IoError};
use common::*;
use image::{DynamicImage, ImageFormat};

fn ao() -> ScalarMap {
    let data = (0..W * H).map(|i| (i % 97) as f32 / 96.0).collect();
    ScalarMap::from_vec(W as usize, H as usize, data).unwrap()
}

/// Interleaved samples of any 8/16-bit image, widened to u16.
fn samples(img: &DynamicImage) -> (usize, Vec<u16>) {
    let c = img.color().channel_count() as usize;
    let v = match img {
        DynamicImage::ImageRgb16(b) => b.as_raw().clone(),
        DynamicImage::ImageRgba16(b) => b.as_raw().clone(),
        other => other.as_bytes().iter().map(|&b| b.into()).collect(),
    };
    (c, v)
}

fn check_packed(before: &DynamicImage, after: &DynamicImage, channel: usize, sixteen: bool) {
    assert_eq!(before.color(), after.color());
    let ((c, b), (_, a)) = (samples(before), samples(after));
    let expected: Vec<u16> = if sixteen {
        ao().to_u16()
    } else {
        ao().to_u8().into_iter().map(u16::from).collect()
    };
    for (i, (pb, pa)) in b.chunks_exact(c).zip(a.chunks_exact(c)).enumerate() {
        for k in 0..c {
            if k == channel {
                assert_eq!(pa[k], expected[i]);
            } else {
                assert_eq!(pa[k], pb[k], "texel {i} channel {k}");
            }
        }
    }
}

#[test]
fn png_tga_tiff_keep_the_other_channels() {
    let dir = tempfile::tempdir().unwrap();
    let rgb = rgb8_data();
    let cases: Vec<(&str, Vec<u8>, Channel, bool)> = vec![
        (
            "a.png",
            encode(&rgb8_image(rgb.clone()), ImageFormat::Png),
            Channel::G,
            false,
        ),
        (
            "b.png",
            encode(&rgb16_image(rgb16_data()), ImageFormat::Png),
            Channel::R,
            true,
        ),
        (
            "c.tga",
            encode(&rgba8_image(&rgb), ImageFormat::Tga),
            Channel::A,
            false,
        ),
        (
            "d.tif",
            encode(&rgb8_image(rgb.clone()), ImageFormat::Tiff),
            Channel::B,
            false,
        ),
    ];
    for (name, bytes, channel, sixteen) in cases {
        let path = put(dir.path(), name, &bytes);
        let before = image::open(&path).unwrap();
        let created = pack_into(&ao(), &path, channel, BitDepth::Eight).unwrap();
        assert!(!created);
        let after = image::open(&path).unwrap();
        check_packed(&before, &after, channel.index(), sixteen);
    }
    assert_eq!(entries(dir.path()).len(), 4, "no temporary files left");
}

#[test]
fn uncompressed_dds_is_edited_in_place() {
    let dir = tempfile::tempdir().unwrap();
    let bgra: Vec<u8> = rgb8_data()
        .chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0], 77])
        .collect();
    let masks = [0xFF_0000, 0xFF00, 0xFF, 0xFF00_0000];
    let file = dds_legacy(W, H, 0x41, &[0; 4], 32, masks, &bgra);
    let path = put(dir.path(), "m.dds", &file);
    pack_into(&ao(), &path, Channel::R, BitDepth::Eight).unwrap();
    let after = std::fs::read(&path).unwrap();
    assert_eq!(after.len(), file.len());
    assert_eq!(after[..128], file[..128]);
    let values = ao().to_u8();
    for (i, (a, b)) in after[128..]
        .chunks_exact(4)
        .zip(bgra.chunks_exact(4))
        .enumerate()
    {
        assert_eq!([a[0], a[1], a[3]], [b[0], b[1], b[3]]);
        assert_eq!(a[2], values[i]); // red is byte 2 of BGRA
    }
    // Block-compressed DDS is refused.
    let bc = put(
        dir.path(),
        "bc.dds",
        &dds_legacy(W, H, 4, b"DXT1", 0, [0; 4], &[0; 160]),
    );
    let e = pack_into(&ao(), &bc, Channel::R, BitDepth::Eight).unwrap_err();
    assert!(e.to_string().contains("block-compressed"), "{e}");
}

#[test]
fn new_files_get_orm_defaults() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("orm.png");
    assert!(pack_into(&ao(), &path, Channel::R, BitDepth::Eight).unwrap());
    let img = image::open(&path).unwrap().to_rgba8();
    let values = ao().to_u8();
    for (p, v) in img.pixels().zip(values) {
        assert_eq!(p.0, [v, 255, 0, 255]);
    }
    let path = dir.path().join("orm16.tif");
    pack_into(&ao(), &path, Channel::G, BitDepth::Sixteen).unwrap();
    let img = image::open(&path).unwrap();
    assert!(matches!(img, DynamicImage::ImageRgba16(_)));
    // A new DDS reads back as a normal map would (RGBA8), with the AO in green.
    let path = dir.path().join("orm.dds");
    pack_into(&ao(), &path, Channel::G, BitDepth::Eight).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes[148 + 1], ao().to_u8()[0]);
    assert_eq!(&bytes[148..148 + 4][..1], &[255]);
}

#[test]
fn refusals_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let jpg = put(
        dir.path(),
        "x.jpg",
        &encode(&rgb8_image(rgb8_data()), ImageFormat::Jpeg),
    );
    let e = pack_into(&ao(), &jpg, Channel::R, BitDepth::Eight).unwrap_err();
    assert!(matches!(e, IoError::UnsupportedOutput { .. }));
    assert!(e.to_string().contains("lossy"), "{e}");
    let rgb = put(
        dir.path(),
        "y.png",
        &encode(&rgb8_image(rgb8_data()), ImageFormat::Png),
    );
    let before = std::fs::read(&rgb).unwrap();
    let e = pack_into(&ao(), &rgb, Channel::A, BitDepth::Eight).unwrap_err();
    assert!(e.to_string().contains("no 'a' channel"), "{e}");
    let small = ScalarMap::from_vec(2, 2, vec![0.5; 4]).unwrap();
    let e = pack_into(&small, &rgb, Channel::R, BitDepth::Eight).unwrap_err();
    assert!(e.to_string().contains("equal sizes"), "{e}");
    assert_eq!(
        std::fs::read(&rgb).unwrap(),
        before,
        "refused files are untouched"
    );
}
