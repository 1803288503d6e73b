//! Option values and messages: negative numbers, ranges checked whatever the method, values
//! printed as typed, no NaN, and `aomap height`'s own options.

use crate::common::*;

#[test]
fn negative_numbers_are_values_refused_with_their_range() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    for (flag, value, needle) in [
        ("--step", "-1", "invalid step = -1"),
        ("--radius", "-3", "invalid radius = -3"),
        ("--gamma", "-1", "invalid gamma = -1"),
        ("--mix", "-0.5", "invalid mix = -0.5"),
        ("--min-nz", "-0.1", "invalid min_nz = -0.1"),
        ("--strength", "-1", "invalid strength = -1"),
        ("--height-scale", "-2", "invalid height_scale = -2"),
        (
            "--directions",
            "-2",
            "invalid directions = -2: must be between 1 and 4096",
        ),
        ("--rays", "-1", "invalid rays = -1: must be at least 1"),
    ] {
        let out = aomap().arg(&input).args([flag, value]).output().unwrap();
        let line = assert_one_error(&out, 2, &[needle]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!stderr.contains("unexpected argument"), "{flag}: {stderr}");
        assert!(!stderr.contains("tip:"), "{flag}: {stderr}");
        assert!(line.len() < 120, "{line}");
    }
    assert_eq!(entries(t.path()), vec!["a_n.png"]);
}

#[test]
fn every_setting_is_checked_whatever_the_method() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    for method in ["differential", "horizon", "raytrace", "combined"] {
        for args in [
            &["--mix", "1.5"][..],
            &["--strength", "-1"],
            &["--step", "0"],
            &["--directions", "5000"],
            &["--rays", "0"],
        ] {
            let out = aomap()
                .arg(&input)
                .args(["--method", method])
                .args(args)
                .output()
                .unwrap();
            assert_one_error(&out, 2, &["invalid"]);
        }
    }
    let out = aomap()
        .arg(&input)
        .args(["--mix", "1.5", "--method", "combined"])
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["invalid mix = 1.5: must be between 0 and 1"]);
    assert_eq!(entries(t.path()), vec!["a_n.png"]);
}

#[test]
fn messages_print_values_as_typed() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    let out = aomap()
        .arg(&input)
        .args(["--black", "0.3", "--white", "0.2"])
        .output()
        .unwrap();
    let line = assert_one_error(&out, 2, &["invalid white point = 0.2: "]);
    assert!(!line.contains("0.2000"), "{line}");
}

#[test]
fn a_flat_map_reports_no_evidence_rather_than_nan() {
    let t = tempfile::tempdir().unwrap();
    let flat = t.path().join("flat_n.png");
    image::RgbImage::from_pixel(16, 16, image::Rgb([128, 128, 255]))
        .save(&flat)
        .unwrap();
    let out = aomap()
        .arg(&flat)
        .args([
            "--method", "horizon", "--radius", "4", "--wrap", "auto", "-v",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.to_lowercase().contains("nan"), "{stderr}");
    assert!(
        stderr.contains("horizontal no evidence, vertical no evidence"),
        "{stderr}"
    );
}

#[test]
fn help_says_which_methods_read_each_setting() {
    let out = aomap().arg("--help").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "Differential, combined: sampling distance",
        "Differential, combined: depth of the differential",
        "Horizon, raytrace, combined: largest distance",
        "Raytrace: cosine-weighted rays",
        "Combined: weight of the differential term",
        "[default: 32]",
        "--skip-existing",
        "--include",
        "--exclude",
    ] {
        assert!(text.contains(needle), "{needle} missing from --help");
    }
}

#[test]
fn height_takes_only_its_own_options_and_the_batch_ones() {
    let out = aomap().args(["height", "--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for absent in [
        "--step",
        "--strength",
        "--method",
        "--radius",
        "--rays",
        "--mix",
        "--black",
        "--gamma",
        "--invert",
        "--bits",
        "--suffix",
        "--pack-into",
    ] {
        assert!(!text.contains(absent), "{absent} in `aomap height --help`");
    }
    for present in [
        "--quiet",
        "--verbose",
        "--json",
        "--out-dir",
        "--min-nz",
        "--height-scale",
        "--wrap",
        "dds",
    ] {
        assert!(
            text.contains(present),
            "{present} missing from `aomap height --help`"
        );
    }

    let t = tempfile::tempdir().unwrap();
    normal_map(t.path(), "a_n.png", 12, 10);
    normal_map(t.path(), "b_n.png", 12, 10);
    let out = aomap()
        .arg("height")
        .arg(format!("{}/*_n.png", t.path().display()))
        .args(["-q", "-v", "--json", "--convention", "opengl"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let reports: Vec<serde_json::Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(reports.len(), 2);
    assert!(reports
        .iter()
        .all(|r| r["ok"] == true && r["method"] == "height"));
    assert!(t.path().join("a_height.png").is_file());
    assert!(t.path().join("b_height.png").is_file());
    // A DDS height is written (R16).
    let out = aomap()
        .arg("height")
        .arg(t.path().join("a_n.png"))
        .arg("-o")
        .arg(t.path().join("h.dds"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    // Options of the AO run are refused.
    let out = aomap()
        .arg("height")
        .arg(t.path().join("a_n.png"))
        .args(["--strength", "2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}
