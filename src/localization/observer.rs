//! What the loop tells an observer: each measurement's record, the readings and estimates of
//! every measurement, a study's comparison, and the finished trial.

use super::outcome::TrialResult;
use crate::estimation::{Estimates, EstimationError, Estimator};
use crate::geometry::{Isometry, Pose};
use crate::mechanism::JointsMm;
use crate::sensing::{Aim, Readings};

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
    /// study that does work per measurement,
    /// [`Study::per_measurement`](super::Study::per_measurement)).
    pub comparison: Option<Comparison>,
}

/// The study's estimators on the same readings, in the order of
/// [`Method::ALL`](crate::estimation::Method::ALL).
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
