//! Row access to normal data, shared by the stored forms of a normal map.
//!
//! Methods that stream over an image (the differential stencil) only ever need a few rows at a
//! time. [`NormalRows`] lets them read [`NormalMap`]'s `f32` planes in place, or unpack rows of a
//! [`PackedNormals`] image on demand, with one implementation of the method.
//!
//! A source also says how it is addressed beyond its borders ([`NormalRows::wrap`]): the wrap
//! is a property of the surface, read by every method from the normals it is given, not a
//! parameter repeated in each method's settings. [`WithWrap`] lends a borrowed map under
//! another wrap without copying it.

use crate::normal_map::NormalMap;
use crate::packed::PackedNormals;
use crate::wrap::Wrap;

/// A source of normal-map rows in the OpenGL frame.
pub trait NormalRows: Sync {
    /// Width in texels.
    fn width(&self) -> usize;
    /// Height in texels.
    fn height(&self) -> usize;
    /// How texels beyond the borders are addressed.
    fn wrap(&self) -> Wrap;
    /// Row `y` as borrowed `[x, y, z]` component slices, when the source stores planes.
    fn borrowed_row(&self, y: usize) -> Option<[&[f32]; 3]>;
    /// Row `y` as stored bytes with their channel count (3 or 4), when the source holds 8-bit
    /// RGB(A) texels that decode as `t · 2/255 − 1` per channel (the green negated for DirectX):
    /// what lets a scan of the texels that needs no arithmetic read the bytes themselves
    /// ([`Coverage::of_normals`](crate::coverage::Coverage::of_normals)).
    fn rgb8_row(&self, _y: usize) -> Option<(&[u8], usize)> {
        None
    }
    /// Unpacks row `y` into the three component slices (each `width` long).
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]);
    /// Unpacks the band of rows from `y0` into the three component slices, row after row (each
    /// a whole number of rows long, `y0` plus that number at most the height). A source that
    /// computes a row from its neighbours (a blur) does the band at once; the others unpack row
    /// by row.
    fn decode_rows_into(&self, y0: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        let w = self.width().max(1);
        for (r, ((x, y), z)) in xs
            .chunks_exact_mut(w)
            .zip(ys.chunks_exact_mut(w))
            .zip(zs.chunks_exact_mut(w))
            .enumerate()
        {
            self.decode_row_into(y0 + r, x, y, z);
        }
    }
}

/// Three planes of `len` values each in `buf` (grown as needed; the values are left as they
/// are), for a band of rows to be decoded into ([`NormalRows::decode_rows_into`]), with
/// [`PLANE_GAP`] values between them.
pub(crate) fn band_planes(buf: &mut Vec<f32>, len: usize) -> [&mut [f32]; 3] {
    let stride = len + PLANE_GAP;
    if buf.len() < 2 * stride + len {
        buf.resize(2 * stride + len, 0.0);
    }
    let (xs, rest) = buf.split_at_mut(stride);
    let (ys, zs) = rest.split_at_mut(stride);
    [&mut xs[..len], &mut ys[..len], &mut zs[..len]]
}

/// Values left between the planes of [`band_planes`]. Back to back, the three planes of a band
/// can sit at distances that the caches handle badly: on the development machine decoding 66
/// rows of 4096 or 8192 texels (the Neumann solver's bands of 64 rows with their two halo
/// rows) ran at 14–15 ns per texel instead of 1.1–1.5, 68 rows of 1024 or 2048 texels at
/// 3 ns, while 64 rows were fast at every width although their planes are a whole number of
/// pages apart too; the cause is not isolated. Gaps of 16, 64 and 1024 values were measured;
/// 64 is the first that gave 1.1–1.2 ns at every width and row count tried (2048 to 8192
/// texels, 64 to 68 rows). The smoothed normals' bands of 70 rows at 4096 texels
/// ([`SmoothedNormals`](crate::filter::SmoothedNormals)) are also faster with it.
pub(crate) const PLANE_GAP: usize = 64;

impl NormalRows for NormalMap {
    fn width(&self) -> usize {
        NormalMap::width(self)
    }
    fn height(&self) -> usize {
        NormalMap::height(self)
    }
    fn wrap(&self) -> Wrap {
        NormalMap::wrap(self)
    }
    fn borrowed_row(&self, y: usize) -> Option<[&[f32]; 3]> {
        let w = NormalMap::width(self);
        let r = y * w..(y + 1) * w;
        Some([&self.x()[r.clone()], &self.y()[r.clone()], &self.z()[r]])
    }
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        let [x, yy, z] = self.borrowed_row(y).expect("planes are always borrowable");
        xs.copy_from_slice(x);
        ys.copy_from_slice(yy);
        zs.copy_from_slice(z);
    }
}

impl NormalRows for PackedNormals {
    fn width(&self) -> usize {
        PackedNormals::width(self)
    }
    fn height(&self) -> usize {
        PackedNormals::height(self)
    }
    fn wrap(&self) -> Wrap {
        PackedNormals::wrap(self)
    }
    fn borrowed_row(&self, _y: usize) -> Option<[&[f32]; 3]> {
        None
    }
    fn rgb8_row(&self, y: usize) -> Option<(&[u8], usize)> {
        PackedNormals::rgb8_row(self, y)
    }
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        self.decode_row(y, xs, ys, zs)
    }
}

/// A borrowed normal source addressed with another [`Wrap`]: its rows, lent as they are.
///
/// What a caller uses once it has decided the wrap of a map it does not own (a map detected to
/// tile, say), instead of copying the map to set it.
#[derive(Debug, Clone, Copy)]
pub struct WithWrap<'a, N: ?Sized> {
    rows: &'a N,
    wrap: Wrap,
}

impl<'a, N: NormalRows + ?Sized> WithWrap<'a, N> {
    /// `rows` addressed with `wrap`.
    pub fn new(rows: &'a N, wrap: Wrap) -> Self {
        Self { rows, wrap }
    }

    /// The source lent.
    pub fn inner(&self) -> &'a N {
        self.rows
    }
}

impl<N: NormalRows + ?Sized> NormalRows for WithWrap<'_, N> {
    fn width(&self) -> usize {
        self.rows.width()
    }
    fn height(&self) -> usize {
        self.rows.height()
    }
    fn wrap(&self) -> Wrap {
        self.wrap
    }
    fn borrowed_row(&self, y: usize) -> Option<[&[f32]; 3]> {
        self.rows.borrowed_row(y)
    }
    fn rgb8_row(&self, y: usize) -> Option<(&[u8], usize)> {
        self.rows.rgb8_row(y)
    }
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        self.rows.decode_row_into(y, xs, ys, zs)
    }
    fn decode_rows_into(&self, y0: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        self.rows.decode_rows_into(y0, xs, ys, zs)
    }
}

/// A small cache of unpacked rows, for sources that cannot lend planes.
///
/// Each slot holds one row's three components. [`RowCache::ensure`] unpacks the rows asked for
/// that are missing, evicting the least recently used row outside the request, so a worker
/// walking down the image with a cache as tall as the rows one row reads unpacks each row
/// about once.
pub(crate) struct RowCache {
    slots: Vec<CachedRow>,
    /// Requests served so far: the clock of the slots' last use.
    clock: u64,
}

struct CachedRow {
    row: usize,
    /// When the row was last requested ([`RowCache::clock`]).
    used: u64,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl RowCache {
    /// A cache holding up to `capacity` rows of `width` texels.
    pub(crate) fn new(width: usize, capacity: usize) -> Self {
        let empty = || CachedRow {
            row: usize::MAX,
            used: 0,
            x: vec![0.0; width],
            y: vec![0.0; width],
            z: vec![0.0; width],
        };
        Self {
            slots: (0..capacity).map(|_| empty()).collect(),
            clock: 0,
        }
    }

    /// Makes every row of `needed` available (`needed.len()` must not exceed the capacity),
    /// decoding a missing row into the slot used least recently among those not needed: a
    /// caller walking down the rows keeps the ones it will read again for as long as the
    /// capacity allows.
    pub(crate) fn ensure<S: NormalRows + ?Sized>(&mut self, src: &S, needed: &[usize]) {
        debug_assert!(needed.len() <= self.slots.len());
        self.clock += 1;
        let now = self.clock;
        for &r in needed {
            if let Some(hit) = self.slots.iter_mut().find(|s| s.row == r) {
                hit.used = now;
                continue;
            }
            let slot = self
                .slots
                .iter_mut()
                .filter(|s| !needed.contains(&s.row))
                .min_by_key(|s| s.used)
                .expect("capacity covers every requested row");
            src.decode_row_into(r, &mut slot.x, &mut slot.y, &mut slot.z);
            slot.row = r;
            slot.used = now;
        }
    }

    /// Row `r`, which a previous [`RowCache::ensure`] made available.
    pub(crate) fn get(&self, r: usize) -> [&[f32]; 3] {
        let s = self
            .slots
            .iter()
            .find(|s| s.row == r)
            .expect("row was ensured before use");
        [&s.x, &s.y, &s.z]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::differential::{differential_ao, DifferentialParams};
    use crate::{Convention, PackedData};

    #[test]
    fn the_wrap_travels_with_the_map_and_a_lent_map_takes_its_own() {
        let bytes: Vec<u8> = (0..9 * 7 * 3).map(|i| (i * 53 % 251) as u8).collect();
        let packed = PackedNormals::new(9, 7, 3, PackedData::U8(bytes), Convention::OpenGl)
            .unwrap()
            .with_wrap(Wrap::Clamp);
        assert_eq!(NormalRows::wrap(&packed), Wrap::Clamp);
        let planes = packed.to_normal_map();
        assert_eq!(planes.wrap(), Wrap::Clamp, "unpacking keeps the wrap");
        let p = DifferentialParams {
            step: 2.0,
            ..DifferentialParams::default()
        };
        let clamped = differential_ao(&planes, &p).unwrap();
        let repeated = differential_ao(&planes.clone().with_wrap(Wrap::Repeat), &p).unwrap();
        assert_ne!(
            clamped, repeated,
            "the border rule changes the border texels"
        );
        let lent = WithWrap::new(&planes, Wrap::Repeat);
        assert_eq!(lent.wrap(), Wrap::Repeat);
        assert_eq!(differential_ao(&lent, &p).unwrap(), repeated);
        assert_eq!(
            differential_ao(&WithWrap::new(&packed, Wrap::Repeat), &p).unwrap(),
            repeated
        );
    }
}
