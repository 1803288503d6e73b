//! Normal maps kept in their compact decoded-image form and unpacked row by row.
//!
//! A decoded 8192² RGB8 image takes 192 MiB; the same normals as three `f32` planes take 768 MiB.
//! [`PackedNormals`] keeps the image's own interleaved buffer (8-bit, 16-bit or float) and turns
//! rows into OpenGL-frame `f32` components on demand, exactly as [`NormalMap`]'s constructors do,
//! so a streaming method (the differential stencil) never needs the planes in memory at once.

use crate::convention::Convention;
use crate::error::{Error, Result};
use crate::normal_map::NormalMap;
use crate::scalar_map::check_size;

/// The interleaved texel data of a decoded image.
#[derive(Debug, Clone, PartialEq)]
pub enum PackedData {
    /// 8-bit channels, `c = v / 255`.
    U8(Vec<u8>),
    /// 16-bit channels, `c = v / 65535`.
    U16(Vec<u16>),
    /// Float channels; signed (`n = c`) when any used value is negative, else `n = 2c − 1`.
    F32(Vec<f32>),
}

impl PackedData {
    fn len(&self) -> usize {
        match self {
            PackedData::U8(v) => v.len(),
            PackedData::U16(v) => v.len(),
            PackedData::F32(v) => v.len(),
        }
    }
}

/// A normal map as interleaved image data with 2, 3 or 4 channels and its convention.
///
/// Decoding rules (the same as [`NormalMap::from_interleaved_u8`] and friends): `n = 2c − 1`,
/// not renormalised; DirectX maps have y negated; two channels (RG) get
/// `z = sqrt(max(0, 1 − x² − y²))`; alpha is ignored; non-finite floats decode as 0.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedNormals {
    width: usize,
    height: usize,
    channels: usize,
    data: PackedData,
    convention: Convention,
    signed: bool,
}

impl PackedNormals {
    /// Wraps interleaved `data` of `width × height` texels with `channels` values each.
    pub fn new(
        width: usize,
        height: usize,
        channels: usize,
        data: PackedData,
        convention: Convention,
    ) -> Result<Self> {
        check_size(width, height)?;
        match channels {
            1 => return Err(Error::SingleChannel),
            2..=4 => {}
            other => return Err(Error::UnsupportedChannels(other)),
        }
        let expected = width * height * channels;
        if data.len() != expected {
            return Err(Error::BufferSize {
                expected,
                actual: data.len(),
            });
        }
        let signed = match &data {
            PackedData::F32(v) => {
                let used = channels.min(3);
                v.chunks_exact(channels)
                    .any(|px| px[..used].iter().any(|&c| c < 0.0))
            }
            _ => false,
        };
        Ok(Self {
            width,
            height,
            channels,
            data,
            convention,
            signed,
        })
    }

    /// Width in texels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in texels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Channels per texel (2, 3 or 4).
    pub fn channels(&self) -> usize {
        self.channels
    }

    /// The interleaved data.
    pub fn data(&self) -> &PackedData {
        &self.data
    }

    /// The convention the data is decoded with.
    pub fn convention(&self) -> Convention {
        self.convention
    }

    /// Decodes row `y` into the three component slices (each `width` long).
    pub fn decode_row(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        let (w, c) = (self.width, self.channels);
        let range = y * w * c..(y + 1) * w * c;
        let sign = self.convention.y_sign();
        match &self.data {
            PackedData::U8(v) => {
                let lut = u8_lut();
                decode_span(&v[range], c, sign, |t| lut[*t as usize], xs, ys, zs)
            }
            PackedData::U16(v) => decode_span(
                &v[range],
                c,
                sign,
                |t| *t as f32 * (2.0 / 65535.0) - 1.0,
                xs,
                ys,
                zs,
            ),
            PackedData::F32(v) => {
                let clean = |t: f32| if t.is_finite() { t } else { 0.0 };
                if self.signed {
                    decode_span(&v[range], c, sign, |t| clean(*t), xs, ys, zs)
                } else {
                    decode_span(&v[range], c, sign, |t| clean(*t * 2.0 - 1.0), xs, ys, zs)
                }
            }
        }
    }

    /// Unpacks every row into a [`NormalMap`] of `f32` planes.
    pub fn to_normal_map(&self) -> NormalMap {
        let n = self.width * self.height;
        let (mut xs, mut ys, mut zs) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        let w = self.width;
        for (y, ((rx, ry), rz)) in xs
            .chunks_exact_mut(w)
            .zip(ys.chunks_exact_mut(w))
            .zip(zs.chunks_exact_mut(w))
            .enumerate()
        {
            self.decode_row(y, rx, ry, rz);
        }
        NormalMap::from_planes(self.width, self.height, xs, ys, zs)
            .expect("sizes checked on construction")
    }
}

/// `n = 2·v/255 − 1` for every 8-bit value.
fn u8_lut() -> &'static [f32; 256] {
    static LUT: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    LUT.get_or_init(|| std::array::from_fn(|v| v as f32 / 255.0 * 2.0 - 1.0))
}

fn decode_span<T>(
    src: &[T],
    channels: usize,
    y_sign: f32,
    decode: impl Fn(&T) -> f32,
    xs: &mut [f32],
    ys: &mut [f32],
    zs: &mut [f32],
) {
    for (((px, x), y), z) in src
        .chunks_exact(channels)
        .zip(xs.iter_mut())
        .zip(ys.iter_mut())
        .zip(zs.iter_mut())
    {
        let nx = decode(&px[0]);
        let ny = decode(&px[1]);
        *x = nx;
        *y = ny * y_sign;
        *z = if channels == 2 {
            (1.0 - nx * nx - ny * ny).max(0.0).sqrt()
        } else {
            decode(&px[2])
        };
    }
}
