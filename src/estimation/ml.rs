//! The maximum-likelihood estimator: Levenberg-Marquardt on the PSD-plane residuals of every ray.
//!
//! The cost is `sum_i r_i^T S_i^-1 r_i` with `r_i` the difference between the reading predicted
//! by a PSD pose and the measured reading of ray `i`, and `S_i` the reading covariance of the
//! sensor model ([`crate::fisher::reading_covariance`], evaluated once at the first start; the
//! identity for exact readings). Under Gaussian reading noise its minimum is the maximum-likelihood
//! pose. The PSD frame is updated as `R <- exp([omega]x) R`, `o <- o + d`; the Jacobian is the
//! analytic one of [`crate::fisher::local_jacobian`], the damped normal equations
//! `(J^T J + lambda diag(J^T J)) delta = -J^T r` are solved with faer's LU (Marquardt 1963). The
//! narrow bundle gives two nearby minima (the planar ambiguity: the true plane and its mirror
//! about the line of sight), so the fit runs from the paper's estimate and from both planar-pose
//! hypotheses of `estimation::ippe` (IPPE) and keeps the lowest cost.

use super::{Estimate, EstimationError, EstimatorConfig, RAYS};
use crate::fisher::{inverse2, local_jacobian, reading_covariance};
use crate::geometry::{Isometry, Pose, Rot3, Vec3};
use crate::linalg;
use crate::sensing::{Aim, Readings, SensorNoise, MAX_RAYS};

/// Most Levenberg-Marquardt iterations per start.
pub const MAX_ITERATIONS: usize = 60;

/// Stop when a step moves the origin less than this (mm) and the frame less than this (rad) / 100.
const STEP_TOL_MM: f64 = 1e-10;

/// Stop when an accepted step lowers the cost by less than this share of it.
const COST_RTOL: f64 = 1e-12;

/// Stop when every whitened residual is below this many reading standard deviations (or mm for
/// exact readings): the rounding level of the readings.
const RESIDUAL_FLOOR: f64 = 1e-12;

/// Whitening of each ray's residual: upper-triangular `U_i` with `U_i^T U_i = S_i^-1`.
#[derive(Clone, Copy)]
struct Whitening {
    u: [[f64; 3]; MAX_RAYS],
}

impl Whitening {
    fn new(aim: &Aim, noise: &SensorNoise, at: &Isometry) -> Option<Whitening> {
        let mut u = [[1.0, 0.0, 1.0]; MAX_RAYS];
        if noise.is_exact() {
            return Some(Whitening { u });
        }
        for (k, dir) in aim.directions().iter().enumerate() {
            let w = inverse2(&reading_covariance(noise, at, *dir)?)?;
            let a = w[0][0].sqrt();
            let b = w[0][1] / a;
            let c = (w[1][1] - b * b).max(0.0).sqrt();
            u[k] = [a, b, c];
        }
        Some(Whitening { u })
    }
}

/// Cost, `J^T J` and `J^T r` at a PSD pose (`None` when a ray misses its plane).
struct Normal {
    cost: f64,
    jtj: [[f64; 6]; 6],
    jtr: [f64; 6],
}

fn normal_equations(
    aim: &Aim,
    readings: &Readings,
    w: &Whitening,
    at: &Isometry,
    with_jacobian: bool,
) -> Option<Normal> {
    let mut n = Normal {
        cost: 0.0,
        jtj: [[0.0; 6]; 6],
        jtr: [0.0; 6],
    };
    for (k, dir) in aim.directions().iter().enumerate() {
        let (pred, j) = local_jacobian(at, *dir)?;
        let [a, b, c] = w.u[k];
        let r = [pred[0] - readings[k][0], pred[1] - readings[k][1]];
        let rw = [a * r[0] + b * r[1], c * r[1]];
        n.cost += rw[0] * rw[0] + rw[1] * rw[1];
        if !with_jacobian {
            continue;
        }
        let jw: [[f64; 6]; 2] = [
            std::array::from_fn(|q| a * j[0][q] + b * j[1][q]),
            std::array::from_fn(|q| c * j[1][q]),
        ];
        for p in 0..6 {
            n.jtr[p] += jw[0][p] * rw[0] + jw[1][p] * rw[1];
            for q in p..6 {
                n.jtj[p][q] += jw[0][p] * jw[0][q] + jw[1][p] * jw[1][q];
            }
        }
    }
    for p in 0..6 {
        for q in 0..p {
            n.jtj[p][q] = n.jtj[q][p];
        }
    }
    n.cost.is_finite().then_some(n)
}

/// `exp([omega]x)` (Rodrigues).
fn rotation_from_vector(omega: Vec3) -> Rot3 {
    let theta = omega.norm();
    let k = if theta > 0.0 {
        omega * (1.0 / theta)
    } else {
        Vec3::ZERO
    };
    let (s, c) = theta.sin_cos();
    let v = 1.0 - c;
    let [x, y, z] = k.0;
    Rot3([
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ])
}

fn apply(at: &Isometry, delta: &[f64; 6]) -> Isometry {
    let d = Vec3::new(delta[0], delta[1], delta[2]);
    let omega = Vec3::new(delta[3], delta[4], delta[5]);
    Isometry::new(rotation_from_vector(omega).compose(&at.rot), at.trans + d)
}

/// After this many iterations a start whose cost is still above [`ABANDON_FACTOR`] times the best
/// cost found from an earlier start (plus [`ABANDON_MARGIN`]) is given up: it is in another basin.
const ABANDON_AFTER: usize = 6;
const ABANDON_FACTOR: f64 = 2.0;
const ABANDON_MARGIN: f64 = 50.0;

/// One Levenberg-Marquardt fit from `start`: the final pose and its cost (`None` when a ray
/// misses the start's plane or the start is abandoned against `best`, the lowest cost so far).
fn fit(
    aim: &Aim,
    readings: &Readings,
    w: &Whitening,
    start: &Isometry,
    best: Option<f64>,
) -> Option<(Isometry, f64)> {
    let mut at = *start;
    let mut cur = normal_equations(aim, readings, w, &at, true)?;
    let floor = 2.0 * aim.len() as f64 * RESIDUAL_FLOOR * RESIDUAL_FLOOR;
    let mut lambda = 1e-3;
    for it in 0..MAX_ITERATIONS {
        if cur.cost <= floor {
            break;
        }
        if let Some(b) = best {
            if it >= ABANDON_AFTER && cur.cost > ABANDON_FACTOR * b + ABANDON_MARGIN {
                return None;
            }
        }
        let mut a = [0.0; 36];
        let mut b = [0.0; 6];
        for p in 0..6 {
            for q in 0..6 {
                a[q * 6 + p] = cur.jtj[p][q];
            }
            a[p * 6 + p] += lambda * cur.jtj[p][p];
            b[p] = -cur.jtr[p];
        }
        if linalg::solve_in_place(&mut a, 6, &mut b, 1).is_err() {
            lambda *= 10.0;
            if lambda > 1e12 {
                break;
            }
            continue;
        }
        let small = b[..3].iter().all(|v| v.abs() <= STEP_TOL_MM)
            && b[3..].iter().all(|v| v.abs() <= STEP_TOL_MM * 1e-2);
        let cand = apply(&at, &b);
        let improved =
            normal_equations(aim, readings, w, &cand, true).filter(|n| n.cost <= cur.cost);
        match improved {
            Some(next) => {
                let stalled = cur.cost - next.cost <= COST_RTOL * cur.cost;
                at = cand;
                cur = next;
                lambda = (lambda / 3.0).max(1e-12);
                if small || stalled {
                    break;
                }
            }
            // A step this small that does not lower the cost: the minimum to rounding.
            None if small => break,
            None => {
                lambda *= 4.0;
                if lambda > 1e12 {
                    break;
                }
            }
        }
    }
    Some((at, cur.cost))
}

/// Gauss-Newton (Levenberg-Marquardt) on exact readings from `start`, unit weights: the PSD pose
/// that reproduces the readings to their rounding level. The paper's estimator uses it on exact
/// readings where the PSD nearly faces the source ([`super::FACE_ON_POLISH_RAD`]); `None` when a
/// ray misses the start's plane.
pub(super) fn polish(aim: &Aim, readings: &Readings, start: &Isometry) -> Option<Isometry> {
    let unit = Whitening {
        u: [[1.0, 0.0, 1.0]; MAX_RAYS],
    };
    fit(aim, readings, &unit, start, None).map(|(at, _)| at)
}

/// The PSD pose mirrored about the line of sight: the plane tilted by the smallest rotation that
/// takes its normal to the normal reflected about the mean ray, about the point where the mean
/// ray meets it (the in-plane axes follow, so the readings stay close).
pub fn mirror(aim: &Aim, world_from_psd: &Isometry) -> Isometry {
    let m = aim.mean_direction();
    let r = &world_from_psd.rot;
    let n = r.column(1);
    let reflected = m * (2.0 * n.dot(m)) - n;
    let axis = n.cross(reflected);
    let s = axis.norm();
    if !(s > 0.0) {
        return *world_from_psd;
    }
    let angle = s.atan2(n.dot(reflected));
    let tilt = rotation_from_vector(axis * (angle / s));
    let centre = m * (n.dot(world_from_psd.trans) / n.dot(m));
    let local = world_from_psd.inverse_transform_point(centre);
    let rot = tilt.compose(r);
    Isometry::new(rot, centre - rot.apply(local))
}

/// The maximum-likelihood estimate from up to three starts: the paper's estimate (when it
/// succeeded) and the two planar-pose hypotheses.
pub fn estimate(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
    noise: &SensorNoise,
    paper: Option<&Isometry>,
) -> Result<Estimate, EstimationError> {
    if readings.len() != aim.len() || !readings.iter().flatten().all(|v| v.is_finite()) {
        return Err(EstimationError::NonFinite);
    }
    let hyp = super::ippe::planar_hypotheses(aim, readings);
    let mut starts = [None; 3];
    starts[0] = paper.copied();
    if let Some([a, b]) = hyp {
        starts[1] = Some(a);
        starts[2] = Some(b);
    } else if let Some(p) = paper {
        starts[1] = Some(mirror(aim, p));
    }
    let first = starts
        .iter()
        .flatten()
        .next()
        .ok_or(EstimationError::NoStart)?;
    let w = Whitening::new(aim, noise, first).ok_or(EstimationError::NoStart)?;
    let mut best: Option<(Isometry, f64)> = None;
    for s in starts.iter().flatten() {
        if let Some((pose, cost)) = fit(aim, readings, &w, s, best.map(|b| b.1)) {
            if best.is_none_or(|(_, c)| cost < c) {
                best = Some((pose, cost));
            }
        }
    }
    let (world_from_psd, _) = best.ok_or(EstimationError::NoStart)?;
    let residual_mm = super::reading_residual(aim, readings, &world_from_psd);
    if !(residual_mm <= cfg.consistency_tol_mm()) {
        return Err(EstimationError::Inconsistent { residual_mm });
    }
    let pose = Pose::from_isometry(&world_from_psd.compose(&platform_from_psd.inverse()));
    if !pose.is_finite() {
        return Err(EstimationError::NonFinite);
    }
    let n = world_from_psd.rot.column(1);
    let along = n.dot(world_from_psd.trans);
    let lengths_mm: [f64; RAYS] = aim.paper_rays.map(|i| along / n.dot(aim.directions[i]));
    Ok(Estimate {
        pose,
        world_from_psd,
        lengths_mm,
        mismatch_mm: 0.0,
    })
}
