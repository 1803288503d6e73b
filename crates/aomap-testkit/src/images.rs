//! Input images written on the fly: deterministic normal maps with relief in both directions,
//! and images that are not normal maps.

use std::path::{Path, PathBuf};

use aomap::{Convention, PackedData, PackedNormals};
use image::{ImageBuffer, Luma, Rgb, RgbImage};

/// A bumpy tangent-space normal map (OpenGL convention), deterministic, with slopes in both
/// directions so the AO is not flat.
pub fn bumpy_rgb(width: u32, height: u32) -> RgbImage {
    ImageBuffer::from_fn(width, height, |x, y| {
        let nx = (x as f32 * 0.9 + y as f32 * 0.2).sin() * 0.6;
        let ny = (y as f32 * 0.7).cos() * 0.5;
        let nz = (1.0 - nx * nx - ny * ny).max(0.0).sqrt();
        let enc = |c: f32| ((c * 0.5 + 0.5) * 255.0).round() as u8;
        Rgb([enc(nx), enc(ny), enc(nz)])
    })
}

/// Saves a bumpy normal map at `dir/name` (format from the extension) and returns the path.
pub fn normal_map(dir: &Path, name: &str, width: u32, height: u32) -> PathBuf {
    let path = dir.join(name);
    bumpy_rgb(width, height)
        .save(&path)
        .expect("save test image");
    path
}

/// The normals of [`bumpy_rgb`] as the core library holds them after an 8-bit RGB decode.
pub fn bumpy_packed(width: u32, height: u32, convention: Convention) -> PackedNormals {
    let raw = bumpy_rgb(width, height).into_raw();
    PackedNormals::new(
        width as usize,
        height as usize,
        3,
        PackedData::U8(raw),
        convention,
    )
    .unwrap()
}

/// A PNG-encoded bumpy normal map.
pub fn png_bytes(width: u32, height: u32) -> Vec<u8> {
    let mut out = std::io::Cursor::new(Vec::new());
    bumpy_rgb(width, height)
        .write_to(&mut out, image::ImageFormat::Png)
        .unwrap();
    out.into_inner()
}

/// A single-channel (grey) PNG: a height map, not a normal map.
pub fn grey_png(dir: &Path, name: &str) -> PathBuf {
    let path = dir.join(name);
    let img: ImageBuffer<Luma<u8>, Vec<u8>> =
        ImageBuffer::from_fn(8, 8, |x, y| Luma([(x * 30 + y) as u8]));
    img.save(&path).unwrap();
    path
}

/// A minimal valid GIF (a format that is not read).
pub const GIF: &[u8] = b"GIF89a\x01\x00\x01\x00\x80\x00\x00\xff\xff\xff\x00\x00\x00!\xf9\x04\x00\x00\x00\x00\x00,\x00\x00\x00\x00\x01\x00\x01\x00\x00\x02\x02D\x01\x00;";
