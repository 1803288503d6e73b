//! Game-texture pipeline features end to end: DDS in and out, `--convention auto` and
//! `--wrap auto` with their reports, `--json` reports and presets holding the new options.

use std::fs;

use crate::common::*;
use aomap::{Convention, Wrap};
use aomap_synth::{generate, normals_from_height, Kind};

/// A cobblestone normal map written as an 8-bit PNG in the given convention.
fn cobbles(dir: &std::path::Path, name: &str, convention: Convention) -> std::path::PathBuf {
    let map = normals_from_height(&generate(Kind::Cobbles, 64, 48, 2), Wrap::Repeat);
    let img = image::RgbImage::from_raw(64, 48, map.to_rgb8(convention)).unwrap();
    let path = dir.join(name);
    img.save(&path).unwrap();
    path
}

/// The same texels as an uncompressed BGRA8 DDS (legacy header).
fn as_dds(png: &std::path::Path, out: &std::path::Path) {
    let img = image::open(png).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    let mut hd = [0u32; 31];
    hd[0] = 124;
    hd[1] = 0x100F;
    hd[2] = h;
    hd[3] = w;
    hd[18] = 32;
    hd[19] = 0x41;
    hd[21] = 32;
    hd[22..26].copy_from_slice(&[0xFF_0000, 0xFF00, 0xFF, 0xFF00_0000]);
    hd[26] = 0x1000;
    let mut bytes = b"DDS ".to_vec();
    bytes.extend(hd.iter().flat_map(|v| v.to_le_bytes()));
    bytes.extend(img.pixels().flat_map(|p| [p[2], p[1], p[0], 255]));
    fs::write(out, bytes).unwrap();
}

fn json_lines(out: &std::process::Output) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

#[test]
fn dds_input_gives_the_same_ao_as_png() {
    let t = tempfile::tempdir().unwrap();
    let png = cobbles(t.path(), "c_n.png", Convention::OpenGl);
    let dds = t.path().join("d_n.dds");
    as_dds(&png, &dds);
    for (input, out) in [(&png, "png_ao.png"), (&dds, "dds_ao.png")] {
        let o = aomap()
            .args(["--method", "horizon", "--radius", "8", "-o"])
            .arg(t.path().join(out))
            .arg(input)
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
    }
    assert_eq!(
        fs::read(t.path().join("png_ao.png")).unwrap(),
        fs::read(t.path().join("dds_ao.png")).unwrap()
    );
}

#[test]
fn dds_output_bc4_by_default_r8_and_r16_on_request() {
    let t = tempfile::tempdir().unwrap();
    let png = cobbles(t.path(), "c_n.png", Convention::OpenGl);
    for (args, dxgi) in [
        (&[][..], 80u32),
        (&["--dds-format", "r8"][..], 61),
        (&["--bits", "16"][..], 56),
    ] {
        let out = t.path().join(format!("ao{dxgi}.dds"));
        let o = aomap()
            .args(args)
            .arg("-o")
            .arg(&out)
            .arg(&png)
            .output()
            .unwrap();
        assert!(o.status.success(), "{o:?}");
        let bytes = fs::read(&out).unwrap();
        assert_eq!(&bytes[..4], b"DDS ");
        assert_eq!(
            u32::from_le_bytes(bytes[128..132].try_into().unwrap()),
            dxgi
        );
        assert_eq!(u32::from_le_bytes(bytes[28..32].try_into().unwrap()), 7); // 64 → 1
    }
}

#[test]
fn auto_convention_is_reported_and_right() {
    let t = tempfile::tempdir().unwrap();
    let gl = cobbles(t.path(), "gl_n.png", Convention::OpenGl);
    let dx = cobbles(t.path(), "dx_n.png", Convention::DirectX);
    let o = aomap()
        .args(["--method", "horizon", "--radius", "8", "-v", "--json", "-q"])
        .args([&gl, &dx])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("gl_n.png: convention opengl"), "{stderr}");
    assert!(stderr.contains("dx_n.png: convention directx"), "{stderr}");
    let mut reports = json_lines(&o);
    reports.sort_by_key(|r| r["input"].as_str().unwrap().to_owned());
    assert_eq!(reports.len(), 2);
    let d = &reports[0]["decisions"]["convention"];
    assert!(reports[0]["input"].as_str().unwrap().ends_with("dx_n.png"));
    assert_eq!(d["convention"], "directx");
    assert_eq!(d["fallback"], false);
    assert!(d["confidence"].as_f64().unwrap() > 0.1);
    assert_eq!(
        reports[1]["decisions"]["convention"]["convention"],
        "opengl"
    );
    // The AO of the DirectX map detected equals the AO with the convention given.
    let fixed = t.path().join("fixed.png");
    let o = aomap()
        .args([
            "--method",
            "horizon",
            "--radius",
            "8",
            "--convention",
            "directx",
            "-o",
        ])
        .arg(&fixed)
        .arg(&dx)
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    assert_eq!(
        fs::read(fixed).unwrap(),
        fs::read(t.path().join("dx_ao.png")).unwrap()
    );
}

/// A tileable rock normal map (`crop = None`) or a window cut out of it, as an 8-bit PNG.
fn rock(dir: &std::path::Path, name: &str, crop: Option<(u32, u32)>) -> std::path::PathBuf {
    let map = normals_from_height(&generate(Kind::Rock, 128, 112, 3), Wrap::Repeat);
    let img = image::RgbImage::from_raw(128, 112, map.to_rgb8(Convention::OpenGl)).unwrap();
    let img = match crop {
        Some((w, h)) => image::imageops::crop_imm(&img, 9, 5, w, h).to_image(),
        None => img,
    };
    let path = dir.join(name);
    img.save(&path).unwrap();
    path
}

#[test]
fn auto_wrap_is_reported_and_used() {
    let t = tempfile::tempdir().unwrap();
    let tile = rock(t.path(), "tile_n.png", None);
    let crop = rock(t.path(), "crop_n.png", Some((90, 80)));
    let o = aomap()
        .args(["--wrap", "auto", "-v", "--json", "-q"])
        .args([&tile, &crop])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("tile_n.png: wrap repeat (detected repeat"),
        "{stderr}"
    );
    assert!(
        stderr.contains("crop_n.png: wrap clamp (detected clamp"),
        "{stderr}"
    );
    assert!(stderr.contains("horizontal "), "{stderr}");
    let mut reports = json_lines(&o);
    reports.sort_by_key(|r| r["input"].as_str().unwrap().to_owned());
    assert!(reports[0]["input"]
        .as_str()
        .unwrap()
        .ends_with("crop_n.png"));
    let d = &reports[0]["decisions"]["wrap"];
    assert_eq!(
        (d["wrap"].as_str(), d["fallback"].as_bool()),
        (Some("clamp"), Some(false)),
        "{d}"
    );
    assert!(d["horizontal"]["score"].as_f64().unwrap() > 2.5, "{d}");
    assert_eq!(reports[1]["decisions"]["wrap"]["wrap"], "repeat");
    assert_eq!(reports[1]["settings"]["wrap"], "auto");
    // The AO of the crop with the wrap detected equals the AO with `--wrap clamp`.
    let fixed = t.path().join("fixed.png");
    let o = aomap()
        .args(["--wrap", "clamp", "-o"])
        .arg(&fixed)
        .arg(&crop)
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    assert_eq!(
        fs::read(&fixed).unwrap(),
        fs::read(t.path().join("crop_ao.png")).unwrap()
    );
    // Without -v, a fixed wrap reports no decision, and a flat map's weak evidence warns.
    let flat = t.path().join("flat_n.png");
    image::RgbImage::from_pixel(32, 32, image::Rgb([128, 128, 255]))
        .save(&flat)
        .unwrap();
    let o = aomap()
        .args(["--wrap", "auto"])
        .arg(&flat)
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("warning: ") && stderr.contains("weak evidence, using repeat"),
        "{stderr}"
    );
    let o = aomap().args(["--json", "-q"]).arg(&tile).output().unwrap();
    assert!(json_lines(&o)[0]["decisions"]["wrap"].is_null());
}

#[test]
fn json_report_holds_every_field_and_errors() {
    let t = tempfile::tempdir().unwrap();
    let png = cobbles(t.path(), "c_n.png", Convention::OpenGl);
    let bad = t.path().join("bad_n.png");
    fs::write(&bad, b"not an image").unwrap();
    let o = aomap()
        .args(["--json", "-q", "--strength", "2"])
        .args([&png, &bad])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{o:?}");
    let reports = json_lines(&o);
    assert_eq!(reports.len(), 2);
    for r in &reports {
        for key in [
            "input",
            "output",
            "ok",
            "error",
            "method",
            "settings",
            "decisions",
            "width",
            "height",
            "ms",
        ] {
            assert!(r.get(key).is_some(), "{key} missing in {r}");
        }
        for stage in ["read", "compute", "write"] {
            assert!(r["ms"][stage].as_f64().is_some(), "{r}");
        }
        if r["ok"] == true {
            // The computing stages, timed: they add up to at most the compute time.
            let stages = r["ms"]["stages"].as_object().unwrap();
            assert!(stages["differential"].as_f64().is_some(), "{r}");
            let sum: f64 = stages.values().map(|v| v.as_f64().unwrap()).sum();
            assert!(sum <= r["ms"]["compute"].as_f64().unwrap() + 1e-6, "{r}");
        }
        assert_eq!(r["method"], "combined", "the default method");
        assert_eq!(r["settings"]["strength"], 2.0);
        assert_eq!(r["settings"]["convention"], "auto");
        assert_eq!(r["settings"]["output"]["dds_format"], "auto");
    }
    let ok = reports.iter().find(|r| r["ok"] == true).unwrap();
    assert_eq!(
        (ok["width"].as_u64(), ok["height"].as_u64()),
        (Some(64), Some(48))
    );
    assert!(ok["error"].is_null());
    let failed = reports.iter().find(|r| r["ok"] == false).unwrap();
    assert!(failed["error"].as_str().unwrap().contains("bad_n.png"));
}

#[test]
fn presets_hold_the_new_options() {
    let t = tempfile::tempdir().unwrap();
    let o = aomap()
        .args(["preset", "--convention", "directx", "--dds-format", "r8"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("convention = \"directx\""), "{text}");
    assert!(text.contains("dds_format = \"r8\""), "{text}");
    let preset = t.path().join("p.toml");
    assert_preset_round_trips(&preset, &text);
    let defaults = String::from_utf8(aomap().arg("preset").output().unwrap().stdout).unwrap();
    assert!(defaults.contains("convention = \"auto\""), "{defaults}");
    assert!(defaults.contains("wrap = \"repeat\""), "{defaults}");
    let o = aomap().args(["preset", "--wrap", "auto"]).output().unwrap();
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(text.contains("wrap = \"auto\""), "{text}");
    assert_preset_round_trips(&preset, &text);
}

/// `aomap preset --preset FILE` prints the preset `text` written to `file` unchanged.
fn assert_preset_round_trips(file: &std::path::Path, text: &str) {
    fs::write(file, text).unwrap();
    let o = aomap()
        .arg("preset")
        .arg("--preset")
        .arg(file)
        .output()
        .unwrap();
    assert_eq!(String::from_utf8(o.stdout).unwrap(), text);
}

#[test]
fn pack_into_an_existing_texture_and_a_new_one() {
    let t = tempfile::tempdir().unwrap();
    let png = cobbles(t.path(), "c_n.png", Convention::OpenGl);
    // The plain AO, for comparison.
    let plain = t.path().join("plain.png");
    let o = aomap().arg("-o").arg(&plain).arg(&png).output().unwrap();
    assert!(o.status.success(), "{o:?}");
    let ao = image::open(&plain).unwrap().to_luma8();

    let mask = t.path().join("mask.png");
    let before = image::RgbaImage::from_fn(64, 48, |x, y| {
        image::Rgba([x as u8, y as u8, (x * y) as u8, 200])
    });
    before.save(&mask).unwrap();
    let o = aomap()
        .args(["--channel", "g", "--pack-into"])
        .arg(&mask)
        .arg(&png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let after = image::open(&mask).unwrap().to_rgba8();
    for ((a, b), v) in after.pixels().zip(before.pixels()).zip(ao.pixels()) {
        assert_eq!([a[0], a[2], a[3]], [b[0], b[2], b[3]]);
        assert_eq!(a[1], v[0]);
    }
    assert!(!t.path().join("c_ao.png").exists(), "no separate AO file");

    let orm = t.path().join("orm.tga");
    let o = aomap()
        .arg("--pack-into")
        .arg(&orm)
        .arg(&png)
        .output()
        .unwrap();
    assert!(o.status.success(), "{o:?}");
    let img = image::open(&orm).unwrap().to_rgba8();
    for (p, v) in img.pixels().zip(ao.pixels()) {
        assert_eq!(p.0, [v[0], 255, 0, 255]);
    }

    let jpg = t.path().join("x.jpg");
    image::RgbImage::new(64, 48).save(&jpg).unwrap();
    let o = aomap()
        .arg("--pack-into")
        .arg(&jpg)
        .arg(&png)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("lossy"),
        "{o:?}"
    );
}

/// The same input and settings give the same bytes whatever the number of threads, for every
/// method: the parallel splits never change the arithmetic.
#[test]
fn outputs_do_not_depend_on_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let input = cobbles(dir.path(), "c_normal.png", Convention::OpenGl);
    for method in ["differential", "horizon", "raytrace", "combined"] {
        let mut outputs = Vec::new();
        for (jobs, rayon) in [("1", "1"), ("3", "3"), ("2", "5")] {
            let out = dir.path().join(format!("{method}_{jobs}_{rayon}.png"));
            aomap()
                .env("RAYON_NUM_THREADS", rayon)
                .args([
                    "-q", "--bits", "16", "--rays", "24", "--method", method, "-j", jobs,
                ])
                .arg(&input)
                .arg("-o")
                .arg(&out)
                .assert()
                .success();
            outputs.push(std::fs::read(&out).unwrap());
        }
        assert!(outputs.windows(2).all(|w| w[0] == w[1]), "{method}");
    }
}
