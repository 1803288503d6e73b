//! The file functions: one file as `aomap INPUT -o OUT` runs it, and batches on the Rust thread
//! pool, each file a [`aomap_pipeline::batch::Job`] with the command line's JSON report.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use aomap_pipeline::batch::{
    distinct_outputs, job_report, plan, run_job, Input, Job, JobOptions, Product, HEIGHT_SUFFIX,
};
use aomap_pipeline::{Method, RunReport, Settings};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use rayon::prelude::*;

use crate::errors::{job_error, InternalError, HINTS};
use crate::settings::PySettings;

/// Runs the single job of `input` and returns its JSON report, or raises its failure.
fn run_single(
    py: Python<'_>,
    settings: Settings,
    input: PathBuf,
    output: Option<PathBuf>,
    product: Product,
    overwrite: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let suffix = match product {
        Product::Ao { .. } => settings.output.suffix.clone(),
        Product::Height => HEIGHT_SUFFIX.to_owned(),
    };
    let job = plan(&[Input::named(&input)], output.as_deref(), None, &suffix).remove(0);
    let options = JobOptions {
        overwrite,
        ..JobOptions::default()
    };
    let (result, report) = crate::watch::PyWatch::new(progress).run(py, || {
        let mut report = RunReport::default();
        let result = run_job(&job, &settings, product, options, &mut report);
        (result, report)
    })?;
    match &result {
        Ok(_) => Ok(job_report(&job, product, &settings, &report, &result, &HINTS).to_string()),
        Err(e) => Err(job_error(e, &job.input)),
    }
}

/// `aomap INPUT [-o OUTPUT]`: reads the normal map at `input`, writes its AO to `output`
/// (default: next to the input, named like the command line names it) and the extra outputs
/// asked for, all or none; returns the JSON report as text.
#[pyfunction]
#[pyo3(signature = (input, output, settings, overwrite = false, height_out = None, bent_normals_out = None, pack_into = None, mask = None, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn bake_file(
    py: Python<'_>,
    input: PathBuf,
    output: Option<PathBuf>,
    settings: &PySettings,
    overwrite: bool,
    height_out: Option<PathBuf>,
    bent_normals_out: Option<PathBuf>,
    pack_into: Option<PathBuf>,
    mask: Option<PathBuf>,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    let settings = settings.inner.clone();
    if bent_normals_out.is_some() && !matches!(settings.method, Method::Horizon | Method::Combined)
    {
        return Err(PyValueError::new_err(
            "bent_normals_out needs method horizon or combined",
        ));
    }
    distinct_outputs(
        &[input.as_path()],
        output.as_deref(),
        &[
            ("height_out", height_out.as_deref()),
            ("bent_normals_out", bent_normals_out.as_deref()),
            ("pack_into", pack_into.as_deref()),
        ],
    )
    .map_err(PyValueError::new_err)?;
    let product = Product::Ao {
        height: height_out.as_deref(),
        bent_normals: bent_normals_out.as_deref(),
        pack_into: pack_into.as_deref(),
        mask: mask.as_deref(),
    };
    run_single(
        py,
        settings.clone(),
        input,
        output,
        product,
        overwrite,
        progress,
    )
}

/// `aomap height INPUT [-o OUTPUT]`: the height field of the normal map at `input`.
#[pyfunction]
#[pyo3(signature = (input, output, settings, overwrite = false, progress = None))]
pub fn height_file(
    py: Python<'_>,
    input: PathBuf,
    output: Option<PathBuf>,
    settings: &PySettings,
    overwrite: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<String> {
    run_single(
        py,
        settings.inner.clone(),
        input,
        output,
        Product::Height,
        overwrite,
        progress,
    )
}

/// A batch: every file of `inputs` (always processed: they are named), in parallel on the Rust
/// thread pool, outputs next to each input or in `out_dir` (created when missing); with
/// `height`, the height fields instead of the AO. Returns one JSON report per input, in order;
/// a failure is a report (`ok` false, `error` its sentence), not an exception, and the batch
/// goes on. Ctrl-C stops it before the next file and raises `KeyboardInterrupt`.
#[pyfunction]
#[pyo3(signature = (inputs, out_dir, settings, overwrite = false, skip_existing = false, height = false))]
pub fn bake_files(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    out_dir: Option<PathBuf>,
    settings: &PySettings,
    overwrite: bool,
    skip_existing: bool,
    height: bool,
) -> PyResult<Vec<String>> {
    let settings = settings.inner.clone();
    let (product, suffix) = if height {
        (Product::Height, HEIGHT_SUFFIX)
    } else {
        (Product::AO, settings.output.suffix.as_str())
    };
    if let Some(dir) = &out_dir {
        create_out_dir(dir)?;
    }
    let inputs: Vec<Input> = inputs.into_iter().map(Input::named).collect();
    let jobs = plan(&inputs, None, out_dir.as_deref(), suffix);
    let options = JobOptions {
        overwrite,
        skip_existing,
        create_folder: false,
    };
    let cancel = AtomicBool::new(false);
    let run = |job: &Job| {
        if cancel.load(Ordering::Relaxed) {
            return None;
        }
        let mut report = RunReport::default();
        let result = run_job(job, &settings, product, options, &mut report);
        Some(job_report(job, product, &settings, &report, &result, &HINTS).to_string())
    };
    std::thread::scope(|scope| {
        let worker = scope.spawn(|| {
            jobs.par_iter()
                .with_max_len(1)
                .map(run)
                .collect::<Vec<Option<String>>>()
        });
        // The calling thread keeps an eye on Ctrl-C (signals reach Python only there).
        let mut interrupted = None;
        while !worker.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(20)));
            if interrupted.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    interrupted = Some(e);
                }
            }
        }
        let reports = worker
            .join()
            .map_err(|_| InternalError::new_err("internal error: the batch stopped"))?;
        match interrupted {
            Some(e) => Err(e),
            None => Ok(reports.into_iter().flatten().collect()),
        }
    })
}

/// Writes the AO map `ao` (an `H × W` array: floats in [0, 1], or integers over their range) to
/// `path` as `aomap -o` writes its output: the format from the extension, the settings' bit
/// depth, compression and DDS encoding, the same checks (`bits = 16` refused for TGA...), an
/// atomic write that replaces an existing file only with `overwrite`.
#[pyfunction]
#[pyo3(signature = (ao, path, settings, overwrite = false))]
pub fn write_ao(
    py: Python<'_>,
    ao: &Bound<'_, PyAny>,
    path: PathBuf,
    settings: &PySettings,
    overwrite: bool,
) -> PyResult<()> {
    let settings = settings.inner.clone();
    let map = crate::arrays::grey(ao, "ao")?;
    aomap_pipeline::check_output_format(&settings, aomap_pipeline::OutputKind::Ao, &path)
        .map_err(crate::errors::pipeline_error)?;
    py.detach(|| aomap_pipeline::write_ao(&settings, &map, &path, overwrite))
        .map_err(crate::errors::pipeline_error)
}

/// The name the command line gives the output of `input`: its stem without the normal-map
/// suffix (`_NormalGL`, `_nrm`...), then `suffix`, then `.ext`.
#[pyfunction]
#[pyo3(signature = (input, suffix = "_ao", ext = "png"))]
pub fn output_name(input: PathBuf, suffix: &str, ext: &str) -> String {
    aomap_pipeline::naming::output_name(&input.to_string_lossy(), suffix, ext)
}

fn create_out_dir(dir: &Path) -> PyResult<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(PyValueError::new_err(format!(
            "{}: the output directory is not a directory",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| {
        PyOSError::new_err(format!(
            "{}: cannot create the output directory: {e}",
            dir.display()
        ))
    })
}
