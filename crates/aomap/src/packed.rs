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
use crate::wrap::Wrap;

/// The interleaved texel data of a decoded image.
#[derive(Debug, Clone, PartialEq)]
pub enum PackedData {
    /// 8-bit channels, `c = v / 255`.
    U8(Vec<u8>),
    /// 16-bit channels, `c = v / 65535`.
    U16(Vec<u16>),
    /// Float channels; signed (`n = c`) when any used finite value is negative, else
    /// `n = 2c − 1`.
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
///
/// Like [`NormalMap`], it carries its [`Wrap`] ([`Wrap::Repeat`] unless set with
/// [`PackedNormals::with_wrap`]), which [`PackedNormals::to_normal_map`] keeps.
#[derive(Debug, Clone, PartialEq)]
pub struct PackedNormals {
    width: usize,
    height: usize,
    channels: usize,
    data: PackedData,
    convention: Convention,
    signed: bool,
    wrap: Wrap,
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
                // −∞ is below zero but decodes as 0 like every non-finite value: it must not
                // make a map encoded in [0, 1] read as signed.
                v.chunks_exact(channels)
                    .any(|px| px[..used].iter().any(|&c| c < 0.0 && c.is_finite()))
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
            wrap: Wrap::default(),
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

    /// The same data decoded with another convention (the texels are not touched).
    pub fn with_convention(mut self, convention: Convention) -> Self {
        self.convention = convention;
        self
    }

    /// How texels beyond the borders are addressed.
    pub fn wrap(&self) -> Wrap {
        self.wrap
    }

    /// The same data addressed with `wrap` beyond its borders.
    pub fn with_wrap(mut self, wrap: Wrap) -> Self {
        self.wrap = wrap;
        self
    }

    /// Row `y`'s bytes and the channel count, when the texels are 8-bit with 3 or 4 channels
    /// (see [`NormalRows::rgb8_row`](crate::rows::NormalRows::rgb8_row)).
    pub(crate) fn rgb8_row(&self, y: usize) -> Option<(&[u8], usize)> {
        let (w, c) = (self.width, self.channels);
        match &self.data {
            PackedData::U8(v) if c >= 3 => Some((&v[y * w * c..(y + 1) * w * c], c)),
            _ => None,
        }
    }

    /// Decodes row `y` into the three component slices (each `width` long).
    pub fn decode_row(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        let (w, c) = (self.width, self.channels);
        let range = y * w * c..(y + 1) * w * c;
        let out = Components {
            xs,
            ys,
            zs,
            y_sign: self.convention.y_sign(),
        };
        match &self.data {
            PackedData::U8(v) => out.decode(&v[range], c, decode_u8),
            PackedData::U16(v) => out.decode(&v[range], c, |t| t as f32 * (2.0 / 65535.0) - 1.0),
            PackedData::F32(v) => {
                let clean = |t: f32| if t.is_finite() { t } else { 0.0 };
                if self.signed {
                    out.decode(&v[range], c, clean)
                } else {
                    out.decode(&v[range], c, |t| clean(t * 2.0 - 1.0))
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
            .with_wrap(self.wrap)
    }
}

/// The component an 8-bit channel value `t` decodes to: `t · 2/255 − 1`, from a table of the
/// 256 values (one load per channel instead of a conversion, a product and a difference).
#[inline(always)]
pub(crate) fn decode_u8(t: u8) -> f32 {
    U8_COMPONENTS[usize::from(t)]
}

/// `t · 2/255 − 1` for every 8-bit `t`, in `f32` arithmetic (the same operations at compile
/// time as at run time: IEEE arithmetic is exact to specify).
const U8_COMPONENTS: [f32; 256] = {
    let mut table = [0.0f32; 256];
    let mut t = 0;
    while t < 256 {
        table[t] = t as f32 * (2.0 / 255.0) - 1.0;
        t += 1;
    }
    table
};

/// The destination of one decoded row.
struct Components<'a> {
    xs: &'a mut [f32],
    ys: &'a mut [f32],
    zs: &'a mut [f32],
    y_sign: f32,
}

impl Components<'_> {
    /// Decodes interleaved `src` with `channels` values per texel (dispatching to a loop with the
    /// channel count known at compile time, which the optimiser unrolls and vectorises).
    fn decode<T: Copy>(self, src: &[T], channels: usize, decode: impl Fn(T) -> f32) {
        match channels {
            2 => self.decode_n::<T, 2>(src, decode),
            3 => self.decode_n::<T, 3>(src, decode),
            _ => self.decode_n::<T, 4>(src, decode),
        }
    }

    fn decode_n<T: Copy, const C: usize>(self, src: &[T], decode: impl Fn(T) -> f32) {
        let y_sign = self.y_sign;
        for (((px, x), y), z) in src
            .chunks_exact(C)
            .zip(self.xs.iter_mut())
            .zip(self.ys.iter_mut())
            .zip(self.zs.iter_mut())
        {
            let nx = decode(px[0]);
            let ny = decode(px[1]);
            *x = nx;
            *y = ny * y_sign;
            *z = if C == 2 {
                (1.0 - nx * nx - ny * ny).max(0.0).sqrt()
            } else {
                decode(px[2])
            };
        }
    }
}

/// Decoding interleaved texels into planes goes through [`PackedNormals`], so these
/// constructors live here (the plane type itself knows nothing of packed data).
impl NormalMap {
    /// Decodes interleaved 8-bit data with `channels` values per texel.
    ///
    /// `c = v / 255`, `n = 2c − 1`. Three or four channels: RGB(A), alpha ignored. Two channels:
    /// RG with `z = sqrt(max(0, 1 − x² − y²))`. One channel is refused ([`Error::SingleChannel`]).
    pub fn from_interleaved_u8(
        width: usize,
        height: usize,
        channels: usize,
        data: &[u8],
        convention: Convention,
    ) -> Result<Self> {
        Ok(PackedNormals::new(
            width,
            height,
            channels,
            PackedData::U8(data.to_vec()),
            convention,
        )?
        .to_normal_map())
    }

    /// Decodes interleaved 16-bit data: `c = v / 65535`, `n = 2c − 1`; channels as for 8-bit.
    pub fn from_interleaved_u16(
        width: usize,
        height: usize,
        channels: usize,
        data: &[u16],
        convention: Convention,
    ) -> Result<Self> {
        Ok(PackedNormals::new(
            width,
            height,
            channels,
            PackedData::U16(data.to_vec()),
            convention,
        )?
        .to_normal_map())
    }

    /// Decodes interleaved float data; channels as for 8-bit.
    ///
    /// If any finite value (over the channels used) is below zero the data is taken as stored
    /// signed in `[−1, 1]` (`n = c`); otherwise it is encoded like integer data (`n = 2c − 1`).
    /// Non-finite values decode as 0 and do not count for the choice.
    pub fn from_interleaved_f32(
        width: usize,
        height: usize,
        channels: usize,
        data: &[f32],
        convention: Convention,
    ) -> Result<Self> {
        Ok(PackedNormals::new(
            width,
            height,
            channels,
            PackedData::F32(data.to_vec()),
            convention,
        )?
        .to_normal_map())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_8_bit_table_is_the_formula_computed_at_run_time() {
        for t in 0..=255u8 {
            let at_run_time = std::hint::black_box(t) as f32 * std::hint::black_box(2.0f32 / 255.0)
                - std::hint::black_box(1.0f32);
            assert_eq!(decode_u8(t).to_bits(), at_run_time.to_bits(), "{t}");
        }
        assert_eq!((decode_u8(0), decode_u8(255)), (-1.0, 1.0));
    }
}
