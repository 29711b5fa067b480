//! How a trial ends (every way is a counted outcome, never a panic) and what it reports.

use crate::estimation::EstimationError;
use crate::mechanism::{BuildError, FkError, JointLimitError, JointsMm};
use crate::sensing::PsdMiss;

/// How a trial ended. Every variant is a counted outcome, never a panic.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Outcome {
    /// Within tolerance at measurement `at`.
    Converged {
        /// 1-based measurement index.
        at: usize,
    },
    /// `max_iterations` measurements without convergence.
    IterationLimit,
    /// A move drove a joint beyond its stroke.
    JointLimitExceeded {
        /// After move `iteration` (1-based).
        iteration: usize,
        /// The joint and value.
        error: JointLimitError,
    },
    /// Forward kinematics of the actual joints failed (simulation side).
    FkFailed {
        /// Measurement index.
        iteration: usize,
        /// Diagnostics.
        error: FkError,
    },
    /// A ray missed the PSD.
    PsdMiss {
        /// Measurement index.
        iteration: usize,
        /// Which ray.
        miss: PsdMiss,
    },
    /// The estimator gave no pose.
    EstimationFailed {
        /// Measurement index.
        iteration: usize,
        /// Why.
        error: EstimationError,
    },
    /// The estimated pose has no inverse kinematics, so no correction can be commanded.
    CorrectionUnreachable {
        /// Measurement index.
        iteration: usize,
    },
    /// The trial's machine as built (its drawn dimensions) is no valid mechanism: nothing moved.
    MachineInvalid {
        /// Why.
        error: BuildError,
    },
}

/// What kind of [`Outcome`] a trial had, without its payload: what summaries count.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum OutcomeKind {
    /// [`Outcome::Converged`].
    Converged,
    /// [`Outcome::IterationLimit`].
    IterationLimit,
    /// [`Outcome::JointLimitExceeded`].
    JointLimitExceeded,
    /// [`Outcome::FkFailed`].
    FkFailed,
    /// [`Outcome::PsdMiss`].
    PsdMiss,
    /// [`Outcome::EstimationFailed`].
    EstimationFailed,
    /// [`Outcome::CorrectionUnreachable`].
    CorrectionUnreachable,
    /// [`Outcome::MachineInvalid`].
    MachineInvalid,
}

impl OutcomeKind {
    /// Every kind, in the order summaries list them.
    pub const ALL: [OutcomeKind; 8] = [
        OutcomeKind::Converged,
        OutcomeKind::IterationLimit,
        OutcomeKind::JointLimitExceeded,
        OutcomeKind::FkFailed,
        OutcomeKind::PsdMiss,
        OutcomeKind::EstimationFailed,
        OutcomeKind::CorrectionUnreachable,
        OutcomeKind::MachineInvalid,
    ];

    /// A short stable name.
    pub fn name(self) -> &'static str {
        match self {
            OutcomeKind::Converged => "converged",
            OutcomeKind::IterationLimit => "iteration_limit",
            OutcomeKind::JointLimitExceeded => "joint_limit_exceeded",
            OutcomeKind::FkFailed => "fk_failed",
            OutcomeKind::PsdMiss => "psd_miss",
            OutcomeKind::EstimationFailed => "estimation_failed",
            OutcomeKind::CorrectionUnreachable => "correction_unreachable",
            OutcomeKind::MachineInvalid => "machine_invalid",
        }
    }
}

impl Outcome {
    /// Its kind.
    pub fn kind(&self) -> OutcomeKind {
        match self {
            Outcome::Converged { .. } => OutcomeKind::Converged,
            Outcome::IterationLimit => OutcomeKind::IterationLimit,
            Outcome::JointLimitExceeded { .. } => OutcomeKind::JointLimitExceeded,
            Outcome::FkFailed { .. } => OutcomeKind::FkFailed,
            Outcome::PsdMiss { .. } => OutcomeKind::PsdMiss,
            Outcome::EstimationFailed { .. } => OutcomeKind::EstimationFailed,
            Outcome::CorrectionUnreachable { .. } => OutcomeKind::CorrectionUnreachable,
            Outcome::MachineInvalid { .. } => OutcomeKind::MachineInvalid,
        }
    }
    /// A short stable name (its kind's).
    pub fn name(&self) -> &'static str {
        self.kind().name()
    }
}

/// What is special about the start pose (the loop runs anyway: it never needs FK there).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StartFlags {
    /// `IK(P_start)` has a joint beyond its stroke.
    pub beyond_joint_limits: bool,
    /// Cold-start FK of `IK(P_start)` does not return to the start pose: the start lies beyond a
    /// direct-kinematic singularity from home (another assembly mode).
    pub beyond_singularity: bool,
}

/// The result of one trial.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialResult {
    /// How it ended.
    pub outcome: Outcome,
    /// First measurement within tolerance (also in `run_all` mode, where the loop goes on).
    pub converged_at: Option<usize>,
    /// Measurements done.
    pub iterations: usize,
    /// Offset at the first measurement (after the long-range move).
    pub first_offset: Option<[f64; 6]>,
    /// Offset at the last measurement.
    pub final_offset: Option<[f64; 6]>,
    /// Estimated minus true pose at the last measurement.
    pub final_estimation_error: Option<[f64; 6]>,
    /// True minus desired pose at the last measurement (where the platform really ends).
    pub final_true_offset: Option<[f64; 6]>,
    /// Whether that true offset is within the tolerance.
    pub true_within_tolerance: Option<bool>,
    /// `IK(P_d)` (mm).
    pub desired_joints_mm: JointsMm,
    /// `IK(P_start)` (mm).
    pub start_joints_mm: JointsMm,
    /// Flags of the start pose.
    pub start_flags: StartFlags,
    /// With a sensor model on: the Cramér-Rao bound at the desired pose (mm, deg).
    pub desired_crlb_std: Option<[f64; 6]>,
    /// With a sensor model on: per axis, whether that bound exceeds the tolerance (an estimate
    /// within tolerance is then luck, not accuracy).
    pub bound_above_tolerance: Option<[bool; 6]>,
}
