//! `[calibrated]`, what the controller and the estimator believe the machine is (the static
//! as-built keys, or `file = "calibration.json"`), and `[calibration]`, the study that calibrates
//! every trial's machine from a campaign of its own (`docs/calibration.md`). Both are left out of
//! the serialized spec when absent (and `[calibration]` at `poses = 0`), so that an experiment
//! without them serializes (and hashes) as before they existed.

use serde::{Deserialize, Serialize};

use super::as_built::{all_zero, is_zero};
use super::validate::Checker;
use super::{ExperimentSpec, MachineSpec, SensingSpec, SpecError};
use crate::as_built::MachineValues;
use crate::calibration::Group;
use crate::mechanism::Kinematics;

/// `[calibrated]`: the machine's static terms as the controller and the estimator believe them,
/// in the keys and units of `[machine]` and `[sensing]` (absent keys: the model's).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibratedSpec {
    /// Joint zero errors (micrometres).
    #[serde(skip_serializing_if = "all_zero")]
    pub joint_offset_um: [f64; 6],
    /// The hexapod's base joints (datasheet points, mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_joints_mm: Option<[[f64; 3]; 6]>,
    /// The hexapod's platform joints (datasheet points, mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub platform_joints_mm: Option<[[f64; 3]; 6]>,
    /// The 3xPPRS's link per chain (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link_mm: Option<[f64; 3]>,
    /// The 3xPPRS's base radius per chain (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_radius_mm: Option<[f64; 3]>,
    /// The 3xPPRS's rail direction per chain (deg).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chain_angle_deg: Option<[f64; 3]>,
    /// The source's position (world, micrometres).
    #[serde(skip_serializing_if = "all_zero")]
    pub source_offset_um: [f64; 3],
    /// Steering gain errors `[gx, gz]`.
    #[serde(skip_serializing_if = "all_zero")]
    pub steering_gain_error: [f64; 2],
    /// Steering offsets `[ox, oz]` (microradians).
    #[serde(skip_serializing_if = "all_zero")]
    pub steering_offset_urad: [f64; 2],
    /// The PSD's mounting offset (micrometres).
    #[serde(skip_serializing_if = "all_zero")]
    pub psd_offset_um: [f64; 3],
    /// The PSD's mounting rotation vector (microradians).
    #[serde(skip_serializing_if = "all_zero")]
    pub psd_rotation_urad: [f64; 3],
    /// The PSD's scale errors `[sx, sz]`.
    #[serde(skip_serializing_if = "all_zero")]
    pub psd_scale_error: [f64; 2],
    /// The PSD's radial distortion `k` (1/mm^2).
    #[serde(skip_serializing_if = "is_zero")]
    pub psd_distortion_per_mm2: f64,
}

/// `[calibrated]` as written: the keys, or `file`, a calibration report whose `calibrated`
/// object holds them (`losloc calibrate -o FILE`), relative to the experiment file's folder.
#[derive(Debug, Clone, Default, Deserialize)]
pub(super) struct RawCalibrated {
    file: Option<String>,
    #[serde(flatten)]
    keys: toml::Table,
}

impl CalibratedSpec {
    /// The `[machine]` part of these keys.
    pub fn machine(&self) -> MachineSpec {
        MachineSpec {
            joint_offset_um: self.joint_offset_um,
            base_joints_mm: self.base_joints_mm,
            platform_joints_mm: self.platform_joints_mm,
            link_mm: self.link_mm,
            base_radius_mm: self.base_radius_mm,
            chain_angle_deg: self.chain_angle_deg,
            ..MachineSpec::default()
        }
    }

    /// The `[sensing]` part of these keys (every other key at its default).
    pub fn sensing(&self) -> SensingSpec {
        SensingSpec {
            source_offset_um: self.source_offset_um,
            steering_gain_error: self.steering_gain_error,
            steering_offset_urad: self.steering_offset_urad,
            psd_offset_um: self.psd_offset_um,
            psd_rotation_urad: self.psd_rotation_urad,
            psd_scale_error: self.psd_scale_error,
            psd_distortion_per_mm2: self.psd_distortion_per_mm2,
            ..SensingSpec::default()
        }
    }

    /// The believed values on `model` (library units; eta and play are not beliefs: zero).
    pub fn values_on<M: Kinematics>(&self, model: &M) -> MachineValues {
        MachineValues {
            geometry: super::as_built::geometry_of(&self.machine(), model)
                .unwrap_or(model.geometry()),
            joint_offset_mm: self.joint_offset_um.map(|v| v / 1000.0),
            eta: [0.0; 6],
            backlash_mm: 0.0,
            los: super::as_built::los_errors(&self.sensing()),
        }
    }
}

/// `[calibrated]` resolved: its keys, or those of the report `file` names (relative to the
/// folder of `origin`, the experiment file).
pub(super) fn resolve_calibrated(
    raw: Option<RawCalibrated>,
    origin: &str,
) -> Result<Option<CalibratedSpec>, SpecError> {
    let Some(raw) = raw else {
        return Ok(None);
    };
    let invalid = |path: &str, value: String, reason: String| SpecError::Invalid {
        origin: origin.to_string(),
        path: path.to_string(),
        value,
        reason,
    };
    let keys = match raw.file {
        None => serde_json::to_value(&raw.keys)
            .map_err(|e| invalid("calibrated", "(its keys)".into(), e.to_string()))?,
        Some(file) => {
            if let Some(k) = raw.keys.keys().next() {
                return Err(invalid(
                    &format!("calibrated.{k}"),
                    "(set)".into(),
                    "give the values or `file`, not both".into(),
                ));
            }
            let dir = std::path::Path::new(origin)
                .parent()
                .unwrap_or(std::path::Path::new(""));
            let path = dir.join(&file);
            let bad = |reason: String| invalid("calibrated.file", format!("{file:?}"), reason);
            let text = std::fs::read_to_string(&path)
                .map_err(|e| bad(format!("cannot read {}: {e}", path.display())))?;
            let report: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| bad(format!("{} is not JSON: {e}", path.display())))?;
            report.get("calibrated").cloned().ok_or_else(|| {
                bad(format!(
                    "{} has no `calibrated` object (a report of `losloc calibrate -o`)",
                    path.display()
                ))
            })?
        }
    };
    serde_path_to_error::deserialize(keys)
        .map(Some)
        .map_err(|e| {
            let path = match e.path().to_string() {
                p if p == "." => "calibrated".to_string(),
                p => format!("calibrated.{p}"),
            };
            invalid(&path, "(as written)".into(), e.into_inner().to_string())
        })
}

/// Largest `[calibration] poses`.
pub const MAX_CALIBRATION_POSES: u32 = 10_000;

/// `[calibration]`: every trial's machine calibrated from a campaign of its own before its loop
/// runs again believing the calibration (`poses = 0`: off, and the section left out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrationSpec {
    /// Poses of each trial's campaign.
    pub poses: u32,
    /// `"random"` or `"d-optimal"` (`losloc campaign --design`).
    pub design: String,
    /// The groups fitted (`losloc calibrate --fit`; empty: every group).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub fit: Vec<String>,
}

impl Default for CalibrationSpec {
    fn default() -> Self {
        CalibrationSpec {
            poses: 0,
            design: "random".into(),
            fit: Vec::new(),
        }
    }
}

impl CalibrationSpec {
    /// The groups fitted (names checked when the spec was validated; every group when empty).
    pub fn groups(&self) -> Vec<Group> {
        let mut g: Vec<Group> = self.fit.iter().filter_map(|n| Group::parse(n)).collect();
        if g.is_empty() {
            g = Group::ALL.to_vec();
        }
        g.sort();
        g.dedup();
        g
    }

    /// True for the d-optimal design.
    pub fn d_optimal(&self) -> bool {
        self.design == "d-optimal"
    }
}

/// `[calibration]` at `poses = 0` is no study: absent.
pub(super) fn resolve_calibration(raw: Option<CalibrationSpec>) -> Option<CalibrationSpec> {
    raw.filter(|c| c.poses > 0)
}

/// `[calibrated]`'s ranges (those of the as-built keys), its geometry keys of the experiment's
/// kind, its belief buildable; `[calibration]`'s design, groups and pose count.
pub(super) fn validate(c: &Checker, spec: &ExperimentSpec) -> Result<(), SpecError> {
    if let Some(cal) = &spec.calibrated {
        let kind = spec.mechanism.kind();
        super::as_built::validate_machine_keys(c, "calibrated", &cal.machine(), kind)?;
        super::as_built::validate_los_keys(c, "calibrated", &cal.sensing())?;
        let model = spec.mechanism();
        if let Err(e) = cal.values_on(&model).belief(&model) {
            return Err(c.invalid("calibrated", "(its values)".into(), e.to_string()));
        }
    }
    let Some(s) = &spec.calibration else {
        return Ok(());
    };
    c.count(
        "calibration.poses",
        u64::from(s.poses),
        u64::from(MAX_CALIBRATION_POSES),
    )?;
    if !matches!(s.design.as_str(), "random" | "d-optimal") {
        return Err(c.invalid(
            "calibration.design",
            format!("{:?}", s.design),
            "must be \"random\" or \"d-optimal\"",
        ));
    }
    for (i, name) in s.fit.iter().enumerate() {
        if Group::parse(name).is_none() {
            let known: Vec<&str> = Group::ALL.iter().map(|g| g.name()).collect();
            return Err(c.invalid(
                &format!("calibration.fit[{i}]"),
                format!("{name:?}"),
                format!("unknown group (known: {})", known.join(", ")),
            ));
        }
    }
    if !matches!(spec.poses, super::PoseSource::Random(_)) {
        return Err(c.invalid(
            "calibration.poses",
            s.poses.to_string(),
            "a campaign draws its poses in [poses]'s desired box: source = \"random\" only",
        ));
    }
    Ok(())
}
