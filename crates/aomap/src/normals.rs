//! Normals of a height field: what a baker writes for a surface given as heights.

use crate::normal_map::NormalMap;
use crate::scalar_map::ScalarMap;
use crate::wrap::Wrap;
use rayon::prelude::*;

/// Unit normals of a height field (texel units) from central differences, in the OpenGL frame.
///
/// ```text
/// p = ∂h/∂x   ≈ (h(x + 1, row) − h(x − 1, row)) / 2
/// q = ∂h/∂row ≈ (h(x, row + 1) − h(x, row − 1)) / 2
/// n = normalize(−p, +q, 1)
/// ```
///
/// The surface is `z = h(x, row)`; its upward normal is `(−∂h/∂x, −∂h/∂y, 1)` with `y` pointing up
/// the image, i.e. `y = −row`, hence `+q` in the y component. Out-of-range neighbours are
/// addressed with `wrap` (`Repeat` for tiling textures; `Clamp` repeats the edge texel, which
/// halves the difference on the border), and the map returned is addressed with it.
pub fn normals_from_height(height: &ScalarMap, wrap: Wrap) -> NormalMap {
    let (w, h) = (height.width(), height.height());
    let n = w * h;
    let (mut xs, mut ys, mut zs) = (vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]);
    xs.par_chunks_mut(w)
        .zip(ys.par_chunks_mut(w))
        .zip(zs.par_chunks_mut(w))
        .enumerate()
        .for_each(|(row, ((xr, yr), zr))| {
            let up = height.row(wrap.index(row as isize - 1, h));
            let down = height.row(wrap.index(row as isize + 1, h));
            let cur = height.row(row);
            for x in 0..w {
                let left = cur[wrap.index(x as isize - 1, w)];
                let right = cur[wrap.index(x as isize + 1, w)];
                let p = (right - left) * 0.5;
                let q = (down[x] - up[x]) * 0.5;
                let inv = 1.0 / (p * p + q * q + 1.0).sqrt();
                xr[x] = -p * inv;
                yr[x] = q * inv;
                zr[x] = inv;
            }
        });
    NormalMap::from_planes(w, h, xs, ys, zs)
        .expect("sizes come from a valid ScalarMap")
        .with_wrap(wrap)
}
