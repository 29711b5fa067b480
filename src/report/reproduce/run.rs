//! Running an experiment trial by trial, keeping each trial's result and offsets (the batch runner
//! keeps only aggregates): the trials run in parallel chunks and come back in index order, and the
//! accumulator is the one [`crate::experiment::runner::run`] builds (same trials, same streams,
//! exact merge).

use rayon::prelude::*;

use crate::experiment::runner::{RunError, TrialContext};
use crate::experiment::{ExperimentSpec, PoseSource};
use crate::localization::{IterationRecord, Observer, TrialResult};
use crate::summary::{Accumulator, Summary, TrialRange};

/// Trials per parallel chunk.
const CHUNK: u64 = 250;

/// One trial: its result and the offset `P_est,k - P_d` of every measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRecord {
    /// The trial's result.
    pub result: TrialResult,
    /// Offsets of measurements 1, 2, ... (mm, deg).
    pub offsets: Vec<[f64; 6]>,
}

/// Every trial of an experiment and its summary.
#[derive(Clone, Debug)]
pub struct RunRecord {
    /// The summary of all trials (as `losloc run` writes it, without `timing`).
    pub summary: Summary<ExperimentSpec>,
    /// The trials, in index order.
    pub trials: Vec<TrialRecord>,
}

/// Keeps the offset of every measurement of a trial.
#[derive(Default)]
struct Offsets(Vec<[f64; 6]>);

impl Observer for Offsets {
    fn iteration(&mut self, r: &IterationRecord) {
        self.0.push(r.offset);
    }
}

/// Trials `range`, each run as the batch runs it ([`TrialContext::run_trial`]), kept.
fn run_chunk(
    ctx: &TrialContext<'_>,
    range: std::ops::Range<u64>,
) -> Result<(Accumulator, Vec<TrialRecord>), RunError> {
    let mut acc = Accumulator::default();
    let mut out = Vec::with_capacity((range.end - range.start) as usize);
    for i in range {
        let mut offsets = Offsets::default();
        let (_, result) = ctx.run_trial(i, &mut acc, &mut offsets)?;
        out.push(TrialRecord {
            result,
            offsets: offsets.0,
        });
    }
    Ok((acc, out))
}

/// Runs every trial of `spec` (all cores), keeping each trial.
pub fn run_all(spec: &ExperimentSpec) -> Result<RunRecord, RunError> {
    let ctx = TrialContext::new(spec);
    let n = spec.trials();
    let starts: Vec<u64> = (0..n.div_ceil(CHUNK)).map(|c| c * CHUNK).collect();
    let parts: Vec<Result<(Accumulator, Vec<TrialRecord>), RunError>> = starts
        .par_iter()
        .map(|&s| run_chunk(&ctx, s..(s + CHUNK).min(n)))
        .collect();
    let mut acc = Accumulator::default();
    let mut trials = Vec::with_capacity(n as usize);
    for part in parts {
        let (a, t) = part?;
        acc.merge(&a);
        trials.extend(t);
    }
    let random = matches!(spec.poses, PoseSource::Random(_));
    let range = TrialRange { start: 0, end: n };
    Ok(RunRecord {
        summary: Summary::build(spec.clone(), range, acc, random)?,
        trials,
    })
}
