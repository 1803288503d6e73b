//! The parallel driver of one direction: its lines in groups of [`LANES`], [`TOGETHER`]
//! groups to a task, each task filling its lines' samples ([`Direction::fill`]), finding the
//! horizons on both sides ([`sweep`]) and handing them to a [`Sink`], on rayon's workers with
//! scratch buffers pooled across directions.
//!
//! A short window (the default radius) is searched directly: one buffer holds the line, both
//! sides are searched from it at once, a [`CHUNK`] of samples at a time, and the sink takes
//! each sample's horizons as soon as its window ahead is searched, while they are in cache. A
//! long window is swept along the hull, forwards and over the reversed samples, each sweep
//! writing the whole line's horizons before the sink runs.
//!
//! The level's kernels are chosen once per call ([`Isa`]) and every task runs compiled for it.

use super::direction::{Direction, FillTo};
use super::layout::{self, Strips};
use super::memory::Plane;
use super::sweep::{self, SweepSpec, LANES};
use super::visibility::{slice_visibility, slice_visibility_bent};
use crate::simd::pages::prefetch_index;
use crate::simd::planes::{for_each_task, TaskPlanes};
use crate::simd::{Isa, Kernel, Vector};

/// Line groups a task sweeps together (their dependent loads overlap).
const TOGETHER: usize = 2;

/// Samples searched at once along a directly searched line, a whole number of the kernels'
/// blocks (six samples on AVX2, eight on AVX-512): with the window behind them, the rings'
/// slots of the samples delivered next (2 × 10 KiB at the default radius, 2 × 18 KiB at the
/// longest direct window) stay in the first-level cache until the sink has taken them.
const CHUNK: usize = 48;

// The oldest sample not yet delivered is at most a window behind the last one searched, and
// a call searches a chunk beyond that: the rings must hold both, or a sample's slots would be
// taken over before it is delivered (see `sweep::search_pairs`).
const _: () = assert!(CHUNK + sweep::DIRECT_WINDOW <= sweep::RING);

/// Whether the lines of `dir` are searched directly (a window of at most
/// [`sweep::DIRECT_WINDOW`] samples) rather than swept along the hull.
fn direct(dir: &Direction) -> bool {
    sweep::inverse_distances_window(&dir.inv_dist) <= sweep::DIRECT_WINDOW
}

/// How many samples ahead [`process_groups`] prefetches the normals and every plane the sink
/// adds to (the accumulator, and the bent-normal sums when asked for).
const PREFETCH: usize = 16;

/// Per-worker buffers of one line group.
pub(crate) struct Scratch {
    /// The samples of a directly searched line, or of the forward sweep, then of the backward
    /// sweep ([`FillTo`]): each sample's `LANES` values one cache line.
    fwd: Plane<f32>,
    bwd: Plane<f32>,
    /// The hull records ([`sweep`]).
    hull: Vec<f32>,
    /// Outputs of the forward and the backward sweep.
    out_f: Vec<f32>,
    out_b: Vec<f32>,
    /// The rings of a directly searched line.
    rings: sweep::PairRings,
    first: Vec<usize>,
}

impl Scratch {
    fn new(dir: &Direction) -> Self {
        let mut s = Self {
            fwd: Plane::zeroed(0, 0),
            bwd: Plane::zeroed(0, 1),
            hull: Vec::new(),
            out_f: Vec::new(),
            out_b: Vec::new(),
            rings: sweep::PairRings::default(),
            first: Vec::new(),
        };
        s.fit(dir);
        s
    }

    /// Grows the buffers to what `dir` needs. Their contents are left as they are: every
    /// value is written before it is read.
    fn fit(&mut self, dir: &Direction) {
        // A short window is searched directly, both sides from one buffer of the whole line
        // ([`FillTo::Line`], in `fwd`), into the rings; a long one is swept along the hull,
        // with a buffer, hull records and outputs per side.
        let (len, bwd, hull, out) = if direct(dir) {
            ((dir.samples() + 2) * LANES, 0, 0, 0)
        } else {
            let len = (dir.warm + dir.major + 1) * LANES;
            (len, len, sweep::HULL * len, dir.major * LANES)
        };
        // The lines' samples on cache lines (a sample's 16 values are one line), each side's
        // apart from the other's: `Plane::fit` keeps each plane's place.
        for (v, n) in [(&mut self.fwd, len), (&mut self.bwd, bwd)] {
            if v.len() < n {
                v.fit(n);
            }
        }
        for (v, n) in [
            (&mut self.hull, hull),
            (&mut self.out_f, out),
            (&mut self.out_b, out),
        ] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
        if self.first.len() < dir.major {
            self.first.resize(dir.major, 0);
        }
    }

    /// The samples of the forward or backward sweep (`len` values) and the sweep's scratch and
    /// output.
    fn sweep_buffers(&mut self, forward: bool, len: usize) -> sweep::SweepBuffers<'_> {
        let (z, out) = if forward {
            (&self.fwd[..], &mut self.out_f)
        } else {
            (&self.bwd[..], &mut self.out_b)
        };
        sweep::SweepBuffers {
            z: &z[..len],
            hull: &mut self.hull,
            out,
        }
    }
}

/// Where the horizons of a direction go: into the planes [`run_direction`] is given.
#[derive(Clone, Copy)]
pub(crate) enum Sink<'a> {
    /// The two horizon planes, plane 0 the side `−d`, plane 1 the side `+d`, in the
    /// direction's layout.
    #[cfg_attr(not(test), allow(dead_code))]
    Planes,
    /// The slice's visibility added to plane 0, the layout's accumulator, right away (so the
    /// horizons never travel through memory), and with `bent` the bent-normal integral
    /// (x, y, z) to planes 1, 2, 3. `normals` are the unit normals in the layout, in 16-bit
    /// fixed point ([`layout::UNIT_STEP`]).
    Visibility {
        normals: [&'a [i16]; 3],
        bent: bool,
        d: [f32; 2],
    },
}

/// Scratch buffers kept from one direction to the next: allocating them per task would fault
/// fresh pages in, and free them, for every direction.
pub(crate) type ScratchPool = std::sync::Mutex<Vec<[Scratch; TOGETHER]>>;

/// A worker's scratch, taken from the pool and given back when the worker is done.
struct PooledScratch<'a> {
    scratch: Option<[Scratch; TOGETHER]>,
    pool: &'a ScratchPool,
}

impl<'a> PooledScratch<'a> {
    fn take(pool: &'a ScratchPool, dir: &Direction) -> Self {
        let taken = pool.lock().unwrap_or_else(|p| p.into_inner()).pop();
        let scratch = match taken {
            Some(mut s) => {
                s.iter_mut().for_each(|s| s.fit(dir));
                s
            }
            None => std::array::from_fn(|_| Scratch::new(dir)),
        };
        Self {
            scratch: Some(scratch),
            pool,
        }
    }
}

impl Drop for PooledScratch<'_> {
    fn drop(&mut self) {
        if let Some(s) = self.scratch.take() {
            self.pool.lock().unwrap_or_else(|p| p.into_inner()).push(s);
        }
    }
}

/// Sweeps every line of `dir` over `heights` (in the direction's layout), in parallel with
/// the kernels of `isa`, and hands the horizons to `sink`, which writes `planes`.
pub(crate) fn run_direction(
    isa: Isa,
    heights: &[f32],
    dir: &Direction,
    sink: Sink,
    planes: &mut [&mut [f32]],
    pool: &ScratchPool,
) {
    let groups = dir.count.div_ceil(LANES);
    for_each_task(
        planes,
        dir.lines(),
        TOGETHER,
        || PooledScratch::take(pool, dir),
        |pooled, task, out| {
            let scratch = pooled.scratch.as_mut().expect("taken until dropped");
            let g0 = TOGETHER * task;
            isa.run(Groups {
                heights,
                dir,
                g0,
                count: (groups - g0).min(TOGETHER),
                scratch,
                sink,
                out,
            });
        },
    );
}

/// The horizon slopes of every texel for one direction: `minus` (side `−d`, from the forward
/// sweep) and `plus` (side `+d`), all three in the direction's layout (see
/// [`Direction::fill`]).
#[cfg(test)]
pub(crate) fn direction_horizons(
    isa: Isa,
    heights: &[f32],
    dir: &Direction,
    minus: &mut [f32],
    plus: &mut [f32],
) {
    let pool = ScratchPool::default();
    run_direction(isa, heights, dir, Sink::Planes, &mut [minus, plus], &pool);
}

/// One task: the groups `g0 .. g0 + count` (up to [`TOGETHER`], swept together).
struct Groups<'a, 'p> {
    heights: &'a [f32],
    dir: &'a Direction,
    g0: usize,
    count: usize,
    scratch: &'a mut [Scratch; TOGETHER],
    sink: Sink<'a>,
    out: &'a mut TaskPlanes<'p>,
}

impl Kernel for Groups<'_, '_> {
    type Output = ();

    #[inline(always)]
    fn run<V: Vector>(self, v: V) {
        process_groups(v, self);
    }
}

/// Everything a task does: fill, sweep forwards and backwards, hand the horizons to the sink.
#[inline(always)]
fn process_groups<V: Vector>(v: V, task: Groups) {
    let Groups {
        heights,
        dir,
        g0,
        count,
        scratch: s,
        sink,
        out,
    } = task;
    let c0 = |p: usize| dir.c_lo + ((g0 + p) * LANES) as isize;
    let last_line = (c0(count - 1) + LANES as isize - 1).min(dir.c_lo + dir.count as isize - 1);
    let samples = dir.clamp_samples(c0(0), last_line);
    if samples.is_empty() {
        return;
    }
    let swept = samples.end.min(dir.warm + dir.major) - samples.start;
    let outputs = swept - dir.warm;
    let m_lo = samples.start;
    if direct(dir) {
        // Output r stands for m = m_lo + r, sample r + 1 + warm of the line buffer, whose
        // closing sentinel is at `end`. The samples are searched a chunk at a time, and each
        // output is delivered once its window ahead has been searched, while its rings' slots
        // are in cache.
        let end = samples.len() + 1;
        let window = sweep::inverse_distances_window(&dir.inv_dist);
        let (first, last) = (1 + dir.warm, outputs + dir.warm);
        for (p, s) in s[..count].iter_mut().enumerate() {
            let to = FillTo::Line(&mut s.fwd);
            dir.fill(v, heights, c0(p), samples.clone(), to, &mut s.first);
            let z = &s.fwd[..(end + 1) * LANES];
            let (mut next, mut due) = (first, first);
            while due <= last {
                let hi = (next + CHUNK - 1).min(end);
                sweep::search_pairs(v, z, &dir.inv_dist, next, hi, &mut s.rings);
                next = hi + 1;
                let ready = if hi == end {
                    last
                } else {
                    hi.saturating_sub(window).min(last)
                };
                for t in due..=ready {
                    let (minus, plus) = s.rings.horizons(t);
                    let m = m_lo + t - first;
                    deliver(v, dir, c0(p), m, &s.first, minus, &plus, sink, out);
                }
                due = due.max(ready + 1);
            }
        }
        return;
    }
    // Samples per sweep (the same both ways) and outputs per sweep; output r of the forward
    // sweep is m = m_lo + r, of the backward sweep m = m_lo + outputs − 1 − r.
    let len = (swept + 1) * LANES;
    for (p, s) in s[..count].iter_mut().enumerate() {
        let to = FillTo::Sweeps {
            fwd: &mut s.fwd,
            bwd: &mut s.bwd,
        };
        dir.fill(v, heights, c0(p), samples.clone(), to, &mut s.first);
    }
    let spec = SweepSpec {
        step: dir.step,
        inv_dist: &dir.inv_dist,
        skip: dir.warm,
    };
    // Forward: the horizons behind (side −d). Backward: the horizons ahead (side +d).
    for forward in [true, false] {
        if count == TOGETHER {
            let groups = s.each_mut().map(|s| s.sweep_buffers(forward, len));
            sweep::sweep_many(v, groups, spec);
        } else {
            for s in &mut s[..count] {
                let b = s.sweep_buffers(forward, len);
                sweep::sweep(v, b.z, spec, b.hull, b.out);
            }
        }
    }
    for (p, s) in s[..count].iter().enumerate() {
        for r in 0..outputs {
            let (minus, plus) = (lanes_of(&s.out_f, r), lanes_of(&s.out_b, outputs - 1 - r));
            deliver(v, dir, c0(p), m_lo + r, &s.first, minus, plus, sink, out);
        }
    }
}

/// Hands the horizons of the lanes of sample `m` of the group from line `c0` to the sink
/// (prefetching, for the accumulating sink, the texels [`PREFETCH`] samples ahead).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn deliver<V: Vector>(
    v: V,
    dir: &Direction,
    c0: isize,
    m: usize,
    first: &[usize],
    minus: &[f32; LANES],
    plus: &[f32; LANES],
    sink: Sink,
    out: &mut TaskPlanes,
) {
    let at = Texels {
        dir,
        c0,
        m,
        first: first[m],
    };
    match sink {
        Sink::Planes => {
            scatter(v, out, 0, at, minus);
            scatter(v, out, 1, at, plus);
        }
        Sink::Visibility { normals, bent, d } => {
            if let Some(&f) = first.get(m + PREFETCH) {
                if let Some(positions) = run_positions(dir.strips, m + PREFETCH, f) {
                    for at in positions {
                        for plane in normals {
                            prefetch_index(plane, at);
                        }
                        out.prefetch(at);
                    }
                }
            }
            accumulate(v, at, minus, plus, normals, out, bent, d);
        }
    }
}

/// The `LANES` values of sample `r` of a sample-major buffer.
#[inline(always)]
fn lanes_of(v: &[f32], r: usize) -> &[f32; LANES] {
    v[r * LANES..(r + 1) * LANES]
        .try_into()
        .expect("LANES values")
}

/// The texels of the lanes of one sample of a group.
#[derive(Clone, Copy)]
struct Texels<'a> {
    dir: &'a Direction,
    /// The group's first line.
    c0: isize,
    /// The sample's major index.
    m: usize,
    /// Lane 0's minor index when the lanes' texels are consecutive, else `usize::MAX`.
    first: usize,
}

/// The layout positions of the two parts of the run of `LANES` minor indices from `first` at
/// major index `m` (the second may lie past the layout), for prefetching; nothing for
/// `usize::MAX`.
#[inline(always)]
fn run_positions(strips: Strips, m: usize, first: usize) -> Option<[usize; 2]> {
    (first < strips.minor).then(|| {
        let at = strips.index(m, first);
        [at, at - first % LANES + strips.strip_len()]
    })
}

/// Writes the lanes' values to their texels of plane `k`.
#[inline(always)]
fn scatter<V: Vector>(v: V, out: &mut TaskPlanes, k: usize, at: Texels, vals: &[f32; LANES]) {
    if at.first != usize::MAX {
        out.write_run(v, k, at.m, at.first, vals);
        return;
    }
    for (l, &x) in vals.iter().enumerate() {
        if let Some(i) = at.dir.texel_minor(at.m, at.c0 + l as isize) {
            out.write(k, at.m, i, x);
        }
    }
}

/// Adds the slice's visibility `|n_p|·(â₊ + â₋)` (and with `bent` the bent-normal integral)
/// of the lanes of one sample to the accumulators.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn accumulate<V: Vector>(
    v: V,
    at: Texels,
    minus: &[f32; LANES],
    plus: &[f32; LANES],
    normals: [&[i16]; 3],
    out: &mut TaskPlanes,
    bent: bool,
    d: [f32; 2],
) {
    let strips = at.dir.strips;
    let m = at.m;
    if at.first != usize::MAX {
        let first = at.first;
        let read = |p: &[i16]| layout::read_unit_run(v, p, strips, m, first);
        let (nx, ny, nz) = (read(normals[0]), read(normals[1]), read(normals[2]));
        if bent {
            let mut vals = [[0.0f32; LANES]; 4];
            for l in 0..LANES {
                let (a, [x, y, z]) =
                    slice_visibility_bent(minus[l], plus[l], nx[l], ny[l], nz[l], d);
                (vals[0][l], vals[1][l], vals[2][l], vals[3][l]) = (a, x, y, z);
            }
            out.add_runs(v, m, first, &vals);
        } else {
            // A plain loop (not `array::from_fn`) so the lanes stay inlined and vectorised.
            let mut vals = [0.0f32; LANES];
            for l in 0..LANES {
                vals[l] = slice_visibility(minus[l], plus[l], nx[l], ny[l], nz[l], d);
            }
            out.add_runs(v, m, first, &[vals]);
        }
        return;
    }
    for l in 0..LANES {
        let Some(i) = at.dir.texel_minor(m, at.c0 + l as isize) else {
            continue;
        };
        let t = strips.index(m, i);
        let unit = |p: &[i16]| p[t] as f32 * layout::UNIT_STEP;
        let (nx, ny, nz) = (unit(normals[0]), unit(normals[1]), unit(normals[2]));
        if bent {
            let (a, xyz) = slice_visibility_bent(minus[l], plus[l], nx, ny, nz, d);
            out.add(0, m, i, a);
            for (k, x) in xyz.into_iter().enumerate() {
                out.add(k + 1, m, i, x);
            }
        } else {
            out.add(0, m, i, slice_visibility(minus[l], plus[l], nx, ny, nz, d));
        }
    }
}
