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
//! about the line of sight). The fit runs from the paper's estimate first; only when its cost is
//! in the far tail of its distribution at the true minimum (chi-square with `2n - 6` degrees of
//! freedom under Gaussian noise, [`MIRROR_GATE_ALPHA`]), or when the paper's estimate failed, does
//! it also run from both planar-pose hypotheses of `estimation::ippe` (IPPE) and keep the lowest
//! cost.

use super::{Estimate, EstimationError, EstimatorConfig, FitReport, RAYS};
use crate::fisher::{
    inverse2, local_derivative, local_reading, reading_covariance, reading_covariance_is_uniform,
    Hit,
};
use crate::geometry::{Isometry, Pose, Rot3, Vec3};
use crate::linalg;
use crate::sensing::{Aim, Readings, SensorNoise, MAX_RAYS, MIN_RAYS};
use std::sync::OnceLock;

/// Most Levenberg-Marquardt iterations per start.
pub const MAX_ITERATIONS: usize = 60;

/// Stop when a step moves the origin less than this (mm) and the frame less than this (rad) / 100.
const STEP_TOL_MM: f64 = 1e-10;

/// Stop when an accepted step lowers the cost by less than this share of it.
const COST_RTOL: f64 = 1e-12;

/// Stop when every whitened residual is below this many reading standard deviations (or mm for
/// exact readings): the rounding level of the readings.
const RESIDUAL_FLOOR: f64 = 1e-12;

/// Whitening of each ray's residual: upper-triangular `U_i` with `U_i^T U_i = S_i^-1`, as
/// `[a, b, c]` for `U_i = [[a, b], [0, c]]`.
///
/// Boxing the large variant (clippy's advice) would allocate per estimate; it is built in place
/// (the fit reads it by reference) and only with pointing error on, so its size costs nothing
/// in the uniform case.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy)]
enum Whitening {
    /// The same for every ray: exact readings (unit weights), or a sensor model whose reading
    /// covariance depends on neither the ray nor the pose ([`reading_covariance_is_uniform`]),
    /// evaluated once instead of once per ray (the same expression on the same inputs: the same
    /// bits).
    Uniform([f64; 3]),
    /// One per ray (pointing error on).
    PerRay([[f64; 3]; MAX_RAYS]),
}

impl Whitening {
    /// Unit weights (exact readings: the fit runs in millimetres).
    const UNIT: Whitening = Whitening::Uniform([1.0, 0.0, 1.0]);

    /// The whitening of `aim`'s readings under `noise`, their covariance evaluated at `at`,
    /// written into `self` (unit weights for exact readings); `None` when a ray misses or a
    /// covariance is not positive definite.
    fn fill(&mut self, aim: &Aim, noise: &SensorNoise, at: &Isometry) -> Option<()> {
        if noise.is_exact() {
            *self = Whitening::UNIT;
            return Some(());
        }
        let of = |dir: Vec3| -> Option<[f64; 3]> {
            let w = inverse2(&reading_covariance(noise, at, dir)?)?;
            let a = w[0][0].sqrt();
            let b = w[0][1] / a;
            let c = (w[1][1] - b * b).max(0.0).sqrt();
            Some([a, b, c])
        };
        if reading_covariance_is_uniform(noise) {
            *self = match aim.directions().first() {
                Some(dir) => Whitening::Uniform(of(*dir)?),
                None => Whitening::UNIT,
            };
            return Some(());
        }
        *self = Whitening::PerRay([[1.0, 0.0, 1.0]; MAX_RAYS]);
        if let Whitening::PerRay(u) = self {
            for (k, dir) in aim.directions().iter().enumerate() {
                u[k] = of(*dir)?;
            }
        }
        Some(())
    }

    /// Ray `k`'s `[a, b, c]`.
    #[inline(always)]
    fn ray(&self, k: usize) -> &[f64; 3] {
        match self {
            Whitening::Uniform(u) => u,
            Whitening::PerRay(u) => &u[k],
        }
    }

    #[cfg(test)]
    fn new(aim: &Aim, noise: &SensorNoise, at: &Isometry) -> Option<Whitening> {
        let mut w = Whitening::UNIT;
        w.fill(aim, noise, at).map(|()| w)
    }
}

/// Ray `k`'s hit at `at` and its whitened residual `U_k (h_k(at) - reading_k)` (`None` when the
/// ray misses its plane). Both passes below evaluate it by this one expression.
#[inline(always)]
fn whitened_residual(
    at: &Isometry,
    dir: Vec3,
    reading: &[f64; 2],
    u: &[f64; 3],
) -> Option<(Hit, [f64; 2])> {
    let (pred, h) = local_reading(at, dir)?;
    let [a, b, c] = *u;
    let r = [pred[0] - reading[0], pred[1] - reading[1]];
    Some((h, [a * r[0] + b * r[1], c * r[1]]))
}

/// The whitened cost `sum_i |U_i r_i|^2` at a PSD pose (`None` when a ray misses its plane or the
/// cost is not finite).
fn cost_at(aim: &Aim, readings: &Readings, w: &Whitening, at: &Isometry) -> Option<f64> {
    let mut cost = 0.0;
    for (k, dir) in aim.directions().iter().enumerate() {
        let (_, rw) = whitened_residual(at, *dir, &readings[k], w.ray(k))?;
        cost += rw[0] * rw[0] + rw[1] * rw[1];
    }
    cost.is_finite().then_some(cost)
}

/// `J^T r` and (when asked) `J^T J` at a PSD pose, whitened.
struct Normal {
    jtj: [[f64; 6]; 6],
    jtr: [f64; 6],
}

/// How much of [`Normal`] holds the values at the current pose of a fit: the cost pass alone
/// evaluates each candidate step, and the Jacobian's terms are summed only where a step needs
/// them (a rejected step or the last one needs neither; a chord step needs `J^T r` alone).
#[derive(Clone, Copy, PartialEq, PartialOrd)]
enum Terms {
    Stale,
    Gradient,
    Full,
}

/// Sums `J^T r` (and `J^T J` with `with_jtj`) at `at` into `n`, ray by ray in order, each ray's
/// terms in the order of one combined pass (the cost pass at `at` found every ray's hit).
fn accumulate(
    aim: &Aim,
    readings: &Readings,
    w: &Whitening,
    at: &Isometry,
    n: &mut Normal,
    with_jtj: bool,
) -> Option<()> {
    n.jtr = [0.0; 6];
    if with_jtj {
        n.jtj = [[0.0; 6]; 6];
    }
    for (k, dir) in aim.directions().iter().enumerate() {
        let (h, rw) = whitened_residual(at, *dir, &readings[k], w.ray(k))?;
        let j = local_derivative(at, *dir, &h);
        let [a, b, c] = *w.ray(k);
        let jw: [[f64; 6]; 2] = [
            std::array::from_fn(|q| a * j[0][q] + b * j[1][q]),
            std::array::from_fn(|q| c * j[1][q]),
        ];
        for p in 0..6 {
            n.jtr[p] += jw[0][p] * rw[0] + jw[1][p] * rw[1];
        }
        if with_jtj {
            for p in 0..6 {
                for q in p..6 {
                    n.jtj[p][q] += jw[0][p] * jw[0][q] + jw[1][p] * jw[1][q];
                }
            }
        }
    }
    if with_jtj {
        for p in 0..6 {
            for q in 0..p {
                n.jtj[p][q] = n.jtj[q][p];
            }
        }
    }
    Some(())
}

/// `exp([omega]x)` (Rodrigues).
fn apply(at: &Isometry, delta: &[f64; 6]) -> Isometry {
    let d = Vec3::new(delta[0], delta[1], delta[2]);
    let omega = Vec3::new(delta[3], delta[4], delta[5]);
    Isometry::new(
        Rot3::from_rotation_vector(omega).compose(&at.rot),
        at.trans + d,
    )
}

/// After this many iterations a start whose cost is still above [`ABANDON_FACTOR`] times the best
/// cost found from an earlier start (plus [`ABANDON_MARGIN`]) is given up: it is in another basin.
const ABANDON_AFTER: usize = 6;
const ABANDON_FACTOR: f64 = 2.0;
const ABANDON_MARGIN: f64 = 50.0;

/// When a fit stops besides its step and cost tests.
#[derive(Clone, Copy)]
struct Stop {
    /// Stop after an accepted step that lowers the cost by at most this much (whitened units: the
    /// squared Mahalanobis length of the step, so the distance left to the minimum is far below
    /// it). 0 for a fit in millimetres (exact readings), which runs to the rounding level.
    decrease: f64,
}

/// Mahalanobis decrease below which a whitened fit has converged: a step of at most 1e-4
/// standard deviations of the estimate (Gauss-Newton converges at least linearly here, so the
/// distance left is smaller still), which changes no estimate's error statistics.
const WHITENED_DECREASE_TOL: f64 = 1e-8;

use crate::linalg::lm::Damping;
pub use crate::linalg::lm::Termination;

/// A fit's result: the PSD pose, its cost, the iterations it took and why it stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Fit {
    pub(super) at: Isometry,
    pub(super) cost: f64,
    pub(super) iterations: usize,
    pub(super) termination: Termination,
}

/// The state of a fit between iterations: the iterate, its cost and normal equations, the
/// damping and the chord factors.
struct Lm {
    at: Isometry,
    cost: f64,
    normal: Normal,
    terms: Terms,
    damping: Damping,
    lu: linalg::LuFactors<6>,
    kept: bool,
    last_decrease: f64,
}

impl Lm {
    /// The state at `start`, whose cost is `cost`: the normal equations not yet summed, the
    /// damping at its start, no chord factors.
    fn new(start: Isometry, cost: f64) -> Lm {
        Lm {
            at: start,
            cost,
            normal: Normal {
                jtj: [[0.0; 6]; 6],
                jtr: [0.0; 6],
            },
            terms: Terms::Stale,
            damping: Damping::START,
            lu: linalg::LuFactors::<6>::default(),
            kept: false,
            last_decrease: f64::INFINITY,
        }
    }

    /// The damped step `(J^T J + lambda diag(J^T J)) b = -J^T r`, on the kept chord factors when
    /// `reuse`; `None` when the matrix is singular.
    fn step(&mut self, reuse: bool) -> Option<[f64; 6]> {
        let factored = reuse || {
            // Column-major `J^T J + lambda diag(J^T J)` (symmetric: rows and columns alike).
            let mut a = self.normal.jtj;
            for (p, col) in a.iter_mut().enumerate() {
                col[p] += self.damping.lambda() * self.normal.jtj[p][p];
            }
            self.lu.refactor(&a).is_ok()
        };
        let rhs = self.normal.jtr.map(|v| -v);
        if factored {
            self.lu.solve(&rhs).ok()
        } else {
            None
        }
    }
}

/// One Levenberg-Marquardt fit from `start` (`None` when a ray misses the start's plane or the
/// start is abandoned against `best`, the lowest cost so far).
fn fit(
    aim: &Aim,
    readings: &Readings,
    w: &Whitening,
    start: &Isometry,
    best: Option<f64>,
    stop: Stop,
) -> Option<Fit> {
    let mut lm = Lm::new(*start, cost_at(aim, readings, w, start)?);
    let floor = 2.0 * aim.len() as f64 * RESIDUAL_FLOOR * RESIDUAL_FLOOR;
    // Chord steps (whitened fits): the factors of an earlier damped matrix, kept while each
    // accepted step lowers the cost at least ten times less than the one before.
    let chord = stop.decrease > 0.0;
    let done = |lm: Lm, iterations, termination| Fit {
        at: lm.at,
        cost: lm.cost,
        iterations,
        termination,
    };
    for it in 0..MAX_ITERATIONS {
        if lm.cost <= floor {
            return Some(done(lm, it, Termination::CostFloor));
        }
        if best
            .is_some_and(|b| it >= ABANDON_AFTER && lm.cost > ABANDON_FACTOR * b + ABANDON_MARGIN)
        {
            return None;
        }
        let reuse = std::mem::take(&mut lm.kept);
        let need = if reuse { Terms::Gradient } else { Terms::Full };
        if lm.terms < need {
            accumulate(
                aim,
                readings,
                w,
                &lm.at,
                &mut lm.normal,
                need == Terms::Full,
            )?;
            lm.terms = need;
        }
        let Some(b) = lm.step(reuse) else {
            if !lm.damping.singular() {
                return Some(done(lm, it + 1, Termination::DampingLimit));
            }
            continue;
        };
        let small = b[..3].iter().all(|v| v.abs() <= STEP_TOL_MM)
            && b[3..].iter().all(|v| v.abs() <= STEP_TOL_MM * 1e-2);
        let cand = apply(&lm.at, &b);
        match cost_at(aim, readings, w, &cand).filter(|&c| c <= lm.cost) {
            Some(next) => {
                let decrease = lm.cost - next;
                let stalled = decrease <= COST_RTOL * lm.cost || decrease <= stop.decrease;
                (lm.at, lm.cost, lm.terms) = (cand, next, Terms::Stale);
                lm.damping.accepted();
                if small || stalled {
                    let why = if small {
                        Termination::SmallStep
                    } else {
                        Termination::Stalled
                    };
                    return Some(done(lm, it + 1, why));
                }
                lm.kept = chord && decrease <= 0.1 * lm.last_decrease;
                lm.last_decrease = decrease;
            }
            // A step this small that does not lower the cost: the minimum to rounding.
            None if small => return Some(done(lm, it + 1, Termination::SmallStep)),
            None if !lm.damping.rejected() => {
                return Some(done(lm, it + 1, Termination::DampingLimit))
            }
            None => {}
        }
    }
    Some(done(lm, MAX_ITERATIONS, Termination::MaxIterations))
}

/// Gauss-Newton (Levenberg-Marquardt) on exact readings from `start`, unit weights: the PSD pose
/// that reproduces the readings to their rounding level. The paper's estimator uses it on exact
/// readings where the PSD nearly faces the source ([`super::FACE_ON_POLISH_RAD`]); `None` when a
/// ray misses the start's plane.
pub(super) fn polish(aim: &Aim, readings: &Readings, start: &Isometry) -> Option<Isometry> {
    fit(
        aim,
        readings,
        &Whitening::UNIT,
        start,
        None,
        Stop { decrease: 0.0 },
    )
    .map(|f| f.at)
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
    let tilt = Rot3::from_rotation_vector(axis * (angle / s));
    let centre = m * (n.dot(world_from_psd.trans) / n.dot(m));
    let local = world_from_psd.inverse_transform_point(centre);
    let rot = tilt.compose(r);
    Isometry::new(rot, centre - rot.apply(local))
}

/// Share of fits at the true minimum whose cost exceeds the chi-square gate (`mirror_gate`) under
/// Gaussian noise (those also run the planar-hypothesis starts, at about three times the cost: on
/// average 0.1% more work). A larger share runs the extra starts more often; a smaller one widens
/// the gate towards the cost of the mirror's minimum (see `mirror_gate`).
pub const MIRROR_GATE_ALPHA: f64 = 1e-3;

/// Readings per coordinate that a fit to exact readings may miss (mm) and still be accepted
/// without the planar-hypothesis starts: far above the rounding level of the readings, far below
/// any mirror's misfit.
const EXACT_GATE_MM: f64 = 1e-9;

/// The largest cost of the first fit (from the paper's estimate) accepted without the
/// planar-hypothesis starts, for `rays` rays.
///
/// With reading noise the whitened cost at the true minimum is chi-square with `2 rays - 6`
/// degrees of freedom (Gaussian noise, to first order in it), so the gate is its upper
/// [`MIRROR_GATE_ALPHA`] quantile (13.8 for 4 rays). The mirror's minimum costs that plus
/// its misfit of the exact readings, whitened: a fixed geometric residual (the mirror plane
/// reproduces the readings only to the bundle's perspective terms) over the noise variance. At
/// 1 um on the paper's 4 rays the misfit is 118 to 3,300 (median 910) over 182 random poses
/// that have a mirror minimum (test `the_mirror_minimum_costs_far_more_than_the_gate`), at least
/// 8.5 times the gate: a noisy mirror cost falls to the gate only under noise 7 standard
/// deviations against the misfit, so a fit of the paper's estimate that landed in the mirror's
/// basin is caught and refitted from both hypotheses. The misfit scales as the inverse noise
/// variance: at 3 um the worst pose's is about the gate, and beyond that the gate may keep a
/// mirror that the hypotheses' fits would have beaten (where the two minima are close in cost
/// whatever the starts). Exact readings: the fit must reproduce
/// them to [`EXACT_GATE_MM`] per coordinate.
fn mirror_gate(rays: usize, noise: &SensorNoise) -> f64 {
    if noise.is_exact() {
        return 2.0 * rays as f64 * EXACT_GATE_MM * EXACT_GATE_MM;
    }
    static GATES: OnceLock<[f64; MAX_RAYS + 1]> = OnceLock::new();
    let gates = GATES.get_or_init(|| {
        std::array::from_fn(|n| {
            if n >= MIN_RAYS {
                chi2_even_quantile(n - 3, MIRROR_GATE_ALPHA)
            } else {
                0.0
            }
        })
    });
    // Outside the table (no such aim): 0, every start runs.
    gates.get(rays).copied().unwrap_or(0.0)
}

/// Upper tail of the chi-square distribution with `2 m` degrees of freedom at `x`:
/// `exp(-x/2) sum_{j<m} (x/2)^j / j!` (Abramowitz & Stegun 26.4.21).
fn chi2_even_survival(m: usize, x: f64) -> f64 {
    let h = 0.5 * x;
    let (mut term, mut sum) = (1.0, 1.0);
    for j in 1..m {
        term *= h / j as f64;
        sum += term;
    }
    (-h).exp() * sum
}

/// The `x` with [`chi2_even_survival`]`(m, x) = alpha` (bisection to the last bits).
fn chi2_even_quantile(m: usize, alpha: f64) -> f64 {
    let mut hi = 2.0 * m as f64 + 10.0;
    while chi2_even_survival(m, hi) > alpha {
        hi *= 2.0;
    }
    let mut lo = 0.0;
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi2_even_survival(m, mid) > alpha {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    hi
}

/// The maximum-likelihood estimate: the fit from the paper's estimate (when it succeeded), and
/// from the two planar-pose hypotheses when that fit failed or its cost is above
/// the chi-square gate, `mirror_gate` (the lowest cost wins).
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
    let stop = Stop {
        decrease: if noise.is_exact() {
            0.0
        } else {
            WHITENED_DECREASE_TOL
        },
    };
    let mut best: Option<Fit> = None;
    let mut w = Whitening::UNIT;
    let mut weighted = false;
    if let Some(p) = paper {
        w.fill(aim, noise, p).ok_or(EstimationError::NoStart)?;
        weighted = true;
        best = fit(aim, readings, &w, p, None, stop);
        if best.is_some_and(|f| f.cost <= mirror_gate(aim.len(), noise)) {
            return finish(aim, readings, platform_from_psd, cfg, best);
        }
    }
    let others = match super::ippe::planar_hypotheses(aim, readings) {
        Some([a, b]) => [Some(a), Some(b)],
        None => [paper.map(|p| mirror(aim, p)), None],
    };
    if !weighted {
        let first = others
            .iter()
            .flatten()
            .next()
            .ok_or(EstimationError::NoStart)?;
        w.fill(aim, noise, first).ok_or(EstimationError::NoStart)?;
    }
    for s in others.iter().flatten() {
        if let Some(f) = fit(aim, readings, &w, s, best.map(|b| b.cost), stop) {
            if best.is_none_or(|b| f.cost < b.cost) {
                best = Some(f);
            }
        }
    }
    finish(aim, readings, platform_from_psd, cfg, best)
}

/// The estimate of the best fit: checked against the readings, in platform terms.
fn finish(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
    best: Option<Fit>,
) -> Result<Estimate, EstimationError> {
    let fit = best.ok_or(EstimationError::NoStart)?;
    let world_from_psd = fit.at;
    let residual_mm = super::reading_residual(aim, readings, &world_from_psd);
    if !(residual_mm <= cfg.consistency_tol_mm()) {
        return Err(EstimationError::Inconsistent { residual_mm });
    }
    let world_from_platform = world_from_psd.compose(&platform_from_psd.inverse());
    let pose = Pose::from_isometry(&world_from_platform);
    if !pose.is_finite() {
        return Err(EstimationError::NonFinite);
    }
    let n = world_from_psd.rot.column(1);
    let along = n.dot(world_from_psd.trans);
    let lengths_mm: [f64; RAYS] = aim.paper_rays.map(|i| along / n.dot(aim.directions[i]));
    Ok(Estimate {
        pose,
        world_from_psd,
        world_from_platform,
        lengths_mm,
        mismatch_mm: 0.0,
        fit: Some(FitReport {
            iterations: fit.iterations,
            termination: fit.termination,
        }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::picks_mirror;
    use crate::experiment::streams;
    use crate::mechanism::Kinematics;
    use crate::pprs::Pprs;
    use crate::sensing::{Sensing, Targets};
    use rand::RngExt;

    const WHITENED: Stop = Stop {
        decrease: WHITENED_DECREASE_TOL,
    };

    fn noise_um(sigma_um: f64) -> SensorNoise {
        SensorNoise {
            psd_sigma_mm: sigma_um * 1e-3,
            ..SensorNoise::EXACT
        }
    }

    /// Random admissible PSD poses of the paper's mechanism in the box of `tests/sensing.rs`.
    fn random_psd_poses(count: usize, seed: u64) -> Vec<Isometry> {
        let m = Pprs::paper();
        let mut rng = streams::pose_rng(seed, 0);
        let mut out = Vec::new();
        while out.len() < count {
            let p = Pose::new(
                rng.random_range(-15.0..15.0),
                300.0 + rng.random_range(-15.0..15.0),
                rng.random_range(-15.0..15.0),
                rng.random_range(-10.0..10.0),
                rng.random_range(-10.0..10.0),
                rng.random_range(-10.0..10.0),
            );
            if m.admissible(&p, 0.0) {
                out.push(m.world_from_psd(&p.to_isometry()));
            }
        }
        out
    }

    /// The one-pass normal equations of the fit before its passes were split (cost, `J^T J` and
    /// `J^T r` from one `local_jacobian` per ray): the reference that the split passes must
    /// reproduce bit for bit.
    fn one_pass(
        aim: &Aim,
        readings: &Readings,
        w: &Whitening,
        at: &Isometry,
    ) -> Option<(f64, Normal)> {
        let mut n = Normal {
            jtj: [[0.0; 6]; 6],
            jtr: [0.0; 6],
        };
        let mut cost = 0.0;
        for (k, dir) in aim.directions().iter().enumerate() {
            let (pred, j) = crate::fisher::local_jacobian(at, *dir)?;
            let [a, b, c] = *w.ray(k);
            let r = [pred[0] - readings[k][0], pred[1] - readings[k][1]];
            let rw = [a * r[0] + b * r[1], c * r[1]];
            cost += rw[0] * rw[0] + rw[1] * rw[1];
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
        cost.is_finite().then_some((cost, n))
    }

    #[test]
    fn the_split_passes_give_the_one_pass_bits() {
        for (sigma_um, rays) in [
            (0.003, Targets::PAPER),
            (1.0, Targets::ring(12, 6.0).unwrap()),
        ] {
            let s = Sensing {
                noise: noise_um(sigma_um),
                targets: rays,
                ..Sensing::default()
            };
            let mut rng = streams::sensing_rng(5, 0);
            for (i, psd) in random_psd_poses(100, 7).iter().enumerate() {
                let aim = s.aim(psd);
                let r = s.read_noisy(&aim, psd, &mut rng).unwrap();
                let w = Whitening::new(&aim, &s.noise, psd).unwrap();
                // Off the readings' pose, as a fit's iterates are.
                let at = apply(
                    psd,
                    &[0.01 * i as f64, -0.02, 0.005, 1e-4, -2e-4 * i as f64, 3e-5],
                );
                let (cost, want) = one_pass(&aim, &r, &w, &at).unwrap();
                assert_eq!(
                    cost_at(&aim, &r, &w, &at).map(f64::to_bits),
                    Some(cost.to_bits())
                );
                let mut got = Normal {
                    jtj: [[f64::NAN; 6]; 6],
                    jtr: [f64::NAN; 6],
                };
                accumulate(&aim, &r, &w, &at, &mut got, false).unwrap();
                assert_eq!(
                    got.jtr.map(f64::to_bits),
                    want.jtr.map(f64::to_bits),
                    "pose {i}"
                );
                assert!(got.jtj[0][0].is_nan(), "J^T J summed though not asked for");
                accumulate(&aim, &r, &w, &at, &mut got, true).unwrap();
                assert_eq!(
                    got.jtr.map(f64::to_bits),
                    want.jtr.map(f64::to_bits),
                    "pose {i}"
                );
                for p in 0..6 {
                    assert_eq!(
                        got.jtj[p].map(f64::to_bits),
                        want.jtj[p].map(f64::to_bits),
                        "pose {i}"
                    );
                }
            }
        }
        // A ray that misses: no cost, as before.
        let s = Sensing::default();
        let psd = random_psd_poses(1, 3)[0];
        let aim = s.aim(&psd);
        let r = s.read(&aim, &psd).unwrap();
        let away = Isometry::new(psd.rot, psd.trans * -1.0);
        assert!(one_pass(&aim, &r, &Whitening::UNIT, &away).is_none());
        assert!(cost_at(&aim, &r, &Whitening::UNIT, &away).is_none());
    }

    #[test]
    fn a_fit_says_why_it_stopped() {
        let s = Sensing {
            noise: noise_um(0.003),
            ..Sensing::default()
        };
        let mut rng = streams::sensing_rng(9, 0);
        let mut seen = std::collections::BTreeSet::new();
        for psd in random_psd_poses(50, 11) {
            let aim = s.aim(&psd);
            let r = s.read_noisy(&aim, &psd, &mut rng).unwrap();
            let w = Whitening::new(&aim, &s.noise, &psd).unwrap();
            // Whitened, from the true pose nudged: stops on its decrease or step tests, within
            // the iteration limit.
            let start = apply(&psd, &[0.01, -0.01, 0.02, 1e-4, -1e-4, 2e-4]);
            let f = fit(&aim, &r, &w, &start, None, WHITENED).unwrap();
            assert!(f.iterations >= 1 && f.iterations < MAX_ITERATIONS, "{f:?}");
            assert!(
                matches!(f.termination, Termination::Stalled | Termination::SmallStep),
                "{f:?}"
            );
            seen.insert(format!("{:?}", f.termination));
            // Exact readings from their own pose: the cost is at the floor before any step.
            let exact = s.read(&aim, &psd).unwrap();
            let f = fit(
                &aim,
                &exact,
                &Whitening::UNIT,
                &psd,
                None,
                Stop { decrease: 0.0 },
            );
            let f = f.unwrap();
            if f.termination == Termination::CostFloor {
                assert_eq!(f.iterations, 0, "{f:?}");
            }
        }
        // A start on the other side of the source: every ray misses its plane, no fit.
        let psd = random_psd_poses(1, 3)[0];
        let aim = s.aim(&psd);
        let r = s.read(&aim, &psd).unwrap();
        let away = Isometry::new(psd.rot, psd.trans * -1.0);
        assert!(fit(&aim, &r, &Whitening::UNIT, &away, None, WHITENED).is_none());
        assert!(!seen.is_empty());
    }

    #[test]
    fn the_ml_estimate_reports_its_fit_and_the_papers_none() {
        let s = Sensing {
            noise: noise_um(0.003),
            ..Sensing::default()
        };
        let psd = random_psd_poses(1, 5)[0];
        let aim = s.aim(&psd);
        let r = s
            .read_noisy(&aim, &psd, &mut streams::sensing_rng(2, 0))
            .unwrap();
        // The noise level the loop gives its estimator (`Localizer::trial`).
        let cfg = EstimatorConfig {
            noise_mm: s.noise.reading_sigma_mm(aim.lengths_mm[0]),
            ..EstimatorConfig::default()
        };
        let ml = super::super::Estimator {
            method: super::super::Method::Ml,
            config: cfg,
            noise: s.noise,
            platform_from_psd: Isometry::IDENTITY,
        };
        let e = ml.estimate(&aim, &r, &mut Default::default());
        let fit = e
            .result
            .unwrap()
            .fit
            .expect("an ml estimate reports its fit");
        assert!(fit.iterations >= 1, "{fit:?}");
        let paper = super::super::Estimator {
            method: super::super::Method::Paper,
            ..ml
        };
        let e = paper.estimate(&aim, &r, &mut Default::default());
        assert_eq!(e.result.unwrap().fit, None);
    }

    #[test]
    fn one_whitening_for_all_rays_is_each_ray_s_own() {
        let models = [
            noise_um(0.003),
            SensorNoise {
                resolution_mm: 2e-4,
                readings_per_ray: 5,
                ..noise_um(0.1)
            },
            SensorNoise {
                pointing_sigma_rad: 1e-6,
                ..noise_um(0.1)
            },
        ];
        for (m, noise) in models.iter().enumerate() {
            let s = Sensing {
                noise: *noise,
                targets: Targets::ring(12, 6.0).unwrap(),
                ..Sensing::default()
            };
            assert_eq!(reading_covariance_is_uniform(noise), m < 2);
            for psd in random_psd_poses(20, 13 + m as u64) {
                let aim = s.aim(&psd);
                let w = Whitening::new(&aim, noise, &psd).unwrap();
                assert_eq!(matches!(w, Whitening::Uniform(_)), m < 2);
                for (k, dir) in aim.directions().iter().enumerate() {
                    // The per-ray evaluation of the fit before the uniform case was shared.
                    let inv = inverse2(&reading_covariance(noise, &psd, *dir).unwrap()).unwrap();
                    let a = inv[0][0].sqrt();
                    let b = inv[0][1] / a;
                    let c = (inv[1][1] - b * b).max(0.0).sqrt();
                    assert_eq!(
                        w.ray(k).map(f64::to_bits),
                        [a, b, c].map(f64::to_bits),
                        "model {m}, ray {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_gate_is_the_chi_square_quantile() {
        // 2 degrees of freedom: the tail is exp(-x/2), the quantile -2 ln(alpha).
        let q4 = mirror_gate(4, &noise_um(1.0));
        assert!(
            (q4 - (-2.0 * MIRROR_GATE_ALPHA.ln())).abs() < 1e-12 * q4,
            "{q4}"
        );
        // 18 and 122 degrees of freedom (12 and 64 rays), by mpmath's regularized incomplete
        // gamma function (20 digits, rounded to f64).
        for (rays, want) in [(12, 42.312_396_331_679_96), (64, 176.014_466_909_154_63)] {
            let q = mirror_gate(rays, &noise_um(1.0));
            assert!((q - want).abs() < 1e-12 * want, "{rays} rays: {q}");
        }
        for rays in MIN_RAYS..=MAX_RAYS {
            let q = mirror_gate(rays, &noise_um(0.3));
            let tail = chi2_even_survival(rays - 3, q);
            assert!(
                (tail / MIRROR_GATE_ALPHA - 1.0).abs() < 1e-9,
                "{rays}: {tail}"
            );
        }
        assert_eq!(mirror_gate(MAX_RAYS + 1, &noise_um(1.0)), 0.0);
        let exact = mirror_gate(4, &SensorNoise::EXACT);
        assert_eq!(exact, 8.0 * EXACT_GATE_MM * EXACT_GATE_MM);
    }

    /// The gate's premise: on exact readings, whitened as for 1 um noise, the mirror's minimum
    /// (the fit from the planar hypothesis on the mirror's side) costs far more than the gate.
    #[test]
    fn the_mirror_minimum_costs_far_more_than_the_gate() {
        let s = Sensing {
            noise: noise_um(1.0),
            ..Sensing::default()
        };
        let gate = mirror_gate(4, &s.noise);
        let mut costs = Vec::new();
        for psd in random_psd_poses(200, 11) {
            let aim = s.aim(&psd);
            let r = s.read(&aim, &psd).unwrap();
            let w = Whitening::new(&aim, &s.noise, &psd).unwrap();
            let hyp = crate::estimation::ippe::planar_hypotheses(&aim, &r).unwrap();
            let mut found = None;
            for h in hyp {
                let Fit { at, cost, .. } = fit(&aim, &r, &w, &h, None, WHITENED).unwrap();
                if picks_mirror(&aim, &psd, &at) {
                    found = Some(cost);
                } else {
                    assert!(
                        cost < 1e-6,
                        "the true minimum of exact readings costs {cost}"
                    );
                }
            }
            // Both fits may reach the true minimum: no mirror minimum to mistake.
            costs.extend(found);
        }
        assert!(costs.len() >= 100, "{} mirror minima of 200", costs.len());
        costs.sort_by(f64::total_cmp);
        let q = |p: f64| costs[((costs.len() - 1) as f64 * p) as usize];
        eprintln!(
            "mirror misfit at 1 um over the {} of 200 poses with a mirror minimum: min {:.1}, 1% {:.1}, median {:.1}, max {:.1} \
             (gate {gate:.1})",
            costs.len(),
            q(0.0),
            q(0.01),
            q(0.5),
            q(1.0)
        );
        assert!(q(0.0) > 5.0 * gate, "smallest mirror misfit {}", q(0.0));
    }
}
