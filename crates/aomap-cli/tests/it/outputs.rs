//! Outputs are checked before the computation and written all or none: a run that fails on one
//! output leaves no other behind, so it can simply be run again.

use std::fs;
use std::path::Path;

use crate::common::*;

/// The one JSON report of a run with `--json`.
fn report(out: &std::process::Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    let first = lines.next().expect("one JSON report");
    assert!(lines.next().is_none(), "{text}");
    serde_json::from_str(first).unwrap()
}

/// A 4×4 RGB PNG to pack into.
fn small_rgb(dir: &Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    image::RgbImage::from_pixel(4, 4, image::Rgb([10, 20, 30]))
        .save(&path)
        .unwrap();
    path
}

#[test]
fn an_existing_height_output_leaves_no_ao_behind() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "rock_n.png", 16, 16);
    let height = put(t.path(), "h.png", b"precious");
    let out = aomap()
        .arg(&input)
        .arg("-o")
        .arg(t.path().join("out.png"))
        .arg("--height-out")
        .arg(&height)
        .output()
        .unwrap();
    assert_one_error(&out, 1, &["h.png", "exists"]);
    assert_eq!(entries(t.path()), vec!["h.png", "rock_n.png"]);
    assert_eq!(fs::read(&height).unwrap(), b"precious");

    // With the obstacle gone, the same command succeeds: nothing of the failed run is in the way.
    fs::remove_file(&height).unwrap();
    let out = aomap()
        .arg(&input)
        .arg("-o")
        .arg(t.path().join("out.png"))
        .arg("--height-out")
        .arg(&height)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert_eq!(entries(t.path()), vec!["h.png", "out.png", "rock_n.png"]);
}

#[test]
fn an_existing_bent_normals_output_leaves_nothing_behind() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "rock_n.png", 16, 16);
    put(t.path(), "bent.png", b"precious");
    let out = aomap()
        .arg(&input)
        .args(["--method", "horizon", "--radius", "4", "--directions", "4"])
        .arg("-o")
        .arg(t.path().join("out.png"))
        .arg("--height-out")
        .arg(t.path().join("h.exr"))
        .arg("--bent-normals-out")
        .arg(t.path().join("bent.png"))
        .output()
        .unwrap();
    assert_one_error(&out, 1, &["bent.png", "exists"]);
    assert_eq!(entries(t.path()), vec!["bent.png", "rock_n.png"]);
}

#[test]
fn a_refused_bent_normals_format_is_a_usage_error_before_any_work() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "rock_n.png", 16, 16);
    let out = aomap()
        .arg(&input)
        .args(["--method", "horizon", "--radius", "4"])
        .arg("-o")
        .arg(t.path().join("out.png"))
        .arg("--bent-normals-out")
        .arg(t.path().join("x.dds"))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["x.dds", "DDS"]);
    assert_eq!(entries(t.path()), vec!["rock_n.png"]);
}

#[test]
fn a_missing_folder_for_the_height_leaves_no_ao_behind() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "rock_n.png", 16, 16);
    let out = aomap()
        .arg(&input)
        .arg("-o")
        .arg(t.path().join("out.png"))
        .arg("--height-out")
        .arg(t.path().join("nodir/h.png"))
        .arg("--json")
        .output()
        .unwrap();
    assert_one_error(&out, 1, &["h.png", "does not exist"]);
    assert_eq!(entries(t.path()), vec!["rock_n.png"]);
    // Found before the input was even read.
    assert_eq!(report(&out)["ms"]["compute"], 0.0);
}

#[test]
fn an_output_named_twice_is_a_usage_error() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "rock_n.png", 16, 16);
    let out = aomap()
        .arg(&input)
        .arg("-o")
        .arg(t.path().join("out.png"))
        .arg("--height-out")
        .arg(t.path().join("./out.png"))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["--height-out", "out.png"]);
    let out = aomap()
        .arg(&input)
        .arg("--pack-into")
        .arg(&input)
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["--pack-into", "rock_n.png", "input"]);
    assert_eq!(entries(t.path()), vec!["rock_n.png"]);
}

#[test]
fn packing_targets_are_checked_before_the_computation() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "rock_n.png", 16, 16);
    let run = |extra: &[&str], target: &Path| {
        aomap()
            .arg(&input)
            .args(["--method", "raytrace", "--rays", "64", "--json"])
            .args(extra)
            .arg("--pack-into")
            .arg(target)
            .output()
            .unwrap()
    };
    // A size mismatch.
    let small = small_rgb(t.path(), "small.png");
    let before = fs::read(&small).unwrap();
    let out = run(&[], &small);
    assert_one_error(&out, 1, &["small.png", "4x4", "16x16"]);
    assert_eq!(report(&out)["ms"]["compute"], 0.0);
    assert_eq!(fs::read(&small).unwrap(), before);

    // A channel the file does not have.
    let rgb = t.path().join("rgb.png");
    image::RgbImage::from_pixel(16, 16, image::Rgb([1, 2, 3]))
        .save(&rgb)
        .unwrap();
    let out = run(&["--channel", "a"], &rgb);
    assert_one_error(&out, 1, &["rgb.png", "'a'"]);
    assert_eq!(report(&out)["ms"]["compute"], 0.0);

    // A JPEG, refused by its contents.
    let jpg = t.path().join("orm.jpg");
    image::RgbImage::from_pixel(16, 16, image::Rgb([200, 100, 0]))
        .save(&jpg)
        .unwrap();
    let out = run(&[], &jpg);
    assert_one_error(&out, 1, &["orm.jpg", "lossy"]);
    assert_eq!(report(&out)["ms"]["compute"], 0.0);

    // A new OpenEXR file is refused from the arguments alone.
    let out = aomap()
        .arg(&input)
        .arg("--pack-into")
        .arg(t.path().join("new.exr"))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["new.exr", "OpenEXR"]);
    assert!(!t.path().join("new.exr").exists());
}

#[test]
fn sixteen_bit_tga_is_a_usage_error() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "x_n.png", 4, 4);
    let out = aomap()
        .arg(&input)
        .args(["--bits", "16", "-o"])
        .arg(t.path().join("x.tga"))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["x.tga", "16-bit"]);
    assert!(!t.path().join("x.tga").exists());
    // A height field in TGA is written at 8 bits whatever --bits says.
    aomap()
        .arg(&input)
        .args(["--bits", "16", "-o"])
        .arg(t.path().join("x.png"))
        .arg("--height-out")
        .arg(t.path().join("h.tga"))
        .assert()
        .success();
}
