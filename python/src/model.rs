//! The model pieces a lab needs on hardware: the mechanism (IK, FK), aiming the rays, exact PSD
//! readings, and the estimators (with the Fisher-information covariance for `ml`).

use losloc::estimation::{EstimatorConfig, EstimatorWarm, Method};
use losloc::experiment::spec::{MechanismSpec, PprsSpec, MECHANISM_KINDS};
use losloc::experiment::ExperimentSpec;
use losloc::fisher;
use losloc::hexapod::HexapodGeometry;
use losloc::mechanism::JointsMm;
use losloc::mechanism::Kinematics;
use losloc::sensing::{Readings, Sensing, SensorNoise, Targets};
use losloc::Pose;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{self, value_error};
use crate::EstimationError;

/// A parallel mechanism: `Mechanism(kind="3xPPRS", **geometry)`, the keys of an experiment's
/// `[mechanism]` table, read and checked as the experiment file's are (a `ValueError` with the
/// CLI's message, naming the key path and the value).
///
/// `"3xPPRS"` (the paper's): `link_mm`, `platform_radius_mm`, `base_radius_mm`,
/// `source_distance_mm`, `joint_limit_mm`; joints `s1 s2 s3 u1 u2 u3` (mm).
///
/// `"6-UPS"` (a Gough-Stewart hexapod, docs/mechanisms.md): `base_radius_mm`, `platform_radius_mm`,
/// `base_half_angle_deg`, `platform_half_angle_deg` (the symmetric design), or a user's own
/// `base_joints_mm` and `platform_joints_mm` (six [x, y, z] datasheet points each, (6, 3)
/// array-likes), with `home_height_mm`, `source_distance_mm`, `joint_limit_mm`; joints: the six
/// legs' length changes `l1 .. l6` (mm).
///
/// `joint_names` gives the joints' names in the order of `ik`'s result. A key left out (or `None`) takes its default; a key of the other kind is a
/// `ValueError` naming it. Two mechanisms are equal when their kind and geometry are.
#[pyclass(module = "losloc", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct Mechanism {
    spec: MechanismSpec,
    inner: losloc::mechanisms::Mechanism,
}

/// The value of one geometry key: a number or six datasheet points.
enum Key {
    Number(f64),
    Joints([[f64; 3]; 6]),
}

fn array6<'py>(py: Python<'py>, v: [f64; 6]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v.to_vec())
}

/// Rows of N numbers as an owned `(rows, N)` float64 array.
pub fn array2<'py, const N: usize>(
    py: Python<'py>,
    rows: &[[f64; N]],
) -> Bound<'py, PyArray2<f64>> {
    Array2::from(rows.to_vec()).into_pyarray(py)
}

impl Mechanism {
    fn paper() -> Mechanism {
        let spec = MechanismSpec::Pprs(PprsSpec::default());
        let inner = spec.mechanism();
        Mechanism { spec, inner }
    }

    /// The mechanism of `[mechanism] kind = kind` with the keys of `geometry` (a key set to
    /// `None` takes its default), read and validated as an experiment file is: every error is
    /// the CLI's message, naming `origin` and the key path (`mechanism.base_joints_mm`).
    pub fn from_keys(
        py: Python<'_>,
        kind: &str,
        geometry: Option<&Bound<'_, PyDict>>,
        origin: &str,
    ) -> PyResult<Mechanism> {
        let table = PyDict::new(py);
        table.set_item("kind", kind)?;
        if let Some(g) = geometry {
            for (k, v) in g.iter() {
                table.set_item(k, v)?;
            }
        }
        // The experiment around it: only its mechanism is read. A joint margin of 0 keeps the
        // random poses' `joint_margin_mm < joint_limit_mm` rule from speaking for the stroke.
        let experiment = PyDict::new(py);
        experiment.set_item("name", "mechanism")?;
        experiment.set_item("mechanism", table)?;
        let poses = PyDict::new(py);
        poses.set_item("joint_margin_mm", 0.0)?;
        experiment.set_item("poses", poses)?;
        let spec = convert::experiment_of_dict(&experiment, origin)?.mechanism;
        let inner = spec.mechanism();
        Ok(Mechanism { spec, inner })
    }

    /// The mechanism an argument names: a `Mechanism`, or a kind (its default geometry).
    pub fn of_arg(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Mechanism> {
        if let Ok(m) = obj.cast::<Mechanism>() {
            return Ok(m.get().clone());
        }
        let kind: String = obj.extract().map_err(|_| {
            value_error(format!(
                "{name}: expected a kind ({}) or a Mechanism",
                MECHANISM_KINDS.map(|k| format!("{k:?}")).join(", ")
            ))
        })?;
        if !MECHANISM_KINDS.contains(&kind.as_str()) {
            return Err(value_error(format!(
                "{name}={kind:?}: must be one of {}",
                MECHANISM_KINDS.map(|k| format!("{k:?}")).join(", ")
            )));
        }
        Mechanism::from_keys(obj.py(), &kind, None, name)
    }

    fn of(m: Option<&Bound<'_, Mechanism>>) -> Mechanism {
        m.map_or_else(Mechanism::paper, |m| m.get().clone())
    }

    /// The engine's mechanism.
    pub fn inner(&self) -> &losloc::mechanisms::Mechanism {
        &self.inner
    }

    /// The `[mechanism]` spec it was read from.
    pub fn spec(&self) -> &MechanismSpec {
        &self.spec
    }

    /// Six joint values (mm) of this mechanism from an array-like of shape (6,).
    fn joints(&self, name: &str, obj: &Bound<'_, PyAny>) -> PyResult<JointsMm> {
        let names = self.inner.joint_names().join(", ");
        convert::six(name, obj, &format!("6 joint values {names} (mm)"))
    }

    /// The kind's keys in the order summaries echo them.
    fn keys(&self) -> Vec<(&'static str, Key)> {
        use Key::{Joints, Number};
        match &self.spec {
            MechanismSpec::Pprs(s) => vec![
                ("link_mm", Number(s.link_mm)),
                ("platform_radius_mm", Number(s.platform_radius_mm)),
                ("base_radius_mm", Number(s.base_radius_mm)),
                ("source_distance_mm", Number(s.source_distance_mm)),
                ("joint_limit_mm", Number(s.joint_limit_mm)),
            ],
            MechanismSpec::Hexapod(h) => {
                let mut keys = match h.geometry {
                    HexapodGeometry::Symmetric {
                        base_radius_mm,
                        platform_radius_mm,
                        base_half_angle_deg,
                        platform_half_angle_deg,
                    } => vec![
                        ("base_radius_mm", Number(base_radius_mm)),
                        ("platform_radius_mm", Number(platform_radius_mm)),
                        ("base_half_angle_deg", Number(base_half_angle_deg)),
                        ("platform_half_angle_deg", Number(platform_half_angle_deg)),
                    ],
                    HexapodGeometry::Joints {
                        base_joints_mm,
                        platform_joints_mm,
                    } => vec![
                        ("base_joints_mm", Joints(base_joints_mm)),
                        ("platform_joints_mm", Joints(platform_joints_mm)),
                    ],
                };
                keys.extend([
                    ("home_height_mm", Number(h.home_height_mm)),
                    ("joint_limit_mm", Number(h.joint_limit_mm)),
                    ("source_distance_mm", Number(h.source_distance_mm)),
                ]);
                keys
            }
        }
    }
}

#[pymethods]
impl Mechanism {
    #[new]
    #[pyo3(signature = (kind="3xPPRS", **geometry))]
    fn new(
        py: Python<'_>,
        kind: &str,
        geometry: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Mechanism> {
        Mechanism::from_keys(py, kind, geometry, "Mechanism()")
    }

    /// The kind (`"3xPPRS"` or `"6-UPS"`).
    #[getter]
    fn kind(&self) -> &'static str {
        self.spec.kind()
    }

    /// The joints' names in the order of `ik`'s result: `("s1", "s2", "s3", "u1", "u2", "u3")`
    /// for the 3xPPRS, `("l1", ..., "l6")` (the legs) for the 6-UPS.
    #[getter]
    fn joint_names<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        PyTuple::new(py, self.inner.joint_names())
    }

    /// The geometry as keyword arguments of the constructor: the kind's keys, every default
    /// filled in (numbers; a hexapod's joint lists as (6, 3) arrays), so that
    /// `Mechanism(m.kind, **m.geometry) == m`.
    #[getter]
    fn geometry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (key, value) in self.keys() {
            match value {
                Key::Number(v) => d.set_item(key, v)?,
                Key::Joints(rows) => d.set_item(key, array2(py, &rows))?,
            }
        }
        Ok(d)
    }

    /// The home pose (every joint at 0), an array of shape (6,).
    #[getter]
    fn home_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array6(py, self.inner.home_pose().0)
    }

    /// The joints (mm) of a platform pose, in the order of `joint_names`: `s1 s2 s3 u1 u2 u3`
    /// for the 3xPPRS, the six legs' length changes `l1 .. l6` for the 6-UPS. Limits are not
    /// checked; a pose without inverse kinematics is a `ValueError`.
    fn ik<'py>(
        &self,
        py: Python<'py>,
        pose: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = convert::pose("pose", pose)?;
        let sol = self
            .inner
            .inverse(&Pose(p))
            .map_err(|e| value_error(format!("pose={p:?}: no inverse kinematics: {e}")))?;
        Ok(array6(py, sol.joints))
    }

    /// Whether joints (mm, shape (6,), in the order of `joint_names`) are within the stroke
    /// `+-joint_limit_mm`.
    fn within_limits(&self, joints: &Bound<'_, PyAny>) -> PyResult<bool> {
        let q = self.joints("joints", joints)?;
        Ok(self.inner.check_limits(&q).is_ok())
    }

    /// The platform pose of joints (mm, shape (6,), in the order of `joint_names`), Newton from
    /// `guess` (a pose near it; default home); a `ValueError` when it fails.
    #[pyo3(signature = (joints, guess=None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        joints: &Bound<'py, PyAny>,
        guess: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = convert::finite("joints", self.joints("joints", joints)?)?;
        let mut warm = match guess.filter(|g| !g.is_none()) {
            None => self.inner.cold_start(),
            Some(g) => {
                let p = convert::pose("guess", g)?;
                self.inner
                    .inverse(&Pose(p))
                    .map_err(|e| value_error(format!("guess={p:?}: no inverse kinematics: {e}")))?
                    .warm
            }
        };
        let pose = self
            .inner
            .forward(&q, &mut warm)
            .map(|s| s.pose)
            .map_err(|e| value_error(format!("joints={q:?}: forward kinematics failed: {e}")))?;
        Ok(array6(py, pose.0))
    }

    fn __repr__(&self) -> String {
        let keys = self.keys().into_iter().map(|(key, value)| match value {
            Key::Number(v) => format!("{key}={v:?}"),
            Key::Joints(rows) => format!("{key}={rows:?}"),
        });
        let mut parts = vec![format!("{:?}", self.spec.kind())];
        parts.extend(keys);
        format!("Mechanism({})", parts.join(", "))
    }
}

/// Rays aimed at the targets of the PSD at a desired pose (from `aim`): their directions, their
/// lengths, the targets and the mechanism they were aimed for. `len(a)` is the number of rays.
#[pyclass(module = "losloc", frozen)]
pub struct Aim {
    aim: losloc::sensing::Aim,
    sensing: Sensing,
    mechanism: Mechanism,
    desired: [f64; 6],
}

#[pymethods]
impl Aim {
    /// Unit direction of each ray in the world frame, shape (N, 3).
    #[getter]
    fn directions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows: Vec<[f64; 3]> = self.aim.directions().iter().map(|u| u.0).collect();
        array2(py, &rows)
    }

    /// Distance from the source to each target at the desired pose (mm), shape (N,).
    #[getter]
    fn lengths_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.aim.lengths().to_vec())
    }

    /// The targets (x, z) on the PSD (mm), shape (N, 2).
    #[getter]
    fn targets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        array2(py, self.sensing.targets.as_slice())
    }

    /// The desired pose the rays were aimed at.
    #[getter]
    fn desired_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array6(py, self.desired)
    }

    /// The mechanism the rays were aimed for.
    #[getter]
    fn mechanism(&self) -> Mechanism {
        self.mechanism.clone()
    }

    fn __len__(&self) -> usize {
        self.aim.len()
    }

    fn __repr__(&self) -> String {
        format!(
            "Aim({} rays at desired pose {:?})",
            self.aim.len(),
            self.desired
        )
    }
}

/// Aims one ray at each target for the PSD at `desired_pose` (the paper's aiming step) and
/// returns the `Aim`.
///
/// `desired_pose`: an array-like of 6 numbers (mm, deg). `targets`: `None` (the paper's four,
/// `square:4`), a pattern (`"square:H"`, `"ring:N:R"`, `"list:..."`), or an `(N, 2)` array-like
/// of points (mm, 4 to 64). `mechanism` (any kind) carries the PSD: its mounting on the platform
/// places the targets; it defaults to the paper's `Mechanism("3xPPRS")`.
#[pyfunction]
#[pyo3(signature = (desired_pose, targets=None, *, mechanism=None))]
pub fn aim(
    desired_pose: &Bound<'_, PyAny>,
    targets: Option<&Bound<'_, PyAny>>,
    mechanism: Option<&Bound<'_, Mechanism>>,
) -> PyResult<Aim> {
    let desired = convert::pose("desired_pose", desired_pose)?;
    let targets = convert::targets(targets)?.map_or(Targets::PAPER, |(t, _)| t);
    let mechanism = Mechanism::of(mechanism);
    let sensing = Sensing::with_targets(targets);
    let psd = mechanism.inner.world_from_psd(&Pose(desired).to_isometry());
    Ok(Aim {
        aim: sensing.aim(&psd),
        sensing,
        mechanism,
        desired,
    })
}

/// Exact PSD readings `(x, z)` (mm, an array of shape `(N, 2)`) of `aim`'s rays with the
/// platform at `pose`: what a noise-free PSD reports. A `ValueError` if a ray misses the PSD.
#[pyfunction]
pub fn read<'py>(
    py: Python<'py>,
    aim: &Bound<'py, Aim>,
    pose: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let a = aim.get();
    let p = convert::pose("pose", pose)?;
    let psd = a.mechanism.inner.world_from_psd(&Pose(p).to_isometry());
    let r = a
        .sensing
        .read(&a.aim, &psd)
        .map_err(|m| value_error(format!("pose={p:?}: ray {} misses the PSD", m.ray + 1)))?;
    Ok(array2(py, &r))
}

/// The sensor model of a `noise` dict (the `[sensing]` keys of an experiment).
fn noise_of(noise: Option<&Bound<'_, PyDict>>) -> PyResult<SensorNoise> {
    let mut spec = ExperimentSpec::default_experiment();
    if let Some(d) = noise {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| value_error("noise: keys must be strings"))?;
            let s = &mut spec.sensing;
            let num = |v: &Bound<'_, PyAny>| {
                v.extract::<f64>()
                    .map_err(|_| value_error(format!("noise[{key:?}]: expected a number")))
            };
            match key.as_str() {
                "psd_noise_um" => s.psd_noise_um = num(&v)?,
                "psd_resolution_um" => s.psd_resolution_um = num(&v)?,
                "pointing_noise_urad" => s.pointing_noise_urad = num(&v)?,
                "readings_per_ray" => {
                    s.readings_per_ray = v.extract().map_err(|_| {
                        value_error(format!("noise[{key:?}]: expected an integer in 1..=1000"))
                    })?
                }
                other => {
                    return Err(value_error(format!(
                        "noise: unknown key {other:?}; expected psd_noise_um, psd_resolution_um, pointing_noise_urad, readings_per_ray"
                    )))
                }
            }
        }
    }
    spec.validate_as("noise")
        .map_err(|e| value_error(e.to_string()))?;
    Ok(spec.sensing.noise())
}

/// Estimates the platform pose from PSD readings of `aim`'s rays.
///
/// `readings`: an `(N, 2)` array-like (mm), one reading per ray in `aim`'s order. `method`:
/// `"paper"` (the paper's cosine-law systems and Eq. 9), `"paper-lsq"` (Eq. 9 by least squares
/// over every hit) or `"ml"` (maximum likelihood weighted by the sensor model). `noise`: the
/// sensor model the readings carry, as the `[sensing]` keys of an experiment (`psd_noise_um`,
/// `psd_resolution_um`, `pointing_noise_urad`, `readings_per_ray`); it widens the paper
/// estimator's consistency tests and weights `ml`, which needs one.
///
/// Returns the pose (an array of shape `(6,)`, mm and degrees); for `"ml"` a pair `(pose,
/// covariance)` with the `(6, 6)` Cramér-Rao covariance (inverse Fisher information) at the
/// estimate. Raises `EstimationError` when the estimator finds no pose.
#[pyfunction]
#[pyo3(signature = (readings, aim, method="paper", noise=None))]
pub fn estimate<'py>(
    py: Python<'py>,
    readings: &Bound<'py, PyAny>,
    aim: &Bound<'py, Aim>,
    method: &str,
    noise: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyAny>> {
    let a = aim.get();
    let method = Method::from_name(method).ok_or_else(|| {
        value_error(format!(
            "method={method:?}: expected \"paper\", \"paper-lsq\" or \"ml\""
        ))
    })?;
    let pts = convert::points("readings", readings)?;
    if pts.len() != a.aim.len() {
        return Err(value_error(format!(
            "readings: {} readings for {} rays",
            pts.len(),
            a.aim.len()
        )));
    }
    let readings = Readings::from_slice(&pts).map_err(|e| value_error(format!("readings: {e}")))?;
    let noise = noise_of(noise)?;
    if method == Method::Ml && noise.is_exact() {
        return Err(value_error(
            "method=\"ml\": needs a sensor model (noise with psd_noise_um or pointing_noise_urad > 0)",
        ));
    }
    let cfg = EstimatorConfig {
        noise_mm: if noise.is_exact() {
            0.0
        } else {
            noise.reading_sigma_mm(a.aim.lengths_mm[0])
        },
        ..EstimatorConfig::default()
    };
    let pfp = a.mechanism.inner.platform_from_psd();
    let estimator = losloc::estimation::Estimator {
        method,
        config: cfg,
        noise,
        platform_from_psd: pfp,
    };
    let est = estimator
        .estimate(&a.aim, &readings, &mut EstimatorWarm::default())
        .result
        .map_err(|e| EstimationError::new_err(format!("{}: {e}", method.name())))?;
    let pose = array6(py, est.pose.0).into_any();
    if method != Method::Ml {
        return Ok(pose);
    }
    let bound = fisher::crlb(&a.aim, &noise, &est.pose, &est.world_from_psd).ok_or_else(|| {
        EstimationError::new_err("ml: the Fisher information is singular at the estimate")
    })?;
    let cov = array2(py, &bound.covariance);
    Ok((pose, cov).into_pyobject(py)?.into_any())
}
