//! `aomap-eval-detect [tiling] [MATERIALS_DIR] [SIZE SEED...]`: the detectors of
//! [`aomap::detect`] against known answers.
//!
//! Without `tiling`, the green-channel convention detector
//! ([`aomap::detect::detect_convention`]) on two sets: the six synthetic kinds (two seeds,
//! 256×256) encoded both as OpenGL and as DirectX 8-bit maps, and the materials of
//! `MATERIALS_DIR` (default `../shared/testdata/materials`), whose `index.tsv` gives the measured
//! convention.
//!
//! With `tiling`, the tiling detector ([`aomap::detect::detect_tiling`]) on tileable maps and
//! crops of them (see [`aomap_eval::tiling`]); `SIZE` and the seeds choose the synthetic fields
//! (default 384, seeds 1 and 2).
//!
//! The convention run also measures the row sample that [`aomap::detect::detect_convention`]
//! reads on large maps: on the synthetic kinds at 1024² and on the materials, it scores every
//! phase of a sample of one band in [`MAX_STRIDE`] (a sixteenth of the rows, which on these
//! maps is far fewer rows than a large map's sample reads) against the whole map.
//!
//! Prints one line per map and a confusion table per set; exits 1 when any map is misclassified
//! or a sample decides otherwise than its whole map.

use std::path::PathBuf;
use std::process::ExitCode;

use aomap::detect::convention::MAX_STRIDE;
use aomap::detect::{detect_convention, detect_convention_sampled, BandSample};
use aomap::{Convention, PackedData, PackedNormals, Wrap};
use aomap_synth::{generate, normals_from_height, Kind};

#[derive(Default)]
struct Confusion {
    /// [truth][decision], OpenGL = 0, DirectX = 1.
    counts: [[usize; 2]; 2],
    weak: usize,
}

impl Confusion {
    fn add(&mut self, name: &str, truth: Convention, packed: &PackedNormals) -> bool {
        let e = detect_convention(packed, packed.convention());
        let idx = |c: Convention| usize::from(c == Convention::DirectX);
        self.counts[idx(truth)][idx(e.convention)] += 1;
        self.weak += usize::from(e.is_weak());
        let ok = e.convention == truth;
        println!(
            "{:<34} truth {:<7} detected {:<7} score {:+.3}{}{}",
            name,
            truth.name(),
            e.convention.name(),
            e.score,
            if e.is_weak() { " (weak)" } else { "" },
            if ok { "" } else { "  WRONG" }
        );
        ok
    }

    fn print(&self, title: &str) {
        let [[gg, gd], [dg, dd]] = self.counts;
        println!("\n{title}: truth \\ detected | opengl | directx");
        println!("  opengl                | {gg:>6} | {gd:>7}");
        println!("  directx               | {dg:>6} | {dd:>7}");
        println!(
            "  correct {}/{}, weak {}\n",
            gg + dd,
            gg + gd + dg + dd,
            self.weak
        );
    }
}

fn main() -> ExitCode {
    let mut args: Vec<String> = std::env::args().skip(1).collect();
    let want_tiling = args.first().is_some_and(|a| a == "tiling");
    if want_tiling {
        args.remove(0);
    }
    let dir = args
        .first()
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("../shared/testdata/materials"));
    let numbers: Result<Vec<u64>, _> = args.iter().skip(1).map(|a| a.parse::<u64>()).collect();
    let numbers = match numbers {
        Ok(v) => v,
        Err(e) => {
            eprintln!("SIZE and SEED must be numbers: {e}");
            return ExitCode::from(2);
        }
    };
    let size = numbers.first().map_or(384, |&n| n as usize).max(16);
    let seeds = if numbers.len() > 1 {
        numbers[1..].to_vec()
    } else {
        vec![1, 2]
    };
    let all_ok = if want_tiling {
        aomap_eval::tiling::run(&dir, size, &seeds)
    } else {
        convention(&dir)
    };
    if all_ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// The convention detector on the synthetic and real sets; true when every map is right.
fn convention(dir: &std::path::Path) -> bool {
    let mut all_ok = true;

    let mut synth = Confusion::default();
    for kind in Kind::ALL {
        for seed in [1, 2] {
            let normals = normals_from_height(&generate(kind, 256, 256, seed), Wrap::Repeat);
            for truth in [Convention::OpenGl, Convention::DirectX] {
                let rgb = normals.to_rgb8(truth);
                let packed =
                    PackedNormals::new(256, 256, 3, PackedData::U8(rgb), Convention::OpenGl)
                        .expect("valid buffer");
                let name = format!("synth {} seed {seed} as {}", kind.name(), truth.name());
                all_ok &= synth.add(&name, truth, &packed);
            }
        }
    }
    synth.print("synthetic");

    // Decoded as OpenGL: the detector tells the stored convention.
    let mut real = Confusion::default();
    all_ok &= aomap_eval::real::score_material_normals(dir, Some(Convention::OpenGl), |m, p| {
        real.add(&m.name, m.convention, p)
    });
    real.print("materials");

    let mut agreement = Agreement::default();
    for kind in Kind::ALL {
        for seed in [1, 2] {
            let n = 1024;
            let normals = normals_from_height(&generate(kind, n, n, seed), Wrap::Repeat);
            for truth in [Convention::OpenGl, Convention::DirectX] {
                let packed = PackedNormals::new(
                    n,
                    n,
                    3,
                    PackedData::U8(normals.to_rgb8(truth)),
                    Convention::OpenGl,
                )
                .expect("valid buffer");
                let name = format!("synth {} seed {seed} {n}² as {}", kind.name(), truth.name());
                all_ok &= agreement.add(&name, &packed);
            }
        }
    }
    all_ok &= aomap_eval::real::score_material_normals(dir, Some(Convention::OpenGl), |m, p| {
        agreement.add(&m.name, p)
    });
    agreement.print();
    all_ok
}

/// Sampled scores against whole-map scores.
#[derive(Default)]
struct Agreement {
    maps: usize,
    samples: usize,
    differing: usize,
    /// The largest |sampled − whole| score.
    worst: f32,
}

impl Agreement {
    /// Scores every phase of the one-in-`MAX_STRIDE` sample of `packed` (decoded as stored)
    /// against its whole map; true when every sample decides as the whole map does.
    fn add(&mut self, name: &str, packed: &PackedNormals) -> bool {
        let decoded_as = packed.convention();
        let whole = detect_convention_sampled(packed, decoded_as, BandSample::WHOLE);
        let decision = |e: &aomap::detect::ConventionEstimate| (e.convention, e.is_weak());
        let mut line = format!("{name:<42} whole {:+.3}  samples", whole.score);
        let mut ok = true;
        for phase in 0..MAX_STRIDE {
            let sample = BandSample {
                stride: MAX_STRIDE,
                phase,
            };
            let e = detect_convention_sampled(packed, decoded_as, sample);
            let agrees = decision(&e) == decision(&whole);
            line += &format!(" {:+.3}{}", e.score, if agrees { "" } else { "!" });
            self.samples += 1;
            self.differing += usize::from(!agrees);
            self.worst = self.worst.max((e.score - whole.score).abs());
            ok &= agrees;
        }
        self.maps += 1;
        println!("{line}{}", if ok { "" } else { "  DIFFERS" });
        ok
    }

    fn print(&self) {
        println!(
            "\nrow samples (one band in {MAX_STRIDE}, every phase): {} samples of {} maps, {} \
             deciding otherwise than the whole map; largest score difference {:.3}\n",
            self.samples, self.maps, self.differing, self.worst
        );
    }
}
