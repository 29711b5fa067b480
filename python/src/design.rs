//! `design`: the target layout designer (`losloc design`), its document as a dict with the
//! layouts, the poses and the per-pose bounds as numpy arrays.

use losloc::design::{self as designer, Criterion, DesignError, DesignSettings};
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, value_error, Loaded};
use crate::model::array2;
use crate::pyserde;

/// A design error in the keywords' words (`rays=3: ...`).
fn design_error(e: DesignError) -> PyErr {
    match e {
        DesignError::Threads(why) => PyOSError::new_err(format!("threads: {why}")),
        DesignError::Search(why) => PyOSError::new_err(format!("the search failed: {why}")),
        e => {
            let text = e.to_string();
            // `rays = 3: ...` -> `rays=3: ...`, as the other keywords' messages read.
            let text = match text.split_once(" = ") {
                Some((key, rest)) if !key.contains(' ') && !key.contains('.') => {
                    format!("{key}={rest}")
                }
                _ => text,
            };
            value_error(text)
        }
    }
}

/// Designs the `rays` target points on the PSD that optimize `criterion` of the Cramér-Rao bound
/// over `poses` desired poses of `experiment` (as `losloc design`; `experiment` as for `run`, with
/// a sensor model on). `criterion` is `"a"` (mean tolerance-scaled trace of the bound covariance),
/// `"e"` (its worst axis), `"d"` (its log-determinant), all minimized, or `"reach"` (the share of
/// poses within tolerance, maximized). `seed` draws the poses and the random starts (default: the
/// experiment's); `targets` (a pattern such as `"square:8"` or an `(n, 2)` array-like) replaces
/// the experiment's layout as the one compared against; `threads` defaults to every core, and
/// the result is the same at any count.
///
/// Returns the dict of `losloc design`'s JSON, with `targets_mm` and `experiment_targets_mm` as
/// `(n, 2)` arrays (mm), and `desired_poses` (`(M, 6)`, mm and deg), `bound_std_before` and
/// `bound_std_after` (`(M, 6)`, the bound per pose and axis, NaN where none) added. Bad input
/// raises `ValueError` naming the keyword or the key and its value.
#[pyfunction]
#[pyo3(signature = (experiment=None, *, rays=None, criterion="a", poses=designer::DEFAULT_POSES,
    seed=None, starts=designer::DEFAULT_STARTS, max_iterations=designer::DEFAULT_MAX_ITERATIONS,
    targets=None, threads=None))]
#[allow(clippy::too_many_arguments)]
pub fn design<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
    rays: Option<usize>,
    criterion: &str,
    poses: usize,
    seed: Option<u64>,
    starts: usize,
    max_iterations: u64,
    targets: Option<&Bound<'py, PyAny>>,
    threads: Option<u64>,
) -> PyResult<Bound<'py, PyAny>> {
    let Loaded { mut spec, origin } = convert::experiment(experiment)?;
    if let Some((t, pattern)) = convert::targets(targets)? {
        spec.sensing.targets_mm = t.as_slice().to_vec();
        spec.validate().map_err(|e| {
            let text = e.to_string();
            let why = text.strip_prefix("<spec>: ").unwrap_or(&text);
            match pattern {
                Some(p) => value_error(format!("targets={p:?}: {why}")),
                None => value_error(format!("targets: {why}")),
            }
        })?;
    }
    let criterion = Criterion::parse(criterion).map_err(design_error)?;
    let settings = DesignSettings {
        rays: rays.unwrap_or(spec.sensing.targets_mm.len()),
        criterion,
        poses,
        seed: seed.unwrap_or(spec.seed),
        starts,
        max_iterations,
    };
    let threads = match threads {
        Some(0) => return Err(value_error("threads=0: need at least 1")),
        Some(t) => usize::try_from(t).map_err(|_| value_error(format!("threads={t}: too many")))?,
        None => 0,
    };
    let d = py
        .detach(|| designer::design(&spec, &settings, threads))
        .map_err(|e| match e {
            DesignError::Sampling { .. } | DesignError::PsdTooSmall { .. } => {
                value_error(format!("{origin}: {e}"))
            }
            e => design_error(e),
        })?;
    let out = pyserde::to_py(py, &d.document(&spec))?;
    let dict = out.cast::<PyDict>()?;
    dict.set_item("targets_mm", array2(py, &d.after.targets_mm))?;
    dict.set_item("experiment_targets_mm", array2(py, &d.before.targets_mm))?;
    let pose_rows: Vec<[f64; 6]> = d.poses.iter().map(|p| p.0).collect();
    dict.set_item("desired_poses", array2(py, &pose_rows))?;
    dict.set_item("bound_std_before", array2(py, &d.bound_before))?;
    dict.set_item("bound_std_after", array2(py, &d.bound_after))?;
    Ok(out)
}
