//! `losloc run`: an experiment's batch (or the whole of a shard of it, or every point of its
//! `[sweep]`) and its JSON summary, written atomically; a stopping signal writes a partial summary
//! or nothing.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use losloc::experiment::runner::{self, RunError, RunOptions};
use losloc::experiment::shard;
use losloc::experiment::{ExperimentSpec, PoseSource};
use losloc::summary::{Accumulator, Summary, Timing, TrialRange};
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

use super::output::{self, Dest, Output};
use super::{load_spec, usage, Failure};
use crate::cli::RunArgs;
use crate::progress::{self, Progress};
use crate::signals;
use crate::stdio::{self, note};

/// The trials of a single experiment's run, where it writes, and with how many threads.
struct Plan {
    range: TrialRange,
    /// The scheduler's facts, for `timing.facts`.
    facts: BTreeMap<String, String>,
    threads: usize,
}

/// The run's outputs, checked before it starts.
struct Outputs {
    summary: Output,
    csv: Option<Output>,
}

/// What a run left to write: the statistics of the trials it completed, and whether a signal
/// stopped it.
struct Completed {
    acc: Accumulator,
    range: TrialRange,
    interrupted: bool,
}

pub fn run(args: RunArgs) -> Result<u8, Failure> {
    let origin = args
        .experiment
        .as_ref()
        .map_or("<embedded default>".to_string(), |p| {
            p.display().to_string()
        });
    // Before any temporary file exists: from here a stopping signal only sets a flag.
    let cancel = signals::install().map_err(Failure::Runtime)?;
    let spec = resolved_spec(&args, &origin)?;
    if spec.sweep.is_some() {
        check_sweep_flags(&args, &origin)?;
        let outputs = outputs(&args)?;
        return run_sweep(&args, &origin, &spec, outputs.summary);
    }
    let plan = plan(&args, &spec)?;
    let outputs = outputs(&args)?;
    let started = Instant::now();
    let outcome = execute(&spec, &plan, &args, &outputs, cancel);
    let Some(done) = completed(outcome, plan.range, &args, &origin, &outputs, &spec)? else {
        return Ok(stopped_by());
    };
    let wall_s = started.elapsed().as_secs_f64();
    let interrupted = done.interrupted;
    write_summary(&args, spec, plan, outputs, done, wall_s)?;
    Ok(if interrupted { stopped_by() } else { 0 })
}

/// The experiment with the flags' overrides, checked; a rule an override breaks is the flag's
/// fault, not the file's.
fn resolved_spec(args: &RunArgs, origin: &str) -> Result<ExperimentSpec, Failure> {
    let mut spec = load_spec(args.experiment.as_deref())?;
    if let Some(seed) = args.seed {
        spec.seed = seed;
    }
    if let Some(trials) = args.trials {
        if matches!(spec.poses, PoseSource::Cases(_)) {
            return Err(Failure::Usage(format!(
                "--trials {trials}: {origin} lists explicit cases; its trials are cases x repeats ({})",
                spec.trials()
            )));
        }
        spec.trials = trials;
    }
    spec.validate_as(origin)
        .map_err(|e| match (e.path(), args.seed, args.trials) {
            (Some("seed"), Some(v), _) => Failure::Usage(format!("--seed {v}: {e}")),
            (Some("trials"), _, Some(v)) => Failure::Usage(format!("--trials {v}: {e}")),
            _ => usage(e),
        })?;
    Ok(spec)
}

fn threads(args: &RunArgs) -> usize {
    args.threads
        .map_or_else(rayon::current_num_threads, |t| t as usize)
}

fn log_every(args: &RunArgs) -> Option<Duration> {
    args.log_every.map(Duration::from_secs)
}

/// The summary's and the trial rows' destinations, checked against the experiment file and each
/// other.
fn outputs(args: &RunArgs) -> Result<Outputs, Failure> {
    let mut dests = vec![output::or_stdout("-o", args.output.as_deref())];
    dests.extend(
        args.trials_out
            .as_deref()
            .map(|p| Dest::new("--trials-out", p)),
    );
    let inputs: Vec<(&str, &Path)> = args
        .experiment
        .iter()
        .map(|p| ("the experiment", p.as_path()))
        .collect();
    let mut outs = output::prepare(&dests, &inputs)?.into_iter();
    let summary = outs
        .next()
        .ok_or_else(|| Failure::Runtime("no summary output (a bug)".into()))?;
    Ok(Outputs {
        summary,
        csv: outs.next(),
    })
}

/// The shard's trials (from the flags or the scheduler).
fn plan(args: &RunArgs, spec: &ExperimentSpec) -> Result<Plan, Failure> {
    let env = |name: &str| std::env::var(name).ok();
    let shard = shard::choose(args.shard, args.shard_count, &env).map_err(usage)?;
    let all = TrialRange {
        start: 0,
        end: spec.trials(),
    };
    let range = shard.as_ref().map_or(all, |c| c.shard.range(spec.trials()));
    if let Some(c) = shard.as_ref().filter(|_| range.is_empty()) {
        // Not refused: a job array runs every shard, and an empty one merges as nothing.
        note!(
            "warning: shard {} of {} trials is empty: shards are cut at {}-trial chunks, so {} \
             trials fill at most {} shards; its summary holds no trials",
            c.shard,
            spec.trials(),
            losloc::experiment::runner::CHUNK_SIZE,
            spec.trials(),
            spec.trials()
                .div_ceil(losloc::experiment::runner::CHUNK_SIZE)
        );
    }
    Ok(Plan {
        range,
        facts: shard
            .as_ref()
            .map_or_else(|| shard::scheduler_facts(&env), |c| c.facts.clone()),
        threads: threads(args),
    })
}

/// Runs the plan's trials with a progress bar, streaming trial rows to the CSV file.
fn execute(
    spec: &ExperimentSpec,
    plan: &Plan,
    args: &RunArgs,
    outputs: &Outputs,
    cancel: &'static std::sync::atomic::AtomicBool,
) -> Result<Accumulator, RunError> {
    let bar = Progress::new(plan.range.len(), args.quiet, log_every(args));
    let tick = |n: u64| bar.inc(n);
    let mut csv_writer = match outputs.csv.as_ref().map(Output::stream).transpose() {
        Ok(s) => s.map(|s| BufWriter::with_capacity(1 << 20, s)),
        Err(Failure::BrokenPipe) => {
            return Err(RunError::Io(std::io::ErrorKind::BrokenPipe.into()))
        }
        Err(e) => return Err(RunError::Io(std::io::Error::other(e.to_string()))),
    };
    let outcome = runner::run(
        spec,
        plan.range,
        RunOptions {
            threads: plan.threads,
            progress: Some(&tick),
            trials_out: csv_writer.as_mut().map(|w| w as &mut dyn Write),
            cancel: Some(cancel),
        },
    );
    bar.finish();
    outcome
}

/// The exit status of a run a signal stopped.
fn stopped_by() -> u8 {
    signals::exit_status(signals::received().unwrap_or(SIGINT))
}

/// "interrupted (SIGTERM)", naming the signal that stopped the run.
fn interruption() -> String {
    let name = match signals::received() {
        Some(SIGTERM) => "SIGTERM",
        Some(SIGHUP) => "SIGHUP",
        _ => "SIGINT",
    };
    format!("interrupted ({name})")
}

/// What the run left to write; `None` when a signal stopped it and nothing is to be written (the
/// temporary files are removed as they drop).
fn completed(
    outcome: Result<Accumulator, RunError>,
    range: TrialRange,
    args: &RunArgs,
    origin: &str,
    outputs: &Outputs,
    spec: &ExperimentSpec,
) -> Result<Option<Completed>, Failure> {
    match outcome {
        Ok(acc) => Ok(Some(Completed {
            acc,
            range,
            interrupted: false,
        })),
        Err(RunError::Cancelled {
            completed,
            accumulator,
        }) if args.partial_on_interrupt => {
            note!(
                "{}: writing a partial summary of trials {}..{}",
                interruption(),
                completed.start,
                completed.end
            );
            Ok(Some(Completed {
                acc: *accumulator,
                range: completed,
                interrupted: true,
            }))
        }
        Err(RunError::Cancelled { completed, .. }) => {
            note!(
                "{} after trials {}..{}: nothing written (--partial-on-interrupt keeps them)",
                interruption(),
                completed.start,
                completed.end
            );
            Ok(None)
        }
        Err(RunError::Io(e)) => {
            let what = outputs.csv.as_ref().map_or("--trials-out", Output::what);
            Err(stdio::write_failure(what, &e))
        }
        Err(e @ RunError::Threads(_)) => Err(Failure::Runtime(e.to_string())),
        Err(RunError::Pose { trial, error }) => {
            // Name the case (as the file does), not the trial it became.
            let case = spec.case_of_trial(trial).map(|(i, _)| i);
            Err(Failure::Usage(match case {
                Some(i) => format!("{origin}: poses.cases[{i}]: {error} (trial {trial})"),
                None => format!("{origin}: trial {trial}: {error}"),
            }))
        }
        Err(e) => Err(Failure::Usage(format!("{origin}: {e}"))),
    }
}

/// Writes the summary (and moves the trial rows into place), then, on a terminal, says what was
/// written.
fn write_summary(
    args: &RunArgs,
    spec: ExperimentSpec,
    plan: Plan,
    outputs: Outputs,
    done: Completed,
    wall_s: f64,
) -> Result<(), Failure> {
    let random = matches!(spec.poses, PoseSource::Random(_));
    let trials = done.range.len();
    let mut summary = Summary::build(spec, done.range, done.acc, random)?;
    summary.timing =
        (!args.no_timing).then(|| run_timing(wall_s, trials, plan.threads, plan.facts));
    if let Some(csv) = outputs.csv {
        csv.commit()?;
    }
    outputs.summary.write_all(summary.to_json()?.as_bytes())?;
    let Some(out) = args
        .output
        .as_deref()
        .filter(|_| progress::on_terminal(args.quiet))
    else {
        return Ok(());
    };
    let mut written = vec![out];
    written.extend(args.trials_out.as_deref());
    let it = &summary.iterations;
    stdio::to_stderr(&progress::end_of_run(
        &written,
        summary.trials,
        it.converged,
        it.mean,
        wall_s,
    ));
    Ok(())
}

/// The flags a sweep does not take.
fn check_sweep_flags(args: &RunArgs, origin: &str) -> Result<(), Failure> {
    if args.shard.is_some() || args.shard_count.is_some() || args.trials_out.is_some() {
        return Err(Failure::Usage(format!(
            "{origin}: has a [sweep]; --shard, --shard-count and --trials-out apply to single experiments"
        )));
    }
    if args.partial_on_interrupt {
        return Err(Failure::Usage(format!(
            "--partial-on-interrupt: {origin} has a [sweep], which cannot stop part-way (a signal \
             writes nothing); the flag applies to single experiments"
        )));
    }
    Ok(())
}

/// `losloc run` of an experiment with a `[sweep]`: one summary per point, in one file.
fn run_sweep(
    args: &RunArgs,
    origin: &str,
    spec: &ExperimentSpec,
    summary: Output,
) -> Result<u8, Failure> {
    let threads = threads(args);
    // A sweep cannot stop part-way: a stopping signal removes its temporary file and exits.
    signals::remove_and_exit_on_signal(summary.temp_path().into_iter().collect())
        .map_err(Failure::Runtime)?;
    if let Some(sig) = signals::received() {
        return Ok(signals::exit_status(sig));
    }
    let points = losloc::experiment::spec::sweep::points(spec);
    let total: u64 = points.iter().map(|p| p.spec.trials()).sum();
    let bar = Progress::new(total, args.quiet, log_every(args));
    let tick = |n: u64| bar.inc(n);
    let started = Instant::now();
    let mut out = losloc::experiment::sweep::run_sweep(spec, threads, Some(&tick))
        .map_err(|e| Failure::Usage(format!("{origin}: {e}")))?;
    bar.finish();
    let wall_s = started.elapsed().as_secs_f64();
    let env = |name: &str| std::env::var(name).ok();
    let facts = shard::scheduler_facts(&env);
    out.timing = (!args.no_timing).then(|| run_timing(wall_s, total, threads, facts));
    summary.write_all(out.to_json()?.as_bytes())?;
    Ok(0)
}

fn host_name() -> Option<String> {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

/// The `timing` block of a run of `trials` trials that took `wall_s` seconds.
fn run_timing(wall_s: f64, trials: u64, threads: usize, facts: BTreeMap<String, String>) -> Timing {
    let trials_per_s = if wall_s > 0.0 {
        trials as f64 / wall_s
    } else {
        0.0
    };
    Timing {
        wall_s,
        trials_per_s,
        threads,
        host: host_name(),
        facts,
    }
}
