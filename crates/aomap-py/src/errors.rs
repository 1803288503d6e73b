//! Pipeline errors as Python exceptions, each with the one sentence the command line prints.
//!
//! | failure | exception |
//! | --- | --- |
//! | a setting or preset (`invalid mix = 1.5: …`), a refused array | `ValueError` |
//! | an input that does not exist, a missing output folder | `FileNotFoundError` |
//! | an output that exists (without `overwrite=True`) | `FileExistsError` |
//! | a file that cannot be read or written | `OSError` (`PermissionError` where it is one) |
//! | a file that is not an image aomap can decode, a truncated or corrupt one, a single-channel image, one over the pixel budget | `aomap.DecodeError` (an `OSError`) |
//! | a bug (a panic inside) | `aomap.InternalError` (a `RuntimeError`) |

use aomap_io::{IoError, IoErrorKind};
use aomap_pipeline::batch::{Hints, JobError};
use aomap_pipeline::PipelineError;
use pyo3::exceptions::{
    PyFileExistsError, PyFileNotFoundError, PyOSError, PyPermissionError, PyRuntimeError,
    PyValueError,
};
use pyo3::prelude::*;

pyo3::create_exception!(
    aomap,
    DecodeError,
    PyOSError,
    "A file is not an image aomap can decode: unknown or unsupported format, truncated or corrupt data, a single-channel image, or more pixels than max_pixels allows."
);
pyo3::create_exception!(
    aomap,
    InternalError,
    PyRuntimeError,
    "A bug in aomap: the computation panicked. The message says where."
);

/// How the Python package names the settings an I/O sentence points at.
pub const HINTS: Hints = Hints {
    max_pixels: "see the max_pixels setting",
    overwrite: "use overwrite=True to replace it",
    skip_existing: "skip_existing=True",
};

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("DecodeError", m.py().get_type::<DecodeError>())?;
    m.add("InternalError", m.py().get_type::<InternalError>())?;
    Ok(())
}

/// An I/O error as its exception, with `message` (the sentence).
fn io_exception(e: &IoError, message: String) -> PyErr {
    match e.kind() {
        IoErrorKind::NotFound | IoErrorKind::OutputDirMissing => {
            PyFileNotFoundError::new_err(message)
        }
        IoErrorKind::OutputExists => PyFileExistsError::new_err(message),
        IoErrorKind::Unreadable(source) | IoErrorKind::OutputNotWritable(source)
            if source.kind() == std::io::ErrorKind::PermissionDenied =>
        {
            PyPermissionError::new_err(message)
        }
        IoErrorKind::Unreadable(_) | IoErrorKind::OutputNotWritable(_) => {
            PyOSError::new_err(message)
        }
        IoErrorKind::NotAnImage
        | IoErrorKind::Corrupt(_)
        | IoErrorKind::UnsupportedFormat(_)
        | IoErrorKind::SingleChannel
        | IoErrorKind::TooManyPixels { .. } => DecodeError::new_err(message),
        IoErrorKind::UnsupportedOutput(_) | IoErrorKind::Invalid(_) => {
            PyValueError::new_err(message)
        }
        _ => PyOSError::new_err(message),
    }
}

/// An I/O error as its exception.
pub fn io_error(e: &IoError) -> PyErr {
    io_exception(e, aomap_pipeline::batch::io_message(e, &HINTS))
}

/// A pipeline error as its exception.
pub fn pipeline_error(e: PipelineError) -> PyErr {
    match &e {
        PipelineError::Io(io) => io_error(io),
        PipelineError::NotANormalMap { .. } => DecodeError::new_err(e.to_string()),
        PipelineError::Preset(_) | PipelineError::InvalidSetting(_) | PipelineError::Compute(_) => {
            PyValueError::new_err(e.to_string())
        }
    }
}

/// A failed job as its exception, with the sentence that names `input`.
pub fn job_error(e: &JobError, input: &std::path::Path) -> PyErr {
    let message = e.message(input, &HINTS);
    match e {
        JobError::Refused(_) => PyValueError::new_err(message),
        JobError::Folder { .. } => PyOSError::new_err(message),
        JobError::Pipeline(PipelineError::Io(io)) => io_exception(io, message),
        JobError::Pipeline(PipelineError::NotANormalMap { .. }) => DecodeError::new_err(message),
        JobError::Pipeline(_) => PyValueError::new_err(message),
        JobError::Panic(_) => InternalError::new_err(message),
    }
}

/// Runs `f`, turning a panic into [`InternalError`].
pub fn no_panic<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            Err(InternalError::new_err(format!(
                "internal error: {}",
                what.lines().next().unwrap_or_default()
            )))
        }
    }
}
