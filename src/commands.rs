//! What each subcommand does, given its checked arguments.

use std::fmt;
use std::process::ExitCode;

use losloc::actuation::Actuation;
use losloc::io::write_atomic;
use losloc::localization::{LoopConfig, StartMode};
use losloc::report::TrialReport;
use losloc::{streams, Localizer, Pose};

use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::Instant;

use losloc::experiment::runner::{self, RunError, RunOptions, TrialContext};
use losloc::experiment::{ExperimentSpec, PoseSource};
use losloc::summary::{Summary, Timing, TrialRange};

use crate::cli::{Cli, Command, RunArgs, StartModeArg, TrialArgs};
use crate::progress;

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
    }
}

fn trial_localizer(args: &TrialArgs) -> Localizer {
    let mut loc = Localizer::paper();
    loc.actuation = Actuation {
        eta: args.eta,
        sigma_mm: args.sigma_um * 1e-3,
    };
    loc.config = LoopConfig {
        tolerance_mm: args.tolerance_mm,
        tolerance_deg: args.tolerance_deg,
        max_iterations: args.iterations.unwrap_or(args.max_iterations) as usize,
        run_all: args.iterations.is_some(),
        start_mode: match args.start_mode {
            StartModeArg::Exact => StartMode::Exact,
            StartModeArg::FromHome => StartMode::FromHome,
        },
    };
    loc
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
    let (loc, start, desired, mut rng) = match &args.from_experiment {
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
                poses.start,
                poses.desired,
                streams::noise_rng(spec.seed, index),
            )
        }
        None => {
            let loc = trial_localizer(&args);
            let start = args
                .start
                .map(Pose)
                .unwrap_or_else(|| loc.mechanism.home_pose());
            let desired = Pose(args.desired.unwrap_or_default());
            (loc, start, desired, streams::noise_rng(args.seed, 0))
        }
    };
    let mut records = Vec::new();
    let result = loc
        .run(&start, &desired, &mut rng, &mut records)
        .map_err(|e| {
            let flag = match e {
                losloc::localization::PoseError::StartUnreachable(_) => {
                    format!("--start {}", fmt_pose(&start.0))
                }
                _ => format!("--desired {}", fmt_pose(&desired.0)),
            };
            Failure::Usage(format!("{flag}: {e}"))
        })?;
    let report = TrialReport::new(&start, &desired, &result, &records, |o| {
        loc.config.within_tolerance(o)
    });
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
    losloc::io::temp_beside(path).map_err(|e| {
        Failure::Usage(format!(
            "{flag} {}: cannot write there: {e}",
            path.display()
        ))
    })
}

fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<(), Failure> {
    losloc::io::persist(tmp, path).map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))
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
    spec.validate().map_err(|e| Failure::Usage(e.to_string()))?;
    let range = TrialRange {
        start: 0,
        end: spec.trials(),
    };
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
    let bar = progress::bar(range.len(), args.quiet);
    let tick = |n: u64| bar.inc(n);
    let mut csv_writer = csv_tmp
        .as_ref()
        .map(|t| BufWriter::with_capacity(1 << 20, t.as_file()));
    let started = Instant::now();
    let acc = runner::run(
        &spec,
        range,
        RunOptions {
            threads,
            progress: Some(&tick),
            trials_out: csv_writer.as_mut().map(|w| w as &mut dyn Write),
            cancel: None,
        },
    )
    .map_err(|e| match e {
        RunError::Io(_) | RunError::Threads(_) => Failure::Runtime(e.to_string()),
        _ => Failure::Usage(format!("{origin}: {e}")),
    })?;
    let wall_s = started.elapsed().as_secs_f64();
    bar.finish_and_clear();
    drop(csv_writer);
    let random = matches!(spec.poses, PoseSource::Random(_));
    let mut summary = Summary::build(spec, range, acc, random);
    summary.timing = Some(Timing {
        wall_s,
        trials_per_s: if wall_s > 0.0 {
            range.len() as f64 / wall_s
        } else {
            0.0
        },
        threads,
        host: host_name(),
        facts: Default::default(),
    });
    let json = summary.to_json();
    if let (Some(tmp), Some(path)) = (csv_tmp, &args.trials_out) {
        persist(tmp, path)?;
    }
    match (summary_tmp, &args.output) {
        (Some(mut tmp), Some(path)) => {
            tmp.write_all(json.as_bytes())
                .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))?;
            persist(tmp, path)?;
        }
        _ => print!("{json}"),
    }
    Ok(ExitCode::SUCCESS)
}
