//! End to end on a 4096² RGB8 PNG, file in, file out, exactly as the `aomap` command runs:
//! [`aomap_pipeline::process_file_report`] (read, decide, the method and post-processing,
//! encode, atomic write) with the default settings and each method, next to reading and
//! decoding the same file and encoding the same AO map alone with the same codecs (the floor
//! any tool pays).
//!
//! `cargo bench -p aomap-eval --bench end_to_end`
//!
//! The input is a realistic, noisy normal map: the fBm rock field of `aomap_synth`, so PNG's
//! filters and zlib see texture-like data rather than a flat image.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use aomap::{Convention, ScalarMap, Wrap};
use aomap_io::{OutputFormat, WriteOptions};
use aomap_pipeline::{Method, OutputPaths, RunReport, Settings};
use aomap_synth::{self as synth, Kind};
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};

const SIZE: usize = 4096;

/// The benchmark's input, written once: the synthetic rock's normal map, `size`², 8-bit PNG.
fn input(dir: &Path, size: usize) -> PathBuf {
    let path = dir.join(format!("rock_normal_{size}.png"));
    if !path.exists() {
        let height = synth::generate(Kind::Rock, size, size, 7);
        let normals = synth::normals_from_height(&height, Wrap::Repeat);
        let opts = WriteOptions {
            overwrite: true,
            ..Default::default()
        };
        aomap_io::write_normal_map(&normals, Convention::OpenGl, &path, &opts).unwrap();
    }
    path
}

/// One run of the tool on `input` with `method`, writing (over) `output`.
fn run_tool(method: Method, input: &Path, output: &Path) {
    let settings = Settings {
        method,
        ..Settings::default()
    };
    let paths = OutputPaths {
        ao: output.to_path_buf(),
        ..Default::default()
    };
    let mut report = RunReport::default();
    aomap_pipeline::process_file_report(&settings, input, &paths, true, &mut report).unwrap();
    black_box(report);
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::Builder::new()
        .prefix("aomap-bench-e2e")
        .tempdir()
        .unwrap();
    let input = input(dir.path(), SIZE);
    let output = dir.path().join("rock_ao.png");
    let settings = Settings::default();
    let read = settings.read_options();
    let write = settings.write_options(true);
    // The codec-only baseline encodes the very AO map the tool writes (the default method),
    // computed once here, so both sides compress the same bytes.
    let grey: ScalarMap = {
        let packed = aomap_io::read_packed_normals(&input, &read).unwrap();
        aomap_pipeline::compute_ao(&settings, &packed).unwrap()
    };

    let mut g = c.benchmark_group("end_to_end_4096_rgb8_png");
    g.sample_size(10);
    g.bench_function("decode_plus_encode_only", |b| {
        b.iter(|| {
            let packed = aomap_io::read_packed_normals(black_box(&input), &read).unwrap();
            black_box(packed.width());
            aomap_io::encode_scalar_map(black_box(&grey), OutputFormat::Png, &write).unwrap()
        })
    });
    g.bench_function("aomap_differential", |b| {
        b.iter(|| run_tool(Method::Differential, &input, &output))
    });
    // The height-based methods take seconds a run: ten samples of one run each.
    g.sampling_mode(SamplingMode::Flat);
    g.measurement_time(Duration::from_secs(1));
    g.warm_up_time(Duration::from_millis(1));
    for method in [Method::Horizon, Method::Combined] {
        g.bench_function(format!("aomap_{method}"), |b| {
            b.iter(|| run_tool(method, &input, &output))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
