//! Helpers shared by the command-line tests: input images generated on the fly, the command,
//! and reading its results back.

use std::path::{Path, PathBuf};
use std::process::Output;

use aomap::{Convention, PackedData, PackedNormals};
use assert_cmd::Command;
use image::{ImageBuffer, Luma, Rgb, RgbImage};

/// The `aomap` binary, with an environment that does not change its output.
pub fn aomap() -> Command {
    let mut cmd = Command::cargo_bin("aomap").expect("the aomap binary is built");
    cmd.env_remove("RUST_BACKTRACE");
    cmd
}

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

/// Writes `bytes` to `dir/name` and returns the path.
pub fn put(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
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

/// Names of the entries of `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// stderr as lines.
pub fn stderr_lines(out: &Output) -> Vec<String> {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .map(str::to_owned)
        .collect()
}

/// The lines of stderr that report errors.
pub fn error_lines(out: &Output) -> Vec<String> {
    stderr_lines(out)
        .into_iter()
        .filter(|l| l.starts_with("error:"))
        .collect()
}

/// Asserts that the run failed with exit status `code` and exactly one error line, which
/// contains every one of `needles`; returns that line.
pub fn assert_one_error(out: &Output, code: i32, needles: &[&str]) -> String {
    assert_eq!(
        out.status.code(),
        Some(code),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let errors = error_lines(out);
    assert_eq!(errors.len(), 1, "expected one error line, got {errors:?}");
    for needle in needles {
        assert!(
            errors[0].contains(needle),
            "{:?} does not mention {needle:?}",
            errors[0]
        );
    }
    errors[0].clone()
}

/// True when permission bits do not stop this process from writing in `dir` (root).
pub fn permissions_ignored(dir: &Path) -> bool {
    let probe = dir.join(".probe");
    let ignored = std::fs::write(&probe, b"x").is_ok();
    let _ = std::fs::remove_file(&probe);
    ignored
}

/// Reads a single-channel EXR: (width, height, channel names, values).
pub fn read_exr_scalar(path: &Path) -> (usize, usize, Vec<String>, Vec<f32>) {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap();
    let layer = image.layer_data;
    let names = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    let values = layer.channel_data.list[0]
        .sample_data
        .values_as_f32()
        .collect();
    (layer.size.width(), layer.size.height(), names, values)
}
