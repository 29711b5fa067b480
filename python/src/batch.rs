//! `run`, `trials` and `trial`: batches and single trials, the GIL released while they run and
//! Ctrl-C polled from the calling thread (the runner stops at its next wave).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Mutex};
use std::time::{Duration, Instant};

use losloc::estimation::Method;
use losloc::experiment::runner::{self, RunError, RunOptions};
use losloc::experiment::shard::{self, Shard};
use losloc::experiment::spec::DEFAULT_SEED;
use losloc::experiment::PoseSource;
use losloc::localization::StartMode;
use losloc::mechanism::Kinematics;
use losloc::report::trial::TrialOptions;
use losloc::summary::{Summary, Timing, TrialRange};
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

/// The experiment of `experiment` with the overrides of `run`/`trials`, checked as the CLI does.
fn prepare(
    experiment: Option<&Bound<'_, PyAny>>,
    trials: Option<u64>,
    seed: Option<u64>,
) -> PyResult<Loaded> {
    let Loaded { mut spec, origin } = convert::experiment(experiment)?;
    if let Some(seed) = seed {
        spec.seed = seed;
    }
    if let Some(t) = trials {
        if matches!(spec.poses, PoseSource::Cases(_)) {
            return Err(value_error(format!(
                "trials={t}: {origin} lists explicit cases; its trials are cases x repeats ({})",
                spec.trials()
            )));
        }
        if t == 0 {
            return Err(value_error("trials=0: must be at least 1"));
        }
        spec.trials = t;
    }
    spec.validate_as(&origin)
        .map_err(|e| match (e.path(), seed, trials) {
            (Some("seed"), Some(v), _) => value_error(format!("seed={v}: {e}")),
            (Some("trials"), _, Some(v)) => value_error(format!("trials={v}: {e}")),
            _ => value_error(e.to_string()),
        })?;
    Ok(Loaded { spec, origin })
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

fn threads_of(threads: Option<usize>) -> PyResult<usize> {
    match threads {
        Some(0) => Err(value_error("threads=0: must be at least 1")),
        Some(t) if t > 4096 => Err(value_error(format!("threads={t}: must be at most 4096"))),
        Some(t) => Ok(t),
        None => Ok(std::thread::available_parallelism().map_or(1, |n| n.get())),
    }
}

fn timing(wall_s: f64, trials: u64, threads: usize, facts: BTreeMap<String, String>) -> Timing {
    Timing {
        wall_s,
        trials_per_s: if wall_s > 0.0 {
            trials as f64 / wall_s
        } else {
            0.0
        },
        threads,
        host: std::fs::read_to_string("/etc/hostname")
            .ok()
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty()),
        facts,
    }
}

fn run_error(origin: &str, e: RunError) -> PyErr {
    match e {
        RunError::Io(_) | RunError::Threads(_) => PyOSError::new_err(e.to_string()),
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
    threads: Option<usize>,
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
    let started = Instant::now();
    let json_error = |e: serde_json::Error| PyOSError::new_err(e.to_string());
    let (summary, json) = if spec.sweep.is_some() {
        let total: u64 = losloc::experiment::spec::sweep::points(&spec)
            .iter()
            .map(|p| p.spec.trials())
            .sum();
        let out = interruptible(py, &cancel, || {
            losloc::experiment::sweep::run_sweep_cancellable(&spec, threads, None, Some(&cancel))
        })?;
        let mut out = out.map_err(|e| run_error(&origin, e))?;
        out.timing = Some(timing(
            started.elapsed().as_secs_f64(),
            total,
            threads,
            BTreeMap::new(),
        ));
        let json = tmp
            .is_some()
            .then(|| out.to_json())
            .transpose()
            .map_err(json_error)?;
        (pyserde::to_py(py, &out)?, json)
    } else {
        let range = choice.as_ref().map_or(
            TrialRange {
                start: 0,
                end: spec.trials(),
            },
            |c| c.shard.range(spec.trials()),
        );
        let acc = interruptible(py, &cancel, || {
            let opts = RunOptions {
                threads,
                progress: None,
                trials_out: None,
                cancel: Some(&cancel),
            };
            runner::run(&spec, range, opts)
        })?
        .map_err(|e| run_error(&origin, e))?;
        let wall_s = started.elapsed().as_secs_f64();
        let random = matches!(spec.poses, PoseSource::Random(_));
        let mut summary = Summary::build(spec, range, acc, random).map_err(json_error)?;
        let facts = choice.map(|c| c.facts).unwrap_or_default();
        summary.timing = Some(timing(wall_s, range.len(), threads, facts));
        let json = tmp
            .is_some()
            .then(|| summary.to_json())
            .transpose()
            .map_err(json_error)?;
        (pyserde::to_py(py, &summary)?, json)
    };
    if let (Some(mut tmp), Some(path), Some(json)) = (tmp, &output, json) {
        let io = |e: std::io::Error| PyOSError::new_err(format!("{}: {e}", path.display()));
        tmp.write_all(json.as_bytes()).map_err(io)?;
        losloc::report::io::persist(tmp, path).map_err(io)?;
    }
    Ok(summary)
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

/// The integer columns of the trial CSV, by name (`uint64`).
const INTEGER_COLUMNS: [&str; 2] = ["index", "measurements"];
/// The text columns of the trial CSV, by name (`str`).
const TEXT_COLUMNS: [&str; 1] = ["outcome"];

/// One column's values, typed by the column's name: [`INTEGER_COLUMNS`], [`TEXT_COLUMNS`], and
/// numbers (`float64`, NaN for an empty cell) for every other column.
enum Values {
    Integer(Vec<u64>),
    Number(Vec<f64>),
    Text(Vec<String>),
}

struct Column {
    name: String,
    values: Values,
}

/// The trial CSV's columns, named by its header and parsed as the rows stream in (nothing else
/// is kept). The library writes per-trial rows only as CSV text; a typed row sink in
/// `RunOptions` would replace this parser.
struct Columns {
    partial: Vec<u8>,
    capacity: usize,
    columns: Option<Vec<Column>>,
    bad: Option<String>,
}

impl Columns {
    fn with_capacity(capacity: usize) -> Columns {
        Columns {
            partial: Vec::new(),
            capacity,
            columns: None,
            bad: None,
        }
    }

    fn header(&self, line: &str) -> Result<Vec<Column>, String> {
        let mut columns: Vec<Column> = Vec::new();
        for name in line.split(',') {
            if name.is_empty() || columns.iter().any(|c| c.name == name) {
                return Err(format!(
                    "trial CSV header with an empty or repeated column: {line:?}"
                ));
            }
            let n = self.capacity;
            let values = if INTEGER_COLUMNS.contains(&name) {
                Values::Integer(Vec::with_capacity(n))
            } else if TEXT_COLUMNS.contains(&name) {
                Values::Text(Vec::with_capacity(n))
            } else {
                Values::Number(Vec::with_capacity(n))
            };
            columns.push(Column {
                name: name.to_string(),
                values,
            });
        }
        Ok(columns)
    }

    fn line(&mut self, line: &str) -> Result<(), String> {
        let Some(columns) = &mut self.columns else {
            self.columns = Some(self.header(line)?);
            return Ok(());
        };
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != columns.len() {
            return Err(format!(
                "trial row of {} fields for {} columns: {line:?}",
                fields.len(),
                columns.len()
            ));
        }
        for (column, field) in columns.iter_mut().zip(fields) {
            let bad =
                |what: &str| format!("column {}: bad {what} {field:?} in {line:?}", column.name);
            match &mut column.values {
                Values::Integer(v) => v.push(field.parse().map_err(|_| bad("integer"))?),
                Values::Number(v) if field.is_empty() => v.push(f64::NAN),
                Values::Number(v) => v.push(field.parse().map_err(|_| bad("number"))?),
                Values::Text(v) => v.push(field.to_string()),
            }
        }
        Ok(())
    }

    /// The columns as a dict of numpy arrays, in the header's order.
    fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let out = PyDict::new(py);
        let np = py.import("numpy")?;
        for column in self.columns.unwrap_or_default() {
            match column.values {
                Values::Integer(v) => out.set_item(column.name, PyArray1::from_vec(py, v))?,
                Values::Number(v) => out.set_item(column.name, PyArray1::from_vec(py, v))?,
                Values::Text(v) => {
                    let list = PyList::new(py, v)?;
                    out.set_item(column.name, np.call_method1("array", (list, "str"))?)?
                }
            }
        }
        Ok(out)
    }
}

impl Write for Columns {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.partial.extend_from_slice(buf);
        let mut start = 0;
        while let Some(end) = self.partial[start..].iter().position(|b| *b == b'\n') {
            let line = String::from_utf8_lossy(&self.partial[start..start + end]).into_owned();
            start += end + 1;
            if self.bad.is_none() {
                if let Err(e) = self.line(&line) {
                    self.bad = Some(e);
                }
            }
        }
        self.partial.drain(..start);
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Runs an experiment and returns its per-trial rows as columns: a dict of numpy arrays, one per
/// column of `losloc run --trials-out`, in its order and named by its header
/// (`pandas.DataFrame(...)`-ready).
///
/// `index` and `measurements` are `uint64`, `outcome` `str`, every other column `float64`: the
/// start and desired poses (`start_x_mm` ... `desired_alpha_deg`), `converged_at` (NaN where the
/// trial did not converge) and the final offset (`final_x_mm` ... `final_alpha_deg`, NaN where
/// the trial has none). The values are those of the CSV (the same decimal text parses to them);
/// memory is proportional to the trials run. Arguments as in `run` (no sweeps).
#[pyfunction]
#[pyo3(signature = (experiment=None, *, trials=None, seed=None, threads=None, shard=None))]
pub fn trials<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
    trials: Option<u64>,
    seed: Option<u64>,
    threads: Option<usize>,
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
    let range = choice.as_ref().map_or(
        TrialRange {
            start: 0,
            end: spec.trials(),
        },
        |c| c.shard.range(spec.trials()),
    );
    let n = usize::try_from(range.len()).map_err(|_| {
        value_error(format!(
            "{origin}: {} trials do not fit in memory",
            range.len()
        ))
    })?;
    let cancel = AtomicBool::new(false);
    let mut cols = Columns::with_capacity(n);
    interruptible(py, &cancel, || {
        let opts = RunOptions {
            threads,
            progress: None,
            trials_out: Some(&mut cols),
            cancel: Some(&cancel),
        };
        runner::run(&spec, range, opts)
    })?
    .map_err(|e| run_error(&origin, e))?;
    if let Some(e) = cols.bad.take() {
        return Err(PyOSError::new_err(format!("losloc: {e}")));
    }
    cols.into_dict(py)
}

fn check_range(name: &str, v: f64, ok: bool, rule: &str) -> PyResult<f64> {
    if v.is_finite() && ok {
        Ok(v)
    } else {
        Err(value_error(format!("{name}={v}: must be {rule}")))
    }
}

fn check_count(name: &str, v: u32) -> PyResult<u32> {
    if (1..=1000).contains(&v) {
        Ok(v)
    } else {
        Err(value_error(format!("{name}={v}: must be in 1..=1000")))
    }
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
    let method = match estimator {
        None => d.method,
        Some(name) => Method::from_name(name).ok_or_else(|| {
            value_error(format!(
                "estimator={name:?}: expected \"paper\", \"paper-lsq\" or \"ml\""
            ))
        })?,
    };
    let start_mode = match start_mode {
        None => d.start_mode,
        Some("exact") => StartMode::Exact,
        Some("from-home") => StartMode::FromHome,
        Some(other) => {
            return Err(value_error(format!(
                "start_mode={other:?}: expected \"exact\" or \"from-home\""
            )))
        }
    };
    let targets = convert::targets(targets)?;
    let eta = eta.unwrap_or(d.eta);
    let sigma_um = sigma_um.unwrap_or(d.sigma_um);
    let tolerance_mm = tolerance_mm.unwrap_or(d.tolerance_mm);
    let tolerance_deg = tolerance_deg.unwrap_or(d.tolerance_deg);
    let psd_noise_um = psd_noise_um.unwrap_or(d.psd_noise_um);
    let psd_resolution_um = psd_resolution_um.unwrap_or(d.psd_resolution_um);
    let pointing_noise_urad = pointing_noise_urad.unwrap_or(d.pointing_noise_urad);
    let opts = TrialOptions {
        eta: check_range("eta", eta, eta > -1.0, "> -1")?,
        sigma_um: check_range("sigma_um", sigma_um, sigma_um >= 0.0, ">= 0")?,
        max_iterations: check_count("max_iterations", max_iterations.unwrap_or(d.max_iterations))?,
        iterations: iterations
            .or(d.iterations)
            .map(|n| check_count("iterations", n))
            .transpose()?,
        start_mode,
        tolerance_mm: check_range("tolerance_mm", tolerance_mm, tolerance_mm > 0.0, "> 0")?,
        tolerance_deg: check_range("tolerance_deg", tolerance_deg, tolerance_deg > 0.0, "> 0")?,
        method,
        targets_mm: targets.as_ref().map(|(t, _)| t.as_slice().to_vec()),
        psd_noise_um: check_range("psd_noise_um", psd_noise_um, psd_noise_um >= 0.0, ">= 0")?,
        psd_resolution_um: check_range(
            "psd_resolution_um",
            psd_resolution_um,
            psd_resolution_um >= 0.0,
            ">= 0",
        )?,
        pointing_noise_urad: check_range(
            "pointing_noise_urad",
            pointing_noise_urad,
            pointing_noise_urad >= 0.0,
            ">= 0",
        )?,
        readings_per_ray: check_count(
            "readings_per_ray",
            readings_per_ray.unwrap_or(d.readings_per_ray),
        )?,
        mechanism,
    };
    let seed = seed.unwrap_or(DEFAULT_SEED);
    let setup =
        losloc::report::trial::setup(&opts, "trial()").map_err(|e| match (&e, &targets) {
            (
                losloc::experiment::SpecError::Invalid {
                    path,
                    value,
                    reason,
                    ..
                },
                Some((_, pattern)),
            ) if path.starts_with("sensing.targets_mm") => {
                let given = pattern.clone().unwrap_or_else(|| "(points)".into());
                value_error(format!(
                    "targets={given}: expands to {path} = {value}: {reason}"
                ))
            }
            _ => value_error(e.to_string()),
        })?;
    let loc = losloc::report::trial::localizer(&opts, &setup);
    let start = start.map(Pose).unwrap_or_else(|| loc.mechanism.home_pose());
    let desired = Pose(desired);
    let report = py.detach(|| losloc::report::trial::run(&loc, &start, &desired, seed, 0));
    let mut report = report.map_err(|e| {
        let which = match e {
            losloc::localization::PoseError::StartUnreachable(_) => "start",
            _ => "desired",
        };
        let p = if which == "start" { start.0 } else { desired.0 };
        value_error(format!("{which}={p:?}: {e}"))
    })?;
    report.setup = losloc::report::trial::report_setup(&setup);
    pyserde::to_py(py, &report)
}
