//! The calibration study's statistics (`[calibration] poses = N`, `docs/calibration.md`): per
//! trial, the machine calibrated from a campaign of its own, and the loop run again on the same
//! machine and noise believing the calibration. Exact and mergeable like the rest of the state.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{Accumulator, IterationsSummary, OffsetSummary, TrueOffsetSummary};
use crate::stats::{Histogram, Moments, ScalarSummary};

/// Bins of the residual chi-square p-values (width `1 / P_VALUE_BINS`).
pub const P_VALUE_BINS: usize = 100;

/// One identified parameter of one trial's calibration, in the report's units.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterError<'a> {
    /// Its group's name.
    pub group: &'a str,
    /// Its key (`machine.joint_offset_um[0]`).
    pub name: &'a str,
    /// Its unit.
    pub unit: &'a str,
    /// Whether the readings identify it alone.
    pub identified: bool,
    /// Identified minus true.
    pub error: f64,
    /// Its standard error (where identified alone).
    pub std_error: Option<f64>,
}

/// What one trial's calibration found.
#[derive(Clone, Debug, PartialEq)]
pub struct FitRecord<'a> {
    /// Every fitted parameter.
    pub parameters: &'a [ParameterError<'a>],
    /// The fit's iterations.
    pub iterations: usize,
    /// The rank of the data.
    pub rank: usize,
    /// The residual chi-square's p-value.
    pub p_value: f64,
}

/// Per parameter group.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GroupStats {
    /// Trials in which the readings identified every parameter of the group alone.
    pub identified: u64,
    /// Trials calibrated with the group fitted.
    pub fitted: u64,
    /// Per parameter (`name [unit]`): identified minus true, over the trials that identified
    /// it alone.
    pub error: BTreeMap<String, Moments>,
    /// `((identified - true) / std_error)^2` of every parameter identified alone.
    pub normalized_squared: Moments,
    /// `(identified - true)^2` of every parameter identified alone (the group's RMS error,
    /// where its parameters share a unit).
    pub squared_error: Moments,
}

/// The study's exact state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CalibrationStats {
    /// Trials whose machine was calibrated.
    pub calibrated: u64,
    /// Trials whose campaign or fit failed, by reason (their second loop believes the model,
    /// and is the first loop).
    pub failed: BTreeMap<String, u64>,
    /// Per group name.
    pub groups: BTreeMap<String, GroupStats>,
    /// The fit's iterations.
    pub iterations: Histogram,
    /// The rank of the data.
    pub rank: Histogram,
    /// The residual chi-square p-values in [`P_VALUE_BINS`] bins.
    pub p_value_bins: Vec<u64>,
    /// The loop believing the calibration, on the same machines and noise.
    pub calibrated_loop: Accumulator,
}

impl CalibrationStats {
    /// Records one trial's calibration.
    pub fn fitted(&mut self, fit: &FitRecord<'_>) {
        self.calibrated += 1;
        self.iterations.add(fit.iterations as u32);
        self.rank.add(fit.rank as u32);
        if self.p_value_bins.len() != P_VALUE_BINS {
            self.p_value_bins.resize(P_VALUE_BINS, 0);
        }
        if fit.p_value.is_finite() {
            let bin = ((fit.p_value * P_VALUE_BINS as f64) as usize).min(P_VALUE_BINS - 1);
            self.p_value_bins[bin] += 1;
        }
        let mut seen: BTreeMap<&str, bool> = BTreeMap::new();
        for p in fit.parameters {
            let all = seen.entry(p.group).or_insert(true);
            *all &= p.identified;
            let g = self.groups.entry(p.group.to_string()).or_default();
            if !p.identified {
                continue;
            }
            g.error
                .entry(format!("{} [{}]", p.name, p.unit))
                .or_default()
                .add(p.error);
            g.squared_error.add(p.error * p.error);
            if let Some(s) = p.std_error.filter(|s| *s > 0.0) {
                g.normalized_squared.add((p.error / s).powi(2));
            }
        }
        for (group, all) in seen {
            let g = self.groups.entry(group.to_string()).or_default();
            g.fitted += 1;
            g.identified += u64::from(all);
        }
    }

    /// Records a trial whose campaign or fit failed, for `reason`.
    pub fn failed(&mut self, reason: &str) {
        *self.failed.entry(reason.to_string()).or_default() += 1;
    }

    /// Merges another study's state (exact).
    pub fn merge(&mut self, o: &CalibrationStats) {
        self.calibrated += o.calibrated;
        for (k, v) in &o.failed {
            *self.failed.entry(k.clone()).or_default() += v;
        }
        for (k, g) in &o.groups {
            let mine = self.groups.entry(k.clone()).or_default();
            mine.identified += g.identified;
            mine.fitted += g.fitted;
            for (name, m) in &g.error {
                mine.error.entry(name.clone()).or_default().merge(m);
            }
            mine.normalized_squared.merge(&g.normalized_squared);
            mine.squared_error.merge(&g.squared_error);
        }
        self.iterations.merge(&o.iterations);
        self.rank.merge(&o.rank);
        if self.p_value_bins.len() < o.p_value_bins.len() {
            self.p_value_bins.resize(o.p_value_bins.len(), 0);
        }
        for (a, b) in self.p_value_bins.iter_mut().zip(&o.p_value_bins) {
            *a += b;
        }
        self.calibrated_loop.merge(&o.calibrated_loop);
    }

    /// The derived statistics, beside the uncalibrated loop's accumulator `first`.
    pub fn summary(&self, first: &Accumulator) -> CalibrationSummary {
        CalibrationSummary {
            calibrated: self.calibrated,
            failed: self.failed.clone(),
            fit: FitSummary {
                iterations_mean: self.iterations.mean(),
                iterations_max: self.iterations.quantile(1.0),
                rank: self.rank.iter().collect(),
                p_value_uniformity: Uniformity::of(&self.p_value_bins),
            },
            groups: self
                .groups
                .iter()
                .map(|(k, g)| (k.clone(), g.summary()))
                .collect(),
            uncalibrated: LoopSummary::of(first),
            calibrated_loop: LoopSummary::of(&self.calibrated_loop),
        }
    }
}

impl GroupStats {
    fn summary(&self) -> GroupSummary {
        // The unit of every key (`name [unit]`), where they share one.
        let units: std::collections::BTreeSet<&str> = self
            .error
            .keys()
            .filter_map(|k| k.rsplit_once(" [").map(|(_, u)| u.trim_end_matches(']')))
            .collect();
        let unit = (units.len() == 1).then(|| units.iter().next().map(|u| u.to_string()));
        GroupSummary {
            rms_error: unit
                .is_some()
                .then(|| self.squared_error.mean().map(f64::sqrt))
                .flatten(),
            rms_error_unit: unit.flatten(),
            fitted: self.fitted,
            identified: self.identified,
            identified_share: (self.fitted > 0)
                .then(|| self.identified as f64 / self.fitted as f64),
            mean_squared_normalized_error: self.normalized_squared.mean(),
            normalized_count: self.normalized_squared.count(),
            error: self
                .error
                .iter()
                .map(|(k, m)| (k.clone(), m.summary()))
                .collect(),
        }
    }
}

/// The study in a summary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSummary {
    /// Trials whose machine was calibrated.
    pub calibrated: u64,
    /// Trials whose campaign or fit failed, by reason.
    pub failed: BTreeMap<String, u64>,
    /// The fits.
    pub fit: FitSummary,
    /// Per group: how often identified, and the identification error (identified minus true).
    pub groups: BTreeMap<String, GroupSummary>,
    /// The loop believing the model (the summary's own loop).
    pub uncalibrated: LoopSummary,
    /// The loop believing the calibration, on the same machines and noise.
    pub calibrated_loop: LoopSummary,
}

/// The fits' facts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    /// Mean iterations.
    pub iterations_mean: Option<f64>,
    /// Most iterations.
    pub iterations_max: Option<u32>,
    /// Rank -> trials.
    pub rank: BTreeMap<u32, u64>,
    /// How uniform the residual chi-square p-values are.
    pub p_value_uniformity: Uniformity,
}

/// A Kolmogorov-Smirnov test of binned values against the uniform distribution on [0, 1]: the
/// largest distance of the empirical distribution from the diagonal at the bins' edges (a lower
/// bound of the exact statistic, by at most one bin's width), and its asymptotic p-value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Uniformity {
    /// Values.
    pub count: u64,
    /// `D` at the bins' edges.
    pub ks_d: Option<f64>,
    /// `P(D_n > ks_d)` (Kolmogorov's limit distribution at `sqrt(n) D`).
    pub ks_p_value: Option<f64>,
}

impl Uniformity {
    fn of(bins: &[u64]) -> Uniformity {
        let n: u64 = bins.iter().sum();
        if n == 0 {
            return Uniformity {
                count: 0,
                ks_d: None,
                ks_p_value: None,
            };
        }
        let (mut below, mut d) = (0u64, 0.0f64);
        for (i, c) in bins.iter().enumerate() {
            below += c;
            let edge = (i + 1) as f64 / bins.len() as f64;
            d = d.max((below as f64 / n as f64 - edge).abs());
        }
        Uniformity {
            count: n,
            ks_d: Some(d),
            ks_p_value: Some(kolmogorov_survival((n as f64).sqrt() * d)),
        }
    }
}

/// `P(K > x)` of Kolmogorov's distribution: `2 sum_k (-1)^(k-1) exp(-2 k^2 x^2)`.
pub fn kolmogorov_survival(x: f64) -> f64 {
    if x < 0.2 {
        return 1.0;
    }
    let mut s = 0.0;
    for k in 1..=100 {
        let kf = k as f64;
        let term = (-2.0 * kf * kf * x * x).exp();
        s += if k % 2 == 1 { term } else { -term };
        if term < 1e-17 {
            break;
        }
    }
    (2.0 * s).clamp(0.0, 1.0)
}

/// One group's identification.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    /// Trials calibrated with the group fitted.
    pub fitted: u64,
    /// Trials whose readings identified every parameter of the group alone.
    pub identified: u64,
    /// `identified / fitted`.
    pub identified_share: Option<f64>,
    /// Mean of `((identified - true) / std_error)^2` over the parameters identified alone (1
    /// when the standard errors are right).
    pub mean_squared_normalized_error: Option<f64>,
    /// Values in that mean.
    pub normalized_count: u64,
    /// The RMS of identified minus true over the group's parameters identified alone and the
    /// trials (null when they have different units, as the 3xPPRS's lengths and angles).
    pub rms_error: Option<f64>,
    /// Its unit.
    pub rms_error_unit: Option<String>,
    /// Per parameter (`name [unit]`): identified minus true.
    pub error: BTreeMap<String, ScalarSummary>,
}

/// One loop's convergence and where the platform really ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LoopSummary {
    /// Outcome name -> count.
    pub outcomes: BTreeMap<String, u64>,
    /// Convergence iterations.
    pub iterations: IterationsSummary,
    /// Estimated minus desired pose at convergence.
    pub final_offset: OffsetSummary,
    /// True minus desired pose.
    pub true_offset: TrueOffsetSummary,
}

impl LoopSummary {
    /// The loop of `acc`.
    pub fn of(acc: &Accumulator) -> LoopSummary {
        LoopSummary {
            outcomes: super::outcomes_of(acc),
            iterations: super::iterations_of(acc),
            final_offset: acc.final_offset.summary(),
            true_offset: super::true_offset_of(acc),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kolmogorov_survival_matches_known_values() {
        // Critical values of the limit distribution: P(K > 1.3581) = 0.05, P(K > 1.6276) = 0.01.
        assert!((kolmogorov_survival(1.3581) - 0.05).abs() < 1e-4);
        assert!((kolmogorov_survival(1.6276) - 0.01).abs() < 1e-4);
        assert_eq!(kolmogorov_survival(0.0), 1.0);
    }

    #[test]
    fn uniform_bins_pass_and_a_pile_fails() {
        let flat = Uniformity::of(&[10; P_VALUE_BINS]);
        assert_eq!(flat.ks_d, Some(0.0));
        let mut pile = [0u64; P_VALUE_BINS];
        pile[0] = 1000;
        let u = Uniformity::of(&pile);
        assert!(u.ks_p_value.unwrap() < 1e-10, "{u:?}");
    }
}
