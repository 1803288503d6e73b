//! The tiling detector ([`aomap::detect::detect_tiling`]) against known answers.
//!
//! Two sets, each made of tileable maps and of windows cut out of them:
//!
//! * **synthetic** — the six synthetic kinds (two seeds) generated periodic at 384×384 (other
//!   sizes and seeds on request, the windows scaled with the size), encoded
//!   as 8-bit and 16-bit maps in both conventions. Per field: the map itself, the map rolled by
//!   (97, 41) texels (still tileable), crops of 250², 300² and 383² from the origin, a 300² crop
//!   at (50, 70), and the one-axis crops 384×300 (tiles horizontally only) and 300×384.
//! * **materials** — every material of the materials folder (all published as tileable), as
//!   published and rolled by a third of its size, plus the central 70 % crop, a 60 % crop at
//!   (10 %, 25 %), the map less its last column and row, and the one-axis crops full width ×
//!   70 % height and 70 % width × full height.
//!
//! A window tiles along an axis exactly when it spans the whole period along it. Each map is
//! scored per axis (truth vs decision) and as a whole (`repeat` when both axes tile, else
//! `clamp`).

use std::path::Path;

use aomap::detect::{detect_tiling, TilingEstimate};
use aomap::{Convention, PackedData, PackedNormals, Wrap};
use aomap_synth::{generate, normals_from_height, Kind};

/// A window of a tileable map: the origin (wrapping around) and the size.
#[derive(Debug, Clone, Copy)]
struct Window {
    name: &'static str,
    x: usize,
    y: usize,
    w: usize,
    h: usize,
}

/// Cuts `win` out of `src` (indices wrap around, so a full-size window at an offset is a roll).
fn cut(src: &PackedNormals, win: Window) -> PackedNormals {
    let (sw, sh, ch) = (src.width(), src.height(), src.channels());
    fn pick<T: Copy>(v: &[T], sw: usize, sh: usize, ch: usize, win: Window) -> Vec<T> {
        let mut out = Vec::with_capacity(win.w * win.h * ch);
        for r in 0..win.h {
            let sr = (win.y + r) % sh;
            for c in 0..win.w {
                let sc = (win.x + c) % sw;
                let i = (sr * sw + sc) * ch;
                out.extend_from_slice(&v[i..i + ch]);
            }
        }
        out
    }
    let data = match src.data() {
        PackedData::U8(v) => PackedData::U8(pick(v, sw, sh, ch, win)),
        PackedData::U16(v) => PackedData::U16(pick(v, sw, sh, ch, win)),
        PackedData::F32(v) => PackedData::F32(pick(v, sw, sh, ch, win)),
    };
    PackedNormals::new(win.w, win.h, ch, data, src.convention()).expect("a window is valid")
}

/// Counts of one set: `[truth][decision]` with 0 = tiles (repeat), 1 = does not (clamp).
#[derive(Default)]
struct Confusion {
    maps: [[usize; 2]; 2],
    axes: [[usize; 2]; 2],
    weak: usize,
}

impl Confusion {
    /// Scores one map; true when both axes and the decision are right.
    fn add(&mut self, name: &str, truth: (bool, bool), e: &TilingEstimate) -> bool {
        let idx = |tiles: bool| usize::from(!tiles);
        let mut ok = true;
        for (t, a) in [(truth.0, &e.horizontal), (truth.1, &e.vertical)] {
            self.axes[idx(t)][idx(a.tiles)] += 1;
            ok &= t == a.tiles;
        }
        let want = truth.0 && truth.1;
        let got = e.wrap == Wrap::Repeat;
        self.maps[idx(want)][idx(got)] += 1;
        self.weak += usize::from(e.horizontal.weak || e.vertical.weak);
        ok &= want == got;
        let axis = |a: &aomap::detect::AxisTiling| {
            format!(
                "{}{} s {:7.2} (k1 {:7.2} k4 {:7.2} k16 {:7.2})",
                if a.tiles { "T" } else { "-" },
                if a.weak { "w" } else { " " },
                a.score,
                a.scales[0],
                a.scales[1],
                a.scales[2]
            )
        };
        println!(
            "{name:<44} truth {}{}  h[{}]  v[{}]  {}{}",
            if truth.0 { "T" } else { "-" },
            if truth.1 { "T" } else { "-" },
            axis(&e.horizontal),
            axis(&e.vertical),
            e.wrap.name(),
            if ok { "" } else { "  WRONG" }
        );
        ok
    }

    fn print(&self, title: &str) {
        let table = |label: &str, m: [[usize; 2]; 2], yes: &str, no: &str| {
            let [[tt, tn], [nt, nn]] = m;
            println!("\n{title}, {label}: truth \\ detected | {yes:>7} | {no:>7}");
            println!("  {yes:<28}| {tt:>7} | {tn:>7}");
            println!("  {no:<28}| {nt:>7} | {nn:>7}");
            println!("  correct {}/{}", tt + nn, tt + tn + nt + nn);
        };
        table("maps", self.maps, "repeat", "clamp");
        table("axes", self.axes, "tiles", "no");
        println!("  maps with a weak axis: {}\n", self.weak);
    }
}

/// The synthetic windows of an `n × n` field (for 384: the map, rolled by (97, 41), crops of
/// 250², 300², 383², a 300² crop at (50, 70), 384×300 and 300×384).
fn synth_windows(n: usize) -> Vec<Window> {
    let at = |k: usize| k * n / 384;
    vec![
        Window {
            name: "whole",
            x: 0,
            y: 0,
            w: n,
            h: n,
        },
        Window {
            name: "rolled",
            x: at(97),
            y: at(41),
            w: n,
            h: n,
        },
        Window {
            name: "crop 250",
            x: 0,
            y: 0,
            w: at(250),
            h: at(250),
        },
        Window {
            name: "crop 300",
            x: 0,
            y: 0,
            w: at(300),
            h: at(300),
        },
        Window {
            name: "crop 383",
            x: 0,
            y: 0,
            w: n - 1,
            h: n - 1,
        },
        Window {
            name: "crop 300 at (50,70)",
            x: at(50),
            y: at(70),
            w: at(300),
            h: at(300),
        },
        Window {
            name: "crop 384x300",
            x: 0,
            y: 0,
            w: n,
            h: at(300),
        },
        Window {
            name: "crop 300x384",
            x: 0,
            y: 0,
            w: at(300),
            h: n,
        },
    ]
}

/// The windows of a `w × h` material.
fn material_windows(w: usize, h: usize) -> Vec<Window> {
    let pct = |n: usize, p: usize| n * p / 100;
    vec![
        Window {
            name: "whole",
            x: 0,
            y: 0,
            w,
            h,
        },
        Window {
            name: "rolled",
            x: w / 3,
            y: h / 3,
            w,
            h,
        },
        Window {
            name: "central 70%",
            x: pct(w, 15),
            y: pct(h, 15),
            w: pct(w, 70),
            h: pct(h, 70),
        },
        Window {
            name: "60% at (10%,25%)",
            x: pct(w, 10),
            y: pct(h, 25),
            w: pct(w, 60),
            h: pct(h, 60),
        },
        Window {
            name: "less last col/row",
            x: 0,
            y: 0,
            w: w - 1,
            h: h - 1,
        },
        Window {
            name: "full x 70%",
            x: 0,
            y: pct(h, 15),
            w,
            h: pct(h, 70),
        },
        Window {
            name: "70% x full",
            x: pct(w, 15),
            y: 0,
            w: pct(w, 70),
            h,
        },
    ]
}

fn scored(set: &mut Confusion, label: &str, src: &PackedNormals, win: Window) -> bool {
    let map = cut(src, win);
    let truth = (win.w == src.width(), win.h == src.height());
    let e = detect_tiling(&map);
    set.add(&format!("{label} {}", win.name), truth, &e)
}

/// Runs both sets (materials from `dir`, synthetic fields of `n²` from `seeds`; the documented
/// tables use 384 and seeds 1, 2); true when every map and axis is right.
pub fn run(dir: &Path, n: usize, seeds: &[u64]) -> bool {
    let mut all_ok = true;
    let mut synth = Confusion::default();
    for kind in Kind::ALL {
        for &seed in seeds {
            let normals = normals_from_height(&generate(kind, n, n, seed), Wrap::Repeat);
            for truth in [Convention::OpenGl, Convention::DirectX] {
                for bits in [8, 16] {
                    let data = if bits == 8 {
                        PackedData::U8(normals.to_rgb8(truth))
                    } else {
                        PackedData::U16(normals.to_rgb16(truth))
                    };
                    let packed = PackedNormals::new(n, n, 3, data, truth).expect("valid buffer");
                    let label = format!("{} s{seed} {} {bits}b", kind.name(), truth.name());
                    for win in synth_windows(n) {
                        all_ok &= scored(&mut synth, &label, &packed, win);
                    }
                }
            }
        }
    }
    synth.print("synthetic");

    let mut real = Confusion::default();
    all_ok &= crate::real::score_material_normals(dir, None, |m, packed| {
        let mut ok = true;
        for win in material_windows(packed.width(), packed.height()) {
            ok &= scored(&mut real, &m.name, packed, win);
        }
        ok
    });
    real.print("materials");
    all_ok
}
