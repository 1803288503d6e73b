//! PNG input against an independent decoder: every colour type and bit depth the two-thread
//! path takes, every row filter, image data split into chunks of every awkward size, and the
//! ways such files break. The reference is the `image` crate (the `png` crate), which decodes
//! the same bytes on its own.

use std::path::Path;

use crate::common::*;
use aomap::PackedData;
use aomap_io::{decode_packed_normals, read_packed_normals, IoErrorKind, ReadOptions};
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};

/// A PNG of `w × h` random samples written by the `image` crate with `filter` on every row.
fn encoded(w: u32, h: u32, colour: ExtendedColorType, filter: FilterType, seed: u64) -> Vec<u8> {
    let bytes_per_texel = colour.bits_per_pixel() as usize / 8;
    let data = noise_bytes(w as usize * h as usize * bytes_per_texel, seed);
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, filter)
        .write_image(&data, w, h, colour)
        .expect("encode test PNG");
    out
}

/// The file's chunks as (type, data).
fn chunks(png: &[u8]) -> Vec<([u8; 4], Vec<u8>)> {
    let mut at = 8;
    let mut out = Vec::new();
    while at + 12 <= png.len() {
        let len = u32::from_be_bytes(png[at..at + 4].try_into().unwrap()) as usize;
        let kind: [u8; 4] = png[at + 4..at + 8].try_into().unwrap();
        out.push((kind, png[at + 8..at + 8 + len].to_vec()));
        at += 12 + len;
    }
    out
}

/// A PNG file of the given chunks.
fn assemble(chunks: &[([u8; 4], Vec<u8>)]) -> Vec<u8> {
    let refs: Vec<(&[u8; 4], &[u8])> = chunks.iter().map(|(k, d)| (k, &d[..])).collect();
    png_file(&refs)
}

/// The same file with its image data cut into IDAT chunks of `size` bytes.
fn rechunked(png: &[u8], size: usize) -> Vec<u8> {
    let all = chunks(png);
    let data: Vec<u8> = all
        .iter()
        .filter(|(k, _)| k == b"IDAT")
        .flat_map(|(_, d)| d.clone())
        .collect();
    let mut out = Vec::new();
    let mut placed = false;
    for (kind, d) in all {
        if &kind != b"IDAT" {
            out.push((kind, d));
        } else if !placed {
            out.extend(data.chunks(size).map(|c| (*b"IDAT", c.to_vec())));
            placed = true;
        }
    }
    assemble(&out)
}

/// A PNG whose image data is `rows` (each a filter type byte and the row's bytes) compressed
/// as one zlib stream, with the given IHDR colour type and bit depth.
fn from_rows(w: u32, h: u32, depth: u8, colour: u8, rows: &[u8]) -> Vec<u8> {
    let mut ihdr = w.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&h.to_be_bytes());
    ihdr.extend_from_slice(&[depth, colour, 0, 0, 0]);
    let idat = miniz_oxide::deflate::compress_to_vec_zlib(rows, 6);
    assemble(&[(*b"IHDR", ihdr), (*b"IDAT", idat), (*b"IEND", Vec::new())])
}

/// The samples the `image` crate decodes from `png`, as this crate stores them.
fn reference(png: &[u8]) -> PackedData {
    match image::load_from_memory_with_format(png, image::ImageFormat::Png).unwrap() {
        image::DynamicImage::ImageLumaA8(b) => PackedData::U8(b.into_raw()),
        image::DynamicImage::ImageRgb8(b) => PackedData::U8(b.into_raw()),
        image::DynamicImage::ImageRgba8(b) => PackedData::U8(b.into_raw()),
        image::DynamicImage::ImageLumaA16(b) => PackedData::U16(b.into_raw()),
        image::DynamicImage::ImageRgb16(b) => PackedData::U16(b.into_raw()),
        image::DynamicImage::ImageRgba16(b) => PackedData::U16(b.into_raw()),
        other => panic!("unexpected {:?}", other.color()),
    }
}

fn decode(png: &[u8]) -> Result<aomap::PackedNormals, aomap_io::IoError> {
    decode_packed_normals(png, Path::new("n.png"), &ReadOptions::default())
}

const COLOURS: [ExtendedColorType; 6] = [
    ExtendedColorType::La8,
    ExtendedColorType::Rgb8,
    ExtendedColorType::Rgba8,
    ExtendedColorType::La16,
    ExtendedColorType::Rgb16,
    ExtendedColorType::Rgba16,
];

const FILTERS: [FilterType; 6] = [
    FilterType::NoFilter,
    FilterType::Sub,
    FilterType::Up,
    FilterType::Avg,
    FilterType::Paeth,
    FilterType::Adaptive,
];

#[test]
fn every_colour_type_depth_and_filter_decodes_as_the_png_crate_decodes_it() {
    let mut seed = 1;
    for colour in COLOURS {
        for filter in FILTERS {
            for (w, h) in [(1, 1), (3, 2), (17, 5), (64, 33)] {
                seed += 1;
                let png = encoded(w, h, colour, filter, seed);
                let got = decode(&png).unwrap();
                assert_eq!(
                    (got.width(), got.height()),
                    (w as usize, h as usize),
                    "{colour:?} {filter:?}"
                );
                assert_eq!(
                    got.data(),
                    &reference(&png),
                    "{colour:?}, {filter:?}, {w}x{h}"
                );
            }
        }
    }
}

/// Image data in chunks of 1, 2, 7 or 1000 bytes (the zlib stream's symbols straddle their
/// ends) decodes as in one chunk.
#[test]
fn image_data_in_many_chunks_decodes_as_in_one() {
    for colour in [ExtendedColorType::Rgb8, ExtendedColorType::Rgba16] {
        let png = encoded(41, 23, colour, FilterType::Adaptive, 5);
        let want = reference(&png);
        for size in [1, 2, 7, 1000] {
            let split = rechunked(&png, size);
            assert_eq!(decode(&split).unwrap().data(), &want, "{colour:?}, {size}");
        }
    }
}

/// A map larger than the inflater's window (many windows' worth of rows, rows longer than the
/// staged input) decodes as the `png` crate decodes it, from a file as from memory.
#[test]
fn a_large_map_decodes_from_a_file_as_from_memory() {
    let png = encoded(1500, 300, ExtendedColorType::Rgb16, FilterType::Adaptive, 9);
    let dir = tempfile::tempdir().unwrap();
    let path = put(dir.path(), "large.png", &png);
    let from_file = read_packed_normals(&path, &ReadOptions::default()).unwrap();
    assert_eq!(from_file.data(), &reference(&png));
    assert_eq!(from_file, decode(&png).unwrap());
}

/// Every cut inside the image data, in one chunk or in many, is refused, and says so.
#[test]
fn every_cut_inside_the_image_data_is_refused() {
    for png in [
        encoded(9, 7, ExtendedColorType::Rgb8, FilterType::Paeth, 3),
        rechunked(
            &encoded(9, 7, ExtendedColorType::Rgba8, FilterType::Sub, 4),
            5,
        ),
    ] {
        let first_idat = png.windows(4).position(|w| w == b"IDAT").unwrap() + 4;
        let iend = png.len() - 12;
        for cut in first_idat..iend {
            let err = decode(&png[..cut]).unwrap_err();
            assert!(
                matches!(err.kind(), IoErrorKind::Corrupt(_)),
                "cut at {cut}: {err}"
            );
        }
    }
}

#[test]
fn a_damaged_image_data_chunk_fails_its_crc() {
    let mut png = encoded(9, 7, ExtendedColorType::Rgb8, FilterType::Up, 6);
    let at = png.windows(4).position(|w| w == b"IDAT").unwrap() + 10;
    png[at] ^= 0x10;
    let err = decode(&png).unwrap_err();
    assert!(err.to_string().contains("CRC"), "{err}");
}

#[test]
fn an_unknown_filter_type_is_refused_with_its_row() {
    // Two rows of a 2×2 RGB8 image, the second with filter type 5.
    let rows = [0, 1, 2, 3, 4, 5, 6, 5, 1, 2, 3, 4, 5, 6];
    let err = decode(&from_rows(2, 2, 8, 2, &rows)).unwrap_err();
    assert!(
        err.to_string()
            .contains("row 2 of 2 of the PNG has the unknown filter type 5"),
        "{err}"
    );
}

#[test]
fn too_few_rows_are_refused_and_excess_data_is_ignored() {
    let row = [0u8, 10, 20, 30, 40, 50, 60];
    let short = from_rows(2, 3, 8, 2, &row.repeat(2));
    let err = decode(&short).unwrap_err();
    assert!(
        err.to_string().contains("ends after 2 of its 3 rows"),
        "{err}"
    );
    let long = from_rows(2, 3, 8, 2, &row.repeat(5));
    assert_eq!(
        decode(&long).unwrap().data(),
        &PackedData::U8([10, 20, 30, 40, 50, 60].repeat(3))
    );
}

/// What the two-thread path leaves to the `image` crate still decodes there: an RGB image
/// with a transparency chunk (expanded to RGBA), and an indexed one.
#[test]
fn transparency_and_palettes_decode_as_before() {
    let png = encoded(5, 4, ExtendedColorType::Rgb8, FilterType::Sub, 8);
    let mut parts = chunks(&png);
    parts.insert(1, (*b"tRNS", vec![0, 1, 0, 2, 0, 3]));
    let with_trns = assemble(&parts);
    let got = decode(&with_trns).unwrap();
    assert_eq!(got.channels(), 4);
    assert_eq!(got.data(), &reference(&with_trns));

    // A 2×2 indexed image (bit depth 8): a palette of three colours.
    let mut ihdr = 2u32.to_be_bytes().to_vec();
    ihdr.extend_from_slice(&2u32.to_be_bytes());
    ihdr.extend_from_slice(&[8, 3, 0, 0, 0]);
    let rows = [0, 0, 1, 0, 2, 0];
    let idat = miniz_oxide::deflate::compress_to_vec_zlib(&rows, 6);
    let indexed = png_file(&[
        (b"IHDR", &ihdr),
        (b"PLTE", &[200, 10, 10, 10, 200, 10, 10, 10, 200]),
        (b"IDAT", &idat),
        (b"IEND", &[]),
    ]);
    assert_eq!(
        decode(&indexed).unwrap().data(),
        &PackedData::U8(vec![200, 10, 10, 10, 200, 10, 10, 10, 200, 200, 10, 10])
    );
}

/// A grey image read as a normal map is refused as single-channel before its data is decoded,
/// so even a broken one is refused so.
#[test]
fn a_grey_normal_map_is_single_channel_even_when_broken() {
    let png = encoded(9, 7, ExtendedColorType::L16, FilterType::Paeth, 13);
    let first_idat = png.windows(4).position(|w| w == b"IDAT").unwrap() + 4;
    for cut in first_idat..png.len() {
        let err = decode(&png[..cut]).unwrap_err();
        assert!(
            matches!(err.kind(), IoErrorKind::SingleChannel),
            "cut at {cut}: {err}"
        );
    }
}

/// The same samples and the same refusals whether the unfiltering gets a worker of its own or
/// runs after the inflater on the same one (a pool of one thread, as when the other workers
/// are busy with other files), and no wait on either side that never ends.
#[test]
fn one_worker_or_several_decode_alike() {
    let cases: Vec<Vec<u8>> = COLOURS
        .into_iter()
        .enumerate()
        .map(|(k, colour)| encoded(67, 41, colour, FilterType::Adaptive, 40 + k as u64))
        .collect();
    let broken = [
        from_rows(2, 2, 8, 2, &[0, 1, 2, 3, 4, 5, 6, 5, 1, 2, 3, 4, 5, 6]),
        from_rows(2, 3, 8, 2, &[0u8, 10, 20, 30, 40, 50, 60].repeat(2)),
        encoded(9, 7, ExtendedColorType::Rgb8, FilterType::Paeth, 3)[..90].to_vec(),
    ];
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let decoded: Vec<PackedData> = cases
                .iter()
                .map(|png| decode(png).unwrap().data().clone())
                .collect();
            let refused: Vec<String> = broken
                .iter()
                .map(|png| decode(png).unwrap_err().to_string())
                .collect();
            (decoded, refused)
        })
    };
    let (one, one_refused) = run(1);
    for (png, got) in cases.iter().zip(&one) {
        assert_eq!(got, &reference(png));
    }
    for threads in [2, 3] {
        let (several, refused) = run(threads);
        assert_eq!(several, one, "{threads} threads");
        assert_eq!(refused, one_refused, "{threads} threads");
    }
    assert!(
        one_refused[0].contains("unknown filter type 5"),
        "{}",
        one_refused[0]
    );
    assert!(
        one_refused[1].contains("ends after 2 of its 3 rows"),
        "{}",
        one_refused[1]
    );
    assert!(one_refused[2].contains("PNG"), "{}", one_refused[2]);
}
