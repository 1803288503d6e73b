//! Differential method on a 4096² map, next to a memcpy of the same input and output bytes.
//!
//! `cargo bench -p aomap --bench differential`
//!
//! The method is a 4-tap stencil: it should be memory bound, so the baseline is copying what it
//! must read (three `f32` planes, 12 bytes per texel; or the packed RGB8 image, 3 bytes) and
//! write (one `f32`, 4 bytes per texel), on the same threads.

use aomap::differential::{differential_ao, DifferentialParams};
use aomap::{Convention, PackedData, PackedNormals};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rayon::prelude::*;
use std::hint::black_box;

const SIZE: usize = 4096;

/// A noisy, realistic-looking 8-bit normal map (hashed bumps), deterministic.
fn noisy_rgb8(size: usize) -> Vec<u8> {
    let mut out = Vec::with_capacity(size * size * 3);
    for y in 0..size {
        for x in 0..size {
            let h = (x as u32).wrapping_mul(0x9E37_79B1) ^ (y as u32).wrapping_mul(0x85EB_CA77);
            let h = h ^ (h >> 15);
            let fx = ((x as f32) * 0.05).sin() * 0.4 + ((h & 0xff) as f32 / 255.0 - 0.5) * 0.2;
            let fy =
                ((y as f32) * 0.07).cos() * 0.4 + (((h >> 8) & 0xff) as f32 / 255.0 - 0.5) * 0.2;
            let fz = (1.0 - fx * fx - fy * fy).max(0.0).sqrt();
            for c in [fx, fy, fz] {
                out.push((((c + 1.0) * 0.5) * 255.0).round() as u8);
            }
        }
    }
    out
}

/// Parallel copy of `src` into `dst` in chunks, on the same rayon pool as the method.
fn par_copy<T: Copy + Send + Sync>(src: &[T], dst: &mut [T]) {
    dst.par_chunks_mut(1 << 16)
        .zip(src.par_chunks(1 << 16))
        .for_each(|(d, s)| d.copy_from_slice(s));
}

fn bench(c: &mut Criterion) {
    let rgb = noisy_rgb8(SIZE);
    let packed = PackedNormals::new(
        SIZE,
        SIZE,
        3,
        PackedData::U8(rgb.clone()),
        Convention::OpenGl,
    )
    .unwrap();
    let planes = packed.to_normal_map();
    let texels = (SIZE * SIZE) as u64;

    let mut g = c.benchmark_group("differential_4096");
    g.sample_size(20);
    g.throughput(Throughput::Elements(texels));

    // Baseline: copy the bytes the planar kernel reads and writes (12 in + 4 out per texel).
    let src_planes: Vec<f32> = [planes.x(), planes.y(), planes.z()].concat();
    let mut dst_planes = vec![0.0f32; src_planes.len()];
    let mut dst_out = vec![0.0f32; SIZE * SIZE];
    let zeros = vec![0.0f32; SIZE * SIZE];
    g.bench_function("memcpy_planes_16B_per_texel", |b| {
        b.iter(|| {
            par_copy(black_box(&src_planes), &mut dst_planes);
            par_copy(black_box(&zeros), &mut dst_out);
        })
    });
    for (name, step) in [("planes_step1", 1.0f32), ("planes_step2.5", 2.5)] {
        let p = DifferentialParams {
            step,
            strength: 1.0,
        };
        g.bench_function(name, |b| {
            b.iter(|| differential_ao(black_box(&planes), &p).unwrap())
        });
    }

    // Baseline for the packed path: 3 bytes in + 4 out per texel.
    let mut dst_rgb = vec![0u8; rgb.len()];
    g.bench_function("memcpy_rgb8_7B_per_texel", |b| {
        b.iter(|| {
            par_copy(black_box(&rgb), &mut dst_rgb);
            par_copy(black_box(&zeros), &mut dst_out);
        })
    });
    let p = DifferentialParams::default();
    g.bench_function("packed_rgb8_step1", |b| {
        b.iter(|| differential_ao(black_box(&packed), &p).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
