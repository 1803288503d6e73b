//! `aomap`: bakes ambient-occlusion maps from tangent-space normal maps.
//!
//! A thin front end: [`aomap_pipeline`] holds the settings and the pipeline (so the server produces
//! the same bytes from the same preset), [`aomap_io`] the formats. This binary expands the
//! inputs, names the outputs, runs the files in parallel and reports.

mod batch;
mod cli;
mod inputs;

use std::process::ExitCode;

use clap::Parser;

use cli::{Cli, Command, PresetArgs};

/// The system allocator, with large blocks advised to be huge pages: a map's planes are
/// first touched once per stage, and a first touch in 4 KiB pages costs several times the
/// write itself (see [`aomap::simd::HugePageAlloc`]).
#[global_allocator]
static ALLOC: aomap::simd::HugePageAlloc = aomap::simd::HugePageAlloc;

/// Exit status of a run in which some file failed.
const EXIT_FAILED: u8 = 1;
/// Exit status of a usage error (clap's own errors use it too).
const EXIT_USAGE: u8 = 2;

/// Prints a usage error and returns the usage exit status.
fn usage_error(message: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(EXIT_USAGE)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Preset(args)) => print_preset(&args),
        Some(Command::Height(args)) => batch::run_height(&args),
        #[cfg(feature = "serve")]
        Some(Command::Serve(args)) => serve(&args),
        None => batch::run(&cli.run),
    }
}

/// `aomap preset`: the resolved settings as TOML on stdout.
fn print_preset(args: &PresetArgs) -> ExitCode {
    match args.settings.resolve() {
        Ok(settings) => {
            print!(
                "# aomap preset: use it with `aomap --preset FILE.toml ...`.\n\
                 # Keys left out keep their defaults; flags on the command line win.\n\n{}",
                settings.to_toml()
            );
            ExitCode::SUCCESS
        }
        Err(e) => usage_error(e),
    }
}

/// `aomap serve`: the local web page, until Ctrl-C.
#[cfg(feature = "serve")]
fn serve(args: &cli::ServeArgs) -> ExitCode {
    let mut config = aomap_server::ServeConfig {
        port: args.port,
        bind: args.bind,
        open: args.open,
        max_upload: args.max_upload.saturating_mul(1 << 20),
        max_pixels: args.max_pixels,
        cache_bytes: args.max_memory.saturating_mul(1 << 20),
        ..Default::default()
    };
    if let Some(n) = args.jobs {
        config.max_concurrent = n as usize;
    }
    match aomap_server::run(config) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(EXIT_FAILED)
        }
    }
}
