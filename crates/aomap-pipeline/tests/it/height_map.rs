//! `--height FILE|auto`: a height map beside the normal map, found by name, resampled, fitted to
//! the normals' depth, and refused with one sentence (and no output) when it cannot be used.

use std::path::Path;

use aomap::{Convention, ScalarMap, Wrap};
use aomap_io::{BitDepth, Compression, WriteOptions};
use aomap_pipeline::settings::{HeightSource, OrAuto};
use aomap_pipeline::{process_file_report, Method, OutputPaths, RunReport, Settings};
use aomap_synth::{self as synth, Kind};

const N: usize = 96;
/// Height of white above black in the written height map, in texels.
const SPAN: f32 = 12.0;

fn opts() -> WriteOptions {
    WriteOptions {
        bits: BitDepth::Sixteen,
        compression: Compression::Fast,
        overwrite: false,
        dds: None,
    }
}

/// Writes `<dir>/rock_normal.png` and returns the height field (texels) it was made from.
fn normal_map(dir: &Path) -> ScalarMap {
    let mut h = synth::generate(Kind::Cobbles, N, N, 3).normalized();
    h.data_mut().iter_mut().for_each(|v| *v *= SPAN);
    let normals = synth::normals_from_height(&h, Wrap::Repeat);
    aomap_io::write_normal_map(
        &normals,
        Convention::OpenGl,
        &dir.join("rock_normal.png"),
        &opts(),
    )
    .unwrap();
    h
}

/// Writes the height `h` (texels) as a 16-bit height map of `size`, values in [0, 1].
fn height_file(path: &Path, h: &ScalarMap, size: (usize, usize)) {
    let unit = aomap::depth::resample(&h.normalized(), size.0, size.1, Wrap::Repeat).unwrap();
    aomap_io::write_scalar_map(&unit, path, &opts()).unwrap();
}

fn run(settings: &Settings, dir: &Path) -> (Result<(), String>, RunReport) {
    let mut report = RunReport::default();
    let paths = OutputPaths {
        ao: dir.join("rock_ao.png"),
        ..Default::default()
    };
    let result = process_file_report(
        settings,
        &dir.join("rock_normal.png"),
        &paths,
        false,
        &mut report,
    )
    .map_err(|e| e.to_string());
    (result, report)
}

fn horizon(height_map: HeightSource) -> Settings {
    Settings {
        method: Method::Horizon,
        height_map,
        convention: OrAuto::Fixed(Convention::OpenGl),
        ..Settings::default()
    }
}

#[test]
fn a_sibling_height_map_is_found_fitted_and_used() {
    let dir = tempfile::tempdir().unwrap();
    let h = normal_map(dir.path());
    height_file(&dir.path().join("rock_height.png"), &h, (N, N));
    let (result, report) = run(&horizon(HeightSource::Auto), dir.path());
    result.unwrap();
    let fit = report.height_map.expect("the map was found");
    assert_eq!(fit.found, "auto");
    assert!(fit.path.unwrap().ends_with("rock_height.png"));
    assert!(fit.used && fit.fitted && !fit.resampled);
    assert!(fit.r > 0.95, "{}", fit.r);
    assert!(
        (fit.depth - SPAN).abs() / SPAN < 0.05,
        "depth {} vs {SPAN}",
        fit.depth
    );
    // The AO differs from the one integrated from the normals.
    let integrated = dir.path().join("integrated.png");
    aomap_pipeline::process_file(
        &horizon(HeightSource::None),
        &dir.path().join("rock_normal.png"),
        &integrated,
        false,
    )
    .unwrap();
    assert_ne!(
        std::fs::read(integrated).unwrap(),
        std::fs::read(dir.path().join("rock_ao.png")).unwrap()
    );
}

#[test]
fn a_smaller_height_map_is_resampled_and_a_fixed_depth_wins() {
    let dir = tempfile::tempdir().unwrap();
    let h = normal_map(dir.path());
    let file = dir.path().join("half.png");
    height_file(&file, &h, (N / 2, N / 2));
    let settings = Settings {
        height_depth: OrAuto::Fixed(-5.0),
        ..horizon(HeightSource::File(file))
    };
    let (result, report) = run(&settings, dir.path());
    result.unwrap();
    let fit = report.height_map.unwrap();
    assert!(fit.resampled && !fit.fitted && fit.used);
    assert_eq!(fit.size, [N / 2, N / 2]);
    assert_eq!(fit.depth, -5.0);
    assert!(fit.r > 0.8, "the fit is still reported: {}", fit.r);
}

#[test]
fn unusable_height_maps_fail_with_one_sentence_and_no_output() {
    let dir = tempfile::tempdir().unwrap();
    let h = normal_map(dir.path());
    let wide = dir.path().join("wide.png");
    height_file(&wide, &h, (N, N / 2));
    let (result, _) = run(&horizon(HeightSource::File(wide)), dir.path());
    let e = result.unwrap_err();
    assert!(
        e.contains("wide.png") && e.contains("aspect ratios differ"),
        "{e}"
    );
    let broken = dir.path().join("broken.png");
    std::fs::write(&broken, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    let (result, _) = run(&horizon(HeightSource::File(broken)), dir.path());
    assert!(result.unwrap_err().contains("broken.png"));
    let (result, _) = run(
        &horizon(HeightSource::File(dir.path().join("missing.png"))),
        dir.path(),
    );
    assert!(result.unwrap_err().contains("missing.png"));
    assert!(!dir.path().join("rock_ao.png").exists());
}

/// The height map is read beside the normal map, but a file whose normal map fails reports the
/// normal map's failure, not the height map's, as when the height map was read after it.
#[test]
fn a_broken_normal_map_is_the_error_even_beside_a_broken_height_map() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rock_normal.png"), b"\x89PNG\r\n\x1a\ncut").unwrap();
    let broken = dir.path().join("broken_height.png");
    std::fs::write(&broken, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    for source in [
        HeightSource::File(broken),
        HeightSource::File(dir.path().join("missing.png")),
    ] {
        let (result, _) = run(&horizon(source), dir.path());
        let e = result.unwrap_err();
        assert!(
            e.contains("rock_normal.png") && !e.contains("height") && !e.contains("missing"),
            "{e}"
        );
    }
}

/// `auto` is the default, so a sibling it finds but cannot use (another shape, an unreadable
/// file) must not fail the run: the normals are integrated instead, with a warning, and the AO
/// is the one without a height map.
#[test]
fn a_found_height_map_that_cannot_be_used_is_passed_over() {
    let dir = tempfile::tempdir().unwrap();
    let h = normal_map(dir.path());
    let (result, _) = run(&horizon(HeightSource::None), dir.path());
    result.unwrap();
    let without = std::fs::read(dir.path().join("rock_ao.png")).unwrap();
    let sibling = dir.path().join("rock_height.png");
    for (why, write) in [("aspect ratios differ", true), ("rock_height.png", false)] {
        std::fs::remove_file(dir.path().join("rock_ao.png")).unwrap();
        if write {
            height_file(&sibling, &h, (N, N / 2));
        } else {
            std::fs::write(&sibling, b"\x89PNG\r\n\x1a\nnot really").unwrap();
        }
        let (result, report) = run(&horizon(HeightSource::Auto), dir.path());
        result.unwrap();
        assert!(report.height_map.is_none());
        let note = report.height_note.unwrap();
        assert!(
            note.contains(why) && note.ends_with(aomap_pipeline::height_map::FALLBACK),
            "{note}"
        );
        assert_eq!(
            std::fs::read(dir.path().join("rock_ao.png")).unwrap(),
            without
        );
    }
}

#[test]
fn an_unrelated_map_falls_back_and_differential_ignores_it() {
    let dir = tempfile::tempdir().unwrap();
    normal_map(dir.path());
    let other = synth::generate(Kind::Weave, N, N, 9);
    height_file(&dir.path().join("rock_disp.png"), &other, (N, N));
    let (result, report) = run(&horizon(HeightSource::Auto), dir.path());
    result.unwrap();
    let fit = report.height_map.unwrap();
    assert!(!fit.used, "r {}", fit.r);
    assert!(report.height_note.unwrap().contains("does not match"));
    std::fs::remove_file(dir.path().join("rock_ao.png")).unwrap();
    let settings = Settings {
        method: Method::Differential,
        ..horizon(HeightSource::Auto)
    };
    let (result, report) = run(&settings, dir.path());
    result.unwrap();
    assert!(report.height_map.is_none());
    assert!(report.height_note.unwrap().contains("ignores"));
    std::fs::remove_file(dir.path().join("rock_ao.png")).unwrap();
    std::fs::remove_file(dir.path().join("rock_disp.png")).unwrap();
    let (result, report) = run(&horizon(HeightSource::Auto), dir.path());
    result.unwrap();
    assert!(report.height_map.is_none());
    assert!(report
        .height_note
        .unwrap()
        .contains("no height map next to"));
}
