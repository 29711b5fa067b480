//! The correction loop (the paper's Section III.C, Figure 3; conventions of `MODEL.md`).
//!
//! The platform starts at `IK(P_start)` (exact start) or at `(1 + eta) IK(P_start)` (from home).
//! Move 1 commands `IK(P_d) - IK(P_start)`. Measurement k estimates `P_est,k` from the PSD
//! readings; `offset_k = P_est,k - P_d`. The loop has converged at k when every offset component is
//! within the tolerance; otherwise it commands `IK(P_d) - IK(P_est,k)` and measures again.
//! One trial allocates nothing: its state lives on the stack, and per-iteration records go to an
//! [`Observer`] chosen by the caller.

use rand::Rng;

use crate::actuation::Actuation;
use crate::estimation::{self, EstimationError, EstimatorConfig, Method};
use crate::fisher;
use crate::geometry::Pose;
use crate::kinematics::{FkError, IkError, JointLimitError, JointsMm, Mechanism};
use crate::sensing::{PsdMiss, Sensing};

/// Default translation tolerance (mm), Table B1's heading.
pub const DEFAULT_TOLERANCE_MM: f64 = 0.00012;
/// Default rotation tolerance (deg), Table B1's heading (the prose's 0.000035 is a typo).
pub const DEFAULT_TOLERANCE_DEG: f64 = 0.00035;
/// Default maximum number of measurements.
pub const DEFAULT_MAX_ITERATIONS: usize = 10;

/// Where the platform is before move 1.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StartMode {
    /// Exactly at `IK(P_start)`.
    #[default]
    Exact,
    /// At `(1 + eta) IK(P_start)`: it reached the start from home with the same error.
    FromHome,
}

impl StartMode {
    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            StartMode::Exact => "exact",
            StartMode::FromHome => "from-home",
        }
    }
}

/// Settings of the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopConfig {
    /// Translation tolerance (mm).
    pub tolerance_mm: f64,
    /// Rotation tolerance (deg).
    pub tolerance_deg: f64,
    /// Largest number of measurements (at least 1).
    pub max_iterations: usize,
    /// Run all `max_iterations` measurements without stopping at convergence.
    pub run_all: bool,
    /// Start mode.
    pub start_mode: StartMode,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            tolerance_mm: DEFAULT_TOLERANCE_MM,
            tolerance_deg: DEFAULT_TOLERANCE_DEG,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            run_all: false,
            start_mode: StartMode::Exact,
        }
    }
}

impl LoopConfig {
    /// True when every component of `offset` is within the tolerance.
    pub fn within_tolerance(&self, offset: &[f64; 6]) -> bool {
        offset[..3].iter().all(|v| v.abs() <= self.tolerance_mm)
            && offset[3..].iter().all(|v| v.abs() <= self.tolerance_deg)
    }
}

/// Everything a trial needs besides its poses and its random stream.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Localizer {
    /// The mechanism.
    pub mechanism: Mechanism,
    /// Rays and PSD.
    pub sensing: Sensing,
    /// The estimator's settings.
    pub estimator: EstimatorConfig,
    /// Which estimator the loop uses.
    pub method: estimation::Method,
    /// The actuation error model.
    pub actuation: Actuation,
    /// The loop's settings.
    pub config: LoopConfig,
    /// The observer's sensing study (opt-in; nothing by default).
    pub study: Study,
}

/// Where a sensing study evaluates the Cramér-Rao bound.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BoundMode {
    /// Once per trial, at the desired pose (the bound the tolerance is checked against).
    #[default]
    Desired,
    /// Also at every measurement's true pose.
    PerMeasurement,
}

impl BoundMode {
    /// Every mode, in the order files list them.
    pub const ALL: [BoundMode; 2] = [BoundMode::Desired, BoundMode::PerMeasurement];

    /// The name used in files (`[sensing] bound`).
    pub fn name(self) -> &'static str {
        match self {
            BoundMode::Desired => "desired",
            BoundMode::PerMeasurement => "per-measurement",
        }
    }
}

/// An observer's sensing study with a sensor model on: which estimators run beside the loop's own
/// on every measurement's readings, and where the bound is evaluated. The loop's outcome never
/// depends on it (estimators draw no random numbers), only its cost and the `sensing` block do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Study {
    /// Per method of [`Method::ALL`]: compared on every measurement.
    pub compare: [bool; 3],
    /// Where the bound is evaluated.
    pub bound: BoundMode,
}

impl Study {
    /// Every estimator compared, the bound at every measurement (the engine's behaviour before
    /// studies were opt-in).
    pub const FULL: Study = Study {
        compare: [true; 3],
        bound: BoundMode::PerMeasurement,
    };

    /// The study comparing `methods` (duplicates count once) with the bound where `bound` says.
    pub fn of(methods: &[Method], bound: BoundMode) -> Study {
        Study {
            compare: std::array::from_fn(|k| methods.contains(&Method::ALL[k])),
            bound,
        }
    }

    /// The compared methods, in the order of [`Method::ALL`].
    pub fn methods(&self) -> impl Iterator<Item = Method> + '_ {
        Method::ALL
            .into_iter()
            .zip(self.compare)
            .filter_map(|(m, on)| on.then_some(m))
    }

    /// True when the study does work at each measurement.
    pub fn per_measurement(&self) -> bool {
        self.compare.iter().any(|c| *c) || self.bound == BoundMode::PerMeasurement
    }
}

/// One measurement of the loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IterationRecord {
    /// 1-based measurement index.
    pub iteration: usize,
    /// `P_est - P_d` (mm, deg).
    pub offset: [f64; 6],
    /// The estimated pose.
    pub estimated_pose: Pose,
    /// The true pose (forward kinematics of the actual joints).
    pub true_pose: Pose,
    /// `P_est - P_true` (mm, deg): the estimator's error.
    pub estimation_error: [f64; 6],
    /// The actual joints (mm) at this measurement.
    pub joints_mm: JointsMm,
    /// Cramer-Rao bound on the standard deviation of each pose component (mm, deg) for the
    /// true pose and the sensor model; `None` when readings are exact or the study does not ask
    /// for the bound per measurement ([`BoundMode::PerMeasurement`]).
    pub crlb_std: Option<[f64; 6]>,
    /// The study's estimators on this measurement's readings (only with a sensor model on and a
    /// study that does work per measurement, [`Study::per_measurement`]).
    pub comparison: Option<Comparison>,
}

/// The study's estimators on the same readings, in the order of [`Method::ALL`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Comparison {
    /// Per method: whether it was compared (run for the study) on these readings.
    pub compared: [bool; 3],
    /// Where the bound handed along with the comparison was evaluated: this measurement's true
    /// pose ([`BoundMode::PerMeasurement`]) or the trial's desired pose.
    pub bound: BoundMode,
    /// Estimated minus true pose (mm, deg), or the failure (a method not compared holds
    /// `Err(EstimationError::NonFinite)` and must be skipped by `compared`).
    pub errors: [Result<[f64; 6], EstimationError>; 3],
    /// Whether the estimated PSD normal is closer to the true normal reflected about the mean
    /// ray than to the true normal (the planar mirror solution).
    pub mirror: [bool; 3],
}

/// Receives each measurement of a trial.
pub trait Observer {
    /// Called once per measurement, in order.
    fn iteration(&mut self, record: &IterationRecord);
    /// With a sensor model on and a study that works per measurement, called at every
    /// measurement (also the one where the loop's own estimator fails, which ends the trial
    /// before [`Observer::iteration`]) with the compared estimators' results and the bound that
    /// `comparison.bound` names (the true pose's, or the desired pose's once per trial).
    fn comparison(&mut self, _comparison: &Comparison, _crlb_std: Option<&[f64; 6]>) {}
}

impl Observer for () {
    fn iteration(&mut self, _: &IterationRecord) {}
}

impl Observer for Vec<IterationRecord> {
    fn iteration(&mut self, record: &IterationRecord) {
        self.push(*record);
    }
}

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
}

impl OutcomeKind {
    /// Every kind, in the order summaries list them.
    pub const ALL: [OutcomeKind; 7] = [
        OutcomeKind::Converged,
        OutcomeKind::IterationLimit,
        OutcomeKind::JointLimitExceeded,
        OutcomeKind::FkFailed,
        OutcomeKind::PsdMiss,
        OutcomeKind::EstimationFailed,
        OutcomeKind::CorrectionUnreachable,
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

pub use crate::kinematics::JOINT_NAMES;

impl Localizer {
    /// The paper's set-up: mechanism, default targets, estimator, eta and sigma, tolerances.
    pub fn paper() -> Localizer {
        Localizer {
            mechanism: Mechanism::paper(),
            sensing: Sensing::default(),
            estimator: EstimatorConfig::default(),
            method: estimation::Method::Paper,
            actuation: Actuation::PAPER,
            config: LoopConfig::default(),
            study: Study::default(),
        }
    }

    /// Flags of a start pose whose IK is `q` (cold-start FK from home's angles).
    pub fn start_flags(&self, start: &Pose, q: &JointsMm) -> StartFlags {
        let m = &self.mechanism;
        let beyond_singularity = match m.forward_pose(q, &m.home_phi()) {
            Ok((p, _)) => p.offset_from(start).iter().any(|d| !(d.abs() <= 1e-6)),
            Err(_) => true,
        };
        StartFlags {
            beyond_joint_limits: m.check_limits(q).is_err(),
            beyond_singularity,
        }
    }

    /// Runs one trial from `start` to `desired`, drawing actuation noise (and sensing noise, when a
    /// sensor model is on) from `rng` and reporting each measurement to `observer`. Batches use
    /// [`Localizer::run_streams_split`], with a separate sensing stream.
    pub fn run<R: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        start: &Pose,
        desired: &Pose,
        rng: &mut R,
        observer: &mut O,
    ) -> Result<TrialResult, PoseError> {
        self.run_with_flags(start, desired, None, rng, observer)
    }

    /// [`Localizer::run`] with the start pose's flags already known (they cost a cold-start FK;
    /// a batch knows them from its sampler or computes them once per case).
    pub fn run_with_flags<R: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        start: &Pose,
        desired: &Pose,
        start_flags: Option<StartFlags>,
        rng: &mut R,
        observer: &mut O,
    ) -> Result<TrialResult, PoseError> {
        let mut rng = rng;
        self.run_streams(
            start,
            desired,
            start_flags,
            &mut Streams::Shared(&mut rng),
            observer,
        )
    }

    /// [`Localizer::run_with_flags`] drawing actuation noise from `actuation` and sensing noise
    /// from `sensing` (the batch's streams, `crate::experiment::streams`).
    pub fn run_streams_split<R: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        start: &Pose,
        desired: &Pose,
        start_flags: Option<StartFlags>,
        actuation: &mut R,
        sensing: &mut S,
        observer: &mut O,
    ) -> Result<TrialResult, PoseError> {
        let (mut actuation, mut sensing) = (actuation, sensing);
        self.run_streams(
            start,
            desired,
            start_flags,
            &mut Streams::Split(&mut actuation, &mut sensing),
            observer,
        )
    }

    fn run_streams<O: Observer + ?Sized>(
        &self,
        start: &Pose,
        desired: &Pose,
        start_flags: Option<StartFlags>,
        rng: &mut Streams<'_>,
        observer: &mut O,
    ) -> Result<TrialResult, PoseError> {
        let m = &self.mechanism;
        let ik_start = m.inverse(start).map_err(PoseError::StartUnreachable)?;
        let ik_desired = m.inverse(desired).map_err(PoseError::DesiredUnreachable)?;
        m.check_limits(&ik_desired.joints)
            .map_err(PoseError::DesiredBeyondLimits)?;
        if !m.in_working_mode(&ik_desired.joints, &ik_desired.phi) {
            return Err(PoseError::DesiredBeyondSingularity);
        }
        let start_flags = start_flags.unwrap_or_else(|| self.start_flags(start, &ik_start.joints));
        let mut result = TrialResult {
            outcome: Outcome::IterationLimit,
            converged_at: None,
            iterations: 0,
            first_offset: None,
            final_offset: None,
            final_estimation_error: None,
            desired_joints_mm: ik_desired.joints,
            start_joints_mm: ik_start.joints,
            start_flags,
            desired_crlb_std: None,
            bound_above_tolerance: None,
        };
        result.outcome = self.correct(
            &ik_start.joints,
            &ik_desired,
            desired,
            rng,
            observer,
            &mut result,
        );
        Ok(result)
    }

    fn correct<O: Observer + ?Sized>(
        &self,
        q_start_ik: &JointsMm,
        ik_desired: &crate::kinematics::IkSolution,
        desired: &Pose,
        rng: &mut Streams<'_>,
        observer: &mut O,
        result: &mut TrialResult,
    ) -> Outcome {
        let m = &self.mechanism;
        let cfg = &self.config;
        let q_d = ik_desired.joints;
        let mut q = *q_start_ik;
        if cfg.start_mode == StartMode::FromHome {
            q.iter_mut().for_each(|v| *v *= 1.0 + self.actuation.eta);
        }
        let desired_psd = m.world_from_psd(&desired.to_isometry());
        let aim = self.sensing.aim(&desired_psd);
        let noise = &self.sensing.noise;
        let noisy = !noise.is_exact();
        let est_cfg = EstimatorConfig {
            noise_mm: if noisy {
                noise.reading_sigma_mm(aim.lengths_mm[0])
            } else {
                self.estimator.noise_mm
            },
            ..self.estimator
        };
        if noisy {
            result.desired_crlb_std =
                fisher::crlb(&aim, noise, desired, &desired_psd).map(|b| b.std);
            result.bound_above_tolerance = result.desired_crlb_std.map(|b| {
                std::array::from_fn(|k| {
                    let tol = if k < 3 {
                        cfg.tolerance_mm
                    } else {
                        cfg.tolerance_deg
                    };
                    !(b[k] <= tol)
                })
            });
        }
        let mut phi = ik_desired.phi;
        // Jacobian factors carried across measurements (FK and the two cosine-law systems).
        let mut fk_lu = None;
        // The loop's estimator cache, and the study's (for the compared estimators alone).
        let mut est_cache: [estimation::EstimatorCache; 2] = Default::default();
        let mut believed = *q_start_ik;
        for k in 1..=cfg.max_iterations.max(1) {
            let dq: JointsMm = std::array::from_fn(|i| q_d[i] - believed[i]);
            self.actuation.execute(&mut q, &dq, rng.actuation());
            if let Err(error) = m.check_limits(&q) {
                return Outcome::JointLimitExceeded {
                    iteration: k,
                    error,
                };
            }
            let (true_pose, fk) = match m.forward_pose_cached(&q, &phi, &mut fk_lu) {
                Ok(v) => v,
                Err(error) => {
                    return Outcome::FkFailed {
                        iteration: k,
                        error,
                    }
                }
            };
            phi = fk.phi;
            let psd = m.world_from_psd(&true_pose.to_isometry());
            let readings = match self.sensing.read_noisy(&aim, &psd, rng.sensing()) {
                Ok(r) => r,
                Err(miss) => return Outcome::PsdMiss { iteration: k, miss },
            };
            let (estimated, comparison, crlb_std) = if noisy && self.study.per_measurement() {
                self.study_measurement(
                    &aim,
                    &readings,
                    &psd,
                    &true_pose,
                    result.desired_crlb_std.as_ref(),
                    &est_cfg,
                    &mut est_cache,
                    observer,
                )
            } else {
                let e = estimation::estimate_with(
                    self.method,
                    &aim,
                    &readings,
                    &m.platform_from_psd,
                    &est_cfg,
                    noise,
                    &mut est_cache[0],
                );
                (e, None, None)
            };
            let est = match estimated {
                Ok(e) => e,
                Err(error) => {
                    return Outcome::EstimationFailed {
                        iteration: k,
                        error,
                    }
                }
            };
            let offset = est.pose.offset_from(desired);
            result.iterations = k;
            result.first_offset.get_or_insert(offset);
            result.final_offset = Some(offset);
            let estimation_error = est.pose.offset_from(&true_pose);
            result.final_estimation_error = Some(estimation_error);
            observer.iteration(&IterationRecord {
                iteration: k,
                offset,
                estimated_pose: est.pose,
                true_pose,
                estimation_error,
                joints_mm: q,
                crlb_std,
                comparison,
            });
            if cfg.within_tolerance(&offset) && result.converged_at.is_none() {
                result.converged_at = Some(k);
                if !cfg.run_all {
                    return Outcome::Converged { at: k };
                }
            }
            if k == cfg.max_iterations {
                break;
            }
            believed = match m.inverse(&est.pose) {
                Ok(ik) => ik.joints,
                Err(_) => return Outcome::CorrectionUnreachable { iteration: k },
            };
        }
        match result.converged_at {
            Some(at) => Outcome::Converged { at },
            None => Outcome::IterationLimit,
        }
    }
}

impl Localizer {
    /// One measurement of a study: the loop's estimator (on the loop's cache, as without a study)
    /// and the compared ones (on a cache of their own) on the same readings, each run once; the
    /// bound where the study asks for it; all reported to the observer.
    #[allow(clippy::too_many_arguments)]
    fn study_measurement<O: Observer + ?Sized>(
        &self,
        aim: &crate::sensing::Aim,
        readings: &crate::sensing::Readings,
        psd: &crate::geometry::Isometry,
        true_pose: &Pose,
        desired_crlb_std: Option<&[f64; 6]>,
        est_cfg: &EstimatorConfig,
        est_cache: &mut [estimation::EstimatorCache; 2],
        observer: &mut O,
    ) -> MeasuredEstimate {
        let noise = &self.sensing.noise;
        let [own_cache, study_cache] = est_cache;
        let all = estimation::estimate_study(
            self.method,
            self.study.compare,
            aim,
            readings,
            &self.mechanism.platform_from_psd,
            est_cfg,
            noise,
            own_cache,
            study_cache,
        );
        let crlb = match self.study.bound {
            BoundMode::PerMeasurement => fisher::crlb(aim, noise, true_pose, psd).map(|b| b.std),
            BoundMode::Desired => None,
        };
        let comparison = compare(&self.study, aim, psd, true_pose, &all);
        let bound = crlb.as_ref().or(desired_crlb_std);
        observer.comparison(&comparison, bound);
        let k = Method::ALL
            .iter()
            .position(|x| *x == self.method)
            .unwrap_or(0);
        (all[k], Some(comparison), crlb)
    }
}

/// The loop's estimate, the study's comparison and the bound at the true pose of a measurement.
type MeasuredEstimate = (
    Result<estimation::Estimate, EstimationError>,
    Option<Comparison>,
    Option<[f64; 6]>,
);

/// The random streams of a trial: one for everything, or actuation and sensing apart.
enum Streams<'a> {
    Shared(&'a mut dyn Rng),
    Split(&'a mut dyn Rng, &'a mut dyn Rng),
}

impl Streams<'_> {
    fn actuation(&mut self) -> &mut dyn Rng {
        match self {
            Streams::Shared(r) | Streams::Split(r, _) => &mut **r,
        }
    }
    fn sensing(&mut self) -> &mut dyn Rng {
        match self {
            Streams::Shared(r) | Streams::Split(_, r) => &mut **r,
        }
    }
}

/// Estimation errors and mirror picks of the compared estimators.
fn compare(
    study: &Study,
    aim: &crate::sensing::Aim,
    true_psd: &crate::geometry::Isometry,
    true_pose: &Pose,
    all: &[Result<estimation::Estimate, EstimationError>; 3],
) -> Comparison {
    let mut out = Comparison {
        compared: study.compare,
        bound: study.bound,
        errors: [Err(EstimationError::NonFinite); 3],
        mirror: [false; 3],
    };
    for (k, e) in all.iter().enumerate() {
        if !study.compare[k] {
            continue;
        }
        out.errors[k] = e.map(|e| e.pose.offset_from(true_pose));
        if let Ok(e) = e {
            out.mirror[k] = estimation::picks_mirror(aim, true_psd, &e.world_from_psd);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn noise_free_without_error_converges_at_once() {
        let mut loc = Localizer::paper();
        loc.actuation = Actuation {
            eta: 0.0,
            sigma_mm: 0.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let home = loc.mechanism.home_pose();
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let r = loc.run(&home, &desired, &mut rng, &mut ()).unwrap();
        assert_eq!(r.outcome, Outcome::Converged { at: 1 });
        assert!(r.final_offset.unwrap().iter().all(|v| v.abs() < 1e-9));
    }

    #[test]
    fn the_loop_does_not_depend_on_the_study() {
        use crate::sensing::SensorNoise;
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        for method in Method::ALL {
            let mut loc = Localizer::paper();
            loc.sensing.noise = SensorNoise {
                psd_sigma_mm: 3e-6,
                ..SensorNoise::EXACT
            };
            loc.method = method;
            loc.config.run_all = true;
            let home = loc.mechanism.home_pose();
            let run = |study: Study| {
                let loc = Localizer { study, ..loc };
                let (mut a, mut s) = (ChaCha8Rng::seed_from_u64(3), ChaCha8Rng::seed_from_u64(4));
                let mut records = Vec::new();
                let r = loc
                    .run_streams_split(&home, &desired, None, &mut a, &mut s, &mut records)
                    .unwrap();
                (r, records)
            };
            let (none, none_records) = run(Study::default());
            assert!(none_records.len() > 1 && none_records.iter().all(|r| r.comparison.is_none()));
            for compare in [
                [true; 3],
                [true, false, false],
                [false, true, false],
                [false, false, true],
            ] {
                for bound in BoundMode::ALL {
                    let (r, records) = run(Study { compare, bound });
                    assert_eq!(r, none, "{method:?} {compare:?} {bound:?}");
                    assert_eq!(records.len(), none_records.len());
                    for (a, b) in records.iter().zip(&none_records) {
                        assert_eq!(a.estimated_pose, b.estimated_pose, "{method:?} {compare:?}");
                        assert_eq!(a.comparison.map(|c| c.compared), Some(compare));
                        assert_eq!(a.crlb_std.is_some(), bound == BoundMode::PerMeasurement);
                    }
                }
            }
        }
    }

    #[test]
    fn unreachable_desired_is_an_error() {
        let loc = Localizer::paper();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let home = loc.mechanism.home_pose();
        let far = Pose::new(45.0, 300.0, 0.0, 0.0, 0.0, 0.0);
        let e = loc.run(&home, &far, &mut rng, &mut ()).unwrap_err();
        assert!(matches!(e, PoseError::DesiredBeyondLimits(_)), "{e:?}");
    }
}
