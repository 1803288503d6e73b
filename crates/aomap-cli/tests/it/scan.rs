//! Directory and pattern scans over material sets: only the normal maps are taken, the other
//! maps are skipped and counted, named files are always processed; --skip-existing,
//! --include and --exclude.

use std::fs;
use std::path::Path;

use crate::common::*;

/// An 8-bit RGB map that is not a normal map: a packed occlusion/roughness/metal texture.
fn orm(dir: &Path, name: &str) -> std::path::PathBuf {
    let path = dir.join(name);
    image::RgbImage::from_fn(16, 16, |x, y| image::Rgb([240, (x * 9 + y) as u8, 0]))
        .save(&path)
        .unwrap();
    path
}

/// A folder of two material sets, as texture libraries ship them.
fn materials(root: &Path) {
    let rock = root.join("rock");
    let stone = root.join("stone");
    fs::create_dir_all(&rock).unwrap();
    fs::create_dir_all(&stone).unwrap();
    normal_map(&rock, "Rock_NormalGL.png", 16, 16);
    grey_png(&rock, "Rock_AmbientOcclusion.png");
    grey_png(&rock, "Rock_height.png");
    orm(&rock, "Rock_ORM.png");
    orm(&rock, "Rock_basecolor.png");
    normal_map(&stone, "normal.png", 16, 16);
    grey_png(&stone, "ao.png");
    // Names that say nothing: the contents decide.
    orm(&stone, "packed_source.png");
    grey_png(&stone, "detail_mask_source.png");
    normal_map(&stone, "detail.png", 16, 16);
}

#[test]
fn a_scan_takes_the_normal_maps_and_counts_the_others() {
    let t = tempfile::tempdir().unwrap();
    let mats = t.path().join("mats");
    materials(&mats);
    let out_dir = t.path().join("batch");
    let out = aomap()
        .args(["--method", "differential"])
        .arg(&mats)
        .arg("-r")
        .arg("--out-dir")
        .arg(&out_dir)
        .arg("-v")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(error_lines(&out).is_empty(), "{out:?}");
    let lines = stderr_lines(&out);
    assert!(
        lines
            .last()
            .unwrap()
            .starts_with("3 written, 0 failed, 7 skipped in "),
        "{lines:?}"
    );
    assert_eq!(entries(&out_dir.join("rock")), vec!["Rock_ao.png"]);
    assert_eq!(
        entries(&out_dir.join("stone")),
        vec!["detail_ao.png", "normal_ao.png"]
    );
    let skipped: Vec<&String> = lines.iter().filter(|l| l.contains(": skipped: ")).collect();
    assert_eq!(skipped.len(), 7, "{lines:?}");
    assert!(lines
        .iter()
        .any(|l| l.contains("packed_source.png: skipped: not a normal map: ")));
    assert!(lines
        .iter()
        .any(|l| l.contains("Rock_ORM.png: skipped: not a normal map (the name says 'orm')")));

    // Without -v the skipped files are only counted.
    let out = aomap()
        .args(["--method", "differential"])
        .arg(&mats)
        .arg("-r")
        .arg("--out-dir")
        .arg(t.path().join("quiet"))
        .output()
        .unwrap();
    assert_eq!(stderr_lines(&out).len(), 1, "{out:?}");
}

#[test]
fn a_file_named_explicitly_is_always_processed() {
    let t = tempfile::tempdir().unwrap();
    let packed = orm(t.path(), "Rock_ORM.png");
    let out = aomap()
        .arg(&packed)
        .arg("-o")
        .arg(t.path().join("x.png"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(t.path().join("x.png").is_file());
}

#[test]
fn height_outputs_are_not_inputs_of_the_next_run() {
    let t = tempfile::tempdir().unwrap();
    normal_map(t.path(), "Rock_normal.png", 16, 16);
    aomap().arg("height").arg(t.path()).assert().success();
    assert!(t.path().join("Rock_height.png").is_file());
    let out = aomap().arg(t.path()).output().unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("1 written, 0 failed, 1 skipped in "));
    // And `aomap height` skips the AO it did not write.
    let out = aomap()
        .arg("height")
        .arg(t.path())
        .arg("--overwrite")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("1 written, 0 failed, 2 skipped in "));
}

#[test]
fn skip_existing_resumes_a_batch() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("src");
    fs::create_dir(&src).unwrap();
    for name in ["a_n.png", "b_n.png", "c_n.png"] {
        normal_map(&src, name, 8, 8);
    }
    let dst = t.path().join("dst");
    fs::create_dir(&dst).unwrap();
    let kept = put(&dst, "b_ao.png", b"from an earlier run");
    let out = aomap()
        .arg(&src)
        .arg("--out-dir")
        .arg(&dst)
        .arg("--skip-existing")
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("2 written, 0 failed, 1 skipped in "));
    assert_eq!(fs::read(&kept).unwrap(), b"from an earlier run");
    assert_eq!(entries(&dst), vec!["a_ao.png", "b_ao.png", "c_ao.png"]);
    let out = aomap()
        .arg(&src)
        .arg("--out-dir")
        .arg(&dst)
        .args(["--skip-existing", "--overwrite"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn include_and_exclude_narrow_a_scan() {
    let t = tempfile::tempdir().unwrap();
    for name in ["wall_n.png", "floor_n.png", "floor_old_n.png", "roof_n.tga"] {
        normal_map(t.path(), name, 8, 8);
    }
    let out = aomap()
        .arg(t.path())
        .args(["--include", "FLOOR*", "--exclude", "*_old_*"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("1 written, 0 failed, 3 skipped in "));
    assert!(t.path().join("floor_ao.png").is_file());
    let out = aomap()
        .arg(t.path())
        .args(["--include", "["])
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["invalid pattern"]);
}
