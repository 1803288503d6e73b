//! Height integration of a 4096² normal map, against a copy of the same bytes as a baseline.
//!
//! `cargo bench -p aomap --bench height`

use aomap::height::{integrate_normals, HeightParams};
use aomap::normals_from_height;
use aomap::Wrap;
use aomap_synth as synth;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let size = 4096;
    let normals = normals_from_height(
        &synth::generate(synth::Kind::Rock, size, size, 1),
        Wrap::Repeat,
    );
    let mut g = c.benchmark_group("height_4096");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8));
    // Baseline: copying the three input planes (the same 192 MiB the integration reads).
    g.bench_function("memcpy_planes", |b| {
        b.iter(|| {
            let planes = [normals.x(), normals.y(), normals.z()];
            black_box(planes.map(|p| p.to_vec()))
        })
    });
    for wrap in [Wrap::Repeat, Wrap::Clamp] {
        let params = HeightParams::default();
        let normals = aomap::WithWrap::new(&normals, wrap);
        g.bench_function(format!("integrate_{wrap}"), |b| {
            b.iter(|| integrate_normals(black_box(&normals), &params).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
