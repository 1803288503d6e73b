//! The runs over a batch of inputs (the AO bake and `aomap height`): planning the outputs,
//! processing in parallel, reporting.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use aomap_pipeline::batch::{plan, run_job, Done, Hints, Job, JobOptions, Product};
use aomap_pipeline::{Method, OutputKind, OutputPaths, PipelineError, RunReport, Settings};
use indicatif::{ProgressBar, ProgressState, ProgressStyle};
use rayon::prelude::*;

use crate::cli::{BatchArgs, HeightArgs, RunArgs};
use crate::inputs::{patterns, Expand, Input};
use crate::{usage_error, EXIT_FAILED};

pub use aomap_pipeline::batch::HEIGHT_SUFFIX;

/// What a batch produces.
#[derive(Clone, Copy)]
enum Mode<'a> {
    /// AO maps, with the extra outputs the arguments ask for.
    Ao(&'a RunArgs),
    /// Height fields (`aomap height`).
    Height,
}

/// How one job ended, as this command line counts it.
enum Outcome {
    Written,
    /// Skipped, with the reason (not a failure).
    Skipped(String),
    /// Failed, with the one line to print (it names the file).
    Failed(String),
}

/// A pipeline error as this command line prints it: I/O errors get a hint at the flag that
/// changes the outcome ([`aomap_pipeline::batch::message`]).
fn message(e: &PipelineError) -> String {
    aomap_pipeline::batch::message(e, &Hints::CLI)
}

/// Runs the AO bake described by `args`.
pub fn run(args: &RunArgs) -> ExitCode {
    match args.settings.resolve() {
        Ok(settings) => run_batch(&args.batch, &settings, Mode::Ao(args)),
        Err(e) => usage_error(e),
    }
}

/// Runs `aomap height`.
pub fn run_height(args: &HeightArgs) -> ExitCode {
    match args.settings.resolve() {
        Ok(settings) => run_batch(&args.batch, &settings, Mode::Height),
        Err(e) => usage_error(e),
    }
}

/// Checks the arguments of an AO run that only make sense for one input, and every output
/// format the arguments name. The error is the usage error to print.
fn check_ao_arguments(args: &RunArgs, settings: &Settings, inputs: &[Input]) -> Result<(), String> {
    for (flag, given) in [
        ("--height-out", args.height_out.is_some()),
        ("--bent-normals-out", args.bent_normals_out.is_some()),
        ("--pack-into", args.pack_into.is_some()),
    ] {
        if given && inputs.len() != 1 {
            return Err(format!(
                "{flag} takes exactly one input, but {} were given",
                inputs.len()
            ));
        }
    }
    if args.bent_normals_out.is_some()
        && !matches!(settings.method, Method::Horizon | Method::Combined)
    {
        return Err("--bent-normals-out needs --method horizon or combined".to_owned());
    }
    let formats = [
        (OutputKind::Ao, &args.batch.output),
        (OutputKind::Height, &args.height_out),
        (OutputKind::BentNormals, &args.bent_normals_out),
    ];
    for (kind, path) in formats {
        if let Some(path) = path {
            aomap_pipeline::check_output_format(settings, kind, path).map_err(|e| message(&e))?;
        }
    }
    if let Some(target) = &args.pack_into {
        let paths = OutputPaths {
            pack_into: Some(target.clone()),
            ..Default::default()
        };
        aomap_pipeline::check_output_formats(settings, &paths).map_err(|e| message(&e))?;
    }
    let inputs: Vec<&Path> = inputs.iter().map(|i| i.path.as_path()).collect();
    aomap_pipeline::batch::distinct_outputs(
        &inputs,
        args.batch.output.as_deref(),
        &[
            ("--height-out", args.height_out.as_deref()),
            ("--bent-normals-out", args.bent_normals_out.as_deref()),
            ("--pack-into", args.pack_into.as_deref()),
        ],
    )
}

fn run_batch(batch: &BatchArgs, settings: &Settings, mode: Mode) -> ExitCode {
    let suffix = match mode {
        Mode::Ao(_) => settings.output.suffix.as_str(),
        Mode::Height => HEIGHT_SUFFIX,
    };
    let (include, exclude) = match (patterns(&batch.include), patterns(&batch.exclude)) {
        (Ok(i), Ok(e)) => (i, e),
        (Err(e), _) | (_, Err(e)) => return usage_error(e),
    };
    let expand = Expand {
        recursive: batch.recursive,
        output_suffix: suffix,
        include,
        exclude,
    };
    let expanded = match expand.expand(&batch.inputs) {
        Ok(v) => v,
        Err(e) => return usage_error(e),
    };
    let inputs = expanded.inputs;
    if batch.output.is_some() && inputs.len() != 1 {
        return usage_error(format_args!(
            "--output takes exactly one input, but {} were given (use --out-dir for several)",
            inputs.len()
        ));
    }
    let checked = match mode {
        Mode::Ao(args) => check_ao_arguments(args, settings, &inputs),
        Mode::Height => match &batch.output {
            Some(output) => {
                aomap_pipeline::check_output_format(settings, OutputKind::Height, output)
                    .map(|_| ())
                    .map_err(|e| message(&e))
            }
            None => Ok(()),
        },
    };
    if let Err(e) = checked {
        return usage_error(e);
    }
    // From here on, Ctrl-C stops the batch between files (registered before the output folder
    // is made, which tells a test the batch has started).
    let interrupted = stop_on_ctrl_c();
    if let Some(dir) = &batch.out_dir {
        if dir.exists() && !dir.is_dir() {
            return usage_error(format_args!(
                "{}: the output directory is not a directory",
                dir.display()
            ));
        }
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!(
                "error: {}: cannot create the output directory: {e}",
                dir.display()
            );
            return ExitCode::from(EXIT_FAILED);
        }
    }
    let tasks = plan(
        &inputs,
        batch.output.as_deref(),
        batch.out_dir.as_deref(),
        suffix,
    );

    // Temporaries that killed runs left where this one writes.
    let folders: std::collections::BTreeSet<&Path> = tasks
        .iter()
        .filter_map(|t| t.output.parent())
        .map(|p| {
            if p.as_os_str().is_empty() {
                Path::new(".")
            } else {
                p
            }
        })
        .collect();
    let stale: usize = folders
        .iter()
        .map(|d| aomap_io::remove_stale_temporaries(d))
        .sum();
    if stale > 0 && !batch.quiet {
        eprintln!("removed {stale} temporary files left by interrupted runs");
    }

    let threads = batch.jobs.map(|j| j as usize).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot start worker threads: {e}");
            return ExitCode::from(EXIT_FAILED);
        }
    };

    if batch.verbose {
        for (path, reason) in &expanded.skipped {
            eprintln!("{}: skipped: {reason}", path.display());
        }
    }

    let bar = if batch.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(tasks.len() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:24.cyan/blue} {pos}/{len} [{elapsed}{left}] {wide_msg}",
            )
            .expect("valid template")
            .with_key("left", batch_time_left)
            .progress_chars("=> "),
        );
        bar
    };

    silence_panic_messages();
    let start = Instant::now();
    let (failed, skipped, not_started): (usize, usize, usize) = pool.install(|| {
        tasks
            .par_iter()
            .with_max_len(1)
            .map(|task| {
                if interrupted.load(Ordering::Relaxed) {
                    return (0, 0, 1);
                }
                let name = task
                    .input
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                bar.set_message(name.clone());
                let watch = Arc::new(StageBar::new(bar.clone(), name));
                let outcome =
                    aomap::progress::observe(watch, || process(task, batch, settings, mode));
                bar.inc(1);
                match outcome {
                    Outcome::Written => (0, 0, 0),
                    Outcome::Skipped(reason) => {
                        if batch.verbose {
                            bar.suspend(|| {
                                eprintln!("{}: skipped: {reason}", task.input.display())
                            });
                        }
                        (0, 1, 0)
                    }
                    Outcome::Failed(line) => {
                        bar.suspend(|| eprintln!("error: {line}"));
                        (1, 0, 0)
                    }
                }
            })
            .reduce(|| (0, 0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2))
    });
    bar.finish_and_clear();

    if !batch.quiet {
        let skipped_total = skipped + expanded.skipped.len();
        let skipped_text = if skipped_total > 0 {
            format!(", {skipped_total} skipped")
        } else {
            String::new()
        };
        let stopped_text = if not_started > 0 {
            format!(", {not_started} not started (interrupted)")
        } else {
            String::new()
        };
        eprintln!(
            "{} written, {} failed{skipped_text}{stopped_text} in {:.2} s",
            tasks.len() - failed - skipped - not_started,
            failed,
            start.elapsed().as_secs_f64()
        );
    }
    if interrupted.load(Ordering::Relaxed) {
        // 128 + SIGINT, as shells report a command stopped by Ctrl-C.
        return ExitCode::from(EXIT_INTERRUPTED);
    }
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_FAILED)
    }
}

/// The bar's message for the file a worker computes: its name, the running stage, and for a
/// stage that reports progress (the horizon sweep, the ray tracer) the percentage done and,
/// after a few seconds, an estimate of the time left in the stage.
struct StageBar {
    bar: ProgressBar,
    file: String,
    stage: std::sync::Mutex<(&'static str, Instant)>,
}

impl StageBar {
    fn new(bar: ProgressBar, file: String) -> Self {
        Self {
            bar,
            file,
            stage: std::sync::Mutex::new(("", Instant::now())),
        }
    }
}

impl aomap::progress::Observer for StageBar {
    fn stage(&self, name: &'static str) {
        *self.stage.lock().unwrap_or_else(|e| e.into_inner()) = (name, Instant::now());
        self.bar.set_message(format!("{}: {name}", self.file));
    }

    fn progress(&self, done: f32) {
        let (name, start) = *self.stage.lock().unwrap_or_else(|e| e.into_inner());
        self.bar.set_message(stage_message(
            &self.file,
            name,
            done,
            start.elapsed().as_secs_f64(),
        ));
    }
}

/// The bar's message for `file` whose stage `name` has done `done` of its work in `elapsed`
/// seconds. Below 10 % the percentage has a decimal, so that a long stage (the ray tracer at
/// 4K takes a quarter of an hour) visibly moves. From two seconds in, with any work done, the
/// time left is estimated at the rate so far.
fn stage_message(file: &str, name: &str, done: f32, elapsed: f64) -> String {
    let percent = 100.0 * done as f64;
    let percent = if percent < 10.0 {
        format!("{percent:.1}%")
    } else {
        format!("{percent:.0}%")
    };
    let left = if done > 0.0 && elapsed > 2.0 {
        let s = elapsed * (1.0 - done as f64) / done as f64;
        if s >= 90.0 {
            format!(", about {:.0} min left", s / 60.0)
        } else {
            format!(", about {s:.0} s left")
        }
    } else {
        String::new()
    };
    format!("{file}: {name} {percent}{left}")
}

/// An automatic decision's score for messages: "no evidence" rather than NaN.
fn score(v: f32, precision: usize, signed: bool) -> String {
    match (v.is_finite(), signed) {
        (false, _) => "no evidence".to_owned(),
        (true, true) => format!("{v:+.precision$}"),
        (true, false) => format!("{v:.precision$}"),
    }
}

/// Processes one task and reports it: `--json` object on stdout, decisions on stderr with
/// `--verbose`, a warning when an automatic decision fell back for lack of evidence.
fn process(task: &Job, batch: &BatchArgs, settings: &Settings, mode: Mode) -> Outcome {
    let mut report = RunReport::default();
    let product = match mode {
        Mode::Ao(args) => Product::Ao {
            height: args.height_out.as_deref(),
            bent_normals: args.bent_normals_out.as_deref(),
            pack_into: args.pack_into.as_deref(),
            mask: args.mask.as_deref(),
        },
        Mode::Height => Product::Height,
    };
    let options = JobOptions {
        overwrite: batch.overwrite,
        skip_existing: batch.skip_existing,
        // Subfolders of --out-dir mirror those the inputs were found in.
        create_folder: batch.out_dir.is_some(),
    };
    let result = run_job(task, settings, product, options, &mut report);
    if let Some(d) = &report.convention {
        let line = format!(
            "{}: convention {} (detected {}, score {}, confidence {})",
            task.input.display(),
            d.convention,
            d.detected,
            score(d.score, 3, true),
            score(d.confidence, 3, false)
        );
        if d.fallback {
            eprintln!("warning: {line}: weak evidence, using opengl");
        } else if batch.verbose {
            eprintln!("{line}");
        }
    }
    if let Some(d) = &report.wrap {
        let axis = |a: &aomap_pipeline::AxisDecision| {
            if a.score.is_finite() {
                format!(
                    "{} {:.2}{}",
                    if a.tiles { "tiles" } else { "does not tile" },
                    a.score,
                    if a.weak { " weak" } else { "" }
                )
            } else {
                "no evidence".to_owned()
            }
        };
        let line = format!(
            "{}: wrap {} (detected {}; horizontal {}, vertical {})",
            task.input.display(),
            d.wrap,
            d.detected,
            axis(&d.horizontal),
            axis(&d.vertical)
        );
        if d.fallback {
            eprintln!("warning: {line}: weak evidence, using repeat");
        } else if batch.verbose {
            eprintln!("{line}");
        }
    }
    if let Some(h) = &report.height_map {
        if batch.verbose {
            let source = h.path.as_deref().unwrap_or("the height map");
            let resampled = if h.resampled {
                format!(", resampled from {}x{}", h.size[0], h.size[1])
            } else {
                String::new()
            };
            let how = if h.fitted { "fitted" } else { "given" };
            eprintln!(
                "{}: height map {source} ({}{resampled}): depth {:.3} texels per unit ({how}, {}), fit r {:.3}{}",
                task.input.display(),
                h.found,
                h.depth,
                if h.depth < 0.0 { "white is deep" } else { "white is high" },
                h.r,
                if h.used { "" } else { "; not used" }
            );
        }
    }
    if let Some(note) = &report.height_note {
        // A refused or poorly fitting map changes the result: always said; the rest with -v.
        let refused = report
            .height_map
            .as_ref()
            .is_some_and(|h| !h.used || h.note.is_some())
            || note.ends_with(aomap_pipeline::height_map::FALLBACK);
        if refused {
            eprintln!("warning: {}: {note}", task.input.display());
        } else if batch.verbose {
            eprintln!("{}: {note}", task.input.display());
        }
    }
    if batch.verbose && !report.stages_ms.is_empty() {
        let stages: Vec<String> = report
            .stages_ms
            .iter()
            .map(|(name, ms)| format!("{name} {ms:.0} ms"))
            .collect();
        eprintln!("{}: {}", task.input.display(), stages.join(", "));
    }
    if batch.verbose && report.no_data > 0 {
        eprintln!(
            "{}: {} texels without data ({:.1}%), AO {} there",
            task.input.display(),
            report.no_data,
            100.0 * report.no_data as f64 / (report.width * report.height).max(1) as f64,
            settings.post.fill
        );
    }
    if batch.json {
        let object = aomap_pipeline::batch::job_report(
            task,
            product,
            settings,
            &report,
            &result,
            &Hints::CLI,
        );
        // A closed stdout (`| head`) must not stop the batch.
        let _ = writeln!(std::io::stdout().lock(), "{object}");
    }
    match result {
        Ok(Done::Written) => Outcome::Written,
        Ok(Done::Skipped(skip)) => Outcome::Skipped(skip.reason(&Hints::CLI)),
        Err(e) => Outcome::Failed(e.message(&task.input, &Hints::CLI)),
    }
}

/// Exit status of a batch stopped by Ctrl-C.
const EXIT_INTERRUPTED: u8 = 130;

/// Makes the first Ctrl-C (SIGINT) stop the batch from starting more files (those in flight
/// finish and are written whole; the summary says how many were not started); a second one ends
/// the process at once (outputs are renamed into place whole, so none is left half-written).
/// Returns the flag the first one sets.
fn stop_on_ctrl_c() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    use signal_hook::consts::SIGINT;
    // The order matters: the shutdown checks the flag the second registration sets.
    let _ = signal_hook::flag::register_conditional_shutdown(
        SIGINT,
        i32::from(EXIT_INTERRUPTED),
        Arc::clone(&flag),
    );
    let _ = signal_hook::flag::register(SIGINT, Arc::clone(&flag));
    flag
}

/// Keeps a panic inside one file's processing to the one error line that reports it, unless
/// `RUST_BACKTRACE` asks for the details.
fn silence_panic_messages() {
    if std::env::var_os("RUST_BACKTRACE").is_none() {
        std::panic::set_hook(Box::new(|_| {}));
    }
}

/// The batch bar's estimate of the time left, as `<2m 10s`: only once a file is done (before,
/// there is nothing to estimate from, and indicatif would print `<0s`) and while files are
/// left. The file being processed shows its own estimate in the message.
fn batch_time_left(state: &ProgressState, out: &mut dyn std::fmt::Write) {
    let total = state.len().unwrap_or(0);
    if state.pos() > 0 && state.pos() < total {
        let eta = indicatif::HumanDuration(state.eta());
        let _ = write!(out, "<{eta:#}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use aomap_io::{IoError, IoErrorKind};

    fn io_message(e: &IoError) -> String {
        aomap_pipeline::batch::io_message(e, &Hints::CLI)
    }

    #[test]
    fn stage_messages_estimate_the_time_left_early() {
        // No estimate in the first two seconds, nor before any work is done.
        assert_eq!(
            stage_message("a.png", "horizon", 0.5, 1.0),
            "a.png: horizon 50%"
        );
        assert_eq!(
            stage_message("a.png", "raytrace", 0.0, 5.0),
            "a.png: raytrace 0.0%"
        );
        // A ray tracer 0.2 % in after 2.4 s: about 20 minutes at that rate.
        assert_eq!(
            stage_message("a.png", "raytrace", 0.002, 2.4),
            "a.png: raytrace 0.2%, about 20 min left"
        );
        assert_eq!(
            stage_message("a.png", "horizon", 0.25, 3.0),
            "a.png: horizon 25%, about 9 s left"
        );
        assert_eq!(
            stage_message("a.png", "horizon", 1.0, 3.0),
            "a.png: horizon 100%, about 0 s left"
        );
    }

    #[test]
    fn io_errors_get_the_flag_that_changes_them() {
        let too_many = IoError::new(
            "big.png",
            IoErrorKind::TooManyPixels {
                width: 16,
                height: 16,
                max: 255,
            },
        );
        assert_eq!(
            io_message(&too_many),
            "big.png: too many pixels: 16x16 exceeds the limit of 255 (see --max-pixels)"
        );
        let exists = IoError::new("ao.png", IoErrorKind::OutputExists);
        assert_eq!(
            io_message(&exists),
            "ao.png: output exists (use --overwrite to replace it)"
        );
        let missing = IoError::new("in.png", IoErrorKind::NotFound);
        assert_eq!(io_message(&missing), "in.png: no such file");
        assert_eq!(
            message(&PipelineError::Io(exists)),
            "ao.png: output exists (use --overwrite to replace it)"
        );
    }
}
