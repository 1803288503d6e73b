//! Planes that the line groups of one horizon direction write in parallel.
//!
//! Every texel of a direction's strip layout is stood for by exactly one line (for a fixed
//! major index `m` the lines and the minor indices are in bijection, `horizon/direction.rs`):
//! texel `(m, i)` belongs to line `c = i − round(s·m)` (modulo `N` for `Repeat`). The lines
//! are split into groups of [`LANES`] and the groups into tasks; [`for_each_task`] runs every
//! task once, in parallel, and a task's [`TaskPlanes`] writes a texel only after checking that
//! one of the task's lines stands for it. So no two threads ever access the same value, which
//! is what makes the raw, shared writes sound; a wrong texel is a panic, not a data race.

use super::runs::{read_run_raw, write_run_raw};
use super::{Vector, LANES};
use crate::horizon::layout::Strips;
use rayon::prelude::*;

/// Planes one loop can write at most.
pub(crate) const MAX_PLANES: usize = 4;

/// Which line stands for each texel of a direction's layout.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lines<'a> {
    /// The layout of the planes.
    pub strips: Strips,
    /// Per major index `m`: `round(s·m)`, the minor offset of a line's texel (for `Repeat`
    /// reduced to `0..N`).
    pub round: &'a [isize],
    /// Minor indices wrap (`Repeat`).
    pub repeat: bool,
    /// The lines `c_lo .. c_lo + count`, [`LANES`] to a group.
    pub c_lo: isize,
    pub count: usize,
}

impl Lines<'_> {
    /// The values of the layout, padding included (as `Strips::len`, computed here: the
    /// soundness of the writes rests on it and on [`Lines::index`]).
    fn len(&self) -> usize {
        self.strips.minor.div_ceil(LANES) * self.strips.major * LANES
    }

    /// The position of texel `(m, i)` (as `Strips::index`, computed here): distinct texels
    /// (`m < M`, `i < N`) have distinct positions, all below [`Lines::len`].
    #[inline(always)]
    fn index(&self, m: usize, i: usize) -> usize {
        (i / LANES) * (self.strips.major * LANES) + m * LANES + i % LANES
    }

    /// The line of texel `(m, i)` (`m < M`, `i < N`).
    #[inline(always)]
    fn line(&self, m: usize, i: usize) -> isize {
        let c = i as isize - self.round[m];
        if self.repeat && c < 0 {
            c + self.strips.minor as isize
        } else {
            c
        }
    }
}

/// The raw planes of one loop: `count` pointers to layouts of `len` values each.
struct RawPlanes {
    ptrs: [*mut f32; MAX_PLANES],
    count: usize,
}

// SAFETY: the pointers are only dereferenced through `TaskPlanes`, which writes (and reads)
// only texels of its own task's lines; every task runs once, so no value is accessed by two
// threads, and the planes stay mutably borrowed by `for_each_task` until every task is done.
unsafe impl Sync for RawPlanes {}

/// The part of the planes that one task may access: the texels its lines stand for.
pub(crate) struct TaskPlanes<'a> {
    raw: &'a RawPlanes,
    lines: Lines<'a>,
    /// The task's lines `lo .. hi`.
    lo: isize,
    hi: isize,
}

/// Runs `body(state, task, planes)` once for every task `0 .. ⌈groups / per_task⌉` (a task
/// holds the `per_task` groups `per_task·task ..`, a group the [`LANES`] lines
/// `c_lo + LANES·group ..`), in parallel, with `state` from `init` per worker. Through
/// `planes` a task accesses the texels its lines stand for (see the module docs), plane `k`
/// being `planes[k]`.
pub(crate) fn for_each_task<S, I, F>(
    planes: &mut [&mut [f32]],
    lines: Lines<'_>,
    per_task: usize,
    init: I,
    body: F,
) where
    I: Fn() -> S + Sync + Send,
    F: Fn(&mut S, usize, &mut TaskPlanes<'_>) + Sync + Send,
{
    let s = lines.strips;
    assert!(planes.len() <= MAX_PLANES && per_task > 0);
    debug_assert_eq!(lines.len(), s.len());
    assert!(planes.iter().all(|p| p.len() >= lines.len()));
    assert!(lines.round.len() >= s.major);
    let mut ptrs = [std::ptr::null_mut(); MAX_PLANES];
    for (p, plane) in ptrs.iter_mut().zip(planes.iter_mut()) {
        *p = plane.as_mut_ptr();
    }
    let raw = RawPlanes {
        ptrs,
        count: planes.len(),
    };
    let per = (per_task * LANES) as isize;
    let end = lines.c_lo + lines.count as isize;
    let tasks = lines.count.div_ceil(per_task * LANES);
    (0..tasks)
        .into_par_iter()
        .for_each_init(init, |state, task| {
            let lo = lines.c_lo + task as isize * per;
            let mut planes = TaskPlanes {
                raw: &raw,
                lines,
                lo,
                hi: (lo + per).min(end),
            };
            body(state, task, &mut planes);
        });
}

impl TaskPlanes<'_> {
    /// The pointer of plane `k`.
    #[inline(always)]
    fn plane(&self, k: usize) -> *mut f32 {
        assert!(k < self.raw.count);
        self.raw.ptrs[k]
    }

    /// The layout index of texel `(m, i)`, which must be one of this task's.
    #[inline(always)]
    fn owned(&self, m: usize, i: usize) -> usize {
        let s = self.lines.strips;
        assert!(m < s.major && i < s.minor);
        let c = self.lines.line(m, i);
        assert!(
            (self.lo..self.hi).contains(&c),
            "texel ({m}, {i}) is line {c}'s, not in this task's {}..{}",
            self.lo,
            self.hi
        );
        debug_assert_eq!(self.lines.index(m, i), s.index(m, i));
        self.lines.index(m, i)
    }

    /// The two parts `(a, b, o)` of the run of the texels `(m, first ..first + LANES)`,
    /// which must all be this task's (see [`super::runs`]).
    #[inline(always)]
    fn owned_run(&self, m: usize, first: usize) -> (usize, usize, usize) {
        let s = self.lines.strips;
        assert!(m < s.major && first + LANES <= s.minor);
        // The texels `first + l` are the lines `c + l` (for Repeat `hi ≤ N`, so they do not
        // wrap).
        let c = self.lines.line(m, first);
        assert!(
            c >= self.lo && c + LANES as isize <= self.hi,
            "run ({m}, {first}..) is lines {c}.., not in this task's {}..{}",
            self.lo,
            self.hi
        );
        // Lanes `..LANES − o` are the end of strip `⌊first/LANES⌋`'s row `m`, the others the
        // start of the next strip's (inside the layout since `first + LANES ≤ N`).
        let o = first % LANES;
        let a = self.lines.index(m, first);
        (a, a - o + s.major * LANES, o)
    }

    /// Writes `v` to texel `(m, i)` of plane `k`.
    #[inline(always)]
    pub(crate) fn write(&mut self, k: usize, m: usize, i: usize, v: f32) {
        let (p, at) = (self.plane(k), self.owned(m, i));
        // SAFETY: `at` is a texel of this task's lines inside the layout (`owned`), which
        // no other thread accesses (module docs); the plane holds the layout.
        unsafe { *p.add(at) = v };
    }

    /// Adds `v` to texel `(m, i)` of plane `k`.
    #[inline(always)]
    pub(crate) fn add(&mut self, k: usize, m: usize, i: usize, v: f32) {
        let (p, at) = (self.plane(k), self.owned(m, i));
        // SAFETY: as in `write`.
        unsafe { *p.add(at) += v };
    }

    /// Writes `v` to the texels `(m, first ..first + LANES)` of plane `k`.
    #[inline(always)]
    pub(crate) fn write_run<V: Vector>(
        &mut self,
        _: V,
        k: usize,
        m: usize,
        first: usize,
        v: &[f32; LANES],
    ) {
        let (p, (a, b, o)) = (self.plane(k), self.owned_run(m, first));
        // SAFETY: the run's two parts are texels of this task's lines inside the layout
        // (`owned_run`), which no other thread accesses; `o < LANES`.
        unsafe { write_run_raw::<V>(p, a, b, o, v) };
    }

    /// Adds `v[k]` to the texels `(m, first ..first + LANES)` of plane `k`, for the first
    /// `v.len()` planes.
    #[inline(always)]
    pub(crate) fn add_runs<V: Vector>(&mut self, _: V, m: usize, first: usize, v: &[[f32; LANES]]) {
        let (a, b, o) = self.owned_run(m, first);
        for (k, v) in v.iter().enumerate() {
            let p = self.plane(k);
            // SAFETY: as in `write_run`.
            let mut sum = unsafe { read_run_raw::<V>(p, a, b, o) };
            for (s, x) in sum.iter_mut().zip(v) {
                *s += x;
            }
            // SAFETY: as in `write_run`.
            unsafe { write_run_raw::<V>(p, a, b, o, &sum) };
        }
    }

    /// Hints that index `at` of every plane (any index, even outside them) will be used soon.
    #[inline(always)]
    pub(crate) fn prefetch(&self, at: usize) {
        for &p in &self.raw.ptrs[..self.raw.count] {
            super::pages::prefetch(p.wrapping_add(at));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simd::{Isa, Kernel, SimdLevel};

    const STRIPS: Strips = Strips {
        major: 6,
        minor: 37,
    };

    /// A sheared, clamped family of lines: texel `(m, i)` is line `i − m`, lines `−5 .. 37`.
    fn lines(round: &[isize]) -> Lines<'_> {
        Lines {
            strips: STRIPS,
            round,
            repeat: false,
            c_lo: -5,
            count: 42,
        }
    }

    fn value(m: usize, i: usize) -> f32 {
        (m * 100 + i) as f32 + 1.0
    }

    /// One task's texels, written (or added) as runs where its lines allow, else one by one.
    struct Task<'a, 'p> {
        out: &'a mut TaskPlanes<'p>,
        add: bool,
    }

    impl Kernel for Task<'_, '_> {
        type Output = ();

        fn run<V: Vector>(self, v: V) {
            let out = self.out;
            let (lo, hi) = (out.lo, out.hi);
            for m in 0..STRIPS.major {
                let first = lo + out.lines.round[m];
                if first >= 0 && first as usize + LANES <= STRIPS.minor && lo + 16 <= hi {
                    let first = first as usize;
                    let vals: [f32; LANES] = std::array::from_fn(|l| value(m, first + l));
                    if self.add {
                        out.add_runs(v, m, first, &[vals, vals]);
                    } else {
                        out.write_run(v, 0, m, first, &vals);
                        out.write_run(v, 1, m, first, &vals);
                    }
                    continue;
                }
                for c in lo..hi {
                    let i = c + out.lines.round[m];
                    if (0..STRIPS.minor as isize).contains(&i) {
                        let i = i as usize;
                        for k in 0..2 {
                            if self.add {
                                out.add(k, m, i, value(m, i));
                            } else {
                                out.write(k, m, i, value(m, i));
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn every_texel_is_written_once_by_its_task_on_every_level() {
        let round: Vec<isize> = (0..STRIPS.major as isize).collect();
        for level in SimdLevel::ALL {
            if !level.is_supported() {
                println!("{level}: not supported by this CPU, skipped");
                continue;
            }
            let isa = Isa::new(level);
            let (mut a, mut b) = (vec![0.0f32; STRIPS.len()], vec![0.0f32; STRIPS.len()]);
            for add in [false, true] {
                for_each_task(
                    &mut [&mut a, &mut b],
                    lines(&round),
                    1,
                    || (),
                    |_, _, out| isa.run(Task { out, add }),
                );
            }
            for plane in [&a, &b] {
                let mut texels = 0;
                for m in 0..STRIPS.major {
                    for i in 0..STRIPS.minor {
                        assert_eq!(plane[STRIPS.index(m, i)], 2.0 * value(m, i), "{level}");
                        texels += 1;
                    }
                }
                // The padding is never written.
                assert_eq!(plane.iter().filter(|&&v| v != 0.0).count(), texels);
            }
        }
    }

    #[test]
    #[should_panic(expected = "not in this task's")]
    fn a_texel_of_another_task_is_refused() {
        let round = [0isize; 6];
        let mut a = vec![0.0f32; STRIPS.len()];
        // Task 0 holds the lines −5 .. 11; texel (0, 20) is line 20's.
        for_each_task(
            &mut [&mut a],
            lines(&round),
            1,
            || (),
            |_, task, out| {
                if task == 0 {
                    out.write(0, 0, 20, 1.0);
                }
            },
        );
    }
}
