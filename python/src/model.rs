//! The model pieces a lab needs on hardware: the mechanism (IK, FK), aiming the rays, exact PSD
//! readings, and the estimators (with the Fisher-information covariance for `ml`).

use losloc::estimation::{EstimatorConfig, EstimatorWarm, Method};
use losloc::experiment::spec::{MechanismSpec, PprsSpec};
use losloc::experiment::ExperimentSpec;
use losloc::fisher;
use losloc::sensing::{Readings, Sensing, SensorNoise, Targets};
use losloc::Pose;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{self, value_error};
use crate::EstimationError;

/// The mechanism kinds this build knows.
pub const KINDS: [&str; 1] = ["3xPPRS"];

/// `Ok` for a known mechanism kind, else a `ValueError` naming it.
pub fn check_kind(kind: &str) -> PyResult<()> {
    if KINDS.contains(&kind) {
        Ok(())
    } else {
        Err(value_error(format!(
            "mechanism kind {kind:?}: unknown; known kinds: {}",
            KINDS.map(|k| format!("{k:?}")).join(", ")
        )))
    }
}

/// A mechanism of a kind and geometry (mm).
#[pyclass(module = "losloc", frozen)]
#[derive(Clone)]
pub struct Mechanism {
    kind: String,
    spec: PprsSpec,
    inner: losloc::mechanism::Mechanism,
}

fn array6<'py>(py: Python<'py>, v: [f64; 6]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v.to_vec())
}

impl Mechanism {
    fn paper() -> Mechanism {
        let spec = PprsSpec::default();
        let inner = ExperimentSpec::default_experiment().mechanism();
        Mechanism {
            kind: KINDS[0].into(),
            spec,
            inner,
        }
    }

    fn of(m: Option<&Bound<'_, Mechanism>>) -> Mechanism {
        m.map_or_else(Mechanism::paper, |m| m.get().clone())
    }
}

#[pymethods]
impl Mechanism {
    #[new]
    #[pyo3(signature = (kind="3xPPRS", *, link_mm=None, platform_radius_mm=None, base_radius_mm=None,
        source_distance_mm=None, joint_limit_mm=None))]
    fn new(
        kind: &str,
        link_mm: Option<f64>,
        platform_radius_mm: Option<f64>,
        base_radius_mm: Option<f64>,
        source_distance_mm: Option<f64>,
        joint_limit_mm: Option<f64>,
    ) -> PyResult<Mechanism> {
        check_kind(kind)?;
        let mut e = ExperimentSpec::default_experiment();
        let mut spec = PprsSpec::default();
        let m = &mut spec;
        let set = |slot: &mut f64, v: Option<f64>| *slot = v.unwrap_or(*slot);
        set(&mut m.link_mm, link_mm);
        set(&mut m.platform_radius_mm, platform_radius_mm);
        set(&mut m.base_radius_mm, base_radius_mm);
        set(&mut m.source_distance_mm, source_distance_mm);
        set(&mut m.joint_limit_mm, joint_limit_mm);
        e.mechanism = MechanismSpec::Pprs(spec.clone());
        e.validate_as("Mechanism()")
            .map_err(|err| value_error(err.to_string()))?;
        Ok(Mechanism {
            kind: kind.into(),
            spec,
            inner: e.mechanism(),
        })
    }

    /// The kind (`"3xPPRS"`).
    #[getter]
    fn kind(&self) -> &str {
        &self.kind
    }

    /// The geometry (mm) as keyword arguments of the constructor.
    #[getter]
    fn geometry<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let s = &self.spec;
        d.set_item("link_mm", s.link_mm)?;
        d.set_item("platform_radius_mm", s.platform_radius_mm)?;
        d.set_item("base_radius_mm", s.base_radius_mm)?;
        d.set_item("source_distance_mm", s.source_distance_mm)?;
        d.set_item("joint_limit_mm", s.joint_limit_mm)?;
        Ok(d)
    }

    /// The home pose (`q = 0`).
    #[getter]
    fn home_pose<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array6(py, self.inner.home_pose().0)
    }

    /// Joints s1 s2 s3 u1 u2 u3 (mm) of a platform pose; limits are not checked.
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

    /// Whether joints (mm) are within the stroke `+-joint_limit_mm`.
    fn within_limits(&self, joints: &Bound<'_, PyAny>) -> PyResult<bool> {
        let q = convert::pose("joints", joints)?;
        Ok(self.inner.check_limits(&q).is_ok())
    }

    /// The platform pose of joints (mm), Newton from `guess` (a pose near it; default home).
    #[pyo3(signature = (joints, guess=None))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        joints: &Bound<'py, PyAny>,
        guess: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = convert::pose("joints", joints)?;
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
        let s = &self.spec;
        format!(
            "Mechanism({:?}, link_mm={}, platform_radius_mm={}, base_radius_mm={}, source_distance_mm={}, joint_limit_mm={})",
            self.kind, s.link_mm, s.platform_radius_mm, s.base_radius_mm, s.source_distance_mm, s.joint_limit_mm
        )
    }
}

/// Rays aimed at the targets of the PSD at a desired pose.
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
    fn directions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.aim.directions().iter().map(|u| u.0.to_vec()).collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Distance from the source to each target at the desired pose (mm), shape (N,).
    #[getter]
    fn lengths_mm<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.aim.lengths().to_vec())
    }

    /// The targets (x, z) on the PSD (mm), shape (N, 2).
    #[getter]
    fn targets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .sensing
            .targets
            .as_slice()
            .iter()
            .map(|t| t.to_vec())
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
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

/// Aims a ray at each target for the PSD at `desired_pose`.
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

/// Exact PSD readings (x, z in mm, shape (N, 2)) of `aim`'s rays with the platform at `pose`.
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
    let rows: Vec<Vec<f64>> = r.iter().map(|v| v.to_vec()).collect();
    Ok(PyArray2::from_vec2(py, &rows)?)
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

/// The pose (and for `ml` its covariance) from readings of `aim`'s rays.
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
    let rows: Vec<Vec<f64>> = bound.covariance.iter().map(|r| r.to_vec()).collect();
    let cov = PyArray2::from_vec2(py, &rows)?;
    Ok((pose, cov).into_pyobject(py)?.into_any())
}
