//! `losloc._losloc`: the engine for Python (PyO3). The functions and classes, with their
//! docstrings, are defined here; `losloc/__init__.py` re-exports them and `losloc/__init__.pyi`
//! gives their types.

mod batch;
mod calibrate;
mod campaign;
mod convert;
mod design;
mod maps;
mod model;
mod pyserde;

use pyo3::prelude::*;

pyo3::create_exception!(
    _losloc,
    EstimationError,
    pyo3::exceptions::PyArithmeticError,
    "The estimator found no pose from these readings (the message says why)."
);

#[pymodule]
fn _losloc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("EstimationError", m.py().get_type::<EstimationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(batch::run, m)?)?;
    m.add_function(wrap_pyfunction!(batch::trials, m)?)?;
    m.add_function(wrap_pyfunction!(batch::trial, m)?)?;
    m.add_function(wrap_pyfunction!(batch::trial_defaults, m)?)?;
    m.add_function(wrap_pyfunction!(batch::resolve, m)?)?;
    m.add_function(wrap_pyfunction!(design::design, m)?)?;
    m.add_function(wrap_pyfunction!(campaign::campaign, m)?)?;
    m.add_class::<campaign::Campaign>()?;
    m.add_function(wrap_pyfunction!(calibrate::calibrate, m)?)?;
    m.add_class::<calibrate::Calibration>()?;
    m.add_class::<calibrate::Parameter>()?;
    m.add_class::<model::Mechanism>()?;
    m.add_class::<model::Aim>()?;
    m.add_function(wrap_pyfunction!(model::aim, m)?)?;
    m.add_function(wrap_pyfunction!(model::read, m)?)?;
    m.add_function(wrap_pyfunction!(model::estimate, m)?)?;
    Ok(())
}
