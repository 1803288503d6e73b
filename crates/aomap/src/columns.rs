//! Columns of a row-major plane gathered into a buffer where each is contiguous, and put back:
//! how the vertical passes of the separable filters and of the height integration's 2-D
//! transform treat columns as rows without a transposed copy of the whole plane (they take a
//! slice of the columns at a time).

use rayon::prelude::*;

use crate::simd::pages::prefetch_index;

/// Neighbouring columns one task gathers (whole cache lines of them for `f32`).
const GROUP: usize = 16;

/// Rows of a tile: the gather and the scatter move [`GROUP`] columns by `TILE_ROWS` rows
/// through a small tile, so that every access to the plane is a run along a row and every
/// access to the buffer a run along a column (no strided stores, no cache-set conflicts
/// between columns a whole column length apart).
const TILE_ROWS: usize = 16;

/// `buf[j·h + y] = data[y·w + cols[j]]` for every listed column `j` and row `y` of the
/// `w`-wide, `h`-high plane `data`; `buf` holds `cols.len() · h` values. Parallel over groups
/// of columns, each reading the plane a tile of rows at a time.
pub(crate) fn gather<T: Copy + Default + Send + Sync>(
    data: &[T],
    w: usize,
    h: usize,
    cols: &[usize],
    buf: &mut [T],
) {
    assert_eq!(buf.len(), cols.len() * h);
    if h == 0 {
        return;
    }
    // The cache lines of one row of a group: its `GROUP · size_of::<T>()` bytes, plus one
    // where they do not start a line; a line holds `per_line` values.
    let lines = (GROUP * std::mem::size_of::<T>()).div_ceil(64) + 1;
    let per_line = (64 / std::mem::size_of::<T>().max(1)).max(1);
    buf.par_chunks_mut(h * GROUP)
        .zip(cols.par_chunks(GROUP))
        .for_each(|(dst, group)| {
            let run = Run::of(group);
            let mut tile = [[T::default(); GROUP]; TILE_ROWS];
            for y0 in (0..h).step_by(TILE_ROWS) {
                let n = TILE_ROWS.min(h - y0);
                // Each row of a group is a short run a whole row length from the next, which
                // the hardware prefetchers do not follow: ask for the rows two tiles ahead.
                if let Some(&c0) = group.first() {
                    let ahead = (y0 + 2 * TILE_ROWS).min(h);
                    for y in ahead..(ahead + TILE_ROWS).min(h) {
                        let at = y * w + c0;
                        for l in 0..lines {
                            prefetch_index(data, at + l * per_line);
                        }
                    }
                }
                for (k, t) in tile[..n].iter_mut().enumerate() {
                    let row = &data[(y0 + k) * w..(y0 + k + 1) * w];
                    let t = &mut t[..group.len()];
                    match run {
                        Run::Up(c0) => t.copy_from_slice(&row[c0..c0 + t.len()]),
                        Run::Down(c) => {
                            t.copy_from_slice(&row[c..c + t.len()]);
                            t.reverse();
                        }
                        Run::Scattered => {
                            for (t, &c) in t.iter_mut().zip(group) {
                                *t = row[c];
                            }
                        }
                    }
                }
                for (j, col) in dst.chunks_exact_mut(h).enumerate() {
                    for (d, t) in col[y0..y0 + n].iter_mut().zip(&tile[..n]) {
                        *d = t[j];
                    }
                }
            }
        });
}

/// The inverse of [`gather`]: `data[y·w + cols[j]] = buf[j·h + y]`. Parallel over bands of
/// `rows_per_task` rows, each written a tile of rows at a time.
pub(crate) fn scatter<T: Copy + Default + Send + Sync>(
    buf: &[T],
    cols: &[usize],
    data: &mut [T],
    w: usize,
    h: usize,
    rows_per_task: usize,
) {
    assert_eq!(buf.len(), cols.len() * h);
    if w == 0 {
        return;
    }
    let rpt = rows_per_task.max(1);
    let runs: Vec<Run> = cols.chunks(GROUP).map(Run::of).collect();
    data.par_chunks_mut(w * rpt)
        .enumerate()
        .for_each(|(t, band)| {
            let mut tile = [[T::default(); TILE_ROWS]; GROUP];
            for (b, rows) in band.chunks_mut(w * TILE_ROWS).enumerate() {
                let y0 = t * rpt + b * TILE_ROWS;
                let n = rows.len() / w;
                for (g, (group, &run)) in cols.chunks(GROUP).zip(&runs).enumerate() {
                    for (j, tj) in tile[..group.len()].iter_mut().enumerate() {
                        let at = (g * GROUP + j) * h + y0;
                        tj[..n].copy_from_slice(&buf[at..at + n]);
                    }
                    for (k, row) in rows.chunks_exact_mut(w).enumerate() {
                        let tile = &tile[..group.len()];
                        match run {
                            Run::Up(c0) => {
                                for (d, tj) in row[c0..c0 + tile.len()].iter_mut().zip(tile) {
                                    *d = tj[k];
                                }
                            }
                            Run::Down(c) => {
                                let dst = &mut row[c..c + tile.len()];
                                for (d, tj) in dst.iter_mut().rev().zip(tile) {
                                    *d = tj[k];
                                }
                            }
                            Run::Scattered => {
                                for (tj, &c) in tile.iter().zip(group) {
                                    row[c] = tj[k];
                                }
                            }
                        }
                    }
                }
            }
        });
}

/// The shape of a group of columns: consecutive ones (the usual case) are moved as runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Run {
    /// `c0, c0 + 1, …`.
    Up(usize),
    /// `c, c − 1, …` down to the given lowest column `c`.
    Down(usize),
    /// Any other order.
    Scattered,
}

impl Run {
    fn of(group: &[usize]) -> Run {
        let (Some(&first), Some(&last)) = (group.first(), group.last()) else {
            return Run::Scattered;
        };
        let steps = group.windows(2);
        if group.len() > 1 && steps.clone().all(|p| p[1] == p[0] + 1) {
            Run::Up(first)
        } else if group.len() > 1 && steps.clone().all(|p| p[0] == p[1] + 1) {
            Run::Down(last)
        } else {
            Run::Scattered
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathered_columns_are_the_columns_and_go_back() {
        // Partial tiles and groups, several groups, bands that are not whole tiles.
        for (w, h, rows_per_task) in [(37usize, 5usize, 2usize), (41, 37, 7), (64, 33, 16)] {
            let data: Vec<u32> = (0..(w * h) as u32).collect();
            let mut every_other: Vec<usize> = (0..w).step_by(2).collect();
            every_other.extend([w - 1, 3]);
            every_other.dedup();
            // Runs up and down, whole groups and parts of them (the height solver's slices:
            // columns ascending, then their mirrors descending), and a group of one.
            let mut slice: Vec<usize> = (1..20).collect();
            slice.extend((1..20).map(|k| w - k));
            let down: Vec<usize> = (0..w).rev().collect();
            let mut broken: Vec<usize> = (0..w).collect();
            broken.swap(5, 6);
            for cols in [
                every_other,
                slice,
                (0..w).collect(),
                down,
                broken,
                vec![w / 2],
            ] {
                check(&data, w, h, rows_per_task, &cols);
            }
        }
    }

    #[test]
    fn groups_are_runs_only_when_consecutive() {
        assert_eq!(Run::of(&[4, 5, 6]), Run::Up(4));
        assert_eq!(Run::of(&[6, 5, 4]), Run::Down(4));
        assert_eq!(Run::of(&[4, 6]), Run::Scattered);
        assert_eq!(Run::of(&[4, 5, 4]), Run::Scattered);
        assert_eq!(Run::of(&[4]), Run::Scattered);
        assert_eq!(Run::of(&[]), Run::Scattered);
    }

    fn check(data: &[u32], w: usize, h: usize, rows_per_task: usize, cols: &[usize]) {
        let mut buf = vec![0; cols.len() * h];
        gather(data, w, h, cols, &mut buf);
        for (j, &c) in cols.iter().enumerate() {
            for y in 0..h {
                assert_eq!(buf[j * h + y], data[y * w + c], "{w}x{h} {cols:?}");
            }
        }
        let mut back = vec![u32::MAX; w * h];
        scatter(&buf, cols, &mut back, w, h, rows_per_task);
        for y in 0..h {
            for x in 0..w {
                let want = if cols.contains(&x) {
                    data[y * w + x]
                } else {
                    u32::MAX
                };
                assert_eq!(back[y * w + x], want, "{w}x{h} at ({x}, {y}) {cols:?}");
            }
        }
    }
}
