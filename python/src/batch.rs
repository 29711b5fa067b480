//! `run`, `trials` and `trial`: batches and single trials, the GIL released while they run and
//! Ctrl-C polled from the calling thread (the runner stops at its next wave).

use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::Duration;

use losloc::estimation::Method;
use losloc::experiment::app::{self, AppError, Overrides, Request};
use losloc::experiment::rows::{RowSink, TrialRow, CSV_HEADER};
use losloc::experiment::runner::RunError;
use losloc::experiment::shard::{self, Shard};
use losloc::experiment::spec::DEFAULT_SEED;
use losloc::localization::StartMode;
use losloc::mechanism::Kinematics;
use losloc::report::trial::TrialOptions;
use losloc::Pose;
use numpy::PyArray1;
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{self, value_error, Loaded};
use crate::pyserde;

/// How often the calling thread looks for a pending signal while a batch runs.
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `work` on a worker thread with the GIL released, polling for signals (Ctrl-C) on the
/// calling thread: on one, `cancel` is set, the worker is joined and the signal's exception
/// (`KeyboardInterrupt`) is raised.
fn interruptible<T: Send>(
    py: Python<'_>,
    cancel: &AtomicBool,
    work: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        let worker = scope.spawn(move || {
            let out = work();
            let _ = tx.send(());
            out
        });
        // `detach` needs `Sync`, which a receiver is not.
        let rx = Mutex::new(rx);
        let mut pending: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                rx.lock()
                    .map_err(|_| mpsc::RecvTimeoutError::Disconnected)
                    .and_then(|r| r.recv_timeout(SIGNAL_POLL))
            });
            if !matches!(finished, Err(mpsc::RecvTimeoutError::Timeout)) {
                break;
            }
            if pending.is_none() {
                if let Err(e) = py.check_signals() {
                    cancel.store(true, Ordering::Relaxed);
                    pending = Some(e);
                }
            }
        }
        let out = py
            .detach(|| worker.join())
            .map_err(|_| PyOSError::new_err("losloc: the batch's thread panicked"))?;
        match pending {
            Some(e) => Err(e),
            None => Ok(out),
        }
    })
}

/// The experiment of `experiment` with the overrides of `run`/`trials`, checked as the CLI does
/// (by the library's application layer).
fn prepare(
    experiment: Option<&Bound<'_, PyAny>>,
    trials: Option<u64>,
    seed: Option<u64>,
) -> PyResult<Loaded> {
    let Loaded { spec, origin } = convert::experiment(experiment)?;
    let spec = app::resolve(spec, &origin, Overrides { trials, seed }).map_err(app_error)?;
    Ok(Loaded { spec, origin })
}

/// An error of the application layer as Python's: a bad option or experiment is a `ValueError`
/// (an option named as the keyword, `trials=5: ...`), a failed run's I/O an `OSError`.
fn app_error(e: AppError) -> PyErr {
    match e {
        AppError::Run(e @ (RunError::Io(_) | RunError::Threads(_) | RunError::Json(_))) => {
            PyOSError::new_err(e.to_string())
        }
        e => value_error(e.to_string()),
    }
}

/// `shard`: `None`, `"K/N"` or `(K, N)`. Unlike the CLI, the Slurm and Kubernetes variables are
/// not read: a Python caller names its shard.
fn shard_of(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Option<shard::ShardChoice>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let text = match obj.extract::<(u64, u64)>() {
        Ok((k, n)) => format!("{k}/{n}"),
        Err(_) => obj
            .extract::<String>()
            .map_err(|_| value_error("shard: expected \"K/N\" or (K, N)"))?,
    };
    let flag: Shard = text.parse().map_err(|e: shard::ShardError| {
        value_error(e.to_string().replacen("--shard", "shard", 1))
    })?;
    shard::choose(Some(flag), None, &|_| None).map_err(|e| value_error(e.to_string()))
}

fn threads_of(threads: Option<u64>) -> PyResult<usize> {
    app::threads(threads).map_err(app_error)
}

/// A run's error, its experiment named.
fn run_error(origin: &str, e: AppError) -> PyErr {
    match e {
        AppError::Run(RunError::Io(_) | RunError::Threads(_) | RunError::Json(_)) => app_error(e),
        e => value_error(format!("{origin}: {e}")),
    }
}

/// Runs an experiment and returns its summary: the dict `json.loads` gives of `losloc run`'s JSON.
///
/// `experiment` is `None` (the embedded default, `experiments/default.toml`), a path, TOML
/// text, or a dict with the TOML's structure (`{"name": "x", "poses": {"start_half_width_mm":
/// 3.0}}`). A `pathlib.Path` (any `os.PathLike`) is a path; a `str` is a path when it names an
/// existing file, TOML text when it holds a newline or does not end in `.toml`, and a missing file
/// (`FileNotFoundError`) when it ends in `.toml`: `"runs/eta=0.02.toml"` is a path.
///
/// `trials` and `seed` override the experiment's (as `--trials`/`--seed`); `threads` defaults to
/// every core; `shard` is `"K/N"` or `(K, N)` (the Slurm variables are not read). An experiment
/// with a `[sweep]` returns the sweep's summary (one per point). Everything but the `timing`
/// block is deterministic: the same at any `threads` and equal to the CLI's summary for the same
/// experiment. `output`, if given, also receives the JSON text (written to a temporary file
/// beside it, then renamed: an interrupted run leaves no file).
///
/// An experiment with a `[map]` has its summary's `maps` (a list of one map) as numpy arrays:
/// each grid (`trials`, `outcomes[name]`, `convergence_rate`, `converged_at_mean`,
/// `final_offset[axis]["mean"|"rms"]`, `sensing`'s) is 2-D, rows the first axis's bins, columns
/// the second's; counts `uint64`, the rest `float64` with NaN in bins with nothing to average;
/// `edges` is a list of two `float64` arrays; `state` stays as in the JSON.
///
/// The GIL is released while the batch runs; Ctrl-C stops it at the next wave of chunks and
/// raises `KeyboardInterrupt`. A bad experiment raises `ValueError` with the CLI's message (for a
/// dict, naming the key path and the value given); a missing file `FileNotFoundError`.
#[pyfunction]
#[pyo3(signature = (experiment=None, *, trials=None, seed=None, threads=None, shard=None, output=None))]
pub fn run<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
    trials: Option<u64>,
    seed: Option<u64>,
    threads: Option<u64>,
    shard: Option<&Bound<'py, PyAny>>,
    output: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let Loaded { spec, origin } = prepare(experiment, trials, seed)?;
    let choice = shard_of(shard)?;
    let threads = threads_of(threads)?;
    if spec.sweep.is_some() && choice.is_some() {
        return Err(value_error(format!(
            "{origin}: has a [sweep]; shard applies to single experiments"
        )));
    }
    if let Some(p) = &output {
        if p.is_dir() {
            return Err(value_error(format!(
                "output={}: is a directory",
                p.display()
            )));
        }
    }
    let tmp = output
        .as_ref()
        .map(|p| {
            losloc::report::io::temp_beside(p).map_err(|e| {
                value_error(format!("output={}: cannot write there: {e}", p.display()))
            })
        })
        .transpose()?;
    let cancel = AtomicBool::new(false);
    let json_error = |e: serde_json::Error| PyOSError::new_err(e.to_string());
    let (summary, json) = if spec.sweep.is_some() {
        let out = interruptible(py, &cancel, || {
            let request = Request {
                threads,
                cancel: Some(&cancel),
                ..Request::default()
            };
            app::run_sweep(&spec, request)
        })?
        .map_err(|e| run_error(&origin, e))?;
        let json = tmp
            .is_some()
            .then(|| out.to_json())
            .transpose()
            .map_err(json_error)?;
        (summary_dict(py, &out)?, json)
    } else {
        let summary = interruptible(py, &cancel, || {
            let request = Request {
                threads,
                shard: choice,
                cancel: Some(&cancel),
                ..Request::default()
            };
            app::run(spec, request)
        })?
        .map_err(|e| run_error(&origin, e))?;
        let json = tmp
            .is_some()
            .then(|| summary.to_json())
            .transpose()
            .map_err(json_error)?;
        (summary_dict(py, &summary)?, json)
    };
    if let (Some(mut tmp), Some(path), Some(json)) = (tmp, &output, json) {
        let io = |e: std::io::Error| PyOSError::new_err(format!("{}: {e}", path.display()));
        tmp.write_all(json.as_bytes()).map_err(io)?;
        losloc::report::io::persist(tmp, path).map_err(io)?;
    }
    Ok(summary)
}

/// A summary (or sweep summary) as a dict, its maps' grids as numpy arrays.
fn summary_dict<'py, T: serde::Serialize>(py: Python<'py>, s: &T) -> PyResult<Bound<'py, PyAny>> {
    let d = pyserde::to_py(py, s)?;
    crate::maps::as_numpy(&d)?;
    Ok(d)
}

/// The fully resolved experiment (every default filled in), as a dict with the structure that
/// summaries echo in their `experiment` block. `experiment` as in `run`.
#[pyfunction]
#[pyo3(signature = (experiment=None))]
pub fn resolve<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let Loaded { spec, .. } = prepare(experiment, None, None)?;
    pyserde::to_py(py, &spec)
}

/// The trial rows as columns, built from the runner's typed rows ([`TrialRow`]) as they come (in
/// index order; nothing else is kept) and named by the trial CSV's header ([`CSV_HEADER`]).
struct Columns {
    index: Vec<u64>,
    start: [Vec<f64>; 6],
    desired: [Vec<f64>; 6],
    outcome: Vec<&'static str>,
    converged_at: Vec<f64>,
    measurements: Vec<u64>,
    final_offset: [Vec<f64>; 6],
    first_offset: [Vec<f64>; 6],
    true_offset: [Vec<f64>; 6],
}

/// One column's values: `uint64`, `float64` or `str`.
enum Values {
    Integer(Vec<u64>),
    Number(Vec<f64>),
    Text(Vec<&'static str>),
}

impl Columns {
    fn with_capacity(n: usize) -> Columns {
        let six = || std::array::from_fn(|_| Vec::with_capacity(n));
        Columns {
            index: Vec::with_capacity(n),
            start: six(),
            desired: six(),
            outcome: Vec::with_capacity(n),
            converged_at: Vec::with_capacity(n),
            measurements: Vec::with_capacity(n),
            final_offset: six(),
            first_offset: six(),
            true_offset: six(),
        }
    }

    /// The columns in the CSV's order.
    fn into_values(self) -> Vec<Values> {
        let mut out: Vec<Values> = vec![Values::Integer(self.index)];
        out.extend(self.start.into_iter().map(Values::Number));
        out.extend(self.desired.into_iter().map(Values::Number));
        out.push(Values::Text(self.outcome));
        out.push(Values::Number(self.converged_at));
        out.push(Values::Integer(self.measurements));
        out.extend(self.final_offset.into_iter().map(Values::Number));
        out.extend(self.first_offset.into_iter().map(Values::Number));
        out.extend(self.true_offset.into_iter().map(Values::Number));
        out
    }

    /// The columns as a dict of numpy arrays, named and ordered by the CSV's header.
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let names: Vec<&str> = CSV_HEADER.trim_end().split(',').collect();
        let values = self.into_values();
        if names.len() != values.len() {
            return Err(PyOSError::new_err(format!(
                "losloc: {} trial columns for a header of {} (a bug)",
                values.len(),
                names.len()
            )));
        }
        let out = PyDict::new(py);
        let np = py.import("numpy")?;
        for (name, values) in names.into_iter().zip(values) {
            match values {
                Values::Integer(v) => out.set_item(name, PyArray1::from_vec(py, v))?,
                Values::Number(v) => out.set_item(name, PyArray1::from_vec(py, v))?,
                Values::Text(v) => {
                    let list = PyList::new(py, v)?;
                    out.set_item(name, np.call_method1("array", (list, "str"))?)?
                }
            }
        }
        Ok(out)
    }
}

impl RowSink for Columns {
    fn row(&mut self, row: &TrialRow<'_>) -> std::io::Result<()> {
        let r = &row.result;
        self.index.push(row.index);
        for (c, v) in self.start.iter_mut().zip(row.start.0) {
            c.push(v);
        }
        for (c, v) in self.desired.iter_mut().zip(row.desired.0) {
            c.push(v);
        }
        self.outcome.push(r.outcome.name());
        self.converged_at
            .push(r.converged_at.map_or(f64::NAN, |k| k as f64));
        self.measurements.push(r.iterations as u64);
        let columns = [
            (&mut self.final_offset, r.final_offset),
            (&mut self.first_offset, r.first_offset),
            (&mut self.true_offset, r.final_true_offset),
        ];
        for (cols, offset) in columns {
            for (c, v) in cols.iter_mut().zip(offset.unwrap_or([f64::NAN; 6])) {
                c.push(v);
            }
        }
        Ok(())
    }
}

/// Runs an experiment and returns its per-trial rows as columns: a dict of numpy arrays, one per
/// column of `losloc run --trials-out`, in its order and named by its header
/// (`pandas.DataFrame(...)`-ready).
///
/// `index` and `measurements` are `uint64`, `outcome` `str`, every other column `float64`: the
/// start and desired poses (`start_x_mm` ... `desired_alpha_deg`), `converged_at` (NaN where the
/// trial did not converge), the final offset (`final_x_mm` ... `final_alpha_deg`), the first
/// measurement's (`first_x_mm` ...) and where the platform truly ends (`true_x_mm` ..., the true
/// pose of the last measurement from the desired pose), each NaN where the trial has none. The values are those of the CSV (the same decimal text parses to them);
/// memory is proportional to the trials run. Arguments as in `run` (no sweeps).
#[pyfunction]
#[pyo3(signature = (experiment=None, *, trials=None, seed=None, threads=None, shard=None))]
pub fn trials<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
    trials: Option<u64>,
    seed: Option<u64>,
    threads: Option<u64>,
    shard: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let Loaded { spec, origin } = prepare(experiment, trials, seed)?;
    if spec.sweep.is_some() {
        return Err(value_error(format!(
            "{origin}: has a [sweep]; trials() applies to single experiments"
        )));
    }
    let choice = shard_of(shard)?;
    let threads = threads_of(threads)?;
    let range = app::trial_range(&spec, choice.as_ref());
    let n = usize::try_from(range.len()).map_err(|_| {
        value_error(format!(
            "{origin}: {} trials do not fit in memory",
            range.len()
        ))
    })?;
    let cancel = AtomicBool::new(false);
    let mut cols = Columns::with_capacity(n);
    interruptible(py, &cancel, || {
        let request = Request {
            threads,
            shard: choice,
            rows: Some(&mut cols),
            cancel: Some(&cancel),
            ..Request::default()
        };
        app::run(spec, request)
    })?
    .map_err(|e| run_error(&origin, e))?;
    cols.into_dict(py)
}

/// The name of a start mode, as `start_mode=` takes it.
fn start_mode_name(m: StartMode) -> &'static str {
    match m {
        StartMode::Exact => "exact",
        StartMode::FromHome => "from-home",
    }
}

/// The defaults of `trial`'s keyword arguments (what `None` means), from the library's
/// `TrialOptions::default()`: the paper's set-up, the same as `losloc trial`'s flags.
#[pyfunction]
pub fn trial_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let o = TrialOptions::default();
    let d = PyDict::new(py);
    d.set_item("mechanism", o.mechanism.kind())?;
    d.set_item("eta", o.eta)?;
    d.set_item("sigma_um", o.sigma_um)?;
    d.set_item("seed", DEFAULT_SEED)?;
    d.set_item("max_iterations", o.max_iterations)?;
    d.set_item("iterations", o.iterations)?;
    d.set_item("start_mode", start_mode_name(o.start_mode))?;
    d.set_item("tolerance_mm", o.tolerance_mm)?;
    d.set_item("tolerance_deg", o.tolerance_deg)?;
    d.set_item("estimator", o.method.name())?;
    d.set_item("targets", py.None())?;
    d.set_item("psd_noise_um", o.psd_noise_um)?;
    d.set_item("psd_resolution_um", o.psd_resolution_um)?;
    d.set_item("pointing_noise_urad", o.pointing_noise_urad)?;
    d.set_item("readings_per_ray", o.readings_per_ray)?;
    Ok(d)
}

/// Runs one localization trial and returns its report: the dict `json.loads` gives of `losloc
/// trial --json`'s output.
///
/// `start` (default: the mechanism's home) and `desired` (required) are poses: array-likes of 6
/// numbers x, y, z (mm), gamma, beta, alpha (deg). `mechanism` is a kind, `"3xPPRS"` or
/// `"6-UPS"` (its default geometry, as `--mechanism`), or a `Mechanism` of any geometry.
///
/// The other keywords are the CLI's flags (`--sigma-um` is `sigma_um`, `--estimator` is
/// `estimator`, ...); each left at `None` takes the default of `losloc trial` (the paper's
/// set-up), listed by `trial_defaults()`. `iterations` runs exactly that many measurements;
/// `start_mode` is `"exact"` or `"from-home"`; `estimator` is `"paper"`, `"paper-lsq"` or
/// `"ml"`; `targets` is a pattern (`"square:4"`, `"ring:8:4"`, `"list:..."`) or an `(N, 2)`
/// array-like of points (mm). The noise streams are those of trial 0 of an experiment with
/// master seed `seed`. Bad input raises `ValueError` naming the argument and the value.
#[pyfunction]
#[pyo3(signature = (start=None, desired=None, *, mechanism=None, eta=None, sigma_um=None, seed=None,
    max_iterations=None, iterations=None, start_mode=None, tolerance_mm=None, tolerance_deg=None,
    estimator=None, targets=None, psd_noise_um=None, psd_resolution_um=None, pointing_noise_urad=None,
    readings_per_ray=None))]
#[allow(clippy::too_many_arguments)]
pub fn trial<'py>(
    py: Python<'py>,
    start: Option<&Bound<'py, PyAny>>,
    desired: Option<&Bound<'py, PyAny>>,
    mechanism: Option<&Bound<'py, PyAny>>,
    eta: Option<f64>,
    sigma_um: Option<f64>,
    seed: Option<u64>,
    max_iterations: Option<u32>,
    iterations: Option<u32>,
    start_mode: Option<&str>,
    tolerance_mm: Option<f64>,
    tolerance_deg: Option<f64>,
    estimator: Option<&str>,
    targets: Option<&Bound<'py, PyAny>>,
    psd_noise_um: Option<f64>,
    psd_resolution_um: Option<f64>,
    pointing_noise_urad: Option<f64>,
    readings_per_ray: Option<u32>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = TrialOptions::default();
    let mechanism = match mechanism.filter(|m| !m.is_none()) {
        Some(m) => crate::model::Mechanism::of_arg("mechanism", m)?
            .spec()
            .clone(),
        None => d.mechanism.clone(),
    };
    let desired = desired
        .filter(|d| !d.is_none())
        .ok_or_else(|| value_error("desired: required (x,y,z,gamma,beta,alpha in mm, deg)"))
        .and_then(|d| convert::pose("desired", d))?;
    let start = start
        .filter(|s| !s.is_none())
        .map(|s| convert::pose("start", s))
        .transpose()?;
    let method = estimator.map_or(Ok(d.method), method_arg)?;
    let start_mode = start_mode.map_or(Ok(d.start_mode), start_mode_arg)?;
    let targets = convert::targets(targets)?;
    let opts = TrialOptions {
        eta: eta.unwrap_or(d.eta),
        sigma_um: sigma_um.unwrap_or(d.sigma_um),
        max_iterations: max_iterations.unwrap_or(d.max_iterations),
        iterations: iterations.or(d.iterations),
        start_mode,
        tolerance_mm: tolerance_mm.unwrap_or(d.tolerance_mm),
        tolerance_deg: tolerance_deg.unwrap_or(d.tolerance_deg),
        method,
        targets_mm: targets.as_ref().map(|(t, _)| t.as_slice().to_vec()),
        psd_noise_um: psd_noise_um.unwrap_or(d.psd_noise_um),
        psd_resolution_um: psd_resolution_um.unwrap_or(d.psd_resolution_um),
        pointing_noise_urad: pointing_noise_urad.unwrap_or(d.pointing_noise_urad),
        readings_per_ray: readings_per_ray.unwrap_or(d.readings_per_ray),
        mechanism,
    };
    opts.validate().map_err(|e| value_error(e.to_string()))?;
    let seed = seed.unwrap_or(DEFAULT_SEED);
    let setup = losloc::report::trial::setup(&opts, "trial()")
        .map_err(|e| setup_error(&e, targets.as_ref().map(|(_, p)| p.as_ref())))?;
    let loc = losloc::report::trial::localizer(&setup);
    let start = start.map(Pose).unwrap_or_else(|| loc.mechanism.home_pose());
    let desired = Pose(desired);
    let report = py.detach(|| losloc::report::trial::run(&loc, &start, &desired, seed, 0));
    let mut report = report.map_err(|e| pose_error(&e, &start, &desired))?;
    report.setup = losloc::report::trial::report_setup(&setup);
    pyserde::to_py(py, &report)
}

/// `estimator=`: a method's name.
fn method_arg(name: &str) -> PyResult<Method> {
    Method::from_name(name).ok_or_else(|| {
        value_error(format!(
            "estimator={name:?}: expected \"paper\", \"paper-lsq\" or \"ml\""
        ))
    })
}

/// `start_mode=`: `"exact"` or `"from-home"`.
fn start_mode_arg(name: &str) -> PyResult<StartMode> {
    match name {
        "exact" => Ok(StartMode::Exact),
        "from-home" => Ok(StartMode::FromHome),
        other => Err(value_error(format!(
            "start_mode={other:?}: expected \"exact\" or \"from-home\""
        ))),
    }
}

/// A trial set-up's error as `ValueError`; with `targets=` given (`Some`, with its pattern such as
/// `"square:15"` where it was one), a bad target names the argument as the user gave it.
fn setup_error(e: &losloc::experiment::SpecError, targets: Option<Option<&String>>) -> PyErr {
    match e {
        losloc::experiment::SpecError::Invalid {
            path,
            value,
            reason,
            ..
        } if targets.is_some() && path.starts_with("sensing.targets_mm") => {
            let given = targets.flatten().map_or("(points)", String::as_str);
            value_error(format!(
                "targets={given}: expands to {path} = {value}: {reason}"
            ))
        }
        _ => value_error(e.to_string()),
    }
}

/// A pose that cannot define the trial, named by its argument and value.
fn pose_error(e: &losloc::localization::PoseError, start: &Pose, desired: &Pose) -> PyErr {
    let (which, p) = match e {
        losloc::localization::PoseError::StartUnreachable(_) => ("start", start.0),
        _ => ("desired", desired.0),
    };
    value_error(format!("{which}={p:?}: {e}"))
}
