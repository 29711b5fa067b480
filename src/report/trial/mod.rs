//! One trial as `losloc trial` runs it (the CLI and the Python package share it): its mechanism,
//! sensing set-up and estimator checked as an experiment's `[mechanism]`, `[sensing]` and
//! `[estimator]` keys, its localizer, and its report ([`TrialReport`]) from the batch's streams of
//! trial 0 of `seed`.

use crate::actuation::Actuation;
use crate::estimation::Method;
use crate::experiment::spec::{MechanismSpec, PprsSpec};
use crate::experiment::{runner, streams};
use crate::experiment::{ExperimentSpec, SpecError};
use crate::hexapod::HexapodParams;
use crate::localization::{BoundMode, PoseError, StartMode, Study, TrialInput};
use crate::{Localizer, Pose};

/// Default systematic actuator error per mm of move (the paper's).
pub const DEFAULT_ETA: f64 = Actuation::PAPER.eta;
/// Default joint noise per move, micrometres (the paper's: 3 sigma = 0.1 um).
pub const DEFAULT_SIGMA_UM: f64 = crate::experiment::spec::DEFAULT_SIGMA_UM;
/// Default largest number of measurements.
pub const DEFAULT_MAX_ITERATIONS: u32 = crate::localization::DEFAULT_MAX_ITERATIONS as u32;
/// Default translation tolerance (mm).
pub const DEFAULT_TOLERANCE_MM: f64 = crate::localization::DEFAULT_TOLERANCE_MM;
/// Default rotation tolerance (deg).
pub const DEFAULT_TOLERANCE_DEG: f64 = crate::localization::DEFAULT_TOLERANCE_DEG;
/// Default seed of the noise streams (trial 0 of an experiment of this master seed).
pub const DEFAULT_SEED: u64 = crate::experiment::spec::DEFAULT_SEED;
/// The largest count (`max_iterations`, `iterations`, `readings_per_ray`).
pub const MAX_COUNT: u32 = 1000;

/// A trial option out of its range: `{option}={value}: must be {rule}` (the option as Python's
/// keyword; the CLI's flag is its `--kebab-case`).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{option}={value}: must be {rule}")]
pub struct TrialOptionError {
    /// The option (`sigma_um`, `max_iterations`, ...).
    pub option: &'static str,
    /// The value given, as written.
    pub value: String,
    /// The rule it breaks (`>= 0`, `in 1..=1000`, ...).
    pub rule: &'static str,
}

mod ranges;
mod table;

pub use ranges::{Range, TrialOption};
pub use table::{TrialReport, TrialSetup};

/// The options of one trial (the flags of `losloc trial`), in their units.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOptions {
    /// The mechanism (checked with the experiment's rules by [`setup`]); see [`default_mechanism`].
    pub mechanism: MechanismSpec,
    /// Systematic actuator error per mm of move.
    pub eta: f64,
    /// Joint noise standard deviation per move (micrometres).
    pub sigma_um: f64,
    /// Largest number of measurements.
    pub max_iterations: u32,
    /// Run exactly this many measurements, without stopping at convergence.
    pub iterations: Option<u32>,
    /// Where the platform starts.
    pub start_mode: StartMode,
    /// Translation tolerance (mm).
    pub tolerance_mm: f64,
    /// Rotation tolerance (deg).
    pub tolerance_deg: f64,
    /// The pose estimator.
    pub method: Method,
    /// LOS targets on the PSD (mm); `None`: the paper's.
    pub targets_mm: Option<Vec<[f64; 2]>>,
    /// PSD reading noise per coordinate (micrometres).
    pub psd_noise_um: f64,
    /// PSD quantization step (micrometres).
    pub psd_resolution_um: f64,
    /// Galvanometer pointing noise per ray and axis (microradians).
    pub pointing_noise_urad: f64,
    /// Readings averaged per ray.
    pub readings_per_ray: u32,
}

impl Default for TrialOptions {
    /// The defaults of `losloc trial`: the paper's set-up.
    fn default() -> Self {
        TrialOptions {
            mechanism: MechanismSpec::default(),
            eta: DEFAULT_ETA,
            sigma_um: DEFAULT_SIGMA_UM,
            max_iterations: DEFAULT_MAX_ITERATIONS,
            iterations: None,
            start_mode: StartMode::Exact,
            tolerance_mm: DEFAULT_TOLERANCE_MM,
            tolerance_deg: DEFAULT_TOLERANCE_DEG,
            method: Method::Paper,
            targets_mm: None,
            psd_noise_um: 0.0,
            psd_resolution_um: 0.0,
            pointing_noise_urad: 0.0,
            readings_per_ray: 1,
        }
    }
}

impl TrialOptions {
    /// Checks every option's range, by the one table of them ([`TrialOption::range`]; the CLI's
    /// parsers check its flags by the same table); the mechanism, targets and sensing are checked
    /// again by the experiment's rules in [`setup`].
    ///
    /// # Errors
    /// The first option out of its range.
    pub fn validate(&self) -> Result<(), TrialOptionError> {
        use TrialOption as O;
        O::Eta.check(self.eta)?;
        O::SigmaUm.check(self.sigma_um)?;
        O::MaxIterations.check(self.max_iterations.into())?;
        if let Some(n) = self.iterations {
            O::Iterations.check(n.into())?;
        }
        O::ToleranceMm.check(self.tolerance_mm)?;
        O::ToleranceDeg.check(self.tolerance_deg)?;
        O::PsdNoiseUm.check(self.psd_noise_um)?;
        O::PsdResolutionUm.check(self.psd_resolution_um)?;
        O::PointingNoiseUrad.check(self.pointing_noise_urad)?;
        O::ReadingsPerRay.check(self.readings_per_ray.into())?;
        Ok(())
    }
}

/// The mechanism of `kind` (one of [`crate::experiment::spec::MECHANISM_KINDS`]) in its default
/// geometry (`docs/mechanisms.md`): the paper's 3xPPRS, or the default 6-UPS hexapod; `None` for
/// another kind.
pub fn default_mechanism(kind: &str) -> Option<MechanismSpec> {
    match kind {
        crate::pprs::KIND => Some(MechanismSpec::Pprs(PprsSpec::default())),
        crate::hexapod::KIND => Some(MechanismSpec::Hexapod(HexapodParams::default())),
        _ => None,
    }
}

/// `opts` as the keys of an experiment (its mechanism, sensing set-up, estimator, actuation and
/// loop), checked by the experiment's rules (errors name `origin` and the key, e.g.
/// `sensing.psd_noise_um`); [`localizer`] builds the trial's localizer from it.
pub fn setup(opts: &TrialOptions, origin: &str) -> Result<ExperimentSpec, SpecError> {
    let mut spec = ExperimentSpec::default_experiment();
    spec.mechanism = opts.mechanism.clone();
    spec.actuation.eta = crate::experiment::spec::Eta::One(opts.eta);
    spec.actuation.sigma_um = opts.sigma_um;
    let l = &mut spec.r#loop;
    l.tolerance_mm = opts.tolerance_mm;
    l.tolerance_deg = opts.tolerance_deg;
    l.max_iterations = opts.iterations.unwrap_or(opts.max_iterations) as usize;
    l.run_all = opts.iterations.is_some();
    l.start_mode = opts.start_mode;
    if let Some(t) = &opts.targets_mm {
        spec.sensing.targets_mm = t.clone();
    }
    spec.sensing.psd_noise_um = opts.psd_noise_um;
    spec.sensing.psd_resolution_um = opts.psd_resolution_um;
    spec.sensing.pointing_noise_urad = opts.pointing_noise_urad;
    spec.sensing.readings_per_ray = opts.readings_per_ray;
    spec.estimator.method = opts.method;
    spec.validate_as(origin)?;
    Ok(spec)
}

/// The `setup` of a trial's report: its sensing and estimator, when not the paper's.
pub fn report_setup(spec: &ExperimentSpec) -> Option<TrialSetup> {
    let paper = ExperimentSpec::default_experiment();
    (spec.sensing != paper.sensing || spec.estimator.method != paper.estimator.method).then(|| {
        TrialSetup {
            method: spec.estimator.method.name().to_string(),
            sensing: spec.sensing.clone(),
        }
    })
}

/// The localizer of a trial: the experiment's ([`ExperimentSpec::localizer`]) of `setup` (from
/// [`setup`]), with the study a single trial's report makes: the bound at every measurement (as
/// before studies were opt-in), no estimator comparison (it reports none).
pub fn localizer(setup: &ExperimentSpec) -> Localizer {
    let mut loc = setup.localizer();
    loc.study = Study {
        compare: [false; 3],
        bound: BoundMode::PerMeasurement,
    };
    loc
}

/// Runs one trial from `start` to `desired` on the streams of trial `index` of an experiment of
/// master seed `seed` (so that it replays exactly as in `losloc run`), and reports it.
pub fn run(
    loc: &Localizer,
    start: &Pose,
    desired: &Pose,
    seed: u64,
    index: u64,
) -> Result<TrialReport, PoseError> {
    let input = TrialInput::new(&loc.mechanism, start, desired)?;
    let mut records = Vec::new();
    let mut actuation = streams::actuation_rng(seed, index);
    let mut sensing = streams::sensing_rng(seed, index);
    let machine = runner::machine_of_trial(loc, seed, index);
    let result = loc.trial_on(
        machine.as_ref(),
        &input,
        &mut actuation,
        &mut sensing,
        &mut records,
    );
    Ok(TrialReport::new(start, desired, &result, &records, |o| {
        loc.config.within_tolerance(o)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::localization::LoopConfig;

    #[test]
    fn the_defaults_are_the_papers_and_the_loops() {
        let l = LoopConfig::default();
        let d = TrialOptions::default();
        assert_eq!(d.max_iterations as usize, l.max_iterations);
        assert_eq!(
            (d.tolerance_mm, d.tolerance_deg),
            (l.tolerance_mm, l.tolerance_deg)
        );
        assert_eq!((d.eta, d.sigma_um), (0.02, 0.0333));
        assert_eq!(d.validate(), Ok(()));
        let paper = ExperimentSpec::default_experiment();
        assert_eq!(
            (paper.actuation.eta.mean(), paper.actuation.sigma_um),
            (d.eta, d.sigma_um)
        );
    }

    #[test]
    fn each_option_is_checked_by_name() {
        let bad = |f: fn(&mut TrialOptions)| {
            let mut o = TrialOptions::default();
            f(&mut o);
            o.validate().unwrap_err().to_string()
        };
        assert_eq!(bad(|o| o.sigma_um = -1.0), "sigma_um=-1: must be >= 0");
        assert!(bad(|o| o.eta = -1.0).starts_with("eta=-1: must be in (-1, 1]"));
        assert!(bad(|o| o.eta = 1.5).starts_with("eta=1.5: must be in (-1, 1]"));
        assert_eq!(bad(|o| o.tolerance_mm = 0.0), "tolerance_mm=0: must be > 0");
        assert_eq!(
            bad(|o| o.tolerance_deg = f64::NAN),
            "tolerance_deg=NaN: must be > 0"
        );
        assert_eq!(
            bad(|o| o.max_iterations = 0),
            "max_iterations=0: must be in 1..=1000"
        );
        assert_eq!(
            bad(|o| o.iterations = Some(1001)),
            "iterations=1001: must be in 1..=1000"
        );
        assert_eq!(
            bad(|o| o.psd_noise_um = -0.5),
            "psd_noise_um=-0.5: must be >= 0"
        );
        assert_eq!(
            bad(|o| o.readings_per_ray = 0),
            "readings_per_ray=0: must be in 1..=1000"
        );
    }

    #[test]
    fn the_trial_localizer_is_the_experiments_with_a_per_measurement_bound() {
        let o = TrialOptions {
            eta: 0.01,
            sigma_um: 0.1,
            iterations: Some(7),
            tolerance_mm: 0.001,
            ..TrialOptions::default()
        };
        let loc = localizer(&setup(&o, "t").unwrap());
        assert_eq!(
            (loc.actuation.eta, loc.actuation.sigma_mm),
            (0.01, 0.1 / 1000.0)
        );
        assert_eq!((loc.config.max_iterations, loc.config.run_all), (7, true));
        assert_eq!(loc.config.tolerance_mm, 0.001);
        assert_eq!(loc.study.bound, BoundMode::PerMeasurement);
        assert_eq!(loc.study.compare, [false; 3]);
    }
}
