//! End to end, file in, file out, exactly as the `aomap` command runs:
//! [`aomap_pipeline::process_file_report`] (read, decide, the method and post-processing,
//! encode, atomic write) with the default settings and each method, next to reading and
//! decoding the same file and encoding the same AO map alone with the same codecs (the floor
//! any tool pays).
//!
//! `cargo bench -p aomap-eval --bench end_to_end`
//!
//! Differential runs on a 4096² RGB8 PNG. Horizon and combined run on a 2048² one (with its own
//! baseline): at 4096² one run of either takes half a minute on two cores, and criterion's ten
//! samples several minutes each.
//!
//! The inputs are realistic, noisy normal maps: the fBm rock field of `aomap_synth`, so PNG's
//! filters and zlib see texture-like data rather than a flat image.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use aomap::{Convention, ScalarMap, Wrap};
use aomap_io::{OutputFormat, WriteOptions};
use aomap_pipeline::{Method, OutputPaths, RunReport, Settings};
use aomap_synth::{self as synth, Kind};
use criterion::{criterion_group, criterion_main, Criterion, SamplingMode};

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

/// The codec-only baseline of `input`: reading and decoding it, and encoding the AO map the
/// tool writes for it with the default method (computed once here, so both sides compress the
/// same bytes).
fn baseline(input: &Path) -> impl FnMut() -> Vec<u8> + '_ {
    let settings = Settings::default();
    let (read, write) = (settings.read_options(), settings.write_options(true));
    let grey: ScalarMap = {
        let packed = aomap_io::read_packed_normals(input, &read).unwrap();
        aomap_pipeline::compute_ao(&settings, &packed).unwrap()
    };
    move || {
        let packed = aomap_io::read_packed_normals(black_box(input), &read).unwrap();
        black_box(packed.width());
        aomap_io::encode_scalar_map(black_box(&grey), OutputFormat::Png, &write).unwrap()
    }
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::Builder::new()
        .prefix("aomap-bench-e2e")
        .tempdir()
        .unwrap();
    let output = dir.path().join("rock_ao.png");
    let (large, small) = (input(dir.path(), 4096), input(dir.path(), 2048));

    let mut g = c.benchmark_group("end_to_end_rgb8_png");
    g.sample_size(10);
    let mut floor = baseline(&large);
    g.bench_function("decode_plus_encode_only_4096", |b| b.iter(&mut floor));
    g.bench_function("aomap_differential_4096", |b| {
        b.iter(|| run_tool(Method::Differential, &large, &output))
    });
    let mut floor = baseline(&small);
    g.bench_function("decode_plus_encode_only_2048", |b| b.iter(&mut floor));
    // The height-based methods take seconds a run: ten samples of one run each.
    g.sampling_mode(SamplingMode::Flat);
    g.measurement_time(Duration::from_secs(1));
    g.warm_up_time(Duration::from_millis(1));
    for method in [Method::Horizon, Method::Combined] {
        g.bench_function(format!("aomap_{method}_2048"), |b| {
            b.iter(|| run_tool(method, &small, &output))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
