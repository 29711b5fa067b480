//! What each subcommand does, given its checked arguments: one file per subcommand, and the
//! failure every one of them reports.

mod calibrate;
mod campaign;
mod check;
mod design;
mod merge;
pub mod output;
mod plot;
mod reproduce;
mod run;
mod terminal;
mod trial;

use std::fmt;
use std::path::Path;

use losloc::experiment::sweep::SweepSummary;
use losloc::experiment::ExperimentSpec;
use losloc::report::read::ReadError;
use losloc::summary::{experiment_hash, Engine};

use crate::cli::{Cli, Command};

/// A failure of a command: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum Failure {
    /// Bad input: a flag, a file, a value.
    Usage(String),
    /// Something failed while running (I/O).
    Runtime(String),
    /// An output was a pipe that its reader closed: the command ends quietly (exit 141, as a
    /// process ended by SIGPIPE).
    BrokenPipe,
}

impl Failure {
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::Usage(_) => 2,
            Failure::Runtime(_) => 1,
            Failure::BrokenPipe => crate::stdio::BROKEN_PIPE_STATUS,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Usage(m) | Failure::Runtime(m) => f.write_str(m),
            Failure::BrokenPipe => f.write_str("broken pipe"),
        }
    }
}

/// A summary that cannot be read is bad input.
/// A summary that does not serialize (a broken invariant, not bad input).
impl From<serde_json::Error> for Failure {
    fn from(e: serde_json::Error) -> Failure {
        Failure::Runtime(format!("cannot serialize the summary: {e}"))
    }
}

impl From<ReadError> for Failure {
    fn from(e: ReadError) -> Failure {
        Failure::Usage(e.to_string())
    }
}

/// Bad input, in the words of the library's error.
fn usage(e: impl fmt::Display) -> Failure {
    Failure::Usage(e.to_string())
}

/// The experiment at `path`, or the embedded default experiment.
fn load_spec(path: Option<&Path>) -> Result<ExperimentSpec, Failure> {
    match path {
        Some(p) => ExperimentSpec::from_file(p).map_err(usage),
        None => Ok(ExperimentSpec::default_experiment()),
    }
}

/// The experiment at `path`, of one machine: a `[sweep]` is refused (`command` names the
/// command that needs one experiment).
fn load_one_spec(path: &Path, command: &'static str) -> Result<ExperimentSpec, Failure> {
    let spec = load_spec(Some(path))?;
    losloc::experiment::calibration::one_machine(&spec, command)
        .map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))?;
    Ok(spec)
}

/// Runs the command.
/// Refuses a summary that `merge` would refuse: when written by this engine, its
/// `experiment_hash` must match its experiment and its statistics follow from its `state`
/// ([`losloc::report::merge::read_part`]). Another engine's summary cannot be re-derived here,
/// and is only read (its keys unique, its shape a summary's).
fn validate_summary(name: &str, text: &str, engine: &Engine) -> Result<(), Failure> {
    if *engine == Engine::current() {
        losloc::report::merge::read_part(name, text).map_err(usage)?;
    }
    Ok(())
}

/// Refuses a sweep summary whose points' `experiment_hash` do not match their experiments (its
/// points hold no state to re-derive their statistics from).
fn validate_sweep(name: &str, sweep: &SweepSummary) -> Result<(), Failure> {
    if sweep.engine != Engine::current() {
        return Ok(());
    }
    for (i, p) in sweep.points.iter().enumerate() {
        let s = &p.summary;
        let hash = experiment_hash(&s.engine, &s.experiment)
            .map_err(|e| Failure::Usage(format!("{name}: points[{i}]: cannot hash: {e}")))?;
        if hash != s.experiment_hash {
            return Err(Failure::Usage(format!(
                "{name}: points[{i}]: its experiment_hash does not match its experiment (edited?)"
            )));
        }
    }
    Ok(())
}

/// Runs the command; its exit status.
pub fn run(cli: Cli) -> Result<u8, Failure> {
    match cli.command {
        Command::Trial(args) => trial::trial(args),
        Command::Run(args) => run::run(args),
        Command::Merge(args) => merge::merge(args),
        Command::Check(args) => check::check(args),
        Command::Plot(args) => plot::plot(args),
        Command::Reproduce(args) => reproduce::reproduce(args),
        Command::Design(args) => design::design(args),
        Command::Campaign(args) => campaign::campaign(args),
        Command::Calibrate(args) => calibrate::calibrate(args),
    }
}
