//! One trial as `losloc trial` runs it (the CLI and the Python package share it): its mechanism,
//! sensing set-up and estimator checked as an experiment's `[mechanism]`, `[sensing]` and
//! `[estimator]` keys, its localizer, and its report ([`TrialReport`]) from the batch's streams of
//! trial 0 of `seed`.

use crate::actuation::Actuation;
use crate::estimation::Method;
use crate::experiment::spec::{MechanismSpec, PprsSpec};
use crate::experiment::streams;
use crate::experiment::{ExperimentSpec, SpecError};
use crate::hexapod::HexapodParams;
use crate::localization::{BoundMode, LoopConfig, PoseError, StartMode, Study, TrialInput};
use crate::{Localizer, Pose};

mod table;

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
        let l = LoopConfig::default();
        TrialOptions {
            mechanism: MechanismSpec::default(),
            eta: Actuation::PAPER.eta,
            sigma_um: 0.0333,
            max_iterations: l.max_iterations as u32,
            iterations: None,
            start_mode: StartMode::Exact,
            tolerance_mm: l.tolerance_mm,
            tolerance_deg: l.tolerance_deg,
            method: Method::Paper,
            targets_mm: None,
            psd_noise_um: 0.0,
            psd_resolution_um: 0.0,
            pointing_noise_urad: 0.0,
            readings_per_ray: 1,
        }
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

/// The mechanism, sensing set-up and estimator of `opts` as the keys of an experiment, checked by
/// the experiment's rules (errors name `origin` and the key, e.g. `sensing.psd_noise_um`).
pub fn setup(opts: &TrialOptions, origin: &str) -> Result<ExperimentSpec, SpecError> {
    let mut spec = ExperimentSpec::default_experiment();
    spec.mechanism = opts.mechanism.clone();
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

/// The mechanism, sensing and estimator of `setup` (from [`setup`]) with the actuation and loop of
/// `opts`.
pub fn localizer(opts: &TrialOptions, setup: &ExperimentSpec) -> Localizer {
    let mut loc = Localizer::paper();
    let from_setup = setup.localizer();
    loc.mechanism = from_setup.mechanism;
    loc.sensing = from_setup.sensing;
    loc.estimator.noise_mm = from_setup.estimator.noise_mm;
    loc.method = from_setup.method;
    // A single trial's report lists the bound at every measurement (as before studies were
    // opt-in); it reports no estimator comparison, so none is run.
    loc.study = Study {
        compare: [false; 3],
        bound: BoundMode::PerMeasurement,
    };
    loc.actuation = Actuation {
        eta: opts.eta,
        sigma_mm: opts.sigma_um * 1e-3,
    };
    loc.config = LoopConfig {
        tolerance_mm: opts.tolerance_mm,
        tolerance_deg: opts.tolerance_deg,
        max_iterations: opts.iterations.unwrap_or(opts.max_iterations) as usize,
        run_all: opts.iterations.is_some(),
        start_mode: opts.start_mode,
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
    let result = loc.trial(&input, &mut actuation, &mut sensing, &mut records);
    Ok(TrialReport::new(start, desired, &result, &records, |o| {
        loc.config.within_tolerance(o)
    }))
}
