//! `campaign`: a simulated calibration campaign (`losloc campaign`) as an object whose columns
//! are numpy arrays (those of the readings file), with the drawn truth and the file's writer.

use std::path::{Path, PathBuf};

use losloc::calibration::campaign::{self as simulated, Design};
use losloc::calibration::files::truth_path;
use losloc::calibration::readings::{RayReading, REQUIRED_COLUMNS, SIGMA_COLUMN};
use losloc::experiment::calibration::{self as setup, SetupError};
use losloc::report::io::write_atomic;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, os_error, value_error, Loaded};
use crate::pyserde;

/// A simulated calibration campaign (made by `campaign()`): one reading per ray, pose after
/// pose, the machine they were read on, and the files `losloc campaign` writes.
///
/// The columns of the readings file are numpy arrays: `pose` (`uint64`), `q1` .. `q6` (mm),
/// `ax_rad`, `az_rad`, `x_mm`, `z_mm` and `sigma_mm` (`float64`; `sigma_mm` is `None` when the
/// experiment's sensing is exact and the readings carry no sigma). `columns` gives them as a
/// dict in the file's order, which `calibrate()` takes back. `truth` is the drawn machine (the
/// content of `FILE.truth.json`), `redrawn` the poses drawn again because a ray missed the PSD.
/// Each access returns a new array.
#[pyclass(module = "losloc", frozen)]
pub struct Campaign {
    inner: simulated::Campaign,
    experiment: String,
    design: Design,
}

impl Campaign {
    /// The rows, pose after pose.
    pub fn rows(&self) -> &[RayReading] {
        &self.inner.rows
    }

    fn number(&self, py: Python<'_>, at: usize) -> Py<PyAny> {
        let v: Vec<f64> = self.rows().iter().map(|r| number_at(r, at)).collect();
        PyArray1::from_vec(py, v).into_any().unbind()
    }

    fn sigma(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        let v: Option<Vec<f64>> = self.rows().iter().map(|r| r.sigma_mm).collect();
        v.filter(|v| !v.is_empty())
            .map(|v| PyArray1::from_vec(py, v).into_any().unbind())
    }
}

/// The value of required column `at` (1 to 10: `q1` .. `z_mm`) of a row.
fn number_at(r: &RayReading, at: usize) -> f64 {
    match at {
        1..=6 => r.q_mm[at - 1],
        7 | 8 => r.steering_rad[at - 7],
        _ => r.xz_mm[at - 9],
    }
}

#[pymethods]
impl Campaign {
    /// The pose each reading belongs to (`uint64`).
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_vec(py, self.rows().iter().map(|r| r.pose).collect())
    }
    #[getter]
    fn q1(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 1)
    }
    #[getter]
    fn q2(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 2)
    }
    #[getter]
    fn q3(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 3)
    }
    #[getter]
    fn q4(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 4)
    }
    #[getter]
    fn q5(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 5)
    }
    #[getter]
    fn q6(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 6)
    }
    #[getter]
    fn ax_rad(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 7)
    }
    #[getter]
    fn az_rad(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 8)
    }
    #[getter]
    fn x_mm(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 9)
    }
    #[getter]
    fn z_mm(&self, py: Python<'_>) -> Py<PyAny> {
        self.number(py, 10)
    }
    /// Each reading's standard deviation (mm), or `None` when the readings carry none.
    #[getter]
    fn sigma_mm(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.sigma(py)
    }

    /// The readings file's columns as a dict of numpy arrays, in the file's order (`sigma_mm`
    /// only where the readings carry it).
    #[getter]
    fn columns<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let out = PyDict::new(py);
        out.set_item(REQUIRED_COLUMNS[0], self.pose(py))?;
        for (at, name) in REQUIRED_COLUMNS.iter().enumerate().skip(1) {
            out.set_item(*name, self.number(py, at))?;
        }
        if let Some(s) = self.sigma(py) {
            out.set_item(SIGMA_COLUMN, s)?;
        }
        Ok(out)
    }

    /// The machine measured: every drawn value in the keys and units of the as-built sections
    /// (`machine`, `actuation`, `sensing`), with `experiment` and `trial`, as `FILE.truth.json`.
    #[getter]
    fn truth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let doc = self
            .inner
            .truth_document(&self.experiment, self.design.index);
        pyserde::to_py(py, &doc)
    }

    /// Admissible poses drawn again because a ray missed the PSD of the machine as built.
    #[getter]
    fn redrawn(&self) -> u64 {
        self.inner.redrawn
    }

    /// The trial whose machine was measured.
    #[getter]
    fn index(&self) -> u64 {
        self.design.index
    }

    /// The poses measured.
    #[getter]
    fn poses(&self) -> usize {
        self.design.poses
    }

    /// How the poses were chosen: `"random"` or `"d-optimal"`.
    #[getter]
    fn design(&self) -> &'static str {
        design_name(self.design.d_optimal)
    }

    /// Writes the readings file at `path` and its truth file beside it (`x.csv`: `x.truth.json`),
    /// the same bytes as `losloc campaign ... -o path` (the rows by the library's one writer:
    /// numbers in their shortest round-trip form, so the file reads back to the same bits). Each
    /// file is written to a temporary file beside it, then renamed.
    fn write(&self, path: PathBuf) -> PyResult<()> {
        let truth = truth_path(&path);
        let csv =
            self.inner
                .readings_file(&self.experiment, &self.design, &truth.display().to_string());
        let json = self
            .inner
            .truth_json(&self.experiment, self.design.index)
            .map_err(|e| value_error(e.to_string()))?;
        let write = |p: &Path, text: String| {
            write_atomic(p, text.as_bytes()).map_err(|e| os_error(&e, "write", p))
        };
        write(&path, csv)?;
        write(&truth, json)
    }

    /// The number of readings (rows).
    fn __len__(&self) -> usize {
        self.rows().len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Campaign(experiment={:?}, index={}, poses={}, design={:?}, readings={})",
            self.experiment,
            self.design.index,
            self.design.poses,
            design_name(self.design.d_optimal),
            self.rows().len()
        )
    }
}

fn design_name(d_optimal: bool) -> &'static str {
    if d_optimal {
        "d-optimal"
    } else {
        "random"
    }
}

/// Simulates a calibration campaign (as `losloc campaign`): trial `index`'s machine as built
/// (its drawn as-built values, those a run builds that trial from), driven to `poses` admissible
/// poses of the experiment's desired box and read by its LOS system through the experiment's
/// sensor models. `design` is `"random"` (the poses as drawn) or `"d-optimal"` (chosen from ten
/// times as many candidates to maximize the determinant of the identification's Fisher
/// information). `experiment` as for `run` (no `[sweep]`). The same arguments give the same
/// readings as the CLI, bit for bit.
///
/// Returns a `Campaign`: the readings file's columns as numpy arrays, the drawn truth, and
/// `write(path)` for the file. Bad input raises `ValueError` naming the keyword (`index=7: ...`)
/// or the experiment.
#[pyfunction]
#[pyo3(signature = (experiment, poses, *, index=0, design="random"))]
pub fn campaign(
    py: Python<'_>,
    experiment: Option<&Bound<'_, PyAny>>,
    poses: usize,
    index: u64,
    design: &str,
) -> PyResult<Campaign> {
    let Loaded { spec, origin } = convert::experiment(experiment)?;
    setup::one_machine(&spec, "a campaign").map_err(|e| value_error(format!("{origin}: {e}")))?;
    let d_optimal = match design {
        "random" => false,
        "d-optimal" => true,
        other => {
            return Err(value_error(format!(
                "design={other:?}: expected \"random\" or \"d-optimal\""
            )))
        }
    };
    let d = setup::design(&spec, index, poses, d_optimal).map_err(|e| match e {
        SetupError::Index { .. } => value_error(format!("index={index}: {e}")),
        SetupError::Poses { .. } => value_error(format!("poses={poses}: {e}")),
        e => value_error(format!("{origin}: {e}")),
    })?;
    let loc = spec.localizer();
    let inner = py
        .detach(|| simulated::campaign(&loc, &d))
        .map_err(|e| value_error(format!("{origin}: {e}")))?;
    Ok(Campaign {
        inner,
        experiment: spec.name,
        design: d,
    })
}
