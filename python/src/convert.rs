//! Python values to the engine's inputs: experiments (path, TOML text or dict), poses, targets.

use std::path::PathBuf;

use losloc::experiment::ExperimentSpec;
use losloc::sensing::Targets;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// An experiment and the origin its errors name.
pub struct Loaded {
    pub spec: ExperimentSpec,
    pub origin: String,
}

/// `None` (the embedded default), a path (`str` without `=` or newline, or `os.PathLike`), TOML
/// text, or a dict with the TOML's structure.
pub fn experiment(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Loaded> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Loaded {
            spec: ExperimentSpec::default_experiment(),
            origin: losloc::experiment::spec::EMBEDDED_DEFAULT_ORIGIN.to_string(),
        });
    };
    let spec_error = |e: losloc::experiment::SpecError| value_error(e.to_string());
    if let Ok(d) = obj.cast::<PyDict>() {
        let origin = "<dict>".to_string();
        let spec = experiment_of_dict(d, &origin)?;
        return Ok(Loaded { spec, origin });
    }
    if let Ok(text) = obj.extract::<String>() {
        if text.contains('\n') || text.contains('=') {
            let origin = "<string>".to_string();
            let spec = ExperimentSpec::from_toml_str(&text, &origin).map_err(spec_error)?;
            return Ok(Loaded { spec, origin });
        }
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        value_error(format!(
            "experiment: expected a path, TOML text or a dict, got {}",
            type_name(obj)
        ))
    })?;
    let spec = ExperimentSpec::from_file(&path).map_err(spec_error)?;
    Ok(Loaded {
        spec,
        origin: path.display().to_string(),
    })
}

/// The experiment of a dict with the TOML's structure, read and validated as a file named
/// `origin` is (the same messages, naming `origin` and the key path).
pub fn experiment_of_dict(d: &Bound<'_, PyDict>, origin: &str) -> PyResult<ExperimentSpec> {
    let value = toml_value(d.as_any(), "")?;
    let text = toml::to_string(&value)
        .map_err(|e| value_error(format!("{origin}: cannot be written as TOML: {e}")))?;
    ExperimentSpec::from_toml_str(&text, origin).map_err(|e| value_error(e.to_string()))
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A Python value as TOML (dicts, lists, tuples, str, bool, int, float; numpy scalars through
/// `float`/`int`); `path` names the key in errors.
fn toml_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
    let at = |p: &str| {
        if p.is_empty() {
            "experiment".to_string()
        } else {
            p.to_string()
        }
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut table = toml::map::Map::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                value_error(format!(
                    "{}: keys must be strings, got {}",
                    at(path),
                    type_name(&k)
                ))
            })?;
            let sub = if path.is_empty() {
                key.clone()
            } else {
                format!("{path}.{key}")
            };
            if v.is_none() {
                continue;
            }
            table.insert(key, toml_value(&v, &sub)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        let v: i64 = obj.extract().map_err(|_| {
            value_error(format!(
                "{} = {obj}: out of the range of a TOML integer",
                at(path)
            ))
        })?;
        return Ok(toml::Value::Integer(v));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() || obj.hasattr("tolist")? {
        let items = if obj.hasattr("tolist")? {
            obj.call_method0("tolist")?
        } else {
            obj.clone()
        };
        if !(items.is_instance_of::<PyList>() || items.is_instance_of::<PyTuple>()) {
            return toml_value(&items, path);
        }
        let mut out = Vec::new();
        for (i, v) in items.try_iter()?.enumerate() {
            out.push(toml_value(&v?, &format!("{path}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    Err(value_error(format!(
        "{}: {} is not a TOML value (use dict, list, str, bool, int or float)",
        at(path),
        type_name(obj)
    )))
}

/// Six finite numbers x, y, z (mm), gamma, beta, alpha (deg), from any sequence or array.
pub fn pose(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 6]> {
    let v = numbers(name, obj)?;
    let p: [f64; 6] = v.as_slice().try_into().map_err(|_| {
        value_error(format!(
            "{name}: expected 6 numbers x,y,z,gamma,beta,alpha (mm, deg), got {}",
            v.len()
        ))
    })?;
    if let Some(bad) = p.iter().find(|x| !x.is_finite()) {
        return Err(value_error(format!("{name}: {bad} is not finite")));
    }
    Ok(p)
}

/// A flat list of numbers from a sequence or array.
pub fn numbers(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let items = if obj.hasattr("tolist")? {
        obj.call_method0("tolist")?
    } else {
        obj.clone()
    };
    if items.is_instance_of::<PyString>() {
        return Err(value_error(format!(
            "{name}: expected numbers, got a string"
        )));
    }
    items
        .extract::<Vec<f64>>()
        .map_err(|_| value_error(format!("{name}: expected a sequence of numbers")))
}

/// Points `(x, z)` in mm from an `(N, 2)` array or sequence of pairs.
pub fn points(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    let items = if obj.hasattr("tolist")? {
        obj.call_method0("tolist")?
    } else {
        obj.clone()
    };
    items
        .extract::<Vec<[f64; 2]>>()
        .map_err(|_| value_error(format!("{name}: expected (x, z) pairs in mm, shape (N, 2)")))
}

/// Targets: `None` (the paper's), a pattern (`square:H`, `ring:N:R`, `list:...`) or points.
pub fn targets(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<(Targets, Option<String>)>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(pattern) = obj.extract::<String>() {
        let t = Targets::parse(&pattern).map_err(|e| value_error(format!("targets: {e}")))?;
        return Ok(Some((t, Some(pattern))));
    }
    let pts = points("targets", obj)?;
    let t = Targets::new(&pts).map_err(|e| value_error(format!("targets: {e}")))?;
    Ok(Some((t, None)))
}
