//! # aomap-py — the Python package's extension module
//!
//! `aomap._aomap`, loaded by the pure-Python package in `python/aomap`, which adds the
//! keyword-argument front (one keyword per setting of the schema) and the docstrings made from
//! the schema. Everything here is a thin layer over [`aomap_pipeline`]: the in-memory functions
//! call [`aomap_pipeline::bake_normals`] and [`aomap_pipeline::height_of_normals`], the file
//! functions [`aomap_pipeline::batch::run_job`], exactly as the `aomap` command does, so an
//! array, a file and a command line give the same AO from the same settings.
//!
//! * [`settings`] — the `Settings` class over the schema's [`aomap_pipeline::Spec`]s.
//! * [`arrays`] — NumPy arrays in and out.
//! * [`errors`] — pipeline errors as Python exceptions.
//! * [`compute`] — the in-memory functions; [`files`] — the file functions and batches.
//!
//! The GIL is released while Rust computes; no panic crosses into Python (each becomes
//! `aomap.InternalError`).

/// The system allocator, with large blocks advised to be huge pages (the planes of a map are
/// first touched once per stage; see [`aomap::simd::HugePageAlloc`]). It serves this module's
/// own allocations only; Python's are its own.
#[global_allocator]
static ALLOC: aomap::simd::HugePageAlloc = aomap::simd::HugePageAlloc;

mod arrays;
mod compute;
mod errors;
mod files;
mod settings;
mod watch;

use pyo3::prelude::*;

/// The extension module.
#[pymodule]
fn _aomap(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<settings::PySettings>()?;
    m.add_function(wrap_pyfunction!(settings::specs, m)?)?;
    m.add_function(wrap_pyfunction!(compute::bake, m)?)?;
    m.add_function(wrap_pyfunction!(compute::height, m)?)?;
    m.add_function(wrap_pyfunction!(compute::bent_normals, m)?)?;
    m.add_function(wrap_pyfunction!(compute::decide, m)?)?;
    m.add_function(wrap_pyfunction!(files::bake_file, m)?)?;
    m.add_function(wrap_pyfunction!(files::height_file, m)?)?;
    m.add_function(wrap_pyfunction!(files::bake_files, m)?)?;
    m.add_function(wrap_pyfunction!(files::output_name, m)?)?;
    m.add_function(wrap_pyfunction!(files::write_ao, m)?)?;
    errors::register(m)?;
    Ok(())
}
