//! Calibrating the machine from its own LOS readings (`docs/calibration.md`, issue 26).
//!
//! A campaign ([`campaign`]) drives a machine as built to measurement poses and reads its rays;
//! its readings file ([`readings`]) is what a lab writes from its own machine. The calibration
//! ([`calibrate`]) fits the static as-built terms ([`params::Group`]) that explain the readings,
//! on the forward model every trial runs ([`model`]), by Levenberg-Marquardt along the
//! directions the readings determine ([`fit`]), and reports those it cannot determine by name.
//! An experiment is resolved into these calls' inputs by [`crate::experiment::calibration`]; a campaign's files are
//! written by [`files`].

pub mod campaign;
mod chi2;
pub mod design;
pub mod files;
pub mod fit;
mod jacobian;
pub mod model;
pub mod params;
pub mod readings;
mod report;
pub mod sections;

pub use chi2::survival as chi2_survival;
pub use params::Group;
pub use report::{Calibration, Correlation, Direction, FittedParameter, Holdout, Weight};

use crate::as_built::{MachineValues, Tolerances};
use crate::mechanism::{JointLimitError, Kinematics};
use model::{commanded_direction, PoseRays, PredictionError, Problem, Ray};
use readings::{RayReading, ReadingsError, REQUIRED_COLUMNS};

/// The standard deviation of a reading (mm) when neither the file nor a sensor model gives one.
pub const DEFAULT_SIGMA_MM: f64 = 1e-3;

/// Why a calibration cannot be made (bad input, or a model that cannot predict the readings).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// The readings file.
    #[error("{0}")]
    Readings(#[from] ReadingsError),
    /// A joint of a row beyond the mechanism's stroke.
    #[error("line {line}, column `{column}`: {error}")]
    JointLimit {
        /// The row's line.
        line: usize,
        /// The joint's column.
        column: &'static str,
        /// The check.
        error: JointLimitError,
    },
    /// Fewer readings than fitted parameters.
    #[error(
        "{readings} reading coordinates for {parameters} fitted parameters: at least \
         {poses_needed} poses of {rays} rays are needed (fit fewer groups with --fit, or measure \
         more poses)"
    )]
    TooFewReadings {
        /// Reading coordinates in the fit (two per ray).
        readings: usize,
        /// Fitted parameters.
        parameters: usize,
        /// Rays per pose (of the first pose).
        rays: usize,
        /// Poses needed.
        poses_needed: usize,
    },
    /// `--holdout` leaves too few poses.
    #[error("--holdout {holdout}: the file has {poses} poses; at least one must stay in the fit")]
    Holdout {
        /// K.
        holdout: usize,
        /// Poses in the file.
        poses: usize,
    },
    /// No group to fit.
    #[error("--fit: no group to fit")]
    NoGroups,
    /// The model cannot predict the readings (at the start, or at the values the fit reached).
    #[error("the model cannot predict the readings: {0}")]
    Prediction(PredictionError),
    /// The fit failed numerically.
    #[error("{0}")]
    Fit(fit::FitError),
}

/// What a calibration fits and how.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The groups fitted.
    pub groups: Vec<Group>,
    /// Poses held out of the fit (the file's last ones).
    pub holdout: usize,
    /// A reading's standard deviation (mm) where the file gives none: the sensor model's, or
    /// `None` for [`DEFAULT_SIGMA_MM`].
    pub sensor_sigma_mm: Option<f64>,
}

/// What a calibration starts from: the model, the values not fitted and the start of those
/// fitted (the prior's mean), and the tolerances (the prior's sigmas).
pub struct Start<'a, M> {
    /// The experiment's mechanism.
    pub model: &'a M,
    /// The experiment's as-built values (explicit, not drawn).
    pub values: MachineValues,
    /// Its tolerances.
    pub tolerances: Tolerances,
}

/// The rows grouped by pose (in the order of their first rows), each joint checked against the
/// stroke, with the line of each pose's first row.
fn poses_of<M: Kinematics>(
    model: &M,
    rows: &[(usize, RayReading)],
    sigma_mm: f64,
) -> Result<Vec<PoseRays>, CalibrationError> {
    let mut poses: Vec<PoseRays> = Vec::new();
    let mut at: std::collections::BTreeMap<u64, usize> = Default::default();
    for (line, r) in rows {
        model
            .check_limits(&r.q_mm)
            .map_err(|error| CalibrationError::JointLimit {
                line: *line,
                column: REQUIRED_COLUMNS[error.joint + 1],
                error,
            })?;
        let k = *at.entry(r.pose).or_insert_with(|| {
            poses.push(PoseRays {
                pose: r.pose,
                q_mm: r.q_mm,
                rays: Vec::new(),
            });
            poses.len() - 1
        });
        poses[k].rays.push(Ray {
            commanded: commanded_direction(r.steering_rad),
            read_mm: r.xz_mm,
            sigma_mm: r.sigma_mm.unwrap_or(sigma_mm),
        });
    }
    Ok(poses)
}

/// Calibrates from the readings `rows` (with their lines, [`readings::parse_with_lines`]).
///
/// # Errors
/// Bad input ([`CalibrationError`]), or a model that cannot predict the readings at the start.
pub fn calibrate<M: Kinematics>(
    start: &Start<'_, M>,
    rows: &[(usize, RayReading)],
    opts: &Options,
) -> Result<Calibration, CalibrationError> {
    if opts.groups.is_empty() {
        return Err(CalibrationError::NoGroups);
    }
    let sigma = opts.sensor_sigma_mm.unwrap_or(DEFAULT_SIGMA_MM);
    let all = poses_of(start.model, rows, sigma)?;
    if opts.holdout >= all.len() {
        return Err(CalibrationError::Holdout {
            holdout: opts.holdout,
            poses: all.len(),
        });
    }
    let (fitted, held) = all.split_at(all.len() - opts.holdout);
    let params = params::parameters(start.model, &start.values, &start.tolerances, &opts.groups);
    let problem = Problem {
        model: start.model,
        base: start.values,
        params: &params,
        poses: fitted,
    };
    check_count(&problem, params.len())?;
    let theta0 = params::get_all(&params, &start.values);
    problem.residuals(&theta0)?;
    let result = problem.fit(&theta0).map_err(|e| match e {
        fit::FitError::Prediction(p) => CalibrationError::Prediction(p),
        other => CalibrationError::Fit(other),
    })?;
    let holdout = (!held.is_empty()).then(|| report::holdout(&problem, held, &theta0, &result));
    Ok(report::Calibration::new(
        &problem, &theta0, &result, holdout, opts,
    ))
}

fn check_count<M: Kinematics>(problem: &Problem<'_, M>, p: usize) -> Result<(), CalibrationError> {
    let n = problem.len();
    if n > p {
        return Ok(());
    }
    let rays = problem.poses.first().map_or(1, |q| q.rays.len()).max(1);
    Err(CalibrationError::TooFewReadings {
        readings: n,
        parameters: p,
        rays,
        poses_needed: (p + 1).div_ceil(2 * rays),
    })
}
