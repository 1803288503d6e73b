//! The AO run over a batch of inputs: planning the outputs, processing in parallel, reporting.

use std::collections::{HashMap, HashSet};
use std::io::IsTerminal;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use aomap_io::{IoError, OutputFormat};
use aomap_job::{JobError, Method, OutputPaths, RunReport, Settings};
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use crate::cli::RunArgs;
use crate::inputs::Expand;
use crate::naming::{default_output, identity};
use crate::{usage_error, EXIT_FAILED};

/// One input and where its AO goes, or why it cannot be processed.
struct Task {
    input: PathBuf,
    output: PathBuf,
    /// A reason, found while planning, that the file must fail without being read.
    refused: Option<String>,
}

/// Runs the AO bake described by `args`.
pub fn run(args: &RunArgs) -> ExitCode {
    let settings = match args.settings.resolve() {
        Ok(s) => s,
        Err(e) => return usage_error(e),
    };
    if let Some(dir) = &args.out_dir {
        if !dir.is_dir() {
            return usage_error(format_args!(
                "{}: output directory does not exist",
                dir.display()
            ));
        }
    }
    let expand = Expand {
        recursive: args.recursive,
        output_suffix: &settings.output.suffix,
    };
    let inputs = match expand.expand(&args.inputs) {
        Ok(v) => v,
        Err(e) => return usage_error(e),
    };
    for (flag, given) in [
        ("--height-out", args.height_out.is_some()),
        ("--bent-normals-out", args.bent_normals_out.is_some()),
        ("--pack-into", args.pack_into.is_some()),
    ] {
        if given && inputs.len() != 1 {
            return usage_error(format_args!(
                "{flag} takes exactly one input, but {} were given",
                inputs.len()
            ));
        }
    }
    if args.bent_normals_out.is_some()
        && !matches!(settings.method, Method::Horizon | Method::Combined)
    {
        return usage_error("--bent-normals-out needs --method horizon or combined");
    }
    for path in [&args.height_out, &args.bent_normals_out]
        .into_iter()
        .flatten()
    {
        if let Err(e) = OutputFormat::from_path(path) {
            return usage_error(e);
        }
    }
    if let Some(output) = &args.output {
        if inputs.len() != 1 {
            return usage_error(format_args!(
                "--output takes exactly one input, but {} were given (use --out-dir for several)",
                inputs.len()
            ));
        }
        if let Err(e) = OutputFormat::from_path(output) {
            return usage_error(e);
        }
    }
    let tasks = plan(&inputs, args, &settings);

    let threads = args.jobs.map(|j| j as usize).unwrap_or_else(|| {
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

    let bar = if args.quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let bar = ProgressBar::new(tasks.len() as u64);
        bar.set_style(
            ProgressStyle::with_template(
                "{bar:40.cyan/blue} {pos}/{len} [{elapsed}<{eta}] {wide_msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar
    };

    silence_panic_messages();
    let start = Instant::now();
    let failed: usize = pool.install(|| {
        tasks
            .par_iter()
            .with_max_len(1)
            .map(|task| {
                if let Some(name) = task.input.file_name() {
                    bar.set_message(name.to_string_lossy().into_owned());
                }
                let result = process(task, args, &settings);
                bar.inc(1);
                match result {
                    Ok(()) => 0,
                    Err(line) => {
                        bar.suspend(|| eprintln!("error: {line}"));
                        1
                    }
                }
            })
            .sum()
    });
    bar.finish_and_clear();

    if !args.quiet {
        eprintln!(
            "{} written, {} failed in {:.2} s",
            tasks.len() - failed,
            failed,
            start.elapsed().as_secs_f64()
        );
    }
    if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_FAILED)
    }
}

/// Assigns each input its output, refusing outputs that would replace an input or that an
/// earlier input already claimed.
fn plan(inputs: &[(PathBuf, PathBuf)], args: &RunArgs, settings: &Settings) -> Vec<Task> {
    let input_ids: HashSet<PathBuf> = inputs.iter().map(|(p, _)| identity(p)).collect();
    let mut claimed: HashMap<PathBuf, &Path> = HashMap::new();
    inputs
        .iter()
        .map(|(input, subdir)| {
            let output = match &args.output {
                Some(o) => o.clone(),
                None => default_output(
                    input,
                    args.out_dir.as_deref(),
                    subdir,
                    &settings.output.suffix,
                ),
            };
            let id = identity(&output);
            let refused = if input_ids.contains(&id) {
                Some(format!(
                    "{}: the output {} would replace an input",
                    input.display(),
                    output.display()
                ))
            } else if let Some(first) = claimed.get(&id) {
                Some(format!(
                    "{}: the output {} is already the output of {}",
                    input.display(),
                    output.display(),
                    first.display()
                ))
            } else {
                claimed.insert(id, input);
                None
            };
            Task {
                input: input.clone(),
                output,
                refused,
            }
        })
        .collect()
}

/// Processes one task and reports it: `--json` object on stdout, decisions on stderr with
/// `--verbose`, a warning when an automatic decision fell back for lack of evidence.
fn process(task: &Task, args: &RunArgs, settings: &Settings) -> Result<(), String> {
    let mut report = RunReport::default();
    let result = process_task(task, args, settings, &mut report);
    if let Some(d) = &report.convention {
        let line = format!(
            "{}: convention {} (detected {}, score {:+.3}, confidence {:.3})",
            task.input.display(),
            d.convention,
            d.detected,
            d.score,
            d.confidence
        );
        if d.fallback {
            eprintln!("warning: {line}: weak evidence, using opengl");
        } else if args.verbose {
            eprintln!("{line}");
        }
    }
    if let Some(d) = &report.wrap {
        let axis = |a: &aomap_job::AxisDecision| {
            format!(
                "{} {:.2}{}",
                if a.tiles { "tiles" } else { "does not tile" },
                a.score,
                if a.weak { " weak" } else { "" }
            )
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
        } else if args.verbose {
            eprintln!("{line}");
        }
    }
    if args.json {
        let object = serde_json::json!({
            "input": task.input.display().to_string(),
            "output": args.pack_into.as_ref().unwrap_or(&task.output).display().to_string(),
            "ok": result.is_ok(),
            "error": result.as_ref().err(),
            "method": settings.method.name(),
            "settings": settings,
            "decisions": { "convention": report.convention, "wrap": report.wrap },
            "width": report.width,
            "height": report.height,
            "ms": { "read": report.read_ms, "compute": report.compute_ms, "write": report.write_ms },
        });
        println!("{object}");
    }
    result
}

/// Runs one task; the error is the one line to print (it names the file).
fn process_task(
    task: &Task,
    args: &RunArgs,
    settings: &Settings,
    report: &mut RunReport,
) -> Result<(), String> {
    let overwrite = args.overwrite;
    if let Some(reason) = &task.refused {
        return Err(reason.clone());
    }
    // Fail before the work when the write would be refused anyway (packing modifies its
    // target in place by design).
    if !overwrite && args.pack_into.is_none() && task.output.exists() {
        return Err(IoError::OutputExists {
            path: task.output.clone(),
        }
        .to_string());
    }
    if args.out_dir.is_some() {
        // Subfolders of --out-dir mirror those the inputs were found in.
        if let Some(dir) = task.output.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
        }
    }
    let result = catch_unwind(AssertUnwindSafe(|| {
        let paths = OutputPaths {
            ao: task.output.clone(),
            height: args.height_out.clone(),
            bent_normals: args.bent_normals_out.clone(),
            pack_into: args.pack_into.clone(),
        };
        aomap_job::process_file_report(settings, &task.input, &paths, overwrite, report)
    }));
    match result {
        Ok(Ok(())) => Ok(()),
        // I/O errors name their file already; the others get the input's name.
        Ok(Err(JobError::Io(e))) => Err(e.to_string()),
        Ok(Err(e)) => Err(format!("{}: {e}", task.input.display())),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            let what = what.lines().next().unwrap_or_default().to_owned();
            Err(format!("{}: internal error: {what}", task.input.display()))
        }
    }
}

/// Keeps a panic inside one file's processing to the one error line that reports it, unless
/// `RUST_BACKTRACE` asks for the details.
fn silence_panic_messages() {
    if std::env::var_os("RUST_BACKTRACE").is_none() {
        std::panic::set_hook(Box::new(|_| {}));
    }
}
