//! `losloc run`: an experiment's batch (or the whole of a shard of it, or every point of its
//! `[sweep]`) and its JSON summary, written atomically; a stopping signal writes a partial summary
//! or nothing.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;
use std::time::Duration;

use losloc::experiment::app::{self, AppError, Overrides, Request};
use losloc::experiment::rows::{CsvRows, RowSink};
use losloc::experiment::runner::RunError;
use losloc::experiment::shard::{self, ShardChoice};
use losloc::experiment::ExperimentSpec;
use losloc::summary::Summary;
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

use super::output::{self, Dest, Output};
use super::terminal::{self, Mode};
use super::{load_spec, usage, Failure};
use crate::cli::RunArgs;
use crate::progress::{self, Progress};
use crate::signals;
use crate::stdio::{self, note};

/// The shard of a single experiment's run, and with how many threads.
struct Plan {
    shard: Option<ShardChoice>,
    /// The scheduler's facts, for `timing.facts` when no shard was chosen.
    facts: BTreeMap<String, String>,
    threads: usize,
}

/// The run's outputs, checked before it starts.
struct Outputs {
    summary: Output,
    csv: Option<Output>,
}

/// What a run left to write: the summary of the trials it completed, and whether a signal
/// stopped it.
struct Completed {
    summary: Summary<ExperimentSpec>,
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
    let mode = terminal::mode(
        args.output.as_deref(),
        args.json,
        &spec,
        args.experiment.as_deref(),
    );
    if spec.sweep.is_some() {
        check_sweep_flags(&args, &origin)?;
        let outputs = outputs(&args, &mode)?;
        return run_sweep(&args, &origin, &spec, outputs.summary, &mode);
    }
    let plan = plan(&args, &spec)?;
    let outputs = outputs(&args, &mode)?;
    let outcome = execute(&spec, plan, &args, &outputs, cancel);
    let Some(done) = completed(outcome, &args, &origin, &outputs, &spec)? else {
        return Ok(stopped_by());
    };
    let interrupted = done.interrupted;
    write_summary(&args, &origin, outputs, done, &mode)?;
    Ok(if interrupted { stopped_by() } else { 0 })
}

/// The experiment with the flags' overrides, checked; a rule an override breaks is the flag's
/// fault, not the file's.
fn resolved_spec(args: &RunArgs, origin: &str) -> Result<ExperimentSpec, Failure> {
    let spec = load_spec(args.experiment.as_deref())?;
    let overrides = Overrides {
        trials: args.trials,
        seed: args.seed,
    };
    app::resolve(spec, origin, overrides).map_err(|e| match e {
        AppError::Option {
            option,
            value,
            reason,
        } => Failure::Usage(format!("--{} {value}: {reason}", option.name())),
        e => usage(e),
    })
}

fn threads(args: &RunArgs) -> Result<usize, Failure> {
    app::threads(args.threads.map(u64::from)).map_err(usage)
}

fn log_every(args: &RunArgs) -> Option<Duration> {
    args.log_every.map(Duration::from_secs)
}

/// The summary's and the trial rows' destinations, checked against the experiment file and each
/// other (the default `runs/NAME.json` of a terminal made first: see [`terminal`]).
fn outputs(args: &RunArgs, mode: &Mode) -> Result<Outputs, Failure> {
    let summary = match mode {
        Mode::Report {
            file,
            default: true,
        } => {
            terminal::make_runs_dir(file)?;
            Dest::new("the default output", file)
        }
        _ => output::or_stdout("-o", args.output.as_deref()),
    };
    let mut dests = vec![summary];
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
    let range = app::trial_range(spec, shard.as_ref());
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
        facts: match shard {
            Some(_) => BTreeMap::new(),
            None => shard::scheduler_facts(&env),
        },
        shard,
        threads: threads(args)?,
    })
}

/// Runs the plan's trials with a progress bar, streaming trial rows to the CSV file.
fn execute(
    spec: &ExperimentSpec,
    plan: Plan,
    args: &RunArgs,
    outputs: &Outputs,
    cancel: &'static std::sync::atomic::AtomicBool,
) -> Result<Summary<ExperimentSpec>, AppError> {
    let range = app::trial_range(spec, plan.shard.as_ref());
    let bar = Progress::new(range.len(), args.quiet, log_every(args));
    let tick = |n: u64| bar.inc(n);
    let mut csv_writer = match outputs.csv.as_ref().map(Output::stream).transpose() {
        Ok(s) => s.map(|s| CsvRows::new(BufWriter::with_capacity(1 << 20, s))),
        Err(Failure::BrokenPipe) => {
            return Err(AppError::Run(RunError::Io(
                std::io::ErrorKind::BrokenPipe.into(),
            )))
        }
        Err(e) => {
            return Err(AppError::Run(RunError::Io(std::io::Error::other(
                e.to_string(),
            ))))
        }
    };
    let outcome = app::run(
        spec.clone(),
        Request {
            threads: plan.threads,
            shard: plan.shard,
            facts: plan.facts,
            progress: Some(&tick),
            rows: csv_writer.as_mut().map(|w| w as &mut dyn RowSink),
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
    outcome: Result<Summary<ExperimentSpec>, AppError>,
    args: &RunArgs,
    origin: &str,
    outputs: &Outputs,
    spec: &ExperimentSpec,
) -> Result<Option<Completed>, Failure> {
    let e = match outcome {
        Ok(summary) => {
            return Ok(Some(Completed {
                summary,
                interrupted: false,
            }))
        }
        Err(AppError::Cancelled { partial }) if args.partial_on_interrupt => {
            let completed = partial.trial_range;
            note!(
                "{}: writing a partial summary of trials {}..{}",
                interruption(),
                completed.start,
                completed.end
            );
            return Ok(Some(Completed {
                summary: *partial,
                interrupted: true,
            }));
        }
        Err(AppError::Cancelled { partial }) => {
            let completed = partial.trial_range;
            note!(
                "{} after trials {}..{}: nothing written (--partial-on-interrupt keeps them)",
                interruption(),
                completed.start,
                completed.end
            );
            return Ok(None);
        }
        Err(AppError::Run(e)) => e,
        Err(e) => return Err(usage(e)),
    };
    match e {
        RunError::Json(e) => Err(Failure::from(e)),
        RunError::Io(e) => {
            let what = outputs.csv.as_ref().map_or("--trials-out", Output::what);
            Err(stdio::write_failure(what, &e))
        }
        e @ RunError::Threads(_) => Err(Failure::Runtime(e.to_string())),
        RunError::Pose { trial, error } => {
            // Name the case (as the file does), not the trial it became.
            let case = spec.case_of_trial(trial).map(|(i, _)| i);
            Err(Failure::Usage(match case {
                Some(i) => format!("{origin}: poses.cases[{i}]: {error} (trial {trial})"),
                None => format!("{origin}: trial {trial}: {error}"),
            }))
        }
        e => Err(Failure::Usage(format!("{origin}: {e}"))),
    }
}

/// Writes the summary (and moves the trial rows into place), then, on a terminal, says what was
/// written: the short report on stdout ([`terminal`]), or the end-of-run lines on stderr.
fn write_summary(
    args: &RunArgs,
    origin: &str,
    outputs: Outputs,
    done: Completed,
    mode: &Mode,
) -> Result<(), Failure> {
    let mut summary = done.summary;
    let wall_s = summary.timing.as_ref().map_or(0.0, |t| t.wall_s);
    if args.no_timing {
        summary.timing = None;
    }
    if let Some(csv) = outputs.csv {
        csv.commit()?;
    }
    outputs.summary.write_all(summary.to_json()?.as_bytes())?;
    if let Mode::Report { file, .. } = mode {
        if args.quiet {
            return Ok(());
        }
        return stdio::to_stdout(terminal::report(&summary, origin, file).as_bytes());
    }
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
    mode: &Mode,
) -> Result<u8, Failure> {
    let threads = threads(args)?;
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
    let env = |name: &str| std::env::var(name).ok();
    let request = Request {
        threads,
        facts: shard::scheduler_facts(&env),
        progress: Some(&tick),
        ..Request::default()
    };
    let mut out =
        app::run_sweep(spec, request).map_err(|e| Failure::Usage(format!("{origin}: {e}")))?;
    bar.finish();
    if args.no_timing {
        out.timing = None;
    }
    summary.write_all(out.to_json()?.as_bytes())?;
    if let Mode::Report { file, .. } = mode {
        if !args.quiet {
            stdio::to_stdout(terminal::sweep_report(&out, origin, file).as_bytes())?;
        }
    }
    Ok(0)
}
