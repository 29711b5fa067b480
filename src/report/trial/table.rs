//! What `losloc trial` prints: one trial's measurements as a Table-1-like table or as JSON.

use serde::{Deserialize, Serialize};

use crate::experiment::spec::SensingSpec;
use crate::localization::{IterationRecord, Outcome, TrialResult};

/// One measurement, as serialized.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationReport {
    /// 1-based measurement index.
    pub iteration: usize,
    /// `P_est - P_d`: x, y, z (mm), gamma, beta, alpha (deg).
    pub offset: [f64; 6],
    /// Estimated platform pose (mm, deg).
    pub estimated_pose: [f64; 6],
    /// True platform pose (mm, deg).
    pub true_pose: [f64; 6],
    /// `P_true - P_d` (mm, deg): where the platform really is against the desired pose.
    pub true_offset: [f64; 6],
    /// `P_est - P_true` (mm, deg).
    pub estimation_error: [f64; 6],
    /// Actual joints s1 s2 s3 u1 u2 u3 (mm).
    pub joints_mm: [f64; 6],
    /// Whether every offset component is within the tolerance.
    pub within_tolerance: bool,
    /// Cramer-Rao bound on the standard deviation of each pose component (mm, deg) under the
    /// sensor model; absent when readings are exact.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub crlb_std: Option<[f64; 6]>,
}

/// The sensing set-up and estimator of a trial, reported when they are not the paper's.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialSetup {
    /// The estimator's name (`paper`, `paper-lsq`, `ml`).
    pub method: String,
    /// Targets, active area and sensor models, as the `[sensing]` keys of an experiment.
    pub sensing: SensingSpec,
}

/// One trial, as serialized by `losloc trial --json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialReport {
    /// Outcome name (see `localization::OutcomeKind::name`).
    pub outcome: String,
    /// Details of a failure outcome (which joint, ray, solver), or null.
    pub outcome_detail: Option<String>,
    /// First measurement within tolerance, or null.
    pub converged_at: Option<usize>,
    /// Start pose (mm, deg).
    pub start_pose: [f64; 6],
    /// Desired pose (mm, deg).
    pub desired_pose: [f64; 6],
    /// `IK(P_start)`: s1 s2 s3 u1 u2 u3 (mm).
    pub start_joints_mm: [f64; 6],
    /// `IK(P_d)`: s1 s2 s3 u1 u2 u3 (mm).
    pub desired_joints_mm: [f64; 6],
    /// `IK(P_start)` has a joint beyond its stroke.
    pub start_beyond_joint_limits: bool,
    /// The start pose lies beyond a direct-kinematic singularity from home.
    pub start_beyond_singularity: bool,
    /// The sensing set-up and estimator, when not the paper's (absent otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setup: Option<TrialSetup>,
    /// Every measurement.
    pub iterations: Vec<IterationReport>,
}

/// Details of a failure outcome, in words.
pub fn outcome_detail(o: &Outcome) -> Option<String> {
    match o {
        Outcome::Converged { .. } | Outcome::IterationLimit => None,
        Outcome::JointLimitExceeded { iteration, error } => {
            Some(format!("after move {iteration}: {error}"))
        }
        Outcome::FkFailed { iteration, error } => Some(format!("measurement {iteration}: {error}")),
        Outcome::PsdMiss { iteration, miss } if miss.back_face => Some(format!(
            "measurement {iteration}: ray {} met the PSD's back face",
            miss.ray + 1
        )),
        Outcome::PsdMiss { iteration, miss } => Some(format!(
            "measurement {iteration}: ray {} missed the PSD",
            miss.ray + 1
        )),
        Outcome::EstimationFailed { iteration, error } => {
            Some(format!("measurement {iteration}: {error}"))
        }
        Outcome::CorrectionUnreachable { iteration } => Some(format!(
            "measurement {iteration}: estimated pose has no inverse kinematics"
        )),
        Outcome::MachineInvalid { error } => Some(format!("before move 1: {error}")),
    }
}

impl TrialReport {
    /// Builds the report of a trial from its result and its measurements.
    pub fn new(
        start: &crate::Pose,
        desired: &crate::Pose,
        result: &TrialResult,
        records: &[IterationRecord],
        within: impl Fn(&[f64; 6]) -> bool,
    ) -> TrialReport {
        TrialReport {
            outcome: result.outcome.name().to_string(),
            outcome_detail: outcome_detail(&result.outcome),
            converged_at: result.converged_at,
            start_pose: start.0,
            desired_pose: desired.0,
            start_joints_mm: result.start_joints_mm,
            desired_joints_mm: result.desired_joints_mm,
            start_beyond_joint_limits: result.start_flags.beyond_joint_limits,
            start_beyond_singularity: result.start_flags.beyond_singularity,
            setup: None,
            iterations: records
                .iter()
                .map(|r| IterationReport {
                    iteration: r.iteration,
                    offset: r.offset,
                    estimated_pose: r.estimated_pose.0,
                    true_pose: r.true_pose.0,
                    true_offset: r.true_pose.offset_from(desired),
                    estimation_error: r.estimation_error,
                    joints_mm: r.joints_mm,
                    within_tolerance: within(&r.offset),
                    crlb_std: r.crlb_std,
                })
                .collect(),
        }
    }

    /// The table of offsets, like the paper's Table 1, and the outcome; with a sensor model, a
    /// separate table of the Cramer-Rao bound per measurement after it.
    pub fn render_table(&self) -> String {
        let mut s = String::new();
        s.push_str(&table_header());
        for it in &self.iterations {
            s.push_str(&format!("{:>9}", it.iteration));
            for (c, &v) in it.offset.iter().enumerate() {
                // Print values that round to zero as 0.000000, as the paper does (no "-0.000000").
                let v = if v.abs() < 5e-7 { 0.0 } else { v };
                let w = if c < 3 { 12 } else { 13 };
                s.push_str(&format!(" {:>w$.6}", v, w = w));
            }
            if self.converged_at == Some(it.iteration) {
                s.push_str("  <- converged");
            }
            s.push('\n');
        }
        s.push_str(&format!("outcome: {}", self.outcome));
        if let Some(at) = self.converged_at {
            s.push_str(&format!(" (within tolerance at iteration {at})"));
        }
        if let Some(d) = &self.outcome_detail {
            s.push_str(&format!(": {d}"));
        }
        s.push('\n');
        if self.start_beyond_joint_limits {
            s.push_str("note: the start pose needs joints beyond their stroke\n");
        }
        if self.start_beyond_singularity {
            s.push_str(
                "note: the start pose lies beyond a direct-kinematic singularity from home\n",
            );
        }
        // Where the truth would print otherwise than the estimate (a machine or LOS system as
        // built, sensor noise): the true offsets too.
        if self.iterations.iter().any(|it| {
            it.true_offset
                .iter()
                .zip(&it.offset)
                .any(|(t, o)| (t - o).abs() >= 5e-7)
        }) {
            s.push_str("\nTrue offset (true minus desired pose):\n");
            s.push_str(&table_header());
            for it in &self.iterations {
                s.push_str(&format!("{:>9}", it.iteration));
                for (c, &v) in it.true_offset.iter().enumerate() {
                    let v = if v.abs() < 5e-7 { 0.0 } else { v };
                    let w = if c < 3 { 12 } else { 13 };
                    s.push_str(&format!(" {:>w$.6}", v, w = w));
                }
                s.push('\n');
            }
        }
        if self.iterations.iter().any(|it| it.crlb_std.is_some()) {
            s.push_str("\nCramer-Rao bound on the standard deviation of the estimate:\n");
            s.push_str(&table_header());
            for it in &self.iterations {
                s.push_str(&format!("{:>9}", it.iteration));
                match &it.crlb_std {
                    Some(c) => {
                        for (k, v) in c.iter().enumerate() {
                            let w = if k < 3 { 12 } else { 13 };
                            s.push_str(&format!(" {:>w$.3e}", v, w = w));
                        }
                    }
                    None => s.push_str("  -"),
                }
                s.push('\n');
            }
        }
        s
    }
}

/// The column heads of the offset table (and of the bound's).
fn table_header() -> String {
    format!(
        "{:>9} {:>12} {:>12} {:>12} {:>13} {:>13} {:>13}\n",
        "iteration", "x [mm]", "y [mm]", "z [mm]", "gamma [deg]", "beta [deg]", "alpha [deg]"
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::{EstimationError, System};
    use crate::mechanism::{FkError, JointLimitError};

    #[test]
    fn outcome_details_are_sentences_with_units_not_debug_text() {
        let cases = [
            (
                Outcome::FkFailed {
                    iteration: 3,
                    error: FkError::NotConverged {
                        iterations: 30,
                        residual: 1.2e-3,
                        unit: "mm^2",
                    },
                },
                "measurement 3: forward kinematics did not converge after 30 Newton steps \
                 (residual 1.2e-3 mm^2)",
            ),
            (
                Outcome::EstimationFailed {
                    iteration: 2,
                    error: EstimationError::NotConverged {
                        system: System::Eq7,
                        residual: 4.0e-6,
                    },
                },
                "measurement 2: Newton on the cosine-law system of Eq. 7 did not converge \
                 (residual 4.0e-6 mm^2)",
            ),
            (
                Outcome::EstimationFailed {
                    iteration: 1,
                    error: EstimationError::SystemsDisagree { mismatch_mm: 0.25 },
                },
                "measurement 1: no root of Eq. 6 shares its ray lengths (d1, d3) with a root of \
                 Eq. 7 (smallest mismatch 2.500e-1 mm)",
            ),
            (
                Outcome::JointLimitExceeded {
                    iteration: 4,
                    error: JointLimitError {
                        joint: 4,
                        names: &crate::pprs::JOINT_NAMES,
                        value_mm: 30.5,
                        limit_mm: 30.0,
                    },
                },
                "after move 4: joint u2 = 30.500000 mm beyond +-30 mm",
            ),
        ];
        for (outcome, want) in cases {
            assert_eq!(outcome_detail(&outcome).as_deref(), Some(want));
        }
    }

    fn report(crlb: Option<[f64; 6]>) -> TrialReport {
        let it = |k: usize| IterationReport {
            iteration: k,
            offset: [0.0; 6],
            estimated_pose: [0.0; 6],
            true_pose: [0.0; 6],
            true_offset: [0.0; 6],
            estimation_error: [0.0; 6],
            joints_mm: [0.0; 6],
            within_tolerance: k == 2,
            crlb_std: crlb,
        };
        TrialReport {
            outcome: "converged".into(),
            outcome_detail: None,
            converged_at: Some(2),
            start_pose: [0.0; 6],
            desired_pose: [0.0; 6],
            start_joints_mm: [0.0; 6],
            desired_joints_mm: [0.0; 6],
            start_beyond_joint_limits: false,
            start_beyond_singularity: false,
            setup: None,
            iterations: vec![it(1), it(2)],
        }
    }

    #[test]
    fn the_bound_is_a_separate_table_and_json_key_only_when_known() {
        let exact = report(None);
        let table = exact.render_table();
        assert!(!table.contains("Cramer-Rao"), "{table}");
        let json = serde_json::to_string(&exact).unwrap();
        assert!(
            !json.contains("crlb_std") && !json.contains("setup"),
            "{json}"
        );

        let noisy = report(Some([1.5e-5, 2.0e-5, 3.0e-5, 1.0e-4, 2.0e-4, 3.0e-4]));
        let table = noisy.render_table();
        let (offsets, bound) = table
            .split_once("\nCramer-Rao bound")
            .expect("a bound block");
        // The offset table and the outcome come first, as without a sensor model.
        assert_eq!(offsets, exact.render_table());
        let rows: Vec<&str> = bound.lines().skip(2).collect();
        assert_eq!(rows.len(), 2, "{bound}");
        assert!(rows[0].trim_start().starts_with("1 ") && rows[0].contains("1.500e-5"));
        let v = serde_json::to_value(&noisy).unwrap();
        assert_eq!(v["iterations"][1]["crlb_std"][5], 3.0e-4);
        let back: TrialReport = serde_json::from_value(v).unwrap();
        assert_eq!(back, noisy);
    }
}
