//! The shipped mechanisms, listed once: the closed set that an experiment file's `[mechanism]
//! kind` picks from. Adding a kind is one variant here (and its folder, with its
//! [`Kinematics`] implementation, and its `[mechanism]` part in `experiment/spec/mechanism.rs`).
//!
//! The engine is generic over [`Kinematics`]; [`Mechanism`] implements it by a `match` per call
//! (static dispatch, no vtable, no allocation), so the spec, the runner, the trial report and the
//! Python package hold "the mechanism of this experiment" as one `Copy` value chosen at run time.
//! A mechanism of a user's own needs no variant: the engine runs it directly
//! (`examples/hexaglide/`).

use crate::geometry::{Isometry, Pose};
use crate::hexapod::{HexWarm, Hexapod};
use crate::mechanism::{
    BuildError, DerivativeError, FkError, ForwardSolution, GeometryValues, IkError, IkSolution,
    JointDerivatives, JointsMm, Kinematics, RoundTrip,
};
use crate::pprs::{FkWarm, Pprs};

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
    Pprs(FkWarm),
    /// The hexapod: the pose to start Newton from and the last Jacobian's factors.
    Hexapod(HexWarm),
}

/// Every `kind` a `[mechanism]` section may name, in the order files list them.
pub const KINDS: [&str; 2] = [crate::pprs::KIND, crate::hexapod::KIND];

/// Dispatches a call to the variant's implementation.
macro_rules! dispatch {
    ($self:expr, $m:ident => $body:expr) => {
        match $self {
            Mechanism::Pprs($m) => $body,
            Mechanism::Hexapod($m) => $body,
        }
    };
}

/// An IK solution of a variant, with its warm start wrapped.
fn wrap<W>(ik: IkSolution<W>, warm: impl FnOnce(W) -> Warm) -> IkSolution<Warm> {
    IkSolution {
        joints: ik.joints,
        warm: warm(ik.warm),
    }
}

impl Mechanism {
    /// The paper's 3xPPRS with joints limited to +-30 mm.
    pub fn paper() -> Mechanism {
        Mechanism::Pprs(Pprs::paper())
    }
}

impl Kinematics for Mechanism {
    type Warm = Warm;

    fn kind(&self) -> &'static str {
        dispatch!(self, m => m.kind())
    }

    fn joint_names(&self) -> &'static [&'static str; 6] {
        dispatch!(self, m => m.joint_names())
    }

    fn home_pose(&self) -> Pose {
        dispatch!(self, m => Kinematics::home_pose(m))
    }

    fn joint_limit_mm(&self) -> f64 {
        dispatch!(self, m => Kinematics::joint_limit_mm(m))
    }

    fn platform_from_psd(&self) -> Isometry {
        dispatch!(self, m => Kinematics::platform_from_psd(m))
    }

    fn inverse(&self, pose: &Pose) -> Result<IkSolution<Warm>, IkError> {
        match self {
            Mechanism::Pprs(m) => Kinematics::inverse(m, pose).map(|ik| wrap(ik, Warm::Pprs)),
            Mechanism::Hexapod(m) => Kinematics::inverse(m, pose).map(|ik| wrap(ik, Warm::Hexapod)),
        }
    }

    fn cold_start(&self) -> Warm {
        match self {
            Mechanism::Pprs(m) => Warm::Pprs(Kinematics::cold_start(m)),
            Mechanism::Hexapod(m) => Warm::Hexapod(Kinematics::cold_start(m)),
        }
    }

    /// A warm start of another mechanism is replaced by a cold start.
    fn forward(&self, q: &JointsMm, warm: &mut Warm) -> Result<ForwardSolution, FkError> {
        match (self, warm) {
            (Mechanism::Pprs(m), Warm::Pprs(w)) => Kinematics::forward(m, q, w),
            (Mechanism::Hexapod(m), Warm::Hexapod(w)) => Kinematics::forward(m, q, w),
            (m, warm) => {
                *warm = m.cold_start();
                m.forward(q, warm)
            }
        }
    }

    /// As [`Kinematics::forward`]: a warm start of another mechanism is replaced by a cold one.
    fn forward_frame(
        &self,
        q: &JointsMm,
        warm: &mut Warm,
    ) -> Result<(ForwardSolution, Isometry), FkError> {
        match (self, warm) {
            (Mechanism::Pprs(m), Warm::Pprs(w)) => Kinematics::forward_frame(m, q, w),
            (Mechanism::Hexapod(m), Warm::Hexapod(w)) => Kinematics::forward_frame(m, q, w),
            (m, warm) => {
                *warm = m.cold_start();
                m.forward_frame(q, warm)
            }
        }
    }

    fn inverse_at(&self, pose: &Pose, frame: &Isometry) -> Result<IkSolution<Warm>, IkError> {
        match self {
            Mechanism::Pprs(m) => {
                Kinematics::inverse_at(m, pose, frame).map(|ik| wrap(ik, Warm::Pprs))
            }
            Mechanism::Hexapod(m) => {
                Kinematics::inverse_at(m, pose, frame).map(|ik| wrap(ik, Warm::Hexapod))
            }
        }
    }

    /// A warm start of another mechanism says nothing about the side: not home's.
    fn home_side(&self, ik: &IkSolution<Warm>) -> bool {
        match (self, &ik.warm) {
            (Mechanism::Pprs(m), Warm::Pprs(w)) => m.home_side(&IkSolution {
                joints: ik.joints,
                warm: *w,
            }),
            (Mechanism::Hexapod(m), Warm::Hexapod(w)) => m.home_side(&IkSolution {
                joints: ik.joints,
                warm: *w,
            }),
            _ => false,
        }
    }

    fn forward_cold(&self, q: &JointsMm) -> Result<ForwardSolution, FkError> {
        dispatch!(self, m => Kinematics::forward_cold(m, q))
    }

    fn round_trip_tol(&self) -> f64 {
        dispatch!(self, m => m.round_trip_tol())
    }

    fn round_trip(&self, pose: &Pose, ik: &IkSolution<Warm>) -> RoundTrip {
        match (self, &ik.warm) {
            (Mechanism::Pprs(m), Warm::Pprs(w)) => Kinematics::round_trip(
                m,
                pose,
                &IkSolution {
                    joints: ik.joints,
                    warm: *w,
                },
            ),
            (Mechanism::Hexapod(m), Warm::Hexapod(w)) => Kinematics::round_trip(
                m,
                pose,
                &IkSolution {
                    joints: ik.joints,
                    warm: *w,
                },
            ),
            _ => RoundTrip::WrongMode,
        }
    }

    fn geometry(&self) -> GeometryValues {
        dispatch!(self, m => m.geometry())
    }

    fn geometry_sigma(&self, sigma_mm: f64, index: usize, geometry: &GeometryValues) -> f64 {
        dispatch!(self, m => m.geometry_sigma(sigma_mm, index, geometry))
    }

    fn built(&self, geometry: &GeometryValues) -> Result<(Mechanism, JointsMm), BuildError> {
        match self {
            Mechanism::Pprs(m) => m.built(geometry).map(|(b, s)| (Mechanism::Pprs(b), s)),
            Mechanism::Hexapod(m) => m.built(geometry).map(|(b, s)| (Mechanism::Hexapod(b), s)),
        }
    }

    /// The variant's own; a machine of another variant is [`DerivativeError::OtherKind`].
    fn joint_derivatives(
        &self,
        machine: &Mechanism,
        geometry: &GeometryValues,
        poses: &[Pose],
        with_geometry: bool,
    ) -> Result<Vec<JointDerivatives>, DerivativeError> {
        match (self, machine) {
            (Mechanism::Pprs(m), Mechanism::Pprs(b)) => {
                m.joint_derivatives(b, geometry, poses, with_geometry)
            }
            (Mechanism::Hexapod(m), Mechanism::Hexapod(b)) => {
                m.joint_derivatives(b, geometry, poses, with_geometry)
            }
            _ => Err(DerivativeError::OtherKind),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::Extent;

    /// The hexapod's closed form against the default's central differences of the IK and of the
    /// build, on a machine built otherwise than modelled, at a pose away from home.
    #[test]
    fn closed_form_joint_derivatives_are_the_central_differences() {
        {
            let model = Mechanism::Hexapod(Hexapod::default_geometry());
            let mut geometry = model.geometry();
            let mean = geometry;
            for (i, v) in geometry.as_mut_slice().iter_mut().enumerate() {
                *v += model.geometry_sigma(0.05, i, &mean) * ((i as f64) * 2.3).cos();
            }
            let machine = model.built(&geometry).unwrap().0;
            let mut pose = model.home_pose();
            for (i, v) in pose.0.iter_mut().enumerate() {
                *v += [1.5, -2.0, 1.0, 2.0, -1.5, 3.0][i];
            }
            let exact = model
                .joint_derivatives(&machine, &geometry, &[pose], true)
                .unwrap();
            let by_differences = crate::mechanism::derivatives::by_differences(
                &model,
                &machine,
                &geometry,
                &[pose],
                true,
            )
            .unwrap();
            let (a, b) = (&exact[0], &by_differences[0]);
            let rows = a.pose.iter().zip(&b.pose);
            let columns = a.geometry.iter().zip(&b.geometry).take(geometry.len());
            let scale = b.pose.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            for (x, y) in rows.chain(columns) {
                for (u, v) in x.iter().zip(y) {
                    assert!(
                        (u - v).abs() <= 1e-7 * scale,
                        "{}: {u} against {v}",
                        model.kind()
                    );
                }
            }
        }
    }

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
    fn the_pprs_wrong_assembly_names_its_jacobian() {
        let pprs = FkError::WrongAssembly {
            det: -2.0,
            jacobian: "d(A10)/d(phi)",
            home_positive: true,
        };
        assert_eq!(
            pprs.to_string(),
            "forward kinematics converged to an assembly mode not connected to home \
             (det d(A10)/d(phi) = -2.000e0, positive at home)"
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
        assert_eq!((e.joint, *e.names), (4, crate::hexapod::JOINT_NAMES));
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
        assert_eq!(KINDS, [Mechanism::paper().kind(), hex.kind()]);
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
