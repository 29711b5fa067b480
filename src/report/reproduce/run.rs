//! Running an experiment trial by trial, keeping each trial's result and offsets: the batch runner
//! ([`crate::experiment::runner::run`], its own pool of `threads`) with a sink that keeps every
//! row ([`KeepRows`]), so the trials and the accumulator are the batch's (same trials, same
//! streams, exact merge).

use crate::experiment::rows::KeepRows;
pub use crate::experiment::rows::TrialRecord;
use crate::experiment::runner::{self, RunError, RunOptions};
use crate::experiment::ExperimentSpec;
use crate::summary::{Summary, TrialRange};

/// Every trial of an experiment and its summary.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// The summary of all trials (as `losloc run` writes it, without `timing`).
    pub summary: Summary<ExperimentSpec>,
    /// The trials, in index order.
    pub trials: Vec<TrialRecord>,
}

/// Runs every trial of `spec` on `threads` worker threads (0: all cores), keeping each trial.
pub fn run_all(spec: &ExperimentSpec, threads: usize) -> Result<RunRecord, RunError> {
    let range = TrialRange {
        start: 0,
        end: spec.trials(),
    };
    let mut keep = KeepRows::default();
    let opts = RunOptions {
        threads,
        progress: None,
        rows: Some(&mut keep),
        cancel: None,
    };
    let acc = runner::run(spec, range, opts)?;
    Ok(RunRecord {
        summary: Summary::build(spec.clone(), range, acc, spec.random_poses())?,
        trials: keep.trials,
    })
}
