//! The `Settings` class: the schema's settings ([`aomap_pipeline::Settings::specs`]) as
//! attributes and keyword arguments, with the schema's defaults, checks and sentences, and the
//! TOML presets of the command line.
//!
//! A keyword is a setting's last key part (`gamma` for `post.gamma`, `bits` for
//! `output.bits`); the full dotted key works too where a name is given as text.

use std::path::PathBuf;

use aomap_pipeline::files::{write_all_or_none, PendingFile};
use aomap_pipeline::{Settings, Spec, Value};
use pyo3::exceptions::{PyAttributeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};

use crate::errors::pipeline_error;

/// The spec a keyword names: a setting's last key part or its full key.
pub fn spec_named(name: &str) -> Option<&'static Spec> {
    Settings::specs().find(|s| s.leaf() == name || s.key == name)
}

/// `value` as the [`Value`] of `spec`: switches, whole numbers and reals as they are; text
/// through the setting's own parser (so `"inf"` is an unlimited radius, as on the command line).
fn to_value(spec: &Spec, value: &Bound<'_, PyAny>) -> PyResult<Value> {
    if value.is_instance_of::<PyBool>() {
        return Ok(Value::Bool(value.extract()?));
    }
    if value.is_instance_of::<PyInt>() {
        return match value.extract::<i64>() {
            Ok(v) => Ok(Value::Int(v)),
            Err(_) => Err(PyValueError::new_err(format!(
                "invalid {} = {value}: too large",
                spec.name()
            ))),
        };
    }
    if value.is_instance_of::<PyFloat>() {
        return Ok(Value::Float(value.extract()?));
    }
    if value.is_instance_of::<PyString>() {
        let text: String = value.extract()?;
        return spec
            .parse(&text)
            .map_err(|e| PyValueError::new_err(format!("invalid {}: {e}", spec.name())));
    }
    // NumPy scalars and other numbers.
    if let Ok(v) = value.extract::<f64>() {
        return Ok(Value::Float(v));
    }
    Err(PyTypeError::new_err(format!(
        "invalid {}: expected a number, a bool or a string, found {}",
        spec.name(),
        value.get_type().name()?
    )))
}

/// A [`Value`] as a Python object.
pub fn to_python<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Float(v) => PyFloat::new(py, *v).into_any(),
        Value::Int(v) => v.into_pyobject(py)?.into_any(),
        Value::Bool(v) => PyBool::new(py, *v).to_owned().into_any(),
        Value::Text(v) => PyString::new(py, v).into_any(),
    })
}

/// Sets each keyword of `kwargs` on `settings` ([`Spec::set`]: type and range checked), then
/// validates the whole (`white` above `black`...). Errors are `ValueError`s with the sentence
/// the command line prints.
pub fn apply(settings: &mut Settings, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
    if let Some(kwargs) = kwargs {
        for (key, value) in kwargs.iter() {
            let key: String = key.extract()?;
            set_one(settings, &key, &value)?;
        }
    }
    settings.validate().map_err(pipeline_error)
}

fn set_one(settings: &mut Settings, key: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
    let spec =
        spec_named(key).ok_or_else(|| PyValueError::new_err(format!("unknown setting '{key}'")))?;
    let value = to_value(spec, value)?;
    spec.set(settings, &value).map_err(PyValueError::new_err)
}

/// The settings of a bake: every setting of the schema, as attributes.
///
/// `Settings(**keywords)` starts from the defaults; `Settings.load(path)` and
/// `Settings.from_toml(text)` read the presets `aomap preset` writes and `aomap --preset` reads.
#[pyclass(name = "Settings", module = "aomap", eq, from_py_object)]
#[derive(Clone, PartialEq)]
pub struct PySettings {
    pub inner: Settings,
}

#[pymethods]
impl PySettings {
    #[new]
    #[pyo3(signature = (**kwargs))]
    fn new(kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = Settings::default();
        apply(&mut inner, kwargs)?;
        Ok(PySettings { inner })
    }

    /// The settings of a TOML preset's text (missing keys keep their defaults).
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Settings::from_toml(text)
            .map(|inner| PySettings { inner })
            .map_err(pipeline_error)
    }

    /// The settings of the TOML preset file at `path`.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        if !path.exists() {
            return Err(pyo3::exceptions::PyFileNotFoundError::new_err(format!(
                "{}: no such file",
                path.display()
            )));
        }
        Settings::from_toml_file(&path)
            .map(|inner| PySettings { inner })
            .map_err(pipeline_error)
    }

    /// Every setting as a complete TOML preset.
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Writes the preset to `path` (atomically; an existing file only with `overwrite`).
    #[pyo3(signature = (path, overwrite = false))]
    fn save(&self, path: PathBuf, overwrite: bool) -> PyResult<()> {
        write_all_or_none(&[PendingFile {
            path,
            bytes: self.inner.to_toml().into_bytes(),
            replace: overwrite,
        }])
        .map_err(|e| crate::errors::io_error(&e))
    }

    /// A copy with the given keywords changed.
    #[pyo3(signature = (**kwargs))]
    fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut inner = self.inner.clone();
        apply(&mut inner, kwargs)?;
        Ok(PySettings { inner })
    }

    /// Every setting by keyword.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let dict = PyDict::new(py);
        for spec in Settings::specs() {
            dict.set_item(spec.leaf(), to_python(py, &spec.get(&self.inner))?)?;
        }
        Ok(dict)
    }

    fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        match spec_named(name) {
            Some(spec) => to_python(py, &spec.get(&self.inner)),
            None => Err(PyAttributeError::new_err(format!(
                "Settings has no setting '{name}'"
            ))),
        }
    }

    fn __setattr__(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut next = self.inner.clone();
        set_one(&mut next, name, value)?;
        next.validate().map_err(pipeline_error)?;
        self.inner = next;
        Ok(())
    }

    fn __dir__(&self) -> Vec<&'static str> {
        let mut names: Vec<&'static str> = Settings::specs().map(|s| s.leaf()).collect();
        names.extend(["from_toml", "load", "to_toml", "save", "replace", "to_dict"]);
        names
    }

    fn __repr__(&self) -> String {
        let changed: Vec<String> = Settings::specs()
            .filter(|s| s.get(&self.inner) != s.default_value())
            .map(|s| match s.get(&self.inner) {
                Value::Text(t) => format!("{}={t:?}", s.leaf()),
                Value::Bool(b) => format!("{}={}", s.leaf(), if b { "True" } else { "False" }),
                Value::Float(v) if v.is_infinite() => format!("{}=float('inf')", s.leaf()),
                Value::Float(v) => format!("{}={v:?}", s.leaf()),
                v => format!("{}={v}", s.leaf()),
            })
            .collect();
        format!("aomap.Settings({})", changed.join(", "))
    }
}

/// The schema: one dict per setting, in the order `aomap preset` lists them, with its keyword
/// (`name`), TOML key (`key`), kind, default, choices, help, range and the methods that read it.
#[pyfunction]
pub fn specs(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let list = PyList::empty(py);
    for spec in Settings::specs() {
        let d = PyDict::new(py);
        d.set_item("name", spec.leaf())?;
        d.set_item("key", spec.key)?;
        d.set_item("flag", format!("--{}", spec.flag()))?;
        d.set_item("kind", kind_name(spec.kind))?;
        d.set_item("default", to_python(py, &spec.default_value())?)?;
        d.set_item("choices", spec.choices())?;
        d.set_item("help", spec.meta.help)?;
        d.set_item("details", spec.meta.details)?;
        d.set_item("range", spec.meta.check.describe())?;
        d.set_item(
            "methods",
            spec.meta
                .uses
                .methods()
                .iter()
                .map(|m| m.name())
                .collect::<Vec<_>>(),
        )?;
        d.set_item("group", spec.meta.group.heading())?;
        list.append(d)?;
    }
    Ok(list)
}

fn kind_name(kind: aomap_pipeline::settings::Kind) -> &'static str {
    use aomap_pipeline::settings::Kind;
    match kind {
        Kind::Float => "float",
        Kind::Int => "int",
        Kind::Bool => "bool",
        Kind::Choice => "choice",
        Kind::Text => "text",
    }
}
