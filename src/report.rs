//! What `losloc trial` prints: one trial's measurements as a Table-1-like table or as JSON.

use serde::{Deserialize, Serialize};

use crate::localization::{IterationRecord, Outcome, TrialResult, JOINT_NAMES};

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
    /// `P_est - P_true` (mm, deg).
    pub estimation_error: [f64; 6],
    /// Actual joints s1 s2 s3 u1 u2 u3 (mm).
    pub joints_mm: [f64; 6],
    /// Whether every offset component is within the tolerance.
    pub within_tolerance: bool,
}

/// One trial, as serialized by `losloc trial --json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialReport {
    /// Outcome name (see `localization::OUTCOME_NAMES`).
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
    /// Every measurement.
    pub iterations: Vec<IterationReport>,
}

/// Details of a failure outcome, in words.
pub fn outcome_detail(o: &Outcome) -> Option<String> {
    match o {
        Outcome::Converged { .. } | Outcome::IterationLimit => None,
        Outcome::JointLimitExceeded { iteration, error } => Some(format!(
            "after move {iteration}: joint {} = {:.6} mm beyond +-{} mm",
            JOINT_NAMES[error.joint], error.value_mm, error.limit_mm
        )),
        Outcome::FkFailed { iteration, error } => {
            Some(format!("measurement {iteration}: {error:?}"))
        }
        Outcome::PsdMiss { iteration, miss } => Some(format!(
            "measurement {iteration}: ray {} missed the PSD",
            miss.ray + 1
        )),
        Outcome::EstimationFailed { iteration, error } => {
            Some(format!("measurement {iteration}: {error:?}"))
        }
        Outcome::CorrectionUnreachable { iteration } => Some(format!(
            "measurement {iteration}: estimated pose has no inverse kinematics"
        )),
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
            iterations: records
                .iter()
                .map(|r| IterationReport {
                    iteration: r.iteration,
                    offset: r.offset,
                    estimated_pose: r.estimated_pose.0,
                    true_pose: r.true_pose.0,
                    estimation_error: r.estimation_error,
                    joints_mm: r.joints_mm,
                    within_tolerance: within(&r.offset),
                })
                .collect(),
        }
    }

    /// The table of offsets, like the paper's Table 1, and the outcome.
    pub fn render_table(&self) -> String {
        let mut s = String::new();
        s.push_str(&format!(
            "{:>9} {:>12} {:>12} {:>12} {:>13} {:>13} {:>13}\n",
            "iteration", "x [mm]", "y [mm]", "z [mm]", "gamma [deg]", "beta [deg]", "alpha [deg]"
        ));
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
        s
    }
}
