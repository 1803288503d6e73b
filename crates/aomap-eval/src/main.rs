//! `aomap-eval`: the project's evaluation tooling.
//!
//! * `aomap-eval sample` — writes the sample normal map shipped in `examples/` (synthetic bricks).
//! * `aomap-eval synth` — quality of every method against ray-traced ground truth on the TRUE
//!   heights of synthetic fields, run on their 8-bit normal maps alone.
//! * `aomap-eval real DIR` — quality against the baked AO of real materials.
//! * `aomap-eval heights DIR` — the materials' own height maps against the integrated height.

use std::path::PathBuf;
use std::process::ExitCode;

use aomap::{Convention, Wrap};
use aomap_synth::{self as synth, Kind};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "aomap-eval", about = "Evaluation tooling for aomap")]
struct Args {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Write the sample normal map (tileable synthetic bricks, OpenGL convention, 8-bit PNG).
    Sample {
        #[arg(long, default_value = "examples/bricks_normal.png")]
        out: PathBuf,
        #[arg(long, default_value_t = 512)]
        size: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Also write the true height field as a 16-bit PNG here.
        #[arg(long)]
        height_out: Option<PathBuf>,
    },
    /// Score every method against ray-traced ground truth on synthetic fields (their 8-bit
    /// normal maps alone as input).
    Synth {
        #[arg(long, default_value_t = 256)]
        size: usize,
        #[arg(long, default_value_t = 32.0)]
        radius: f32,
        /// Rays per texel of the ground truth.
        #[arg(long, default_value_t = 512)]
        rays: u32,
        #[arg(long, default_value_t = 16)]
        directions: u32,
        /// How the normal maps are made: `supersampled` (normals at 4× resolution averaged
        /// down, as a baker makes them) or `central` (central differences of the heights).
        #[arg(long, default_value = "supersampled", value_parser = ["supersampled", "central"])]
        bake: String,
    },
    /// Put images side by side (grey ones expanded to RGB) into one PNG, e.g. a normal map and
    /// its AO maps for the documentation.
    Figure {
        /// Output PNG.
        #[arg(short, long)]
        out: PathBuf,
        /// Scale every image to this height (texels), keeping its aspect.
        #[arg(long)]
        height: Option<u32>,
        /// Images, left to right.
        #[arg(required = true)]
        images: Vec<PathBuf>,
    },
    /// Time the horizon stage alone on a height field image (grey, white = high; scaled to
    /// `--relief` texels), median of `--runs`: the aomap side of `bench/snowy_compare.py`.
    HorizonTime {
        height: PathBuf,
        #[arg(long, default_value_t = 16)]
        directions: u32,
        /// Height of white above black, in texels.
        #[arg(long, default_value_t = 64.0)]
        relief: f32,
        #[arg(long, default_value_t = 5)]
        runs: usize,
    },
    /// Compare two OpenEXR files by their decoded texels (read with the `exr` crate): the same
    /// size, channel names and sample bits, whatever the compression. Exit status 1 when they
    /// differ; `scripts/compare-outputs.sh` uses it for OpenEXR outputs.
    SameExr { a: PathBuf, b: PathBuf },
    /// The materials' own height maps against the integrated height, for horizon and combined.
    Heights {
        /// Folder with index.tsv and one sub-folder per material.
        #[arg(default_value = "../shared/testdata/materials")]
        dir: PathBuf,
    },
    /// The combined method's level (MAE, mean AO) against the baked AO, and the occlusion gain
    /// chosen by leave-one-out, without and with the materials' height maps.
    Level {
        /// Folder with index.tsv and one sub-folder per material.
        #[arg(default_value = "../shared/testdata/materials")]
        dir: PathBuf,
    },
    /// Score every method against the baked AO of real materials (Pearson r per material).
    Real {
        /// Folder with index.tsv and one sub-folder per material.
        #[arg(default_value = "../shared/testdata/materials")]
        dir: PathBuf,
        /// Score a grid of parameter variants instead of the defaults.
        #[arg(long)]
        explore: bool,
        /// Compare reduced families of the combined method's constants by leave-one-out (choose
        /// the best on all materials but one, score that one) beside the whole `--explore` grid.
        #[arg(long, conflicts_with = "explore")]
        families: bool,
        /// Write a contact sheet per material into this folder instead (normal map, baked AO,
        /// each method with its scores, the error of the best).
        #[arg(long, value_name = "DIR", conflicts_with_all = ["explore", "families"])]
        sheet: Option<PathBuf>,
        /// Cache computed terms here ("none" to disable).
        #[arg(long, default_value = "target/aomap-eval-cache")]
        cache: PathBuf,
    },
}

fn main() -> ExitCode {
    let args = Args::parse();
    let result = match args.command {
        Command::Sample {
            out,
            size,
            seed,
            height_out,
        } => sample(&out, size, seed, height_out.as_deref()),
        Command::Real {
            dir,
            sheet: Some(out),
            ..
        } => aomap_eval::real::list_materials(&dir)
            .and_then(|m| aomap_eval::sheet::write_all(&m, &out)),
        Command::Real {
            dir,
            explore,
            families,
            cache,
            sheet: None,
        } => real(&dir, explore, families, &cache),
        Command::Level { dir } => {
            aomap_eval::real::list_materials(&dir).and_then(|m| aomap_eval::level::table(&m))
        }
        Command::Heights { dir } => {
            aomap_eval::real::list_materials(&dir).and_then(|m| aomap_eval::heights::table(&m))
        }
        Command::HorizonTime {
            height,
            directions,
            relief,
            runs,
        } => horizon_time(&height, directions, relief, runs),
        Command::Figure {
            out,
            height,
            images,
        } => figure(&out, height, &images),
        Command::SameExr { a, b } => same_exr(&a, &b),
        Command::Synth {
            size,
            radius,
            rays,
            directions,
            bake,
        } => synth_table(size, radius, rays, directions, &bake),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `Ok` when the two OpenEXR files decode to the same texels (see `Command::SameExr`).
fn same_exr(a: &std::path::Path, b: &std::path::Path) -> Result<(), String> {
    use aomap_testkit::exr::read_exr;
    let (x, y) = (read_exr(a)?, read_exr(b)?);
    if (x.width, x.height) != (y.width, y.height) {
        return Err(format!(
            "sizes differ: {}x{} and {}x{}",
            x.width, x.height, y.width, y.height
        ));
    }
    if x.names() != y.names() {
        return Err(format!(
            "channels differ: {:?} and {:?}",
            x.names(),
            y.names()
        ));
    }
    for ((name, u), (_, v)) in x.channels.iter().zip(&y.channels) {
        if let Some(i) = u.iter().zip(v).position(|(p, q)| p != q) {
            return Err(format!("channel {name} differs first at texel {i}"));
        }
    }
    Ok(())
}

fn sample(
    out: &std::path::Path,
    size: usize,
    seed: u64,
    height_out: Option<&std::path::Path>,
) -> Result<(), String> {
    let height = synth::generate(Kind::Bricks, size, size, seed);
    let normals = synth::normals_from_height(&height, Wrap::Repeat);
    let opts = aomap_io::WriteOptions {
        overwrite: true,
        compression: aomap_io::Compression::Best,
        ..Default::default()
    };
    aomap_io::write_normal_map(&normals, Convention::OpenGl, out, &opts)
        .map_err(|e| e.to_string())?;
    if let Some(path) = height_out {
        let unit = height.normalized();
        let opts = aomap_io::WriteOptions {
            bits: aomap_io::BitDepth::Sixteen,
            ..opts
        };
        aomap_io::write_scalar_map(&unit, path, &opts).map_err(|e| e.to_string())?;
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn real(
    dir: &std::path::Path,
    explore: bool,
    families: bool,
    cache: &std::path::Path,
) -> Result<(), String> {
    use aomap_eval::{cache::Cache, explore, families, real};
    let materials = real::list_materials(dir)?;
    let cache = Cache::new((cache != std::path::Path::new("none")).then_some(cache));
    if explore {
        return explore::run(&materials, &cache);
    }
    if families {
        return families::run(&materials, &cache);
    }
    explore::final_table(&materials, &cache)
}

fn synth_table(
    size: usize,
    radius: f32,
    rays: u32,
    directions: u32,
    bake: &str,
) -> Result<(), String> {
    use aomap_eval::synthetic::{run_case, Bake, Case};
    let bake = if bake == "central" {
        Bake::Central
    } else {
        Bake::Supersampled
    };
    println!("| field | method | Pearson r | MAE | SSIM | bias |");
    println!("| --- | --- | ---: | ---: | ---: | ---: |");
    let mut sums: Vec<(&str, [f64; 4], usize)> = Vec::new();
    for kind in Kind::ALL {
        let case = Case {
            kind,
            size,
            seed: 1,
            bake,
            radius,
            truth_rays: rays,
            directions,
        };
        let scores = run_case(&case).map_err(|e| e.to_string())?;
        for (method, s) in &scores.methods {
            println!(
                "| {kind} | {method} | {:.4} | {:.4} | {:.4} | {:+.4} |",
                s.pearson, s.mae, s.ssim, s.bias
            );
            match sums.iter_mut().find(|(m, _, _)| m == method) {
                Some((_, acc, n)) => {
                    for (a, v) in acc.iter_mut().zip([s.pearson, s.mae, s.ssim, s.bias]) {
                        *a += v;
                    }
                    *n += 1;
                }
                None => sums.push((method, [s.pearson, s.mae, s.ssim, s.bias], 1)),
            }
        }
        eprintln!("{kind}: done");
    }
    for (method, acc, n) in sums {
        let m = |i: usize| acc[i] / n as f64;
        println!(
            "| **mean** | **{method}** | **{:.4}** | **{:.4}** | **{:.4}** | **{:+.4}** |",
            m(0),
            m(1),
            m(2),
            m(3)
        );
    }
    Ok(())
}

fn figure(out: &std::path::Path, fit: Option<u32>, images: &[PathBuf]) -> Result<(), String> {
    let loaded: Vec<image::RgbImage> = images
        .iter()
        .map(|p| {
            let img = image::open(p).map_err(|e| format!("{}: {e}", p.display()))?;
            Ok(match fit {
                Some(h) => img
                    .resize(u32::MAX, h, image::imageops::FilterType::Triangle)
                    .to_rgb8(),
                None => img.to_rgb8(),
            })
        })
        .collect::<Result<_, String>>()?;
    let height = loaded.iter().map(|i| i.height()).max().unwrap_or(0);
    let gap = 8;
    let width = loaded.iter().map(|i| i.width()).sum::<u32>()
        + gap * (loaded.len() as u32).saturating_sub(1);
    let mut canvas = image::RgbImage::from_pixel(width, height, image::Rgb([24, 24, 28]));
    let mut x = 0;
    for img in &loaded {
        image::imageops::replace(&mut canvas, img, x as i64, 0);
        x += img.width() + gap;
    }
    canvas
        .save(out)
        .map_err(|e| format!("{}: {e}", out.display()))?;
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn horizon_time(
    path: &std::path::Path,
    directions: u32,
    relief: f32,
    runs: usize,
) -> Result<(), String> {
    use aomap::horizon::{horizon_ao, HorizonParams};
    let mut height = aomap_eval::real::read_grey(path)?;
    height.data_mut().iter_mut().for_each(|v| *v *= relief);
    let normals = synth::normals_from_height(&height, Wrap::Repeat);
    let params = HorizonParams {
        directions,
        radius: f32::INFINITY,
    };
    let mut times = Vec::new();
    for _ in 0..runs.max(1) {
        let t = std::time::Instant::now();
        let ao = horizon_ao(&height, &normals, &params).map_err(|e| e.to_string())?;
        times.push(t.elapsed().as_secs_f64());
        std::hint::black_box(ao);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let median = times[times.len() / 2];
    let texels = (height.width() * height.height()) as f64;
    println!(
        "aomap horizon {}x{} directions {directions}: median {:.3} s ({:.1} ns per texel per direction)",
        height.width(),
        height.height(),
        median,
        median * 1e9 / texels / directions as f64
    );
    Ok(())
}
