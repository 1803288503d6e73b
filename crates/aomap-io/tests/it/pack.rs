//! Packing AO into one channel keeps every other channel bit-exact, in each target format.

use crate::common::*;
use aomap::ScalarMap;
use aomap_io::{pack_into, BitDepth, Channel, IoErrorKind};
use aomap_testkit::tga::read_strict_tga;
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
    assert!(matches!(e.kind(), IoErrorKind::UnsupportedOutput(_)));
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

/// A TGA file built by hand from top-down RGB(A) texels: image type 2 (raw) or 10 (RLE),
/// `channels` 3 or 4, the given descriptor (origin, direction, alpha bits), image ID and bytes
/// after the pixel data. RLE data is written the way lenient writers do, as raw packets of 128
/// texels that run on from one row into the next (which the `image` crate reads, and the
/// specification forbids).
fn hand_tga(
    image_type: u8,
    channels: usize,
    descriptor: u8,
    id: &[u8],
    texels: &[u8],
    tail: &[u8],
) -> Vec<u8> {
    let (w, h) = (W as usize, H as usize);
    let mut f = vec![id.len() as u8, 0, image_type, 0, 0, 0, 0, 0, 3, 0, 5, 0];
    f.extend_from_slice(&(W as u16).to_le_bytes());
    f.extend_from_slice(&(H as u16).to_le_bytes());
    f.push(8 * channels as u8);
    f.push(descriptor);
    f.extend_from_slice(id);
    let mut file_order = Vec::new();
    for fy in 0..h {
        let y = if descriptor & 0x20 != 0 {
            fy
        } else {
            h - 1 - fy
        };
        for fx in 0..w {
            let x = if descriptor & 0x10 != 0 {
                w - 1 - fx
            } else {
                fx
            };
            let mut px = texels[(y * w + x) * channels..][..channels].to_vec();
            px.swap(0, 2);
            file_order.extend(px);
        }
    }
    if image_type == 10 {
        for packet in file_order.chunks(128 * channels) {
            f.push((packet.len() / channels - 1) as u8);
            f.extend_from_slice(packet);
        }
    } else {
        f.extend(file_order);
    }
    f.extend_from_slice(tail);
    f
}

fn rgba_data() -> Vec<u8> {
    rgba8_image(&rgb8_data()).into_raw()
}

#[test]
fn tga_packing_keeps_type_origin_depth_and_id() {
    let dir = tempfile::tempdir().unwrap();
    // Stands in for a TGA 2.0 extension area and footer.
    let mut tail = vec![0x55u8; 495];
    tail.extend_from_slice(b"\x12\x34\0\0\0\0\0\0TRUEVISION-XFILE.\0");
    let rgb = rgb8_data();
    let rgba = rgba_data();
    let cases: Vec<(&str, Vec<u8>, Channel)> = vec![
        (
            "raw24_bottom_up.tga",
            hand_tga(2, 3, 0x00, b"made by hand", &rgb, &tail),
            Channel::R,
        ),
        (
            "raw32_top_right.tga",
            hand_tga(2, 4, 0x38, b"", &rgba, &[]),
            Channel::A,
        ),
        (
            "raw32_no_alpha_bits.tga",
            hand_tga(2, 4, 0x20, b"x", &rgba, &[]),
            Channel::B,
        ),
        (
            "rle32_bottom_up.tga",
            hand_tga(10, 4, 0x08, b"id", &rgba, &tail),
            Channel::G,
        ),
        (
            "rle24_top_down.tga",
            hand_tga(10, 3, 0x20, b"", &rgb, &[]),
            Channel::B,
        ),
        (
            "rle24_image.tga",
            encode(&rgb8_image(rgb.clone()), ImageFormat::Tga),
            Channel::G,
        ),
    ];
    let values = ao().to_u8();
    for (name, bytes, channel) in cases {
        let path = put(dir.path(), name, &bytes);
        let before = image::load_from_memory_with_format(&bytes, ImageFormat::Tga).unwrap();
        pack_into(&ao(), &path, channel, BitDepth::Eight).unwrap();
        let after_bytes = std::fs::read(&path).unwrap();
        let id_len = usize::from(bytes[0]);
        assert_eq!(
            after_bytes[..18 + id_len],
            bytes[..18 + id_len],
            "{name}: header and image ID kept"
        );
        let after = read_strict_tga(&after_bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        let c = after.channels;
        assert_eq!(c, usize::from(before.color().channel_count()), "{name}");
        for (i, (pa, pb)) in after
            .pixels
            .chunks_exact(c)
            .zip(before.as_bytes().chunks_exact(c))
            .enumerate()
        {
            for k in 0..c {
                let want = if k == channel.index() {
                    values[i]
                } else {
                    pb[k]
                };
                assert_eq!(pa[k], want, "{name}: texel {i} channel {k}");
            }
        }
        if bytes[2] == 2 {
            // Uncompressed: edited in place, everything else byte for byte.
            assert_eq!(after_bytes.len(), bytes.len(), "{name}");
            let changed = after_bytes
                .iter()
                .zip(&bytes)
                .enumerate()
                .filter(|(_, (a, b))| a != b)
                .map(|(i, _)| i)
                .all(|i| {
                    i >= 18 + id_len
                        && i < after.data_end
                        && (i - 18 - id_len) % c == [2, 1, 0, 3][channel.index()]
                });
            assert!(changed, "{name}: only the channel's bytes change");
        } else {
            assert_eq!(after.data_end, after_bytes.len(), "{name}");
        }
        // The lenient reader agrees.
        let again = image::load_from_memory_with_format(&after_bytes, ImageFormat::Tga).unwrap();
        assert_eq!(again.as_bytes(), after.pixels, "{name}");
    }
}

#[test]
fn new_tga_follows_the_specification() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("orm.tga");
    assert!(pack_into(&ao(), &path, Channel::R, BitDepth::Sixteen).unwrap());
    let tga = read_strict_tga(&std::fs::read(&path).unwrap()).unwrap();
    assert_eq!((tga.image_type, tga.depth, tga.descriptor), (10, 32, 0x28));
    let values = ao().to_u8();
    for (p, v) in tga.pixels.chunks_exact(4).zip(values) {
        assert_eq!(p, [v, 255, 0, 255]);
    }
}

#[test]
fn tga_packing_refusals() {
    let dir = tempfile::tempdir().unwrap();
    let mut rgb555 = hand_tga(2, 3, 0x20, b"", &rgb8_data(), &[]);
    rgb555[16] = 16;
    rgb555.truncate(18 + (W * H * 2) as usize);
    let mut mapped = vec![0u8, 1, 1, 0, 0, 2, 0, 24, 0, 0, 0, 0];
    mapped.extend_from_slice(&(W as u16).to_le_bytes());
    mapped.extend_from_slice(&(H as u16).to_le_bytes());
    mapped.extend_from_slice(&[8, 0x20, 0, 0, 0, 255, 255, 255]);
    mapped.extend((0..W * H).map(|i| (i % 2) as u8));
    let rgb = hand_tga(2, 3, 0x20, b"", &rgb8_data(), &[]);
    let cut = hand_tga(10, 3, 0x20, b"", &rgb8_data(), &[]);
    for (name, bytes, channel, says) in [
        ("rgb555.tga", rgb555, Channel::R, "16-bit"),
        ("mapped.tga", mapped, Channel::R, "colour-mapped"),
        ("rgb.tga", rgb.clone(), Channel::A, "no 'a' channel"),
        (
            "cut_raw.tga",
            rgb[..rgb.len() - 1].to_vec(),
            Channel::R,
            "truncated",
        ),
        (
            "cut_rle.tga",
            cut[..cut.len() / 2].to_vec(),
            Channel::R,
            "truncated",
        ),
    ] {
        let path = put(dir.path(), name, &bytes);
        let e = pack_into(&ao(), &path, channel, BitDepth::Eight).unwrap_err();
        assert!(e.to_string().contains(says), "{name}: {e}");
        assert!(e.to_string().contains(name), "{name}: {e}");
        assert_eq!(std::fs::read(&path).unwrap(), bytes, "{name}: untouched");
    }
}
