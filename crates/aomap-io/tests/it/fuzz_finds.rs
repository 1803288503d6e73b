//! Inputs the fuzz targets (`fuzz/`, see docs/RELIABILITY.md) found, minimised, replayed on every
//! path that reads them: each is refused with a reason, and no decoder panics (a panic caught by
//! the decoders' guard would still be an error, so the reason is checked too).

use std::path::Path;

use crate::common::png_file;
use aomap::ScalarMap;
use aomap_io::{
    decode_grey_map, decode_mask_bytes, decode_packed_normals, pack_into, BitDepth, Channel,
    IoErrorKind, ReadOptions,
};

/// A 1 × 1 palette PNG whose palette is `plte` (any length), its one texel index 0.
fn palette_png(plte: &[u8]) -> Vec<u8> {
    // Width 1, height 1, 8 bits, colour type 3 (palette).
    let ihdr = [0, 0, 0, 1, 0, 0, 0, 1, 8, 3, 0, 0, 0];
    // zlib of one row: filter 0, index 0.
    let idat = [0x78, 0x9c, 0x63, 0x60, 0x00, 0x00, 0x00, 0x02, 0x00, 0x01];
    png_file(&[
        (b"IHDR", &ihdr),
        (b"PLTE", plte),
        (b"IDAT", &idat),
        (b"IEND", &[]),
    ])
}

fn refused_as_uneven_palette(result: Result<impl std::fmt::Debug, aomap_io::IoError>) {
    let e = result.expect_err("refused");
    assert!(
        matches!(e.kind(), IoErrorKind::Corrupt(m) if m.contains("PLTE")),
        "{e}"
    );
}

/// `png` target: a palette of 4 bytes (not whole RGB entries). The `png` crate's palette
/// expansion panicked on it (slice index out of range); the decoders' guard turned the panic
/// into an error, but packing into such a file had no guard.
#[test]
fn a_png_palette_of_uneven_length_is_refused() {
    let bytes = palette_png(&[0x80, 0x80, 0xff, 0x00]);
    let opts = ReadOptions::default();
    let name = Path::new("palette.png");
    refused_as_uneven_palette(decode_packed_normals(&bytes, name, &opts));
    refused_as_uneven_palette(decode_grey_map(&bytes, name, &opts));
    refused_as_uneven_palette(decode_mask_bytes(&bytes, name, &opts));
    let dir = tempfile::tempdir().unwrap();
    let target = dir.path().join("orm.png");
    std::fs::write(&target, &bytes).unwrap();
    let ao = ScalarMap::from_vec(1, 1, vec![0.5]).unwrap();
    refused_as_uneven_palette(pack_into(&ao, &target, Channel::R, BitDepth::Eight));
    assert_eq!(std::fs::read(&target).unwrap(), bytes, "left as it was");
    // The same image with a whole palette reads.
    let whole = palette_png(&[0x80, 0x80, 0xff]);
    let map = decode_packed_normals(&whole, name, &opts).unwrap();
    assert_eq!((map.width(), map.height(), map.channels()), (1, 1, 3));
}
