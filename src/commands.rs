//! What each subcommand does, given its checked arguments.

use std::fmt;
use std::process::ExitCode;

use losloc::localization::StartMode;
use losloc::report::io::write_atomic;
use losloc::report::trial::TrialOptions;
use losloc::Pose;

use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use losloc::experiment::runner::{self, RunError, RunOptions, TrialContext};
use losloc::experiment::shard;
use losloc::experiment::{ExperimentSpec, PoseSource, SpecError};
use losloc::report::{check as checks, merge as merging};
use losloc::summary::{Summary, Timing, TrialRange};

use crate::cli::{CheckArgs, Cli, Command, MergeArgs, RunArgs, StartModeArg, TrialArgs};
use crate::progress::{self, Progress};
use crate::signals;
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

/// A failure of a command: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum Failure {
    /// Bad input: a flag, a file, a value.
    Usage(String),
    /// Something failed while running (I/O).
    Runtime(String),
}

impl Failure {
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Usage(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Usage(m) | Failure::Runtime(m) => f.write_str(m),
        }
    }
}

pub fn run(cli: Cli) -> Result<ExitCode, Failure> {
    match cli.command {
        Command::Trial(args) => trial(args),
        Command::Run(args) => run_experiment(args),
        Command::Merge(args) => merge(args),
        Command::Check(args) => check(args),
        Command::Plot(args) => crate::commands_extra::plot(args),
        Command::Reproduce(args) => crate::commands_extra::reproduce(args),
    }
}

/// The trial options of `losloc trial`'s flags.
fn trial_options(args: &TrialArgs) -> TrialOptions {
    TrialOptions {
        eta: args.eta,
        sigma_um: args.sigma_um,
        max_iterations: args.max_iterations,
        iterations: args.iterations,
        start_mode: match args.start_mode {
            StartModeArg::Exact => StartMode::Exact,
            StartModeArg::FromHome => StartMode::FromHome,
        },
        tolerance_mm: args.tolerance_mm,
        tolerance_deg: args.tolerance_deg,
        method: args.estimator.method(),
        targets_mm: args.targets.as_ref().map(|t| t.targets.as_slice().to_vec()),
        psd_noise_um: args.psd_noise_um,
        psd_resolution_um: args.psd_resolution_um,
        pointing_noise_urad: args.pointing_noise_urad,
        readings_per_ray: args.readings_per_ray,
    }
}

/// The sensing set-up and estimator of `losloc trial`'s flags, as the keys of an experiment (so
/// that the flags map to the library as `[sensing]` and `[estimator]` do), checked by the
/// experiment's rules.
fn trial_setup(args: &TrialArgs, opts: &TrialOptions) -> Result<ExperimentSpec, Failure> {
    losloc::report::trial::setup(opts, "losloc trial").map_err(|e| match (&e, &args.targets) {
        (
            SpecError::Invalid {
                path,
                value,
                reason,
                ..
            },
            Some(t),
        ) if path.starts_with("sensing.targets_mm") => Failure::Usage(format!(
            "--targets {}: expands to {path} = {value}: {reason}",
            t.pattern
        )),
        _ => Failure::Usage(e.to_string()),
    })
}

fn fmt_pose(p: &[f64; 6]) -> String {
    p.iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn load_spec(path: Option<&Path>) -> Result<ExperimentSpec, Failure> {
    match path {
        Some(p) => ExperimentSpec::from_file(p).map_err(|e| Failure::Usage(e.to_string())),
        None => Ok(ExperimentSpec::default_experiment()),
    }
}

fn trial(args: TrialArgs) -> Result<ExitCode, Failure> {
    let (loc, start, desired, (seed, stream_index), setup) = match &args.from_experiment {
        Some(path) => {
            let spec = load_spec(Some(path))?;
            let index = args.index.unwrap_or(0);
            if index >= spec.trials() {
                return Err(Failure::Usage(format!(
                    "--index {index}: {} has {} trials (0..{})",
                    path.display(),
                    spec.trials(),
                    spec.trials()
                )));
            }
            let ctx = TrialContext::new(&spec);
            let poses = ctx
                .poses(index)
                .map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))?;
            (
                ctx.localizer,
                poses.input.start,
                poses.input.desired,
                (spec.seed, index),
                losloc::report::trial::report_setup(&spec),
            )
        }
        None => {
            let opts = trial_options(&args);
            let spec = trial_setup(&args, &opts)?;
            let loc = losloc::report::trial::localizer(&opts, &spec);
            let start = args
                .start
                .map(Pose)
                .unwrap_or_else(|| loc.mechanism.home_pose());
            let desired = Pose(args.desired.unwrap_or_default());
            (
                loc,
                start,
                desired,
                (args.seed, 0),
                losloc::report::trial::report_setup(&spec),
            )
        }
    };
    // The batch's streams, so that a trial replays exactly as in `losloc run`.
    let mut report = losloc::report::trial::run(&loc, &start, &desired, seed, stream_index)
        .map_err(|e| {
            let flag = match e {
                losloc::localization::PoseError::StartUnreachable(_) => {
                    format!("--start {}", fmt_pose(&start.0))
                }
                _ => format!("--desired {}", fmt_pose(&desired.0)),
            };
            Failure::Usage(format!("{flag}: {e}"))
        })?;
    report.setup = setup;
    if let Some(path) = &args.plot {
        crate::commands_extra::write_trial_plot(path, &report, &loc.config)?;
    }
    let text = if args.json {
        let mut s =
            serde_json::to_string_pretty(&report).map_err(|e| Failure::Runtime(e.to_string()))?;
        s.push('\n');
        s
    } else {
        report.render_table()
    };
    if let Some(path) = &args.output {
        write_atomic(path, text.as_bytes())
            .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))?;
    }
    print!("{text}");
    Ok(ExitCode::SUCCESS)
}

fn temp_beside(path: &Path, flag: &str) -> Result<tempfile::NamedTempFile, Failure> {
    losloc::report::io::temp_beside(path).map_err(|e| {
        Failure::Usage(format!(
            "{flag} {}: cannot write there: {e}",
            path.display()
        ))
    })
}

fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<(), Failure> {
    losloc::report::io::persist(tmp, path)
        .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))
}

fn host_name() -> Option<String> {
    std::fs::read_to_string("/etc/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

fn run_experiment(args: RunArgs) -> Result<ExitCode, Failure> {
    let origin = args
        .experiment
        .as_ref()
        .map_or("<embedded default>".to_string(), |p| {
            p.display().to_string()
        });
    // Before any temporary file exists: from here a stopping signal only sets a flag.
    let cancel = signals::install().map_err(Failure::Runtime)?;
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
    spec.validate_as(&origin).map_err(|e| {
        // An override that breaks a rule is the flag's fault, not the file's.
        match (e.path(), args.seed, args.trials) {
            (Some("seed"), Some(v), _) => Failure::Usage(format!("--seed {v}: {e}")),
            (Some("trials"), _, Some(v)) => Failure::Usage(format!("--trials {v}: {e}")),
            _ => Failure::Usage(e.to_string()),
        }
    })?;
    check_outputs(&args)?;
    if spec.sweep.is_some() {
        return run_sweep(&args, &origin, &spec);
    }
    let env = |name: &str| std::env::var(name).ok();
    let shard = shard::choose(args.shard, args.shard_count, &env)
        .map_err(|e| Failure::Usage(e.to_string()))?;
    let facts = shard
        .as_ref()
        .map_or_else(|| shard::scheduler_facts(&env), |c| c.facts.clone());
    let range = shard.as_ref().map_or(
        TrialRange {
            start: 0,
            end: spec.trials(),
        },
        |c| c.shard.range(spec.trials()),
    );
    let summary_tmp = args
        .output
        .as_ref()
        .map(|p| temp_beside(p, "-o"))
        .transpose()?;
    let csv_tmp = args
        .trials_out
        .as_ref()
        .map(|p| temp_beside(p, "--trials-out"))
        .transpose()?;
    let threads = args
        .threads
        .map_or_else(rayon::current_num_threads, |t| t as usize);
    let bar = Progress::new(range.len(), args.quiet, log_every(&args));
    let tick = |n: u64| bar.inc(n);
    let mut csv_writer = csv_tmp
        .as_ref()
        .map(|t| BufWriter::with_capacity(1 << 20, t.as_file()));
    let started = Instant::now();
    let outcome = runner::run(
        &spec,
        range,
        RunOptions {
            threads,
            progress: Some(&tick),
            trials_out: csv_writer.as_mut().map(|w| w as &mut dyn Write),
            cancel: Some(cancel),
        },
    );
    bar.finish();
    drop(csv_writer);
    let stopped_by = || signals::exit_status(signals::received().unwrap_or(SIGINT));
    let (acc, range, interrupted) = match outcome {
        Ok(acc) => (acc, range, false),
        Err(RunError::Cancelled {
            completed,
            accumulator,
        }) if args.partial_on_interrupt => {
            eprintln!(
                "{}: writing a partial summary of trials {}..{}",
                interruption(),
                completed.start,
                completed.end
            );
            (*accumulator, completed, true)
        }
        Err(RunError::Cancelled { completed, .. }) => {
            // The temporary files are removed as they drop.
            eprintln!(
                "{} after trials {}..{}: nothing written (--partial-on-interrupt keeps them)",
                interruption(),
                completed.start,
                completed.end
            );
            return Ok(ExitCode::from(stopped_by()));
        }
        Err(e @ (RunError::Io(_) | RunError::Threads(_))) => {
            return Err(Failure::Runtime(e.to_string()))
        }
        Err(e) => return Err(Failure::Usage(format!("{origin}: {e}"))),
    };
    let wall_s = started.elapsed().as_secs_f64();
    let random = matches!(spec.poses, PoseSource::Random(_));
    let mut summary = Summary::build(spec, range, acc, random);
    summary.timing = (!args.no_timing).then(|| run_timing(wall_s, range.len(), threads, facts));
    let json = summary.to_json();
    if let (Some(tmp), Some(path)) = (csv_tmp, &args.trials_out) {
        persist(tmp, path)?;
    }
    emit(&json, summary_tmp, args.output.as_deref())?;
    if let Some(out) = args
        .output
        .as_deref()
        .filter(|_| progress::on_terminal(args.quiet))
    {
        let mut written = vec![out];
        written.extend(args.trials_out.as_deref());
        eprint!(
            "{}",
            progress::end_of_run(
                &written,
                summary.trials,
                summary.iterations.converged,
                summary.iterations.mean,
                wall_s
            )
        );
    }
    Ok(if interrupted {
        ExitCode::from(stopped_by())
    } else {
        ExitCode::SUCCESS
    })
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

fn log_every(args: &RunArgs) -> Option<Duration> {
    args.log_every.map(Duration::from_secs)
}

/// Output paths that cannot work, caught before the batch starts.
fn check_outputs(args: &RunArgs) -> Result<(), Failure> {
    for (flag, path) in [("-o", &args.output), ("--trials-out", &args.trials_out)] {
        if let Some(p) = path {
            if p.is_dir() {
                return Err(Failure::Usage(format!(
                    "{flag} {}: is a directory",
                    p.display()
                )));
            }
        }
    }
    if let (Some(a), Some(b)) = (&args.output, &args.trials_out) {
        let same =
            a == b || matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y);
        if same {
            return Err(Failure::Usage(format!(
                "-o {} and --trials-out {}: the summary and the trial rows need two different files",
                a.display(),
                b.display()
            )));
        }
    }
    Ok(())
}

/// `losloc run` of an experiment with a `[sweep]`: one summary per point, in one file.
fn run_sweep(args: &RunArgs, origin: &str, spec: &ExperimentSpec) -> Result<ExitCode, Failure> {
    if args.shard.is_some() || args.shard_count.is_some() || args.trials_out.is_some() {
        return Err(Failure::Usage(format!(
            "{origin}: has a [sweep]; --shard, --shard-count and --trials-out apply to single experiments"
        )));
    }
    let summary_tmp = args
        .output
        .as_ref()
        .map(|p| temp_beside(p, "-o"))
        .transpose()?;
    let threads = args
        .threads
        .map_or_else(rayon::current_num_threads, |t| t as usize);
    // A sweep cannot stop part-way: a stopping signal removes its temporary file and exits.
    signals::remove_and_exit_on_signal(summary_tmp.iter().map(|t| t.path().to_owned()).collect())
        .map_err(Failure::Runtime)?;
    if let Some(sig) = signals::received() {
        return Ok(ExitCode::from(signals::exit_status(sig)));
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
    let json = out.to_json();
    emit(&json, summary_tmp, args.output.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

/// The `timing` block of a run of `trials` trials that took `wall_s` seconds.
fn run_timing(
    wall_s: f64,
    trials: u64,
    threads: usize,
    facts: std::collections::BTreeMap<String, String>,
) -> Timing {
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

/// Writes `text` through the temporary file prepared for `path` (then renamed), or to stdout.
fn emit(
    text: &str,
    tmp: Option<tempfile::NamedTempFile>,
    path: Option<&Path>,
) -> Result<(), Failure> {
    match (tmp, path) {
        (Some(mut tmp), Some(path)) => {
            tmp.write_all(text.as_bytes())
                .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))?;
            persist(tmp, path)
        }
        _ => {
            print!("{text}");
            Ok(())
        }
    }
}

fn read_input(path: &Path) -> Result<String, Failure> {
    std::fs::read_to_string(path).map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))
}

fn merge(args: MergeArgs) -> Result<ExitCode, Failure> {
    let tmp = args
        .output
        .as_ref()
        .map(|p| temp_beside(p, "-o"))
        .transpose()?;
    // A stopping signal while the inputs are read removes the temporary file and exits.
    signals::remove_and_exit_on_signal(tmp.iter().map(|t| t.path().to_owned()).collect())
        .map_err(Failure::Runtime)?;
    let mut merger = merging::Merger::new();
    for p in &args.inputs {
        let part = merging::read_part(&p.display().to_string(), &read_input(p)?).map_err(usage)?;
        merger.add(&part).map_err(usage)?;
    }
    let summary = merger.finish(args.allow_partial).map_err(usage)?;
    if !summary.missing_ranges.is_empty() {
        eprintln!(
            "warning: partial merge: no summary covers trials {} (listed under missing_ranges)",
            merging::describe_ranges(&summary.missing_ranges)
        );
    }
    let json = summary.to_json();
    emit(&json, tmp, args.output.as_deref())?;
    Ok(ExitCode::SUCCESS)
}

fn usage(e: impl fmt::Display) -> Failure {
    Failure::Usage(e.to_string())
}

fn check(args: CheckArgs) -> Result<ExitCode, Failure> {
    let load = |p: &Path| checks::read(&p.display().to_string(), &read_input(p)?).map_err(usage);
    let summary = load(&args.summary)?;
    let golden = load(&args.against)?;
    let tol = checks::Tolerances {
        z: args.z,
        sigmas: args.sigmas,
        quantile_rtol: args.quantile_rtol,
    };
    let report = checks::check(&summary, &golden, tol, args.statistical).map_err(usage)?;
    print!("{}", report.render(args.all));
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
