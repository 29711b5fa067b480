//! `calibrate`: the as-built values fitted to readings (`losloc calibrate`), from a readings
//! file, a `Campaign` or a dict of the file's columns; the report as an object.

use std::path::PathBuf;

use losloc::calibration::readings::{
    self, RayReading, ReadingsError, REQUIRED_COLUMNS, SIGMA_COLUMN,
};
use losloc::calibration::{self as cal, CalibrationError, FittedParameter};
use losloc::experiment::calibration::{self as setup, SetupError};
use numpy::PyArray1;
use pyo3::exceptions::PyArithmeticError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::campaign::Campaign;
use crate::convert::{self, os_error, value_error, Loaded};
use crate::pyserde;

/// Readings with what their errors name: a file's lines, or rows (from 0) of a dict or campaign.
struct Rows {
    rows: Vec<(usize, RayReading)>,
    origin: String,
    lines: bool,
}

/// A path (`str` or `os.PathLike`) to a readings file, a `Campaign`, or a dict of columns.
fn rows_of(obj: &Bound<'_, PyAny>) -> PyResult<Rows> {
    if let Ok(c) = obj.cast::<Campaign>() {
        let rows = c.get().rows().iter().copied().enumerate().collect();
        return Ok(Rows {
            rows,
            origin: "<campaign>".into(),
            lines: false,
        });
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return rows_of_dict(d);
    }
    let path: PathBuf = obj.extract().map_err(|_| {
        value_error(format!(
            "readings: expected a path to a readings file, a Campaign or a dict of columns, got {}",
            obj.get_type()
                .name()
                .map_or_else(|_| "?".into(), |n| n.to_string())
        ))
    })?;
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(&path).map_err(|e| os_error(&e, "readings", &path))?;
    let rows =
        readings::parse_with_lines(&text).map_err(|e| value_error(format!("{origin}: {e}")))?;
    Ok(Rows {
        rows,
        origin,
        lines: true,
    })
}

/// Every column's name: the required ones in the file's order, then `sigma_mm`.
fn column_names() -> impl Iterator<Item = &'static str> {
    REQUIRED_COLUMNS.into_iter().chain([SIGMA_COLUMN])
}

/// The columns of a dict, by their place in [`column_names`], all of one length.
fn columns_of_dict(d: &Bound<'_, PyDict>, origin: &str) -> PyResult<[Option<Vec<f64>>; 12]> {
    let mut cols: [Option<Vec<f64>>; 12] = Default::default();
    let mut first: Option<(String, usize)> = None;
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| value_error(format!("{origin}: column names are strings, got {k}")))?;
        let Some(at) = column_names().position(|c| c == key) else {
            let known: Vec<&str> = column_names().collect();
            return Err(value_error(format!(
                "{origin}: unknown column `{key}` (known: {})",
                known.join(", ")
            )));
        };
        if v.is_none() {
            continue;
        }
        let what = "one number per reading";
        let values = convert::column(&format!("{origin}: column `{key}`"), &v, what)?;
        match &first {
            Some((name, n)) if *n != values.len() => {
                return Err(value_error(format!(
                    "{origin}: column `{key}` has {} values, column `{name}` has {n}",
                    values.len()
                )))
            }
            Some(_) => {}
            None => first = Some((key, values.len())),
        }
        cols[at] = Some(values);
    }
    if let Some(k) = cols[..11].iter().position(Option::is_none) {
        return Err(value_error(format!(
            "{origin}: no column `{}` (the readings' columns: {}, and optionally {SIGMA_COLUMN})",
            REQUIRED_COLUMNS[k],
            REQUIRED_COLUMNS.join(", ")
        )));
    }
    Ok(cols)
}

/// Row `i` of the columns, each value checked (finite; `pose` an integer >= 0; `sigma_mm` > 0).
fn row_of(cols: &[Option<Vec<f64>>; 12], i: usize, origin: &str) -> PyResult<RayReading> {
    let at = |k: usize| cols[k].as_ref().map(|c| c[i]);
    let mut v = [0.0; 12];
    for (k, name) in column_names().enumerate() {
        let Some(x) = at(k) else { continue };
        if !x.is_finite() {
            return Err(value_error(format!(
                "{origin}: row {i}, column `{name}`: {x} is not a finite number"
            )));
        }
        v[k] = x;
    }
    let pose = v[0];
    if !(pose >= 0.0 && pose.fract() == 0.0 && pose < 2f64.powi(53)) {
        return Err(value_error(format!(
            "{origin}: row {i}, column `pose`: {pose} is not an integer >= 0"
        )));
    }
    let sigma_mm = at(11);
    if let Some(s) = sigma_mm.filter(|s| *s <= 0.0) {
        return Err(value_error(format!(
            "{origin}: row {i}, column `{SIGMA_COLUMN}`: {s} is not > 0"
        )));
    }
    Ok(RayReading {
        pose: pose as u64,
        q_mm: std::array::from_fn(|j| v[j + 1]),
        steering_rad: [v[7], v[8]],
        xz_mm: [v[9], v[10]],
        sigma_mm,
    })
}

/// The readings of a dict of the file's columns (rows numbered from 0).
fn rows_of_dict(d: &Bound<'_, PyDict>) -> PyResult<Rows> {
    let origin = "<dict>".to_string();
    let cols = columns_of_dict(d, &origin)?;
    let n = cols[0].as_ref().map_or(0, Vec::len);
    if n == 0 {
        return Err(value_error(format!(
            "{origin}: no readings (the columns are empty)"
        )));
    }
    let rows = (0..n)
        .map(|i| row_of(&cols, i, &origin).map(|r| (i, r)))
        .collect::<PyResult<Vec<_>>>()?;
    readings::check_poses(&rows).map_err(|e| rows_error(&origin, &e))?;
    Ok(Rows {
        rows,
        origin,
        lines: false,
    })
}

/// A readings error of rows that come from no file, by row (from 0), not by line.
fn rows_error(origin: &str, e: &ReadingsError) -> PyErr {
    match e {
        ReadingsError::PoseJointsDisagree {
            line,
            column,
            pose,
            value,
            first,
            first_line,
        } => value_error(format!(
            "{origin}: row {line}, column `{column}`: pose {pose} has {value} here but {first} on \
             row {first_line} (the rows of a pose share its joints)"
        )),
        e => value_error(format!("{origin}: {e}")),
    }
}

/// A calibration's error as Python's, worded as the CLI words it (`FILE: line 4, column `q2`:
/// ...`) but by row for rows of no file, and by keyword (`holdout=9: ...`).
fn calibration_error(rows: &Rows, e: CalibrationError) -> PyErr {
    let origin = &rows.origin;
    match e {
        CalibrationError::JointLimit {
            line,
            column,
            error,
        } if !rows.lines => {
            value_error(format!("{origin}: row {line}, column `{column}`: {error}"))
        }
        CalibrationError::Holdout { holdout, poses } => value_error(format!(
            "holdout={holdout}: the readings have {poses} poses; at least one must stay in the fit"
        )),
        e @ CalibrationError::Fit(_) => PyArithmeticError::new_err(format!("{origin}: {e}")),
        e => value_error(format!("{origin}: {e}")),
    }
}

/// One fitted parameter (in the experiment file's units, `unit`): its key `name`
/// (`machine.joint_offset_um[0]`), its `group`, the `start` (the experiment's value) and the
/// fitted `value`, whether the readings determine it alone (`identified`), its `std_error`
/// (`None` when not identified alone) and its prior's sigma (`prior_sigma`, the experiment's
/// tolerance, or `None`).
#[pyclass(module = "losloc", frozen, get_all, eq)]
#[derive(Clone, PartialEq)]
pub struct Parameter {
    name: String,
    group: String,
    unit: String,
    start: f64,
    value: f64,
    identified: bool,
    std_error: Option<f64>,
    prior_sigma: Option<f64>,
}

impl From<&FittedParameter> for Parameter {
    fn from(p: &FittedParameter) -> Parameter {
        Parameter {
            name: p.name.clone(),
            group: p.group.to_string(),
            unit: p.unit.to_string(),
            start: p.start,
            value: p.value,
            identified: p.identified,
            std_error: p.std_error,
            prior_sigma: p.prior_sigma,
        }
    }
}

#[pymethods]
impl Parameter {
    fn __repr__(&self) -> String {
        format!(
            "Parameter(name={:?}, group={:?}, value={:?} {}, identified={})",
            self.name,
            self.group,
            self.value,
            self.unit,
            if self.identified { "True" } else { "False" }
        )
    }
}

/// A calibration's report (made by `calibrate()`), the content of `losloc calibrate`'s JSON:
/// `to_dict()` is the dict `json.loads` gives of it, `to_json()` its text, `toml()` the fitted
/// groups as an experiment fragment (`losloc calibrate --toml`).
#[pyclass(module = "losloc", frozen)]
pub struct Calibration {
    report: cal::Calibration,
    origin: String,
}

#[pymethods]
impl Calibration {
    /// The groups fitted.
    #[getter]
    fn groups(&self) -> Vec<&'static str> {
        self.report.groups.clone()
    }
    /// Poses in the fit.
    #[getter]
    fn poses(&self) -> usize {
        self.report.poses
    }
    /// Reading coordinates in the fit (two per ray).
    #[getter]
    fn readings(&self) -> usize {
        self.report.readings
    }
    /// Where the readings' sigma came from.
    #[getter]
    fn sigma(&self) -> &str {
        &self.report.sigma
    }
    /// Levenberg-Marquardt iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.report.iterations
    }
    /// Why the fit stopped.
    #[getter]
    fn termination(&self) -> &'static str {
        self.report.termination
    }
    /// The cost (whitened squares, prior included) at the start and at the solution.
    #[getter]
    fn cost(&self) -> (f64, f64) {
        (self.report.cost[0], self.report.cost[1])
    }
    /// The number of fitted parameters.
    #[getter]
    fn parameter_count(&self) -> usize {
        self.report.parameter_count
    }
    /// The rank of the column-scaled data Jacobian at the solution.
    #[getter]
    fn rank(&self) -> usize {
        self.report.rank
    }
    /// The rank at the start values.
    #[getter]
    fn rank_at_start(&self) -> usize {
        self.report.rank_at_start
    }
    /// Singular values below this times the largest do not count in the rank.
    #[getter]
    fn rank_threshold(&self) -> f64 {
        self.report.rank_threshold
    }
    /// The singular values over the largest, largest first (`float64` array).
    #[getter]
    fn relative_singular_values<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.report.relative_singular_values.clone())
    }
    /// The directions the readings do not determine: dicts of `relative_singular_value` and
    /// `weights` (a list of `{"parameter", "weight"}`, largest first).
    #[getter]
    fn unidentifiable<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pyserde::to_py(py, &self.report.unidentifiable)
    }
    /// Every fitted parameter (`Parameter`), in the order of the parameter vector.
    #[getter]
    fn parameters(&self) -> Vec<Parameter> {
        self.report.parameters.iter().map(Parameter::from).collect()
    }
    /// Correlations above 0.9 between identified parameters: dicts of `a`, `b` and `rho`.
    #[getter]
    fn correlations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pyserde::to_py(py, &self.report.correlations)
    }
    /// The data's whitened sum of squares at the solution.
    #[getter]
    fn chi_square(&self) -> f64 {
        self.report.chi_square
    }
    /// Its degrees of freedom: readings minus rank.
    #[getter]
    fn dof(&self) -> usize {
        self.report.dof
    }
    /// `P(chi^2(dof) > chi_square)`.
    #[getter]
    fn p_value(&self) -> f64 {
        self.report.p_value
    }
    /// RMS of the whitened residuals (1 when the readings' sigma is right).
    #[getter]
    fn rms_whitened(&self) -> f64 {
        self.report.rms_whitened
    }
    /// The held-out poses' prediction error (`{"poses", "rms_before_mm", "rms_after_mm"}`), or
    /// `None` without `holdout`.
    #[getter]
    fn holdout<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pyserde::to_py(py, &self.report.holdout)
    }

    /// The report as the dict `json.loads` gives of `losloc calibrate`'s JSON.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pyserde::to_py(py, &self.report)
    }

    /// The report as `losloc calibrate` writes it (pretty JSON, a trailing newline).
    fn to_json(&self) -> PyResult<String> {
        self.report
            .to_json()
            .map_err(|e| value_error(e.to_string()))
    }

    /// The fitted groups' values as an experiment fragment (`[machine]`, `[sensing]`), as
    /// `losloc calibrate --toml` prints it; its first comment names the readings (their path, or
    /// `<campaign>`, `<dict>`).
    fn toml(&self) -> String {
        self.report.toml(&self.origin)
    }

    fn __repr__(&self) -> String {
        let r = &self.report;
        format!(
            "Calibration(groups={:?}, rank={} of {}, termination={:?}, chi_square={:?}, dof={})",
            r.groups, r.rank, r.parameter_count, r.termination, r.chi_square, r.dof
        )
    }
}

/// The groups of `fit=`: `None` (every group), a list of names, or one string of
/// comma-separated names (as `--fit` takes them).
fn groups_of(fit: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<cal::Group>> {
    let names: Option<Vec<String>> = match fit.filter(|f| !f.is_none()) {
        None => None,
        Some(f) => Some(match f.extract::<String>() {
            Ok(text) => text.split(',').map(str::to_string).collect(),
            Err(_) => f.extract::<Vec<String>>().map_err(|_| {
                value_error(format!("fit: expected a list of group names, got {f}"))
            })?,
        }),
    };
    setup::groups(names.as_ref().map(|f| f.iter().map(String::as_str)))
        .map_err(|e: SetupError| value_error(format!("fit: {e}")))
}

/// Fits the as-built values of `experiment`'s machine to `readings` (as `losloc calibrate`):
/// the static terms of the groups `fit` (a list of names: `"joint-offsets"`, `"geometry"`,
/// `"source"`, `"steering"`, `"psd-mounting"`, `"psd-scale"`, `"psd-distortion"`, or one string
/// of them comma-separated as `--fit` takes them; `None`: all),
/// from the experiment's explicit values, its tolerances as the prior, the last `holdout` poses
/// left out of the fit for their prediction error. `experiment` as for `run` (no `[sweep]`).
///
/// `readings` is the path of a readings file (`str` or `os.PathLike`), a `Campaign`, or a dict
/// of the file's columns as array-likes of one length (`pose`, `q1` .. `q6`, `ax_rad`, `az_rad`,
/// `x_mm`, `z_mm`, and optionally `sigma_mm`; rows numbered from 0 in errors). The same readings
/// give the same report, whichever form they come in.
///
/// Returns a `Calibration`. Bad input raises `ValueError` with the CLI's message: a file's line
/// and column, a dict's row and column (a missing, unknown or short column, a value that is not
/// finite, a `pose` that is not an integer >= 0, a joint beyond the stroke, too few readings);
/// a fit that fails numerically `ArithmeticError`; a missing file `FileNotFoundError`.
#[pyfunction]
#[pyo3(signature = (experiment, readings, *, fit=None, holdout=0))]
pub fn calibrate(
    py: Python<'_>,
    experiment: Option<&Bound<'_, PyAny>>,
    readings: &Bound<'_, PyAny>,
    fit: Option<&Bound<'_, PyAny>>,
    holdout: usize,
) -> PyResult<Calibration> {
    let Loaded { spec, origin } = convert::experiment(experiment)?;
    setup::one_machine(&spec, "a calibration")
        .map_err(|e| value_error(format!("{origin}: {e}")))?;
    let rows = rows_of(readings)?;
    let loc = spec.localizer();
    let opts = setup::options(&spec, &loc, groups_of(fit)?, holdout);
    let start = setup::start(&loc);
    let report = py
        .detach(|| cal::calibrate(&start, &rows.rows, &opts))
        .map_err(|e| calibration_error(&rows, e))?;
    Ok(Calibration {
        report,
        origin: rows.origin,
    })
}
