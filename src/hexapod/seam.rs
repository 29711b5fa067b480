//! The hexapod as a [`Kinematics`] (`docs/mechanisms.md`): its closed-form IK with the pose as
//! the FK's warm start, its Newton FK with the singularity side checked at the root, the sign of
//! the twist Jacobian's determinant as the singularity side, and a cold FK of its own (plain
//! Newton from home) for the admissibility's round trip, within [`ROUND_TRIP_TOL`].

use super::{
    check_legs, HexFkError, HexIkError, HexWarm, Hexapod, HexapodError, HexapodGeometry,
    HexapodParams,
};
use crate::geometry::Pose;
use crate::mechanism::{
    self, BuildError, DerivativeError, FkError, ForwardSolution, GeometryValues, IkSolution,
    JointDerivatives, JointsMm, Kinematics,
};

/// The `kind` of `[mechanism]` for the hexapod.
pub const KIND: &str = "6-UPS";

/// The hexapod's joint names: leg `i`'s length change is `li`.
pub const JOINT_NAMES: [&str; 6] = ["l1", "l2", "l3", "l4", "l5", "l6"];

/// Admissibility's cold-FK round trip: every pose component within this (mm / deg).
pub const ROUND_TRIP_TOL: f64 = 1e-7;

impl From<HexIkError> for mechanism::IkError {
    fn from(e: HexIkError) -> Self {
        match e {
            HexIkError::NonFinite => mechanism::IkError::NonFinite,
            HexIkError::ShortLeg { leg, length_mm } => mechanism::IkError::Unreachable {
                part: "leg",
                index: leg,
                quantity: "a length (mm)",
                value: length_mm,
                allowed: "legs of at least 1 mm",
            },
        }
    }
}

impl Kinematics for Hexapod {
    type Warm = HexWarm;

    fn kind(&self) -> &'static str {
        KIND
    }

    fn joint_names(&self) -> &'static [&'static str; 6] {
        &JOINT_NAMES
    }

    fn home_pose(&self) -> Pose {
        Hexapod::home_pose(self)
    }

    fn joint_limit_mm(&self) -> f64 {
        Hexapod::joint_limit_mm(self)
    }

    fn inverse(&self, pose: &Pose) -> Result<IkSolution<HexWarm>, mechanism::IkError> {
        Ok(IkSolution {
            joints: Hexapod::inverse(self, pose)?,
            warm: HexWarm::at(*pose),
        })
    }

    fn cold_start(&self) -> HexWarm {
        Hexapod::cold_start(self)
    }

    /// Newton from `warm`; a root on the other side of a singularity from home is
    /// [`FkError::WrongAssembly`], as for the 3xPPRS. The hexapod's degenerate iterates (a leg
    /// shorter than 1 mm, a non-finite residual) count as [`FkError::Singular`] at that
    /// iteration; its residual is in mm of leg length.
    fn forward(&self, q: &JointsMm, warm: &mut HexWarm) -> Result<ForwardSolution, FkError> {
        let sol = self.forward_warm(q, warm).map_err(fk_error)?;
        let det = self.determinant(&sol.pose).map_err(|_| FkError::Singular {
            iteration: sol.iterations,
        })?;
        if !(det * self.home_det() > 0.0) {
            return Err(FkError::WrongAssembly {
                det,
                jacobian: "J",
                home_positive: self.home_det() > 0.0,
            });
        }
        Ok(ForwardSolution {
            pose: sol.pose,
            iterations: sol.iterations,
        })
    }

    fn home_side(&self, ik: &IkSolution<HexWarm>) -> bool {
        self.determinant(&ik.warm.pose)
            .is_ok_and(|det| det * self.home_det() > 0.0)
    }

    /// Plain Newton from home ([`Hexapod::forward_cold`]): from afar, chord steps would cost
    /// more steps than they save.
    fn forward_cold(&self, q: &JointsMm) -> Result<ForwardSolution, FkError> {
        let sol = Hexapod::forward_cold(self, q).map_err(fk_error)?;
        Ok(ForwardSolution {
            pose: sol.pose,
            iterations: sol.iterations,
        })
    }

    fn round_trip_tol(&self) -> f64 {
        ROUND_TRIP_TOL
    }

    /// The datasheet joints, base then platform, each `[a, b, c]` (36 values, mm).
    fn geometry(&self) -> GeometryValues {
        let (base, platform) = self.params().geometry.datasheet_joints();
        let mut g = [0.0; 36];
        for (k, p) in base.iter().chain(&platform).enumerate() {
            g[3 * k..3 * k + 3].copy_from_slice(p);
        }
        GeometryValues::new(&g)
    }

    /// The hexapod of these datasheet joints, placed with the model's `D` and `H`; its joints
    /// shift by the model's home legs minus its own, so that leg `i` is `l0_i + q_i` long with
    /// the model's `l0_i`.
    fn built(&self, geometry: &GeometryValues) -> Result<(Hexapod, JointsMm), BuildError> {
        let g = geometry.as_slice();
        if g.len() != 36 {
            return Err(BuildError::Invalid {
                reason: "wrong number of values",
            });
        }
        let point = |k: usize| [g[3 * k], g[3 * k + 1], g[3 * k + 2]];
        let params = HexapodParams {
            geometry: HexapodGeometry::Joints {
                base_joints_mm: std::array::from_fn(point),
                platform_joints_mm: std::array::from_fn(|k| point(6 + k)),
            },
            ..*self.params()
        };
        let machine = Hexapod::new(params).map_err(|e| match e {
            HexapodError::NonFinite { .. } => BuildError::NotFinite,
            HexapodError::CoincidentJoints { .. } => BuildError::CoincidentJoints,
            HexapodError::ShortLeg { .. } | HexapodError::StrokeTooLong { .. } => {
                BuildError::ShortLeg
            }
            HexapodError::SingularHome { .. } => BuildError::SingularHome,
            _ => BuildError::Invalid {
                reason: "the hexapod's checks",
            },
        })?;
        let (model, own) = (self.home_lengths_mm(), machine.home_lengths_mm());
        let shift = std::array::from_fn(|i| model[i] - own[i]);
        Ok((machine, shift))
    }

    /// In closed form: less the shift, leg `i`'s joint is `|d_i| - l0_i` with the model's home
    /// legs, `d_i = R p_i + t - b_i`, so row `i` of `dG/dP` is `n_i` on the position and
    /// `((R p_i) x n_i) . w_k` on angle `k` ([`Pose::angle_axes`], per degree). A datasheet base
    /// joint `(a, b, c)` stands at `(a, D + H - c, b)` and a platform joint at `(a, -c, b)`, so
    /// joint `i` moves by `(-n_x, -n_z, n_y)` per `(a, b, c)` of `b_i` and by `(m_x, m_z, -m_y)`
    /// of `p_i`, `m = R^T n_i`.
    fn joint_derivatives(
        &self,
        machine: &Hexapod,
        geometry: &GeometryValues,
        poses: &[Pose],
        with_geometry: bool,
    ) -> Result<Vec<JointDerivatives>, DerivativeError> {
        let with_geometry = with_geometry && geometry.len() == 36;
        poses
            .iter()
            .map(|pose| leg_derivatives(machine, pose, with_geometry))
            .collect()
    }
}

/// [`Kinematics::joint_derivatives`] of the hexapod at one pose.
fn leg_derivatives(
    machine: &Hexapod,
    pose: &Pose,
    with_geometry: bool,
) -> Result<JointDerivatives, DerivativeError> {
    if !pose.is_finite() {
        return Err(mechanism::IkError::from(HexIkError::NonFinite).into());
    }
    let iso = pose.to_isometry();
    let legs = machine.legs(&iso);
    check_legs(&legs).map_err(mechanism::IkError::from)?;
    let axes = pose.angle_axes();
    let mut out = JointDerivatives::ZERO;
    for (i, leg) in legs.iter().enumerate() {
        let n = leg.d * (1.0 / leg.length_mm);
        let moment = leg.arm.cross(n);
        let row = &mut out.pose[i];
        row[..3].copy_from_slice(&n.0);
        for k in 0..3 {
            row[3 + k] = moment.dot(axes[k]).to_radians();
        }
        if with_geometry {
            let m = iso.rot.apply_transpose(n);
            let ([nx, ny, nz], [mx, my, mz]) = (n.0, m.0);
            for (j, v) in [-nx, -nz, ny].into_iter().enumerate() {
                out.geometry[3 * i + j][i] = v;
            }
            for (j, v) in [mx, mz, -my].into_iter().enumerate() {
                out.geometry[18 + 3 * i + j][i] = v;
            }
        }
    }
    Ok(out)
}

/// The hexapod's FK failure as the shared [`FkError`].
pub(crate) fn fk_error(e: HexFkError) -> FkError {
    match e {
        HexFkError::NotConverged {
            iterations,
            residual_mm,
        } => FkError::NotConverged {
            iterations,
            residual: residual_mm,
            unit: "mm",
        },
        HexFkError::Singular { iteration } | HexFkError::NonFinite { iteration } => {
            FkError::Singular { iteration }
        }
        HexFkError::ShortLeg { iteration, .. } => FkError::Singular {
            iteration: iteration.unwrap_or(0),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fk_failures_name_their_residual_unit() {
        let hex = fk_error(HexFkError::NotConverged {
            iterations: 30,
            residual_mm: 2.5e-3,
        });
        assert_eq!(
            hex.to_string(),
            "forward kinematics did not converge after 30 Newton steps (residual 2.5e-3 mm)"
        );
        let wrong = FkError::WrongAssembly {
            det: -1.5e3,
            jacobian: "J",
            home_positive: true,
        };
        assert_eq!(
            wrong.to_string(),
            "forward kinematics converged to an assembly mode not connected to home \
             (det J = -1.500e3, positive at home)"
        );
    }

    #[test]
    fn ik_failures_name_the_leg() {
        let e = mechanism::IkError::from(HexIkError::ShortLeg {
            leg: 2,
            length_mm: 0.5,
        });
        assert_eq!(
            e.to_string(),
            "leg 3 would need a length (mm) = 0.500000, outside legs of at least 1 mm"
        );
    }
}
