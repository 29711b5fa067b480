//! The fit: Levenberg-Marquardt on the identifiable directions only, then what the solution says.
//!
//! The whitened residuals `r(theta) = (predicted - read) / sigma`, with the prior's rows
//! `(theta_j - start_j) / sigma_j` where the experiment sets a tolerance. Identifiability comes
//! from the data alone: the Jacobian of the data's rows, its columns scaled to unit norm
//! (`J D^-1`, so that units do not matter), has rank `r` = the number of singular values above
//! [`RANK_RTOL`] times the largest. Its right singular vectors split parameter space into the
//! `r` identifiable combinations and the directions that change no reading to first order. The
//! fit moves only along the first: `theta = start + D^-1 V_r z`, so every unidentifiable
//! direction stays at its start value. LM on `z`: `(Jz^T Jz + lambda diag(Jz^T Jz)) dz = -Jz^T r`
//! (Marquardt 1963), with the damping schedule and the stop reasons the `ml` estimator's fit uses
//! too (`crate::linalg::lm`: [`Damping`], [`Termination`]), and one more: the step taken where
//! the Gauss-Newton decrement `g^T A^-1 g` (`A = Jz^T Jz`, `g = Jz^T r`) is at most
//! `DECREMENT_TOL` is the last. The covariance of the identified
//! values is `D^-1 V_r (Jz^T Jz)^-1 V_r^T D^-1` (the Gauss-Newton approximation; Jz with the
//! prior's rows).

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Side};

use crate::linalg::lm::Damping;
pub use crate::linalg::lm::Termination;

use super::model::{PredictionError, Problem};
use crate::mechanism::Kinematics;

/// Rank threshold: a singular value of the column-scaled data Jacobian below this times the
/// largest is a direction the readings do not determine. The closed-form Jacobian is exact to
/// the FK's rounding (1e-12 mm at one FK per pose), so an exact degeneracy shows at the
/// rounding level (1e-15 or an exact zero; the central differences showed it at about 1e-11); a
/// combination this weakly determined would need readings 1e6 times more precise than their
/// sigma to be known to one sigma.
pub const RANK_RTOL: f64 = 1e-6;

/// Most LM iterations (per split).
pub const MAX_ITERATIONS: usize = 100;

/// Most times a fit goes on with the directions of its solution.
pub const MAX_RESPLITS: usize = 3;

/// Stop when every whitened residual is below this (the rounding level of the FK).
const RESIDUAL_FLOOR: f64 = 1e-9;

/// Stop when a step's norm in the scaled coordinates is below this times (1 + the norm of the
/// distance travelled).
const STEP_RTOL: f64 = 1e-12;

/// Stop when an accepted step lowers the cost by at most this share of it.
const COST_RTOL: f64 = 1e-14;

/// Stop after a step taken where the full Gauss-Newton step would lower the cost (a chi-square)
/// by at most this: the values are then within `1e-5` of their standard errors of the minimum
/// of the linearized cost, and the step taken brings them nearer. Above the rounding of the FK
/// (1e-12 mm) in the readings' sigma down to 1 nm, whose noise the fit would otherwise follow
/// with steps that lower the cost by rounding only, each at the price of a Jacobian.
const DECREMENT_TOL: f64 = 1e-10;

/// The split of parameter space at some values.
#[derive(Clone, Debug, PartialEq)]
pub struct Split {
    /// The column scales `D_j` (norm of each data column; 1 for a column of zeros).
    pub scales: Vec<f64>,
    /// The singular values of `J D^-1`, largest first.
    pub singular_values: Vec<f64>,
    /// The rank.
    pub rank: usize,
    /// The right singular vectors, column-major `p x p` (the first `rank` identifiable).
    pub v: Vec<f64>,
}

impl Split {
    /// Parameter count.
    pub fn params(&self) -> usize {
        self.scales.len()
    }

    /// Column `k` of V.
    pub fn vector(&self, k: usize) -> &[f64] {
        let p = self.params();
        &self.v[k * p..(k + 1) * p]
    }

    /// The unidentifiable directions (scaled coordinates, unit norm).
    pub fn null_vectors(&self) -> impl Iterator<Item = &[f64]> {
        (self.rank..self.params()).map(|k| self.vector(k))
    }

    /// The part of the scaled change `D dtheta` along the identifiable combinations: `V_r^T D
    /// dtheta`.
    pub fn identified_part(&self, dtheta: &[f64]) -> Vec<f64> {
        (0..self.rank)
            .map(|k| {
                let v = self.vector(k);
                (0..self.params())
                    .map(|j| v[j] * self.scales[j] * dtheta[j])
                    .sum()
            })
            .collect()
    }
}

/// The split of the data Jacobian `jac` (column-major, `n` rows); `None` when the SVD fails.
pub fn split(jac: &[f64], n: usize) -> Option<Split> {
    let p = jac.len() / n.max(1);
    let scales: Vec<f64> = (0..p)
        .map(|j| {
            let s = jac[j * n..(j + 1) * n]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt();
            if s > 0.0 && s.is_finite() {
                s
            } else {
                1.0
            }
        })
        .collect();
    // SVD of the scaled matrix, padded to square when wide (rank never above the rows).
    let rows = n.max(p);
    let a = Mat::from_fn(rows, p, |i, j| {
        if i < n {
            jac[j * n + i] / scales[j]
        } else {
            0.0
        }
    });
    let svd = a.thin_svd().ok()?;
    let s: Vec<f64> = (0..p).map(|k| svd.S().column_vector()[k]).collect();
    let top = s.first().copied().unwrap_or(0.0);
    let rank = s.iter().filter(|&&x| x > RANK_RTOL * top).count();
    let vm = svd.V();
    let v = (0..p)
        .flat_map(|k| (0..p).map(move |j| vm[(j, k)]))
        .collect();
    Some(Split {
        scales,
        singular_values: s,
        rank,
        v,
    })
}

/// A fit's result.
#[derive(Clone, Debug, PartialEq)]
pub struct FitResult {
    /// The fitted values (library units).
    pub theta: Vec<f64>,
    /// The whitened data residuals there.
    pub residuals: Vec<f64>,
    /// The split at the solution.
    pub split: Split,
    /// The rank at the start, when it differs from the solution's.
    pub rank_at_start: usize,
    /// The covariance of the values (row-major `p x p`, library units).
    pub covariance: Vec<f64>,
    /// The cost (data and prior) at the start and at the solution.
    pub cost: [f64; 2],
    /// Iterations.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: Termination,
}

/// Why a fit could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FitError {
    /// The model cannot predict the readings (its Jacobian at the start or at an accepted step).
    #[error("{0}")]
    Prediction(#[from] PredictionError),
    /// The singular value decomposition failed (a Jacobian that is not finite).
    #[error("the singular value decomposition of the Jacobian failed (not finite?)")]
    Svd,
}

/// The cost and the whole residual vector (data, then prior rows) at `theta`.
struct Point {
    theta: Vec<f64>,
    data: Vec<f64>,
    cost: f64,
}

impl<M: Kinematics> Problem<'_, M> {
    fn prior_rows(&self, theta: &[f64], start: &[f64]) -> impl Iterator<Item = f64> + '_ {
        let rows: Vec<f64> = self
            .params
            .iter()
            .zip(theta.iter().zip(start))
            .filter_map(|(p, (t, s))| p.prior_sigma.map(|sd| (t - s) / sd))
            .collect();
        rows.into_iter()
    }

    fn point(&self, theta: Vec<f64>, start: &[f64]) -> Result<Point, PredictionError> {
        let data = self.residuals(&theta)?;
        let cost = data.iter().map(|r| r * r).sum::<f64>()
            + self.prior_rows(&theta, start).map(|r| r * r).sum::<f64>();
        Ok(Point { theta, data, cost })
    }

    /// The reduced system of the Jacobian `jac` at `at`: `Jz = [J; P] B` (`B = D^-1 V_r`, the
    /// prior's rows `P`), `A = Jz^T Jz` and `g = Jz^T [r; prior]`.
    fn reduced(&self, jac: &[f64], at: &Point, start: &[f64], s: &Split) -> Reduced {
        let n = at.data.len();
        let p = s.params();
        let prior: Vec<(usize, f64)> = self
            .params
            .iter()
            .enumerate()
            .filter_map(|(j, q)| q.prior_sigma.map(|sd| (j, sd)))
            .collect();
        let b = Mat::from_fn(p, s.rank, |j, k| s.vector(k)[j] / s.scales[j]);
        let data = MatRef::from_column_major_slice(jac, n, p) * &b;
        let jz = Mat::from_fn(n + prior.len(), s.rank, |i, k| {
            if i < n {
                data[(i, k)]
            } else {
                let (j, sd) = prior[i - n];
                b[(j, k)] / sd
            }
        });
        let prior_r: Vec<f64> = self.prior_rows(&at.theta, start).collect();
        let r = Mat::from_fn(n + prior.len(), 1, |i, _| {
            if i < n {
                at.data[i]
            } else {
                prior_r[i - n]
            }
        });
        let a = jz.transpose() * &jz;
        let g = jz.transpose() * &r;
        Reduced {
            decrement: decrement(&a, &g),
            jz,
            a,
            g,
        }
    }

    /// The LM fit from `start` (the prior's mean too). When the rank at the solution differs
    /// from the rank where the fit's directions were chosen, the fit goes on from the solution
    /// on the solution's directions (at most [`MAX_RESPLITS`] times): a direction that is
    /// degenerate at the model's symmetric geometry is not at the machine's.
    pub fn fit(&self, start: &[f64]) -> Result<FitResult, FitError> {
        let n = self.len();
        let mut jac = self.jacobian(start)?;
        let mut s = split(&jac, n).ok_or(FitError::Svd)?;
        let rank_at_start = s.rank;
        let mut at = self.point(start.to_vec(), start)?;
        let cost0 = at.cost;
        let mut iterations = 0;
        let mut resplits = 0;
        loop {
            let (next, its, termination) = self.iterate(at, jac, &s, start)?;
            (at, iterations) = (next, iterations + its);
            jac = self.jacobian(&at.theta)?;
            let here = split(&jac, n).ok_or(FitError::Svd)?;
            let again = here.rank != s.rank && resplits < MAX_RESPLITS;
            s = here;
            if !again {
                let reduced = self.reduced(&jac, &at, start, &s);
                return Ok(FitResult {
                    covariance: covariance(&reduced.jz, &s),
                    theta: at.theta,
                    residuals: at.data,
                    rank_at_start,
                    split: s,
                    cost: [cost0, at.cost],
                    iterations,
                    termination,
                });
            }
            resplits += 1;
        }
    }

    /// The LM iterations on the identifiable directions of `s` (fixed at the start). The reduced
    /// system is made once per Jacobian: a rejected step only solves it again with more damping.
    fn iterate(
        &self,
        mut at: Point,
        mut jac: Vec<f64>,
        s: &Split,
        start: &[f64],
    ) -> Result<(Point, usize, Termination), FitError> {
        let mut damping = Damping::START;
        let mut travelled = vec![0.0; s.rank];
        let mut jac_current = true;
        let mut system: Option<Reduced> = None;
        for it in 0..MAX_ITERATIONS {
            if at.data.iter().all(|r| r.abs() <= RESIDUAL_FLOOR) {
                return Ok((at, it, Termination::CostFloor));
            }
            if !jac_current {
                jac = self.jacobian(&at.theta)?;
                jac_current = true;
            }
            let sys = match system.take() {
                Some(sys) => sys,
                None => self.reduced(&jac, &at, start, s),
            };
            let Some(dz) = damped_step(&sys, damping.lambda()) else {
                if !damping.singular() {
                    return Ok((at, it + 1, Termination::DampingLimit));
                }
                system = Some(sys);
                continue;
            };
            let norm_travelled = travelled.iter().map(|v| v * v).sum::<f64>().sqrt();
            let step = dz.iter().map(|v| v * v).sum::<f64>().sqrt();
            let small =
                step <= STEP_RTOL * (1.0 + norm_travelled) || sys.decrement <= DECREMENT_TOL;
            let theta: Vec<f64> = (0..s.params())
                .map(|j| {
                    let d: f64 = (0..s.rank).map(|k| s.vector(k)[j] * dz[k]).sum();
                    at.theta[j] + d / s.scales[j]
                })
                .collect();
            match self.point(theta, start).ok().filter(|c| c.cost <= at.cost) {
                Some(next) => {
                    let decrease = at.cost - next.cost;
                    at = next;
                    travelled.iter_mut().zip(&dz).for_each(|(t, d)| *t += d);
                    damping.accepted();
                    jac_current = false;
                    if small {
                        return Ok((at, it + 1, Termination::SmallStep));
                    }
                    if decrease <= COST_RTOL * (at.cost + decrease) {
                        return Ok((at, it + 1, Termination::Stalled));
                    }
                }
                None if small => return Ok((at, it + 1, Termination::SmallStep)),
                None => {
                    system = Some(sys);
                    if !damping.rejected() {
                        return Ok((at, it + 1, Termination::DampingLimit));
                    }
                }
            }
        }
        Ok((at, MAX_ITERATIONS, Termination::MaxIterations))
    }
}

/// The reduced system of one Jacobian ([`Problem::reduced`]).
struct Reduced {
    jz: Mat<f64>,
    a: Mat<f64>,
    g: Mat<f64>,
    /// `g^T A^-1 g`: what the full Gauss-Newton step would take off the cost (infinite when `A`
    /// is not positive definite).
    decrement: f64,
}

/// The Gauss-Newton decrement `g^T A^-1 g` of `a` and `g`; infinite when `a` is not positive
/// definite.
fn decrement(a: &Mat<f64>, g: &Mat<f64>) -> f64 {
    if a.ncols() == 0 {
        return 0.0;
    }
    let Ok(llt) = a.llt(Side::Lower) else {
        return f64::INFINITY;
    };
    let x = llt.solve(g);
    let d: f64 = (0..a.ncols()).map(|i| g[(i, 0)] * x[(i, 0)]).sum();
    if d.is_finite() {
        d.max(0.0)
    } else {
        f64::INFINITY
    }
}

/// The damped Gauss-Newton step `(A + lambda diag A) dz = -g` of the reduced system; `None` when
/// it is not positive definite.
fn damped_step(sys: &Reduced, lambda: f64) -> Option<Vec<f64>> {
    let (a, g) = (&sys.a, &sys.g);
    let k = a.ncols();
    if k == 0 {
        return Some(Vec::new());
    }
    let damped = Mat::from_fn(k, k, |i, j| {
        if i == j {
            a[(i, j)] + lambda * a[(i, j)]
        } else {
            a[(i, j)]
        }
    });
    let llt = damped.llt(Side::Lower).ok()?;
    let neg = Mat::from_fn(k, 1, |i, _| -g[(i, 0)]);
    let dz = llt.solve(&neg);
    let out: Vec<f64> = (0..k).map(|i| dz[(i, 0)]).collect();
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// The covariance (row-major `p x p`) `B (Jz^T Jz)^-1 B^T`, `B = D^-1 V_r`, through the SVD of
/// `Jz`; zeros where the SVD fails.
fn covariance(jz: &Mat<f64>, s: &Split) -> Vec<f64> {
    let p = s.params();
    let k = jz.ncols();
    let mut cov = vec![0.0; p * p];
    let Ok(svd) = jz.thin_svd() else {
        return cov;
    };
    // Cov_z = W diag(1 / sigma^2) W^T.
    let w = svd.V();
    let sig = svd.S().column_vector();
    let cz = Mat::from_fn(k, k, |a, b| {
        (0..k)
            .filter(|&m| sig[m] > 0.0)
            .map(|m| w[(a, m)] * w[(b, m)] / (sig[m] * sig[m]))
            .sum::<f64>()
    });
    let b = Mat::from_fn(p, k, |j, m| s.vector(m)[j] / s.scales[j]);
    let c = &b * &cz * b.transpose();
    for i in 0..p {
        for j in 0..p {
            cov[i * p + j] = c[(i, j)];
        }
    }
    cov
}
