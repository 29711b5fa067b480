//! The correction loop (the paper's Section III.C, Figure 3; conventions of `docs/model.md`).
//!
//! The platform starts at `IK(P_start)` (exact start) or at `(1 + eta) IK(P_start)` (from home).
//! Move 1 commands `IK(P_d) - IK(P_start)`. Measurement k estimates `P_est,k` from the PSD
//! readings; `offset_k = P_est,k - P_d`. The loop has converged at k when every offset component is
//! within the tolerance; otherwise it commands `IK(P_d) - IK(P_est,k)` and measures again.
//! One trial allocates nothing: its state lives on the stack, and per-iteration records go to an
//! [`Observer`] chosen by the caller.

mod input;
mod observer;
mod outcome;
mod study;

pub use input::{PoseError, TrialInput};
pub use observer::{BoundMode, Comparison, IterationRecord, Measurement, Observer};
pub use outcome::{Outcome, OutcomeKind, StartFlags, TrialResult};
pub use study::Study;
use study::StudyObserver;

use rand::Rng;

use crate::actuation::Actuation;
use crate::as_built::{AsBuilt, Belief, BuildError, Built, Drive};
use crate::estimation::{Estimate, Estimator, EstimatorConfig, EstimatorWarm, Method};
use crate::fisher;
use crate::geometry::{Isometry, Pose};
use crate::mechanism::{JointLimitError, JointsMm, Kinematics};
use crate::mechanisms::Mechanism;
use crate::sensing::{Aim, Readings, Sensing};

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
    /// How the machine and the LOS system are built otherwise than modelled (nominal by
    /// default; `docs/as-built.md`).
    pub as_built: AsBuilt,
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
            as_built: AsBuilt::NOMINAL,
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
            as_built: self.as_built,
        }
    }
}

impl<M: Kinematics> Localizer<M> {
    /// The one trial loop: runs `input` on the machine of the explicit as-built values
    /// ([`Localizer::machine`] without draws), drawing actuation noise from `actuation` and
    /// sensing noise (with a sensor model on) from `sensing`, reporting each measurement to
    /// `observer`. See [`Localizer::trial_on`].
    pub fn trial<A: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        input: &TrialInput<M::Warm>,
        actuation: &mut A,
        sensing: &mut S,
        observer: &mut O,
    ) -> TrialResult {
        let built = self.machine::<rand_chacha::ChaCha8Rng>(None);
        self.trial_on(built.as_ref(), input, actuation, sensing, observer)
    }

    /// The machine of one trial: the explicit as-built values, with the tolerance draws from
    /// `rng` when given (`docs/as-built.md`).
    ///
    /// # Errors
    /// When the mechanism cannot be built to the (drawn) dimensions.
    pub fn machine<R: Rng + ?Sized>(&self, rng: Option<&mut R>) -> Result<Built<M>, BuildError> {
        self.as_built
            .build(&self.mechanism, self.actuation.eta, rng)
    }

    /// The one trial loop on the machine `built` (an error: the trial's machine could not be
    /// built, a counted outcome). Each step of a measurement is its own: command, measurement,
    /// estimation. The batch, the single-trial report and the reproduction report all call it
    /// with the trial's own streams (`crate::experiment::streams`), so every path replays the
    /// same trial bit for bit. With a sensor model on, the study (`self.study`) observes beside
    /// `observer`.
    pub fn trial_on<A: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        built: Result<&Built<M>, &BuildError>,
        input: &TrialInput<M::Warm>,
        actuation: &mut A,
        sensing: &mut S,
        observer: &mut O,
    ) -> TrialResult {
        self.trial_believing(built, None, input, actuation, sensing, observer)
    }

    /// [`Localizer::trial_on`] with the controller and the estimator working with `belief`
    /// instead of the model (`None`: the model, the same trial bit for bit). With a belief the
    /// start and desired joints are the believed mechanism's IK less its joint shift (a pose it
    /// cannot reach: [`Outcome::CorrectionUnreachable`] at measurement 0), the rays are aimed
    /// at the believed PSD from the believed source and commanded through the believed
    /// steering's inverse, each reading goes through the believed response's inverse before
    /// the estimator, which finds the believed mounted PSD, and each correction is the believed
    /// IK of the estimate.
    pub fn trial_believing<A: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        built: Result<&Built<M>, &BuildError>,
        belief: Option<&Belief<M>>,
        input: &TrialInput<M::Warm>,
        actuation: &mut A,
        sensing: &mut S,
        observer: &mut O,
    ) -> TrialResult {
        let believed_input = belief.map(|b| self.believed_input(b, input));
        let input = match &believed_input {
            Some(Ok(i)) => i,
            _ => input,
        };
        // The aim (2 KiB) stays in this frame; the loop borrows it.
        let desired = input.desired.to_isometry();
        let desired_psd = match belief {
            None => self.mechanism.world_from_psd(&desired),
            Some(b) => b.reading_frame(&self.mechanism, &desired),
        };
        let aim = self.sensing.aim(&desired_psd);
        let (setup, mut result) = self.setup(input, &aim, &desired_psd, belief);
        let ended = match (built, &believed_input) {
            (Err(error), _) => Err(Outcome::MachineInvalid { error: *error }),
            (_, Some(Err(()))) => Err(Outcome::CorrectionUnreachable { iteration: 0 }),
            (Ok(built), _) => {
                // The directions the source really sends (commanded by the aim).
                let steered = self.sent(built, belief, &aim);
                let physical = Physical {
                    built,
                    sent: steered.as_ref().unwrap_or(&aim),
                };
                let streams = (actuation, sensing);
                if !self.sensing.noise.is_exact() && self.study.per_measurement() {
                    let mut study = StudyObserver::new(self.study, observer);
                    self.correct(input, &setup, &physical, &mut result, streams, &mut study)
                } else {
                    self.correct(input, &setup, &physical, &mut result, streams, observer)
                }
            }
        };
        result.outcome = ended.unwrap_or_else(|stopped| stopped);
        result.true_within_tolerance = result
            .final_true_offset
            .map(|o| self.config.within_tolerance(&o));
        observer.finished(&result);
        result
    }

    /// `input` with the joints the controller commands under `belief` (an error: a pose the
    /// believed mechanism cannot reach).
    fn believed_input(
        &self,
        belief: &Belief<M>,
        input: &TrialInput<M::Warm>,
    ) -> Result<TrialInput<M::Warm>, ()> {
        let joints = |p: &Pose| belief.joints(&self.mechanism, p).map(|ik| ik.joints);
        let mut out = *input;
        out.start_ik.joints = joints(&input.start).map_err(|_| ())?;
        out.desired_ik.joints = joints(&input.desired).map_err(|_| ())?;
        Ok(out)
    }

    /// The directions the source of `built` really sends for the `aim` commanded through the
    /// believed steering's inverse (`None`: the aim's own, when neither steering acts).
    fn sent(&self, built: &Built<M>, belief: Option<&Belief<M>>, aim: &Aim) -> Option<Aim> {
        let believed = belief.filter(|b| b.los.steering.is_some());
        if built.los.steering.is_none() && believed.is_none() {
            return None;
        }
        let mut sent = *aim;
        for d in &mut sent.directions[..aim.len()] {
            if let Some(b) = believed {
                *d = b.commanded(*d);
            }
            if let Some(st) = &built.los.steering {
                *d = st.sent(*d);
            }
        }
        Some(sent)
    }

    /// What a trial fixes before move 1, given the aim at the desired pose (`desired_psd`): the
    /// loop's estimator (its noise level from the aimed ray lengths), and with a sensor model on
    /// the bound at the desired pose.
    fn setup<'a>(
        &self,
        input: &TrialInput<M::Warm>,
        aim: &'a Aim,
        desired_psd: &Isometry,
        belief: Option<&'a Belief<M>>,
    ) -> (Setup<'a, M>, TrialResult) {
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
            platform_from_psd: match belief {
                None => m.platform_from_psd(),
                Some(b) => b.platform_from_psd(m),
            },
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
            final_true_offset: None,
            true_within_tolerance: None,
            desired_joints_mm: input.desired_ik.joints,
            start_joints_mm: input.start_ik.joints,
            start_flags: input.start_flags,
            desired_crlb_std,
            bound_above_tolerance: desired_crlb_std.map(|b| self.config.above_tolerance(&b)),
        };
        (
            Setup {
                aim,
                estimator,
                belief,
            },
            result,
        )
    }

    /// The correction loop: measurement `k` commands a move, measures, estimates, and stops
    /// within tolerance or at the limit of measurements (`Ok`), or at a failure (`Err`).
    fn correct<A: Rng + ?Sized, S: Rng + ?Sized, O: Observer + ?Sized>(
        &self,
        input: &TrialInput<M::Warm>,
        setup: &Setup<'_, M>,
        physical: &Physical<'_, M>,
        result: &mut TrialResult,
        (actuation, sensing): (&mut A, &mut S),
        observer: &mut O,
    ) -> Result<Outcome, Outcome> {
        let cfg = &self.config;
        let built = physical.built;
        let mut drive = self.start_drive(&input.start_ik.joints, built);
        // Carried across measurements: the FK's angles and factors, the estimator's factors.
        let mut fk = input.desired_ik.warm;
        let mut warm = EstimatorWarm::default();
        let mut believed = input.start_ik.joints;
        // One readings buffer per trial (1 KiB), filled in place by each measurement.
        let mut readings = Readings::zeros(setup.aim.len());
        for k in 1..=cfg.max_iterations.max(1) {
            // Command: IK(P_d) - IK(P_est), executed with the actuation error.
            self.command(
                &mut drive,
                built,
                &input.desired_ik.joints,
                &believed,
                actuation,
            )
            .map_err(|error| Outcome::JointLimitExceeded {
                iteration: k,
                error,
            })?;
            // Measurement.
            let truth =
                self.measure(drive.output(), physical, &mut fk, sensing, k, &mut readings)?;
            // Estimation.
            let estimates = setup.estimate(&mut readings, &mut warm);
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
            let offset = record(
                k,
                &est,
                &truth,
                drive.output(),
                &input.desired,
                result,
                observer,
            );
            if cfg.within_tolerance(&offset) && result.converged_at.is_none() {
                result.converged_at = Some(k);
                if !cfg.run_all {
                    return Ok(Outcome::Converged { at: k });
                }
            }
            if k == cfg.max_iterations {
                break;
            }
            believed = match setup.joints(&self.mechanism, &est) {
                Ok(q) => q,
                Err(_) => return Err(Outcome::CorrectionUnreachable { iteration: k }),
            };
        }
        Ok(match result.converged_at {
            Some(at) => Outcome::Converged { at },
            None => Outcome::IterationLimit,
        })
    }

    /// The joints' drive at the start: at the start joints, or, from home, each joint's gain
    /// applied to the move there and the slack taken up (no noise).
    fn start_drive(&self, start: &JointsMm, built: &Built<M>) -> Drive {
        let mut drive = Drive::new(*start, built.backlash_mm);
        if self.config.start_mode == StartMode::FromHome {
            drive.drive(|q| q.iter_mut().zip(&built.gains).for_each(|(v, g)| *v *= g));
        }
        drive
    }

    /// Commands `IK(P_d) - believed` and executes it on the motors (each joint's gain, the
    /// noise), the outputs following through the play; an error when an output ends beyond its
    /// stroke.
    fn command<A: Rng + ?Sized>(
        &self,
        drive: &mut Drive,
        built: &Built<M>,
        desired: &JointsMm,
        believed: &JointsMm,
        actuation: &mut A,
    ) -> Result<(), JointLimitError> {
        let dq: JointsMm = std::array::from_fn(|i| desired[i] - believed[i]);
        drive.drive(|q| self.actuation.execute_with(&built.gains, q, &dq, actuation));
        self.mechanism.check_limits(drive.output())
    }

    /// The true pose of the outputs `q` on the machine as built (FK from `fk`, which carries
    /// on), and what its PSD reads there of the rays really sent, written into `readings`.
    fn measure<S: Rng + ?Sized>(
        &self,
        q: &JointsMm,
        physical: &Physical<'_, M>,
        fk: &mut M::Warm,
        sensing: &mut S,
        k: usize,
        readings: &mut Readings,
    ) -> Result<Truth, Outcome> {
        let built = physical.built;
        let m = built.mechanism(&self.mechanism);
        let (sol, world_from_platform) =
            m.forward_frame(&built.fk_joints(q), fk)
                .map_err(|error| Outcome::FkFailed {
                    iteration: k,
                    error,
                })?;
        let pose = sol.pose;
        let psd = m.world_from_psd(&world_from_platform);
        let frame = built.los.reading_frame(&psd);
        let response = built.los.response.as_ref();
        self.sensing
            .read_through_into(physical.sent, &frame, response, sensing, readings)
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

/// The trial's physical machine and the rays its source really sends.
struct Physical<'a, M> {
    built: &'a Built<M>,
    sent: &'a Aim,
}

/// What a trial fixes before move 1.
struct Setup<'a, M> {
    aim: &'a Aim,
    estimator: Estimator,
    /// What the controller and the estimator work with (`None`: the model).
    belief: Option<&'a Belief<M>>,
}

impl<M: Kinematics> Setup<'_, M> {
    /// The estimate of `readings` (through the believed response's inverse first, which
    /// changes them in place), in the platform's frame under the belief.
    fn estimate(
        &self,
        readings: &mut Readings,
        warm: &mut EstimatorWarm,
    ) -> crate::estimation::Estimates {
        if let Some(b) = self.belief.filter(|b| b.los.response.is_some()) {
            readings.iter_mut().for_each(|r| *r = b.hit(*r));
        }
        let mut estimates = self.estimator.estimate(self.aim, readings, warm);
        if let (Some(b), Ok(e)) = (self.belief, estimates.result.as_mut()) {
            e.pose = b.from_reading_frame(e.pose);
            e.world_from_platform = e.pose.to_isometry();
        }
        estimates
    }

    /// The joints the controller commands for the estimate `est`: the model's IK of its frame,
    /// or the belief's of its pose.
    fn joints(&self, model: &M, est: &Estimate) -> Result<JointsMm, crate::mechanism::IkError> {
        match self.belief {
            None => model
                .inverse_at(&est.pose, &est.world_from_platform)
                .map(|ik| ik.joints),
            Some(b) => b.joints(model, &est.pose).map(|ik| ik.joints),
        }
    }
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
    result.final_true_offset = Some(truth.pose.offset_from(desired));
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
