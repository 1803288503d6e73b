//! Agreement scores between an AO map and a reference.
//!
//! * Pearson r — linear correlation, insensitive to a global gain and offset: does the method
//!   darken the same places as the reference?
//! * MAE — mean absolute error, in AO units.
//! * bias — mean of (method − reference): positive means too bright.
//! * SSIM — structural similarity (Wang, Bovik, Sheikh & Simoncelli, 2004) with the usual 11×11
//!   Gaussian window (σ = 1.5) and constants C1 = (0.01·L)², C2 = (0.03·L)² for L = 1, averaged
//!   over the image (windows wrap around the borders).

/// All scores of one comparison.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scores {
    pub pearson: f64,
    pub mae: f64,
    pub bias: f64,
    pub ssim: f64,
}

/// Scores `a` (the method) against `b` (the reference), both row-major `width × height`.
pub fn score(a: &[f32], b: &[f32], width: usize, height: usize) -> Scores {
    Scores {
        pearson: pearson(a, b),
        mae: mae(a, b),
        bias: bias(a, b),
        ssim: ssim(a, b, width, height),
    }
}

/// Pearson correlation coefficient; 0 when either input is constant.
pub fn pearson(a: &[f32], b: &[f32]) -> f64 {
    assert_eq!(a.len(), b.len());
    let n = a.len() as f64;
    let ma = a.iter().map(|&v| v as f64).sum::<f64>() / n;
    let mb = b.iter().map(|&v| v as f64).sum::<f64>() / n;
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (&x, &y) in a.iter().zip(b) {
        let (dx, dy) = (x as f64 - ma, y as f64 - mb);
        sab += dx * dy;
        saa += dx * dx;
        sbb += dy * dy;
    }
    if saa <= 0.0 || sbb <= 0.0 {
        0.0
    } else {
        sab / (saa * sbb).sqrt()
    }
}

/// Mean absolute difference.
pub fn mae(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).abs())
        .sum::<f64>()
        / a.len() as f64
}

/// Mean signed difference `a − b`.
pub fn bias(a: &[f32], b: &[f32]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(&x, &y)| x as f64 - y as f64)
        .sum::<f64>()
        / a.len() as f64
}

/// Mean SSIM with an 11×11 Gaussian window (σ = 1.5), wrapping at the borders.
pub fn ssim(a: &[f32], b: &[f32], width: usize, height: usize) -> f64 {
    const RADIUS: isize = 5;
    const SIGMA: f64 = 1.5;
    let kernel: Vec<f64> = (-RADIUS..=RADIUS)
        .map(|i| (-(i * i) as f64 / (2.0 * SIGMA * SIGMA)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / total).collect();
    let blur = |src: &[f64]| -> Vec<f64> {
        let mut tmp = vec![0.0; src.len()];
        for y in 0..height {
            for x in 0..width {
                let mut s = 0.0;
                for (k, &kw) in kernel.iter().enumerate() {
                    let xx = (x as isize + k as isize - RADIUS).rem_euclid(width as isize) as usize;
                    s += kw * src[y * width + xx];
                }
                tmp[y * width + x] = s;
            }
        }
        let mut out = vec![0.0; src.len()];
        for y in 0..height {
            for x in 0..width {
                let mut s = 0.0;
                for (k, &kw) in kernel.iter().enumerate() {
                    let yy =
                        (y as isize + k as isize - RADIUS).rem_euclid(height as isize) as usize;
                    s += kw * tmp[yy * width + x];
                }
                out[y * width + x] = s;
            }
        }
        out
    };
    let fa: Vec<f64> = a.iter().map(|&v| v as f64).collect();
    let fb: Vec<f64> = b.iter().map(|&v| v as f64).collect();
    let prod = |p: &[f64], q: &[f64]| p.iter().zip(q).map(|(x, y)| x * y).collect::<Vec<f64>>();
    let (mu_a, mu_b) = (blur(&fa), blur(&fb));
    let (e_aa, e_bb, e_ab) = (
        blur(&prod(&fa, &fa)),
        blur(&prod(&fb, &fb)),
        blur(&prod(&fa, &fb)),
    );
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let mut sum = 0.0;
    for i in 0..fa.len() {
        let (ma, mb) = (mu_a[i], mu_b[i]);
        let va = e_aa[i] - ma * ma;
        let vb = e_bb[i] - mb * mb;
        let cov = e_ab[i] - ma * mb;
        sum +=
            ((2.0 * ma * mb + c1) * (2.0 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
    sum / fa.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identical_maps_score_perfectly() {
        let a: Vec<f32> = (0..64).map(|i| ((i * 7) % 13) as f32 / 13.0).collect();
        let s = score(&a, &a, 8, 8);
        assert!((s.pearson - 1.0).abs() < 1e-12);
        assert_eq!(s.mae, 0.0);
        assert_eq!(s.bias, 0.0);
        assert!((s.ssim - 1.0).abs() < 1e-9);
    }

    #[test]
    fn gain_and_offset_keep_pearson_but_not_mae() {
        let a: Vec<f32> = (0..64).map(|i| ((i * 5) % 11) as f32 / 11.0).collect();
        let b: Vec<f32> = a.iter().map(|v| 0.5 * v + 0.25).collect();
        assert!((pearson(&a, &b) - 1.0).abs() < 1e-9);
        assert!(mae(&a, &b) > 0.05);
        let inv: Vec<f32> = a.iter().map(|v| 1.0 - v).collect();
        assert!((pearson(&a, &inv) + 1.0).abs() < 1e-9);
        assert!(ssim(&a, &inv, 8, 8) < 0.5);
    }
}
