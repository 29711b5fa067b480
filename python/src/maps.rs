//! A summary's maps (`[map]`) as numpy arrays: every grid of the dict that [`crate::pyserde`]
//! builds becomes a 2-D array (rows: bins of the first axis, columns: of the second), counts
//! (`trials`, `outcomes`) as `uint64`, the other statistics as `float64` with NaN in the bins
//! that have nothing to average; `edges` becomes a list of two `float64` arrays. The exact
//! `state` stays as the JSON has it.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Keys of a map dict that are not grids.
const NOT_GRIDS: [&str; 3] = ["axes", "bins", "state"];

/// In place: the grids of every map of `summary` (a summary dict) as numpy arrays; a sweep
/// summary's points' maps too.
pub fn as_numpy(summary: &Bound<'_, PyAny>) -> PyResult<()> {
    let Ok(d) = summary.cast::<PyDict>() else {
        return Ok(());
    };
    if let Some(points) = d.get_item("points")? {
        for p in points.cast::<PyList>()?.iter() {
            if let Some(s) = p.cast::<PyDict>()?.get_item("summary")? {
                as_numpy(&s)?;
            }
        }
    }
    let Some(maps) = d.get_item("maps")? else {
        return Ok(());
    };
    let np = summary.py().import("numpy")?;
    for m in maps.cast::<PyList>()?.iter() {
        let m = m.cast::<PyDict>()?;
        let items: Vec<_> = m.iter().collect();
        for (k, v) in items {
            let key: String = k.extract()?;
            if NOT_GRIDS.contains(&key.as_str()) {
                continue;
            }
            if key == "edges" {
                let e: Vec<Bound<'_, PyAny>> = v
                    .cast::<PyList>()?
                    .iter()
                    .map(|e| np.call_method1("asarray", (e, "float64")))
                    .collect::<PyResult<_>>()?;
                m.set_item(k, PyList::new(m.py(), e)?)?;
                continue;
            }
            let counts = key == "trials" || key == "outcomes";
            m.set_item(&k, grids(&np, &v, counts)?)?;
        }
    }
    Ok(())
}

/// `v` (a grid, or a dict of them, nested) with every grid as a numpy array.
fn grids<'py>(
    np: &Bound<'py, PyModule>,
    v: &Bound<'py, PyAny>,
    counts: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if let Ok(d) = v.cast::<PyDict>() {
        let items: Vec<_> = d.iter().collect();
        for (k, child) in items {
            d.set_item(k, grids(np, &child, counts)?)?;
        }
        return Ok(d.clone().into_any());
    }
    let dtype = if counts { "uint64" } else { "float64" };
    np.call_method1("array", (v, dtype))
}
