//! The criterion of a layout over the problem's poses (see the module's text of `crate::design`):
//! per pose the bound from [`fisher::crlb`], per axis over the loop's tolerance, reduced over the
//! poses in their order.

use rayon::prelude::*;

use super::{AxisBounds, Criterion, LayoutReport};
use crate::experiment::ExperimentSpec;
use crate::fisher::{self, Bound};
use crate::geometry::{Isometry, Pose};
use crate::localization::LoopConfig;
use crate::mechanism::Kinematics;
use crate::sensing::{Sensing, Targets};

/// The cost of a layout for which some pose has no bound (a/e/d).
const PENALTY: f64 = 1e30;

/// The poses, the sensor model and the tolerances a layout is judged on.
#[derive(Clone, Debug)]
pub struct Problem {
    poses: Vec<Pose>,
    psds: Vec<Isometry>,
    sensing: Sensing,
    config: LoopConfig,
    tolerance: [f64; 6],
    criterion: Criterion,
}

/// A layout's criterion and its share within tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Evaluation {
    /// What the search minimizes: the criterion (a/e/d, a penalty of 1e30 when a pose has no bound) or
    /// `-share` plus the tie-break (reach).
    pub cost: f64,
    /// The criterion's value (for reach, the share); `None` when a pose has no bound (a/e/d).
    pub value: Option<f64>,
    /// Share of poses whose bound is within the tolerance on every axis.
    pub share: f64,
}

/// Per pose: the terms every criterion is made of.
#[derive(Clone, Copy, Debug)]
struct Terms {
    trace: f64,
    worst: f64,
    log_det: Option<f64>,
    within: bool,
    /// The worst axis's bound over its tolerance, as `g / (1 + g)`.
    tie: f64,
}

impl Problem {
    /// The problem of `spec`'s sensor model and tolerances over the desired `poses`.
    pub fn new(spec: &ExperimentSpec, poses: Vec<Pose>, criterion: Criterion) -> Problem {
        let localizer = spec.localizer();
        let m = localizer.mechanism;
        let psds = poses
            .iter()
            .map(|p| m.world_from_psd(&p.to_isometry()))
            .collect();
        let c = localizer.config;
        Problem {
            poses,
            psds,
            sensing: localizer.sensing,
            config: c,
            tolerance: std::array::from_fn(|k| {
                if k < 3 {
                    c.tolerance_mm
                } else {
                    c.tolerance_deg
                }
            }),
            criterion,
        }
    }

    /// The desired poses.
    pub fn poses(&self) -> &[Pose] {
        &self.poses
    }

    /// The loop's tolerance per axis (mm, deg).
    pub fn tolerance(&self) -> [f64; 6] {
        self.tolerance
    }

    /// The criterion.
    pub fn criterion(&self) -> Criterion {
        self.criterion
    }

    /// Per pose, the bound of `targets` ([`fisher::crlb`] at the pose, rays aimed there).
    pub fn bounds(&self, targets: &Targets) -> Vec<Option<Bound>> {
        let sensing = Sensing {
            targets: *targets,
            ..self.sensing
        };
        self.poses
            .par_iter()
            .zip(&self.psds)
            .map(|(pose, psd)| fisher::crlb(&sensing.aim(psd), &sensing.noise, pose, psd))
            .collect()
    }

    fn terms(&self, b: &Bound) -> Terms {
        let t = &self.tolerance;
        let scaled: [f64; 6] = std::array::from_fn(|k| b.covariance[k][k] / (t[k] * t[k]));
        let worst = scaled.iter().fold(0.0f64, |a, v| a.max(*v));
        let g = b.std.iter().zip(t).fold(0.0f64, |a, (s, t)| a.max(s / t));
        Terms {
            trace: scaled.iter().sum(),
            worst,
            log_det: log_det_scaled(&b.fisher, t).map(|v| -v),
            within: !self.config.above_tolerance(&b.std).iter().any(|a| *a),
            tie: if g.is_finite() { g / (1.0 + g) } else { 1.0 },
        }
    }

    /// The criterion of `targets`.
    pub fn evaluate(&self, targets: &Targets) -> Evaluation {
        let terms: Vec<Option<Terms>> = self
            .bounds(targets)
            .iter()
            .map(|b| b.as_ref().map(|b| self.terms(b)))
            .collect();
        self.reduce(&terms)
    }

    /// The terms reduced in pose order.
    fn reduce(&self, terms: &[Option<Terms>]) -> Evaluation {
        let n = terms.len().max(1) as f64;
        let within = terms.iter().flatten().filter(|t| t.within).count();
        let share = within as f64 / n;
        let mean = |f: &dyn Fn(&Terms) -> Option<f64>| -> Option<f64> {
            let mut sum = 0.0;
            for t in terms {
                sum += f(t.as_ref()?)?;
            }
            let v = sum / n;
            v.is_finite().then_some(v)
        };
        let value = match self.criterion {
            Criterion::A => mean(&|t| Some(t.trace)),
            Criterion::E => mean(&|t| Some(t.worst)),
            Criterion::D => mean(&|t| t.log_det),
            Criterion::Reach => Some(share),
        };
        let cost = match self.criterion {
            Criterion::Reach => {
                let tie: f64 = terms.iter().map(|t| t.map_or(1.0, |t| t.tie)).sum::<f64>() / n;
                -share + tie / (2.0 * n)
            }
            _ => value.unwrap_or(PENALTY),
        };
        Evaluation { cost, value, share }
    }

    /// The figures of `targets`, and its bound per pose (NaN where none).
    pub fn report(&self, targets: &Targets) -> (LayoutReport, Vec<[f64; 6]>) {
        let bounds = self.bounds(targets);
        let terms: Vec<Option<Terms>> = bounds
            .iter()
            .map(|b| b.as_ref().map(|b| self.terms(b)))
            .collect();
        let eval = self.reduce(&terms);
        let per_pose: Vec<[f64; 6]> = bounds
            .iter()
            .map(|b| b.map_or([f64::NAN; 6], |b| b.std))
            .collect();
        let with: Vec<&[f64; 6]> = bounds.iter().flatten().map(|b| &b.std).collect();
        let count = with.len().max(1) as f64;
        let mut mean = [0.0; 6];
        let mut max = [0.0f64; 6];
        for s in &with {
            for k in 0..6 {
                mean[k] += s[k];
                max[k] = max[k].max(s[k]);
            }
        }
        mean.iter_mut().for_each(|v| *v /= count);
        let report = LayoutReport {
            targets_mm: targets.as_slice().to_vec(),
            criterion: eval.value,
            bound: AxisBounds { mean, max },
            share_within_tolerance: eval.share,
            poses_without_bound: bounds.len() - with.len(),
        };
        (report, per_pose)
    }
}

/// `ln det (T F T)`, `T = diag(t)`, by Cholesky after scaling to unit diagonal; `None` when not
/// positive definite.
fn log_det_scaled(f: &[[f64; 6]; 6], t: &[f64; 6]) -> Option<f64> {
    let mut a = [[0.0; 6]; 6];
    let mut log_det = 0.0;
    let mut d = [0.0; 6];
    for k in 0..6 {
        let v = f[k][k] * t[k] * t[k];
        if !(v > 0.0 && v.is_finite()) {
            return None;
        }
        d[k] = v.sqrt();
        log_det += v.ln();
    }
    for i in 0..6 {
        for j in 0..6 {
            a[i][j] = f[i][j] * t[i] * t[j] / (d[i] * d[j]);
        }
    }
    // In place: the lower triangle becomes L with A = L L^T.
    for j in 0..6 {
        let mut s = a[j][j];
        for k in 0..j {
            s -= a[j][k] * a[j][k];
        }
        if !(s > 0.0) {
            return None;
        }
        let l = s.sqrt();
        a[j][j] = l;
        log_det += 2.0 * l.ln();
        for i in j + 1..6 {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / l;
        }
    }
    Some(log_det)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_det_matches_a_diagonal_and_a_two_by_two_block() {
        let mut f = [[0.0; 6]; 6];
        for k in 0..6 {
            f[k][k] = (k + 1) as f64;
        }
        f[0][1] = 0.5;
        f[1][0] = 0.5;
        let t = [2.0, 1.0, 1.0, 1.0, 1.0, 3.0];
        // det = (1 * 2 - 0.25) * 3 * 4 * 5 * 6 * (2^2 * 3^2)
        let want = (1.75f64 * 360.0 * 36.0).ln();
        let got = log_det_scaled(&f, &t).unwrap();
        assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        f[1][1] = 0.25; // singular block: 1 * 0.25 - 0.25 = 0
        assert!(log_det_scaled(&f, &t).is_none());
    }
}
