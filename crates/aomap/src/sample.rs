//! Bilinear sampling at texel-centre coordinates.
//!
//! Coordinates are in texels with texel `(i, j)` at exactly `(i, j)`: a sample at whole
//! coordinates returns that texel, and between texels the four neighbours are blended:
//!
//! ```text
//! S(u, v) = (1−tx)(1−ty)·T(x0, y0) + tx(1−ty)·T(x0+1, y0) + (1−tx)ty·T(x0, y0+1) + tx·ty·T(x0+1, y0+1)
//! x0 = ⌊u⌋, tx = u − x0, y0 = ⌊v⌋, ty = v − y0
//! ```
//!
//! with every index addressed through the [`Wrap`] mode.

use crate::normal_map::NormalMap;
use crate::scalar_map::ScalarMap;
use crate::wrap::Wrap;

/// The four texels and weights of a bilinear sample along one axis pair.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Footprint {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
    pub tx: f32,
    pub ty: f32,
}

#[inline]
fn footprint(u: f32, v: f32, width: usize, height: usize, wrap: Wrap) -> Footprint {
    let fu = u.floor();
    let fv = v.floor();
    let (iu, iv) = (fu as isize, fv as isize);
    Footprint {
        x0: wrap.index(iu, width),
        x1: wrap.index(iu + 1, width),
        y0: wrap.index(iv, height),
        y1: wrap.index(iv + 1, height),
        tx: u - fu,
        ty: v - fv,
    }
}

/// The blend of the formula above over the texels of `f` of `plane` (rows of `width`): what
/// [`sample_scalar`] returns for the footprint it finds.
#[inline(always)]
pub(crate) fn blend(plane: &[f32], width: usize, f: &Footprint) -> f32 {
    let a = plane[f.y0 * width + f.x0];
    let b = plane[f.y0 * width + f.x1];
    let c = plane[f.y1 * width + f.x0];
    let d = plane[f.y1 * width + f.x1];
    let top = a + (b - a) * f.tx;
    let bottom = c + (d - c) * f.tx;
    top + (bottom - top) * f.ty
}

/// Bilinear sample of a normal map at `(u, v)` (column, row), not renormalised, the neighbours
/// beyond the borders addressed with the map's [`NormalMap::wrap`].
pub fn sample_normal(map: &NormalMap, u: f32, v: f32) -> [f32; 3] {
    let f = footprint(u, v, map.width(), map.height(), map.wrap());
    let w = map.width();
    [
        blend(map.x(), w, &f),
        blend(map.y(), w, &f),
        blend(map.z(), w, &f),
    ]
}

/// Bilinear sample of a scalar map at `(u, v)` (column, row).
pub fn sample_scalar(map: &ScalarMap, u: f32, v: f32, wrap: Wrap) -> f32 {
    let f = footprint(u, v, map.width(), map.height(), wrap);
    blend(map.data(), map.width(), &f)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_coordinates_return_the_texel() {
        let m = ScalarMap::from_fn(3, 2, |x, y| (x + 10 * y) as f32).unwrap();
        assert_eq!(sample_scalar(&m, 2.0, 1.0, Wrap::Clamp), 12.0);
        assert_eq!(sample_scalar(&m, -1.0, 0.0, Wrap::Repeat), 2.0);
        assert_eq!(sample_scalar(&m, -1.0, 0.0, Wrap::Clamp), 0.0);
    }

    #[test]
    fn midpoints_average() {
        let m = ScalarMap::from_fn(2, 2, |x, y| (x + 10 * y) as f32).unwrap();
        assert!((sample_scalar(&m, 0.5, 0.5, Wrap::Clamp) - 5.5).abs() < 1e-6);
        // Repeat blends the last column with the first.
        assert!((sample_scalar(&m, 1.5, 0.0, Wrap::Repeat) - 0.5).abs() < 1e-6);
    }
}
