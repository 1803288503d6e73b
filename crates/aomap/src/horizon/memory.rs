//! The large planes of the horizon stage: allocated once per call, first touched by writes
//! spread over the workers, and (on Linux) backed by transparent huge pages where the system
//! allows them.
//!
//! A call holds one strip layout at a time (heights and the accumulator in `f32`, the three
//! normal components in 16-bit fixed point: 14 bytes per texel, 12 more for bent normals), the
//! second layout being built (or, for a square of whole strips, transposed) in the first one's
//! buffers, and the results written into planes that are done with; at 2048² a layout is about 59 MB, some
//! 14 000 pages of 4 KiB, each a fault on first touch. Advising the
//! kernel (`madvise(MADV_HUGEPAGE)`, honoured when `/sys/kernel/mm/transparent_hugepage/enabled`
//! is `always` or `madvise`) maps them 2 MiB at a time: `perf stat -e page-faults` on
//! `aomap-eval horizon-time` (2048², three calls, whole process, when both layouts were held
//! at once) went from 140 000 to 38 000
//! faults, the time change within the noise. Where the advice is refused or unknown the planes
//! are ordinary memory: results never depend on it.
//!
//! The planes start on cache lines, a few lines apart from each other ([`Plane`]), so that a
//! strip row is whole cache lines and the values of one sample do not compete for the same
//! cache sets.

use crate::simd::pages::advise_huge_pages;
use rayon::prelude::*;

/// A plane of `n` zeros, its pages advised to be huge and first touched by parallel writes.
///
/// (`vec![0.0; n]` maps the shared zero page lazily instead; a plane that is read before it is
/// written, an accumulator, then takes a second, copy-on-write fault per page, each with a TLB
/// shootdown across the cores.)
pub(crate) fn zeroed<T: Copy + Default + Send + Sync>(n: usize) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(n);
    advise_huge_pages(v.spare_capacity_mut());
    v.par_extend(rayon::iter::repeat_n(T::default(), n));
    v
}

/// Where the planes of one layout start: on a cache line, plane `k` of a call `k` × nine lines
/// into a page further than plane 0 ([`Plane::zeroed`]).
///
/// Why: the planes are large allocations, each starting at the same offset into a page (16
/// bytes past it, with glibc), and a strip is a whole number of pages long. A strip row then
/// straddles two cache lines, and the values a line group reads at one sample (the same row of
/// the same strips of every plane) all fall into one set of the first- and second-level
/// caches, where they take each other's places before they are read. Nine lines apart, the
/// sixteen rows of a plane that the sweep prefetches ahead (eight lines of 16-bit values,
/// sixteen of `f32`) cross the next plane's only where the two advance at different speeds.
const STAGGER_BYTES: usize = 9 * 64;

/// The cache line, bytes.
const LINE: usize = 64;

/// A plane of a strip layout, its values starting where [`STAGGER_BYTES`] says inside a
/// slightly larger buffer; it reads and writes as the slice of its values.
pub(crate) struct Plane<T> {
    buf: Vec<T>,
    start: usize,
    /// Which plane of its call it is (where it starts, [`Plane::zeroed`]).
    k: usize,
}

impl<T: Copy + Default + Send + Sync> Plane<T> {
    /// Plane `k` of a call: `n` zeros in a buffer allocated with [`zeroed`], starting on a
    /// cache line, `k` × [`STAGGER_BYTES`] past the first line boundary of the buffer.
    pub(crate) fn zeroed(n: usize, k: usize) -> Self {
        let size = std::mem::size_of::<T>().max(1);
        let (line, stagger) = (LINE / size, (k * STAGGER_BYTES) / size);
        let mut buf: Vec<T> = zeroed(n + line + stagger);
        // An offset that cannot be found (or none is needed) leaves the values unaligned:
        // slower, never different.
        let to_line = buf.as_ptr().align_offset(LINE);
        let start = if to_line < line { to_line } else { 0 } + stagger;
        buf.truncate(start + n);
        Self { buf, start, k }
    }

    /// Holds `n` values from now on: cut, or grown in its buffer where that has room, else a
    /// fresh plane with the same place on its lines (a grown vector would move to wherever
    /// the allocator puts it). Its values are not meant to be read before they are written.
    pub(crate) fn fit(&mut self, n: usize) {
        if self.start + n <= self.buf.capacity() {
            self.buf.resize(self.start + n, T::default());
        } else {
            *self = Self::zeroed(n, self.k);
        }
    }

    /// The whole buffer, to be written into afresh (the plane's values are not at its start).
    pub(crate) fn into_buffer(self) -> Vec<T> {
        self.buf
    }
}

impl<T> std::ops::Deref for Plane<T> {
    type Target = [T];

    fn deref(&self) -> &[T] {
        &self.buf[self.start..]
    }
}

impl<T> std::ops::DerefMut for Plane<T> {
    fn deref_mut(&mut self) -> &mut [T] {
        &mut self.buf[self.start..]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planes_start_on_lines_apart_and_stay_there() {
        for k in 0..7 {
            let p: Plane<i16> = Plane::zeroed(1000, k);
            assert_eq!(p.len(), 1000);
            assert!(p.iter().all(|&v| v == 0));
            let first_line = p.buf.as_ptr() as usize + p.buf.as_ptr().align_offset(LINE) * 2;
            assert_eq!(p.as_ptr() as usize, first_line + k * STAGGER_BYTES);
            assert_eq!(p.as_ptr() as usize % LINE, 0);
        }
        let mut p: Plane<f32> = Plane::zeroed(10, 2);
        p.iter_mut().enumerate().for_each(|(i, v)| *v = i as f32);
        p.fit(4);
        assert_eq!(&p[..], &[0.0, 1.0, 2.0, 3.0]);
        // Grown, within its buffer or beyond it: still on a line, still plane 2's place.
        for n in [10, 5000] {
            p.fit(n);
            assert_eq!(p.len(), n);
            let first_line = p.buf.as_ptr() as usize + p.buf.as_ptr().align_offset(LINE) * 4;
            assert_eq!(p.as_ptr() as usize, first_line + 2 * STAGGER_BYTES, "{n}");
        }
        let start = p.start;
        assert_eq!(p.into_buffer().len(), start + 5000);
    }

    #[test]
    fn zeroed_planes_hold_zeros() {
        for n in [0, 1, 1000, 5 << 20] {
            let v: Vec<f32> = zeroed(n);
            assert_eq!(v.len(), n);
            assert!(v.iter().all(|&x| x == 0.0));
        }
    }
}
