//! Horizon AO on a 1024² height field, 16 slice directions, next to a copy of the height field.
//!
//! `cargo bench -p aomap --bench horizon`; divide the median by `1024² · 16` for ns per texel
//! per slice, by `1024² · 32` for ns per texel per sweep azimuth (each slice is swept both
//! ways).

use aomap::horizon::{horizon_ao, HorizonParams};
use aomap::{NormalMap, ScalarMap, Wrap};
use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use std::time::Duration;

const N: usize = 1024;
const DIRECTIONS: u32 = 16;

/// A smooth random-looking periodic field: a few sines of incommensurate directions plus hash
/// noise, heights of a few texels.
fn field() -> (ScalarMap, NormalMap) {
    let t = std::f32::consts::TAU / N as f32;
    let mut s = 1u64;
    let h = ScalarMap::from_fn(N, N, |x, y| {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let noise = (s >> 40) as f32 / (1u64 << 24) as f32;
        let (x, y) = (x as f32 * t, y as f32 * t);
        8.0 * (3.0 * x + 5.0 * y).sin()
            + 5.0 * (11.0 * x - 7.0 * y).cos()
            + 2.0 * (37.0 * x).sin() * (29.0 * y).cos()
            + noise
    })
    .unwrap();
    let n = NormalMap::from_fn(N, N, |x, y| {
        let hx = (h.get((x + 1) % N, y) - h.get((x + N - 1) % N, y)) * 0.5;
        let hr = (h.get(x, (y + 1) % N) - h.get(x, (y + N - 1) % N)) * 0.5;
        let l = (hx * hx + hr * hr + 1.0).sqrt();
        [-hx / l, hr / l, 1.0 / l]
    })
    .unwrap();
    (h, n)
}

fn bench(c: &mut Criterion) {
    let (h, n) = field();
    let mut g = c.benchmark_group("horizon_1024");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    g.throughput(Throughput::Elements((N * N) as u64));
    g.bench_function("memcpy_height", |b| b.iter(|| black_box(h.data().to_vec())));
    for (name, wrap, radius) in [
        ("repeat_unlimited", Wrap::Repeat, f32::INFINITY),
        ("clamp_unlimited", Wrap::Clamp, f32::INFINITY),
        ("repeat_radius32", Wrap::Repeat, 32.0),
    ] {
        let p = HorizonParams {
            directions: DIRECTIONS,
            radius,
        };
        let n = aomap::WithWrap::new(&n, wrap);
        g.bench_function(name, |b| {
            b.iter(|| black_box(horizon_ao(&h, &n, &p).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
