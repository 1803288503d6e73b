//! Odd but legal inputs: palette PNGs, CMYK JPEGs, and float maps with NaN, ±∞ and zero
//! vectors (grey + alpha and 16-bit grey are in `read_formats` and `errors`).

use std::path::Path;

use crate::common::*;
use aomap::{Convention, NormalMap};
use aomap_io::{decode_normal_map, ReadOptions};
use image::ImageFormat;

fn decode(name: &str, bytes: &[u8]) -> Result<NormalMap, aomap_io::IoError> {
    decode_normal_map(bytes, Path::new(name), &ReadOptions::default())
}

/// A zlib stream of `data` in stored (uncompressed) deflate blocks.
fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0x78, 0x01];
    let blocks: Vec<&[u8]> = data.chunks(65535).collect();
    for (i, block) in blocks.iter().enumerate() {
        out.push(u8::from(i + 1 == blocks.len()));
        let n = block.len() as u16;
        out.extend(n.to_le_bytes());
        out.extend((!n).to_le_bytes());
        out.extend_from_slice(block);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &byte in data {
        a = (a + u32::from(byte)) % 65521;
        b = (b + a) % 65521;
    }
    out.extend(((b << 16) | a).to_be_bytes());
    out
}

/// An 8-bit palette PNG (colour type 3) of `W × H` texels: `palette` RGB entries, `indices`
/// one byte per texel.
fn palette_png(palette: &[[u8; 3]], indices: &[u8]) -> Vec<u8> {
    let mut ihdr = Vec::new();
    ihdr.extend(W.to_be_bytes());
    ihdr.extend(H.to_be_bytes());
    ihdr.extend([8, 3, 0, 0, 0]);
    let mut rows = Vec::new();
    for row in indices.chunks(W as usize) {
        rows.push(0);
        rows.extend_from_slice(row);
    }
    png_file(&[
        (b"IHDR", &ihdr),
        (b"PLTE", &palette.concat()),
        (b"IDAT", &zlib_stored(&rows)),
        (b"IEND", &[]),
    ])
}

#[test]
fn palette_pngs_read_as_their_colours() {
    let palette: Vec<[u8; 3]> = (0..16u8)
        .map(|i| [128 + i * 4, 100 + i * 6, 230 + i])
        .collect();
    let indices: Vec<u8> = (0..W * H).map(|i| (i * 7 % 16) as u8).collect();
    let map = decode("n.png", &palette_png(&palette, &indices)).unwrap();
    let rgb: Vec<u8> = indices.iter().flat_map(|&i| palette[i as usize]).collect();
    let expected =
        NormalMap::from_interleaved_u8(W as usize, H as usize, 3, &rgb, Convention::OpenGl)
            .unwrap();
    assert_eq!(map, expected);
}

/// An 8 × 8 CMYK JPEG (Adobe APP14 marker, inverted CMYK as Photoshop and Pillow write it) of
/// the normals `reference_normal` gives, made with Pillow:
///
/// ```text
/// python3 -c "from PIL import Image; import math
/// im = Image.new('RGB', (8, 8))
/// for y in range(8):
///     for x in range(8):
///         nx = math.sin(x * 0.8) * 0.5; ny = math.cos(y * 0.7) * 0.4
///         nz = math.sqrt(1 - nx*nx - ny*ny)
///         im.putpixel((x, y), tuple(round((c + 1) * 127.5) for c in (nx, ny, nz)))
/// im.convert('CMYK').save('cmyk_8x8.jpg', quality=95)"
/// ```
const CMYK_JPEG: &[u8] = include_bytes!("../data/cmyk_8x8.jpg");

fn reference_normal(x: usize, y: usize) -> [f32; 3] {
    let nx = (x as f32 * 0.8).sin() * 0.5;
    let ny = (y as f32 * 0.7).cos() * 0.4;
    [nx, ny, (1.0 - nx * nx - ny * ny).sqrt()]
}

#[test]
fn cmyk_jpegs_read_as_their_rgb_colours() {
    let map = decode("n.jpg", CMYK_JPEG).unwrap();
    assert_eq!((map.width(), map.height()), (8, 8));
    for y in 0..8 {
        for x in 0..8 {
            let got = map.get(x, y);
            let want = reference_normal(x, y);
            for k in 0..3 {
                assert!(
                    (got[k] - want[k]).abs() < 0.06,
                    "texel ({x}, {y}): {got:?}, expected about {want:?}"
                );
            }
        }
    }
}

/// A signed float RGB map of `W × H` texels with a row of NaN, a row of +∞, a row of −∞ and a
/// row of zero vectors, and one of each scattered (components alone, too).
fn poisoned_signed() -> Vec<f32> {
    let mut data = signed_f32_data();
    let w = W as usize;
    let mut set = |x: usize, y: usize, v: [f32; 3]| {
        let i = (y * w + x) * 3;
        data[i..i + 3].copy_from_slice(&v);
    };
    for x in 0..w {
        set(x, 1, [f32::NAN; 3]);
        set(x, 3, [f32::INFINITY; 3]);
        set(x, 5, [f32::NEG_INFINITY; 3]);
        set(x, 7, [0.0; 3]);
    }
    set(2, 0, [f32::NAN, 0.1, 0.9]);
    set(4, 2, [0.2, f32::INFINITY, 0.9]);
    set(6, 4, [0.1, 0.1, f32::NEG_INFINITY]);
    data
}

#[test]
fn non_finite_float_components_read_as_zero_and_never_as_nan() {
    let data = poisoned_signed();
    let img: image::Rgb32FImage = image::ImageBuffer::from_raw(W, H, data.clone()).unwrap();
    for (name, bytes) in [
        ("n.exr", exr_bytes(&["B", "G", "R"], &bgr_of(&data))),
        ("n.tif", encode(&img, ImageFormat::Tiff)),
    ] {
        let map = decode(name, &bytes).unwrap();
        let clean: Vec<f32> = data
            .iter()
            .map(|&c| if c.is_finite() { c } else { 0.0 })
            .collect();
        let expected =
            NormalMap::from_interleaved_f32(W as usize, H as usize, 3, &clean, Convention::OpenGl)
                .unwrap();
        assert_eq!(map, expected, "{name}");
        assert!(map
            .x()
            .iter()
            .chain(map.y())
            .chain(map.z())
            .all(|v| v.is_finite()));
    }
}

#[test]
fn minus_infinity_does_not_make_a_unit_encoded_map_signed() {
    // Encoded in [0, 1] (n = 2c − 1); one −∞ texel reads as the zero vector, exactly as
    // (0.5, 0.5, 0.5) does, and the others keep their encoding.
    let unit = unit_f32_data();
    let mut poisoned = unit.clone();
    poisoned[..3].copy_from_slice(&[f32::NEG_INFINITY; 3]);
    let mut grey = unit.clone();
    grey[..3].copy_from_slice(&[0.5; 3]);
    let read = |d: &[f32]| decode("n.exr", &exr_bytes(&["B", "G", "R"], &bgr_of(d))).unwrap();
    assert_eq!(read(&poisoned), read(&grey));
    assert_eq!(read(&poisoned).get(0, 0), [0.0, 0.0, 0.0]);
}

/// RGB interleaved as BGR (the alphabetical channel order of OpenEXR).
fn bgr_of(rgb: &[f32]) -> Vec<f32> {
    rgb.chunks_exact(3)
        .flat_map(|p| [p[2], p[1], p[0]])
        .collect()
}

/// An OpenEXR file with many layers of many small tiles (64 layers of 64 × 64 texels in 2 × 2
/// tiles: 65,536 tiles) decodes without trouble, as its first layer (the part the reader
/// takes from a multi-part file), exactly.
#[test]
fn an_exr_of_many_tiled_layers_reads_its_first_layer() {
    use exr::prelude::*;
    let n = 64usize;
    let texel = |k: usize, x: usize, y: usize| {
        let (a, b) = (
            (x as f32 * 0.2 + k as f32).sin() * 0.4,
            (y as f32 * 0.3).cos() * 0.3,
        );
        let l = (a * a + b * b + 1.0).sqrt();
        [a / l, b / l, 1.0 / l]
    };
    let encoding = Encoding {
        blocks: Blocks::Tiles(Vec2(2, 2)),
        ..Encoding::FAST_LOSSLESS
    };
    let layers: Vec<_> = (0..64)
        .map(|k| {
            let plane = |c: usize| {
                FlatSamples::F32((0..n * n).map(|i| texel(k, i % n, i / n)[c]).collect())
            };
            Layer::new(
                (n, n),
                LayerAttributes::named(format!("pass{k:02}").as_str()),
                encoding,
                AnyChannels::sort(SmallVec::from_vec(vec![
                    AnyChannel::new("B", plane(2)),
                    AnyChannel::new("G", plane(1)),
                    AnyChannel::new("R", plane(0)),
                ])),
            )
        })
        .collect();
    let mut out = std::io::Cursor::new(Vec::new());
    Image::from_layers(
        ImageAttributes::new(IntegerBounds::from_dimensions((n, n))),
        layers,
    )
    .write()
    .to_buffered(&mut out)
    .unwrap();
    let map = decode("many.exr", &out.into_inner()).unwrap();
    let expected = NormalMap::from_fn(n, n, |x, y| texel(0, x, y)).unwrap();
    assert!(map == expected, "the first layer, decoded exactly");
}
