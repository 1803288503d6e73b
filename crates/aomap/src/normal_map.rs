//! Decoded tangent-space normal maps.
//!
//! Storage is three `f32` planes (x, y, z), row-major. Planes suit every method here: the
//! differential stencil and the height integration read one component over whole rows, and
//! contiguous rows of one component autovectorise without shuffles (see `docs/differential.md`).

use crate::convention::Convention;
use crate::error::{Error, Result};
use crate::scalar_map::check_size;
use crate::wrap::Wrap;

/// A tangent-space normal map in the OpenGL frame (+x right, +y up the image, +z out).
///
/// Components are stored as decoded (`n = 2c − 1` for integer data), **not renormalised**: the
/// differential method is specified on the raw decoded vectors, and methods that need unit
/// normals normalise them themselves.
///
/// The map also knows how it is addressed beyond its borders, its [`Wrap`] ([`Wrap::Repeat`]
/// unless set with [`NormalMap::with_wrap`]): it is a property of the surface, so every method
/// run on the map, and every map derived from it, uses the same one.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalMap {
    width: usize,
    height: usize,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
    wrap: Wrap,
}

impl NormalMap {
    /// Builds a map from three row-major planes of `width * height` values each, already in the
    /// OpenGL frame.
    pub fn from_planes(
        width: usize,
        height: usize,
        x: Vec<f32>,
        y: Vec<f32>,
        z: Vec<f32>,
    ) -> Result<Self> {
        check_size(width, height)?;
        let n = width * height;
        for plane in [&x, &y, &z] {
            if plane.len() != n {
                return Err(Error::BufferSize {
                    expected: n,
                    actual: plane.len(),
                });
            }
        }
        Ok(Self {
            width,
            height,
            x,
            y,
            z,
            wrap: Wrap::default(),
        })
    }

    /// Builds a map from `f(x, y) = [nx, ny, nz]` (OpenGL frame) for every texel.
    pub fn from_fn(
        width: usize,
        height: usize,
        mut f: impl FnMut(usize, usize) -> [f32; 3],
    ) -> Result<Self> {
        check_size(width, height)?;
        let n = width * height;
        let (mut xs, mut ys, mut zs) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        for row in 0..height {
            for col in 0..width {
                let [a, b, c] = f(col, row);
                xs.push(a);
                ys.push(b);
                zs.push(c);
            }
        }
        Ok(Self {
            width,
            height,
            x: xs,
            y: ys,
            z: zs,
            wrap: Wrap::default(),
        })
    }

    /// A flat map: every normal is (0, 0, 1).
    pub fn flat(width: usize, height: usize) -> Result<Self> {
        check_size(width, height)?;
        let n = width * height;
        Ok(Self {
            width,
            height,
            x: vec![0.0; n],
            y: vec![0.0; n],
            z: vec![1.0; n],
            wrap: Wrap::default(),
        })
    }

    /// How texels beyond the borders are addressed.
    pub fn wrap(&self) -> Wrap {
        self.wrap
    }

    /// The same map addressed with `wrap` beyond its borders (the texels are not touched).
    pub fn with_wrap(mut self, wrap: Wrap) -> Self {
        self.wrap = wrap;
        self
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Number of texels.
    pub fn len(&self) -> usize {
        self.width * self.height
    }

    /// Always false: a `NormalMap` cannot be empty.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The x plane (row-major).
    pub fn x(&self) -> &[f32] {
        &self.x
    }

    /// The y plane (row-major, OpenGL frame: +y is up the image).
    pub fn y(&self) -> &[f32] {
        &self.y
    }

    /// The z plane (row-major).
    pub fn z(&self) -> &[f32] {
        &self.z
    }

    /// The three planes, mutable.
    pub fn planes_mut(&mut self) -> (&mut [f32], &mut [f32], &mut [f32]) {
        (&mut self.x, &mut self.y, &mut self.z)
    }

    /// The normal at column `x`, row `y`. Panics when out of range (a programming error).
    #[inline]
    pub fn get(&self, x: usize, y: usize) -> [f32; 3] {
        let i = y * self.width + x;
        [self.x[i], self.y[i], self.z[i]]
    }

    /// A copy with every normal scaled to unit length (zero vectors become (0, 0, 1)).
    pub fn normalized(&self) -> NormalMap {
        let mut out = self.clone();
        let (xs, ys, zs) = out.planes_mut();
        for ((x, y), z) in xs.iter_mut().zip(ys.iter_mut()).zip(zs.iter_mut()) {
            [*x, *y, *z] = unit_or([*x, *y, *z], [0.0, 0.0, 1.0]);
        }
        out
    }

    /// Encodes as interleaved 8-bit RGB in the given convention: `v = round((n + 1) / 2 · 255)`.
    pub fn to_rgb8(&self, convention: Convention) -> Vec<u8> {
        self.encode_rgb(convention, 255.0)
            .map(|v| v as u8)
            .collect()
    }

    /// Encodes as interleaved 16-bit RGB in the given convention.
    pub fn to_rgb16(&self, convention: Convention) -> Vec<u16> {
        self.encode_rgb(convention, 65535.0)
            .map(|v| v as u16)
            .collect()
    }

    fn encode_rgb(&self, convention: Convention, max: f32) -> impl Iterator<Item = f32> + '_ {
        let ys = convention.y_sign();
        (0..self.len()).flat_map(move |i| {
            [self.x[i], self.y[i] * ys, self.z[i]]
                .map(|n| (((n + 1.0) * 0.5).clamp(0.0, 1.0) * max).round())
        })
    }
}

/// `n / |n|`, or `fallback` where `n` has no direction (zero length, or not finite).
#[inline(always)]
pub(crate) fn unit_or([x, y, z]: [f32; 3], fallback: [f32; 3]) -> [f32; 3] {
    let len = (x * x + y * y + z * z).sqrt();
    if len > 1e-12 && len.is_finite() {
        [x / len, y / len, z / len]
    } else {
        fallback
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_u8_without_renormalising() {
        let m =
            NormalMap::from_interleaved_u8(1, 1, 3, &[255, 0, 128], Convention::OpenGl).unwrap();
        let [x, y, z] = m.get(0, 0);
        assert!((x - 1.0).abs() < 1e-6);
        assert_eq!(y, -1.0);
        assert!((z - (128.0 / 255.0 * 2.0 - 1.0)).abs() < 1e-7);
    }

    #[test]
    fn directx_negates_y() {
        let gl = NormalMap::from_interleaved_u8(1, 1, 4, &[10, 200, 250, 7], Convention::OpenGl)
            .unwrap();
        let dx = NormalMap::from_interleaved_u8(1, 1, 4, &[10, 200, 250, 7], Convention::DirectX)
            .unwrap();
        assert_eq!(gl.get(0, 0)[1], -dx.get(0, 0)[1]);
        assert_eq!(gl.get(0, 0)[0], dx.get(0, 0)[0]);
    }

    #[test]
    fn two_channels_reconstruct_z() {
        let m =
            NormalMap::from_interleaved_u16(1, 1, 2, &[32768, 32768], Convention::OpenGl).unwrap();
        assert!((m.get(0, 0)[2] - 1.0).abs() < 1e-4);
        let m = NormalMap::from_interleaved_u8(1, 1, 2, &[255, 255], Convention::OpenGl).unwrap();
        assert_eq!(m.get(0, 0)[2], 0.0);
    }

    #[test]
    fn float_sign_detection() {
        let signed = NormalMap::from_interleaved_f32(
            2,
            1,
            3,
            &[-0.5, 0.0, 0.8, 0.1, 0.2, 0.9],
            Convention::OpenGl,
        )
        .unwrap();
        assert_eq!(signed.get(0, 0), [-0.5, 0.0, 0.8]);
        let unsigned =
            NormalMap::from_interleaved_f32(1, 1, 3, &[0.5, 0.5, 1.0], Convention::OpenGl).unwrap();
        assert_eq!(unsigned.get(0, 0), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn non_finite_floats_do_not_decide_the_encoding() {
        // A map encoded in [0, 1] with one −∞ texel is still read as encoded (n = 2c − 1), and
        // every non-finite component decodes as 0.
        let data = [0.5, 0.5, 1.0, f32::NEG_INFINITY, f32::NAN, f32::INFINITY];
        let m = NormalMap::from_interleaved_f32(2, 1, 3, &data, Convention::OpenGl).unwrap();
        assert_eq!(m.get(0, 0), [0.0, 0.0, 1.0]);
        assert_eq!(m.get(1, 0), [0.0, 0.0, 0.0]);
        let signed = [-0.5, 0.0, 0.8, f32::NEG_INFINITY, 0.0, 1.0];
        let m = NormalMap::from_interleaved_f32(2, 1, 3, &signed, Convention::OpenGl).unwrap();
        assert_eq!(m.get(0, 0), [-0.5, 0.0, 0.8]);
        assert_eq!(m.get(1, 0), [0.0, 0.0, 1.0]);
    }

    #[test]
    fn single_channel_is_refused() {
        assert_eq!(
            NormalMap::from_interleaved_u8(2, 2, 1, &[0; 4], Convention::OpenGl),
            Err(Error::SingleChannel)
        );
    }

    #[test]
    fn rgb8_round_trip() {
        let data: Vec<u8> = (0..48).map(|i| (i * 5) as u8).collect();
        for conv in [Convention::OpenGl, Convention::DirectX] {
            let m = NormalMap::from_interleaved_u8(4, 4, 3, &data, conv).unwrap();
            assert_eq!(m.to_rgb8(conv), data);
        }
    }
}
