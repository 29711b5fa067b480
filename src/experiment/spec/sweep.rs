//! Parameter sweeps: an experiment's `[sweep]` table lists values for some parameters, and the
//! experiment runs once per point of their Cartesian product.
//!
//! Every point keeps the experiment's seed, so trial `i` draws the same pose stream and the same
//! noise stream at every point (common random numbers): differences between points are the
//! parameters' effect, not sampling noise. (A point that changes the start box changes the poses
//! drawn from the same stream; a point that changes eta, sigma, tolerances or targets does not.)

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{ExperimentSpec, PoseSource, RandomPoses, SpecError};
use crate::estimation::Method;

/// `[sweep]`: values to sweep, per parameter (an absent list does not sweep it; an empty list in a
/// file is an error, see `ExperimentSpec::from_toml_str`).
///
/// Fields are in expansion order (the last varies fastest); a parameter not swept is left out of
/// the serialized spec, so sweeps without the newer axes serialize as before they existed.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepSpec {
    /// `estimator.method` names (`"paper"`, `"paper-lsq"`, `"ml"`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub estimator: Vec<String>,
    /// `actuation.eta` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub eta: Vec<f64>,
    /// `actuation.sigma_um` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sigma_um: Vec<f64>,
    /// `loop.tolerance_mm` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tolerance_mm: Vec<f64>,
    /// `loop.tolerance_deg` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tolerance_deg: Vec<f64>,
    /// Half-side `h` of a square of targets `(+-h, +-h)` (mm), replacing `sensing.targets_mm`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub target_half_spacing_mm: Vec<f64>,
    /// `sensing.psd_noise_um` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub psd_noise_um: Vec<f64>,
    /// `sensing.pointing_noise_urad` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pointing_noise_urad: Vec<f64>,
    /// `sensing.readings_per_ray` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub readings_per_ray: Vec<u32>,
    /// `poses.start_half_width_mm` values (random poses only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub start_half_width_mm: Vec<f64>,
    /// `poses.start_half_width_deg` values (random poses only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub start_half_width_deg: Vec<f64>,
    /// `machine.geometry_sigma_um` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub geometry_sigma_um: Vec<f64>,
    /// `machine.joint_offset_sigma_um` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub joint_offset_sigma_um: Vec<f64>,
    /// `actuation.eta_sigma` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub eta_sigma: Vec<f64>,
    /// `actuation.backlash_um` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub backlash_um: Vec<f64>,
    /// `sensing.source_offset_sigma_um` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub source_offset_sigma_um: Vec<f64>,
    /// `sensing.steering_gain_sigma` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub steering_gain_sigma: Vec<f64>,
    /// `sensing.steering_offset_sigma_urad` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub steering_offset_sigma_urad: Vec<f64>,
    /// `sensing.psd_offset_sigma_um` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub psd_offset_sigma_um: Vec<f64>,
    /// `sensing.psd_rotation_sigma_urad` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub psd_rotation_sigma_urad: Vec<f64>,
    /// `sensing.psd_scale_sigma` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub psd_scale_sigma: Vec<f64>,
    /// `sensing.psd_distortion_per_mm2` values (the machine or the LOS system as built).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub psd_distortion_per_mm2: Vec<f64>,
    /// `calibration.poses` values (the calibration study; 0: none at that point).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub calibration_poses: Vec<u32>,
}

/// Largest number of points a sweep may expand to.
pub const MAX_SWEEP_POINTS: usize = 10_000;

/// The value of a swept parameter at one point: a number, or a name (`estimator`). Serialized
/// untagged: a number is a plain JSON number, as before names could be swept.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SweepValue {
    /// A numeric parameter's value.
    Number(f64),
    /// A named choice, e.g. an estimator method.
    Text(String),
}

impl SweepValue {
    /// The number, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            SweepValue::Number(v) => Some(*v),
            SweepValue::Text(_) => None,
        }
    }

    /// The name, if it is one.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            SweepValue::Number(_) => None,
            SweepValue::Text(s) => Some(s),
        }
    }
}

impl From<f64> for SweepValue {
    fn from(v: f64) -> Self {
        SweepValue::Number(v)
    }
}

impl From<&str> for SweepValue {
    fn from(v: &str) -> Self {
        SweepValue::Text(v.to_string())
    }
}

/// A number as Rust displays it (`0.1`, `1`), a name as it is.
impl std::fmt::Display for SweepValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SweepValue::Number(v) => write!(f, "{v}"),
            SweepValue::Text(s) => f.write_str(s),
        }
    }
}

impl PartialEq<f64> for SweepValue {
    fn eq(&self, other: &f64) -> bool {
        self.as_f64() == Some(*other)
    }
}

impl PartialEq<SweepValue> for f64 {
    fn eq(&self, other: &SweepValue) -> bool {
        other == self
    }
}

impl PartialEq<&str> for SweepValue {
    fn eq(&self, other: &&str) -> bool {
        self.as_str() == Some(*other)
    }
}

/// One point of a sweep: the swept values and the experiment to run there.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// Parameter name -> value at this point.
    pub values: BTreeMap<String, SweepValue>,
    /// The experiment at this point (without its `[sweep]`).
    pub spec: ExperimentSpec,
}

/// Sets a parameter at a point; its value is of the axis's kind (the validated sweep's).
type Apply = fn(&mut ExperimentSpec, &SweepValue);

/// Applies a number; a name (never given to a numeric axis) leaves the spec as it is.
fn number(s: &mut ExperimentSpec, v: &SweepValue, set: fn(&mut ExperimentSpec, f64)) {
    if let Some(v) = v.as_f64() {
        set(s, v);
    }
}

/// Sets the estimator named by `v` (names are checked when the sweep is validated).
fn set_estimator(s: &mut ExperimentSpec, v: &SweepValue) {
    if let Some(m) = v.as_str().and_then(Method::from_name) {
        s.estimator.method = m;
    }
}

/// Sets `calibration.poses` (0: no study, the section removed).
fn set_calibration_poses(s: &mut ExperimentSpec, poses: f64) {
    let poses = poses as u32;
    if poses == 0 {
        s.calibration = None;
    } else {
        s.calibration.get_or_insert_with(Default::default).poses = poses;
    }
}

/// Applies `set` to the random pose box (explicit cases have none).
fn random_box(s: &mut ExperimentSpec, set: impl FnOnce(&mut RandomPoses)) {
    if let PoseSource::Random(r) = &mut s.poses {
        set(r);
    }
}

fn numbers(v: &[f64]) -> Vec<SweepValue> {
    v.iter().copied().map(SweepValue::Number).collect()
}

/// One swept parameter: its name, its values, and how a value is set.
struct Axis {
    name: &'static str,
    values: Vec<SweepValue>,
    apply: Apply,
}

impl SweepSpec {
    /// The swept parameters in expansion order (the last varies fastest), with their values:
    /// the model's, then the machine's as built.
    fn axes(&self) -> Vec<Axis> {
        let calibration: (&'static str, Vec<SweepValue>, Apply) = (
            "calibration_poses",
            self.calibration_poses
                .iter()
                .map(|m| SweepValue::Number(f64::from(*m)))
                .collect(),
            // Integral by construction (from a u32); 0 is no study, as without the section.
            |s, v| number(s, v, set_calibration_poses),
        );
        self.model_axes()
            .into_iter()
            .chain(self.as_built_axes())
            .chain([calibration])
            .filter(|(_, v, _)| !v.is_empty())
            .map(|(name, values, apply)| Axis {
                name,
                values,
                apply,
            })
            .collect()
    }

    /// The estimator, the actuation, the loop's tolerance, the sensing and the start box.
    fn model_axes(&self) -> [(&'static str, Vec<SweepValue>, Apply); 11] {
        [
            (
                "estimator",
                self.estimator.iter().map(|m| m.as_str().into()).collect(),
                set_estimator,
            ),
            ("eta", numbers(&self.eta), |s, v| {
                number(s, v, |s, v| s.actuation.eta = super::Eta::One(v))
            }),
            ("sigma_um", numbers(&self.sigma_um), |s, v| {
                number(s, v, |s, v| s.actuation.sigma_um = v)
            }),
            ("tolerance_mm", numbers(&self.tolerance_mm), |s, v| {
                number(s, v, |s, v| s.r#loop.tolerance_mm = v)
            }),
            ("tolerance_deg", numbers(&self.tolerance_deg), |s, v| {
                number(s, v, |s, v| s.r#loop.tolerance_deg = v)
            }),
            (
                "target_half_spacing_mm",
                numbers(&self.target_half_spacing_mm),
                |s, v| {
                    number(s, v, |s, h| {
                        s.sensing.targets_mm = vec![[-h, -h], [h, -h], [h, h], [-h, h]]
                    })
                },
            ),
            ("psd_noise_um", numbers(&self.psd_noise_um), |s, v| {
                number(s, v, |s, v| s.sensing.psd_noise_um = v)
            }),
            (
                "pointing_noise_urad",
                numbers(&self.pointing_noise_urad),
                |s, v| number(s, v, |s, v| s.sensing.pointing_noise_urad = v),
            ),
            (
                "readings_per_ray",
                self.readings_per_ray
                    .iter()
                    .map(|m| SweepValue::Number(f64::from(*m)))
                    .collect(),
                // Integral by construction (from a u32).
                |s, v| number(s, v, |s, m| s.sensing.readings_per_ray = m as u32),
            ),
            (
                "start_half_width_mm",
                numbers(&self.start_half_width_mm),
                |s, v| number(s, v, |s, v| random_box(s, |r| r.start_half_width_mm = v)),
            ),
            (
                "start_half_width_deg",
                numbers(&self.start_half_width_deg),
                |s, v| number(s, v, |s, v| random_box(s, |r| r.start_half_width_deg = v)),
            ),
        ]
    }

    /// The as-built machine's tolerances (`docs/as-built.md`).
    fn as_built_axes(&self) -> [(&'static str, Vec<SweepValue>, Apply); 11] {
        [
            (
                "geometry_sigma_um",
                numbers(&self.geometry_sigma_um),
                |s, v| number(s, v, |s, v| s.machine.geometry_sigma_um = v),
            ),
            (
                "joint_offset_sigma_um",
                numbers(&self.joint_offset_sigma_um),
                |s, v| number(s, v, |s, v| s.machine.joint_offset_sigma_um = v),
            ),
            ("eta_sigma", numbers(&self.eta_sigma), |s, v| {
                number(s, v, |s, v| s.actuation.eta_sigma = v)
            }),
            ("backlash_um", numbers(&self.backlash_um), |s, v| {
                number(s, v, |s, v| s.actuation.backlash_um = v)
            }),
            (
                "source_offset_sigma_um",
                numbers(&self.source_offset_sigma_um),
                |s, v| number(s, v, |s, v| s.sensing.source_offset_sigma_um = v),
            ),
            (
                "steering_gain_sigma",
                numbers(&self.steering_gain_sigma),
                |s, v| number(s, v, |s, v| s.sensing.steering_gain_sigma = v),
            ),
            (
                "steering_offset_sigma_urad",
                numbers(&self.steering_offset_sigma_urad),
                |s, v| number(s, v, |s, v| s.sensing.steering_offset_sigma_urad = v),
            ),
            (
                "psd_offset_sigma_um",
                numbers(&self.psd_offset_sigma_um),
                |s, v| number(s, v, |s, v| s.sensing.psd_offset_sigma_um = v),
            ),
            (
                "psd_rotation_sigma_urad",
                numbers(&self.psd_rotation_sigma_urad),
                |s, v| number(s, v, |s, v| s.sensing.psd_rotation_sigma_urad = v),
            ),
            ("psd_scale_sigma", numbers(&self.psd_scale_sigma), |s, v| {
                number(s, v, |s, v| s.sensing.psd_scale_sigma = v)
            }),
            (
                "psd_distortion_per_mm2",
                numbers(&self.psd_distortion_per_mm2),
                |s, v| number(s, v, |s, v| s.sensing.psd_distortion_per_mm2 = v),
            ),
        ]
    }

    /// Number of points (1 when nothing is swept).
    pub fn len(&self) -> usize {
        self.axes()
            .iter()
            .fold(1usize, |n, a| n.saturating_mul(a.values.len()))
    }

    /// True when nothing is swept.
    pub fn is_empty(&self) -> bool {
        self.axes().is_empty()
    }
}

/// Checks a sweep against its experiment: each listed value must give a valid experiment, start
/// boxes need random poses, and the product stays below [`MAX_SWEEP_POINTS`].
pub fn validate(spec: &ExperimentSpec, sweep: &SweepSpec, origin: &str) -> Result<(), SpecError> {
    let mut base = spec.clone();
    base.sweep = None;
    for Axis {
        name,
        values,
        apply,
    } in sweep.axes()
    {
        if name.starts_with("start_half_width") && !matches!(spec.poses, PoseSource::Random(_)) {
            return Err(SpecError::Invalid {
                origin: origin.to_string(),
                path: format!("sweep.{name}"),
                value: fmt_values(&values),
                reason: "start boxes can only be swept with poses.source = \"random\"".into(),
            });
        }
        for (i, v) in values.iter().enumerate() {
            if let SweepValue::Text(given) = v {
                if Method::from_name(given).is_none() {
                    let expected: Vec<String> =
                        Method::ALL.iter().map(|m| m.name().to_string()).collect();
                    return Err(SpecError::UnknownVariant {
                        origin: origin.to_string(),
                        path: format!("sweep.{name}[{i}]"),
                        value: given.clone(),
                        suggestion: super::closest(given, &expected),
                        expected,
                    });
                }
            }
            let mut point = base.clone();
            apply(&mut point, v);
            point.validate_as(origin).map_err(|e| SpecError::Invalid {
                origin: origin.to_string(),
                path: format!("sweep.{name}[{i}]"),
                value: fmt_value(v),
                reason: match e {
                    SpecError::Invalid { path, reason, .. } => format!("{path} {reason}"),
                    other => other.to_string(),
                },
            })?;
        }
    }
    if sweep.len() > MAX_SWEEP_POINTS {
        return Err(SpecError::Invalid {
            origin: origin.to_string(),
            path: "sweep".into(),
            value: format!("{} points", sweep.len()),
            reason: format!("at most {MAX_SWEEP_POINTS} points"),
        });
    }
    Ok(())
}

/// A value as an error message shows it: a number as Rust displays it, a name quoted.
fn fmt_value(v: &SweepValue) -> String {
    match v {
        SweepValue::Number(x) => format!("{x}"),
        SweepValue::Text(s) => format!("{s:?}"),
    }
}

/// A list of values as an error message shows it: `[1.0, 2.5]`, `["paper", "ml"]`.
fn fmt_values(values: &[SweepValue]) -> String {
    let items: Vec<String> = values
        .iter()
        .map(|v| match v {
            SweepValue::Number(x) => format!("{x:?}"),
            SweepValue::Text(s) => format!("{s:?}"),
        })
        .collect();
    format!("[{}]", items.join(", "))
}

/// The points of the experiment's sweep in expansion order (one point, the experiment itself,
/// when it has none).
pub fn points(spec: &ExperimentSpec) -> Vec<SweepPoint> {
    let mut base = spec.clone();
    base.sweep = None;
    let Some(sweep) = &spec.sweep else {
        return vec![SweepPoint {
            values: BTreeMap::new(),
            spec: base,
        }];
    };
    let mut out = vec![SweepPoint {
        values: BTreeMap::new(),
        spec: base,
    }];
    for Axis {
        name,
        values,
        apply,
    } in sweep.axes()
    {
        let mut next = Vec::with_capacity(out.len() * values.len());
        for p in &out {
            for v in &values {
                let mut q = p.clone();
                q.values.insert(name.to_string(), v.clone());
                apply(&mut q.spec, v);
                next.push(q);
            }
        }
        out = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_sweep(text: &str) -> Result<ExperimentSpec, SpecError> {
        ExperimentSpec::from_toml_str(&format!("name = \"s\"\ntrials = 10\n{text}"), "test.toml")
    }

    #[test]
    fn product_in_order_with_common_seed() {
        let s = with_sweep("[sweep]\neta = [0.01, 0.02]\nsigma_um = [0.0, 0.1, 1.0]\n").unwrap();
        let pts = points(&s);
        assert_eq!(pts.len(), 6);
        assert_eq!(pts[0].values["eta"], 0.01);
        assert_eq!(pts[0].values["sigma_um"], 0.0);
        assert_eq!(pts[1].values["sigma_um"], 0.1);
        assert_eq!(pts[3].values["eta"], 0.02);
        for p in &pts {
            assert_eq!(p.spec.seed, s.seed);
            assert!(p.spec.sweep.is_none());
            assert_eq!(p.spec.actuation.eta.mean(), p.values["eta"]);
            assert_eq!(p.spec.actuation.sigma_um, p.values["sigma_um"]);
        }
    }

    #[test]
    fn no_sweep_is_one_point() {
        let s = with_sweep("").unwrap();
        let pts = points(&s);
        assert_eq!(pts.len(), 1);
        assert!(pts[0].values.is_empty());
        assert_eq!(pts[0].spec, s);
    }

    #[test]
    fn targets_and_boxes_are_applied() {
        let s =
            with_sweep("[sweep]\ntarget_half_spacing_mm = [8.0]\nstart_half_width_deg = [5.0]\n")
                .unwrap();
        let p = &points(&s)[0];
        assert_eq!(p.spec.sensing.targets_mm[2], [8.0, 8.0]);
        let PoseSource::Random(r) = &p.spec.poses else {
            panic!("random")
        };
        assert_eq!(r.start_half_width_deg, 5.0);
    }

    #[test]
    fn bad_values_name_the_sweep_key() {
        let e = with_sweep("[sweep]\nsigma_um = [0.1, -1.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep.sigma_um[1]") && e.contains("-1"), "{e}");
        let e = with_sweep("[sweep]\ntarget_half_spacing_mm = [20.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep.target_half_spacing_mm[0]"), "{e}");
        let e = with_sweep("[sweep]\netta = [0.1]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("etta"), "{e}");
        let cases = "[poses]\nsource = \"cases\"\nrepeats = 1\ncases = [{ start = [0, 300, 0, 0, 0, 0], desired = [9, 306, -10, -5, 7, -2] }]\n";
        let e = ExperimentSpec::from_toml_str(
            &format!("name = \"s\"\n{cases}[sweep]\nstart_half_width_mm = [1.0]\n"),
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("sweep.start_half_width_mm"), "{e}");
    }

    #[test]
    fn sensor_and_estimator_axes_are_applied_in_order() {
        let s = with_sweep(
            "[sweep]\nestimator = [\"paper\", \"ml\"]\npsd_noise_um = [0.0, 0.1]\n\
             pointing_noise_urad = [2.0]\nreadings_per_ray = [1, 4]\n",
        )
        .unwrap();
        let pts = points(&s);
        assert_eq!(pts.len(), 8);
        // The estimator varies slowest, readings_per_ray fastest.
        assert_eq!(pts[0].values["estimator"], "paper");
        assert_eq!(pts[4].values["estimator"], "ml");
        assert_eq!(pts[1].values["readings_per_ray"], 4.0);
        assert_eq!(pts[2].values["psd_noise_um"], 0.1);
        for p in &pts {
            let sensing = &p.spec.sensing;
            assert_eq!(p.values["psd_noise_um"], sensing.psd_noise_um);
            assert_eq!(p.values["pointing_noise_urad"], sensing.pointing_noise_urad);
            assert_eq!(
                p.values["readings_per_ray"],
                f64::from(sensing.readings_per_ray)
            );
            let method = p.spec.estimator.method;
            assert_eq!(p.values["estimator"], method.name());
            assert_eq!(p.spec.localizer().method, method);
        }
        assert_eq!(pts[7].spec.localizer().sensing.noise.readings_per_ray, 4);
        assert_eq!(pts[7].spec.localizer().sensing.noise.psd_sigma_mm, 1e-4);
    }

    #[test]
    fn point_values_serialize_as_plain_numbers_and_names() {
        let s = with_sweep("[sweep]\nestimator = [\"ml\"]\neta = [0.01]\nreadings_per_ray = [4]\n")
            .unwrap();
        let p = &points(&s)[0];
        let json = serde_json::to_string(&p.values).unwrap();
        assert_eq!(
            json,
            r#"{"estimator":"ml","eta":0.01,"readings_per_ray":4.0}"#
        );
        let back: BTreeMap<String, SweepValue> = serde_json::from_str(&json).unwrap();
        assert_eq!(back, p.values);
        // The sweep itself: new axes only when swept (older sweeps serialize as before).
        let old = with_sweep("[sweep]\neta = [0.01]\n").unwrap();
        assert_eq!(
            serde_json::to_string(&old.sweep).unwrap(),
            r#"{"eta":[0.01]}"#
        );
        let v = serde_json::to_value(&s.sweep).unwrap();
        assert_eq!(v["estimator"], serde_json::json!(["ml"]));
        assert_eq!(v["readings_per_ray"], serde_json::json!([4]));
    }

    #[test]
    fn bad_sensor_and_estimator_values_name_the_sweep_key() {
        let e = with_sweep("[sweep]\nestimator = [\"paper\", \"mll\"]\n").unwrap_err();
        assert!(matches!(e, SpecError::UnknownVariant { .. }), "{e:?}");
        let e = e.to_string();
        assert!(
            e.contains("sweep.estimator[1] = \"mll\"") && e.contains("did you mean \"ml\"?"),
            "{e}"
        );
        let e = with_sweep("[sweep]\npsd_noise_um = [0.1, -1.0]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sweep.psd_noise_um[1] = -1")
                && e.contains("sensing.psd_noise_um must be >= 0"),
            "{e}"
        );
        let e = with_sweep("[sweep]\npointing_noise_urad = [-2.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep.pointing_noise_urad[0] = -2"), "{e}");
        let e = with_sweep("[sweep]\nreadings_per_ray = [1, 0]\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sweep.readings_per_ray[1] = 0") && e.contains("must be >= 1"),
            "{e}"
        );
        let e = with_sweep("[sweep]\nreadings_per_ray = [2.5]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep.readings_per_ray[0]"), "{e}");
        let e = with_sweep("[sweep]\nestimators = [\"ml\"]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("did you mean 'estimator'?"), "{e}");
    }
}
