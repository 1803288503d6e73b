//! Does a decoded image look like a tangent-space normal map?
//!
//! Directory scans meet every map of a material set; the name tells most of them apart
//! ([`crate::naming::name_hint`]), and for the others the texels do: a normal map stores unit
//! vectors pointing out of the surface, so nearly every texel decodes to length 1 and the mean
//! z is well above 0. A grey map (AO, height, roughness) decodes to `(v, v, v)` with length
//! `√3·|2c − 1|`, which is 1 only for one grey level; a packed ORM/ARM map has its own channel
//! statistics (mostly-white occlusion in red gives x near +1, a dark metal channel in blue
//! gives negative z). `docs/pipeline.md` has the measurements behind the thresholds.

use aomap::PackedNormals;
use serde::Serialize;

/// A texel counts as a unit vector when its decoded length is within this of 1. 8-bit
/// quantisation moves the length by at most ~0.007, but JPEG (chroma subsampling above all)
/// by much more: on the real materials only 0.3 % to 93 % of a JPEG normal map's texels are
/// within ±0.05, and 89 % to 100 % within ±0.2.
pub const UNIT_TOLERANCE: f32 = 0.2;
/// At least this fraction of the sampled texels must be unit vectors: the real normal maps
/// have 89 % or more, the packed ARM maps 56 % or less.
pub const MIN_UNIT_FRACTION: f32 = 0.75;
/// The mean z of the sampled texels must be above this.
pub const MIN_MEAN_Z: f32 = 0.5;
/// Rows sampled (evenly spaced; every texel of each): enough for a stable estimate, cheap
/// next to any AO method.
const SAMPLED_ROWS: usize = 256;

/// The statistics the decision rests on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NormalMapEvidence {
    /// Fraction of the sampled texels whose length is within [`UNIT_TOLERANCE`] of 1.
    pub unit_fraction: f32,
    /// Mean z of the sampled texels.
    pub mean_z: f32,
}

impl NormalMapEvidence {
    /// True when the texels look like a normal map: at least [`MIN_UNIT_FRACTION`] unit
    /// vectors and a mean z above [`MIN_MEAN_Z`].
    pub fn is_normal_map(&self) -> bool {
        self.unit_fraction >= MIN_UNIT_FRACTION && self.mean_z > MIN_MEAN_Z
    }

    /// One phrase for messages: "41% of texels are unit vectors (a normal map has at least
    /// 75%), mean z -0.97 (a normal map's is above 0.5)".
    pub fn describe(&self) -> String {
        format!(
            "{:.0}% of texels are unit vectors (a normal map has at least {:.0}%), mean z {:.2} \
             (a normal map's is above {})",
            self.unit_fraction * 100.0,
            MIN_UNIT_FRACTION * 100.0,
            self.mean_z,
            MIN_MEAN_Z
        )
    }
}

/// Measures [`NormalMapEvidence`] on up to 256 evenly spaced rows of `normals`. Two-channel
/// maps have z reconstructed as unit vectors by construction; their mean z still counts.
pub fn normal_map_evidence(normals: &PackedNormals) -> NormalMapEvidence {
    let (w, h) = (normals.width(), normals.height());
    let rows = h.clamp(1, SAMPLED_ROWS);
    let (mut xs, mut ys, mut zs) = (vec![0.0; w], vec![0.0; w], vec![0.0; w]);
    let (mut unit, mut z_sum, mut count) = (0usize, 0f64, 0usize);
    for i in 0..rows {
        let y = i * h / rows;
        normals.decode_row(y, &mut xs, &mut ys, &mut zs);
        for ((x, y), z) in xs.iter().zip(&ys).zip(&zs) {
            let len = (x * x + y * y + z * z).sqrt();
            if (len - 1.0).abs() <= UNIT_TOLERANCE {
                unit += 1;
            }
            z_sum += f64::from(*z);
            count += 1;
        }
    }
    let count = count.max(1);
    NormalMapEvidence {
        unit_fraction: unit as f32 / count as f32,
        mean_z: (z_sum / count as f64) as f32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aomap::{Convention, PackedData};

    fn rgb(w: usize, h: usize, f: impl Fn(usize, usize) -> [u8; 3]) -> PackedNormals {
        let data = (0..h)
            .flat_map(|y| (0..w).map(move |x| (x, y)))
            .flat_map(|(x, y)| f(x, y))
            .collect();
        PackedNormals::new(w, h, 3, PackedData::U8(data), Convention::OpenGl).unwrap()
    }

    #[test]
    fn normal_maps_pass_and_other_maps_fail() {
        let enc = |c: f32| ((c * 0.5 + 0.5) * 255.0).round() as u8;
        let bumpy = rgb(64, 40, |x, y| {
            let nx = (x as f32 * 0.4).sin() * 0.5;
            let ny = (y as f32 * 0.3).cos() * 0.4;
            let nz = (1.0 - nx * nx - ny * ny).sqrt();
            [enc(nx), enc(ny), enc(nz)]
        });
        let e = normal_map_evidence(&bumpy);
        assert!(e.is_normal_map(), "{e:?}");
        assert!(e.unit_fraction > 0.99, "{e:?}");
        let flat = rgb(8, 8, |_, _| [128, 128, 255]);
        assert!(normal_map_evidence(&flat).is_normal_map());
        // A grey map that is not exactly grey (JPEG noise keeps it RGB).
        let grey = rgb(32, 32, |x, y| {
            let v = (200 + (x * 7 + y * 3) % 50) as u8;
            [v, v.saturating_sub(1), v]
        });
        let e = normal_map_evidence(&grey);
        assert!(!e.is_normal_map(), "{e:?}");
        // An ORM map: white occlusion, mid roughness, no metal.
        let orm = rgb(32, 32, |x, _| [250, 100 + x as u8, 0]);
        let e = normal_map_evidence(&orm);
        assert!(!e.is_normal_map(), "{e:?}");
        assert!(e.describe().contains("unit vectors"));
    }
}
