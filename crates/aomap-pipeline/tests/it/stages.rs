//! What an observer of a file's processing is told: the reading first, the computing stages,
//! the writing last; the report times the computing stages alone.

use std::sync::{Arc, Mutex};

use aomap::progress::{self, Observer};
use aomap::{Convention, Wrap};
use aomap_io::{BitDepth, Compression, WriteOptions};
use aomap_pipeline::{
    process_file_report, process_height_report, Method, OutputPaths, RunReport, Settings,
};
use aomap_synth::{self as synth, Kind};

/// The stage names told, in order.
#[derive(Default)]
struct Seen(Mutex<Vec<&'static str>>);

impl Observer for Seen {
    fn stage(&self, name: &'static str) {
        self.0.lock().unwrap().push(name);
    }
}

fn normal_map(path: &std::path::Path) {
    let h = synth::generate(Kind::Cobbles, 48, 40, 5).normalized();
    let normals = synth::normals_from_height(&h, Wrap::Repeat);
    let opts = WriteOptions {
        bits: BitDepth::Eight,
        compression: Compression::Fast,
        overwrite: false,
        dds: None,
    };
    aomap_io::write_normal_map(&normals, Convention::OpenGl, path, &opts).unwrap();
}

/// Runs `f` under an observer; the stages it was told.
fn observed(f: impl FnOnce()) -> Vec<&'static str> {
    let seen = Arc::new(Seen::default());
    progress::observe(seen.clone(), f);
    let names = seen.0.lock().unwrap().clone();
    names
}

#[test]
fn a_file_is_read_first_and_written_last_around_its_timed_stages() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rock_normal.png");
    normal_map(&input);
    for method in [Method::Differential, Method::Horizon, Method::Combined] {
        let settings = Settings {
            method,
            directions: 4,
            ..Settings::default()
        };
        let paths = OutputPaths {
            ao: dir.path().join(format!("rock_{method:?}_ao.png")),
            ..Default::default()
        };
        let mut report = RunReport::default();
        let names = observed(|| {
            process_file_report(&settings, &input, &paths, false, &mut report).unwrap()
        });
        assert!(paths.ao.exists(), "{method:?}");
        assert_eq!(names.first(), Some(&"read"), "{method:?}: {names:?}");
        assert_eq!(names.last(), Some(&"write"), "{method:?}: {names:?}");
        let between = &names[1..names.len() - 1];
        assert!(!between.is_empty(), "{method:?}: {names:?}");
        for name in between {
            assert!(!["read", "write"].contains(name), "{method:?}: {names:?}");
            assert!(
                report.stages_ms.iter().any(|(s, _)| s == name),
                "{method:?}: {name} told but not timed ({:?})",
                report.stages_ms
            );
        }
        assert!(
            report
                .stages_ms
                .iter()
                .all(|(s, _)| !["read", "write"].contains(s)),
            "{method:?}: {:?}",
            report.stages_ms
        );
    }
}

#[test]
fn a_height_file_is_read_first_and_written_last() {
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("rock_normal.png");
    normal_map(&input);
    let output = dir.path().join("rock_height.png");
    let mut report = RunReport::default();
    let names = observed(|| {
        process_height_report(
            &Settings::default(),
            &input,
            &output,
            false,
            false,
            &mut report,
        )
        .unwrap()
    });
    assert!(output.exists());
    assert_eq!(names.first(), Some(&"read"), "{names:?}");
    assert_eq!(names.last(), Some(&"write"), "{names:?}");
    assert!(names.contains(&"integrate"), "{names:?}");
}
