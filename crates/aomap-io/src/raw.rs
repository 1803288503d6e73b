//! The raw image every decoder produces and every encoder consumes.
//!
//! A [`RawImage`] is interleaved samples, rows from the top, in the file's own sample type
//! (8-bit as `u8`, 16-bit as `u16`, float as `f32`) with no colour conversion. Decoders stop
//! there; [`RawImage::into_packed`] applies the normal-map checks. Encoders take one built from
//! a scalar or a normal map by [`RawImage::from_scalar`] and [`RawImage::from_normals`], which
//! hold the quantisation rules, so that every format writes the same values.

use aomap::{Convention, NormalMap, PackedData, PackedNormals, ScalarMap};

use crate::error::IoErrorKind;

/// Decoded texels, or texels to encode.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct RawImage {
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// Samples per texel (1 grey, 2 grey + alpha or RG, 3 RGB, 4 RGBA).
    pub(crate) channels: usize,
    /// `width × height × channels` samples.
    pub(crate) data: PackedData,
}

/// The sample type an encoder wants.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Samples {
    U8,
    U16,
    F32,
}

impl RawImage {
    /// A scalar map as one channel: `round(clamp(v, 0, 1) · max)` for the integer types
    /// ([`ScalarMap::to_u8`], [`ScalarMap::to_u16`]); `f32` keeps the values unchanged.
    pub(crate) fn from_scalar(map: &ScalarMap, samples: Samples) -> Self {
        let data = match samples {
            Samples::U8 => PackedData::U8(map.to_u8()),
            Samples::U16 => PackedData::U16(map.to_u16()),
            Samples::F32 => PackedData::F32(map.data().to_vec()),
        };
        RawImage {
            width: map.width(),
            height: map.height(),
            channels: 1,
            data,
        }
    }

    /// A normal map as RGB in `convention`: `round((n + 1) / 2 · max)` for the integer types
    /// (see [`NormalMap::to_rgb8`]); `f32` holds `clamp((n + 1) / 2, 0, 1)`, encoded like the
    /// integers rather than signed, so that a map with no negative component reads back the same.
    pub(crate) fn from_normals(map: &NormalMap, convention: Convention, samples: Samples) -> Self {
        let data = match samples {
            Samples::U8 => PackedData::U8(map.to_rgb8(convention)),
            Samples::U16 => PackedData::U16(map.to_rgb16(convention)),
            Samples::F32 => {
                let sign = convention.y_sign();
                let enc = |n: f32| ((n + 1.0) * 0.5).clamp(0.0, 1.0);
                let mut v = Vec::with_capacity(map.width() * map.height() * 3);
                for y in 0..map.height() {
                    for x in 0..map.width() {
                        let [nx, ny, nz] = map.get(x, y);
                        v.extend_from_slice(&[enc(nx), enc(ny * sign), enc(nz)]);
                    }
                }
                PackedData::F32(v)
            }
        };
        RawImage {
            width: map.width(),
            height: map.height(),
            channels: 3,
            data,
        }
    }

    /// Refuses grey data and wraps the rest as [`PackedNormals`].
    pub(crate) fn into_packed(self, convention: Convention) -> Result<PackedNormals, IoErrorKind> {
        if self.channels == 1 || is_grey(&self.data, self.channels) {
            return Err(IoErrorKind::SingleChannel);
        }
        PackedNormals::new(
            self.width,
            self.height,
            self.channels,
            self.data,
            convention,
        )
        .map_err(|source| match source {
            aomap::Error::SingleChannel => IoErrorKind::SingleChannel,
            source => IoErrorKind::Invalid(source),
        })
    }
}

/// True when data with three or more channels has R = G = B in every texel: a grey (height,
/// AO, roughness) map saved as RGB. A real normal map differs in its first texel, so the scan
/// almost always stops at once.
fn is_grey(data: &PackedData, channels: usize) -> bool {
    fn all_equal<T: PartialEq>(v: &[T], channels: usize) -> bool {
        v.chunks_exact(channels)
            .all(|px| px[0] == px[1] && px[1] == px[2])
    }
    if channels < 3 {
        return false;
    }
    match data {
        PackedData::U8(v) => all_equal(v, channels),
        PackedData::U16(v) => all_equal(v, channels),
        PackedData::F32(v) => all_equal(v, channels),
    }
}

/// Refuses dimensions over the pixel budget.
pub(crate) fn check_pixels(width: u64, height: u64, max: u64) -> Result<(), IoErrorKind> {
    if width.saturating_mul(height) > max {
        Err(IoErrorKind::TooManyPixels { width, height, max })
    } else {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grey_detection() {
        assert!(is_grey(&PackedData::U8(vec![1, 1, 1, 9, 9, 9]), 3));
        assert!(is_grey(&PackedData::U8(vec![1, 1, 1, 0, 9, 9, 9, 255]), 4));
        assert!(!is_grey(&PackedData::U8(vec![1, 1, 1, 9, 9, 8]), 3));
        assert!(!is_grey(&PackedData::U16(vec![5, 5]), 2));
        assert!(is_grey(&PackedData::F32(vec![0.5; 6]), 3));
        assert!(!is_grey(&PackedData::F32(vec![0.5, 0.5, f32::NAN]), 3));
    }

    #[test]
    fn pixel_budget() {
        assert!(check_pixels(4, 4, 16).is_ok());
        assert!(matches!(
            check_pixels(5, 4, 16),
            Err(IoErrorKind::TooManyPixels {
                width: 5,
                height: 4,
                max: 16,
            })
        ));
        assert!(check_pixels(u64::MAX, u64::MAX, u64::MAX).is_ok());
        assert!(check_pixels(u64::MAX, 2, u64::MAX - 1).is_err());
    }

    #[test]
    fn float_normals_are_encoded() {
        let flat = NormalMap::flat(2, 1).unwrap();
        let raw = RawImage::from_normals(&flat, Convention::OpenGl, Samples::F32);
        assert_eq!(raw.channels, 3);
        assert_eq!(
            raw.data,
            PackedData::F32(vec![0.5, 0.5, 1.0, 0.5, 0.5, 1.0])
        );
        let grey = ScalarMap::from_vec(2, 1, vec![0.0, 2.0]).unwrap();
        let raw = RawImage::from_scalar(&grey, Samples::U8);
        assert_eq!(raw.data, PackedData::U8(vec![0, 255]));
        let raw = RawImage::from_scalar(&grey, Samples::F32);
        assert_eq!(raw.data, PackedData::F32(vec![0.0, 2.0]));
    }
}
