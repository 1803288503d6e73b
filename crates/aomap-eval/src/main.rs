//! `aomap-eval`: the project's evaluation tooling.
//!
//! * `aomap-eval sample` — writes the sample normal map shipped in `examples/` (synthetic bricks).
//! * `aomap-eval synth` — quality of every method against ray-traced ground truth on the TRUE
//!   heights of synthetic fields, run on their 8-bit normal maps alone.
//! * `aomap-eval real DIR` — quality against the baked AO of real materials.

use std::path::PathBuf;
use std::process::ExitCode;

use aomap::synth::{self, Kind};
use aomap::{Convention, Wrap};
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
    /// Score every method against the baked AO of real materials (Pearson r per material).
    Real {
        /// Folder with index.tsv and one sub-folder per material.
        #[arg(default_value = "../shared/testdata/materials")]
        dir: PathBuf,
        /// Score a grid of parameter variants instead of the defaults.
        #[arg(long)]
        explore: bool,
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
            explore,
            cache,
        } => real(&dir, explore, &cache),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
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
        let (lo, hi) = height.min_max();
        let mut unit = height.clone();
        let span = (hi - lo).max(1e-6);
        unit.data_mut()
            .iter_mut()
            .for_each(|v| *v = (*v - lo) / span);
        let opts = aomap_io::WriteOptions {
            bits: aomap_io::BitDepth::Sixteen,
            ..opts
        };
        aomap_io::write_scalar_map(&unit, path, &opts).map_err(|e| e.to_string())?;
    }
    eprintln!("wrote {}", out.display());
    Ok(())
}

fn real(dir: &std::path::Path, explore: bool, cache: &std::path::Path) -> Result<(), String> {
    use aomap_eval::{cache::Cache, explore, real};
    let materials = real::list_materials(dir)?;
    let cache = Cache::new((cache != std::path::Path::new("none")).then_some(cache));
    if explore {
        return explore::run(&materials, &cache);
    }
    explore::final_table(&materials, &cache)
}
