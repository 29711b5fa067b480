//! The experiment file as written, before defaults: top-level counts optional, `[sensing]` with
//! its `targets` pattern (expanded here into `targets_mm`), and `[poses]` one flat table whose
//! keys are checked against its `source` here, so that serde keeps the key path of every error
//! inside it (its internally tagged enums do not).

use serde::Deserialize;

use super::{
    validate, ActuationSpec, Case, CasesSpec, EstimatorSpec, ExperimentSpec, LoopSpec, PoseSource,
    RandomPoses, SensingSpec, SpecError, DEFAULT_REPEATS, DEFAULT_SEED, DEFAULT_TRIALS,
};
use crate::sensing::Targets;

/// The file as written: top-level counts optional, `[poses]` flat so that every error inside it
/// keeps its key path (serde's internally tagged enums lose it).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpec {
    name: Option<String>,
    seed: Option<u64>,
    trials: Option<u64>,
    #[serde(default)]
    mechanism: super::mechanism::RawMechanism,
    #[serde(default)]
    actuation: ActuationSpec,
    #[serde(default)]
    machine: super::MachineSpec,
    #[serde(default)]
    sensing: RawSensing,
    #[serde(default)]
    estimator: EstimatorSpec,
    #[serde(default, rename = "loop")]
    r#loop: LoopSpec,
    #[serde(default)]
    poses: RawPoses,
    map: Option<super::MapSpec>,
    calibrated: Option<super::calibration::RawCalibrated>,
    calibration: Option<super::CalibrationSpec>,
    sweep: Option<crate::experiment::spec::sweep::SweepSpec>,
}

/// `[sensing]` as written: the keys of [`SensingSpec`] (in its order), and `targets`, a pattern
/// for `targets_mm` (`serde(flatten)` would lose `deny_unknown_fields` and the key paths).
#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawSensing {
    targets: Option<String>,
    targets_mm: Option<Vec<[f64; 2]>>,
    psd_half_size_mm: Option<f64>,
    psd_noise_um: Option<f64>,
    psd_resolution_um: Option<f64>,
    pointing_noise_urad: Option<f64>,
    readings_per_ray: Option<u32>,
    #[serde(default, with = "super::method_list")]
    compare: Vec<crate::estimation::Method>,
    #[serde(default, with = "super::BoundModeDef")]
    bound: crate::localization::BoundMode,
    #[serde(default)]
    source_offset_um: [f64; 3],
    #[serde(default)]
    steering_gain_error: [f64; 2],
    #[serde(default)]
    steering_offset_urad: [f64; 2],
    #[serde(default)]
    psd_offset_um: [f64; 3],
    #[serde(default)]
    psd_rotation_urad: [f64; 3],
    #[serde(default)]
    psd_scale_error: [f64; 2],
    #[serde(default)]
    psd_distortion_per_mm2: f64,
    #[serde(default)]
    source_offset_sigma_um: f64,
    #[serde(default)]
    steering_gain_sigma: f64,
    #[serde(default)]
    steering_offset_sigma_urad: f64,
    #[serde(default)]
    psd_offset_sigma_um: f64,
    #[serde(default)]
    psd_rotation_sigma_urad: f64,
    #[serde(default)]
    psd_scale_sigma: f64,
}

impl RawSensing {
    /// The resolved `[sensing]`, and the pattern its targets came from (if any).
    fn resolve(self, origin: &str) -> Result<(SensingSpec, Option<String>), SpecError> {
        let d = SensingSpec::default();
        let spec = SensingSpec {
            targets_mm: self.targets_mm.unwrap_or(d.targets_mm),
            psd_half_size_mm: self.psd_half_size_mm.unwrap_or(d.psd_half_size_mm),
            psd_noise_um: self.psd_noise_um.unwrap_or(d.psd_noise_um),
            psd_resolution_um: self.psd_resolution_um.unwrap_or(d.psd_resolution_um),
            pointing_noise_urad: self.pointing_noise_urad.unwrap_or(d.pointing_noise_urad),
            readings_per_ray: self.readings_per_ray.unwrap_or(d.readings_per_ray),
            compare: self.compare,
            bound: self.bound,
            source_offset_um: self.source_offset_um,
            steering_gain_error: self.steering_gain_error,
            steering_offset_urad: self.steering_offset_urad,
            psd_offset_um: self.psd_offset_um,
            psd_rotation_urad: self.psd_rotation_urad,
            psd_scale_error: self.psd_scale_error,
            psd_distortion_per_mm2: self.psd_distortion_per_mm2,
            source_offset_sigma_um: self.source_offset_sigma_um,
            steering_gain_sigma: self.steering_gain_sigma,
            steering_offset_sigma_urad: self.steering_offset_sigma_urad,
            psd_offset_sigma_um: self.psd_offset_sigma_um,
            psd_rotation_sigma_urad: self.psd_rotation_sigma_urad,
            psd_scale_sigma: self.psd_scale_sigma,
        };
        let Some(pattern) = self.targets else {
            return Ok((spec, None));
        };
        let invalid = |reason: String| SpecError::Invalid {
            origin: origin.to_string(),
            path: "sensing.targets".to_string(),
            value: format!("{pattern:?}"),
            reason,
        };
        if spec.targets_mm != SensingSpec::default().targets_mm {
            return Err(invalid(
                "conflicts with sensing.targets_mm: give the targets either as a pattern \
                 (sensing.targets) or as a list of points (sensing.targets_mm), not both"
                    .to_string(),
            ));
        }
        let targets = Targets::parse(&pattern).map_err(|e| {
            let why = e.to_string();
            let prefix = format!("targets '{pattern}': ");
            let why = why.strip_prefix(&prefix).unwrap_or(&why).to_string();
            invalid(format!(
                "{why} (patterns: square:H, ring:N:R, list:x1,z1;x2,z2;... in mm)"
            ))
        })?;
        let spec = SensingSpec {
            targets_mm: targets.as_slice().to_vec(),
            ..spec
        };
        Ok((spec, Some(pattern)))
    }
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
enum SourceKind {
    #[default]
    Random,
    Cases,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawPoses {
    #[serde(default)]
    source: SourceKind,
    start_half_width_mm: Option<f64>,
    start_half_width_deg: Option<f64>,
    desired_half_width_mm: Option<f64>,
    desired_half_width_deg: Option<f64>,
    joint_margin_mm: Option<f64>,
    max_draws: Option<u64>,
    repeats: Option<u64>,
    cases: Option<Vec<Case>>,
}

impl RawPoses {
    fn resolve(self, origin: &str) -> Result<PoseSource, SpecError> {
        let misplaced = |key: &str, value: String, source: &str| SpecError::Invalid {
            origin: origin.to_string(),
            path: format!("poses.{key}"),
            value,
            reason: format!("only allowed with poses.source = \"{source}\""),
        };
        match self.source {
            SourceKind::Random => {
                if let Some(r) = self.repeats {
                    return Err(misplaced("repeats", r.to_string(), "cases"));
                }
                if let Some(c) = &self.cases {
                    let n = c.len();
                    let value = format!("[{n} case{}]", if n == 1 { "" } else { "s" });
                    return Err(misplaced("cases", value, "cases"));
                }
                let d = RandomPoses::default();
                Ok(PoseSource::Random(RandomPoses {
                    start_half_width_mm: self.start_half_width_mm.unwrap_or(d.start_half_width_mm),
                    start_half_width_deg: self
                        .start_half_width_deg
                        .unwrap_or(d.start_half_width_deg),
                    desired_half_width_mm: self
                        .desired_half_width_mm
                        .unwrap_or(d.desired_half_width_mm),
                    desired_half_width_deg: self
                        .desired_half_width_deg
                        .unwrap_or(d.desired_half_width_deg),
                    joint_margin_mm: self.joint_margin_mm.unwrap_or(d.joint_margin_mm),
                    max_draws: self.max_draws.unwrap_or(d.max_draws),
                }))
            }
            SourceKind::Cases => {
                let floats = [
                    ("start_half_width_mm", self.start_half_width_mm),
                    ("start_half_width_deg", self.start_half_width_deg),
                    ("desired_half_width_mm", self.desired_half_width_mm),
                    ("desired_half_width_deg", self.desired_half_width_deg),
                    ("joint_margin_mm", self.joint_margin_mm),
                ];
                if let Some((key, Some(v))) = floats.iter().find(|(_, v)| v.is_some()) {
                    return Err(misplaced(key, validate::fmt_f64(*v), "random"));
                }
                if let Some(v) = self.max_draws {
                    return Err(misplaced("max_draws", v.to_string(), "random"));
                }
                let cases = self.cases.ok_or_else(|| SpecError::Missing {
                    origin: origin.to_string(),
                    path: "poses.cases".to_string(),
                })?;
                Ok(PoseSource::Cases(CasesSpec {
                    repeats: self.repeats.unwrap_or(DEFAULT_REPEATS),
                    cases,
                }))
            }
        }
    }
}

/// Fills in the defaults of `raw`: the resolved spec (not yet validated), and the
/// `sensing.targets` pattern its `targets_mm` were expanded from, if any.
pub(super) fn resolve(
    raw: RawSpec,
    origin: &str,
) -> Result<(ExperimentSpec, Option<String>), SpecError> {
    let name = raw.name.ok_or_else(|| SpecError::Missing {
        origin: origin.to_string(),
        path: "name".to_string(),
    })?;
    let (sensing, pattern) = raw.sensing.resolve(origin)?;
    let poses = raw.poses.resolve(origin)?;
    let trials = match (&poses, raw.trials) {
        (_, Some(t)) => t,
        (PoseSource::Random(_), None) => DEFAULT_TRIALS,
        (PoseSource::Cases(c), None) => (c.cases.len() as u64).saturating_mul(c.repeats),
    };
    let spec = ExperimentSpec {
        name,
        seed: raw.seed.unwrap_or(DEFAULT_SEED),
        trials,
        mechanism: super::mechanism::resolve(raw.mechanism, origin)?,
        machine: raw.machine,
        actuation: raw.actuation,
        sensing,
        estimator: raw.estimator,
        r#loop: raw.r#loop,
        poses,
        map: raw.map,
        calibrated: super::calibration::resolve_calibrated(raw.calibrated, origin)?,
        calibration: super::calibration::resolve_calibration(raw.calibration),
        sweep: raw.sweep,
    };
    Ok((spec, pattern))
}
