//! The sweep runner: every point of an experiment's `[sweep]` (see [`super::spec::sweep`]) run
//! over all its trials, and the summary of the whole sweep.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::runner::{self, RunError, RunOptions};
use super::spec::sweep::{points, SweepValue};
use super::spec::ExperimentSpec;
use crate::summary::map::MapState;
use crate::summary::{Engine, Summary, Timing, TrialRange, SCHEMA_VERSION};

/// One point of a sweep's output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPointSummary {
    /// Parameter name -> value at this point.
    pub values: BTreeMap<String, SweepValue>,
    /// The summary of the experiment at this point (its `state` is left empty: sweep points are
    /// not merged).
    pub summary: Summary<ExperimentSpec>,
}

/// What `losloc run` writes for an experiment with a `[sweep]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Version of the summary layout.
    pub schema_version: u32,
    /// The engine.
    pub engine: Engine,
    /// The experiment, with its sweep.
    pub experiment: ExperimentSpec,
    /// One summary per point, in expansion order.
    pub points: Vec<SweepPointSummary>,
    /// Non-deterministic facts of the whole run.
    pub timing: Option<Timing>,
}

impl SweepSummary {
    /// Pretty JSON with a trailing newline.
    ///
    /// # Errors
    /// When the summary does not serialize.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        crate::summary::pretty_json(self)
    }
}

/// Runs every point of the experiment's sweep over all its trials (`threads`: 0 for all cores;
/// `progress` is told of each finished chunk, across points).
pub fn run_sweep(
    spec: &ExperimentSpec,
    threads: usize,
    progress: Option<&(dyn Fn(u64) + Sync)>,
) -> Result<SweepSummary, RunError> {
    run_sweep_cancellable(spec, threads, progress, None)
}

/// [`run_sweep`] that stops at the next wave of the point running when `cancel` is set
/// ([`RunError::Cancelled`], whose range and statistics are those of that point alone).
pub fn run_sweep_cancellable(
    spec: &ExperimentSpec,
    threads: usize,
    progress: Option<&(dyn Fn(u64) + Sync)>,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<SweepSummary, RunError> {
    let mut out = Vec::new();
    for p in points(spec) {
        let range = TrialRange {
            start: 0,
            end: p.spec.trials(),
        };
        let opts = RunOptions {
            threads,
            progress,
            rows: None,
            cancel,
        };
        let batch = runner::run_batch(&p.spec, range, opts)?;
        let random = p.spec.random_poses();
        let mut summary = Summary::build(p.spec, range, batch.acc, random)?.with_map(batch.map);
        // Sweep points are not merged, so they leave out the mergeable state (most of a
        // summary's size); every derived statistic is there, a map's grids too.
        summary.state = Default::default();
        for m in &mut summary.maps {
            m.state = MapState::new(*m.state.geometry());
        }
        out.push(SweepPointSummary {
            values: p.values,
            summary,
        });
    }
    Ok(SweepSummary {
        schema_version: SCHEMA_VERSION,
        engine: Engine::current(),
        experiment: spec.clone(),
        points: out,
        timing: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::SpecError;

    fn with_sweep(text: &str) -> Result<ExperimentSpec, SpecError> {
        ExperimentSpec::from_toml_str(&format!("name = \"s\"\ntrials = 10\n{text}"), "test.toml")
    }

    #[test]
    fn sweep_points_share_pose_pairs() {
        // Common random numbers: changing eta keeps every trial's start and desired poses, so the
        // first offsets scale with (almost exactly) eta.
        let s = with_sweep("[sweep]\neta = [0.01, 0.02]\nsigma_um = [0.0]\n").unwrap();
        let out = run_sweep(&s, 1, None).unwrap();
        assert_eq!(out.points.len(), 2);
        let m = |k: usize| {
            out.points[k]
                .summary
                .first_offset
                .translation_norm_mm
                .mean
                .unwrap()
        };
        let ratio = m(1) / m(0);
        assert!(
            (ratio - 2.0).abs() < 0.01,
            "first-move offsets scale with eta: {ratio}"
        );
        assert_eq!(out.points[0].summary.sampler, out.points[1].summary.sampler);
    }

    #[test]
    fn a_sweep_over_estimators_runs() {
        let s = with_sweep("[sweep]\nestimator = [\"paper\", \"paper-lsq\"]\n").unwrap();
        let out = run_sweep(&s, 1, None).unwrap();
        assert_eq!(out.points.len(), 2);
        assert_eq!(out.points[1].values["estimator"], "paper-lsq");
        assert_eq!(out.points[1].summary.trials, 10);
        let json = out.to_json().unwrap();
        let back: SweepSummary = serde_json::from_str(&json).unwrap();
        assert_eq!(back.points[1].values, out.points[1].values);
    }
}
