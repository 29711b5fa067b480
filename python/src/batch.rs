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
use losloc::experiment::PoseSource;
use losloc::localization::StartMode;
use losloc::report::trial::TrialOptions;
use losloc::summary::{Summary, Timing, TrialRange};
use losloc::Pose;
use numpy::PyArray1;
use pyo3::exceptions::PyOSError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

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

/// The summary of `losloc run` (with its `timing`) as the dict `json.loads` gives of its JSON,
/// built from the summary itself, or why it failed.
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

/// The fully resolved experiment (every default filled in), as a dict.
#[pyfunction]
#[pyo3(signature = (experiment=None))]
pub fn resolve<'py>(
    py: Python<'py>,
    experiment: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let Loaded { spec, .. } = prepare(experiment, None, None)?;
    pyserde::to_py(py, &spec)
}

/// The trial CSV's columns, parsed as the rows stream in (nothing else is kept).
#[derive(Default)]
struct Columns {
    partial: Vec<u8>,
    header_seen: bool,
    index: Vec<u64>,
    poses: [Vec<f64>; 12],
    outcome: Vec<String>,
    converged_at: Vec<f64>,
    measurements: Vec<u64>,
    finals: [Vec<f64>; 6],
    bad: Option<String>,
}

const POSE_COLUMNS: [&str; 12] = [
    "start_x_mm",
    "start_y_mm",
    "start_z_mm",
    "start_gamma_deg",
    "start_beta_deg",
    "start_alpha_deg",
    "desired_x_mm",
    "desired_y_mm",
    "desired_z_mm",
    "desired_gamma_deg",
    "desired_beta_deg",
    "desired_alpha_deg",
];
const FINAL_COLUMNS: [&str; 6] = [
    "final_x_mm",
    "final_y_mm",
    "final_z_mm",
    "final_gamma_deg",
    "final_beta_deg",
    "final_alpha_deg",
];

impl Columns {
    fn with_capacity(n: usize) -> Columns {
        let v = || Vec::with_capacity(n);
        Columns {
            index: Vec::with_capacity(n),
            poses: std::array::from_fn(|_| v()),
            outcome: Vec::with_capacity(n),
            converged_at: v(),
            measurements: Vec::with_capacity(n),
            finals: std::array::from_fn(|_| v()),
            ..Columns::default()
        }
    }

    fn row(&mut self, line: &str) -> Result<(), String> {
        if !self.header_seen {
            self.header_seen = true;
            return if line == runner::CSV_HEADER.trim_end() {
                Ok(())
            } else {
                Err(format!("unexpected trial CSV header {line:?}"))
            };
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != 22 {
            return Err(format!("trial row of {} fields: {line:?}", f.len()));
        }
        let num = |s: &str| -> Result<f64, String> {
            if s.is_empty() {
                Ok(f64::NAN)
            } else {
                s.parse()
                    .map_err(|_| format!("bad number {s:?} in {line:?}"))
            }
        };
        let int = |s: &str| {
            s.parse::<u64>()
                .map_err(|_| format!("bad integer {s:?} in {line:?}"))
        };
        self.index.push(int(f[0])?);
        for (k, col) in self.poses.iter_mut().enumerate() {
            col.push(num(f[1 + k])?);
        }
        self.outcome.push(f[13].to_string());
        self.converged_at.push(num(f[14])?);
        self.measurements.push(int(f[15])?);
        for (k, col) in self.finals.iter_mut().enumerate() {
            col.push(num(f[16 + k])?);
        }
        Ok(())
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
                if let Err(e) = self.row(&line) {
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

/// The per-trial columns of `losloc run --trials-out`.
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
    if let Some(e) = cols.bad {
        return Err(PyOSError::new_err(format!("losloc: {e}")));
    }
    let out = PyDict::new(py);
    out.set_item("index", PyArray1::from_vec(py, cols.index))?;
    for (name, col) in POSE_COLUMNS.iter().zip(cols.poses) {
        out.set_item(name, PyArray1::from_vec(py, col))?;
    }
    out.set_item("outcome", cols.outcome)?;
    out.set_item("converged_at", PyArray1::from_vec(py, cols.converged_at))?;
    out.set_item("measurements", PyArray1::from_vec(py, cols.measurements))?;
    for (name, col) in FINAL_COLUMNS.iter().zip(cols.finals) {
        out.set_item(name, PyArray1::from_vec(py, col))?;
    }
    Ok(out)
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

/// One trial, as `losloc trial --json` reports it.
#[pyfunction]
#[pyo3(signature = (start=None, desired=None, *, mechanism=None, eta=0.02, sigma_um=0.0333, seed=1,
    max_iterations=10, iterations=None, start_mode="exact", tolerance_mm=0.00012, tolerance_deg=0.00035,
    estimator="paper", targets=None, psd_noise_um=0.0, psd_resolution_um=0.0, pointing_noise_urad=0.0,
    readings_per_ray=1))]
#[allow(clippy::too_many_arguments)]
pub fn trial<'py>(
    py: Python<'py>,
    start: Option<&Bound<'py, PyAny>>,
    desired: Option<&Bound<'py, PyAny>>,
    mechanism: Option<&Bound<'py, PyAny>>,
    eta: f64,
    sigma_um: f64,
    seed: u64,
    max_iterations: u32,
    iterations: Option<u32>,
    start_mode: &str,
    tolerance_mm: f64,
    tolerance_deg: f64,
    estimator: &str,
    targets: Option<&Bound<'py, PyAny>>,
    psd_noise_um: f64,
    psd_resolution_um: f64,
    pointing_noise_urad: f64,
    readings_per_ray: u32,
) -> PyResult<Bound<'py, PyAny>> {
    let mechanism = mechanism
        .filter(|m| !m.is_none())
        .map(|m| crate::model::Mechanism::of_arg("mechanism", m))
        .transpose()?;
    let desired = desired
        .filter(|d| !d.is_none())
        .ok_or_else(|| value_error("desired: required (x,y,z,gamma,beta,alpha in mm, deg)"))
        .and_then(|d| convert::pose("desired", d))?;
    let start = start
        .filter(|s| !s.is_none())
        .map(|s| convert::pose("start", s))
        .transpose()?;
    let method = Method::from_name(estimator).ok_or_else(|| {
        value_error(format!(
            "estimator={estimator:?}: expected \"paper\", \"paper-lsq\" or \"ml\""
        ))
    })?;
    let start_mode = match start_mode {
        "exact" => StartMode::Exact,
        "from-home" => StartMode::FromHome,
        other => {
            return Err(value_error(format!(
                "start_mode={other:?}: expected \"exact\" or \"from-home\""
            )))
        }
    };
    let targets = convert::targets(targets)?;
    let opts = TrialOptions {
        eta: check_range("eta", eta, eta > -1.0, "> -1")?,
        sigma_um: check_range("sigma_um", sigma_um, sigma_um >= 0.0, ">= 0")?,
        max_iterations: check_count("max_iterations", max_iterations)?,
        iterations: iterations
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
        readings_per_ray: check_count("readings_per_ray", readings_per_ray)?,
        mechanism: Default::default(),
    };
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
    let mut loc = losloc::report::trial::localizer(&opts, &setup);
    if let Some(m) = &mechanism {
        loc.mechanism = *m.inner();
    }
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
