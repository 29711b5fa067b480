//! The correction loop (the paper's Section III.C, Figure 3; conventions of `docs/model.md`).
//!
//! The platform starts at `IK(P_start)` (exact start) or at `(1 + eta) IK(P_start)` (from home).
//! Move 1 commands `IK(P_d) - IK(P_start)`. Measurement k estimates `P_est,k` from the PSD
//! readings; `offset_k = P_est,k - P_d`. The loop has converged at k when every offset component is
//! within the tolerance; otherwise it commands `IK(P_d) - IK(P_est,k)` and measures again.
//! One trial allocates nothing: its state lives on the stack, and per-iteration records go to an
//! [`Observer`] chosen by the caller.

use rand::Rng;

use crate::actuation::Actuation;
use crate::estimation::{
    self, Estimate, Estimates, EstimationError, Estimator, EstimatorConfig, EstimatorWarm, Method,
};
use crate::fisher;
use crate::geometry::{Isometry, Pose};
use crate::mechanism::{
    Admissibility, Extent, FkError, IkError, IkSolution, JointLimitError, JointsMm, Kinematics,
    RoundTrip,
};
use crate::mechanisms::{Mechanism, Warm};
use crate::sensing::{Aim, PsdMiss, Readings, Sensing};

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

/// Everything a trial needs besides its poses and its random stream. Generic over the
/// mechanism (monomorphized: the shipped [`Mechanism`] by default, or a user's own
/// [`Kinematics`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Localizer<M = Mechanism> {
    /// The mechanism.
    pub mechanism: M,
    /// Rays and PSD.
    pub sensing: Sensing,
    /// The estimator's settings.
    pub estimator: EstimatorConfig,
    /// Which estimator the loop uses.
    pub method: Method,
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
    /// Where the bound handed along with the comparison was evaluated: this measurement's true
    /// pose ([`BoundMode::PerMeasurement`]) or the trial's desired pose.
    pub bound: BoundMode,
    /// Per method: estimated minus true pose (mm, deg), or the failure; `None` for a method the
    /// study does not compare.
    pub errors: [Option<Result<[f64; 6], EstimationError>>; 3],
    /// Whether the estimated PSD normal is closer to the true normal reflected about the mean
    /// ray than to the true normal (the planar mirror solution).
    pub mirror: [bool; 3],
}

impl Comparison {
    /// Per method: whether it was compared (run for the study) on these readings.
    pub fn compared(&self) -> [bool; 3] {
        self.errors.map(|e| e.is_some())
    }
}

/// One measurement as the loop hands it to its observer, once the loop's estimator has run.
#[derive(Clone, Copy, Debug)]
pub struct Measurement<'a> {
    /// 1-based measurement index.
    pub iteration: usize,
    /// The rays, aimed at the desired pose.
    pub aim: &'a Aim,
    /// The PSD readings.
    pub readings: &'a Readings,
    /// The true pose (forward kinematics of the actual joints).
    pub true_pose: &'a Pose,
    /// The true `world_from_psd`.
    pub true_psd: &'a Isometry,
    /// The loop's estimator.
    pub estimator: &'a Estimator,
    /// What it computed on these readings.
    pub estimates: &'a Estimates,
    /// With a sensor model on: the bound at the trial's desired pose.
    pub desired_crlb_std: Option<&'a [f64; 6]>,
}

/// Receives each measurement of a trial. Evaluation (a study's comparison, the bound per
/// measurement) is an observer's work: the loop's outcome never depends on an observer.
pub trait Observer {
    /// Called once per measurement, in order.
    fn iteration(&mut self, record: &IterationRecord);
    /// Called at every measurement once the loop's estimator has run (also the one where it
    /// failed, which ends the trial before [`Observer::iteration`]).
    fn measurement(&mut self, _measurement: &Measurement<'_>) {}
    /// With a sensor model on and a study that works per measurement, called at every
    /// measurement (after [`Observer::measurement`]) with the compared estimators' results and
    /// the bound that `comparison.bound` names (the true pose's, or the desired pose's).
    fn comparison(&mut self, _comparison: &Comparison, _crlb_std: Option<&[f64; 6]>) {}
    /// Called once, with the trial's result, when it has ended.
    fn finished(&mut self, _result: &TrialResult) {}
}

impl Observer for () {
    fn iteration(&mut self, _: &IterationRecord) {}
}

impl Observer for Vec<IterationRecord> {
    fn iteration(&mut self, record: &IterationRecord) {
        self.push(*record);
    }
}

impl<O: Observer + ?Sized> Observer for &mut O {
    fn iteration(&mut self, record: &IterationRecord) {
        (**self).iteration(record);
    }
    fn measurement(&mut self, measurement: &Measurement<'_>) {
        (**self).measurement(measurement);
    }
    fn comparison(&mut self, comparison: &Comparison, crlb_std: Option<&[f64; 6]>) {
        (**self).comparison(comparison, crlb_std);
    }
    fn finished(&mut self, result: &TrialResult) {
        (**self).finished(result);
    }
}

/// Two observers, each told everything, the first first.
impl<A: Observer, B: Observer> Observer for (A, B) {
    fn iteration(&mut self, record: &IterationRecord) {
        self.0.iteration(record);
        self.1.iteration(record);
    }
    fn measurement(&mut self, measurement: &Measurement<'_>) {
        self.0.measurement(measurement);
        self.1.measurement(measurement);
    }
    fn comparison(&mut self, comparison: &Comparison, crlb_std: Option<&[f64; 6]>) {
        self.0.comparison(comparison, crlb_std);
        self.1.comparison(comparison, crlb_std);
    }
    fn finished(&mut self, result: &TrialResult) {
        self.0.finished(result);
        self.1.finished(result);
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

impl Localizer {
    /// The paper's set-up: mechanism, default targets, estimator, eta and sigma, tolerances.
    pub fn paper() -> Localizer {
        Localizer {
            mechanism: Mechanism::paper(),
            sensing: Sensing::default(),
            estimator: EstimatorConfig::default(),
            method: Method::Paper,
            actuation: Actuation::PAPER,
            config: LoopConfig::default(),
            study: Study::default(),
        }
    }
}

impl<M> Localizer<M> {
    /// The same set-up on another mechanism (a user's own [`Kinematics`], or another shipped
    /// one).
    pub fn with_mechanism<N>(self, mechanism: N) -> Localizer<N> {
        Localizer {
            mechanism,
            sensing: self.sensing,
            estimator: self.estimator,
            method: self.method,
            actuation: self.actuation,
            config: self.config,
            study: self.study,
        }
    }
}

impl<M: Kinematics> Localizer<M> {
    /// The one trial loop: runs `input`, drawing actuation noise from `actuation` and sensing
    /// noise (with a sensor model on) from `sensing`, reporting each measurement to `observer`.
    /// Each step of a measurement is its own: command, measurement, estimation. The batch, the
    /// single-trial report and the reproduction report all call it with the trial's own streams
    /// (`crate::experiment::streams`), so every path replays the same trial bit for bit. With a
    /// sensor model on, the study (`self.study`) observes beside `observer`.
    pub fn trial<A: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        input: &TrialInput<M::Warm>,
        actuation: &mut A,
        sensing: &mut S,
        observer: &mut O,
    ) -> TrialResult {
        // The aim (2 KiB) stays in this frame; the loop borrows it.
        let desired_psd = self.mechanism.world_from_psd(&input.desired.to_isometry());
        let aim = self.sensing.aim(&desired_psd);
        let (setup, mut result) = self.setup(input, &aim, &desired_psd);
        let streams = (actuation, sensing);
        let ended = if !self.sensing.noise.is_exact() && self.study.per_measurement() {
            let mut study = StudyObserver::new(self.study, observer);
            self.correct(input, &setup, &mut result, streams, &mut study)
        } else {
            self.correct(input, &setup, &mut result, streams, observer)
        };
        result.outcome = ended.unwrap_or_else(|stopped| stopped);
        observer.finished(&result);
        result
    }

    /// What a trial fixes before move 1, given the aim at the desired pose (`desired_psd`): the
    /// loop's estimator (its noise level from the aimed ray lengths), and with a sensor model on
    /// the bound at the desired pose.
    fn setup<'a>(
        &self,
        input: &TrialInput<M::Warm>,
        aim: &'a Aim,
        desired_psd: &Isometry,
    ) -> (Setup<'a>, TrialResult) {
        let m = &self.mechanism;
        let noise = self.sensing.noise;
        let noisy = !noise.is_exact();
        let config = EstimatorConfig {
            noise_mm: if noisy {
                noise.reading_sigma_mm(aim.lengths_mm[0])
            } else {
                self.estimator.noise_mm
            },
            ..self.estimator
        };
        let estimator = Estimator {
            method: self.method,
            config,
            noise,
            platform_from_psd: m.platform_from_psd(),
        };
        let desired_crlb_std = if noisy {
            fisher::crlb(aim, &noise, &input.desired, desired_psd).map(|b| b.std)
        } else {
            None
        };
        let result = TrialResult {
            outcome: Outcome::IterationLimit,
            converged_at: None,
            iterations: 0,
            first_offset: None,
            final_offset: None,
            final_estimation_error: None,
            desired_joints_mm: input.desired_ik.joints,
            start_joints_mm: input.start_ik.joints,
            start_flags: input.start_flags,
            desired_crlb_std,
            bound_above_tolerance: desired_crlb_std.map(|b| self.config.above_tolerance(&b)),
        };
        (Setup { aim, estimator }, result)
    }

    /// The correction loop: measurement `k` commands a move, measures, estimates, and stops
    /// within tolerance or at the limit of measurements (`Ok`), or at a failure (`Err`).
    fn correct<A: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        input: &TrialInput<M::Warm>,
        setup: &Setup<'_>,
        result: &mut TrialResult,
        (actuation, sensing): (&mut A, &mut S),
        observer: &mut O,
    ) -> Result<Outcome, Outcome> {
        let cfg = &self.config;
        let mut q = input.start_ik.joints;
        if cfg.start_mode == StartMode::FromHome {
            q.iter_mut().for_each(|v| *v *= 1.0 + self.actuation.eta);
        }
        // Carried across measurements: the FK's angles and factors, the estimator's factors.
        let mut fk = input.desired_ik.warm;
        let mut warm = EstimatorWarm::default();
        let mut believed = input.start_ik.joints;
        // One readings buffer per trial (1 KiB), filled in place by each measurement.
        let mut readings = Readings::zeros(setup.aim.len());
        for k in 1..=cfg.max_iterations.max(1) {
            // Command: IK(P_d) - IK(P_est), executed with the actuation error.
            self.command(&mut q, &input.desired_ik.joints, &believed, actuation)
                .map_err(|error| Outcome::JointLimitExceeded {
                    iteration: k,
                    error,
                })?;
            // Measurement.
            let truth = self.measure(&q, &mut fk, setup.aim, sensing, k, &mut readings)?;
            // Estimation.
            let estimates = setup.estimator.estimate(setup.aim, &readings, &mut warm);
            observer.measurement(&Measurement {
                iteration: k,
                aim: setup.aim,
                readings: &readings,
                true_pose: &truth.pose,
                true_psd: &truth.psd,
                estimator: &setup.estimator,
                estimates: &estimates,
                desired_crlb_std: result.desired_crlb_std.as_ref(),
            });
            let est = estimates
                .result
                .map_err(|error| Outcome::EstimationFailed {
                    iteration: k,
                    error,
                })?;
            let offset = record(k, &est, &truth, &q, &input.desired, result, observer);
            if cfg.within_tolerance(&offset) && result.converged_at.is_none() {
                result.converged_at = Some(k);
                if !cfg.run_all {
                    return Ok(Outcome::Converged { at: k });
                }
            }
            if k == cfg.max_iterations {
                break;
            }
            believed = match self.mechanism.inverse(&est.pose) {
                Ok(ik) => ik.joints,
                Err(_) => return Err(Outcome::CorrectionUnreachable { iteration: k }),
            };
        }
        Ok(match result.converged_at {
            Some(at) => Outcome::Converged { at },
            None => Outcome::IterationLimit,
        })
    }

    /// Commands `IK(P_d) - believed` and executes it on `q`; an error when a joint ends beyond
    /// its stroke.
    fn command<A: Rng + ?Sized>(
        &self,
        q: &mut JointsMm,
        desired: &JointsMm,
        believed: &JointsMm,
        actuation: &mut A,
    ) -> Result<(), JointLimitError> {
        let dq: JointsMm = std::array::from_fn(|i| desired[i] - believed[i]);
        self.actuation.execute(q, &dq, actuation);
        self.mechanism.check_limits(q)
    }

    /// The true pose of the joints `q` (FK from `fk`, which carries on), and the PSD readings there
    /// written into `readings`.
    fn measure<S: Rng + ?Sized>(
        &self,
        q: &JointsMm,
        fk: &mut M::Warm,
        aim: &Aim,
        sensing: &mut S,
        k: usize,
        readings: &mut Readings,
    ) -> Result<Truth, Outcome> {
        let m = &self.mechanism;
        let pose = m
            .forward(q, fk)
            .map(|s| s.pose)
            .map_err(|error| Outcome::FkFailed {
                iteration: k,
                error,
            })?;
        let psd = m.world_from_psd(&pose.to_isometry());
        self.sensing
            .read_noisy_into(aim, &psd, sensing, readings)
            .map_err(|miss| Outcome::PsdMiss { iteration: k, miss })?;
        Ok(Truth { pose, psd })
    }
}

impl LoopConfig {
    /// Per axis, whether the bound `std` (mm, deg) exceeds the tolerance (an estimate within
    /// tolerance is then luck, not accuracy).
    pub fn above_tolerance(&self, std: &[f64; 6]) -> [bool; 6] {
        std::array::from_fn(|k| {
            let tol = if k < 3 {
                self.tolerance_mm
            } else {
                self.tolerance_deg
            };
            !(std[k] <= tol)
        })
    }
}

/// What a trial fixes before move 1.
struct Setup<'a> {
    aim: &'a Aim,
    estimator: Estimator,
}

/// The truth at a measurement: the true pose and its PSD frame (the readings there are in the
/// loop's buffer).
struct Truth {
    pose: Pose,
    psd: Isometry,
}

/// Records measurement `k`'s estimate in `result` and tells `observer`; returns the offset.
fn record<O: Observer + ?Sized>(
    k: usize,
    est: &Estimate,
    truth: &Truth,
    q: &JointsMm,
    desired: &Pose,
    result: &mut TrialResult,
    observer: &mut O,
) -> [f64; 6] {
    let offset = est.pose.offset_from(desired);
    let estimation_error = est.pose.offset_from(&truth.pose);
    result.iterations = k;
    result.first_offset.get_or_insert(offset);
    result.final_offset = Some(offset);
    result.final_estimation_error = Some(estimation_error);
    observer.iteration(&IterationRecord {
        iteration: k,
        offset,
        estimated_pose: est.pose,
        true_pose: truth.pose,
        estimation_error,
        joints_mm: *q,
        crlb_std: None,
        comparison: None,
    });
    offset
}

/// The sensing study as an observer in front of the caller's: at every measurement it runs the
/// compared estimators on the readings (the loop's own estimate reused, the others on a warm
/// start of their own) and the bound where the study asks for it, hands them on, and adds them
/// to the measurement's record.
struct StudyObserver<'a, O: Observer + ?Sized> {
    study: Study,
    warm: EstimatorWarm,
    comparison: Option<Comparison>,
    crlb_std: Option<[f64; 6]>,
    inner: &'a mut O,
}

impl<'a, O: Observer + ?Sized> StudyObserver<'a, O> {
    fn new(study: Study, inner: &'a mut O) -> Self {
        StudyObserver {
            study,
            warm: EstimatorWarm::default(),
            comparison: None,
            crlb_std: None,
            inner,
        }
    }
}

impl<O: Observer + ?Sized> Observer for StudyObserver<'_, O> {
    fn iteration(&mut self, record: &IterationRecord) {
        self.inner.iteration(&IterationRecord {
            comparison: self.comparison,
            crlb_std: self.crlb_std,
            ..*record
        });
    }

    fn measurement(&mut self, m: &Measurement<'_>) {
        let all = self.study.estimates(m, &mut self.warm);
        let crlb = match self.study.bound {
            BoundMode::PerMeasurement => {
                fisher::crlb(m.aim, &m.estimator.noise, m.true_pose, m.true_psd).map(|b| b.std)
            }
            BoundMode::Desired => None,
        };
        let comparison = compare(self.study.bound, m, &all);
        self.inner.measurement(m);
        self.inner
            .comparison(&comparison, crlb.as_ref().or(m.desired_crlb_std));
        self.comparison = Some(comparison);
        self.crlb_std = crlb;
    }

    fn comparison(&mut self, comparison: &Comparison, crlb_std: Option<&[f64; 6]>) {
        self.inner.comparison(comparison, crlb_std);
    }

    fn finished(&mut self, result: &TrialResult) {
        self.inner.finished(result);
    }
}

impl Study {
    /// The compared methods' estimates of a measurement's readings (`None` for one not
    /// compared): what the loop's estimator computed is reused (its own method, and the paper's
    /// start of the maximum-likelihood fit); the others run once each on `warm`, the paper's
    /// first, the maximum-likelihood fit from it.
    fn estimates(
        &self,
        m: &Measurement<'_>,
        warm: &mut EstimatorWarm,
    ) -> [Option<Result<Estimate, EstimationError>>; 3] {
        let mut all = m.estimates.by_method();
        let run = |method: Method, warm: &mut EstimatorWarm| {
            let e = m.estimator.with_method(method);
            Some(e.estimate(m.aim, m.readings, warm).result)
        };
        if all[0].is_none() && (self.compare[0] || self.compare[2]) {
            all[0] = run(Method::Paper, warm);
        }
        if all[1].is_none() && self.compare[1] {
            all[1] = run(Method::PaperLsq, warm);
        }
        if all[2].is_none() && self.compare[2] {
            all[2] = all[0].map(|p| m.estimator.ml_from(m.aim, m.readings, &p));
        }
        for (slot, on) in all.iter_mut().zip(self.compare) {
            if !on {
                *slot = None;
            }
        }
        all
    }
}

/// Estimation errors and mirror picks of the compared estimators.
fn compare(
    bound: BoundMode,
    m: &Measurement<'_>,
    all: &[Option<Result<Estimate, EstimationError>>; 3],
) -> Comparison {
    let error = |e: &Result<Estimate, EstimationError>| e.map(|e| e.pose.offset_from(m.true_pose));
    Comparison {
        bound,
        errors: all.map(|e| e.as_ref().map(error)),
        mirror: all.map(|e| match e {
            Some(Ok(e)) => estimation::picks_mirror(m.aim, m.true_psd, &e.world_from_psd),
            _ => false,
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn rng(seed: u64) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(seed)
    }

    #[test]
    fn noise_free_without_error_converges_at_once() {
        let mut loc = Localizer::paper();
        loc.actuation = Actuation {
            eta: 0.0,
            sigma_mm: 0.0,
        };
        let home = loc.mechanism.home_pose();
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let input = TrialInput::new(&loc.mechanism, &home, &desired).unwrap();
        let r = loc.trial(&input, &mut rng(0), &mut rng(1), &mut ());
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
            let input = TrialInput::new(&loc.mechanism, &home, &desired).unwrap();
            let run = |study: Study| {
                let loc = Localizer { study, ..loc };
                let mut records = Vec::new();
                let r = loc.trial(&input, &mut rng(3), &mut rng(4), &mut records);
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
                        assert_eq!(a.comparison.map(|c| c.compared()), Some(compare));
                        assert_eq!(a.crlb_std.is_some(), bound == BoundMode::PerMeasurement);
                    }
                }
            }
        }
    }

    #[test]
    fn unreachable_desired_is_an_error() {
        let loc = Localizer::paper();
        let home = loc.mechanism.home_pose();
        let far = Pose::new(45.0, 300.0, 0.0, 0.0, 0.0, 0.0);
        let e = TrialInput::new(&loc.mechanism, &home, &far).unwrap_err();
        assert!(matches!(e, PoseError::DesiredBeyondLimits(_)), "{e:?}");
    }
}
