//! A trial's input: its two poses, each checked once with its IK carried, and the start's flags.

use super::outcome::StartFlags;
use crate::geometry::Pose;
use crate::mechanism::{
    Admissibility, Extent, IkError, IkSolution, JointLimitError, Kinematics, RoundTrip,
};
use crate::mechanisms::Warm;

/// A trial's input: its two poses, each checked once ([`Kinematics::admissibility`]) with its IK
/// carried, and the start's flags. Built from the sampler's results ([`TrialInput::admitted`]) or
/// from two poses ([`TrialInput::new`]). `W` is the mechanism's warm start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialInput<W = Warm> {
    /// Start pose.
    pub start: Pose,
    /// Desired pose.
    pub desired: Pose,
    /// `IK(P_start)`.
    pub start_ik: IkSolution<W>,
    /// `IK(P_d)`.
    pub desired_ik: IkSolution<W>,
    /// Flags of the start pose.
    pub start_flags: StartFlags,
}

impl<W: Copy> TrialInput<W> {
    /// Checks two poses (margin 0; every check of the start, for its flags).
    pub fn new<M: Kinematics<Warm = W>>(
        m: &M,
        start: &Pose,
        desired: &Pose,
    ) -> Result<TrialInput<W>, PoseError> {
        let s = m
            .admissibility(start, 0.0, Extent::Complete)
            .map_err(PoseError::StartUnreachable)?;
        let d = m
            .admissibility(desired, 0.0, Extent::UntilRejected)
            .map_err(PoseError::DesiredUnreachable)?;
        TrialInput::admitted(start, &s, desired, &d)
    }

    /// The input of two poses whose admissibility is known (the sampler's, or
    /// [`TrialInput::new`]'s): an error when the desired pose is beyond the limits or not on the
    /// working assembly mode (the loop needs neither for the start, whose flags say so). A start
    /// admitted by the sampler has no flag set.
    pub fn admitted(
        start: &Pose,
        start_admissibility: &Admissibility<IkSolution<W>>,
        desired: &Pose,
        desired_admissibility: &Admissibility<IkSolution<W>>,
    ) -> Result<TrialInput<W>, PoseError> {
        if let Some(e) = desired_admissibility.beyond_limits {
            return Err(PoseError::DesiredBeyondLimits(e));
        }
        if desired_admissibility.round_trip == RoundTrip::WrongMode {
            return Err(PoseError::DesiredBeyondSingularity);
        }
        Ok(TrialInput {
            start: *start,
            desired: *desired,
            start_ik: start_admissibility.ik,
            desired_ik: desired_admissibility.ik,
            start_flags: StartFlags {
                beyond_joint_limits: start_admissibility.beyond_limits.is_some(),
                beyond_singularity: start_admissibility.beyond_singularity(),
            },
        })
    }
}

/// A start or desired pose that cannot define a trial.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PoseError {
    /// The start pose has no inverse kinematics on the working branch.
    #[error("start pose has no inverse kinematics: {0}")]
    StartUnreachable(IkError),
    /// The desired pose has no inverse kinematics on the working branch.
    #[error("desired pose has no inverse kinematics: {0}")]
    DesiredUnreachable(IkError),
    /// The desired pose needs a joint beyond its stroke.
    #[error("desired pose needs {0}")]
    DesiredBeyondLimits(JointLimitError),
    /// The desired pose is not on the working assembly mode connected to home.
    #[error("desired pose lies beyond a direct-kinematic singularity from home")]
    DesiredBeyondSingularity,
}
