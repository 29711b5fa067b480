//! Table 1 (systematic error only, one trial, five measurements) and the Table 1 case with noise
//! (1,000 seeds; the paper's Figure 5 shows one of them).

use super::paper;
use super::run::{run_all, RunRecord};
use super::ReproduceError;
use crate::experiment::runner::TrialContext;
use crate::experiment::ExperimentSpec;
use crate::localization::{IterationRecord, LoopConfig};
use crate::report::trial::TrialReport;
use crate::summary::Accumulator;

/// Table 1 as losloc computes it.
#[derive(Clone, Debug)]
pub struct Table1 {
    /// The trial, as `losloc trial --json` reports it.
    pub report: TrialReport,
    /// Offsets of measurements 1..=5.
    pub rows: Vec<[f64; 6]>,
}

impl Table1 {
    /// Runs trial 0 of `spec` (Table 1's poses).
    ///
    /// # Errors
    /// The poses are not Table 1's, or the trial could not run.
    pub fn compute(spec: &ExperimentSpec) -> Result<Table1, ReproduceError> {
        let ctx = TrialContext::new(spec);
        let poses = ctx.poses(0).map_err(ReproduceError::Run)?.input;
        if poses.start.0 != paper::TABLE1_START || poses.desired.0 != paper::TABLE1_DESIRED {
            return Err(ReproduceError::Experiment(format!(
                "{}: the poses are not Table 1's",
                spec.name
            )));
        }
        let mut records: Vec<IterationRecord> = Vec::new();
        let (_, result) = ctx
            .run_trial(0, &mut Accumulator::default(), &mut records)
            .map_err(ReproduceError::Run)?;
        let cfg = ctx.localizer.config;
        let report = TrialReport::new(&poses.start, &poses.desired, &result, &records, |o| {
            cfg.within_tolerance(o)
        });
        let rows = records.iter().map(|r| r.offset).collect();
        Ok(Table1 { report, rows })
    }

    /// Largest `|paper - losloc|` over the printed entries, and where (row, axis).
    pub fn max_difference(&self) -> (f64, usize, usize) {
        let mut worst = (0.0, 0, 0);
        for (k, (p, l)) in paper::TABLE1.iter().zip(&self.rows).enumerate() {
            for a in 0..6 {
                let d = (p[a] - l[a]).abs();
                if d > worst.0 {
                    worst = (d, k, a);
                }
            }
        }
        worst
    }

    /// Entries whose losloc value, rounded to 6 decimals, differs from the printed one.
    pub fn rounding_mismatches(&self) -> Vec<(usize, usize)> {
        let mut out = Vec::new();
        for (k, (p, l)) in paper::TABLE1.iter().zip(&self.rows).enumerate() {
            for a in 0..6 {
                if paper::printed(p[a]) != paper::printed(l[a]) {
                    out.push((k, a));
                }
            }
        }
        out
    }

    /// The largest offsets of row `k` (0-based) over the tolerances: (mm axes, angles).
    pub fn row_over_tolerance(&self, k: usize, tol: &LoopConfig) -> (f64, f64) {
        let m = |s: &[f64]| s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        self.rows.get(k).map_or((f64::NAN, f64::NAN), |r| {
            (
                m(&r[..3]) / tol.tolerance_mm,
                m(&r[3..]) / tol.tolerance_deg,
            )
        })
    }

    /// Whether every entry agrees with the printed one within one unit of its last digit.
    pub fn agrees(&self) -> bool {
        self.rows.len() == paper::TABLE1.len() && self.max_difference().0 <= 1e-6
    }
}

/// The Table 1 case with noise: the shipped experiment (stops at convergence) and the same
/// trials measured `RUN_ALL` times (the Figure 5 view: does the platform stay within tolerance?).
#[derive(Clone, Debug)]
pub struct Table1Noise {
    /// The shipped experiment, stopping at convergence.
    pub stop: RunRecord,
    /// The same trials measured [`RUN_ALL`] times without stopping.
    pub all: RunRecord,
    /// The loop's tolerances.
    pub tolerance: LoopConfig,
}

/// Measurements of the Figure 5 view.
pub const RUN_ALL: usize = 8;

impl Table1Noise {
    /// Runs `spec` as shipped and as the Figure 5 view, on `threads` worker threads (0: all
    /// cores).
    ///
    /// # Errors
    /// A batch failed.
    pub fn compute(spec: &ExperimentSpec, threads: usize) -> Result<Table1Noise, ReproduceError> {
        let stop = run_all(spec, threads).map_err(ReproduceError::Run)?;
        let mut long = spec.clone();
        long.name = format!("{}-run-all", spec.name);
        long.r#loop.run_all = true;
        long.r#loop.max_iterations = RUN_ALL;
        let all = run_all(&long, threads).map_err(ReproduceError::Run)?;
        Ok(Table1Noise {
            stop,
            all,
            tolerance: spec.localizer().config,
        })
    }

    /// Trials (seeds) of the experiment.
    pub fn trials(&self) -> u64 {
        self.stop.summary.trials
    }

    /// Among the trials of the run-all view that converged, those within tolerance at every
    /// measurement after their first within-tolerance one.
    pub fn stayed_within(&self) -> (u64, u64) {
        let mut converged = 0;
        let mut stayed = 0;
        for t in &self.all.trials {
            let Some(at) = t.result.converged_at else {
                continue;
            };
            converged += 1;
            let later = t.offsets.iter().skip(at);
            if later.clone().all(|o| self.tolerance.within_tolerance(o)) {
                stayed += 1;
            }
        }
        (converged, stayed)
    }

    /// Trials of the run-all view within tolerance at measurement `k` (1-based).
    pub fn within_tolerance_at(&self, k: usize) -> u64 {
        self.all
            .trials
            .iter()
            .filter(|t| {
                k >= 1
                    && t.offsets
                        .get(k - 1)
                        .is_some_and(|o| self.tolerance.within_tolerance(o))
            })
            .count() as u64
    }
}
