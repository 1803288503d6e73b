//! Batches of files: where each input's output goes, each file run as one job with its
//! outcome, and the report of each job.
//!
//! The command line and the Python package run their files through these, so a file gets the
//! same output name, the same refusals, the same error sentence and the same JSON report from
//! either. A job never panics out: a panic inside becomes [`JobError::Panic`], one line like any
//! other failure, and the batch goes on.

use std::collections::{HashMap, HashSet};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

use aomap_io::{IoError, IoErrorKind};

use crate::naming::{default_output, identity};
use crate::{OutputPaths, PipelineError, RunReport, Settings};

/// The suffix of the height fields' default output names (`aomap height`).
pub const HEIGHT_SUFFIX: &str = "_height";

/// One input of a batch.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Input {
    /// The file.
    pub path: PathBuf,
    /// The folder it was found in, relative to the scanned directory (empty for files named
    /// directly); outputs in an output folder mirror it.
    pub subdir: PathBuf,
    /// A scanned file whose name says nothing: taken only if its texels look like a normal map.
    pub check_content: bool,
}

impl Input {
    /// A file named directly: always processed, its output next to it or in the folder's top.
    pub fn named(path: impl Into<PathBuf>) -> Input {
        Input {
            path: path.into(),
            subdir: PathBuf::new(),
            check_content: false,
        }
    }
}

/// One input and where its result goes, or why it cannot be processed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Job {
    /// The input file.
    pub input: PathBuf,
    /// The AO (or height) output.
    pub output: PathBuf,
    /// Refuse the input with [`PipelineError::NotANormalMap`] (a skip) when its texels do not
    /// look like a normal map.
    pub check_content: bool,
    /// A reason, found while planning, that the job must fail without reading the input.
    pub refused: Option<String>,
}

/// Assigns each input its output: `output` when given (for a single input), else the default
/// name ([`default_output`]) with `suffix`, next to the input or in `out_dir`. Outputs that would
/// replace an input, or that an earlier input already claimed, are refused.
pub fn plan(
    inputs: &[Input],
    output: Option<&Path>,
    out_dir: Option<&Path>,
    suffix: &str,
) -> Vec<Job> {
    let input_ids: HashSet<PathBuf> = inputs.iter().map(|i| identity(&i.path)).collect();
    let mut claimed: HashMap<PathBuf, &Path> = HashMap::new();
    inputs
        .iter()
        .map(|input| {
            let output = match output {
                Some(o) => o.to_path_buf(),
                None => default_output(&input.path, out_dir, &input.subdir, suffix),
            };
            let id = identity(&output);
            let refused = if input_ids.contains(&id) {
                Some(format!(
                    "{}: the output {} would replace an input",
                    input.path.display(),
                    output.display()
                ))
            } else if let Some(first) = claimed.get(&id) {
                Some(format!(
                    "{}: the output {} is already the output of {}",
                    input.path.display(),
                    output.display(),
                    first.display()
                ))
            } else {
                claimed.insert(id, &input.path);
                None
            };
            Job {
                input: input.path.clone(),
                output,
                check_content: input.check_content,
                refused,
            }
        })
        .collect()
}

/// Checks that the extra outputs of a single-input run (`(label, path)`: `--height-out`,
/// `--bent-normals-out`, `--pack-into`) are distinct files, none of them an input or the AO
/// `output`. The error is the sentence to report.
pub fn distinct_outputs(
    inputs: &[&Path],
    output: Option<&Path>,
    extras: &[(&str, Option<&Path>)],
) -> Result<(), String> {
    let mut taken: Vec<(PathBuf, String)> = inputs
        .iter()
        .map(|i| (identity(i), format!("the input {}", i.display())))
        .collect();
    if let Some(o) = output {
        taken.push((identity(o), format!("the output {}", o.display())));
    }
    for (label, path) in extras {
        let Some(path) = path else { continue };
        let id = identity(path);
        if let Some((_, what)) = taken.iter().find(|(t, _)| *t == id) {
            return Err(format!("{label} {} is also {what}", path.display()));
        }
        taken.push((id, format!("{label} {}", path.display())));
    }
    Ok(())
}

/// What each job of a batch produces.
#[derive(Debug, Clone, Copy)]
pub enum Product<'a> {
    /// The AO map, with the extra outputs named here (each for a single input).
    Ao {
        /// The integrated height field.
        height: Option<&'a Path>,
        /// The bent normals (horizon and combined).
        bent_normals: Option<&'a Path>,
        /// An existing (or new) RGBA image whose channel receives the AO instead of the output.
        pack_into: Option<&'a Path>,
        /// A validity mask, white = valid.
        mask: Option<&'a Path>,
    },
    /// The height field (`aomap height`).
    Height,
}

impl Product<'_> {
    /// The AO map alone.
    pub const AO: Product<'static> = Product::Ao {
        height: None,
        bent_normals: None,
        pack_into: None,
        mask: None,
    };

    /// The method name reports give: the settings' method, or `height`.
    pub fn method_name(&self, settings: &Settings) -> &'static str {
        match self {
            Product::Ao { .. } => settings.method.name(),
            Product::Height => "height",
        }
    }

    /// The file a job's result ends up in: the packing target, or the job's output.
    pub fn written_to<'b>(&'b self, job: &'b Job) -> &'b Path {
        match self {
            Product::Ao {
                pack_into: Some(target),
                ..
            } => target,
            _ => &job.output,
        }
    }
}

/// How jobs treat existing files and missing folders.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct JobOptions {
    /// Replace existing outputs.
    pub overwrite: bool,
    /// Skip (not fail) a job whose outputs all exist: the way to resume a batch.
    pub skip_existing: bool,
    /// Create the output's folder when it is missing (outputs in an output folder, which mirror
    /// the scanned subfolders).
    pub create_folder: bool,
}

/// A job that ran to its end.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Done {
    /// The outputs were written.
    Written,
    /// Nothing was written, for the reason given; not a failure.
    Skipped(Skip),
}

/// Why a job wrote nothing without failing.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Skip {
    /// Every output exists and [`JobOptions::skip_existing`] was set.
    Exists,
    /// A scanned file's texels are not a normal map's: the evidence.
    NotANormalMap(String),
}

impl Skip {
    /// The reason as reports give it.
    pub fn reason(&self, hints: &Hints) -> String {
        match self {
            Skip::Exists => format!("the output exists ({})", hints.skip_existing),
            Skip::NotANormalMap(why) => format!("not a normal map: {why}"),
        }
    }
}

/// Why a job failed.
#[derive(Debug)]
pub enum JobError {
    /// Refused while planning ([`Job::refused`]): the sentence, naming the file.
    Refused(String),
    /// The output's folder could not be created.
    Folder {
        /// The folder.
        dir: PathBuf,
        /// What the system said.
        error: std::io::Error,
    },
    /// The pipeline failed.
    Pipeline(PipelineError),
    /// A bug: the computation panicked. The first line of the panic's message.
    Panic(String),
}

/// How a front end names the two settings an I/O failure's sentence points at: the pixel budget
/// and permission to replace a file (flags on the command line, keywords in Python).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hints {
    /// Ends a "too many pixels" sentence: `see --max-pixels`.
    pub max_pixels: &'static str,
    /// Ends an "output exists" sentence: `use --overwrite to replace it`.
    pub overwrite: &'static str,
    /// Ends the reason of a job skipped for its existing output: `--skip-existing`.
    pub skip_existing: &'static str,
}

impl Hints {
    /// The command line's flags.
    pub const CLI: Hints = Hints {
        max_pixels: "see --max-pixels",
        overwrite: "use --overwrite to replace it",
        skip_existing: "--skip-existing",
    };
}

/// An I/O error as one sentence: the library's, naming the file, with the hint at the setting
/// that changes the outcome where there is one.
pub fn io_message(e: &IoError, hints: &Hints) -> String {
    match *e.kind() {
        IoErrorKind::TooManyPixels { width, height, max } => format!(
            "{}: too many pixels: {width}x{height} exceeds the limit of {max} ({})",
            e.path().display(),
            hints.max_pixels
        ),
        IoErrorKind::OutputExists => format!("{e} ({})", hints.overwrite),
        _ => e.to_string(),
    }
}

/// A pipeline error as one sentence ([`io_message`] for I/O errors).
pub fn message(e: &PipelineError, hints: &Hints) -> String {
    match e {
        PipelineError::Io(e) => io_message(e, hints),
        e => e.to_string(),
    }
}

impl JobError {
    /// The sentence that reports the failure of the job on `input`; it names the file.
    pub fn message(&self, input: &Path, hints: &Hints) -> String {
        match self {
            JobError::Refused(reason) => reason.clone(),
            JobError::Folder { dir, error } => {
                format!("{}: cannot create the folder: {error}", dir.display())
            }
            // I/O errors name their file already; the others get the input's name.
            JobError::Pipeline(PipelineError::Io(e)) => io_message(e, hints),
            JobError::Pipeline(e) => format!("{}: {e}", input.display()),
            JobError::Panic(what) => format!("{}: internal error: {what}", input.display()),
        }
    }
}

/// Runs one job: checks, reads, computes and writes as [`crate::process_file_checked`] (or
/// [`crate::process_height_report`]) does, filling `report`. A content check's refusal is a
/// skip; so is an existing output with [`JobOptions::skip_existing`].
pub fn run_job(
    job: &Job,
    settings: &Settings,
    product: Product,
    options: JobOptions,
    report: &mut RunReport,
) -> Result<Done, JobError> {
    if let Some(reason) = &job.refused {
        return Err(JobError::Refused(reason.clone()));
    }
    let paths = match product {
        Product::Ao {
            height,
            bent_normals,
            pack_into,
            mask,
        } => OutputPaths {
            ao: job.output.clone(),
            height: height.map(Path::to_path_buf),
            bent_normals: bent_normals.map(Path::to_path_buf),
            pack_into: pack_into.map(Path::to_path_buf),
            mask: mask.map(Path::to_path_buf),
        },
        Product::Height => OutputPaths {
            ao: job.output.clone(),
            ..Default::default()
        },
    };
    if options.skip_existing {
        let mut outputs = [
            Some(&paths.ao),
            paths.height.as_ref(),
            paths.bent_normals.as_ref(),
        ]
        .into_iter()
        .flatten();
        if outputs.all(|p| p.exists()) {
            return Ok(Done::Skipped(Skip::Exists));
        }
    }
    if options.create_folder {
        if let Some(dir) = job.output.parent() {
            if let Err(error) = std::fs::create_dir_all(dir) {
                return Err(JobError::Folder {
                    dir: dir.to_path_buf(),
                    error,
                });
            }
        }
    }
    let overwrite = options.overwrite;
    let result = catch_unwind(AssertUnwindSafe(|| match product {
        Product::Ao { .. } => crate::process_file_checked(
            settings,
            &job.input,
            &paths,
            overwrite,
            job.check_content,
            report,
        ),
        Product::Height => crate::process_height_report(
            settings,
            &job.input,
            &job.output,
            overwrite,
            job.check_content,
            report,
        ),
    }));
    match result {
        Ok(Ok(())) => Ok(Done::Written),
        Ok(Err(PipelineError::NotANormalMap { reason, .. })) => {
            Ok(Done::Skipped(Skip::NotANormalMap(reason)))
        }
        Ok(Err(e)) => Err(JobError::Pipeline(e)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(JobError::Panic(
                what.lines().next().unwrap_or_default().to_owned(),
            ))
        }
    }
}

/// The JSON report of one job (`aomap --json` prints one per line): the input and output, the
/// outcome (`ok`, `error`, `skipped`), the method, every setting, the automatic decisions with
/// their evidence, the size, the texels without data and the milliseconds of each stage.
pub fn job_report(
    job: &Job,
    product: Product,
    settings: &Settings,
    report: &RunReport,
    result: &Result<Done, JobError>,
    hints: &Hints,
) -> serde_json::Value {
    let (error, skipped) = match result {
        Ok(Done::Written) => (None, None),
        Ok(Done::Skipped(skip)) => (None, Some(skip.reason(hints))),
        Err(e) => (Some(e.message(&job.input, hints)), None),
    };
    serde_json::json!({
        "input": job.input.display().to_string(),
        "output": product.written_to(job).display().to_string(),
        "ok": error.is_none(),
        "error": error,
        "skipped": skipped,
        "method": product.method_name(settings),
        "settings": settings,
        "decisions": {
            "convention": report.convention,
            "wrap": report.wrap,
            "height_map": report.height_map,
            "height_note": report.height_note,
        },
        "width": report.width,
        "height": report.height,
        "no_data": report.no_data,
        "ms": {
            "read": report.read_ms,
            "compute": report.compute_ms,
            "write": report.write_ms,
            "stages": report
                .stages_ms
                .iter()
                .map(|&(name, ms)| (name.to_owned(), serde_json::Value::from(ms)))
                .collect::<serde_json::Map<_, _>>(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outputs_that_replace_an_input_or_clash_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let a = dir.path().join("a_normal.png");
        let b = dir.path().join("a_nrm.png");
        let c = dir.path().join("a_ao.png");
        let jobs = plan(
            &[Input::named(&a), Input::named(&b), Input::named(&c)],
            None,
            None,
            "_ao",
        );
        assert_eq!(jobs[0].output, dir.path().join("a_ao.png"));
        assert_eq!(
            jobs[0]
                .refused
                .as_deref()
                .map(|r| r.contains("would replace an input")),
            Some(true)
        );
        assert!(jobs[1]
            .refused
            .as_ref()
            .unwrap()
            .contains("would replace an input"));
        assert_eq!(jobs[2].output, dir.path().join("a_ao_ao.png"));
        assert_eq!(jobs[2].refused, None);
        let jobs = plan(&[Input::named(&a), Input::named(&b)], None, None, "_occ");
        assert_eq!(jobs[0].refused, None);
        assert!(jobs[1]
            .refused
            .as_ref()
            .unwrap()
            .contains("already the output of"));
    }

    #[test]
    fn a_refused_job_fails_with_its_sentence_and_reports_it() {
        let job = Job {
            input: "in.png".into(),
            output: "in_ao.png".into(),
            check_content: false,
            refused: Some("in.png: no".to_owned()),
        };
        let settings = Settings::default();
        let mut report = RunReport::default();
        let result = run_job(
            &job,
            &settings,
            Product::AO,
            JobOptions::default(),
            &mut report,
        );
        let json = job_report(&job, Product::AO, &settings, &report, &result, &Hints::CLI);
        assert_eq!(json["ok"], false);
        assert_eq!(json["error"], "in.png: no");
        assert_eq!(json["method"], "combined");
        assert_eq!(json["output"], "in_ao.png");
    }
}
