//! The experiment file: a TOML document checked once into a typed, validated [`ExperimentSpec`].
//!
//! Every section and key is optional except `name` (and `poses.cases` for `source = "cases"`);
//! the defaults are the paper's (Section IV, Table B1's heading, `docs/model.md`): L = 164,
//! Rp = 34.89, Rb = 150 mm, source 300 mm from home, joints within +-30 mm, eta = 0.02,
//! sigma = 0.0333 um, tolerances (0.00012 mm, 0.00035 deg). `experiments/default.toml` spells
//! them all out and documents each key. Reading is two passes: deserialization (syntax, types,
//! unknown keys, with the key path from `serde_path_to_error`), then [`ExperimentSpec::validate`]
//! (ranges and consistency), which can be re-run after command-line overrides.
//!
//! Serialization emits the fully resolved spec (all defaults, `trials` filled in) in field order,
//! except keys added after the format's first release (the sensor models, `estimator.method`), which
//! are left out at their defaults so that older experiments serialize and hash as they did; a
//! pattern `sensing.targets` is stored expanded, as `targets_mm`. Its [`Deserialize`] reads that
//! resolved form back. Read experiment files with [`ExperimentSpec::from_toml_str`] or
//! [`ExperimentSpec::from_file`].

mod as_built;
mod calibration;
mod error;
pub mod map;
mod mechanism;
mod raw;
pub mod sweep;
mod validate;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use as_built::{Eta, MachineSpec};
pub use calibration::{CalibratedSpec, CalibrationSpec, MAX_CALIBRATION_POSES};
pub(crate) use error::closest;
pub use error::{Location, SpecError};
pub use map::MapSpec;
pub use mechanism::{MechanismSpec, PprsSpec, KINDS as MECHANISM_KINDS};
pub use validate::{MAX_ANGLE_URAD, MAX_ETA, MAX_LENGTH_UM};

use crate::actuation::Actuation;
use crate::estimation::{Eq9Mode, EstimatorConfig, Method};
use crate::geometry::Pose;
use crate::localization::{BoundMode, Localizer, LoopConfig, StartMode, Study};
use crate::mechanisms::Mechanism;
use crate::sensing::{Sensing, SensorNoise, Targets, DEFAULT_PSD_HALF_SIZE_MM, DEFAULT_TARGETS_MM};

/// The shipped default experiment (`experiments/default.toml`).
pub const DEFAULT_EXPERIMENT_TOML: &str = include_str!("../../../experiments/default.toml");

/// Origin named in errors about [`DEFAULT_EXPERIMENT_TOML`].
pub const EMBEDDED_DEFAULT_ORIGIN: &str = "<embedded default>";

/// Default master seed.
pub const DEFAULT_SEED: u64 = 1;

/// Default joint noise per move, micrometres (`actuation.sigma_um`, the paper's: 3 sigma = 0.1 um).
pub const DEFAULT_SIGMA_UM: f64 = crate::actuation::PAPER_SIGMA_UM;

/// Default number of trials of a random experiment.
pub const DEFAULT_TRIALS: u64 = 10_000;

/// Largest seed or trial count: TOML integers are 64-bit signed.
pub const MAX_TOML_INTEGER: u64 = i64::MAX as u64;

/// A fully resolved experiment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Name of the experiment (`[A-Za-z0-9._-]+`).
    pub name: String,
    /// Master seed (`0..=i64::MAX`).
    pub seed: u64,
    /// Number of trials; for `cases` it is `cases.len() * repeats`.
    pub trials: u64,
    /// The mechanism's dimensions and joint stroke.
    pub mechanism: MechanismSpec,
    /// The mechanism as built (`docs/as-built.md`; absent: the model).
    #[serde(default, skip_serializing_if = "MachineSpec::is_default")]
    pub machine: MachineSpec,
    /// The actuation error model.
    pub actuation: ActuationSpec,
    /// LOS targets and PSD.
    pub sensing: SensingSpec,
    /// The estimator's settings.
    pub estimator: EstimatorSpec,
    /// The correction loop's settings.
    #[serde(rename = "loop")]
    pub r#loop: LoopSpec,
    /// Where the (start, desired) pose pairs come from.
    pub poses: PoseSource,
    /// A map of the trials over two axes of the desired pose (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub map: Option<MapSpec>,
    /// What the controller and the estimator believe the machine is (absent: the model;
    /// `docs/calibration.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibrated: Option<CalibratedSpec>,
    /// The calibration study: every trial's machine calibrated from its own campaign, its loop
    /// run again believing the calibration (absent: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<CalibrationSpec>,
    /// Parameters to sweep (absent: a single run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sweep: Option<sweep::SweepSpec>,
}

/// `[actuation]`: every move executes as `(1 + eta) dq + N(0, sigma)` per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ActuationSpec {
    /// Systematic error per mm of move (0.02 = 20 um/mm), one for every joint or six.
    pub eta: Eta,
    /// Joint noise standard deviation (micrometres).
    pub sigma_um: f64,
    /// Tolerance of every joint's eta around `eta` (drawn per trial).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub eta_sigma: f64,
    /// Play between every joint's motor and its output (micrometres).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub backlash_um: f64,
}

impl Default for ActuationSpec {
    fn default() -> Self {
        ActuationSpec {
            eta: Eta::One(Actuation::PAPER.eta),
            sigma_um: DEFAULT_SIGMA_UM,
            eta_sigma: 0.0,
            backlash_um: 0.0,
        }
    }
}

/// `[sensing]`: the LOS target points, the PSD's active area and the sensor models.
///
/// The sensor keys are left out of the serialized spec at their defaults (models off), so that
/// experiments without them serialize (and hash) as before they existed. A file's
/// `targets = "PATTERN"` is expanded into `targets_mm` when the file is read (it is not a field of
/// the resolved spec).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensingSpec {
    /// Target points `(x_L, z_L)` on the PSD (mm); the estimator's four rays are
    /// [`Targets::paper_rays`] of them (1-4 for four points, in the order of Eq. 6-7).
    pub targets_mm: Vec<[f64; 2]>,
    /// Half-size of the square active area (mm).
    pub psd_half_size_mm: f64,
    /// Standard deviation of the Gaussian reading noise per PSD coordinate (micrometres).
    #[serde(skip_serializing_if = "is_zero")]
    pub psd_noise_um: f64,
    /// Quantization step of each PSD coordinate (micrometres; 0 for none).
    #[serde(skip_serializing_if = "is_zero")]
    pub psd_resolution_um: f64,
    /// Standard deviation of the galvanometer pointing error per ray and perpendicular axis
    /// (microradians).
    #[serde(skip_serializing_if = "is_zero")]
    pub pointing_noise_urad: f64,
    /// Readings averaged per ray (`1..=1000`).
    #[serde(skip_serializing_if = "is_one")]
    pub readings_per_ray: u32,
    /// The estimators compared on every measurement's readings beside the loop's own (names as
    /// `estimator.method` takes them, no duplicates; empty, the default, compares none). An
    /// observer's study: it changes the `sensing` block and the cost, never the loop's outcome.
    #[serde(with = "method_list", skip_serializing_if = "Vec::is_empty")]
    pub compare: Vec<Method>,
    /// Where the Cramér-Rao bound is evaluated: `"desired"` (the default: once per trial, at the
    /// desired pose) or `"per-measurement"` (also at every measurement's true pose).
    #[serde(with = "BoundModeDef", skip_serializing_if = "is_desired")]
    pub bound: BoundMode,
    /// The LOS source as built: the rays leave from this point (world, micrometres).
    #[serde(skip_serializing_if = "as_built::all_zero")]
    pub source_offset_um: [f64; 3],
    /// Steering gain errors `[gx, gz]`.
    #[serde(skip_serializing_if = "as_built::all_zero")]
    pub steering_gain_error: [f64; 2],
    /// Steering offsets `[ox, oz]` (microradians).
    #[serde(skip_serializing_if = "as_built::all_zero")]
    pub steering_offset_urad: [f64; 2],
    /// The PSD's mounting offset in its nominal frame (micrometres).
    #[serde(skip_serializing_if = "as_built::all_zero")]
    pub psd_offset_um: [f64; 3],
    /// The PSD's mounting rotation vector in its nominal frame (microradians).
    #[serde(skip_serializing_if = "as_built::all_zero")]
    pub psd_rotation_urad: [f64; 3],
    /// The PSD's scale errors `[sx, sz]`.
    #[serde(skip_serializing_if = "as_built::all_zero")]
    pub psd_scale_error: [f64; 2],
    /// The PSD's radial distortion `k` (1/mm^2).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub psd_distortion_per_mm2: f64,
    /// Tolerance of each source offset component (micrometres).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub source_offset_sigma_um: f64,
    /// Tolerance of each steering gain error.
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub steering_gain_sigma: f64,
    /// Tolerance of each steering offset (microradians).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub steering_offset_sigma_urad: f64,
    /// Tolerance of each PSD offset component (micrometres).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub psd_offset_sigma_um: f64,
    /// Tolerance of each PSD rotation component (microradians).
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub psd_rotation_sigma_urad: f64,
    /// Tolerance of each PSD scale error.
    #[serde(skip_serializing_if = "as_built::is_zero")]
    pub psd_scale_sigma: f64,
}

/// Largest `sensing.readings_per_ray`.
pub const MAX_READINGS_PER_RAY: u32 = 1000;

impl Default for SensingSpec {
    fn default() -> Self {
        // The models off: `SensingSpec::default().noise() == SensorNoise::EXACT` (tested).
        SensingSpec {
            targets_mm: DEFAULT_TARGETS_MM.to_vec(),
            psd_half_size_mm: DEFAULT_PSD_HALF_SIZE_MM,
            psd_noise_um: 0.0,
            psd_resolution_um: 0.0,
            pointing_noise_urad: 0.0,
            readings_per_ray: 1,
            compare: Vec::new(),
            bound: BoundMode::Desired,
            source_offset_um: [0.0; 3],
            steering_gain_error: [0.0; 2],
            steering_offset_urad: [0.0; 2],
            psd_offset_um: [0.0; 3],
            psd_rotation_urad: [0.0; 3],
            psd_scale_error: [0.0; 2],
            psd_distortion_per_mm2: 0.0,
            source_offset_sigma_um: 0.0,
            steering_gain_sigma: 0.0,
            steering_offset_sigma_urad: 0.0,
            psd_offset_sigma_um: 0.0,
            psd_rotation_sigma_urad: 0.0,
            psd_scale_sigma: 0.0,
        }
    }
}

impl SensingSpec {
    /// The observer's study of these keys.
    pub fn study(&self) -> Study {
        Study::of(&self.compare, self.bound)
    }

    /// The sensor models of these keys: micrometres to mm (/ 1000), microradians to rad (/ 1e6).
    pub fn noise(&self) -> SensorNoise {
        SensorNoise {
            psd_sigma_mm: self.psd_noise_um / 1000.0,
            resolution_mm: self.psd_resolution_um / 1000.0,
            pointing_sigma_rad: self.pointing_noise_urad / 1e6,
            readings_per_ray: self.readings_per_ray,
        }
    }

    /// The sensing set-up: targets (the paper's when `targets_mm` is not a valid list, which
    /// [`ExperimentSpec::validate`] rules out), active area and sensor models.
    pub fn sensing(&self) -> Sensing {
        Sensing {
            targets: Targets::new(&self.targets_mm).unwrap_or_default(),
            psd_half_size_mm: self.psd_half_size_mm,
            noise: self.noise(),
        }
    }
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_one(v: &u32) -> bool {
    *v == 1
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "Eq9Mode", rename_all = "kebab-case")]
enum Eq9ModeDef {
    ThreeHits,
    LeastSquares,
}

/// The names of [`Method`] in files (the same as [`Method::name`], tested).
#[derive(Serialize, Deserialize)]
#[serde(remote = "Method", rename_all = "kebab-case")]
enum MethodDef {
    Paper,
    PaperLsq,
    Ml,
}

/// The names of [`BoundMode`] in files (the same as [`BoundMode::name`], tested).
#[derive(Serialize, Deserialize)]
#[serde(remote = "BoundMode", rename_all = "kebab-case")]
enum BoundModeDef {
    Desired,
    PerMeasurement,
}

fn is_desired(b: &BoundMode) -> bool {
    *b == BoundMode::Desired
}

/// A list of [`Method`]s by their names in files (`sensing.compare`).
mod method_list {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::estimation::Method;

    #[derive(Serialize, Deserialize)]
    #[serde(transparent)]
    struct Name(#[serde(with = "super::MethodDef")] Method);

    pub(super) fn serialize<S: Serializer>(v: &[Method], s: S) -> Result<S::Ok, S::Error> {
        s.collect_seq(v.iter().map(|m| Name(*m)))
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Method>, D::Error> {
        Ok(Vec::<Name>::deserialize(d)?
            .into_iter()
            .map(|n| n.0)
            .collect())
    }
}

fn is_paper(m: &Method) -> bool {
    *m == Method::Paper
}

#[derive(Serialize, Deserialize)]
#[serde(remote = "StartMode", rename_all = "kebab-case")]
enum StartModeDef {
    Exact,
    FromHome,
}

/// `[estimator]`: how the pose is computed from the PSD hits.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorSpec {
    /// `"three-hits"` (the paper) or `"least-squares"`.
    #[serde(with = "Eq9ModeDef")]
    pub eq9: Eq9Mode,
    /// Largest disagreement of the two cosine-law systems' shared lengths (mm).
    pub agreement_tol_mm: f64,
    /// Also search the mirror roots and report ambiguities.
    pub exhaustive: bool,
    /// `"paper"` (the default, left out of the serialized spec), `"paper-lsq"` or `"ml"`.
    #[serde(with = "MethodDef", skip_serializing_if = "is_paper")]
    pub method: Method,
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        let e = EstimatorConfig::default();
        EstimatorSpec {
            eq9: e.eq9,
            agreement_tol_mm: e.agreement_tol_mm,
            exhaustive: e.exhaustive,
            method: Method::default(),
        }
    }
}

/// `[loop]`: convergence tolerances and iteration budget.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoopSpec {
    /// Translation tolerance (mm).
    pub tolerance_mm: f64,
    /// Rotation tolerance (deg).
    pub tolerance_deg: f64,
    /// Largest number of measurements (`1..=1000`).
    pub max_iterations: usize,
    /// Run every measurement even after convergence.
    pub run_all: bool,
    /// `"exact"` or `"from-home"`.
    #[serde(with = "StartModeDef")]
    pub start_mode: StartMode,
}

impl Default for LoopSpec {
    fn default() -> Self {
        let c = LoopConfig::default();
        LoopSpec {
            tolerance_mm: c.tolerance_mm,
            tolerance_deg: c.tolerance_deg,
            max_iterations: c.max_iterations,
            run_all: c.run_all,
            start_mode: c.start_mode,
        }
    }
}

/// `[poses]`: where the (start, desired) pairs come from, tagged by `source`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "source", rename_all = "kebab-case")]
pub enum PoseSource {
    /// Uniform random pairs in boxes around the home pose.
    Random(RandomPoses),
    /// Listed pairs, each run `repeats` times with different noise.
    Cases(CasesSpec),
}

impl Default for PoseSource {
    fn default() -> Self {
        PoseSource::Random(RandomPoses::default())
    }
}

/// `source = "random"`: start uniform in home +- start box, desired uniform in home +- desired box,
/// each redrawn (at most `max_draws` times) until admissible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomPoses {
    /// Half-width of the start box in x, y, z (mm).
    pub start_half_width_mm: f64,
    /// Half-width of the start box in gamma, beta, alpha (deg).
    pub start_half_width_deg: f64,
    /// Half-width of the desired box in x, y, z (mm).
    pub desired_half_width_mm: f64,
    /// Half-width of the desired box in gamma, beta, alpha (deg).
    pub desired_half_width_deg: f64,
    /// Sampled poses keep every joint this far inside its limit (mm).
    pub joint_margin_mm: f64,
    /// Largest number of draws per pose.
    pub max_draws: u64,
}

impl Default for RandomPoses {
    fn default() -> Self {
        RandomPoses {
            start_half_width_mm: 20.0,
            start_half_width_deg: 15.0,
            desired_half_width_mm: 15.0,
            desired_half_width_deg: 10.0,
            joint_margin_mm: 0.5,
            max_draws: 10_000,
        }
    }
}

/// `source = "cases"`: listed pose pairs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CasesSpec {
    /// Trials per case (different noise each).
    pub repeats: u64,
    /// The cases, in order.
    pub cases: Vec<Case>,
}

/// Default `repeats` of a cases experiment.
pub const DEFAULT_REPEATS: u64 = 1000;

/// One (start, desired) pair, `[x, y, z, gamma, beta, alpha]` in mm and deg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// Optional label, e.g. `"B1-1"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Start pose.
    pub start: [f64; 6],
    /// Desired pose.
    pub desired: [f64; 6],
}

impl Case {
    /// The start pose.
    pub fn start_pose(&self) -> Pose {
        Pose(self.start)
    }
    /// The desired pose.
    pub fn desired_pose(&self) -> Pose {
        Pose(self.desired)
    }
}

/// The rules of a file that its parsed spec no longer shows: an empty `[sweep]` list (read as
/// absent), and `compare` or a per-measurement `bound` with exact readings and no sweep (they
/// would do nothing: no sensing block is written without a sensor model).
fn file_rules(spec: &ExperimentSpec, text: &str, origin: &str) -> Result<(), SpecError> {
    let invalid = |path: String, value: String, reason: &str| SpecError::Invalid {
        origin: origin.to_string(),
        path,
        value,
        reason: reason.to_string(),
    };
    if let Ok(table) = text.parse::<toml::Table>() {
        if let Some(toml::Value::Table(sweep)) = table.get("sweep") {
            if let Some((key, _)) = sweep
                .iter()
                .find(|(_, v)| v.as_array().is_some_and(|a| a.is_empty()))
            {
                return Err(invalid(
                    format!("sweep.{key}"),
                    "[]".into(),
                    "an empty list sweeps nothing: list at least one value, or leave the key out",
                ));
            }
        }
    }
    let s = &spec.sensing;
    if spec.sweep.is_none() && s.noise().is_exact() {
        let why = "needs a sensor model (psd_noise_um, psd_resolution_um or pointing_noise_urad \
                   above 0): with exact readings no sensing block is written";
        if let Some(m) = s.compare.first() {
            return Err(invalid(
                "sensing.compare".into(),
                format!("[{:?}, ...]", m.name()),
                why,
            ));
        }
        if s.bound != BoundMode::Desired {
            return Err(invalid(
                "sensing.bound".into(),
                format!("{:?}", s.bound.name()),
                why,
            ));
        }
    }
    Ok(())
}

impl ExperimentSpec {
    /// Parses and validates an experiment file's text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, SpecError> {
        let de = toml::Deserializer::parse(text).map_err(|e| SpecError::Syntax {
            origin: origin.to_string(),
            message: e.message().trim().to_string(),
            location: e.span().map(|s| Location::of_offset(text, s.start)),
        })?;
        let raw: raw::RawSpec = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." { String::new() } else { path };
            error::from_serde(origin, text, &path, e.inner())
        })?;
        let (spec, pattern) = raw::resolve(raw, origin)?;
        spec.validate_as(origin).map_err(|e| match (pattern, e) {
            // A rule broken by the points a pattern expanded to is the pattern's fault.
            (
                Some(pattern),
                SpecError::Invalid {
                    origin,
                    path,
                    value,
                    reason,
                },
            ) if path.starts_with("sensing.targets_mm") => SpecError::Invalid {
                origin,
                path: "sensing.targets".to_string(),
                value: format!("{pattern:?}"),
                reason: format!("expands to {path} = {value}: {reason}"),
            },
            (_, e) => e,
        })?;
        file_rules(&spec, text, origin)?;
        Ok(spec)
    }

    /// Reads, parses and validates an experiment file.
    pub fn from_file(path: &Path) -> Result<Self, SpecError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SpecError::Io {
            origin: origin.clone(),
            message: e.to_string(),
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// The shipped default experiment ([`DEFAULT_EXPERIMENT_TOML`]).
    pub fn default_experiment() -> Self {
        Self::from_toml_str(DEFAULT_EXPERIMENT_TOML, EMBEDDED_DEFAULT_ORIGIN)
            .expect("the embedded default experiment is valid (tested)")
    }

    /// Checks every range and consistency rule (also after command-line overrides); errors name
    /// the origin `<spec>`. [`ExperimentSpec::from_toml_str`] runs it with the file's name.
    pub fn validate(&self) -> Result<(), SpecError> {
        self.validate_as("<spec>")
    }

    /// [`ExperimentSpec::validate`] with errors naming `origin`.
    pub fn validate_as(&self, origin: &str) -> Result<(), SpecError> {
        validate::spec(self, origin)?;
        if let Some(m) = &self.map {
            map::validate(m, origin)?;
        }
        match &self.sweep {
            Some(sweep) => sweep::validate(self, sweep, origin),
            None => Ok(()),
        }
    }

    /// The mechanism of `[mechanism]` (see [`MechanismSpec::mechanism`]).
    pub fn mechanism(&self) -> Mechanism {
        self.mechanism.mechanism()
    }

    /// Everything a trial needs besides its poses and its random stream.
    pub fn localizer(&self) -> Localizer {
        let (e, l) = (&self.estimator, &self.r#loop);
        let sensing = self.sensing.sensing();
        let mechanism = self.mechanism();
        Localizer {
            as_built: self.as_built_on(&mechanism),
            mechanism,
            sensing,
            estimator: EstimatorConfig {
                eq9: e.eq9,
                agreement_tol_mm: e.agreement_tol_mm,
                exhaustive: e.exhaustive,
                // The loop refines this with the aimed ray lengths (`Localizer::run`).
                noise_mm: sensing
                    .noise
                    .reading_sigma_mm(self.mechanism.source_distance_mm()),
            },
            method: e.method,
            actuation: Actuation {
                eta: self.actuation.eta.mean(),
                sigma_mm: self.actuation.sigma_um / 1000.0,
            },
            config: LoopConfig {
                tolerance_mm: l.tolerance_mm,
                tolerance_deg: l.tolerance_deg,
                max_iterations: l.max_iterations,
                run_all: l.run_all,
                start_mode: l.start_mode,
            },
            study: self.sensing.study(),
        }
    }

    /// The home pose `(0, source_distance_mm, 0, 0, 0, 0)`: by construction of the world frame,
    /// the pose at `q = 0` (the centre of the random boxes).
    pub fn home_pose(&self) -> Pose {
        Pose::new(0.0, self.mechanism.source_distance_mm(), 0.0, 0.0, 0.0, 0.0)
    }

    /// Number of trials.
    pub fn trials(&self) -> u64 {
        self.trials
    }

    /// Whether the poses are drawn at random (`[poses]` boxes), not an explicit list of cases:
    /// what [`crate::summary::Summary::build`] is told (a sampler block only for drawn poses).
    pub fn random_poses(&self) -> bool {
        matches!(self.poses, PoseSource::Random(_))
    }

    /// For a cases experiment, the case (index and case) of trial `index`: trial `i` runs case
    /// `i / repeats`. `None` for random experiments and for `index >= trials`.
    pub fn case_of_trial(&self, index: u64) -> Option<(usize, &Case)> {
        match &self.poses {
            PoseSource::Cases(c) if index < self.trials && c.repeats > 0 => {
                let i = usize::try_from(index / c.repeats).ok()?;
                c.cases.get(i).map(|case| (i, case))
            }
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests;
