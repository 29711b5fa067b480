//! Python values to the engine's inputs: experiments (path, TOML text or dict), poses, joints,
//! points and targets. Numbers come in as numpy array-likes (`np.asarray(obj, dtype=float64)`
//! semantics: lists, tuples, arrays of any dtype that casts), their shape checked and named.

use std::path::{Path, PathBuf};

use losloc::experiment::{ExperimentSpec, SpecError};
use losloc::sensing::Targets;
use numpy::ndarray::{ArrayViewD, Axis};
use numpy::{
    AllowTypeChange, PyArrayDescrMethods, PyArrayLikeDyn, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

/// A `ValueError` with `message`.
pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// An experiment and the origin its errors name.
pub struct Loaded {
    pub spec: ExperimentSpec,
    pub origin: String,
}

/// `None` (the embedded default), a path, TOML text, or a dict with the TOML's structure.
///
/// An `os.PathLike` (`pathlib.Path`) is always a path. A `str` naming an existing file is a path;
/// any other `str` with a newline, or not ending in `.toml`, is TOML text, and one ending in
/// `.toml` is a missing file (`FileNotFoundError`). So `runs/eta=0.02.toml` is a path, whether it
/// exists (read) or not (`FileNotFoundError`), and `name = "x"` is TOML text.
pub fn experiment(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Loaded> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Loaded {
            spec: ExperimentSpec::default_experiment(),
            origin: losloc::experiment::spec::EMBEDDED_DEFAULT_ORIGIN.to_string(),
        });
    };
    if let Ok(d) = obj.cast::<PyDict>() {
        let origin = "<dict>".to_string();
        let spec = experiment_of_dict(d, &origin)?;
        return Ok(Loaded { spec, origin });
    }
    if let Ok(s) = obj.cast::<PyString>() {
        let text = s.to_cow()?;
        let named_file = !text.contains('\n') && Path::new(text.as_ref()).exists();
        if !named_file && (text.contains('\n') || !text.ends_with(".toml")) {
            let origin = "<string>".to_string();
            let spec = ExperimentSpec::from_toml_str(&text, &origin)
                .map_err(|e| value_error(e.to_string()))?;
            return Ok(Loaded { spec, origin });
        }
        return experiment_file(Path::new(text.as_ref()));
    }
    // Any other os.PathLike (pyo3 reads it through os.fspath).
    let path: PathBuf = obj.extract().map_err(|_| {
        value_error(format!(
            "experiment: expected a path, TOML text or a dict, got {}",
            type_name(obj)
        ))
    })?;
    experiment_file(&path)
}

/// The experiment file at `path`: an `OSError` of the operating system's kind
/// (`FileNotFoundError`, `PermissionError`, `IsADirectoryError`, ...) naming it when it cannot be
/// read, a `ValueError` with the CLI's message when it is not a valid experiment.
fn experiment_file(path: &Path) -> PyResult<Loaded> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| os_error(&e, "experiment", path))?;
    let spec =
        ExperimentSpec::from_toml_str(&text, &origin).map_err(|e| value_error(e.to_string()))?;
    Ok(Loaded { spec, origin })
}

/// `OSError(errno, "what: message", path)`, which Python turns into the errno's subclass
/// (`FileNotFoundError` for ENOENT) with `filename` set.
pub fn os_error(e: &std::io::Error, what: &str, path: &Path) -> PyErr {
    let message = format!("{what}: {}", plain_io_message(e));
    let filename = path.display().to_string();
    match e.raw_os_error() {
        Some(errno) => PyOSError::new_err((errno, message, filename)),
        None => PyErr::from(std::io::Error::new(
            e.kind(),
            format!("{filename}: {message}"),
        )),
    }
}

/// The operating system's message without Rust's ` (os error N)` suffix.
fn plain_io_message(e: &std::io::Error) -> String {
    let text = e.to_string();
    match text.rfind(" (os error ") {
        Some(i) => text[..i].to_string(),
        None => text,
    }
}

/// The experiment of a dict with the TOML's structure, read and validated as a file named
/// `origin` is: the same rules and messages, except that a value of the wrong type is reported by
/// its key path and the Python value given (`<dict>: actuation.eta: expected a number, got
/// 'abc'`), not by a line of TOML the caller never wrote.
pub fn experiment_of_dict(d: &Bound<'_, PyDict>, origin: &str) -> PyResult<ExperimentSpec> {
    let value = toml_value(d.as_any(), "")?;
    let text = toml::to_string(&value)
        .map_err(|e| value_error(format!("{origin}: cannot be written as TOML: {e}")))?;
    ExperimentSpec::from_toml_str(&text, origin).map_err(|e| dict_error(d, e))
}

/// A spec error of a dict's experiment, by key path (no TOML line or column).
fn dict_error(d: &Bound<'_, PyDict>, e: SpecError) -> PyErr {
    match e {
        SpecError::Type {
            origin,
            path,
            message,
            ..
        } => {
            let given = lookup(d.as_any(), &path)
                .and_then(|v| v.repr().ok())
                .map(|r| r.to_string());
            let at = if path.is_empty() {
                "(top level)"
            } else {
                &path
            };
            value_error(format!(
                "{origin}: {at}: {}",
                plain_type_message(&message, given)
            ))
        }
        SpecError::Syntax {
            origin, message, ..
        } => value_error(format!("{origin}: not an experiment: {message}")),
        e => value_error(e.to_string()),
    }
}

/// Serde's `invalid type: string "abc", expected f64` as `expected a number, got 'abc'` (with
/// `given`, the Python repr of the value, where it was found); other messages as they are.
fn plain_type_message(message: &str, given: Option<String>) -> String {
    let rest = message
        .strip_prefix("invalid type: ")
        .or_else(|| message.strip_prefix("invalid value: "));
    let Some((serde_given, expected)) = rest.and_then(|r| r.rsplit_once(", expected ")) else {
        return message.to_string();
    };
    let expected = match expected {
        "f64" | "f32" => "a number",
        "i8" | "i16" | "i32" | "i64" | "isize" => "an integer",
        "u8" | "u16" | "u32" | "u64" | "usize" => "a non-negative integer",
        "a sequence" => "a list",
        other => other,
    };
    format!(
        "expected {expected}, got {}",
        given.unwrap_or_else(|| serde_given.to_string())
    )
}

/// The value at a serde key path (`poses.cases[3].start`) of `root`, if there is one.
fn lookup<'py>(root: &Bound<'py, PyAny>, path: &str) -> Option<Bound<'py, PyAny>> {
    let mut at = root.clone();
    for segment in path.split('.').filter(|s| !s.is_empty()) {
        let (key, indices) = match segment.find('[') {
            Some(i) => (&segment[..i], &segment[i..]),
            None => (segment, ""),
        };
        if !key.is_empty() {
            at = at.cast::<PyDict>().ok()?.get_item(key).ok()??;
        }
        for index in indices.split(['[', ']']).filter(|s| !s.is_empty()) {
            let i: usize = index.parse().ok()?;
            at = at.get_item(i).ok()?;
        }
    }
    Some(at)
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `path`, or `experiment` for the top level.
fn at(path: &str) -> String {
    if path.is_empty() {
        "experiment".to_string()
    } else {
        path.to_string()
    }
}

/// A Python value as TOML (dicts, lists, tuples, str, bool, int, float; numpy arrays and scalars
/// by their dtype); `path` names the key in errors.
fn toml_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<toml::Value> {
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
        return integer(obj, path).map(toml::Value::Integer);
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for (i, v) in obj.try_iter()?.enumerate() {
            out.push(toml_value(&v?, &format!("{path}[{i}]"))?);
        }
        return Ok(toml::Value::Array(out));
    }
    if let Some(value) = numpy_value(obj, path)? {
        return Ok(value);
    }
    Err(value_error(format!(
        "{}: {} is not a TOML value (use dict, list, str, bool, int or float)",
        at(path),
        type_name(obj)
    )))
}

fn integer(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<i64> {
    obj.extract().map_err(|_| {
        value_error(format!(
            "{} = {obj}: out of the range of a TOML integer",
            at(path)
        ))
    })
}

/// A numpy array or scalar (or anything with `__array__`) as TOML by its dtype: booleans,
/// integers, floats, nested as the array's axes. `None` for other objects.
fn numpy_value(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Option<toml::Value>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let is_array = obj.cast::<PyUntypedArray>().is_ok()
        || obj.is_instance(&np.getattr("generic")?)?
        || obj.hasattr("__array__")?;
    if !is_array {
        return Ok(None);
    }
    let untyped = np.call_method1("asarray", (obj,))?;
    let untyped = untyped.cast::<PyUntypedArray>()?;
    let kind = untyped.dtype().kind();
    let value = match kind {
        b'b' => {
            let a = untyped.extract::<PyArrayLikeDyn<bool, AllowTypeChange>>()?;
            nest(a.as_array(), &|v: &bool| Ok(toml::Value::Boolean(*v)))?
        }
        b'i' => {
            let a = untyped.extract::<PyArrayLikeDyn<i64, AllowTypeChange>>()?;
            nest(a.as_array(), &|v: &i64| Ok(toml::Value::Integer(*v)))?
        }
        b'u' => {
            let a = untyped.extract::<PyArrayLikeDyn<u64, AllowTypeChange>>()?;
            nest(a.as_array(), &|v: &u64| {
                i64::try_from(*v).map(toml::Value::Integer).map_err(|_| {
                    value_error(format!(
                        "{} = {v}: out of the range of a TOML integer",
                        at(path)
                    ))
                })
            })?
        }
        b'f' => {
            let a = untyped.extract::<PyArrayLikeDyn<f64, AllowTypeChange>>()?;
            nest(a.as_array(), &|v: &f64| Ok(toml::Value::Float(*v)))?
        }
        _ => {
            return Err(value_error(format!(
                "{}: an array of dtype {} is not a TOML value (use numbers or booleans)",
                at(path),
                untyped.dtype()
            )))
        }
    };
    Ok(Some(value))
}

/// The array's elements as nested TOML arrays (a 0-d array: its element).
fn nest<T>(
    a: ArrayViewD<'_, T>,
    element: &dyn Fn(&T) -> PyResult<toml::Value>,
) -> PyResult<toml::Value> {
    if a.ndim() == 0 {
        let v = a
            .iter()
            .next()
            .ok_or_else(|| value_error("an empty 0-d array"))?;
        return element(v);
    }
    a.axis_iter(Axis(0))
        .map(|sub| nest(sub, element))
        .collect::<PyResult<Vec<_>>>()
        .map(toml::Value::Array)
}

/// `(6,)`, `(4, 2)`, `()`: a shape as numpy writes it.
fn shape_text(shape: &[usize]) -> String {
    dims_text(shape.iter().map(|n| n.to_string()).collect())
}

/// `(N, 2)`: an expected shape, `N` for any length.
fn expected_shape_text(shape: &[Option<usize>]) -> String {
    dims_text(
        shape
            .iter()
            .map(|d| d.map_or("N".to_string(), |n| n.to_string()))
            .collect(),
    )
}

fn dims_text(dims: Vec<String>) -> String {
    match dims.as_slice() {
        [n] => format!("({n},)"),
        d => format!("({})", d.join(", ")),
    }
}

/// Float64 numbers of `shape` (`None` in it: any length) from an array-like, read as
/// `np.asarray(obj, dtype=float64)` does; errors name the argument `name`, what it is (`what`)
/// and the shape received. Returns the shape and the elements in C order.
fn numbers(
    name: &str,
    obj: &Bound<'_, PyAny>,
    shape: &[Option<usize>],
    what: &str,
) -> PyResult<(Vec<usize>, Vec<f64>)> {
    let expected = expected_shape_text(shape);
    if obj.is_instance_of::<PyString>() || obj.is_instance_of::<PyBytes>() {
        return Err(value_error(format!(
            "{name}: expected {what}, shape {expected}, got a string"
        )));
    }
    let a = obj
        .extract::<PyArrayLikeDyn<f64, AllowTypeChange>>()
        .map_err(|e| {
            value_error(format!(
                "{name}: expected {what}, shape {expected}: {}",
                e.value(obj.py())
            ))
        })?;
    let got = a.shape().to_vec();
    let fits = got.len() == shape.len()
        && got
            .iter()
            .zip(shape)
            .all(|(g, s)| s.is_none_or(|s| s == *g));
    if !fits {
        return Err(value_error(format!(
            "{name}: expected {what}, shape {expected}, got shape {}",
            shape_text(&got)
        )));
    }
    Ok((got, a.as_array().iter().copied().collect()))
}

/// `values`, or a `ValueError` naming `name` and the first value that is not finite.
pub fn finite<T: AsRef<[f64]>>(name: &str, values: T) -> PyResult<T> {
    match values.as_ref().iter().find(|x| !x.is_finite()) {
        Some(bad) => Err(value_error(format!("{name}: {bad} is not finite"))),
        None => Ok(values),
    }
}

/// A column of numbers (shape `(N,)`) from an array-like; `what` says what they are.
pub fn column(name: &str, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let (_, v) = numbers(name, obj, &[None], what)?;
    Ok(v)
}

/// Six numbers (shape `(6,)`) from an array-like; `what` says what they are.
pub fn six(name: &str, obj: &Bound<'_, PyAny>, what: &str) -> PyResult<[f64; 6]> {
    let (_, v) = numbers(name, obj, &[Some(6)], what)?;
    v.as_slice()
        .try_into()
        .map_err(|_| value_error(format!("{name}: expected 6 numbers")))
}

/// A pose x, y, z (mm), gamma, beta, alpha (deg): six finite numbers, shape `(6,)`.
pub fn pose(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<[f64; 6]> {
    finite(
        name,
        six(name, obj, "6 numbers x, y, z, gamma, beta, alpha (mm, deg)")?,
    )
}

/// Points `(x, z)` in mm: finite numbers of shape `(N, 2)`.
pub fn points(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<[f64; 2]>> {
    let (_, v) = numbers(name, obj, &[None, Some(2)], "(x, z) points in mm")?;
    let v = finite(name, v)?;
    Ok(v.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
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
