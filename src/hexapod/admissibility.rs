//! docs/mechanisms.md's admissibility of a hexapod pose (for sampling and start flags): closed-form
//! IK, every joint within its limit minus a margin, the singularity side of home (the sign of the
//! twist Jacobian's determinant), and a cold FK from home that returns the pose.

use super::{HexFkError, HexIkError, Hexapod};
use crate::geometry::Pose;

/// Admissibility's cold-FK round trip: every pose component within this (mm / deg).
pub const ROUND_TRIP_TOL: f64 = 1e-7;

/// Which admissibility test a pose failed (the first, in this order), or that it passed all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HexVerdict {
    /// Every test passed.
    Admissible,
    /// No inverse kinematics.
    NoIk(HexIkError),
    /// A joint beyond its limit minus the margin.
    BeyondLimits {
        /// 0-based joint.
        joint: usize,
        /// Its value (mm).
        value_mm: f64,
        /// The limit minus the margin (mm).
        limit_mm: f64,
    },
    /// The twist Jacobian's determinant does not have home's sign.
    OtherSide {
        /// The determinant at the pose.
        det: f64,
    },
    /// The cold FK from home failed.
    ColdFkFailed(HexFkError),
    /// The cold FK from home converged to another pose.
    ColdFkElsewhere {
        /// Largest component of the offset (mm / deg).
        offset: f64,
    },
}

impl HexVerdict {
    /// True for [`HexVerdict::Admissible`].
    pub fn is_admissible(&self) -> bool {
        matches!(self, HexVerdict::Admissible)
    }
}

impl Hexapod {
    /// `docs/mechanisms.md`'s admissibility, with the first test that fails: IK exists, every
    /// `|q_i| <= limit - margin_mm`, the twist Jacobian's determinant has home's sign, and the
    /// cold FK from home returns the pose within [`ROUND_TRIP_TOL`] (mm / deg).
    pub fn admissibility(&self, pose: &Pose, margin_mm: f64) -> HexVerdict {
        let q = match self.inverse(pose) {
            Ok(q) => q,
            Err(e) => return HexVerdict::NoIk(e),
        };
        let limit_mm = self.params.joint_limit_mm - margin_mm;
        if let Some(joint) = q.iter().position(|v| !(v.abs() <= limit_mm)) {
            return HexVerdict::BeyondLimits {
                joint,
                value_mm: q[joint],
                limit_mm,
            };
        }
        let det = match self.determinant(pose) {
            Ok(det) => det,
            Err(e) => return HexVerdict::NoIk(e),
        };
        if !(det * self.home_det > 0.0) {
            return HexVerdict::OtherSide { det };
        }
        match self.forward_cold(&q) {
            Err(e) => HexVerdict::ColdFkFailed(e),
            Ok(sol) => {
                let offset = sol
                    .pose
                    .offset_from(pose)
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                if offset <= ROUND_TRIP_TOL {
                    HexVerdict::Admissible
                } else {
                    HexVerdict::ColdFkElsewhere { offset }
                }
            }
        }
    }

    /// True when [`Hexapod::admissibility`] finds the pose admissible.
    pub fn admissible(&self, pose: &Pose, margin_mm: f64) -> bool {
        self.admissibility(pose, margin_mm).is_admissible()
    }
}
