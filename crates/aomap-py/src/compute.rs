//! The in-memory functions: a normal map as a NumPy array in, the AO (or height, or bent
//! normals, or the automatic decisions) out, computed by the same calls a file run makes.

use aomap_pipeline::height_map::{Origin, RawHeight};
use aomap_pipeline::settings::HeightSource;
use aomap_pipeline::{bake_normals, height_of_normals, Extras, Method};
use numpy::{PyArray2, PyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::arrays;
use crate::errors::{no_panic, pipeline_error};
use crate::settings::PySettings;

/// The AO of the normal map `normals` with `settings` (`mask`: white = valid), as an `H × W`
/// `float32` array in `[0, 1]`: [`bake_normals`], the computation of `aomap INPUT`.
///
/// The height map is `height_map` (an array, any size of the same aspect ratio) or, without
/// one, the settings' `height_map` file.
#[pyfunction]
#[pyo3(signature = (normals, settings, mask = None, height_map = None, progress = None))]
pub fn bake<'py>(
    py: Python<'py>,
    normals: &Bound<'py, PyAny>,
    settings: &PySettings,
    mask: Option<&Bound<'py, PyAny>>,
    height_map: Option<&Bound<'py, PyAny>>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let settings = settings.inner.clone();
    let packed = arrays::packed_normals(normals, settings.read_options().convention)?;
    let mask = mask.map(|m| arrays::grey(m, "mask")).transpose()?;
    let height = match height_map {
        Some(array) => Some(RawHeight {
            map: arrays::grey(array, "height_map")?,
            origin: Origin::Memory,
        }),
        None => match &settings.height_map {
            // An array lies next to no file: `auto` (the default) integrates the normals, as
            // the command line does when no height map is found (bake_file looks).
            HeightSource::None | HeightSource::Auto => None,
            HeightSource::File(path) => {
                let map = aomap_io::read_height_map(path, &settings.read_options())
                    .map_err(|e| crate::errors::io_error(&e))?;
                Some(RawHeight {
                    map,
                    origin: Origin::Given(path.clone()),
                })
            }
        },
    };
    let baked = crate::watch::PyWatch::new(progress).run(py, || {
        no_panic(|| {
            bake_normals(
                &settings,
                packed,
                mask.as_ref(),
                height.map(std::borrow::Cow::Owned),
                Extras::default(),
            )
            .map_err(pipeline_error)
        })
    })??;
    Ok(arrays::scalar_array(py, baked.outputs.ao))
}

/// The height field integrated from `normals` (texel units, mean zero), as `aomap height`
/// computes it: [`height_of_normals`].
#[pyfunction]
pub fn height<'py>(
    py: Python<'py>,
    normals: &Bound<'py, PyAny>,
    settings: &PySettings,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let settings = settings.inner.clone();
    let packed = arrays::packed_normals(normals, settings.read_options().convention)?;
    let (height, _, _) =
        py.detach(|| no_panic(|| height_of_normals(&settings, packed).map_err(pipeline_error)))?;
    Ok(arrays::scalar_array(py, height))
}

/// The bent normals of `normals` (methods `horizon` and `combined`): the mean unoccluded
/// direction per texel, `H × W × 3` signed `float32` components in the map's convention, as
/// `--bent-normals-out` writes them.
#[pyfunction]
pub fn bent_normals<'py>(
    py: Python<'py>,
    normals: &Bound<'py, PyAny>,
    settings: &PySettings,
) -> PyResult<Bound<'py, PyArray3<f32>>> {
    let settings = settings.inner.clone();
    if !matches!(settings.method, Method::Horizon | Method::Combined) {
        return Err(PyValueError::new_err(format!(
            "bent normals need method horizon or combined, not {}",
            settings.method.name()
        )));
    }
    let packed = arrays::packed_normals(normals, settings.read_options().convention)?;
    let extras = Extras {
        height: false,
        bent_normals: true,
    };
    let baked = py.detach(|| {
        no_panic(|| bake_normals(&settings, packed, None, None, extras).map_err(pipeline_error))
    })?;
    let bent = baked
        .outputs
        .bent_normals
        .expect("horizon and combined compute the bent normals they are asked for");
    Ok(arrays::normal_array(py, &bent, baked.convention))
}

/// The automatic decisions for `normals`, as JSON text: the convention and the wrap the
/// settings give (fixed, or decided with the evidence for `auto`), as `aomap -v` reports them.
#[pyfunction]
pub fn decide(
    py: Python<'_>,
    normals: &Bound<'_, PyAny>,
    settings: &PySettings,
) -> PyResult<String> {
    let settings = settings.inner.clone();
    let packed = arrays::packed_normals(normals, settings.read_options().convention)?;
    py.detach(|| {
        no_panic(|| {
            let (convention, convention_evidence) =
                aomap_pipeline::decide_convention(settings.convention, &packed);
            let (wrap, wrap_evidence) = aomap_pipeline::resolve_wrap(settings.wrap, &packed);
            Ok(serde_json::json!({
                "convention": convention.name(),
                "convention_evidence": convention_evidence,
                "wrap": wrap.name(),
                "wrap_evidence": wrap_evidence,
            })
            .to_string())
        })
    })
}
