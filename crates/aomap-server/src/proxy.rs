//! Downscaled normal maps for interactive previews.
//!
//! The normals themselves are downscaled — a box filter over `f × f` texels, then renormalised
//! — and the AO is computed on the result, rather than computing full-resolution AO and
//! shrinking it: that is what keeps a refresh cheap while a slider moves. The factor is a whole
//! number so proxy texels stay aligned with the image's.

use aomap::{Convention, PackedData, PackedNormals};

/// The whole downscale factor that brings `width × height` within `max_size` on both sides.
pub(crate) fn factor(width: usize, height: usize, max_size: usize) -> usize {
    let longest = width.max(height);
    let max_size = max_size.max(1);
    longest.div_ceil(max_size).max(1)
}

/// `normals` downscaled by the whole factor `f` (≥ 2): each proxy texel is the renormalised
/// mean of a `f × f` box (fewer texels at the right and bottom borders). The result is stored
/// in the OpenGL frame (the source's convention already applied) as encoded floats
/// `c = (n + 1) / 2`, which [`PackedNormals`] decodes back exactly.
pub(crate) fn downscale(normals: &PackedNormals, f: usize) -> PackedNormals {
    let (w, h) = (normals.width(), normals.height());
    let (pw, ph) = (w.div_ceil(f), h.div_ceil(f));
    let mut sums = vec![[0.0f32; 3]; pw];
    let (mut xs, mut ys, mut zs) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
    let mut out = Vec::with_capacity(pw * ph * 3);
    for py in 0..ph {
        sums.iter_mut().for_each(|s| *s = [0.0; 3]);
        for y in py * f..((py + 1) * f).min(h) {
            normals.decode_row(y, &mut xs, &mut ys, &mut zs);
            for (x, ((&nx, &ny), &nz)) in xs.iter().zip(&ys).zip(&zs).enumerate() {
                let s = &mut sums[x / f];
                s[0] += nx;
                s[1] += ny;
                s[2] += nz;
            }
        }
        for s in &sums {
            let len = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
            let n = if len > 1e-12 {
                [s[0] / len, s[1] / len, s[2] / len]
            } else {
                [0.0, 0.0, 1.0]
            };
            out.extend(n.iter().map(|c| ((c + 1.0) * 0.5).clamp(0.0, 1.0)));
        }
    }
    PackedNormals::new(pw, ph, 3, PackedData::F32(out), Convention::OpenGl)
        .expect("a proxy of a valid map is valid")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(w: usize, h: usize, convention: Convention) -> PackedNormals {
        let mut rgb = Vec::new();
        for y in 0..h {
            for x in 0..w {
                let nx = ((x as f32) * 0.7).sin() * 0.6;
                let ny = ((y as f32) * 0.3).cos() * 0.5;
                let nz = (1.0 - nx * nx - ny * ny).sqrt();
                rgb.extend([nx, ny, nz].map(|c| ((c + 1.0) * 127.5).round() as u8));
            }
        }
        PackedNormals::new(w, h, 3, PackedData::U8(rgb), convention).unwrap()
    }

    #[test]
    fn factors_fit_the_longest_side() {
        assert_eq!(factor(1024, 1024, 512), 2);
        assert_eq!(factor(1000, 300, 512), 2);
        assert_eq!(factor(4096, 100, 512), 8);
        assert_eq!(factor(100, 100, 512), 1);
        assert_eq!(factor(513, 10, 512), 2);
    }

    #[test]
    fn proxies_are_unit_box_means_in_the_opengl_frame() {
        for convention in [Convention::OpenGl, Convention::DirectX] {
            let src = map(10, 7, convention);
            let proxy = downscale(&src, 3);
            assert_eq!((proxy.width(), proxy.height()), (4, 3));
            assert_eq!(proxy.convention(), Convention::OpenGl);
            let full = src.to_normal_map();
            let small = proxy.to_normal_map();
            // The bottom-right proxy texel covers the single source texel (9, 6).
            let mut expected = full.get(9, 6);
            let len = expected.iter().map(|c| c * c).sum::<f32>().sqrt();
            expected.iter_mut().for_each(|c| *c /= len);
            let got = small.get(3, 2);
            for (e, g) in expected.iter().zip(got) {
                assert!((e - g).abs() < 1e-5, "{expected:?} {got:?}");
            }
            for y in 0..3 {
                for x in 0..4 {
                    let n = small.get(x, y);
                    let len = n.iter().map(|c| c * c).sum::<f32>().sqrt();
                    assert!((len - 1.0).abs() < 1e-4);
                }
            }
        }
    }
}
