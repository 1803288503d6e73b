//! End to end on a 4096² RGB8 PNG: read → differential AO → 8-bit PNG, next to reading and
//! writing the same images alone with the same codecs (the floor any tool pays).
//!
//! `cargo bench -p aomap-eval --bench end_to_end`
//!
//! The input is a realistic, noisy normal map: the fBm rock field of `aomap_synth`, so PNG's
//! filters and zlib see texture-like data rather than a flat image.

use aomap::differential::{differential_ao, DifferentialParams};
use aomap::{Convention, ScalarMap, Wrap};
use aomap_io::{OutputFormat, ReadOptions, WriteOptions};
use aomap_synth::{self as synth, Kind};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

const SIZE: usize = 4096;

fn bench(c: &mut Criterion) {
    let dir = std::env::temp_dir().join("aomap-bench-e2e");
    std::fs::create_dir_all(&dir).unwrap();
    let input = dir.join("rock_normal_4096.png");
    if !input.exists() {
        let height = synth::generate(Kind::Rock, SIZE, SIZE, 7);
        let normals = synth::normals_from_height(&height, Wrap::Repeat);
        let opts = WriteOptions {
            overwrite: true,
            ..Default::default()
        };
        aomap_io::write_normal_map(&normals, Convention::OpenGl, &input, &opts).unwrap();
    }
    let read = ReadOptions::default();
    let write = WriteOptions::default();
    // The codec-only baseline encodes the very AO map the tool writes, computed once here, so
    // both sides compress the same bytes.
    let grey: ScalarMap = {
        let packed = aomap_io::read_packed_normals(&input, &read).unwrap();
        differential_ao(&packed, &DifferentialParams::default()).unwrap()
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
        b.iter(|| {
            let packed = aomap_io::read_packed_normals(black_box(&input), &read).unwrap();
            let ao = differential_ao(&packed, &DifferentialParams::default()).unwrap();
            aomap_io::encode_scalar_map(&ao, OutputFormat::Png, &write).unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
