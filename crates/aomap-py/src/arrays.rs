//! NumPy arrays in and out.
//!
//! A normal map comes in as an `H × W × C` array, `C` = 3 (RGB) or 4 (RGBA, alpha ignored), or
//! 2 (RG, `z` rebuilt as `√(1 − x² − y²)`), of one of four dtypes, read exactly as the same
//! texels decoded from a file are ([`aomap::PackedNormals`]):
//!
//! | dtype | component |
//! | --- | --- |
//! | `uint8` | `n = 2·v/255 − 1` |
//! | `uint16` | `n = 2·v/65535 − 1` |
//! | `float32`, `float64` | signed, `n = v`, when any used value is below 0; else `n = 2v − 1` |
//!
//! So a float array in `[0, 1]` (Blender's pixels, an image library's floats) and one in
//! `[−1, 1]` (vectors) are told apart by their values; non-finite values read as 0. Any layout
//! works (C- or Fortran-ordered, strided views, negative strides): the texels are copied once into
//! the compact buffer the pipeline reads (1, 2 or 4 bytes per channel; `float64` is narrowed to
//! `float32`). Results are new C-ordered `float32` arrays that own the pipeline's buffers: no
//! copy on the way out.

use aomap::{Convention, NormalMap, PackedData, PackedNormals, ScalarMap};
use numpy::ndarray::{Array2, Array3};
use numpy::{
    IntoPyArray, PyArray2, PyArray3, PyReadonlyArray3, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// The normal map in `array`, in `convention`.
pub fn packed_normals(array: &Bound<'_, PyAny>, convention: Convention) -> PyResult<PackedNormals> {
    let Ok(untyped) = array.cast::<PyUntypedArray>() else {
        return Err(PyTypeError::new_err(format!(
            "normals must be a NumPy array, found {}",
            array.get_type().name()?
        )));
    };
    let shape: Vec<usize> = untyped.getattr("shape")?.extract()?;
    if shape.len() != 3 || !(2..=4).contains(&shape[2]) {
        let described = shape
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join("×");
        let hint = if shape.len() == 2 {
            ": a single-channel image is a height or grey map, not a normal map"
        } else {
            ""
        };
        return Err(PyValueError::new_err(format!(
            "normals must be an H×W×3 or H×W×4 array (RGB or RGBA), found shape {described}{hint}"
        )));
    }
    let (height, width, channels) = (shape[0], shape[1], shape[2]);
    let data = if let Ok(a) = array.extract::<PyReadonlyArray3<'_, u8>>() {
        PackedData::U8(copied(&a))
    } else if let Ok(a) = array.extract::<PyReadonlyArray3<'_, u16>>() {
        PackedData::U16(copied(&a))
    } else if let Ok(a) = array.extract::<PyReadonlyArray3<'_, f32>>() {
        PackedData::F32(copied(&a))
    } else if let Ok(a) = array.extract::<PyReadonlyArray3<'_, f64>>() {
        let a = a.as_array();
        PackedData::F32(a.iter().map(|&v| v as f32).collect())
    } else {
        let dtype = untyped.getattr("dtype")?.str()?.to_string();
        return Err(PyTypeError::new_err(format!(
            "normals must be uint8, uint16, float32 or float64, found {dtype} (integers are \
             ambiguous: convert with .astype(numpy.uint8) or .astype(numpy.uint16))"
        )));
    };
    PackedNormals::new(width, height, channels, data, convention)
        .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The texels of `a` in C order, in one copy whatever its layout.
fn copied<T: numpy::Element + Copy>(a: &PyReadonlyArray3<'_, T>) -> Vec<T> {
    // `as_slice` also accepts Fortran-ordered data, whose memory order is not the texels'.
    match a.as_slice() {
        Ok(slice) if a.is_c_contiguous() => slice.to_vec(),
        _ => a.as_array().iter().copied().collect(),
    }
}

/// A grey map (a validity mask, white = valid; a height map) as `H × W`: any real dtype,
/// floats as they are and integers over their full range to `[0, 1]`, as a grey image file is
/// read; an `H × W × C` array uses its first channel. `what` names the argument in errors.
pub fn grey(array: &Bound<'_, PyAny>, what: &str) -> PyResult<ScalarMap> {
    let np = array.py().import("numpy")?;
    let a = np.call_method1("asarray", (array,))?;
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    let scale = match kind.as_str() {
        "u" | "i" => {
            let info = np.call_method1("iinfo", (a.getattr("dtype")?,))?;
            1.0 / info.getattr("max")?.extract::<f64>()?
        }
        "b" | "f" => 1.0,
        _ => {
            return Err(PyTypeError::new_err(format!(
                "{what} must be a real array, found {}",
                a.getattr("dtype")?.str()?
            )))
        }
    };
    let a = if a.getattr("ndim")?.extract::<usize>()? == 3 {
        a.call_method1("take", (0, 2))?
    } else {
        a
    };
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if shape.len() != 2 {
        return Err(PyValueError::new_err(format!(
            "{what} must be an H×W array, found {} dimensions",
            shape.len()
        )));
    }
    let floats = a.call_method1("astype", ("float64",))?;
    let values: numpy::PyReadonlyArray2<'_, f64> = floats.extract()?;
    let data = values
        .as_array()
        .iter()
        .map(|&v| (v * scale) as f32)
        .collect();
    ScalarMap::from_vec(shape[1], shape[0], data).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// `map` as an `H × W` `float32` array, owning the map's buffer.
pub fn scalar_array(py: Python<'_>, map: ScalarMap) -> Bound<'_, PyArray2<f32>> {
    let (w, h) = (map.width(), map.height());
    Array2::from_shape_vec((h, w), map.into_vec())
        .expect("a map's buffer has width × height values")
        .into_pyarray(py)
}

/// Normals (OpenGL frame) as an `H × W × 3` `float32` array of signed components in
/// `convention` (`y` negated for DirectX).
pub fn normal_array<'py>(
    py: Python<'py>,
    normals: &NormalMap,
    convention: Convention,
) -> Bound<'py, PyArray3<f32>> {
    let (w, h) = (normals.width(), normals.height());
    let y_sign = convention.y_sign();
    let mut data = Vec::with_capacity(w * h * 3);
    for ((x, y), z) in normals.x().iter().zip(normals.y()).zip(normals.z()) {
        data.extend([*x, y * y_sign, *z]);
    }
    Array3::from_shape_vec((h, w, 3), data)
        .expect("three components per texel")
        .into_pyarray(py)
}
