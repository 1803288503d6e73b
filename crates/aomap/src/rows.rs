//! Row access to normal data, shared by the stored forms of a normal map.
//!
//! Methods that stream over an image (the differential stencil) only ever need a few rows at a
//! time. [`NormalRows`] lets them read [`NormalMap`]'s `f32` planes in place, or unpack rows of a
//! [`PackedNormals`] image on demand, with one implementation of the method.

use crate::normal_map::NormalMap;
use crate::packed::PackedNormals;

/// A source of normal-map rows in the OpenGL frame.
pub trait NormalRows: Sync {
    /// Width in texels.
    fn width(&self) -> usize;
    /// Height in texels.
    fn height(&self) -> usize;
    /// Row `y` as borrowed `[x, y, z]` component slices, when the source stores planes.
    fn borrowed_row(&self, y: usize) -> Option<[&[f32]; 3]>;
    /// Unpacks row `y` into the three component slices (each `width` long).
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]);
}

impl NormalRows for NormalMap {
    fn width(&self) -> usize {
        NormalMap::width(self)
    }
    fn height(&self) -> usize {
        NormalMap::height(self)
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
    fn borrowed_row(&self, _y: usize) -> Option<[&[f32]; 3]> {
        None
    }
    fn decode_row_into(&self, y: usize, xs: &mut [f32], ys: &mut [f32], zs: &mut [f32]) {
        self.decode_row(y, xs, ys, zs)
    }
}

/// A small cache of unpacked rows, for sources that cannot lend planes.
///
/// Each slot holds one row's three components. [`RowCache::ensure`] unpacks the rows asked for
/// that are missing, evicting only rows outside the request, so a worker walking down the image
/// unpacks each row about once.
pub(crate) struct RowCache {
    slots: Vec<CachedRow>,
}

struct CachedRow {
    row: usize,
    x: Vec<f32>,
    y: Vec<f32>,
    z: Vec<f32>,
}

impl RowCache {
    /// A cache holding up to `capacity` rows of `width` texels.
    pub(crate) fn new(width: usize, capacity: usize) -> Self {
        let empty = || CachedRow {
            row: usize::MAX,
            x: vec![0.0; width],
            y: vec![0.0; width],
            z: vec![0.0; width],
        };
        Self {
            slots: (0..capacity).map(|_| empty()).collect(),
        }
    }

    /// Makes every row of `needed` available (`needed.len()` must not exceed the capacity).
    pub(crate) fn ensure<S: NormalRows + ?Sized>(&mut self, src: &S, needed: &[usize]) {
        debug_assert!(needed.len() <= self.slots.len());
        for &r in needed {
            if self.slots.iter().any(|s| s.row == r) {
                continue;
            }
            let slot = self
                .slots
                .iter_mut()
                .find(|s| !needed.contains(&s.row))
                .expect("capacity covers every requested row");
            src.decode_row_into(r, &mut slot.x, &mut slot.y, &mut slot.z);
            slot.row = r;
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
