//! The seam between the LOS method and a parallel mechanism.
//!
//! The source, the rays, the PSD readings, the estimator and the correction rule
//! `dq = IK(P_d) - IK(P_est)` never look inside the mechanism (`docs/mechanisms.md`): they need a
//! home pose, six joints with a stroke, a closed-form IK, an FK warm-started from the previous
//! pose (cold from home), the admissibility test and the PSD's mounting. [`Kinematics`] is that
//! contract, with the vocabulary every mechanism shares: the joint vector ([`JointsMm`]), the
//! failures ([`IkError`], [`FkError`], [`JointLimitError`]) and the admissibility
//! ([`Admissibility`], one rule with a tolerance per mechanism).
//!
//! The engine (the loop, the sampler, the runner) is generic over [`Kinematics`] and
//! monomorphized for each implementation. The shipped ones are folders of their own (the
//! paper's 3xPPRS, `crate::pprs`, and the 6-UPS hexapod, `crate::hexapod`), listed once in
//! `crate::mechanisms`, whose enum is what an experiment file's `kind` picks; a mechanism of a
//! user's own implements [`Kinematics`] outside the library (`examples/hexaglide/`).

mod admissibility;
mod build;
pub mod derivatives;
mod error;
mod joints;

pub use admissibility::{round_trips, Admissibility, Extent, RoundTrip};
pub use build::{BuildError, GeometryValues, MAX_GEOMETRY};
pub use derivatives::{DerivativeError, JointDerivatives};
pub use error::{FkError, IkError};
pub use joints::{joints_within, JointLimitError, JointsMm};

use crate::geometry::{Isometry, Pose};

/// Tolerance of the cold-start FK round trip (mm and deg) of a mechanism that names none: every
/// component within 1e-7.
pub const ROUND_TRIP_TOL: f64 = 1e-7;

/// An inverse-kinematics solution: the joints and the warm start of an FK at that pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution<W> {
    /// The joints (mm).
    pub joints: JointsMm,
    /// Where an FK of these joints starts (the pose's own branch values).
    pub warm: W,
}

/// A forward-kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForwardSolution {
    /// The platform pose.
    pub pose: Pose,
    /// Newton iterations used.
    pub iterations: usize,
}

/// What the method needs of a parallel mechanism with six actuated joints.
///
/// Required: the kind and joint names, the home pose, the stroke, the IK, the FK with its warm
/// start and the singularity side. Everything else has a default: the PSD frame is the platform
/// frame, the round-trip tolerance is [`ROUND_TRIP_TOL`], and the admissibility is the one rule
/// of `crate::mechanism::Admissibility` (a mechanism may decide it faster, never differently).
pub trait Kinematics: Sync {
    /// What one forward solve hands the next (a warm start).
    type Warm: Copy + std::fmt::Debug + PartialEq + Send + Sync;

    /// The `kind` of the experiment file's `[mechanism]` (`"3xPPRS"`, `"6-UPS"`), or the name of
    /// a user's own mechanism.
    fn kind(&self) -> &'static str;
    /// The joints' names, in the order of [`JointsMm`].
    fn joint_names(&self) -> &'static [&'static str; 6];
    /// The home pose (`q = 0`).
    fn home_pose(&self) -> Pose;
    /// Every joint is limited to `[-limit, limit]` (mm).
    fn joint_limit_mm(&self) -> f64;
    /// Closed-form IK (on the working branch, where the mechanism has branches), with the warm
    /// start an FK of those joints starts from. Joint limits are not checked here.
    fn inverse(&self, pose: &Pose) -> Result<IkSolution<Self::Warm>, IkError>;
    /// The warm start of a cold FK (from home).
    fn cold_start(&self) -> Self::Warm;
    /// FK of `q` from `warm`, which it updates for the next solve; a root on the other side of
    /// a singularity from home is [`FkError::WrongAssembly`].
    fn forward(&self, q: &JointsMm, warm: &mut Self::Warm) -> Result<ForwardSolution, FkError>;
    /// True when the IK solution `ik` lies on home's side of every direct-kinematic singularity
    /// (the FK Jacobian's determinant has its sign at home).
    fn home_side(&self, ik: &IkSolution<Self::Warm>) -> bool;

    /// The PSD's frame in the platform frame (default: the platform frame is the PSD frame).
    fn platform_from_psd(&self) -> Isometry {
        Isometry::IDENTITY
    }

    /// [`Kinematics::forward`] with the platform's frame in the world (`world_from_platform`)
    /// of the pose it returns. Default: the pose's frame; a mechanism whose FK builds the frame
    /// first returns that one, without the Euler angles' round trip.
    fn forward_frame(
        &self,
        q: &JointsMm,
        warm: &mut Self::Warm,
    ) -> Result<(ForwardSolution, Isometry), FkError> {
        self.forward(q, warm)
            .map(|sol| (sol, sol.pose.to_isometry()))
    }

    /// [`Kinematics::inverse`] of `pose`, whose frame in the world (`world_from_platform`) is
    /// known too (an estimate's). Default: the IK of the pose; a mechanism whose IK starts from
    /// the frame takes it as it is, without the Euler angles' round trip.
    fn inverse_at(
        &self,
        pose: &Pose,
        world_from_platform: &Isometry,
    ) -> Result<IkSolution<Self::Warm>, IkError> {
        let _ = world_from_platform;
        self.inverse(pose)
    }

    /// FK of `q` cold-started from home (the admissibility's round trip). Default: [`Kinematics::forward`]
    /// from [`Kinematics::cold_start`]; a mechanism may solve from afar its own way.
    fn forward_cold(&self, q: &JointsMm) -> Result<ForwardSolution, FkError> {
        self.forward(q, &mut self.cold_start())
    }

    /// The cold FK round trip's tolerance (mm and deg).
    fn round_trip_tol(&self) -> f64 {
        ROUND_TRIP_TOL
    }

    /// The admissibility of `pose` with a joint margin (mm), as far as `extent` says; an error
    /// when the IK fails. The rule: the IK; every joint within `limit - margin_mm`; home's side
    /// of every singularity ([`Kinematics::home_side`]); a cold FK from home that returns the
    /// pose within [`Kinematics::round_trip_tol`]. With [`Extent::UntilRejected`] a pose beyond
    /// the limits costs no FK.
    fn admissibility(
        &self,
        pose: &Pose,
        margin_mm: f64,
        extent: Extent,
    ) -> Result<Admissibility<IkSolution<Self::Warm>>, IkError> {
        let ik = self.inverse(pose)?;
        let beyond_limits = self.check_limits_with_margin(&ik.joints, margin_mm).err();
        let round_trip = if beyond_limits.is_some() && extent == Extent::UntilRejected {
            RoundTrip::NotTried
        } else {
            self.round_trip(pose, &ik)
        };
        Ok(Admissibility {
            ik,
            beyond_limits,
            round_trip,
        })
    }

    /// The singularity side and the cold FK round trip of `pose`, whose IK is `ik`: not on
    /// home's side ([`Kinematics::home_side`]) is [`RoundTrip::WrongMode`]; otherwise
    /// [`Kinematics::forward_cold`] and the comparison within [`Kinematics::round_trip_tol`].
    /// A mechanism may decide it faster (the 3xPPRS proves some round trips without building
    /// the pose), never differently.
    fn round_trip(&self, pose: &Pose, ik: &IkSolution<Self::Warm>) -> RoundTrip {
        if !self.home_side(ik) {
            return RoundTrip::WrongMode;
        }
        match self.forward_cold(&ik.joints) {
            Err(_) => RoundTrip::FkFailed,
            Ok(sol) => RoundTrip::Compared(round_trips(&sol.pose, pose, self.round_trip_tol())),
        }
    }

    /// True when `pose` is admissible with the joint margin (mm).
    fn admissible(&self, pose: &Pose, margin_mm: f64) -> bool {
        self.admissibility(pose, margin_mm, Extent::UntilRejected)
            .is_ok_and(|a| a.admissible())
    }

    /// Checks every joint against `[-limit, limit]`; reports the first one beyond (or NaN).
    fn check_limits(&self, q: &JointsMm) -> Result<(), JointLimitError> {
        self.check_limits_with_margin(q, 0.0)
    }

    /// Checks every joint against `[-(limit - margin), limit - margin]`.
    fn check_limits_with_margin(
        &self,
        q: &JointsMm,
        margin_mm: f64,
    ) -> Result<(), JointLimitError> {
        joints_within(q, self.joint_limit_mm() - margin_mm, self.joint_names())
    }

    /// `world_from_psd` for a given `world_from_platform`.
    fn world_from_psd(&self, world_from_platform: &Isometry) -> Isometry {
        world_from_platform.compose(&self.platform_from_psd())
    }

    /// The numbers the mechanism is built from, in its own order and units: what its as-built
    /// geometry keys hold (`docs/as-built.md`). Default: none, and the mechanism is always built
    /// as modelled.
    fn geometry(&self) -> GeometryValues {
        GeometryValues::NONE
    }

    /// The standard deviation of geometry value `index` in a tolerance draw of `sigma_mm` per
    /// dimension, `geometry` holding the draw's means. Default: `sigma_mm` (a length); a value in
    /// other units scales it (the 3xPPRS's rail angles move by `sigma / Rb`).
    fn geometry_sigma(&self, sigma_mm: f64, index: usize, geometry: &GeometryValues) -> f64 {
        let _ = (index, geometry);
        sigma_mm
    }

    /// The mechanism built to `geometry` (the frames that put home where the model has it stay
    /// the model's), and the shift (mm) that makes the machine's joints `q + shift` stand where
    /// the model's `q` would (the hexapod's home legs differ: `l0_model - l0_machine`).
    ///
    /// # Errors
    /// When `geometry` gives no valid mechanism, or (the default) when the mechanism cannot be
    /// built otherwise than modelled.
    fn built(&self, geometry: &GeometryValues) -> Result<(Self, JointsMm), BuildError>
    where
        Self: Sized,
    {
        let _ = geometry;
        Err(BuildError::Unsupported)
    }

    /// At each of `poses`, the derivatives of the joints that place `machine` (this model built
    /// to `geometry`, or the model itself) there, less the build's shift, with respect to the
    /// pose and (with `with_geometry`) to the geometry values: what a calibration's Jacobian
    /// takes through the FK by the implicit function theorem ([`derivatives`]). Default:
    /// central differences ([`derivatives::by_differences`]); a mechanism may write them in
    /// closed form, never differently.
    ///
    /// # Errors
    /// When the IK fails near a pose, or a nearby machine cannot be built.
    fn joint_derivatives(
        &self,
        machine: &Self,
        geometry: &GeometryValues,
        poses: &[Pose],
        with_geometry: bool,
    ) -> Result<Vec<JointDerivatives>, DerivativeError>
    where
        Self: Sized,
    {
        derivatives::by_differences(self, machine, geometry, poses, with_geometry)
    }
}
