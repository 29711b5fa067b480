//! Admissibility of a pose, decided once and carried (the sampler admits with it, a trial starts
//! from its IK and takes the start's flags from it), and the one rule every mechanism decides it
//! by ([`Kinematics::admissibility`](super::Kinematics::admissibility), `docs/mechanisms.md`):
//! inverse kinematics on the working branch, every joint within the limits minus a margin, the
//! pose on home's side of every direct-kinematic singularity, and a forward kinematics
//! cold-started from home that returns the pose within the mechanism's round-trip tolerance.

use super::JointLimitError;
use crate::geometry::Pose;

/// How far an admissibility test goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Extent {
    /// Stop at the first check that rejects (the sampler: a draw beyond the limits costs no FK).
    UntilRejected,
    /// Every check, whatever the earlier ones said (a start pose's flags).
    Complete,
}

/// The cold-start FK round trip of a pose: whether it lies on home's side of every singularity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RoundTrip {
    /// Not tried: the joints are beyond the limits and [`Extent::UntilRejected`] stopped there.
    NotTried,
    /// The pose is not on home's side of a singularity (the cold FK is not run).
    WrongMode,
    /// The cold FK failed (not converged, singular, or another assembly mode).
    FkFailed,
    /// The cold FK's root is so near the IK's that it returns the pose, proved without building
    /// it (the 3xPPRS's shortcut, `pprs::admissibility`).
    NearIk,
    /// The pose was built and compared; `true` when it came back within the tolerance.
    Compared(bool),
}

/// What the admissibility test found for a pose with an inverse kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Admissibility<Ik> {
    /// The inverse kinematics (the trial starts from it; nothing computes it again).
    pub ik: Ik,
    /// The first joint beyond the limit minus the margin, if any.
    pub beyond_limits: Option<JointLimitError>,
    /// The cold-start FK round trip.
    pub round_trip: RoundTrip,
}

impl<Ik> Admissibility<Ik> {
    /// True when the pose is not on home's side: wrong assembly mode, or the cold FK failed or
    /// came back elsewhere (or was not tried).
    pub fn beyond_singularity(&self) -> bool {
        !matches!(
            self.round_trip,
            RoundTrip::NearIk | RoundTrip::Compared(true)
        )
    }

    /// True when every check passed.
    pub fn admissible(&self) -> bool {
        self.beyond_limits.is_none() && !self.beyond_singularity()
    }

    /// The same findings about another form of the IK solution.
    pub fn map_ik<J>(self, f: impl FnOnce(Ik) -> J) -> Admissibility<J> {
        Admissibility {
            ik: f(self.ik),
            beyond_limits: self.beyond_limits,
            round_trip: self.round_trip,
        }
    }
}

/// The round-trip rule: `back` (the cold FK's pose) returns `pose` when every component is
/// within `tol` (mm and deg).
pub fn round_trips(back: &Pose, pose: &Pose, tol: f64) -> bool {
    back.offset_from(pose).iter().all(|d| d.abs() <= tol)
}
