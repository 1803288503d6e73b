//! Truncated and randomly corrupted inputs never panic: they decode to an error or to a valid
//! map of the size their header claims.

use std::path::Path;

use crate::common::*;
use aomap_io::{decode_packed_normals, IoErrorKind, ReadOptions};
use image::ImageFormat;
use proptest::prelude::*;

/// A modest budget keeps the suite fast while still covering each format's header and body.
const CASES: u32 = 64;

/// Small enough that a corrupted header cannot make a test allocate much.
fn opts() -> ReadOptions {
    ReadOptions {
        max_pixels: 1 << 20,
        ..ReadOptions::default()
    }
}

/// Decodes damaged bytes; the only requirement is a clean result.
fn check(bytes: &[u8], name: &str) {
    match decode_packed_normals(bytes, Path::new(name), &opts()) {
        Ok(packed) => {
            assert!(packed.width() > 0 && packed.height() > 0);
            assert!((2..=4).contains(&packed.channels()));
            let map = packed.to_normal_map();
            assert_eq!(map.len(), packed.width() * packed.height());
        }
        Err(e) => {
            // Every error names the file.
            assert!(e.to_string().contains(name), "{e}");
            assert!(!matches!(e.kind(), IoErrorKind::OutputExists));
        }
    }
}

/// Truncates `bytes` to `cut` (if shorter) then applies the byte edits.
fn damage(bytes: &[u8], cut: Option<usize>, edits: &[(usize, u8)]) -> Vec<u8> {
    let mut out = bytes.to_vec();
    if let Some(cut) = cut {
        out.truncate(cut % (bytes.len() + 1));
    }
    if !out.is_empty() {
        let len = out.len();
        for &(at, value) in edits {
            out[at % len] = value;
        }
    }
    out
}

fn sample(format: &str) -> Vec<u8> {
    let img = rgb8_image(rgb8_data());
    match format {
        "png" => encode(&img, ImageFormat::Png),
        "jpg" => encode(&img, ImageFormat::Jpeg),
        "tga" => encode(&img, ImageFormat::Tga),
        "tif" => encode(&img, ImageFormat::Tiff),
        "exr" => exr_bytes(&["B", "G", "R"], &unit_f32_data()),
        "exr-rg" => exr_bytes(&["G", "R"], &signed_f32_data()[..(W * H * 2) as usize]),
        "dds-bc1" => dds_legacy(W, H, 0x4, b"DXT1", 0, [0; 4], &noise_bytes(5 * 4 * 8, 1)),
        "dds-bc5" => dds_legacy(W, H, 0x4, b"ATI2", 0, [0; 4], &noise_bytes(5 * 4 * 16, 2)),
        "dds-bc7" => dds_dx10(W, H, 98, &noise_bytes(5 * 4 * 16, 3)),
        "dds-rgb" => {
            let masks = [0xFF, 0xFF00, 0xFF_0000, 0];
            dds_legacy(W, H, 0x40, &[0; 4], 24, masks, &rgb8_data())
        }
        other => unreachable!("{other}"),
    }
}

fn damage_strategy() -> impl Strategy<Value = (Option<usize>, Vec<(usize, u8)>)> {
    (
        proptest::option::of(any::<usize>()),
        proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8),
    )
}

macro_rules! robust {
    ($name:ident, $format:literal) => {
        proptest! {
            #![proptest_config(ProptestConfig {
                cases: CASES,
                failure_persistence: None,
                ..ProptestConfig::default()
            })]
            #[test]
            fn $name((cut, edits) in damage_strategy()) {
                let bytes = damage(&sample($format), cut, &edits);
                check(&bytes, concat!("damaged.", $format));
            }
        }
    };
}

robust!(damaged_png, "png");
robust!(damaged_jpeg, "jpg");
robust!(damaged_tga, "tga");
robust!(damaged_tiff, "tif");
robust!(damaged_exr, "exr");
robust!(damaged_exr_rg, "exr-rg");
robust!(damaged_dds_bc1, "dds-bc1");
robust!(damaged_dds_bc5, "dds-bc5");
robust!(damaged_dds_bc7, "dds-bc7");
robust!(damaged_dds_rgb, "dds-rgb");

proptest! {
    #![proptest_config(ProptestConfig {
        cases: CASES,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    /// Arbitrary bytes behind each signature.
    #[test]
    fn garbage_behind_a_signature(
        which in 0usize..8,
        tail in proptest::collection::vec(any::<u8>(), 0..256),
    ) {
        let signatures: [&[u8]; 8] = [
            b"DDS |\0\0\0",
            b"\x89PNG\r\n\x1a\n",
            b"\xff\xd8\xff",
            b"II*\0",
            b"MM\0*",
            b"BM",
            b"v/1\x01",
            b"\0\0\x02\0\0\0\0\0\0\0\0\0\x10\0\x10\0\x18\0",
        ];
        let mut bytes = signatures[which].to_vec();
        bytes.extend_from_slice(&tail);
        check(&bytes, "garbage.bin");
    }
}

/// Any cut before the closing IEND chunk (the last 12 bytes) loses data and must be reported.
#[test]
fn every_truncation_of_a_png_is_an_error() {
    let png = sample("png");
    for cut in 0..png.len() - 12 {
        let result = decode_packed_normals(&png[..cut], Path::new("cut.png"), &opts());
        assert!(
            result.is_err(),
            "a PNG cut at {cut} of {} bytes decoded",
            png.len()
        );
    }
}
