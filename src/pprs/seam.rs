//! The 3xPPRS as a [`Kinematics`]: its IK with the revolute angles as the FK's warm start, its
//! FK to the world pose, its working mode as the singularity side, and its round trip with the
//! shortcut of `admissibility.rs` (the same decisions as the seam's rule).

use super::{FkWarm, IkError, IkSolution, Pprs, JOINT_NAMES};
use crate::geometry::{Isometry, Pose};
use crate::mechanism::{
    self, BuildError, FkError, ForwardSolution, GeometryValues, JointsMm, Kinematics, RoundTrip,
};

/// The `kind` of `[mechanism]` for the 3xPPRS.
pub const KIND: &str = "3xPPRS";

impl From<IkError> for mechanism::IkError {
    fn from(e: IkError) -> Self {
        match e {
            IkError::NonFinite => mechanism::IkError::NonFinite,
            IkError::OffBranch { chain, sin_phi } => mechanism::IkError::Unreachable {
                part: "chain",
                index: chain,
                quantity: "sin(phi)",
                value: sin_phi,
                allowed: "the working branch (0, 1)",
            },
        }
    }
}

impl Kinematics for Pprs {
    type Warm = FkWarm;

    fn kind(&self) -> &'static str {
        KIND
    }

    fn joint_names(&self) -> &'static [&'static str; 6] {
        &JOINT_NAMES
    }

    fn home_pose(&self) -> Pose {
        Pprs::home_pose(self)
    }

    fn joint_limit_mm(&self) -> f64 {
        self.joint_limit_mm
    }

    fn platform_from_psd(&self) -> Isometry {
        self.platform_from_psd
    }

    fn inverse(&self, pose: &Pose) -> Result<IkSolution, mechanism::IkError> {
        Ok(Pprs::inverse(self, pose)?)
    }

    fn cold_start(&self) -> FkWarm {
        Pprs::cold_start(self)
    }

    fn forward(&self, q: &JointsMm, warm: &mut FkWarm) -> Result<ForwardSolution, FkError> {
        let (pose, sol) = self.forward_pose(q, warm)?;
        Ok(ForwardSolution {
            pose,
            iterations: sol.iterations,
        })
    }

    fn forward_frame(
        &self,
        q: &JointsMm,
        warm: &mut FkWarm,
    ) -> Result<(ForwardSolution, Isometry), FkError> {
        let sol = Pprs::forward(self, q, warm)?;
        let frame = self.world_from_platform(&sol.root_from_centroid);
        let solution = ForwardSolution {
            pose: Pose::from_isometry(&frame),
            iterations: sol.iterations,
        };
        Ok((solution, frame))
    }

    fn inverse_at(
        &self,
        pose: &Pose,
        world_from_platform: &Isometry,
    ) -> Result<IkSolution, mechanism::IkError> {
        if !pose.is_finite() {
            return Err(mechanism::IkError::NonFinite);
        }
        Ok(self.inverse_iso(world_from_platform)?)
    }

    fn home_side(&self, ik: &IkSolution) -> bool {
        self.in_working_mode(&ik.joints, &self.angles_of(&ik.warm.heights_mm))
    }

    /// The cold FK in the angles, as the admissibility's round trip solves it
    /// ([`Pprs::forward_cold_pose`]).
    fn forward_cold(&self, q: &JointsMm) -> Result<ForwardSolution, FkError> {
        let (root, points) = self.solve_angles_cold(q, crate::geometry::sin_cos)?;
        let frame = super::frame_of_points(&points, self.geometry.edge_mm());
        Ok(ForwardSolution {
            pose: Pose::from_isometry(&self.world_from_platform(&frame)),
            iterations: root.iterations,
        })
    }

    fn round_trip_tol(&self) -> f64 {
        super::ROUND_TRIP_TOL
    }

    fn round_trip(&self, pose: &Pose, ik: &IkSolution) -> RoundTrip {
        Pprs::round_trip(self, pose, ik)
    }

    /// `[L_1..3, Rb_1..3, theta_1..3]` (mm, deg).
    fn geometry(&self) -> GeometryValues {
        GeometryValues::new(&self.chain_geometry())
    }

    /// A rail's tangential position moves by the draw: its angle by `sigma / Rb_i` (the mean
    /// radius), in degrees.
    fn geometry_sigma(&self, sigma_mm: f64, index: usize, geometry: &GeometryValues) -> f64 {
        match index {
            6..=8 => (sigma_mm / geometry.as_slice()[index - 3]).to_degrees(),
            _ => sigma_mm,
        }
    }

    fn built(&self, geometry: &GeometryValues) -> Result<(Pprs, JointsMm), BuildError> {
        let g: [f64; 9] = geometry
            .as_slice()
            .try_into()
            .map_err(|_| BuildError::Invalid {
                reason: "wrong number of values",
            })?;
        Ok((self.with_chain_geometry(&g)?, [0.0; 6]))
    }
}
