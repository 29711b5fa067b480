//! The seam between the LOS method and a parallel mechanism.
//!
//! The source, the rays, the PSD readings, the estimator and the correction rule
//! `dq = IK(P_d) - IK(P_est)` never look into the mechanism (docs/mechanisms.md): they need a home
//! pose, six joints with a stroke, a closed-form IK, an FK warm-started from the previous pose
//! (cold from home), the admissibility test and the PSD's mounting. [`Kinematics`] is that
//! contract; [`Mechanism`] is the closed set of shipped implementations (the paper's 3xPPRS,
//! [`crate::kinematics`], and the 6-UPS hexapod, [`crate::hexapod`]) that the loop, the sampler,
//! the spec and the reports hold by value.
//!
//! Why an enum over the implementations rather than a generic parameter or a trait object: the
//! experiment spec, the runner, the trial report and the Python package all hold "the mechanism
//! of this experiment" as one `Copy` value, chosen at run time from a file, without a type
//! parameter through every layer above; a `match` per call dispatches statically (no vtable, no
//! allocation), and a new mechanism is one more [`Kinematics`] implementation and one more variant.

use crate::geometry::{Isometry, Pose};
use crate::hexapod::{HexFkError, HexIkError, HexWarm, Hexapod};
use crate::kinematics::{self, Extent, FkError, JointLimitError, JointsMm, Pprs, RoundTrip};

/// What the method needs of a parallel mechanism with six actuated joints (`docs/mechanisms.md`).
pub trait Kinematics {
    /// What one forward solve hands the next (a warm start).
    type Warm: Copy + std::fmt::Debug + PartialEq;
    /// The `kind` of the experiment file's `[mechanism]`.
    const KIND: &'static str;
    /// The joints' names, in the order of [`JointsMm`].
    const JOINT_NAMES: [&'static str; 6];
    /// The home pose (`q = 0`).
    fn home_pose(&self) -> Pose;
    /// Every joint is limited to `[-limit, limit]` (mm).
    fn joint_limit_mm(&self) -> f64;
    /// The PSD's frame in the platform frame.
    fn platform_from_psd(&self) -> Isometry;
    /// Closed-form IK (on the working branch, where the mechanism has branches), with the warm
    /// start an FK of those joints starts from.
    fn inverse(&self, pose: &Pose) -> Result<(JointsMm, Self::Warm), IkError>;
    /// The warm start of a cold FK (from home).
    fn cold_start(&self) -> Self::Warm;
    /// FK of `q` from `warm`, which it updates for the next solve.
    fn forward(&self, q: &JointsMm, warm: &mut Self::Warm) -> Result<ForwardSolution, FkError>;
    /// True when the pose of the joints `q`, whose FK would start from `warm` (an IK's own warm
    /// start), lies on home's side of every direct-kinematic singularity: the FK Jacobian's
    /// determinant has its sign at home.
    fn home_side(&self, q: &JointsMm, warm: &Self::Warm) -> bool;
    /// The admissibility of `pose` with a joint margin (mm), as far as `extent` says.
    fn admissibility(
        &self,
        pose: &Pose,
        margin_mm: f64,
        extent: Extent,
    ) -> Result<Admissibility, IkError>;
}

/// The shipped mechanisms.
// One value per localizer, read on every call of a trial: kept inline (`Copy`, no indirection),
// whatever the size difference of the variants.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mechanism {
    /// The paper's 3xPPRS (`docs/model.md`).
    Pprs(Pprs),
    /// The 6-UPS Gough-Stewart hexapod (`docs/mechanisms.md`).
    Hexapod(Hexapod),
}

/// The warm start of a forward solve, per mechanism.
// Carried on the stack through a trial's measurements: inline, never boxed.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Warm {
    /// The 3xPPRS: revolute angles and the last Jacobian's factors.
    Pprs(kinematics::FkWarm),
    /// The hexapod: the pose to start Newton from and the last Jacobian's factors.
    Hexapod(HexWarm),
}

/// An inverse-kinematics solution: the joints and the warm start at that pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// The joints (mm).
    pub joints: JointsMm,
    /// Where an FK of these joints starts (the pose's own branch values).
    pub warm: Warm,
}

/// A forward-kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForwardSolution {
    /// The platform pose.
    pub pose: Pose,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Why inverse kinematics has no solution.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// The 3xPPRS's.
    #[error(transparent)]
    Pprs(#[from] kinematics::IkError),
    /// The hexapod's.
    #[error(transparent)]
    Hexapod(#[from] HexIkError),
}

/// What the admissibility test found for a pose: its IK (with the warm start), the first joint
/// beyond the limit minus the margin, the singularity side and the cold FK round trip.
pub type Admissibility = kinematics::Admissibility<IkSolution>;

/// Dispatches a [`Kinematics`] call to the variant's implementation, wrapping its warm start.
macro_rules! dispatch {
    ($self:expr, $m:ident => $body:expr) => {
        match $self {
            Mechanism::Pprs($m) => $body,
            Mechanism::Hexapod($m) => $body,
        }
    };
}

impl Mechanism {
    /// The paper's 3xPPRS with joints limited to +-30 mm.
    pub fn paper() -> Mechanism {
        Mechanism::Pprs(Pprs::paper())
    }

    /// The `kind` of `[mechanism]`: `"3xPPRS"` or `"6-UPS"`.
    pub fn kind(&self) -> &'static str {
        match self {
            Mechanism::Pprs(_) => Pprs::KIND,
            Mechanism::Hexapod(_) => Hexapod::KIND,
        }
    }

    /// The joints' names, in the order of [`JointsMm`] (`s1 .. u3`; `l1 .. l6` for the hexapod).
    pub fn joint_names(&self) -> [&'static str; 6] {
        match self {
            Mechanism::Pprs(_) => Pprs::JOINT_NAMES,
            Mechanism::Hexapod(_) => Hexapod::JOINT_NAMES,
        }
    }

    /// True when the joints `q` of the IK solution `ik` put the platform on home's side of every
    /// direct-kinematic singularity (the FK Jacobian's determinant has its sign at home).
    pub fn home_side(&self, ik: &IkSolution) -> bool {
        match (self, &ik.warm) {
            (Mechanism::Pprs(m), Warm::Pprs(w)) => m.home_side(&ik.joints, w),
            (Mechanism::Hexapod(m), Warm::Hexapod(w)) => m.home_side(&ik.joints, w),
            _ => false,
        }
    }

    /// The home pose (`q = 0`).
    pub fn home_pose(&self) -> Pose {
        dispatch!(self, m => Kinematics::home_pose(m))
    }

    /// Every joint is limited to `[-limit, limit]` (mm).
    pub fn joint_limit_mm(&self) -> f64 {
        dispatch!(self, m => Kinematics::joint_limit_mm(m))
    }

    /// The PSD's frame in the platform frame.
    pub fn platform_from_psd(&self) -> Isometry {
        dispatch!(self, m => Kinematics::platform_from_psd(m))
    }

    /// `world_from_psd` for a given `world_from_platform`.
    pub fn world_from_psd(&self, world_from_platform: &Isometry) -> Isometry {
        world_from_platform.compose(&self.platform_from_psd())
    }

    /// Closed-form inverse kinematics with the warm start at the pose. Joint limits are not
    /// checked here: see [`Mechanism::check_limits`].
    pub fn inverse(&self, pose: &Pose) -> Result<IkSolution, IkError> {
        match self {
            Mechanism::Pprs(m) => {
                let (joints, warm) = m.inverse_with_warm(pose)?;
                Ok(IkSolution {
                    joints,
                    warm: Warm::Pprs(warm),
                })
            }
            Mechanism::Hexapod(m) => {
                let (joints, warm) = Kinematics::inverse(m, pose)?;
                Ok(IkSolution {
                    joints,
                    warm: Warm::Hexapod(warm),
                })
            }
        }
    }

    /// Checks every joint against `[-limit, limit]`; reports the first one beyond (or NaN).
    pub fn check_limits(&self, q: &JointsMm) -> Result<(), JointLimitError> {
        self.check_limits_with_margin(q, 0.0)
    }

    /// Checks every joint against `[-(limit - margin), limit - margin]`.
    pub fn check_limits_with_margin(
        &self,
        q: &JointsMm,
        margin_mm: f64,
    ) -> Result<(), JointLimitError> {
        let names: &'static [&'static str; 6] = match self {
            Mechanism::Pprs(_) => &Pprs::JOINT_NAMES,
            Mechanism::Hexapod(_) => &Hexapod::JOINT_NAMES,
        };
        kinematics::joints_within(q, self.joint_limit_mm() - margin_mm, names)
    }

    /// The warm start of a cold FK (from home).
    pub fn cold_start(&self) -> Warm {
        match self {
            Mechanism::Pprs(m) => Warm::Pprs(m.cold_start()),
            Mechanism::Hexapod(m) => Warm::Hexapod(Kinematics::cold_start(m)),
        }
    }

    /// Forward kinematics of `q` from `warm`, which it updates for the next solve. A warm start
    /// of another mechanism is replaced by a cold start.
    pub fn forward(&self, q: &JointsMm, warm: &mut Warm) -> Result<ForwardSolution, FkError> {
        match (self, warm) {
            (Mechanism::Pprs(m), Warm::Pprs(w)) => Kinematics::forward(m, q, w),
            (Mechanism::Hexapod(m), Warm::Hexapod(w)) => Kinematics::forward(m, q, w),
            (m, warm) => {
                *warm = m.cold_start();
                m.forward(q, warm)
            }
        }
    }

    /// The admissibility of `pose` (docs/mechanisms.md): the IK, the limits minus `margin_mm`, the
    /// singularity side and the cold FK round trip, as far as `extent` says; an error when the IK
    /// fails.
    pub fn admissibility(
        &self,
        pose: &Pose,
        margin_mm: f64,
        extent: Extent,
    ) -> Result<Admissibility, IkError> {
        dispatch!(self, m => Kinematics::admissibility(m, pose, margin_mm, extent))
    }

    /// True when `pose` is admissible with the joint margin (mm).
    pub fn admissible(&self, pose: &Pose, margin_mm: f64) -> bool {
        self.admissibility(pose, margin_mm, Extent::UntilRejected)
            .is_ok_and(|a| a.admissible())
    }
}

impl Kinematics for Pprs {
    type Warm = kinematics::FkWarm;
    const KIND: &'static str = "3xPPRS";
    const JOINT_NAMES: [&'static str; 6] = kinematics::JOINT_NAMES;

    fn home_side(&self, q: &JointsMm, warm: &Self::Warm) -> bool {
        self.in_working_mode(q, &warm.phi)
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

    fn inverse(&self, pose: &Pose) -> Result<(JointsMm, Self::Warm), IkError> {
        Ok(self.inverse_with_warm(pose)?)
    }

    fn cold_start(&self) -> Self::Warm {
        Pprs::cold_start(self)
    }

    fn forward(&self, q: &JointsMm, warm: &mut Self::Warm) -> Result<ForwardSolution, FkError> {
        let (pose, sol) = self.forward_pose(q, warm)?;
        Ok(ForwardSolution {
            pose,
            iterations: sol.iterations,
        })
    }

    fn admissibility(
        &self,
        pose: &Pose,
        margin_mm: f64,
        extent: Extent,
    ) -> Result<Admissibility, IkError> {
        let a = Pprs::admissibility(self, pose, margin_mm, extent)?;
        Ok(Admissibility {
            ik: IkSolution {
                joints: a.ik.joints,
                warm: Warm::Pprs(kinematics::FkWarm::at(a.ik.phi)),
            },
            beyond_limits: a.beyond_limits,
            round_trip: a.round_trip,
        })
    }
}

impl Kinematics for Hexapod {
    type Warm = HexWarm;
    const KIND: &'static str = "6-UPS";
    const JOINT_NAMES: [&'static str; 6] = ["l1", "l2", "l3", "l4", "l5", "l6"];

    fn home_side(&self, _q: &JointsMm, warm: &HexWarm) -> bool {
        self.determinant(&warm.pose)
            .is_ok_and(|det| det * self.home_det() > 0.0)
    }

    fn home_pose(&self) -> Pose {
        Hexapod::home_pose(self)
    }

    fn joint_limit_mm(&self) -> f64 {
        Hexapod::joint_limit_mm(self)
    }

    fn platform_from_psd(&self) -> Isometry {
        // The reported platform frame is the PSD frame (docs/mechanisms.md).
        Isometry::IDENTITY
    }

    fn inverse(&self, pose: &Pose) -> Result<(JointsMm, HexWarm), IkError> {
        Ok((Hexapod::inverse(self, pose)?, HexWarm::at(*pose)))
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
            return Err(FkError::WrongAssembly { phi: None, det });
        }
        Ok(ForwardSolution {
            pose: sol.pose,
            iterations: sol.iterations,
        })
    }

    fn admissibility(
        &self,
        pose: &Pose,
        margin_mm: f64,
        extent: Extent,
    ) -> Result<Admissibility, IkError> {
        let joints = Hexapod::inverse(self, pose)?;
        let ik = IkSolution {
            joints,
            warm: Warm::Hexapod(HexWarm::at(*pose)),
        };
        let beyond_limits = kinematics::joints_within(
            &joints,
            Kinematics::joint_limit_mm(self) - margin_mm,
            &Self::JOINT_NAMES,
        )
        .err();
        let round_trip = if beyond_limits.is_some() && extent == Extent::UntilRejected {
            RoundTrip::NotTried
        } else {
            self.round_trip(pose, &joints)
        };
        Ok(Admissibility {
            ik,
            beyond_limits,
            round_trip,
        })
    }
}

impl Hexapod {
    /// The singularity side of `pose` and the cold FK round trip of its joints `q`.
    fn round_trip(&self, pose: &Pose, q: &JointsMm) -> RoundTrip {
        if !self.home_side(q, &HexWarm::at(*pose)) {
            return RoundTrip::WrongMode;
        }
        match self.forward_cold(q) {
            Err(_) => RoundTrip::FkFailed,
            Ok(sol) => {
                let offset = sol.pose.offset_from(pose);
                RoundTrip::Compared(
                    offset
                        .iter()
                        .all(|d| d.abs() <= crate::hexapod::ROUND_TRIP_TOL),
                )
            }
        }
    }
}

/// The hexapod's FK failure as the shared [`FkError`].
fn fk_error(e: HexFkError) -> FkError {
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
    fn both_mechanisms_round_trip_through_the_seam() {
        for m in [
            Mechanism::paper(),
            Mechanism::Hexapod(Hexapod::default_geometry()),
        ] {
            let home = m.home_pose();
            let off = home.offset_from(&Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0));
            assert!(
                off.iter().all(|d| d.abs() < 1e-12),
                "{}: {home:?}",
                m.kind()
            );
            let pose = Pose::new(3.0, 302.0, -2.0, 1.5, -2.0, 1.0);
            let ik = m.inverse(&pose).unwrap();
            let mut warm = m.cold_start();
            let sol = m.forward(&ik.joints, &mut warm).unwrap();
            let off = sol.pose.offset_from(&pose);
            assert!(off.iter().all(|d| d.abs() < 1e-9), "{}: {off:?}", m.kind());
            let a = m.admissibility(&pose, 0.5, Extent::Complete).unwrap();
            assert!(a.admissible(), "{}: {a:?}", m.kind());
            // Beyond the stroke: rejected by the limits, every check still run when asked.
            let far = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 60.0);
            if let Ok(a) = m.admissibility(&far, 0.0, Extent::Complete) {
                assert!(!a.admissible(), "{}", m.kind());
            }
        }
    }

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
            phi: None,
            det: -1.5e3,
        };
        assert_eq!(
            wrong.to_string(),
            "forward kinematics converged to an assembly mode not connected to home \
             (Jacobian determinant -1.500e3, of the other sign than at home)"
        );
        let pprs = FkError::WrongAssembly {
            phi: Some([0.5f64.to_radians(), 0.0, -1.0f64.to_radians()]),
            det: -2.0,
        };
        assert_eq!(
            pprs.to_string(),
            "forward kinematics converged to an assembly mode not connected to home \
             (phi = 0.500, 0.000, -1.000 deg; det d(A10)/d(phi) = -2.000e0, positive at home)"
        );
    }

    #[test]
    fn joint_limit_errors_name_the_mechanisms_joints() {
        let q = [0.0, 0.0, -31.0, 0.0, 0.0, 0.0];
        let pprs = Mechanism::paper().check_limits(&q).unwrap_err();
        assert_eq!(pprs.to_string(), "joint s3 = -31.000000 mm beyond +-30 mm");
        let hexapod = Mechanism::Hexapod(Hexapod::default_geometry());
        let limit = hexapod.joint_limit_mm();
        let q = [0.0, 0.0, 0.0, 0.0, limit + 1.0, 0.0];
        let e = hexapod.check_limits(&q).unwrap_err();
        assert_eq!((e.joint, *e.names), (4, Hexapod::JOINT_NAMES));
        assert!(e.to_string().starts_with("joint l5 = "), "{e}");
    }

    #[test]
    fn home_is_on_home_side_and_names_are_per_kind() {
        for m in [
            Mechanism::paper(),
            Mechanism::Hexapod(Hexapod::default_geometry()),
        ] {
            let ik = m.inverse(&m.home_pose()).unwrap();
            assert!(m.home_side(&ik), "{}", m.kind());
        }
        assert_eq!(Mechanism::paper().joint_names()[3], "u1");
        let hex = Mechanism::Hexapod(Hexapod::default_geometry());
        assert_eq!(hex.joint_names()[5], "l6");
        // A warm start of the other mechanism says nothing about the side: not home's.
        let ik = hex.inverse(&hex.home_pose()).unwrap();
        let foreign = IkSolution {
            warm: Mechanism::paper().cold_start(),
            ..ik
        };
        assert!(!hex.home_side(&foreign));
    }

    #[test]
    fn a_warm_start_of_another_mechanism_starts_cold() {
        let m = Mechanism::Hexapod(Hexapod::default_geometry());
        let pose = Pose::new(1.0, 301.0, 1.0, 1.0, 1.0, 1.0);
        let ik = m.inverse(&pose).unwrap();
        let mut warm = Mechanism::paper().cold_start();
        let sol = m.forward(&ik.joints, &mut warm).unwrap();
        assert!(sol.pose.offset_from(&pose).iter().all(|d| d.abs() < 1e-9));
        assert!(matches!(warm, Warm::Hexapod(w) if w.pose == sol.pose));
    }
}
