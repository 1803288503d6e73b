//! Columns of a row-major plane gathered into a buffer where each is contiguous, and put back:
//! how the vertical passes of the separable filters and of the height integration's 2-D
//! transform treat columns as rows without a transposed copy of the whole plane (they take a
//! slice of the columns at a time).

use rayon::prelude::*;

/// Neighbouring columns one task gathers (whole cache lines of them for `f32`).
const GROUP: usize = 16;

/// `buf[j·h + y] = data[y·w + cols[j]]` for every listed column `j` and row `y` of the
/// `w`-wide, `h`-high plane `data`; `buf` holds `cols.len() · h` values. Parallel over groups
/// of columns, each reading the plane row by row.
pub(crate) fn gather<T: Copy + Send + Sync>(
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
    buf.par_chunks_mut(h * GROUP)
        .zip(cols.par_chunks(GROUP))
        .for_each(|(dst, group)| {
            for y in 0..h {
                let row = &data[y * w..(y + 1) * w];
                for (j, &c) in group.iter().enumerate() {
                    dst[j * h + y] = row[c];
                }
            }
        });
}

/// The inverse of [`gather`]: `data[y·w + cols[j]] = buf[j·h + y]`. Parallel over bands of
/// `rows_per_task` rows.
pub(crate) fn scatter<T: Copy + Send + Sync>(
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
    data.par_chunks_mut(w * rows_per_task.max(1))
        .enumerate()
        .for_each(|(t, band)| {
            let y0 = t * rows_per_task.max(1);
            for (r, row) in band.chunks_exact_mut(w).enumerate() {
                for (j, &c) in cols.iter().enumerate() {
                    row[c] = buf[j * h + y0 + r];
                }
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gathered_columns_are_the_columns_and_go_back() {
        let (w, h) = (37usize, 5usize);
        let data: Vec<u32> = (0..(w * h) as u32).collect();
        let cols = [0usize, 3, 36, 35, 17];
        let mut buf = vec![0; cols.len() * h];
        gather(&data, w, h, &cols, &mut buf);
        for (j, &c) in cols.iter().enumerate() {
            for y in 0..h {
                assert_eq!(buf[j * h + y], data[y * w + c]);
            }
        }
        let mut back = vec![u32::MAX; w * h];
        scatter(&buf, &cols, &mut back, w, h, 2);
        for y in 0..h {
            for x in 0..w {
                let want = if cols.contains(&x) {
                    data[y * w + x]
                } else {
                    u32::MAX
                };
                assert_eq!(back[y * w + x], want);
            }
        }
    }
}
