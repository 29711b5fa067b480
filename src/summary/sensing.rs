//! Statistics of realistic sensing (present only when a sensor model is on): the Cramér-Rao bound
//! at the desired pose and whether the tolerance is within its reach (every trial); the bound at
//! each measurement's true pose (only with `[sensing] bound = "per-measurement"`); and, for each
//! estimator the study compares on the same readings (`[sensing] compare`), its errors, failures,
//! mirror picks and efficiency (bound variance over mean squared error, per axis). Nothing the
//! study did not compute is reported.
//!
//! Like the rest of the accumulator the state is exact: counts, exact sums and sketches, so it
//! merges to the same bits in any order.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{OffsetStats, OffsetSummary, AXES};
use crate::estimation::Method;
use crate::localization::{BoundMode, Comparison, TrialResult};
use crate::stats::ExactSum;

/// One estimator's record over the measurements it was run on.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EstimatorStats {
    /// Measurements it was run on.
    pub evaluated: u64,
    /// Of them, measurements where it gave no pose.
    pub failed: u64,
    /// Estimates closer to the mirror solution than to the truth.
    pub mirror_picks: u64,
    /// Estimated minus true pose, successful estimates.
    pub error: OffsetStats,
    /// Per axis: the bound's variance summed over the same successful estimates.
    pub crlb_variance_sum: [ExactSum; 6],
}

impl EstimatorStats {
    fn merge(&mut self, o: &EstimatorStats) {
        self.evaluated += o.evaluated;
        self.failed += o.failed;
        self.mirror_picks += o.mirror_picks;
        self.error.merge(&o.error);
        for (a, b) in self.crlb_variance_sum.iter_mut().zip(&o.crlb_variance_sum) {
            a.merge(b);
        }
    }
}

/// The exact state of the sensing statistics.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensingStats {
    /// Measurements with a bound at their true pose (`bound = "per-measurement"`).
    pub measurements: u64,
    /// The bound's standard deviation at each measurement's true pose (mm, deg).
    pub crlb_std: OffsetStats,
    /// Compared measurements whose efficiency is taken against the trial's bound at the desired
    /// pose (`bound = "desired"`).
    #[serde(default)]
    pub against_desired: u64,
    /// Trials with a bound at their desired pose.
    pub trials: u64,
    /// Per axis: trials whose bound at the desired pose exceeds the loop's tolerance.
    pub bound_above_tolerance: [u64; 6],
    /// Trials whose bound exceeds the tolerance on at least one axis.
    pub bound_above_tolerance_any: u64,
    /// Per estimator, in the order of [`Method::ALL`] (`evaluated == 0` for one not compared).
    pub estimators: [EstimatorStats; 3],
}

impl SensingStats {
    /// Records one measurement: the compared estimators' results and the bound `c.bound` names.
    pub fn measurement(&mut self, c: &Comparison, bound: Option<&[f64; 6]>) {
        match (c.bound, bound) {
            (BoundMode::PerMeasurement, Some(b)) => {
                self.measurements += 1;
                self.crlb_std.add(b);
            }
            (BoundMode::Desired, Some(_)) if c.errors.iter().any(Option::is_some) => {
                self.against_desired += 1;
            }
            _ => {}
        }
        for (k, s) in self.estimators.iter_mut().enumerate() {
            let Some(result) = &c.errors[k] else {
                continue;
            };
            s.evaluated += 1;
            match result {
                Ok(e) => {
                    s.mirror_picks += u64::from(c.mirror[k]);
                    s.error.add(e);
                    if let Some(b) = bound {
                        for (sum, v) in s.crlb_variance_sum.iter_mut().zip(b) {
                            sum.add(v * v);
                        }
                    }
                }
                Err(_) => s.failed += 1,
            }
        }
    }

    /// Records a finished trial's bound at its desired pose against the tolerance.
    pub fn trial(&mut self, r: &TrialResult) {
        let Some(above) = &r.bound_above_tolerance else {
            return;
        };
        self.trials += 1;
        for (count, a) in self.bound_above_tolerance.iter_mut().zip(above) {
            *count += u64::from(*a);
        }
        self.bound_above_tolerance_any += u64::from(above.iter().any(|a| *a));
    }

    /// Merges another state into this one.
    pub fn merge(&mut self, o: &SensingStats) {
        self.measurements += o.measurements;
        self.crlb_std.merge(&o.crlb_std);
        self.against_desired += o.against_desired;
        self.trials += o.trials;
        for (a, b) in self
            .bound_above_tolerance
            .iter_mut()
            .zip(&o.bound_above_tolerance)
        {
            *a += b;
        }
        self.bound_above_tolerance_any += o.bound_above_tolerance_any;
        for (a, b) in self.estimators.iter_mut().zip(&o.estimators) {
            a.merge(b);
        }
    }

    /// The derived statistics.
    pub fn summary(&self) -> SensingSummary {
        let estimators = Method::ALL
            .iter()
            .zip(&self.estimators)
            .filter(|(_, s)| s.evaluated > 0)
            .map(|(m, s)| (m.name().to_string(), s.summary()))
            .collect();
        let per_axis = |v: &[u64; 6]| {
            AXES.iter()
                .zip(v)
                .map(|(a, c)| ((*a).to_string(), *c))
                .collect()
        };
        let per_measurement = self.measurements > 0;
        let efficiency_bound = if per_measurement {
            Some(BoundMode::PerMeasurement)
        } else {
            (self.against_desired > 0).then_some(BoundMode::Desired)
        };
        SensingSummary {
            measurements: per_measurement.then_some(self.measurements),
            crlb_std: per_measurement.then(|| self.crlb_std.summary()),
            efficiency_bound: efficiency_bound.map(|b| b.name().to_string()),
            tolerance: ToleranceReach {
                trials: self.trials,
                bound_above_tolerance: per_axis(&self.bound_above_tolerance),
                bound_above_tolerance_any: self.bound_above_tolerance_any,
                reachable_rate: (self.trials > 0).then(|| {
                    (self.trials - self.bound_above_tolerance_any) as f64 / self.trials as f64
                }),
            },
            estimators,
        }
    }
}

impl EstimatorStats {
    fn summary(&self) -> EstimatorSummary {
        let ok = self.evaluated - self.failed;
        let rate = |n: u64| (self.evaluated > 0).then(|| n as f64 / self.evaluated as f64);
        let mut rmse = BTreeMap::new();
        let mut efficiency = BTreeMap::new();
        for (k, axis) in AXES.iter().enumerate() {
            let m = &self.error.axes[k];
            let mse = (m.count() > 0).then(|| m.sum_sq().to_f64_div(m.count()));
            rmse.insert((*axis).to_string(), mse.map(f64::sqrt));
            let bound = self.crlb_variance_sum[k].to_f64_div(m.count().max(1));
            let eff = mse.filter(|v| *v > 0.0 && m.count() > 0).map(|v| bound / v);
            efficiency.insert((*axis).to_string(), eff.filter(|e| e.is_finite()));
        }
        EstimatorSummary {
            evaluated: self.evaluated,
            failed: self.failed,
            failure_rate: rate(self.failed),
            mirror_picks: self.mirror_picks,
            mirror_pick_rate: (ok > 0).then(|| self.mirror_picks as f64 / ok as f64),
            error: self.error.summary(),
            rmse,
            efficiency,
        }
    }
}

/// Whether the tolerance is within the bound's reach, over trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ToleranceReach {
    /// Trials with a bound at the desired pose.
    pub trials: u64,
    /// Per axis: trials whose bound (one standard deviation) exceeds the tolerance there.
    pub bound_above_tolerance: BTreeMap<String, u64>,
    /// Trials whose bound exceeds the tolerance on at least one axis.
    pub bound_above_tolerance_any: u64,
    /// Share of trials whose bound is within the tolerance on every axis.
    pub reachable_rate: Option<f64>,
}

/// One estimator's derived statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorSummary {
    /// Measurements it was run on.
    pub evaluated: u64,
    /// Of them, failures.
    pub failed: u64,
    /// `failed / evaluated`.
    pub failure_rate: Option<f64>,
    /// Successful estimates that picked the planar mirror solution.
    pub mirror_picks: u64,
    /// `mirror_picks` over successful estimates.
    pub mirror_pick_rate: Option<f64>,
    /// Estimated minus true pose.
    pub error: OffsetSummary,
    /// Root mean squared error per axis (mm, deg).
    pub rmse: BTreeMap<String, Option<f64>>,
    /// Per axis: mean bound variance over mean squared error (1 is efficient), the bound taken
    /// where the block's `efficiency_bound` says.
    pub efficiency: BTreeMap<String, Option<f64>>,
}

/// The sensing statistics of a summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensingSummary {
    /// Measurements with a bound at their true pose (only with `bound = "per-measurement"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measurements: Option<u64>,
    /// The Cramér-Rao bound's standard deviation at each measurement (mm, deg; only with
    /// `bound = "per-measurement"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crlb_std: Option<OffsetSummary>,
    /// Where the bound of the estimators' efficiencies was taken: `"per-measurement"` (each
    /// measurement's true pose) or `"desired"` (the trial's desired pose); only with estimators.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub efficiency_bound: Option<String>,
    /// The bound at the desired pose against the tolerance.
    pub tolerance: ToleranceReach,
    /// Per compared estimator's name (`[sensing] compare`; absent when none is compared).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub estimators: BTreeMap<String, EstimatorSummary>,
}
