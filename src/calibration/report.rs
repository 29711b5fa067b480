//! What a calibration reports (`calibration.json`): the fit, the rank and the unidentifiable
//! directions by name, per parameter its value and standard error, the strong correlations, the
//! residual chi-square and, with held-out poses, their prediction error.

use serde::Serialize;

use super::fit::{FitResult, Split, RANK_RTOL};
use super::model::{PoseRays, Problem};
use super::params::{with_values, Parameter};
use super::{chi2, sections, Group, Options, DEFAULT_SIGMA_MM};
use crate::as_built::MachineValues;
use crate::mechanism::Kinematics;

/// A parameter is identified alone when the unidentifiable directions hold less than this of
/// its unit vector's squared norm (scaled coordinates).
pub const IDENTIFIED_TOL: f64 = 1e-6;

/// Correlations above this (in absolute value) are reported.
pub const CORRELATION_REPORTED: f64 = 0.9;

/// Weights below this (in absolute value) are left out of a direction's list.
pub const WEIGHT_LISTED: f64 = 0.01;

/// One parameter's weight in a direction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Weight {
    /// The parameter.
    pub parameter: String,
    /// Its component in the direction (scaled coordinates: each parameter's change times its
    /// column scale; the direction has unit norm).
    pub weight: f64,
}

/// A direction of parameter space that the readings do not determine.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Direction {
    /// Its singular value over the largest.
    pub relative_singular_value: f64,
    /// The parameters it moves, largest weight first (those of at least 0.01 in absolute value).
    pub weights: Vec<Weight>,
}

/// One parameter at the solution (in the experiment file's units).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FittedParameter {
    /// Its key: `machine.joint_offset_um[0]`.
    pub name: String,
    /// Its group.
    pub group: &'static str,
    /// The key's unit.
    pub unit: &'static str,
    /// The start (the experiment's value).
    pub start: f64,
    /// The value at the solution. For a parameter that is not identified alone, the value the
    /// fit moved it to along the identifiable combinations (one representative of many).
    pub value: f64,
    /// True when the readings determine it alone (no unidentifiable direction moves it).
    pub identified: bool,
    /// Its standard error (null when it is not identified alone).
    pub std_error: Option<f64>,
    /// The prior's standard deviation (the experiment's tolerance), where one applies.
    pub prior_sigma: Option<f64>,
}

/// Two parameters whose estimates are strongly correlated.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Correlation {
    /// The first.
    pub a: String,
    /// The second.
    pub b: String,
    /// The correlation coefficient.
    pub rho: f64,
}

/// The prediction error of the held-out poses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Holdout {
    /// Poses held out.
    pub poses: usize,
    /// RMS of predicted minus read coordinates at the start values (mm).
    pub rms_before_mm: f64,
    /// At the fitted values (mm).
    pub rms_after_mm: f64,
}

/// A calibration's report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Calibration {
    /// The groups fitted.
    pub groups: Vec<&'static str>,
    /// Poses in the fit.
    pub poses: usize,
    /// Reading coordinates in the fit (two per ray).
    pub readings: usize,
    /// Where the readings' sigma came from.
    pub sigma: String,
    /// LM iterations.
    pub iterations: usize,
    /// Why the fit stopped.
    pub termination: &'static str,
    /// The cost (whitened squares, prior included) at the start and at the solution.
    pub cost: [f64; 2],
    /// Fitted parameters.
    pub parameter_count: usize,
    /// The rank of the column-scaled data Jacobian at the solution.
    pub rank: usize,
    /// The rank at the start values.
    pub rank_at_start: usize,
    /// The rank threshold: singular values below this times the largest do not count.
    pub rank_threshold: f64,
    /// The singular values of the column-scaled data Jacobian over the largest, largest first.
    pub relative_singular_values: Vec<f64>,
    /// The directions the readings do not determine (held at their start values).
    pub unidentifiable: Vec<Direction>,
    /// Every fitted parameter.
    pub parameters: Vec<FittedParameter>,
    /// Correlations of identified parameters above 0.9 in absolute value.
    pub correlations: Vec<Correlation>,
    /// The data's whitened sum of squares at the solution.
    pub chi_square: f64,
    /// Its degrees of freedom: readings minus rank.
    pub dof: usize,
    /// `P(chi^2(dof) > chi_square)`.
    pub p_value: f64,
    /// RMS of the whitened residuals (1 when the readings' sigma is right).
    pub rms_whitened: f64,
    /// The held-out poses' prediction error.
    pub holdout: Option<Holdout>,
    /// The fitted groups' values in the keys of an experiment's `[calibrated]` section (those of
    /// `[machine]` and `[sensing]`): what `[calibrated] file = "THIS.json"` reads.
    pub calibrated: serde_json::Map<String, serde_json::Value>,
    /// The fitted machine's values (for `--toml`).
    #[serde(skip)]
    pub values: MachineValues,
    /// The fitted parameters' definitions.
    #[serde(skip)]
    pub params: Vec<Parameter>,
    /// Their values at the solution (library units).
    #[serde(skip)]
    pub theta: Vec<f64>,
    /// The split of parameter space at the solution.
    #[serde(skip)]
    pub split: Split,
}

fn directions(params: &[Parameter], s: &Split) -> Vec<Direction> {
    let top = s.singular_values.first().copied().unwrap_or(0.0);
    (s.rank..s.params())
        .map(|k| {
            let v = s.vector(k);
            // The sign that makes the largest weight positive (an SVD's sign is arbitrary).
            let big = v
                .iter()
                .fold(0.0f64, |m, x| if x.abs() > m.abs() { *x } else { m });
            let sign = if big < 0.0 { -1.0 } else { 1.0 };
            let mut weights: Vec<Weight> = params
                .iter()
                .zip(v)
                .filter(|(_, w)| w.abs() >= WEIGHT_LISTED)
                .map(|(p, w)| Weight {
                    parameter: p.name.clone(),
                    weight: sign * w,
                })
                .collect();
            weights.sort_by(|a, b| b.weight.abs().total_cmp(&a.weight.abs()));
            Direction {
                relative_singular_value: if top > 0.0 {
                    s.singular_values[k] / top
                } else {
                    0.0
                },
                weights,
            }
        })
        .collect()
}

/// Per parameter, whether it is identified alone.
pub fn identified(s: &Split) -> Vec<bool> {
    (0..s.params())
        .map(|j| s.null_vectors().map(|v| v[j] * v[j]).sum::<f64>() <= IDENTIFIED_TOL)
        .collect()
}

fn parameters(params: &[Parameter], theta0: &[f64], r: &FitResult) -> Vec<FittedParameter> {
    let p = params.len();
    let ok = identified(&r.split);
    params
        .iter()
        .enumerate()
        .map(|(j, q)| {
            let u = q.per_library_unit;
            FittedParameter {
                name: q.name.clone(),
                group: q.group.name(),
                unit: q.unit,
                start: theta0[j] * u,
                value: r.theta[j] * u,
                identified: ok[j],
                std_error: ok[j].then(|| r.covariance[j * p + j].max(0.0).sqrt() * u),
                prior_sigma: q.prior_sigma.map(|s| s * u),
            }
        })
        .collect()
}

fn correlations(params: &[Parameter], r: &FitResult) -> Vec<Correlation> {
    let p = params.len();
    let ok = identified(&r.split);
    let c = &r.covariance;
    let mut out = Vec::new();
    for i in (0..p).filter(|&i| ok[i]) {
        for j in (i + 1..p).filter(|&j| ok[j]) {
            let d = (c[i * p + i] * c[j * p + j]).sqrt();
            let rho = if d > 0.0 { c[i * p + j] / d } else { 0.0 };
            if rho.abs() > CORRELATION_REPORTED {
                out.push(Correlation {
                    a: params[i].name.clone(),
                    b: params[j].name.clone(),
                    rho,
                });
            }
        }
    }
    out
}

fn sigma_source(opts: &Options) -> String {
    match opts.sensor_sigma_mm {
        Some(s) => format!("the sensor model's {s:e} mm, where the file gives no sigma_mm"),
        None => format!(
            "{DEFAULT_SIGMA_MM:e} mm (1 um: no sensor model), where the file gives no sigma_mm"
        ),
    }
}

impl Calibration {
    /// The report of the fit `r` of `problem` from `theta0`.
    pub fn new<M: Kinematics>(
        problem: &Problem<'_, M>,
        theta0: &[f64],
        r: &FitResult,
        holdout: Option<Holdout>,
        opts: &Options,
    ) -> Calibration {
        let s = &r.split;
        let top = s.singular_values.first().copied().unwrap_or(0.0);
        let chi_square: f64 = r.residuals.iter().map(|v| v * v).sum();
        let n = r.residuals.len();
        let dof = n.saturating_sub(s.rank);
        Calibration {
            groups: opts.groups.iter().map(|g| g.name()).collect(),
            poses: problem.poses.len(),
            readings: n,
            sigma: sigma_source(opts),
            iterations: r.iterations,
            termination: r.termination.name(),
            cost: r.cost,
            parameter_count: s.params(),
            rank: s.rank,
            rank_at_start: r.rank_at_start,
            rank_threshold: RANK_RTOL,
            relative_singular_values: s
                .singular_values
                .iter()
                .map(|v| if top > 0.0 { v / top } else { 0.0 })
                .collect(),
            unidentifiable: directions(problem.params, s),
            parameters: parameters(problem.params, theta0, r),
            correlations: correlations(problem.params, r),
            chi_square,
            dof,
            p_value: chi2::survival(dof, chi_square),
            rms_whitened: (chi_square / n.max(1) as f64).sqrt(),
            holdout,
            calibrated: {
                let v = with_values(problem.params, &problem.base, &r.theta);
                let mut keys = super::sections::machine(&v, &opts.groups);
                keys.extend(super::sections::sensing(&v, &opts.groups));
                keys
            },
            values: with_values(problem.params, &problem.base, &r.theta),
            params: problem.params.to_vec(),
            theta: r.theta.clone(),
            split: r.split.clone(),
        }
    }

    /// The report as pretty JSON with a trailing newline.
    ///
    /// # Errors
    /// When it does not serialize (a broken invariant).
    pub fn to_json(&self) -> serde_json::Result<String> {
        let mut s = serde_json::to_string_pretty(self)?;
        s.push('\n');
        Ok(s)
    }

    /// The fitted groups' values as an experiment fragment (`[machine]`, `[sensing]`:
    /// `losloc calibrate --toml`), after comments naming the engine, the readings (`readings`,
    /// as the caller names them), the rank and the parameters not identified alone.
    pub fn toml(&self, readings: &str) -> String {
        let groups: Vec<Group> = self.groups.iter().filter_map(|g| Group::parse(g)).collect();
        let mut comments = vec![format!(
            "losloc {} calibrate {readings}: rank {} of {} parameters",
            env!("CARGO_PKG_VERSION"),
            self.rank,
            self.parameter_count
        )];
        let held: Vec<&str> = self
            .parameters
            .iter()
            .filter(|p| !p.identified)
            .map(|p| p.name.as_str())
            .collect();
        if !held.is_empty() {
            comments.push(format!(
                "not identified alone (one representative of their unidentifiable directions, \
                 held at the start values there; see the report): {}",
                held.join(", ")
            ));
        }
        sections::toml_fragment(&self.values, &groups, &comments)
    }
}

/// RMS (mm) of predicted minus read coordinates of `poses` at `theta`; NaN when the model cannot
/// predict them.
fn rms_mm<M: Kinematics>(problem: &Problem<'_, M>, poses: &[PoseRays], theta: &[f64]) -> f64 {
    let p = Problem { poses, ..*problem };
    let Ok(r) = p.residuals(theta) else {
        return f64::NAN;
    };
    let sig = poses
        .iter()
        .flat_map(|q| q.rays.iter().flat_map(|y| [y.sigma_mm; 2]));
    let sum: f64 = r.iter().zip(sig).map(|(v, s)| (v * s) * (v * s)).sum();
    (sum / r.len().max(1) as f64).sqrt()
}

/// The prediction error of the held-out `poses` before and after the fit.
pub fn holdout<M: Kinematics>(
    problem: &Problem<'_, M>,
    poses: &[PoseRays],
    theta0: &[f64],
    r: &FitResult,
) -> Holdout {
    Holdout {
        poses: poses.len(),
        rms_before_mm: rms_mm(problem, poses, theta0),
        rms_after_mm: rms_mm(problem, poses, &r.theta),
    }
}
