//! The calibration study (`[calibration] poses = N`, `docs/calibration.md`): every trial's machine
//! measured by a campaign of its own (`losloc campaign --index I`'s), calibrated from it
//! (`losloc calibrate`'s fit, every value the experiment states as the start and its tolerances
//! as the prior), and its loop run again on the same machine, from the same streams, believing
//! the calibration.

use crate::as_built::{BuildError, Built, MachineValues, Tolerances};
use crate::calibration::campaign::{self, CampaignError, Design};
use crate::calibration::readings::RayReading;
use crate::calibration::{self, Calibration, CalibrationError, Options, Start};
use crate::draws::streams;
use crate::experiment::calibration as setup;
use crate::experiment::spec::{CalibrationSpec, ExperimentSpec};
use crate::geometry::Pose;
use crate::localization::{Localizer, TrialInput, TrialResult};
use crate::mechanism::Kinematics;
use crate::summary::calibration::{CalibrationStats, FitRecord, ParameterError};

/// The study's settings, resolved once per batch.
pub(super) struct Study {
    design: Design,
    options: Options,
    start_values: MachineValues,
    tolerances: Tolerances,
}

impl Study {
    /// The study of `spec` on `loc`, its poses around `home` (`None`: no `[calibration]`, or no
    /// random poses), resolved as `losloc campaign` and `losloc calibrate` resolve an experiment
    /// ([`super::calibration`]).
    pub(super) fn of<M: Kinematics>(
        spec: &ExperimentSpec,
        loc: &Localizer<M>,
        home: Pose,
    ) -> Option<Study> {
        let s: &CalibrationSpec = spec.calibration.as_ref()?;
        let design = setup::design(spec, 0, s.poses as usize, s.d_optimal()).ok()?;
        let start = setup::start(loc);
        Some(Study {
            design: Design { home, ..design },
            options: setup::options(spec, loc, s.groups(), 0),
            start_values: start.values,
            tolerances: start.tolerances,
        })
    }

    /// Trial `index`'s calibration, and its loop believing it (from the trial's own streams)
    /// into `stats`; a failed campaign or fit is counted, and the second loop is then the first
    /// (`first`: believing the model, the same trial bit for bit).
    pub(super) fn run<M: Kinematics>(
        &self,
        loc: &Localizer<M>,
        (index, input): (u64, &TrialInput<M::Warm>),
        machine: Result<&Built<M>, &BuildError>,
        first: &TrialResult,
        stats: &mut CalibrationStats,
    ) {
        let seed = self.design.seed;
        let calibrated = match self.calibrate(loc, index) {
            Ok(c) => c,
            Err(reason) => {
                stats.failed(reason);
                stats.calibrated_loop.record(first);
                return;
            }
        };
        let Ok(belief) = calibrated.report.values.belief(&loc.mechanism) else {
            stats.failed("belief_invalid");
            stats.calibrated_loop.record(first);
            return;
        };
        record_fit(&calibrated, stats);
        loc.trial_believing(
            machine,
            Some(&belief),
            input,
            &mut streams::actuation_rng(seed, index),
            &mut streams::sensing_rng(seed, index),
            &mut stats.calibrated_loop.observer(),
        );
    }

    /// Trial `index`'s campaign and its fit (an error: the reason's name).
    fn calibrate<M: Kinematics>(
        &self,
        loc: &Localizer<M>,
        index: u64,
    ) -> Result<Calibrated, &'static str> {
        let design = Design {
            index,
            ..self.design
        };
        let c = campaign::campaign(loc, &design).map_err(|e| match e {
            CampaignError::Machine(_) => "machine_invalid",
            CampaignError::Sampling(_) => "campaign_sampling_exhausted",
            _ => "campaign_misses",
        })?;
        // The file's lines: a header, then one row per ray.
        let rows: Vec<(usize, RayReading)> = c
            .rows
            .iter()
            .enumerate()
            .map(|(i, r)| (i + 2, *r))
            .collect();
        let start = Start {
            model: &loc.mechanism,
            values: self.start_values,
            tolerances: self.tolerances,
        };
        let report = calibration::calibrate(&start, &rows, &self.options).map_err(|e| match e {
            CalibrationError::TooFewReadings { .. } => "too_few_readings",
            CalibrationError::Prediction(_) => "prediction_failed",
            CalibrationError::Fit(_) => "fit_failed",
            _ => "calibration_error",
        })?;
        Ok(Calibrated {
            report,
            truth: c.truth,
        })
    }
}

/// A trial's calibration and the truth it calibrated.
struct Calibrated {
    report: Calibration,
    truth: MachineValues,
}

/// The identification errors (identified minus true, the report's units) of `c` into `stats`.
fn record_fit(c: &Calibrated, stats: &mut CalibrationStats) {
    let r = &c.report;
    let errors: Vec<ParameterError<'_>> = r
        .parameters
        .iter()
        .zip(&r.params)
        .map(|(p, def)| ParameterError {
            group: p.group,
            name: &p.name,
            unit: p.unit,
            identified: p.identified,
            error: p.value - def.slot.get(&c.truth) * def.per_library_unit,
            std_error: p.std_error,
        })
        .collect();
    stats.fitted(&FitRecord {
        parameters: &errors,
        iterations: r.iterations,
        rank: r.rank,
        p_value: r.p_value,
    });
}
