//! The application layer between the engine and its front ends (the CLI, the Python package): an
//! experiment plus the overrides a front end takes ([`Overrides`]) in, a checked experiment out
//! ([`resolve`]); a checked experiment plus how to run it ([`Request`]) in, its [`Summary`] or
//! [`SweepSummary`] out ([`run`], [`run_sweep`]), with the `timing` block measured here, once.
//! Errors are typed ([`AppError`]); each front end words them in its own terms (`--trials 5:`,
//! `trials=5:`). Progress and cancellation are a callback and a flag passed in: this layer knows
//! no terminal and no signal.

use std::collections::BTreeMap;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::experiment::rows::RowSink;
use crate::experiment::runner::{self, RunError, RunOptions};
use crate::experiment::shard::ShardChoice;
use crate::experiment::spec::sweep::points;
use crate::experiment::sweep::{self, SweepSummary};
use crate::experiment::{ExperimentSpec, PoseSource, SpecError};
use crate::summary::{Summary, Timing, TrialRange};

/// The most worker threads a run takes.
pub const MAX_THREADS: usize = 4096;

/// What a front end may override in an experiment (`--trials`/`trials=`, `--seed`/`seed=`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Overrides {
    /// The number of trials (random poses only).
    pub trials: Option<u64>,
    /// The master seed.
    pub seed: Option<u64>,
}

/// The option of a front end that an [`AppError::Option`] is about, named as the experiment's key
/// (`trials`, `seed`, `threads`): the CLI writes it `--trials`, Python `trials=`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OptionName {
    /// The trials override.
    Trials,
    /// The seed override.
    Seed,
    /// The worker threads.
    Threads,
}

impl OptionName {
    /// The key's name: `trials`, `seed`, `threads`.
    pub fn name(self) -> &'static str {
        match self {
            OptionName::Trials => "trials",
            OptionName::Seed => "seed",
            OptionName::Threads => "threads",
        }
    }
}

/// Why an experiment could not be run as asked.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AppError {
    /// An option of the front end is refused (`reason` does not name it; the front end does).
    #[error("{}={value}: {reason}", .option.name())]
    Option {
        /// Which option.
        option: OptionName,
        /// The value given.
        value: u64,
        /// Why it is refused.
        reason: String,
    },
    /// The experiment breaks a rule (not because of an override).
    #[error(transparent)]
    Spec(Box<SpecError>),
    /// The batch failed (not cancelled).
    #[error(transparent)]
    Run(RunError),
    /// The run was cancelled: the summary of the trials it completed (its `trial_range`), with
    /// its timing.
    #[error(
        "interrupted after trials {}..{}",
        .partial.trial_range.start,
        .partial.trial_range.end
    )]
    Cancelled {
        /// The summary of the completed trials.
        partial: Box<Summary<ExperimentSpec>>,
    },
}

/// `spec` (read from `origin`) with `overrides` applied, checked; a rule an override breaks is
/// that override's fault ([`AppError::Option`]), not the file's.
///
/// # Errors
/// [`AppError::Option`] for `trials` on an experiment of explicit cases, or `trials = 0`, or an
/// override the experiment's rules refuse; [`AppError::Spec`] for any other rule.
pub fn resolve(
    mut spec: ExperimentSpec,
    origin: &str,
    overrides: Overrides,
) -> Result<ExperimentSpec, AppError> {
    if let Some(seed) = overrides.seed {
        spec.seed = seed;
    }
    if let Some(trials) = overrides.trials {
        let refuse = |reason: String| AppError::Option {
            option: OptionName::Trials,
            value: trials,
            reason,
        };
        if matches!(spec.poses, PoseSource::Cases(_)) {
            return Err(refuse(format!(
                "{origin} lists explicit cases; its trials are cases x repeats ({})",
                spec.trials()
            )));
        }
        if trials == 0 {
            return Err(refuse("must be at least 1".into()));
        }
        spec.trials = trials;
    }
    spec.validate_as(origin).map_err(|e| {
        let by = match e.path() {
            Some("seed") => overrides.seed.map(|v| (OptionName::Seed, v)),
            Some("trials") => overrides.trials.map(|v| (OptionName::Trials, v)),
            _ => None,
        };
        match by {
            Some((option, value)) => AppError::Option {
                option,
                value,
                reason: e.to_string(),
            },
            None => AppError::Spec(Box::new(e)),
        }
    })?;
    Ok(spec)
}

/// The worker threads of a run: `threads` if given (1 to [`MAX_THREADS`]), else every core
/// (rayon's count, which `RAYON_NUM_THREADS` sets).
///
/// # Errors
/// [`AppError::Option`] for 0 or more than [`MAX_THREADS`].
pub fn threads(threads: Option<u64>) -> Result<usize, AppError> {
    let refuse = |value, reason: &str| AppError::Option {
        option: OptionName::Threads,
        value,
        reason: reason.to_string(),
    };
    match threads {
        None => Ok(rayon::current_num_threads()),
        Some(0) => Err(refuse(0, "must be at least 1")),
        Some(t) if t > MAX_THREADS as u64 => Err(refuse(t, "must be at most 4096")),
        Some(t) => Ok(t as usize),
    }
}

/// The trials a run covers: its shard's (chunk-aligned, possibly empty) or every trial.
pub fn trial_range(spec: &ExperimentSpec, shard: Option<&ShardChoice>) -> TrialRange {
    match shard {
        Some(c) => c.shard.range(spec.trials()),
        None => TrialRange {
            start: 0,
            end: spec.trials(),
        },
    }
}

/// How to run a checked experiment.
#[derive(Default)]
pub struct Request<'a> {
    /// Worker threads (from [`threads`]); 0: every core.
    pub threads: usize,
    /// The shard to run ([`crate::experiment::shard::choose`]); `None`: every trial.
    pub shard: Option<ShardChoice>,
    /// `timing.facts` when no shard is given (e.g. the scheduler's ids); a shard's own facts
    /// otherwise.
    pub facts: BTreeMap<String, String>,
    /// Told of finished trials (see [`RunOptions::progress`]).
    pub progress: Option<&'a (dyn Fn(u64) + Sync)>,
    /// Each trial's row, in index order (see [`RunOptions::rows`]).
    pub rows: Option<&'a mut dyn RowSink>,
    /// Set to stop at the next wave ([`AppError::Cancelled`]).
    pub cancel: Option<&'a AtomicBool>,
}

/// The host's name, if known.
fn host_name() -> Option<String> {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

/// The `timing` block of a run of `trials` trials since `started`.
fn timing(
    started: Instant,
    trials: u64,
    threads: usize,
    facts: BTreeMap<String, String>,
) -> Timing {
    let wall_s = started.elapsed().as_secs_f64();
    Timing {
        wall_s,
        trials_per_s: if wall_s > 0.0 {
            trials as f64 / wall_s
        } else {
            0.0
        },
        threads: if threads == 0 {
            rayon::current_num_threads()
        } else {
            threads
        },
        host: host_name(),
        facts,
    }
}

/// The summary of `acc` over `range` of `spec`, with its timing.
fn summary(
    spec: ExperimentSpec,
    range: TrialRange,
    batch: runner::Batch,
    timing: Timing,
) -> Result<Summary<ExperimentSpec>, AppError> {
    let random = spec.random_poses();
    let mut s = Summary::build(spec, range, batch.acc, random)
        .map_err(|e| AppError::Run(RunError::Json(e)))?
        .with_map(batch.map);
    s.timing = Some(timing);
    Ok(s)
}

/// Runs a checked experiment without a `[sweep]` (from [`resolve`]) as `request` says: its summary,
/// with its `timing` (a front end that wants none sets it to `None`).
///
/// # Errors
/// [`AppError::Run`] when the batch fails, [`AppError::Cancelled`] (with the summary of the trials
/// completed) when `request.cancel` stopped it.
pub fn run(
    spec: ExperimentSpec,
    request: Request<'_>,
) -> Result<Summary<ExperimentSpec>, AppError> {
    let range = trial_range(&spec, request.shard.as_ref());
    let facts = request.shard.map_or(request.facts, |c| c.facts);
    let started = Instant::now();
    let opts = RunOptions {
        threads: request.threads,
        progress: request.progress,
        rows: request.rows,
        cancel: request.cancel,
    };
    match runner::run_batch(&spec, range, opts) {
        Ok(batch) => {
            let t = timing(started, range.len(), request.threads, facts);
            summary(spec, range, batch, t)
        }
        Err(RunError::Cancelled {
            completed,
            accumulator,
            map,
        }) => {
            let t = timing(started, completed.len(), request.threads, facts);
            let batch = runner::Batch {
                acc: *accumulator,
                map: map.map(|m| *m),
            };
            let partial = summary(spec, completed, batch, t)?;
            Err(AppError::Cancelled {
                partial: Box::new(partial),
            })
        }
        Err(e) => Err(AppError::Run(e)),
    }
}

/// Runs every point of a checked experiment's `[sweep]`: the sweep's summary with its `timing`.
/// `request.shard` and `request.rows` do not apply to sweeps (and are ignored).
///
/// # Errors
/// [`AppError::Run`] when a point fails; a cancelled sweep is [`AppError::Run`] of
/// [`RunError::Cancelled`] (a sweep has no partial summary).
pub fn run_sweep(spec: &ExperimentSpec, request: Request<'_>) -> Result<SweepSummary, AppError> {
    let total: u64 = points(spec).iter().map(|p| p.spec.trials()).sum();
    let started = Instant::now();
    let mut out =
        sweep::run_sweep_cancellable(spec, request.threads, request.progress, request.cancel)
            .map_err(AppError::Run)?;
    out.timing = Some(timing(started, total, request.threads, request.facts));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(text: &str) -> ExperimentSpec {
        ExperimentSpec::from_toml_str(text, "t.toml").unwrap()
    }

    #[test]
    fn overrides_are_applied_and_checked_as_the_options_they_are() {
        let s = resolve(
            spec("name = \"x\"\ntrials = 10\n"),
            "t.toml",
            Overrides {
                trials: Some(3),
                seed: Some(9),
            },
        )
        .unwrap();
        assert_eq!((s.trials(), s.seed), (3, 9));
        let e = resolve(
            spec("name = \"x\"\n"),
            "t.toml",
            Overrides {
                trials: Some(0),
                seed: None,
            },
        )
        .unwrap_err();
        assert_eq!(e.to_string(), "trials=0: must be at least 1");
        let cases = "name = \"c\"\n[poses]\nsource = \"cases\"\nrepeats = 2\ncases = [\n\
                     { start = [0, 300, 0, 0, 0, 0], desired = [1, 300, 0, 0, 0, 0] },\n]\n";
        let e = resolve(
            spec(cases),
            "c.toml",
            Overrides {
                trials: Some(5),
                seed: None,
            },
        )
        .unwrap_err();
        assert!(
            matches!(&e, AppError::Option { option: OptionName::Trials, value: 5, reason }
                if reason.contains("c.toml lists explicit cases") && reason.contains("(2)")),
            "{e}"
        );
    }

    #[test]
    fn threads_are_checked_and_default_to_every_core() {
        assert_eq!(threads(Some(3)).unwrap(), 3);
        assert_eq!(threads(None).unwrap(), rayon::current_num_threads());
        assert_eq!(
            threads(Some(0)).unwrap_err().to_string(),
            "threads=0: must be at least 1"
        );
        assert_eq!(
            threads(Some(4097)).unwrap_err().to_string(),
            "threads=4097: must be at most 4096"
        );
    }

    #[test]
    fn a_run_is_the_runners_summary_with_its_timing() {
        let s = spec("name = \"x\"\ntrials = 40\n");
        let range = TrialRange { start: 0, end: 40 };
        let opts = RunOptions {
            threads: 1,
            progress: None,
            rows: None,
            cancel: None,
        };
        let acc = runner::run(&s, range, opts).unwrap();
        let mut expected = Summary::build(s.clone(), range, acc, true).unwrap();
        let mut got = run(
            s,
            Request {
                threads: 2,
                ..Request::default()
            },
        )
        .unwrap();
        let t = got.timing.take().expect("timing");
        assert_eq!((t.threads, got.trials), (2, 40));
        assert!(t.wall_s >= 0.0 && t.facts.is_empty());
        expected.timing = None;
        assert_eq!(got, expected);
    }

    #[test]
    fn a_cancelled_run_gives_the_partial_summary() {
        let s = spec("name = \"x\"\ntrials = 40\n");
        let cancel = AtomicBool::new(true);
        let e = run(
            s,
            Request {
                threads: 1,
                cancel: Some(&cancel),
                ..Request::default()
            },
        )
        .unwrap_err();
        match e {
            AppError::Cancelled { partial } => {
                assert_eq!(partial.trial_range, TrialRange { start: 0, end: 0 });
                assert_eq!(partial.trials, 0);
            }
            other => panic!("{other}"),
        }
    }
}
