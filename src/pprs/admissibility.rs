//! The 3xPPRS's part of the seam's admissibility rule ([`Kinematics::admissibility`]): the IK's
//! angles on the working assembly mode connected to home (not beyond a direct-kinematic
//! singularity), and a cold-start forward kinematics from home that returns the pose within
//! [`ROUND_TRIP_TOL`].
//!
//! # The round trip without the pose (why [`Pprs::admissibility`] decides as the cold-FK criterion)
//!
//! The criterion as first written ([`admissible_cold_fk`], kept for the tests and the bench) runs the cold FK
//! to a world pose and compares it with the drawn pose `P` within [`ROUND_TRIP_TOL`] (1e-6 mm and
//! deg). [`Pprs::admissibility`] runs the same Newton (the same iterates, failures and working-mode check,
//! [`Pprs::forward_angles`]) and skips the frame, the two frame products, the Euler
//! angles and the comparison when the root `phi` is within `DELTA = 1e-11` rad of the IK's
//! angles `phi*` (max norm) and `|beta| <= 60 deg`. Those imply a round trip within 1e-6:
//!
//! - The joints are `q = IK(P)`, so at `phi*` Eq. A7 gives `P`'s spherical joints `p_i` and Eq.
//!   A11-A15 give `P` back (to rounding, below 1e-11 mm / deg here). Each `p_i` depends on
//!   `phi_i` alone with `|dp_i/dphi_i| = L`, so at the root each moves by at most `L DELTA`.
//! - Centroid (A11): by `L DELTA`. `r1 = (p1 - c) sqrt3 / l` (A12): by `2 sqrt3 L DELTA / l`;
//!   `r2 = (p2 - p3) / l` (A13): by `2 L DELTA / l`; `r3 = r1 x r2` (A14): by the sum,
//!   `(2 sqrt3 + 2) L DELTA / l = 14.9 DELTA` (to first order; `l = 60.43`, `L = 164` mm).
//! - World position `c + R (-Rp/2, 0, 0)`: by `L DELTA + (Rp/2) 2 sqrt3 L DELTA / l = 2 L DELTA`
//!   (`l = sqrt3 Rp`), i.e. 3.3e-9 mm for the paper's `L`; the constant frames are rotations.
//! - Euler angles (`Rot3::to_euler_xyz`): `beta = atan2(-R20, cb)`, `alpha = atan2(R10, R00)`,
//!   `gamma = atan2(R21, R22)`, and `|d atan2(y, x)| <= |d(y, x)| / |(y, x)|` with
//!   `|(R10, R00)| = |(R21, R22)| = cos beta >= 1/2`. Each pair of entries (two columns) moves by
//!   at most `sqrt2 * 14.9 DELTA`, so each angle by `2 sqrt2 14.9 DELTA` rad = 2.4e-8 deg.
//!
//! Both figures are over 40 times below the tolerance, with rounding of both computations
//! (1e-11) added; the terms left out are of order `DELTA^2`. For other dimensions (a spec's
//! `[mechanism]`) both bounds are evaluated with its `L` and `l` and the shortcut is taken only
//! when each is within a tenth of the tolerance. When
//! the root is farther than `DELTA` from `phi*` (another root of Eq. A10, or a badly conditioned
//! one), or `|beta| > 60 deg`, it builds the pose and compares exactly as
//! [`admissible_cold_fk`] does. The shortcut therefore decides as the full comparison does.
//!
//! Since 0.5.0 the sampler's cold FK takes its sines and cosines from the crate's own kernel
//! ([`crate::geometry::sin_cos`], within one ulp of libm's) while [`admissible_cold_fk`] keeps
//! libm's, as 0.4.0: the Newton iterates differ in their last bits, which could only change a
//! decision where the cold FK's path from home is itself decided by rounding.
//! `tests/admissibility.rs` checks that the two decide each of 10^5 draws alike, in the default
//! box and in a wider box where the round trip does reject, and that the counts of each verdict
//! are 0.4.0's.

use super::cold::libm_sin_cos;
use super::{IkSolution, Pprs};
use crate::geometry::Pose;
use crate::mechanism::{self, Kinematics, RoundTrip};

/// Tolerance of the cold-start FK round trip (mm and deg).
pub const ROUND_TRIP_TOL: f64 = 1e-6;

/// Largest distance (rad, max norm) between the cold FK's root and the IK's angles at which the
/// round trip is decided without building the pose (see the module docs).
const DELTA_RAD: f64 = 1e-11;

/// Largest `|beta|` (deg) of the pose at which the shortcut is taken (`cos beta >= 1/2`).
const SHORTCUT_BETA_DEG: f64 = 60.0;

impl Pprs {
    /// The working-mode check and the cold FK round trip of `pose`, whose IK is `ik`.
    pub(super) fn round_trip(&self, pose: &Pose, ik: &IkSolution) -> RoundTrip {
        let ik_phi = self.angles_of(&ik.warm.heights_mm);
        if !self.in_working_mode(&ik.joints, &ik_phi) {
            return RoundTrip::WrongMode;
        }
        let Ok((root, points)) = self.solve_angles_cold(&ik.joints, crate::geometry::sin_cos)
        else {
            return RoundTrip::FkFailed;
        };
        let near = root
            .x
            .iter()
            .zip(ik_phi)
            .all(|(a, b)| (a - b).abs() <= DELTA_RAD);
        if near && pose.0[4].abs() <= SHORTCUT_BETA_DEG && self.shortcut_bounds_hold() {
            return RoundTrip::NearIk;
        }
        let frame = super::frame_of_points(&points, self.geometry.edge_mm());
        let back = Pose::from_isometry(&self.world_from_platform(&frame));
        RoundTrip::Compared(round_trips(&back, pose))
    }

    /// True when the module docs' bounds on the round-trip error at a root within `DELTA` of the
    /// IK's angles, `2 L DELTA` mm and `2 sqrt2 (2 + 2 sqrt3) (L / l) DELTA` rad, are both within
    /// a tenth of the tolerance for this mechanism's dimensions.
    fn shortcut_bounds_hold(&self) -> bool {
        let link = self.geometry.link_mm;
        let position_mm = 2.0 * link * DELTA_RAD;
        let rotation = (2.0 + 2.0 * 3f64.sqrt()) * link / self.geometry.edge_mm() * DELTA_RAD;
        let angle_deg = (2.0 * 2f64.sqrt() * rotation).to_degrees();
        position_mm <= 0.1 * ROUND_TRIP_TOL && angle_deg <= 0.1 * ROUND_TRIP_TOL
    }
}

impl Pprs {
    /// The cold FK from home, in the angles as the admissibility's round trip solves it
    /// (`pprs/cold.rs`), to the world pose.
    pub fn forward_cold_pose(
        &self,
        q: &crate::mechanism::JointsMm,
    ) -> Result<Pose, crate::mechanism::FkError> {
        let (_, points) = self.solve_angles_cold(q, crate::geometry::sin_cos)?;
        let frame = super::frame_of_points(&points, self.geometry.edge_mm());
        Ok(Pose::from_isometry(&self.world_from_platform(&frame)))
    }
}

fn round_trips(back: &Pose, pose: &Pose) -> bool {
    mechanism::round_trips(back, pose, ROUND_TRIP_TOL)
}

/// The admissibility criterion as first written: the cold-start FK to a world pose and its
/// comparison with `pose`, with libm's sines and cosines (0.4.0's criterion). [`Pprs::admissibility`] decides the same way at less cost
/// (module docs); this one is kept for the test of that claim and for the bench.
#[doc(hidden)]
pub fn admissible_cold_fk(m: &Pprs, pose: &Pose, margin_mm: f64) -> bool {
    let Ok(ik) = m.inverse(pose) else {
        return false;
    };
    if m.check_limits_with_margin(&ik.joints, margin_mm).is_err()
        || !m.in_working_mode_with(&ik.joints, &m.angles_of(&ik.warm.heights_mm), libm_sin_cos)
    {
        return false;
    }
    match m.solve_angles_cold(&ik.joints, libm_sin_cos) {
        Ok((_, points)) => {
            let frame = super::frame_of_points(&points, m.geometry.edge_mm());
            round_trips(&Pose::from_isometry(&m.world_from_platform(&frame)), pose)
        }
        Err(_) => false,
    }
}
