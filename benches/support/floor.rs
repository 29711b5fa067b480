//! The floor: a hand-written, fixed-size trial of the noisy Table 1 case (issue 13), the reference
//! every speed figure is stated against, measured in the same run (`trial/floor_table1_with_noise`
//! in `benches/core.rs`; its honesty test is `tests/floor.rs`).
//!
//! One trial of `Localizer::paper()` (the 3xPPRS of the paper, four rays aimed at (+-4, +-4) mm,
//! exact readings, the paper's estimator, eta = 0.02 and sigma = 0.0333 um, exact start, the
//! library's tolerances and stopping rule), written with `[f64; 3]` arrays only: no faer, no
//! statistics, no allocation, no library code beyond the caller's random stream. The model is
//! `docs/model.md`'s, step for step as `src/localization/` runs it:
//!
//! - IK (Eq. A6-A9) of the start and the desired pose; the rays aimed at the desired PSD (Eq. 4).
//! - Each measurement: the move `IK(P_d) - believed` executed as `(1 + eta) dq + sigma n` (six
//!   standard normals from the stream, joint order: `rand_distr::StandardNormal` on the trial's
//!   ChaCha8 stream, as `src/actuation.rs` draws them, so the same numbers), the stroke check,
//!   FK by Newton on Eq. A10 (warm from the last root, the library's residual floor, step
//!   tolerance, iteration limit and working-mode test), the centroid frame (Eq. A11-A15), the PSD
//!   readings (ray-plane hits, the active-area check), the estimator (Eq. 6 and Eq. 7 by Newton
//!   from the desired ray lengths, the shared-`(d_1, d_3)` test, Eq. 9 on rays 1-3, Eq. 10,
//!   Eq. 11, the frame rebuilt from the angles and checked against every reading), the offset,
//!   the tolerance test, and the correction's IK.
//!
//! It is a plain kernel of that trial, written for speed where the numbers allow (each change
//! moves results by rounding only; `tests/floor.rs` holds them to the library's):
//!
//! - FK carries each angle's sine and cosine along with the angle: a Newton step `phi -= s`
//!   updates `(sin, cos)` by the angle-sum formulas with the Taylor polynomials of `sin s` and
//!   `cos s` (exact to rounding for `|s| <= 1e-2`; a larger step calls `sin_cos`), and a solve
//!   starts from the last root's values. A warm FK calls no `sin_cos` (the library, and this floor
//!   before: three per evaluation of Eq. A10, about 35 per trial).
//! - IK takes `cos phi = sqrt((1 - sin phi)(1 + sin phi))`; `asin` only for the desired pose's
//!   angles, FK's first start (the library: `asin` and `cos` per angle).
//! - Newton factors its 3x3 Jacobian at every step with an unrolled LU (partial pivoting, the
//!   library's pivot test). The library reuses an earlier solve's factors (chord steps): tried
//!   here (before the first change), that cost more evaluations than the factorizations it
//!   saved: 17% more instructions per trial, 57% more `sin_cos`. Reusing factors within one
//!   cosine-law solve only saves 0.9% of a trial: not kept.
//!
//! Cost, callgrind (`valgrind --tool=callgrind`, Ir, the Table 1 case, 3.25 measurements per
//! trial on average): 20.3k instructions per trial (it was 25.9k before these three changes:
//! 51 `sin_cos` at about 100 each, 12.75 `asin` and `cos`, 23.5 general eliminations at about 220
//! each); `Localizer::trial` with its `TrialInput` 55.1k, without it 42.8k (seeding the streams,
//! outside the benches' timing, left out of all three). What is left is the model's arithmetic:
//! the two cosine-law Newtons with their LUs (about 5.5k), FK's 11.75 evaluations of Eq. A10
//! (2k) and their LUs (1k), Eq. 11's three `atan2` and the frames from Euler angles (2.8k, the
//! library's rounding), the normals with their ChaCha blocks (0.8k), the IKs (0.9k).
//!
//! What the library does beyond it, and the floor does not: its estimator's search and repair
//! (seeded and mirror roots, the joint six-pair solve, Grunert's complete root set) and the polish
//! of an estimate that faces the source within 3 deg or misses a reading by more than 1e-12 mm.
//! The floor does not silently differ there: it detects each condition on which the library
//! would leave the plain recipe and ends the trial as [`FloorOutcome::NeedsLibrary`]. It also
//! skips the library's bookkeeping: the true pose's Euler angles (only statistics use them), the
//! admissibility round trips of the two poses (`TrialInput::new`), the Cramér-Rao bound (off for
//! exact readings) and the observer.

// Index loops read like the equations; `!(a <= b)` also rejects NaN, as in the library.
#![allow(clippy::needless_range_loop, clippy::neg_cmp_op_on_partial_ord)]

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

type V3 = [f64; 3];
type M3 = [[f64; 3]; 3];

/// How a floor trial ended (the library's `Outcome`, plus the cases the floor leaves to it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FloorOutcome {
    /// Within tolerance at measurement `at` (1-based).
    Converged {
        /// Measurement index.
        at: usize,
    },
    /// `MAX_ITERATIONS` measurements without convergence.
    IterationLimit,
    /// A joint beyond its stroke after move `iteration`.
    JointLimitExceeded {
        /// Measurement index.
        iteration: usize,
    },
    /// FK of the actual joints failed (not converged, singular, or the wrong assembly mode).
    FkFailed {
        /// Measurement index.
        iteration: usize,
    },
    /// A ray missed the PSD's active area.
    PsdMiss {
        /// Measurement index.
        iteration: usize,
    },
    /// The start or the desired pose has no IK on the working branch (the library refuses such
    /// a trial before it starts: `PoseError`).
    PoseUnreachable,
    /// The estimated pose has no IK on the working branch.
    CorrectionUnreachable {
        /// Measurement index.
        iteration: usize,
    },
    /// The library's estimator would leave the plain recipe here (search, repair or polish):
    /// the floor stops rather than differ.
    NeedsLibrary {
        /// Measurement index.
        iteration: usize,
        /// Which condition.
        why: Bail,
    },
}

/// Why the floor left a measurement to the library.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bail {
    /// A cosine-law Newton failed (library: seeded search, then repair).
    CosineLaw,
    /// The two systems' shared lengths disagree by more than 1e-6 mm (library: search).
    SystemsDisagree,
    /// Eq. 9 is singular or the estimate misses a reading by more than 1e-10 mm (library:
    /// repair from the complete root set).
    Repair,
    /// The estimate misses a reading by more than 1e-12 mm (library: Gauss-Newton polish on the
    /// readings).
    Polish,
    /// The estimate faces the source within 3 deg (library: the same polish).
    FacesSource,
}

/// What a floor trial returns: its outcome, the measurements made and the last offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorResult {
    /// How it ended.
    pub outcome: FloorOutcome,
    /// Measurements whose estimate was made.
    pub iterations: usize,
    /// `P_est - P_d` (mm, deg) at the last of them.
    pub final_offset: Option<[f64; 6]>,
}

/// The paper's mechanism, rays, actuation error and loop settings, as constants.
const LINK_MM: f64 = 164.0;
const PLATFORM_RADIUS_MM: f64 = 34.89;
const BASE_RADIUS_MM: f64 = 150.0;
const SOURCE_DISTANCE_MM: f64 = 300.0;
const JOINT_LIMIT_MM: f64 = 30.0;
const TARGETS_MM: [[f64; 2]; 4] = [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]];
const PSD_HALF_SIZE_MM: f64 = 10.0;
const ETA: f64 = 0.02;
const SIGMA_MM: f64 = 0.0333e-3;
const TOLERANCE_MM: f64 = 0.00012;
const TOLERANCE_DEG: f64 = 0.00035;
const MAX_ITERATIONS: usize = 10;
/// FK Newton: step tolerance (rad) and iteration limit.
const FK_STEP_TOL: f64 = 1e-14;
const FK_MAX_ITERATIONS: usize = 30;
/// Cosine-law Newton: step tolerance (mm) and iteration limit.
const COSINE_STEP_TOL_MM: f64 = 1e-11;
const COSINE_MAX_ITERATIONS: usize = 40;
/// Relative pivot threshold of the 3x3 eliminations (the library's `PIVOT_RTOL`).
const PIVOT_RTOL: f64 = 1e-13;
/// Largest Newton step (rad) over which FK carries an angle's sine and cosine by the angle-sum
/// formulas with the step's Taylor polynomials (exact to rounding: the first term left out is
/// below 3e-22 of the step); a larger step calls `sin_cos` on the new angle.
const FK_ROTATE_MAX_RAD: f64 = 1e-2;
/// The shared lengths' agreement and the readings' consistency (mm), for exact readings.
const AGREEMENT_TOL_MM: f64 = 1e-6;
/// Reading residuals (mm) above which the library repairs or polishes an exact-reading estimate.
const LOOSE_RESIDUAL_MM: f64 = 1e-10;
const POLISH_RESIDUAL_MM: f64 = 1e-12;
/// The library polishes an estimate whose PSD normal is within this angle of the mean ray.
const FACE_ON_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// The constants of one set-up, computed once (outside any trial).
#[derive(Clone, Copy, Debug)]
pub struct Floor {
    cos_theta: V3,
    sin_theta: V3,
    edge_sq: f64,
    home_height: f64,
    home_det_sign: f64,
    face_on_cos: f64,
}

/// A trial's aim: unit ray directions, their lengths at the desired pose, their mean direction.
struct Aim {
    u: [V3; 4],
    length: [f64; 4],
    mean: V3,
}

/// `phi_i.sin_cos()` of the three revolute angles.
type Trig = [(f64, f64); 3];

/// FK's warm start: the last root's angles and their sines and cosines.
struct Warm {
    phi: V3,
    trig: Trig,
}

impl Floor {
    /// The paper's set-up (`Localizer::paper()`).
    pub fn paper() -> Floor {
        let theta = [
            0.0,
            2.0 * std::f64::consts::PI / 3.0,
            4.0 * std::f64::consts::PI / 3.0,
        ];
        let home_phi = ((BASE_RADIUS_MM - PLATFORM_RADIUS_MM) / LINK_MM).acos();
        let mut f = Floor {
            cos_theta: theta.map(f64::cos),
            sin_theta: theta.map(f64::sin),
            edge_sq: (PLATFORM_RADIUS_MM * 3f64.sqrt()).powi(2),
            home_height: LINK_MM * home_phi.sin(),
            home_det_sign: 1.0,
            face_on_cos: FACE_ON_RAD.cos(),
        };
        let (_, jac, _) = f.constraints(&[0.0; 6], &[home_phi.sin_cos(); 3]);
        f.home_det_sign = det(&jac).signum();
        f
    }

    /// One trial from `start` to `desired` (mm, deg; the platform frame's world pose), drawing
    /// the actuation noise from `rng`.
    pub fn trial<R: Rng + ?Sized>(
        &self,
        start: &[f64; 6],
        desired: &[f64; 6],
        rng: &mut R,
    ) -> FloorResult {
        let mut result = FloorResult {
            outcome: FloorOutcome::IterationLimit,
            iterations: 0,
            final_offset: None,
        };
        let (desired_rot, desired_trans) = pose_to_frame(desired);
        let (Some((mut q, _)), Some((q_desired, trig_desired))) = (
            self.inverse(&pose_to_frame(start)),
            self.inverse(&(desired_rot, desired_trans)),
        ) else {
            result.outcome = FloorOutcome::PoseUnreachable;
            return result;
        };
        let aim = aim(&desired_rot, &desired_trans);
        let mut believed = q;
        let mut warm = Warm {
            phi: trig_desired.map(|(s, _)| s.asin()),
            trig: trig_desired,
        };
        for k in 1..=MAX_ITERATIONS {
            for j in 0..6 {
                let z: f64 = StandardNormal.sample(rng);
                q[j] += (1.0 + ETA) * (q_desired[j] - believed[j]) + SIGMA_MM * z;
            }
            if q.iter().any(|v| !(v.abs() <= JOINT_LIMIT_MM)) {
                result.outcome = FloorOutcome::JointLimitExceeded { iteration: k };
                return result;
            }
            let (est_rot, est_trans, offset) = match self.measure(&q, &mut warm, &aim, desired, k) {
                Ok(found) => found,
                Err(outcome) => {
                    result.outcome = outcome;
                    return result;
                }
            };
            result.iterations = k;
            result.final_offset = Some(offset);
            if offset[..3].iter().all(|v| v.abs() <= TOLERANCE_MM)
                && offset[3..].iter().all(|v| v.abs() <= TOLERANCE_DEG)
            {
                result.outcome = FloorOutcome::Converged { at: k };
                return result;
            }
            if k == MAX_ITERATIONS {
                break;
            }
            match self.inverse(&(est_rot, est_trans)) {
                Some((ik, _)) => believed = ik,
                None => {
                    result.outcome = FloorOutcome::CorrectionUnreachable { iteration: k };
                    return result;
                }
            }
        }
        result
    }

    /// Measurement `k` at joints `q`: FK from `warm` (updated), the readings, the estimate's
    /// world PSD frame and its offset from `desired`.
    fn measure(
        &self,
        q: &[f64; 6],
        warm: &mut Warm,
        aim: &Aim,
        desired: &[f64; 6],
        k: usize,
    ) -> Result<(M3, V3, [f64; 6]), FloorOutcome> {
        let points = self
            .forward(q, warm)
            .ok_or(FloorOutcome::FkFailed { iteration: k })?;
        let (rot, trans) = world_from_platform(&self.centroid_frame(&points), self.home_height);
        let mut readings = [[0.0; 2]; 4];
        for i in 0..4 {
            readings[i] = psd_hit(&rot, &trans, &aim.u[i])
                .filter(|r| r[0].abs() <= PSD_HALF_SIZE_MM && r[1].abs() <= PSD_HALF_SIZE_MM)
                .ok_or(FloorOutcome::PsdMiss { iteration: k })?;
        }
        estimate(aim, &readings, self.face_on_cos, desired)
            .map_err(|why| FloorOutcome::NeedsLibrary { iteration: k, why })
    }

    /// Closed-form IK (Eq. A6-A9) of a world platform frame: the joints and the sines and
    /// cosines of the angles `phi` (`cos = sqrt((1 - sin)(1 + sin))`, no `asin`), or `None` off
    /// the working branch.
    fn inverse(&self, (rot, trans): &(M3, V3)) -> Option<([f64; 6], Trig)> {
        // root_from_centroid = root_from_world * world_from_platform * platform_from_centroid,
        // with world (x, y, z) = root (-y, x, z) + (0, d + Rp/2, -z0) and
        // centroid (x, y, z) = platform (-y, x, z) + (-Rp/2, 0, 0).
        let rp = PLATFORM_RADIUS_MM;
        let t = [
            trans[0],
            trans[1] - (SOURCE_DISTANCE_MM + rp / 2.0),
            trans[2] + self.home_height,
        ];
        // root_from_platform's origin and first two columns, row by row: root (x, y, z) =
        // world (y, -x, z) after the source offset.
        let root = [
            [t[1], rot[1][0], rot[1][1]],
            [-t[0], -rot[0][0], -rot[0][1]],
            [t[2], rot[2][0], rot[2][1]],
        ];
        let mut joints = [0.0; 6];
        let mut trig = [(0.0, 0.0); 3];
        for i in 0..3 {
            let (c, s) = (self.cos_theta[i], self.sin_theta[i]);
            // Platform joint i (Eq. A9) in the platform frame: with the centroid's
            // (Rp c, Rp s, 0), platform (x, y) = (-centroid y, centroid x + Rp/2).
            let jp = [-rp * s, rp * c + rp / 2.0];
            let mut p = [0.0; 3];
            for r in 0..3 {
                p[r] = root[r][0] + root[r][1] * jp[0] + root[r][2] * jp[1];
            }
            let loc = [c * p[0] + s * p[1], -s * p[0] + c * p[1], p[2]];
            let sin_phi = loc[2] / LINK_MM;
            if !(sin_phi > 0.0 && sin_phi < 1.0) {
                return None;
            }
            let cos_phi = ((1.0 - sin_phi) * (1.0 + sin_phi)).sqrt();
            trig[i] = (sin_phi, cos_phi);
            joints[i] = loc[1];
            joints[3 + i] = loc[0] - BASE_RADIUS_MM + LINK_MM * cos_phi;
        }
        Some((joints, trig))
    }

    /// Eq. A10's residuals for pairs (1,2), (2,3), (1,3), their Jacobian in `phi` (row-major),
    /// and the three spherical joints in the root frame (Eq. A7), from `trig[i] = phi_i.sin_cos()`.
    fn constraints(&self, q: &[f64; 6], trig: &Trig) -> (V3, M3, [V3; 3]) {
        let mut p = [[0.0; 3]; 3];
        let mut dp = [[0.0; 3]; 3];
        for i in 0..3 {
            let (sp, cp) = trig[i];
            let (c, s) = (self.cos_theta[i], self.sin_theta[i]);
            let a = BASE_RADIUS_MM + q[3 + i] - LINK_MM * cp;
            let da = LINK_MM * sp;
            p[i] = [c * a - s * q[i], s * a + c * q[i], LINK_MM * sp];
            dp[i] = [c * da, s * da, LINK_MM * cp];
        }
        let mut f = [0.0; 3];
        let mut jac = [[0.0; 3]; 3];
        for (row, (i, j)) in [(0, 1), (1, 2), (0, 2)].into_iter().enumerate() {
            let d = sub(&p[i], &p[j]);
            f[row] = dot(&d, &d) - self.edge_sq;
            jac[row][i] = 2.0 * dot(&d, &dp[i]);
            jac[row][j] = -2.0 * dot(&d, &dp[j]);
        }
        (f, jac, p)
    }

    /// FK's Newton on Eq. A10 from `warm` (the last root's angles with their sines and cosines;
    /// updated on success): the spherical joints at the root, or `None` (not converged, singular,
    /// or not the working mode connected to home). Each step carries the sines and cosines along
    /// (`rotate`), so a warm solve calls no `sin_cos`. Stops as `newton` does.
    fn forward(&self, q: &[f64; 6], warm: &mut Warm) -> Option<[V3; 3]> {
        let floor = 8.0 * f64::EPSILON * self.edge_sq;
        let (mut x, mut trig) = (warm.phi, warm.trig);
        for _ in 0..FK_MAX_ITERATIONS {
            let (f, jac, points) = self.constraints(q, &trig);
            let residual = f[0].abs().max(f[1].abs()).max(f[2].abs());
            if !residual.is_finite() {
                return None;
            }
            let step = if residual <= floor {
                None
            } else {
                let step = Lu3::factor(&jac)?.solve(&f);
                for k in 0..3 {
                    x[k] -= step[k];
                    trig[k] = rotate(trig[k], step[k], x[k]);
                }
                let size = step[0].abs().max(step[1].abs()).max(step[2].abs());
                if !size.is_finite() {
                    return None;
                }
                Some(size)
            };
            let (jac, points) = match step {
                None => (jac, points),
                Some(size) if size <= FK_STEP_TOL => {
                    let (_, jac, points) = self.constraints(q, &trig);
                    (jac, points)
                }
                Some(_) => continue,
            };
            let working = x
                .iter()
                .all(|&p| p > 0.0 && p < std::f64::consts::FRAC_PI_2)
                && det(&jac) * self.home_det_sign > 0.0;
            return working.then(|| {
                *warm = Warm { phi: x, trig };
                points
            });
        }
        None
    }

    /// `root_from_centroid` from the spherical joints (Eq. A11-A15).
    fn centroid_frame(&self, p: &[V3; 3]) -> (M3, V3) {
        let l = self.edge_sq.sqrt();
        let c = scale(&add(&add(&p[0], &p[1]), &p[2]), 1.0 / 3.0);
        let r1 = scale(&sub(&p[0], &c), 3f64.sqrt() / l);
        let r2 = scale(&sub(&p[1], &p[2]), 1.0 / l);
        let r3 = cross(&r1, &r2);
        (from_columns(&r1, &r2, &r3), c)
    }
}

/// `world_from_platform` from `root_from_centroid`: world = root (-y, x, z) + (0, d + Rp/2, -z0)
/// composed with centroid_from_platform = [Rz(-90 deg) | (-Rp/2, 0, 0)].
fn world_from_platform((rc, c): &(M3, V3), home_height: f64) -> (M3, V3) {
    let rp = PLATFORM_RADIUS_MM;
    // Root-frame platform axes: x_P = -y_C, y_P = x_C, z_P = z_C; origin c - (Rp/2) x_C.
    let mut rot = [[0.0; 3]; 3];
    let mut o = [0.0; 3];
    for r in 0..3 {
        let row = [-rc[r][1], rc[r][0], rc[r][2]];
        let orig = c[r] - rp / 2.0 * rc[r][0];
        // World row 0 = -root row 1, row 1 = root row 0, row 2 = root row 2.
        let w = match r {
            0 => 1,
            1 => 0,
            _ => 2,
        };
        let sign = if r == 1 { -1.0 } else { 1.0 };
        rot[w] = row.map(|v| sign * v);
        o[w] = sign * orig;
    }
    o[1] += SOURCE_DISTANCE_MM + rp / 2.0;
    o[2] -= home_height;
    (rot, o)
}

/// The rays aimed at the targets of the desired PSD frame.
fn aim(rot: &M3, trans: &V3) -> Aim {
    let mut u = [[0.0; 3]; 4];
    let mut length = [0.0; 4];
    let mut sum = [0.0; 3];
    for (i, t) in TARGETS_MM.iter().enumerate() {
        let w = add(&mulv(rot, &[t[0], 0.0, t[1]]), trans);
        length[i] = dot(&w, &w).sqrt();
        u[i] = scale(&w, 1.0 / length[i]);
        sum = add(&sum, &u[i]);
    }
    let mean = scale(&sum, 1.0 / dot(&sum, &sum).sqrt());
    Aim { u, length, mean }
}

/// The PSD coordinates `(x, z)` where the ray `t u` (t > 0) meets the PSD plane (its x-z plane).
fn psd_hit(rot: &M3, trans: &V3, u: &V3) -> Option<[f64; 2]> {
    let n = [rot[0][1], rot[1][1], rot[2][1]];
    let t = dot(&n, trans) / dot(&n, u);
    if !(t > 0.0 && t.is_finite()) {
        return None;
    }
    let local = tmulv(rot, &sub(&scale(u, t), trans));
    Some([local[0], local[2]])
}

/// The paper's estimator on exact readings (Eq. 3-11): the estimated world PSD (= platform)
/// frame and its offset from `desired`, or where the library would leave the plain recipe (every
/// failure of the recipe is one: the library repairs it first).
fn estimate(
    aim: &Aim,
    r: &[[f64; 2]; 4],
    face_on_cos: f64,
    desired: &[f64; 6],
) -> Result<(M3, V3, [f64; 6]), Bail> {
    let a = cosine_law(aim, r, [0, 1, 2]).ok_or(Bail::CosineLaw)?;
    let b = cosine_law(aim, r, [0, 2, 3]).ok_or(Bail::CosineLaw)?;
    if !((a[0] - b[0]).abs().max((a[2] - b[1]).abs()) <= AGREEMENT_TOL_MM) {
        return Err(Bail::SystemsDisagree);
    }
    // Eq. 9 on rays 1-3: [x_Li, z_Li, 1] (r_k1, r_k3, t_k) = (d_i u_i)_k for each world axis k.
    let rows = [0, 1, 2].map(|i| [r[i][0], r[i][1], 1.0]);
    let hits = [0, 1, 2].map(|i| scale(&aim.u[i], a[i]));
    let lu9 = Lu3::factor(&rows).ok_or(Bail::Repair)?;
    let x = [0, 1, 2].map(|k| lu9.solve(&[hits[0][k], hits[1][k], hits[2][k]]));
    if !x.iter().flatten().all(|v| v.is_finite()) {
        return Err(Bail::Repair);
    }
    // Column k of the solution holds (r_k1, r_k3, t_k).
    let (c1, c3, t) = (
        [x[0][0], x[1][0], x[2][0]],
        [x[0][1], x[1][1], x[2][1]],
        [x[0][2], x[1][2], x[2][2]],
    );
    let raw = from_columns(&c1, &cross(&c3, &c1), &c3); // Eq. 10
    let (gamma, beta, alpha) = to_euler(&raw); // Eq. 11
    let rot = from_euler(gamma, beta, alpha);
    let residual = reading_residual(aim, r, &rot, &t);
    if !(residual <= LOOSE_RESIDUAL_MM) {
        return Err(Bail::Repair);
    }
    let n = [rot[0][1], rot[1][1], rot[2][1]];
    if residual > POLISH_RESIDUAL_MM {
        return Err(Bail::Polish);
    }
    if dot(&n, &aim.mean).abs() >= face_on_cos * norm(&n) {
        return Err(Bail::FacesSource);
    }
    let pose = [t[0], t[1], t[2], gamma, beta, alpha];
    let mut offset = [0.0; 6];
    for i in 0..6 {
        offset[i] = if i < 3 {
            pose[i] - desired[i]
        } else {
            wrap_deg(pose[i].to_degrees() - desired[i])
        };
    }
    Ok((rot, t, offset))
}

/// One cosine-law system on rays `rays` (pairs ab, bc, ac), cancellation-free:
/// `(d_i - d_j)^2 + d_i d_j |u_i - u_j|^2 = e_ij^2`, by Newton from the desired lengths; a root
/// with every length positive, or `None`.
fn cosine_law(aim: &Aim, r: &[[f64; 2]; 4], rays: [usize; 3]) -> Option<V3> {
    let mut chord_sq = [0.0; 3];
    let mut e_sq = [0.0; 3];
    for (k, (i, j)) in [(0, 1), (1, 2), (0, 2)].into_iter().enumerate() {
        let (a, b) = (rays[i], rays[j]);
        let du = sub(&aim.u[a], &aim.u[b]);
        chord_sq[k] = dot(&du, &du);
        e_sq[k] = (r[a][0] - r[b][0]).powi(2) + (r[a][1] - r[b][1]).powi(2); // Eq. 3
    }
    let eval = |d: &V3| {
        let mut g = [0.0; 3];
        let mut jac = [[0.0; 3]; 3];
        for (k, (i, j)) in [(0, 1), (1, 2), (0, 2)].into_iter().enumerate() {
            let diff = d[i] - d[j];
            g[k] = diff * diff + d[i] * d[j] * chord_sq[k] - e_sq[k];
            jac[k][i] = 2.0 * diff + d[j] * chord_sq[k];
            jac[k][j] = -2.0 * diff + d[i] * chord_sq[k];
        }
        (g, jac)
    };
    let floor = 8.0 * f64::EPSILON * e_sq.iter().fold(1.0f64, |m, v| m.max(*v));
    let start = rays.map(|k| aim.length[k]);
    let d = newton(
        start,
        eval,
        floor,
        COSINE_STEP_TOL_MM,
        COSINE_MAX_ITERATIONS,
    )?;
    d.iter().all(|&v| v > 0.0).then_some(d)
}

/// Newton on three equations from `x`, a fresh factorization per step: stops when the largest
/// residual is at most `floor` or a step is at most `step_tol`; the root, or `None` (singular
/// Jacobian, not finite, iteration limit). (Chord steps, the library's reuse of an earlier
/// solve's factors, cost this kernel more evaluations than the factorizations they save.)
fn newton(
    mut x: V3,
    eval: impl Fn(&V3) -> (V3, M3),
    floor: f64,
    step_tol: f64,
    max_iterations: usize,
) -> Option<V3> {
    for _ in 0..max_iterations {
        let (f, jac) = eval(&x);
        let residual = f[0].abs().max(f[1].abs()).max(f[2].abs());
        if !residual.is_finite() {
            return None;
        }
        if residual <= floor {
            return Some(x);
        }
        let step = Lu3::factor(&jac)?.solve(&f);
        let size = step[0].abs().max(step[1].abs()).max(step[2].abs());
        for k in 0..3 {
            x[k] -= step[k];
        }
        if !size.is_finite() {
            return None;
        }
        if size <= step_tol {
            return Some(x);
        }
    }
    None
}

/// The LU factors of a 3x3 matrix by Gaussian elimination with partial pivoting, unrolled: the
/// row order, the multipliers and `U` (row-major upper triangle).
#[derive(Clone, Copy, Debug)]
struct Lu3 {
    perm: [usize; 3],
    l: [f64; 3],
    u: [f64; 6],
}

impl Lu3 {
    /// The factors of `a` (row-major), or `None` when a pivot is below `PIVOT_RTOL` times the
    /// largest entry of `a` (or not finite).
    fn factor(a: &M3) -> Option<Lu3> {
        // The largest |entry| by plain comparisons (one `maxsd` each; a NaN entry is skipped as
        // `f64::max` skips it, and then fails the pivot test or the caller's finiteness test).
        let mut scale = 0.0f64;
        for row in a {
            for v in row {
                let v = v.abs();
                scale = if v > scale { v } else { scale };
            }
        }
        if !(scale.is_finite() && scale > 0.0) {
            return None;
        }
        let tol = PIVOT_RTOL * scale;
        // First column: the largest entry (the first of equals) leads.
        let mut p0 = 0;
        if a[1][0].abs() > a[p0][0].abs() {
            p0 = 1;
        }
        if a[2][0].abs() > a[p0][0].abs() {
            p0 = 2;
        }
        let (r1, r2) = match p0 {
            0 => (1, 2),
            1 => (0, 2),
            _ => (1, 0),
        };
        let pivot0 = a[p0][0];
        if !(pivot0.abs() > tol) {
            return None;
        }
        let l1 = a[r1][0] / pivot0;
        let l2 = a[r2][0] / pivot0;
        let mut b = [a[r1][1] - l1 * a[p0][1], a[r1][2] - l1 * a[p0][2]];
        let mut c = [a[r2][1] - l2 * a[p0][1], a[r2][2] - l2 * a[p0][2]];
        let (mut perm, mut l) = ([p0, r1, r2], [l1, l2, 0.0]);
        if c[0].abs() > b[0].abs() {
            std::mem::swap(&mut b, &mut c);
            perm.swap(1, 2);
            l.swap(0, 1);
        }
        if !(b[0].abs() > tol) {
            return None;
        }
        let l21 = c[0] / b[0];
        let u22 = c[1] - l21 * b[1];
        if !(u22.abs() > tol) {
            return None;
        }
        l[2] = l21;
        Some(Lu3 {
            perm,
            l,
            u: [a[p0][0], a[p0][1], a[p0][2], b[0], b[1], u22],
        })
    }

    /// `x` with `A x = rhs`.
    fn solve(&self, rhs: &V3) -> V3 {
        let (u, l) = (&self.u, &self.l);
        let y0 = rhs[self.perm[0]];
        let y1 = rhs[self.perm[1]] - l[0] * y0;
        let y2 = rhs[self.perm[2]] - l[1] * y0 - l[2] * y1;
        let x2 = y2 / u[5];
        let x1 = (y1 - u[4] * x2) / u[3];
        let x0 = (y0 - u[1] * x1 - u[2] * x2) / u[0];
        [x0, x1, x2]
    }
}

/// Largest difference (mm) between a reading and the hit the PSD frame `(rot, t)` predicts.
fn reading_residual(aim: &Aim, r: &[[f64; 2]; 4], rot: &M3, t: &V3) -> f64 {
    let n = [rot[0][1], rot[1][1], rot[2][1]];
    let along = dot(&n, t);
    let mut worst = 0.0f64;
    for i in 0..4 {
        let local = tmulv(rot, &sub(&scale(&aim.u[i], along / dot(&n, &aim.u[i])), t));
        worst = worst
            .max((local[0] - r[i][0]).abs())
            .max((local[2] - r[i][1]).abs());
    }
    worst
}

/// The frame of a pose vector (mm, deg): `R = Rz(alpha) Ry(beta) Rx(gamma)`.
fn pose_to_frame(p: &[f64; 6]) -> (M3, V3) {
    let r = from_euler(p[3].to_radians(), p[4].to_radians(), p[5].to_radians());
    (r, [p[0], p[1], p[2]])
}

/// `Rz(alpha) Ry(beta) Rx(gamma)` (rad).
fn from_euler(gamma: f64, beta: f64, alpha: f64) -> M3 {
    let (sg, cg) = gamma.sin_cos();
    let (sb, cb) = beta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    [
        [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
        [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
        [-sb, cb * sg, cb * cg],
    ]
}

/// Eq. 11: `(gamma, beta, alpha)` (rad) of a rotation (or of Eq. 10's nearly orthonormal one).
fn to_euler(m: &M3) -> (f64, f64, f64) {
    let cb = (m[0][0] * m[0][0] + m[1][0] * m[1][0]).sqrt();
    let beta = (-m[2][0]).atan2(cb);
    if cb == 0.0 {
        return ((-m[1][2]).atan2(m[1][1]), beta, 0.0);
    }
    (m[2][1].atan2(m[2][2]), beta, m[1][0].atan2(m[0][0]))
}

/// An angle difference (deg) wrapped into (-180, 180].
fn wrap_deg(v: f64) -> f64 {
    if v > -180.0 && v <= 180.0 {
        return v;
    }
    let w = v.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// `(sin, cos)` of `phi - step` from `(sin, cos)` of `phi` (`sc`): the angle-sum formulas with the
/// Taylor polynomials of the step's sine and cosine (to the 7th and 8th power) while
/// `|step| <= FK_ROTATE_MAX_RAD`, else `sin_cos` of the new angle `phi_new`.
fn rotate((s, c): (f64, f64), step: f64, phi_new: f64) -> (f64, f64) {
    if !(step.abs() <= FK_ROTATE_MAX_RAD) {
        return phi_new.sin_cos();
    }
    let d2 = step * step;
    let sd = step * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
    // cos(step) - 1, kept apart so that the update adds a small correction to (s, c).
    let cm1 = -d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
    (s + (s * cm1 - c * sd), c + (c * cm1 + s * sd))
}

fn det(m: &M3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

fn from_columns(c1: &V3, c2: &V3, c3: &V3) -> M3 {
    [
        [c1[0], c2[0], c3[0]],
        [c1[1], c2[1], c3[1]],
        [c1[2], c2[2], c3[2]],
    ]
}

fn mulv(m: &M3, v: &V3) -> V3 {
    [dot(&m[0], v), dot(&m[1], v), dot(&m[2], v)]
}

fn tmulv(m: &M3, v: &V3) -> V3 {
    [
        m[0][0] * v[0] + m[1][0] * v[1] + m[2][0] * v[2],
        m[0][1] * v[0] + m[1][1] * v[1] + m[2][1] * v[2],
        m[0][2] * v[0] + m[1][2] * v[1] + m[2][2] * v[2],
    ]
}

fn dot(a: &V3, b: &V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: &V3) -> f64 {
    dot(a, a).sqrt()
}

fn cross(a: &V3, b: &V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn add(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: &V3, b: &V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: &V3, s: f64) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
