//! Table 1 (systematic error only, one trial, five measurements) and the Table 1 case with noise
//! (1,000 seeds; the paper's Figure 5 shows one of them).

use super::markdown::{f6, int, pct, sci, Table};
use super::paper;
use super::run::{run_all, RunRecord};
use super::ReproduceError;
use crate::experiment::runner::TrialContext;
use crate::experiment::ExperimentSpec;
use crate::localization::{IterationRecord, LoopConfig};
use crate::report::trial::TrialReport;
use crate::summary::{Accumulator, AXES};

/// Table 1 as losloc computes it.
pub(crate) struct Table1 {
    /// The trial, as `losloc trial --json` reports it.
    pub report: TrialReport,
    /// Offsets of measurements 1..=5.
    pub rows: Vec<[f64; 6]>,
}

impl Table1 {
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
                if f6(p[a]) != f6(l[a]) {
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

    pub fn render(&self) -> String {
        let mut s = String::new();
        let mut t = Table::new(&[
            ">k",
            "",
            ">x [mm]",
            ">y [mm]",
            ">z [mm]",
            ">gamma [deg]",
            ">beta [deg]",
            ">alpha [deg]",
        ]);
        for (k, p) in paper::TABLE1.iter().enumerate() {
            let l = self.rows.get(k).copied().unwrap_or([f64::NAN; 6]);
            let cells = |v: &[f64; 6]| v.iter().map(|x| f6(*x)).collect::<Vec<_>>();
            let mut r = vec![(k + 1).to_string(), "paper".into()];
            r.extend(cells(p));
            t.row(r);
            let mut r = vec![String::new(), "losloc".into()];
            r.extend(cells(&l));
            t.row(r);
            let mut r = vec![String::new(), "difference".into()];
            r.extend((0..6).map(|a| sci(p[a] - l[a])));
            t.row(r);
        }
        s.push_str(&t.render());
        s
    }

    /// The ratio of each row to the previous one, paper (where both printed values have at least
    /// two significant digits) and losloc.
    pub fn render_ratios(&self) -> String {
        let mut t = Table::new(&["rows", "", ">x", ">y", ">z", ">gamma", ">beta", ">alpha"]);
        for k in 1..paper::TABLE1.len().min(self.rows.len()) {
            let (p0, p1) = (paper::TABLE1[k - 1], paper::TABLE1[k]);
            let mut r = vec![format!("{} / {}", k + 1, k), "paper".into()];
            r.extend((0..6).map(|a| {
                if p0[a].abs() >= 1e-5 && p1[a].abs() >= 1e-5 {
                    format!("{:.4}", p1[a] / p0[a])
                } else {
                    "-".into()
                }
            }));
            t.row(r);
            let (l0, l1) = (self.rows[k - 1], self.rows[k]);
            let mut r = vec![String::new(), "losloc".into()];
            r.extend((0..6).map(|a| format!("{:.4}", l1[a] / l0[a])));
            t.row(r);
        }
        t.render()
    }
}

/// The Table 1 case with noise: the shipped experiment (stops at convergence) and the same
/// trials measured `RUN_ALL` times (the Figure 5 view: does the platform stay within tolerance?).
pub(crate) struct Table1Noise {
    pub stop: RunRecord,
    pub all: RunRecord,
    pub tolerance: LoopConfig,
}

/// Measurements of the Figure 5 view.
pub(crate) const RUN_ALL: usize = 8;

impl Table1Noise {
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

    pub fn render_histogram(&self) -> String {
        let h = &self.stop.summary.state.converged_at;
        let n = self.trials();
        let mut t = Table::new(&["measurement at convergence", ">seeds", ">share"]);
        for (k, c) in h.iter() {
            t.row(vec![k.to_string(), int(c), pct(c, n)]);
        }
        let failed = n - h.count();
        if failed > 0 {
            t.row(vec!["not converged".into(), int(failed), pct(failed, n)]);
        }
        t.render()
    }

    /// Per measurement of the run-all view: share within tolerance and median |offset| per axis.
    pub fn render_profile(&self) -> String {
        let n = self.all.trials.len() as u64;
        let mut cols = vec!["k", ">within tolerance"];
        let names = [
            ">median abs x [mm]",
            ">y [mm]",
            ">z [mm]",
            ">gamma [deg]",
            ">beta [deg]",
            ">alpha [deg]",
        ];
        cols.extend(names);
        let mut t = Table::new(&cols);
        for it in &self.all.summary.per_iteration {
            let k = it.iteration;
            let within = self
                .all
                .trials
                .iter()
                .filter(|t| {
                    t.offsets
                        .get(k - 1)
                        .is_some_and(|o| self.tolerance.within_tolerance(o))
                })
                .count() as u64;
            let mut r = vec![k.to_string(), pct(within, n)];
            r.extend(AXES.iter().map(|a| {
                it.abs_offset
                    .get(*a)
                    .and_then(|b| b.p50)
                    .map_or("-".into(), sci)
            }));
            t.row(r);
        }
        t.render()
    }
}
