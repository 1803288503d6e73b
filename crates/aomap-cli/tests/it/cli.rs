//! End-to-end tests of the `aomap` command: inputs, output naming and formats, presets, every
//! failure's one-line report and the exit statuses.

use std::fs;

use crate::common::*;
use aomap::Convention;
use aomap_io::BitDepth as Bits;
use aomap_pipeline::{compute_ao, Settings};
use image::DynamicImage;
use predicates::prelude::*;

// ---------------------------------------------------------------------------------------------
// The result itself

#[test]
fn single_file_is_written_next_to_the_input() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "Bricks_NormalGL.png", 16, 12);
    let out = aomap()
        .args(["--method", "differential"])
        .arg(&input)
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    assert_eq!(
        entries(t.path()),
        vec!["Bricks_NormalGL.png", "Bricks_ao.png"]
    );
    let lines = stderr_lines(&out);
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(
        predicate::str::is_match(r"^1 written, 0 failed in \d+\.\d\d s$")
            .unwrap()
            .eval(&lines[0]),
        "{lines:?}"
    );
    let img = image::open(t.path().join("Bricks_ao.png")).unwrap();
    assert!(
        matches!(img, DynamicImage::ImageLuma8(_)),
        "{:?}",
        img.color()
    );
    assert_eq!((img.width(), img.height()), (16, 12));
}

#[test]
fn written_ao_equals_compute_ao_quantised() {
    let t = tempfile::tempdir().unwrap();
    let (w, h) = (23, 17);
    let input = normal_map(t.path(), "rock_n.png", w, h);
    let args = [
        "--strength",
        "3",
        "--step",
        "1.5",
        "--wrap",
        "clamp",
        "--gamma",
        "1.3",
        "--black",
        "0.05",
    ];
    aomap().arg(&input).args(args).assert().success();

    let settings = Settings {
        strength: 3.0,
        step: 1.5,
        wrap: aomap_pipeline::OrAuto::Fixed(aomap::Wrap::Clamp),
        post: aomap_pipeline::PostSettings {
            gamma: 1.3,
            black: 0.05,
            ..Default::default()
        },
        ..Settings::default()
    };
    let ao = compute_ao(&settings, &bumpy_packed(w, h, Convention::OpenGl)).unwrap();
    assert!(
        ao.data().iter().any(|&v| v < 0.95),
        "the test map must have some occlusion"
    );
    let written = image::open(t.path().join("rock_ao.png"))
        .unwrap()
        .into_luma8();
    assert_eq!(written.into_raw(), ao.to_u8());

    // 16-bit and EXR keep the same values at their precision.
    aomap()
        .arg(&input)
        .args(args)
        .args(["--bits", "16", "-o"])
        .arg(t.path().join("rock16.png"))
        .assert()
        .success();
    let written = image::open(t.path().join("rock16.png"))
        .unwrap()
        .into_luma16();
    assert_eq!(written.into_raw(), ao.to_u16());

    aomap()
        .arg(&input)
        .args(args)
        .arg("-o")
        .arg(t.path().join("rock.exr"))
        .assert()
        .success();
    let (ew, eh, _, values) = read_exr_scalar(&t.path().join("rock.exr"));
    assert_eq!((ew, eh), (w as usize, h as usize));
    assert_eq!(values, ao.data());
}

#[test]
fn directx_convention_changes_the_result_as_compute_ao_does() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "wall_NormalDX.png", 12, 12);
    aomap()
        .arg(&input)
        .args(["--convention", "directx", "--strength", "4"])
        .assert()
        .success();
    let settings = Settings {
        convention: Convention::DirectX.into(),
        strength: 4.0,
        ..Settings::default()
    };
    let ao = compute_ao(&settings, &bumpy_packed(12, 12, Convention::DirectX)).unwrap();
    let written = image::open(t.path().join("wall_ao.png"))
        .unwrap()
        .into_luma8();
    assert_eq!(written.into_raw(), ao.to_u8());
}

// ---------------------------------------------------------------------------------------------
// Output names and formats

#[test]
fn outputs_are_named_after_inputs_without_normal_suffixes() {
    let t = tempfile::tempdir().unwrap();
    let inputs = [
        ("Bricks_NormalGL.jpg", "Bricks_ao.png"),
        ("Wall_NormalDX.png", "Wall_ao.png"),
        ("metal_nrm.tga", "metal_ao.png"),
        ("wood_NOR_GL.tif", "wood_ao.png"),
        ("tile_nor_dx.bmp", "tile_ao.png"),
        ("moss_n.png", "moss_ao.png"),
        ("sand_Normal.png", "sand_ao.png"),
        ("plain.png", "plain_ao.png"),
    ];
    let mut cmd = aomap();
    for (name, _) in inputs {
        cmd.arg(normal_map(t.path(), name, 8, 8));
    }
    let out = cmd.output().unwrap();
    assert!(out.status.success(), "{out:?}");
    for (name, expected) in inputs {
        assert!(t.path().join(expected).is_file(), "{name} -> {expected}");
    }
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("8 written, 0 failed in "));
}

#[test]
fn suffix_option_names_outputs() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "crate_normal.png", 8, 8);
    aomap()
        .arg(&input)
        .args(["--suffix", "_occlusion"])
        .assert()
        .success();
    assert!(t.path().join("crate_occlusion.png").is_file());
}

#[test]
fn out_dir_receives_the_outputs() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("src");
    let dst = t.path().join("dst");
    fs::create_dir_all(&src).unwrap();
    fs::create_dir_all(&dst).unwrap();
    let a = normal_map(&src, "a_normal.png", 8, 8);
    let b = normal_map(&src, "b_nrm.png", 8, 8);
    aomap()
        .arg(&a)
        .arg(&b)
        .arg("--out-dir")
        .arg(&dst)
        .assert()
        .success();
    assert_eq!(entries(&dst), vec!["a_ao.png", "b_ao.png"]);
    assert_eq!(entries(&src), vec!["a_normal.png", "b_nrm.png"]);
}

#[test]
fn out_dir_mirrors_the_subfolders_of_a_recursive_scan() {
    let t = tempfile::tempdir().unwrap();
    let src = t.path().join("src");
    let dst = t.path().join("dst");
    fs::create_dir_all(src.join("walls")).unwrap();
    fs::create_dir_all(src.join("floors/old")).unwrap();
    fs::create_dir_all(&dst).unwrap();
    // The same file name in two folders: two outputs, not a collision.
    normal_map(&src.join("walls"), "stone_n.png", 8, 8);
    normal_map(&src.join("floors/old"), "stone_n.png", 8, 8);
    normal_map(&src, "top_n.png", 8, 8);
    aomap()
        .arg(&src)
        .arg("-r")
        .arg("--out-dir")
        .arg(&dst)
        .assert()
        .success();
    assert!(dst.join("top_ao.png").is_file());
    assert!(dst.join("walls/stone_ao.png").is_file());
    assert!(dst.join("floors/old/stone_ao.png").is_file());
    assert_eq!(entries(&src.join("walls")), vec!["stone_n.png"]);
}

#[test]
fn output_format_follows_the_extension() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "x_n.png", 10, 6);
    let run = |name: &str, bits: &str| {
        aomap()
            .arg(&input)
            .args(["--bits", bits, "-o"])
            .arg(t.path().join(name))
            .assert()
            .success();
        image::open(t.path().join(name)).unwrap()
    };
    let cases = [
        ("a8.png", "8", image::ColorType::L8),
        ("a16.png", "16", image::ColorType::L16),
        ("a8.tif", "8", image::ColorType::L8),
        ("a16.tiff", "16", image::ColorType::L16),
        ("a8.tga", "8", image::ColorType::L8),
    ];
    for (name, bits, color) in cases {
        let img = run(name, bits);
        assert_eq!((img.width(), img.height()), (10, 6), "{name}");
        assert_eq!(img.color(), color, "{name}");
    }
    aomap()
        .arg(&input)
        .arg("-o")
        .arg(t.path().join("a.exr"))
        .assert()
        .success();
    let (w, h, channels, values) = read_exr_scalar(&t.path().join("a.exr"));
    assert_eq!((w, h), (10, 6));
    assert_eq!(channels.len(), 1, "{channels:?}");
    assert!(values.iter().all(|v| (0.0..=1.0).contains(v)));
    // Uppercase extensions work too.
    let img = run("UP.PNG", "8");
    assert_eq!(img.color(), image::ColorType::L8);
}

// ---------------------------------------------------------------------------------------------
// Overwriting

#[test]
fn existing_output_is_untouched_without_overwrite() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    let existing = put(t.path(), "a_ao.png", b"precious bytes");
    let out = aomap().arg(&input).output().unwrap();
    let line = assert_one_error(&out, 1, &["a_ao.png", "exists"]);
    assert!(line.contains("--overwrite"), "{line}");
    assert_eq!(fs::read(&existing).unwrap(), b"precious bytes");
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("0 written, 1 failed in "));

    aomap().arg(&input).arg("--overwrite").assert().success();
    let img = image::open(&existing).unwrap();
    assert_eq!((img.width(), img.height()), (8, 8));
    assert_eq!(entries(t.path()), vec!["a_ao.png", "a_n.png"]);
}

// ---------------------------------------------------------------------------------------------
// Inputs: directories, recursion, patterns

#[test]
fn directory_inputs_take_image_files_and_r_descends() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path().join("tex");
    fs::create_dir_all(d.join("sub")).unwrap();
    normal_map(&d, "a_normal.png", 8, 8);
    normal_map(&d, "b_nrm.jpg", 8, 8);
    normal_map(&d.join("sub"), "c_n.tga", 8, 8);
    put(&d, "readme.txt", b"not an image, not an input");

    aomap()
        .args(["--method", "differential"])
        .arg(&d)
        .assert()
        .success()
        .stderr(predicate::str::starts_with("2 written, 0 failed in "));
    assert_eq!(
        entries(&d),
        vec![
            "a_ao.png",
            "a_normal.png",
            "b_ao.png",
            "b_nrm.jpg",
            "readme.txt",
            "sub"
        ]
    );
    assert_eq!(entries(&d.join("sub")), vec!["c_n.tga"]);

    // A second, recursive run: the earlier outputs are neither inputs nor replaced (they are
    // skipped and counted).
    aomap()
        .arg(&d)
        .arg("-r")
        .assert()
        .code(1)
        .stderr(predicate::str::contains(
            "1 written, 2 failed, 2 skipped in ",
        ));
    assert_eq!(entries(&d.join("sub")), vec!["c_ao.png", "c_n.tga"]);
    assert!(!d.join("a_ao_ao.png").exists());
}

#[test]
fn glob_patterns_expand() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    normal_map(d, "a_n.png", 8, 8);
    normal_map(d, "b_n.png", 8, 8);
    normal_map(d, "c_n.tga", 8, 8);
    let pattern = format!("{}/*_n.png", d.display());
    aomap()
        .args(["--method", "differential"])
        .arg(&pattern)
        .assert()
        .success()
        .stderr(predicate::str::starts_with("2 written, 0 failed"));
    assert!(d.join("a_ao.png").is_file());
    assert!(d.join("b_ao.png").is_file());
    assert!(!d.join("c_ao.png").exists());

    let out = aomap()
        .arg(format!("{}/*.exr", d.display()))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["*.exr", "matches no"]);
}

#[test]
fn repeated_inputs_are_processed_once() {
    let t = tempfile::tempdir().unwrap();
    let a = normal_map(t.path(), "a_n.png", 8, 8);
    aomap()
        .args(["--method", "differential"])
        .arg(&a)
        .arg(t.path())
        .arg(format!("{}/*.png", t.path().display()))
        .assert()
        .success()
        .stderr(predicate::str::starts_with("1 written, 0 failed"));
}

// ---------------------------------------------------------------------------------------------
// Failures: one line each, naming the file

#[test]
fn missing_input() {
    let t = tempfile::tempdir().unwrap();
    let out = aomap().arg(t.path().join("nope_n.png")).output().unwrap();
    assert_one_error(&out, 1, &["nope_n.png", "no such file"]);
    assert!(entries(t.path()).is_empty());
}

#[test]
fn unreadable_input() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let t = tempfile::tempdir().unwrap();
        let input = normal_map(t.path(), "locked_n.png", 8, 8);
        fs::set_permissions(&input, fs::Permissions::from_mode(0o000)).unwrap();
        if fs::read(&input).is_ok() {
            eprintln!("skipping: permission bits do not stop reads here (running as root?)");
            return;
        }
        let out = aomap().arg(&input).output().unwrap();
        assert_one_error(&out, 1, &["locked_n.png", "cannot read"]);
    }
}

#[test]
fn not_an_image() {
    let t = tempfile::tempdir().unwrap();
    let input = put(t.path(), "notes_n.png", b"just some text\n");
    let out = aomap().arg(&input).output().unwrap();
    assert_one_error(&out, 1, &["notes_n.png", "not an image"]);
}

#[test]
fn truncated_input() {
    let t = tempfile::tempdir().unwrap();
    let png = png_bytes(32, 32);
    let input = put(t.path(), "cut_n.png", &png[..png.len() / 2]);
    let out = aomap().arg(&input).output().unwrap();
    assert_one_error(&out, 1, &["cut_n.png", "truncated or corrupt"]);
    assert!(!t.path().join("cut_ao.png").exists());
}

#[test]
fn unsupported_format() {
    let t = tempfile::tempdir().unwrap();
    let input = put(t.path(), "anim_n.gif", GIF);
    let out = aomap().arg(&input).output().unwrap();
    assert_one_error(&out, 1, &["anim_n.gif", "unsupported"]);
}

#[test]
fn single_channel_input() {
    let t = tempfile::tempdir().unwrap();
    let input = grey_png(t.path(), "height.png");
    let out = aomap().arg(&input).output().unwrap();
    assert_one_error(&out, 1, &["height.png", "single-channel"]);
    assert!(!t.path().join("height_ao.png").exists());
}

#[test]
fn too_many_pixels() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "big_n.png", 16, 16);
    let out = aomap()
        .arg(&input)
        .args(["--max-pixels", "255"])
        .output()
        .unwrap();
    assert_one_error(&out, 1, &["big_n.png", "too many pixels", "16x16"]);
    aomap()
        .arg(&input)
        .args(["--max-pixels", "256"])
        .assert()
        .success();
}

#[test]
fn output_directory_missing() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    let target = t.path().join("no/such/dir/a.png");
    let out = aomap().arg(&input).arg("-o").arg(&target).output().unwrap();
    assert_one_error(&out, 1, &["a.png", "does not exist"]);
    // A missing --out-dir is created (with its parents).
    aomap()
        .arg(&input)
        .arg("--out-dir")
        .arg(t.path().join("new/out"))
        .assert()
        .success();
    assert!(t.path().join("new/out/a_ao.png").is_file());
    // A file in the way of --out-dir is a usage error.
    put(t.path(), "file", b"x");
    let out = aomap()
        .arg(&input)
        .arg("--out-dir")
        .arg(t.path().join("file"))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["file", "not a directory"]);
}

#[test]
fn output_directory_not_writable_leaves_nothing_behind() {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let t = tempfile::tempdir().unwrap();
        let input = normal_map(t.path(), "a_n.png", 8, 8);
        let locked = t.path().join("locked");
        fs::create_dir(&locked).unwrap();
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o555)).unwrap();
        if permissions_ignored(&locked) {
            eprintln!(
                "skipping the unwritable-directory assertion: permission bits do not stop \
                 writes here (running as root?)"
            );
            fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).unwrap();
            return;
        }
        let out = aomap()
            .arg(&input)
            .arg("--out-dir")
            .arg(&locked)
            .output()
            .unwrap();
        fs::set_permissions(&locked, fs::Permissions::from_mode(0o755)).unwrap();
        assert_one_error(&out, 1, &["a_ao.png", "cannot write"]);
        assert!(entries(&locked).is_empty(), "{:?}", entries(&locked));
    }
}

#[test]
fn a_directory_in_the_way_of_the_output_is_reported_and_kept() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    fs::create_dir(t.path().join("a_ao.png")).unwrap();
    let out = aomap().arg(&input).arg("--overwrite").output().unwrap();
    assert_one_error(&out, 1, &["a_ao.png"]);
    assert!(t.path().join("a_ao.png").is_dir());
    assert_eq!(entries(t.path()), vec!["a_ao.png", "a_n.png"]);
}

#[test]
fn output_never_replaces_an_input() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    let before = fs::read(&input).unwrap();
    let out = aomap()
        .arg(&input)
        .arg("--overwrite")
        .arg("-o")
        .arg(t.path().join(".").join("a_n.png"))
        .output()
        .unwrap();
    assert_one_error(&out, 1, &["a_n.png", "replace an input"]);
    assert_eq!(fs::read(&input).unwrap(), before);

    // An empty suffix maps `plain.png` onto itself.
    let plain = normal_map(t.path(), "plain.png", 8, 8);
    let before = fs::read(&plain).unwrap();
    let out = aomap()
        .arg(&plain)
        .args(["--suffix", "", "--overwrite"])
        .output()
        .unwrap();
    assert_one_error(&out, 1, &["plain.png", "replace an input"]);
    assert_eq!(fs::read(&plain).unwrap(), before);
}

#[test]
fn two_inputs_with_the_same_output() {
    let t = tempfile::tempdir().unwrap();
    let a = normal_map(t.path(), "rock_normal.png", 8, 8);
    let b = normal_map(t.path(), "rock_nrm.jpg", 8, 8);
    let out = aomap().arg(&a).arg(&b).arg("--overwrite").output().unwrap();
    let line = assert_one_error(&out, 1, &["rock_nrm.jpg", "rock_ao.png", "rock_normal.png"]);
    assert!(
        line.starts_with(&format!("error: {}", b.display())),
        "{line}"
    );
    assert!(t.path().join("rock_ao.png").is_file());
    assert!(stderr_lines(&out)
        .last()
        .unwrap()
        .starts_with("1 written, 1 failed in "));
}

#[test]
fn a_bad_file_in_a_batch_does_not_stop_the_others() {
    let t = tempfile::tempdir().unwrap();
    let d = t.path();
    normal_map(d, "a_n.png", 8, 8);
    normal_map(d, "b_n.png", 8, 8);
    normal_map(d, "c_n.tga", 8, 8);
    put(d, "broken_n.png", b"\x89PNG\r\n\x1a\n garbage");
    let out = aomap().arg(d).args(["-j", "2"]).output().unwrap();
    assert_one_error(&out, 1, &["broken_n.png"]);
    for name in ["a_ao.png", "b_ao.png", "c_ao.png"] {
        assert!(d.join(name).is_file(), "{name}");
    }
    assert!(!d.join("broken_ao.png").exists());
    let summary = stderr_lines(&out).last().unwrap().clone();
    assert!(
        predicate::str::is_match(r"^3 written, 1 failed in \d+\.\d\d s$")
            .unwrap()
            .eval(&summary),
        "{summary}"
    );
}

#[test]
fn quiet_prints_only_errors() {
    let t = tempfile::tempdir().unwrap();
    let a = normal_map(t.path(), "a_n.png", 8, 8);
    aomap()
        .args(["--method", "differential"])
        .arg(&a)
        .arg("-q")
        .assert()
        .success()
        .stderr(predicate::str::is_empty());
    let out = aomap()
        .arg(&a)
        .arg(t.path().join("missing.png"))
        .arg("-q")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(stderr_lines(&out).len(), 2, "{:?}", stderr_lines(&out));
    assert_eq!(error_lines(&out).len(), 2);
}

#[test]
fn successful_runs_leave_no_temporary_files() {
    let t = tempfile::tempdir().unwrap();
    for i in 0..6 {
        normal_map(t.path(), &format!("m{i}_n.png"), 9, 7);
    }
    aomap().arg(t.path()).assert().success();
    let names = entries(t.path());
    assert_eq!(names.len(), 12, "{names:?}");
    assert!(names
        .iter()
        .all(|n| n.ends_with("_n.png") || n.ends_with("_ao.png")));
}

// ---------------------------------------------------------------------------------------------
// Presets

#[test]
fn preset_values_are_used_and_flags_win() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "p_n.png", 12, 10);
    let preset = put(
        t.path(),
        "studio.toml",
        b"strength = 5.0\nstep = 2.0\n[post]\ninvert = true\n[output]\nsuffix = \"_occ\"\nbits = 16\n",
    );
    aomap()
        .arg(&input)
        .arg("--preset")
        .arg(&preset)
        .assert()
        .success();
    let from_preset = Settings::from_toml_file(&preset).unwrap();
    assert_eq!(from_preset.output.bits, Bits::Sixteen);
    let ao = compute_ao(&from_preset, &bumpy_packed(12, 10, Convention::OpenGl)).unwrap();
    let written = image::open(t.path().join("p_occ.png")).unwrap();
    assert_eq!(written.color(), image::ColorType::L16);
    assert_eq!(written.into_luma16().into_raw(), ao.to_u16());

    // Flags win over the preset; the rest of the preset still applies.
    aomap()
        .arg(&input)
        .arg("--preset")
        .arg(&preset)
        .args(["--strength", "2", "--bits", "8", "--suffix", "_flag"])
        .assert()
        .success();
    let mixed = Settings {
        strength: 2.0,
        output: aomap_pipeline::OutputSettings {
            bits: Bits::Eight,
            suffix: "_flag".into(),
            ..from_preset.output.clone()
        },
        ..from_preset.clone()
    };
    let ao = compute_ao(&mixed, &bumpy_packed(12, 10, Convention::OpenGl)).unwrap();
    let written = image::open(t.path().join("p_flag.png")).unwrap();
    assert_eq!(written.color(), image::ColorType::L8);
    assert_eq!(written.into_luma8().into_raw(), ao.to_u8());

    // `--invert=false` turns off the preset's invert.
    aomap()
        .arg(&input)
        .arg("--preset")
        .arg(&preset)
        .args(["--invert=false", "--suffix", "_plain"])
        .assert()
        .success();
    let plain = Settings {
        post: aomap_pipeline::PostSettings {
            invert: false,
            ..from_preset.post.clone()
        },
        output: aomap_pipeline::OutputSettings {
            suffix: "_plain".into(),
            ..from_preset.output.clone()
        },
        ..from_preset.clone()
    };
    let ao = compute_ao(&plain, &bumpy_packed(12, 10, Convention::OpenGl)).unwrap();
    let written = image::open(t.path().join("p_plain.png")).unwrap();
    assert_eq!(written.into_luma16().into_raw(), ao.to_u16());
}

#[test]
fn preset_subcommand_prints_defaults_that_parse_back() {
    let out = aomap().arg("preset").output().unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(Settings::from_toml(&text).unwrap(), Settings::default());
    for key in [
        "method",
        "step",
        "strength",
        "wrap",
        "convention",
        "black",
        "white",
        "gamma",
        "invert",
        "bits",
        "compression",
        "suffix",
        "max_pixels",
    ] {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{key} = "))),
            "{key} missing from:\n{text}"
        );
    }
}

#[test]
fn preset_subcommand_prints_resolved_settings() {
    let t = tempfile::tempdir().unwrap();
    let preset = put(t.path(), "base.toml", b"step = 3.0\n[post]\ngamma = 2.2\n");
    let out = aomap()
        .arg("preset")
        .arg("--preset")
        .arg(&preset)
        .args([
            "--strength",
            "0.1",
            "--wrap",
            "clamp",
            "--convention",
            "directx",
            "--invert",
            "--compression",
            "best",
            "--max-pixels",
            "1000",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{out:?}");
    let text = String::from_utf8(out.stdout).unwrap();
    let s = Settings::from_toml(&text).unwrap();
    assert_eq!(s.step, 3.0);
    assert_eq!(s.strength, 0.1);
    assert_eq!(s.wrap, aomap_pipeline::OrAuto::Fixed(aomap::Wrap::Clamp));
    assert_eq!(s.convention, Convention::DirectX.into());
    assert_eq!(s.post.gamma, 2.2);
    assert!(s.post.invert);
    assert_eq!(s.output.compression, aomap_io::Compression::Best);
    assert_eq!(s.output.max_pixels, 1000);
    assert!(text.contains("strength = 0.1\n"), "{text}");
}

#[test]
fn unknown_preset_keys_are_rejected() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    let preset = put(t.path(), "typo.toml", b"step = 2.0\nstrenght = 3.0\n");
    let out = aomap()
        .arg(&input)
        .arg("--preset")
        .arg(&preset)
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["typo.toml", "strenght", "line 2"]);
    assert!(!t.path().join("a_ao.png").exists());

    let preset = put(t.path(), "nested.toml", b"[output]\nformat = \"png\"\n");
    let out = aomap()
        .arg("preset")
        .arg("--preset")
        .arg(&preset)
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["nested.toml", "format"]);
}

#[test]
fn bad_presets_are_usage_errors() {
    let t = tempfile::tempdir().unwrap();
    let input = normal_map(t.path(), "a_n.png", 8, 8);
    let out = aomap()
        .arg(&input)
        .arg("--preset")
        .arg(t.path().join("missing.toml"))
        .output()
        .unwrap();
    assert_one_error(&out, 2, &["missing.toml"]);
    for (name, text) in [
        ("syntax.toml", "step = [\n"),
        ("range.toml", "step = 0.0\n"),
        ("method.toml", "method = \"magic\"\n"),
    ] {
        let preset = put(t.path(), name, text.as_bytes());
        let out = aomap()
            .arg(&input)
            .arg("--preset")
            .arg(&preset)
            .output()
            .unwrap();
        assert_one_error(&out, 2, &[name]);
    }
    assert!(!t.path().join("a_ao.png").exists());
}

// ---------------------------------------------------------------------------------------------
// Usage errors

#[test]
fn usage_errors_exit_2() {
    let t = tempfile::tempdir().unwrap();
    let a = normal_map(t.path(), "a_n.png", 8, 8);
    let b = normal_map(t.path(), "b_n.png", 8, 8);
    let cases: Vec<Vec<std::ffi::OsString>> = vec![
        vec![],
        vec![
            a.clone().into(),
            b.clone().into(),
            "-o".into(),
            t.path().join("x.png").into(),
        ],
        vec![a.clone().into(), "-o".into(), t.path().join("x.jpg").into()],
        vec![a.clone().into(), "--bits".into(), "12".into()],
        vec![a.clone().into(), "--step".into(), "0".into()],
        vec![a.clone().into(), "--step".into(), "abc".into()],
        vec![a.clone().into(), "--white".into(), "-1".into()],
        vec![a.clone().into(), "--gamma".into(), "0".into()],
        vec![a.clone().into(), "--wrap".into(), "mirror".into()],
        vec![a.clone().into(), "--convention".into(), "up".into()],
        vec![a.clone().into(), "--method".into(), "magic".into()],
        vec![a.clone().into(), "--compression".into(), "max".into()],
        vec![a.clone().into(), "-j".into(), "0".into()],
        vec![a.clone().into(), "--max-pixels".into(), "0".into()],
        vec![a.clone().into(), "--suffix".into(), "a/b".into()],
        vec![a.clone().into(), "--no-such-flag".into()],
        vec![
            a.clone().into(),
            "-o".into(),
            t.path().join("x.png").into(),
            "--out-dir".into(),
            t.path().into(),
        ],
        vec![t.path().join("*.webp").into()],
        vec![t.path().join("[").into()],
    ];
    for args in cases {
        let out = aomap().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {out:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).starts_with("error:"),
            "{args:?}: {out:?}"
        );
    }
    assert_eq!(entries(t.path()), vec!["a_n.png", "b_n.png"]);
}

#[test]
fn empty_directory_is_a_usage_error() {
    let t = tempfile::tempdir().unwrap();
    put(t.path(), "notes.txt", b"x");
    let out = aomap().arg(t.path()).output().unwrap();
    assert_one_error(&out, 2, &["no image files"]);
}

#[test]
fn help_lists_examples_and_options() {
    let out = aomap().arg("--help").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for needle in [
        "Examples:",
        "--output",
        "--out-dir",
        "--method",
        "--step",
        "--strength",
        "--wrap",
        "--convention",
        "--bits",
        "--suffix",
        "--overwrite",
        "--recursive",
        "--jobs",
        "--quiet",
        "--black",
        "--white",
        "--gamma",
        "--invert",
        "--compression",
        "--max-pixels",
        "--preset",
        "preset",
    ] {
        assert!(text.contains(needle), "{needle} missing from --help");
    }
}

/// Ctrl-C in a batch: the files in flight finish, no more start, every output present is whole
/// (no temporary left), the summary says how many were not started, and the status is 130.
#[test]
fn ctrl_c_stops_a_batch_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let inputs = dir.path().join("in");
    std::fs::create_dir(&inputs).unwrap();
    for i in 0..12 {
        normal_map(&inputs, &format!("m{i:02}_normal.png"), 96, 96);
    }
    let out = dir.path().join("out");
    let child = std::process::Command::new(assert_cmd::cargo::cargo_bin("aomap"))
        .args([
            "--method", "raytrace", "--rays", "512", "--radius", "48", "-j", "1",
        ])
        .arg(&inputs)
        .arg("--out-dir")
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The output folder is made once Ctrl-C is handled; then the first file is under way.
    let started = std::time::Instant::now();
    while !out.exists() && started.elapsed() < std::time::Duration::from_secs(60) {
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let done = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&done.stderr);
    assert_eq!(done.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("not started (interrupted)"), "{stderr}");
    let written: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    assert!(written.len() < 12, "{written:?}");
    for path in &written {
        assert!(
            path.extension().is_some_and(|e| e == "png"),
            "a temporary was left: {}",
            path.display()
        );
        image::open(path).expect("every output present is whole");
    }
}

#[test]
fn a_run_removes_the_temporaries_killed_runs_left() {
    let dir = tempfile::tempdir().unwrap();
    let input = normal_map(dir.path(), "w_normal.png", 16, 12);
    let out = dir.path().join("out");
    std::fs::create_dir(&out).unwrap();
    let stale = out.join(".aomap-4294967295-k1ll3d.tmp");
    std::fs::write(&stale, b"half a file").unwrap();
    let run = aomap()
        .arg(&input)
        .arg("--out-dir")
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success());
    if std::path::Path::new("/proc/self").exists() {
        assert!(!stale.exists());
        assert!(String::from_utf8_lossy(&run.stderr).contains("removed 1 temporary files"));
    }
    assert!(out.join("w_ao.png").exists());
}
