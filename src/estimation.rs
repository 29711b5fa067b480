//! The paper's pose estimator (Eq. 2-11): ray lengths from two cosine-law systems, the PSD pose
//! from a linear solve, the platform pose from the PSD pose.
//!
//! With `e_ij` the distance between hits i and j on the PSD (Eq. 3) and `u_i` the ray directions,
//! the ray lengths `d_i` satisfy the cosine law (Eq. 6 for rays 1-2-3, Eq. 7 for rays 1-3-4). The
//! bundle is narrow, so each equation is written without cancellation (`docs/model.md`):
//! `(d_i - d_j)^2 + d_i d_j |u_i - u_j|^2 = e_ij^2`, and solved by Newton (on faer) from the ray
//! lengths at the desired pose. Each triangle alone has two (rarely four) positive roots; the right
//! one is the `(d_1, d_3)` pair both systems share. When that recipe (with its own repairs)
//! finds no shared pair, or its estimate does not reproduce the readings, every root of each
//! system (`estimation/cosine_law.rs`: Grunert's quartic, polished by Newton) is paired and the
//! closest pair that reproduces the readings is taken. The hits `d_i u_i` and their PSD coordinates
//! then give the first and third columns of the PSD's rotation and its position (Eq. 9, three hits
//! or least squares over all four), the second column by a cross product (Eq. 10), the Euler
//! angles (Eq. 11) and the platform pose (Eq. 2).

use crate::geometry::{Isometry, Pose, Rot3, Vec3};
use crate::linalg;
use crate::sensing::{Aim, Readings, SensorNoise, RAYS};

mod cosine_law;
mod ippe;
pub mod ml;

/// Which estimator turns readings into a pose.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Method {
    /// The paper's: two cosine-law systems on four rays, Eq. 9 as configured ([`Eq9Mode`]).
    #[default]
    Paper,
    /// The paper's ray lengths, then Eq. 9 by least squares over every hit.
    PaperLsq,
    /// Maximum likelihood: Levenberg-Marquardt on the PSD-plane residuals of every ray, weighted
    /// by the sensor model, from the paper's estimate and both planar-pose hypotheses ([`ml`]).
    Ml,
}

impl Method {
    /// Every method, in the order summaries list them.
    pub const ALL: [Method; 3] = [Method::Paper, Method::PaperLsq, Method::Ml];

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::PaperLsq => "paper-lsq",
            Method::Ml => "ml",
        }
    }

    /// Position in [`Method::ALL`].
    pub fn index(self) -> usize {
        match self {
            Method::Paper => 0,
            Method::PaperLsq => 1,
            Method::Ml => 2,
        }
    }

    /// The method of a name.
    pub fn from_name(name: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == name)
    }
}

/// How Eq. 9 uses the hits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Eq9Mode {
    /// Rays 1, 2, 3, as in the paper: a square 3x3 system.
    #[default]
    ThreeHits,
    /// Least squares over all four hits (normal equations).
    LeastSquares,
}

/// Settings of the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorConfig {
    /// How Eq. 9 uses the hits.
    pub eq9: Eq9Mode,
    /// Largest `|d_1^A - d_1^B|`, `|d_3^A - d_3^B|` (mm) for the two systems to count as sharing a
    /// root; also the largest difference between a reading and its prediction from the estimate.
    pub agreement_tol_mm: f64,
    /// Also search each system's mirror root when the primary roots agree, and report an
    /// ambiguity when a second shared pair exists (twice the cost; off in the paper's set-up).
    pub exhaustive: bool,
    /// Standard deviation of the reading noise per PSD coordinate (mm) the readings carry: 0 for
    /// exact readings. With noise the tests above widen to gross-error checks (see
    /// [`EstimatorConfig::share_tol_mm`]) and ambiguities are not reported (the closest shared
    /// pair wins).
    pub noise_mm: f64,
}

/// Shared lengths of the two systems may differ by this many `noise_mm`. Under noise the
/// mismatch of the right pair is heavy-tailed (measured over 20,000 random poses at 0.01 and
/// 1 um: median 55, 99th percentile 350-480, largest 900-3400 times the noise), so this is only a
/// gross-error test.
pub const SHARE_NOISE_FACTOR: f64 = 10_000.0;

/// An estimate may miss a reading by this many `noise_mm` before it counts as inconsistent
/// (measured as above: median 2.3, 99th percentile 7-12, largest 17-111 times the noise).
pub const CONSISTENCY_NOISE_FACTOR: f64 = 200.0;

impl EstimatorConfig {
    /// Largest disagreement of the shared lengths `(d_1, d_3)` of Eq. 6 and Eq. 7 (mm).
    pub fn share_tol_mm(&self) -> f64 {
        self.agreement_tol_mm + SHARE_NOISE_FACTOR * self.noise_mm
    }
    /// Whether the mirror roots are searched (exhaustive mode). Not by default under noise
    /// either: the closest of all candidate pairs is more often the mirror than the roots Newton
    /// finds from the desired lengths (5.7% against 0.9% of 20,000 draws at 1 um, random poses).
    pub fn searches_mirrors(&self) -> bool {
        self.exhaustive
    }
    /// The same settings with Eq. 9 by least squares over every hit (`paper-lsq`).
    pub fn least_squares(&self) -> EstimatorConfig {
        EstimatorConfig {
            eq9: Eq9Mode::LeastSquares,
            ..*self
        }
    }
    /// Largest difference between a reading and its prediction from the estimate (mm).
    pub fn consistency_tol_mm(&self) -> f64 {
        self.agreement_tol_mm + CONSISTENCY_NOISE_FACTOR * self.noise_mm
    }
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            eq9: Eq9Mode::ThreeHits,
            agreement_tol_mm: 1e-6,
            exhaustive: false,
            noise_mm: 0.0,
        }
    }
}

/// Which cosine-law system.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum System {
    /// Eq. 6: rays 1, 2, 3.
    Eq6,
    /// Eq. 7: rays 1, 3, 4.
    Eq7,
}

impl System {
    /// The paper's equation, for messages: `Eq. 6` or `Eq. 7`.
    pub fn equation(self) -> &'static str {
        match self {
            System::Eq6 => "Eq. 6",
            System::Eq7 => "Eq. 7",
        }
    }
}

/// Why the estimator gave no pose.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum EstimationError {
    /// Newton on a cosine-law system did not converge.
    #[error(
        "Newton on the cosine-law system of {} did not converge (residual {residual:.1e} mm^2)",
        .system.equation()
    )]
    NotConverged {
        /// Which system.
        system: System,
        /// Largest residual (mm^2) at the end.
        residual: f64,
    },
    /// A cosine-law system converged to a root with a non-positive ray length.
    #[error(
        "the cosine-law system of {} converged to a root with a non-positive ray length",
        .system.equation()
    )]
    NoAdmissibleRoot {
        /// Which system.
        system: System,
    },
    /// A cosine-law Jacobian was singular (the two roots merged).
    #[error(
        "the Jacobian of the cosine-law system of {} is singular (two roots merged)",
        .system.equation()
    )]
    SingularSystem {
        /// Which system.
        system: System,
    },
    /// No root of Eq. 6 shares its `(d_1, d_3)` with a root of Eq. 7.
    #[error(
        "no root of Eq. 6 shares its ray lengths (d1, d3) with a root of Eq. 7 \
         (smallest mismatch {mismatch_mm:.3e} mm)"
    )]
    SystemsDisagree {
        /// Smallest mismatch found (mm).
        mismatch_mm: f64,
    },
    /// Two different shared pairs exist.
    #[error(
        "Eq. 6 and Eq. 7 share two different pairs of ray lengths (d1, d3) \
         (runner-up mismatch {mismatch_mm:.3e} mm)"
    )]
    Ambiguous {
        /// Mismatch of the runner-up pair (mm).
        mismatch_mm: f64,
    },
    /// Eq. 9 is singular (hits collinear).
    #[error("Eq. 9 is singular (the PSD hits are collinear)")]
    SingularEq9,
    /// The estimated PSD pose does not reproduce every reading (a wrong root slipped through).
    #[error(
        "the estimated PSD pose does not reproduce the readings \
         (largest difference {residual_mm:.3e} mm)"
    )]
    Inconsistent {
        /// Largest difference between a reading and its prediction (mm).
        residual_mm: f64,
    },
    /// The readings or directions are not finite.
    #[error("the readings or ray directions are not finite")]
    NonFinite,
    /// The maximum-likelihood fit had no usable start (the paper's estimate failed and the
    /// planar-pose hypotheses did not exist).
    #[error(
        "the maximum-likelihood fit has no start (the paper's estimate failed and no \
         planar-pose hypothesis exists)"
    )]
    NoStart,
}

impl EstimationError {
    /// Whether the complete root set may repair it: a failure of the recipe's root finding, two
    /// shared pairs it cannot tell apart (near a merge of two roots they are microns apart), or a
    /// wrong root caught by the consistency check (not bad input or collinear hits).
    fn is_repairable(&self) -> bool {
        matches!(
            self,
            EstimationError::NotConverged { .. }
                | EstimationError::NoAdmissibleRoot { .. }
                | EstimationError::SingularSystem { .. }
                | EstimationError::SystemsDisagree { .. }
                | EstimationError::Ambiguous { .. }
                | EstimationError::Inconsistent { .. }
        )
    }
}

/// An estimate of the platform pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The platform pose in the world (mm, deg).
    pub pose: Pose,
    /// `world_from_psd` as estimated (rebuilt from the Euler angles, so orthonormal).
    pub world_from_psd: Isometry,
    /// Ray lengths (mm): rays 1-3 from Eq. 6, ray 4 from Eq. 7.
    pub lengths_mm: [f64; RAYS],
    /// `max(|d_1^A - d_1^B|, |d_3^A - d_3^B|)` of the chosen pair (mm).
    pub mismatch_mm: f64,
}

const NEWTON_MAX_ITERATIONS: usize = 40;
const NEWTON_STEP_TOL_MM: f64 = 1e-11;

/// The rays of each triangle, in the order `(a, b, c)`; equations on pairs (a,b), (b,c), (a,c).
const TRIANGLES: [(System, [usize; 3]); 2] = [(System::Eq6, [0, 1, 2]), (System::Eq7, [0, 2, 3])];

/// Squared chord `|u_i - u_j|^2` and squared hit distance `e_ij^2` for one triangle's pairs.
struct Triangle {
    rays: [usize; 3],
    chord_sq: [f64; 3],
    e_sq: [f64; 3],
}

const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (0, 2)];

impl Triangle {
    fn new(rays: [usize; 3], aim: &Quad, r: &QuadReadings) -> Triangle {
        let mut chord_sq = [0.0; 3];
        let mut e_sq = [0.0; 3];
        for (k, &(i, j)) in PAIRS.iter().enumerate() {
            let (a, b) = (rays[i], rays[j]);
            chord_sq[k] = (aim.directions[a] - aim.directions[b]).norm_sq();
            e_sq[k] = (r[a][0] - r[b][0]).powi(2) + (r[a][1] - r[b][1]).powi(2);
            // Eq. 3
        }
        Triangle {
            rays,
            chord_sq,
            e_sq,
        }
    }

    /// Residuals and row-major Jacobian of the cancellation-free cosine law at `d`.
    fn eval(&self, d: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
        cosine_law::eval(&self.chord_sq, &self.e_sq, d)
    }

    /// Newton from `start` and the Jacobian factors `lu` of an earlier solve (`None`: cold),
    /// which it updates; a root with every length positive.
    fn solve(
        &self,
        system: System,
        start: [f64; 3],
        lu: &mut Option<linalg::Lu3>,
    ) -> Result<[f64; 3], EstimationError> {
        let eval = |d: &[f64; 3]| self.eval(d);
        match linalg::newton3(
            start,
            eval,
            self.residual_floor(),
            NEWTON_STEP_TOL_MM,
            NEWTON_MAX_ITERATIONS,
            lu,
        ) {
            Ok(root) => admissible(system, root.x),
            Err(linalg::NewtonFailure::Singular { .. }) => {
                Err(EstimationError::SingularSystem { system })
            }
            Err(linalg::NewtonFailure::NotConverged { residual, .. }) => {
                Err(EstimationError::NotConverged { system, residual })
            }
        }
    }

    /// Rounding level of the residuals (mm^2): below it Newton cannot improve the root.
    fn residual_floor(&self) -> f64 {
        residual_floor(&self.e_sq)
    }

    /// A start for the other (mirror) root: the plane through the root's hits, reflected about
    /// the triangle's mean ray, intersected with the rays.
    fn mirror_start(&self, aim: &Quad, root: &[f64; 3]) -> [f64; 3] {
        let u = self.rays.map(|r| aim.directions[r]);
        let p = [0, 1, 2].map(|k| u[k] * root[k]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
        let m = (u[0] + u[1] + u[2]).normalized();
        let n2 = m * (2.0 * n.dot(m)) - n;
        let g = (p[0] + p[1] + p[2]) * (1.0 / 3.0);
        let along = n2.dot(g);
        u.map(|uk| along / n2.dot(uk))
    }
}

/// An estimator's warm start: the Jacobian factors of the two cosine-law systems, carried from one
/// estimate to the next of the same trial (the readings change little between measurements), so
/// Newton usually needs no new factorization. Results do not depend on it beyond rounding.
#[derive(Clone, Copy, Debug, Default)]
pub struct EstimatorWarm {
    triangles: [Option<linalg::Lu3>; 2],
}

/// An estimator: the method, its settings, the sensor model the maximum-likelihood fit weights
/// by, and where the PSD sits on the platform. [`Estimator::estimate`] is its one call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    /// Which estimator.
    pub method: Method,
    /// Its settings.
    pub config: EstimatorConfig,
    /// The sensor model (weights of the maximum-likelihood fit).
    pub noise: SensorNoise,
    /// `platform_from_psd`, the PSD's mounting.
    pub platform_from_psd: Isometry,
}

/// What one [`Estimator::estimate`] call computed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimates {
    /// The method that ran.
    pub method: Method,
    /// Its estimate.
    pub result: Result<Estimate, EstimationError>,
    /// The paper's estimate the maximum-likelihood fit started from ([`Method::Ml`] only).
    pub paper_start: Option<Result<Estimate, EstimationError>>,
}

impl Estimates {
    /// Per method of [`Method::ALL`], the estimates this call made (`None` for a method it did not
    /// run).
    pub fn by_method(&self) -> [Option<Result<Estimate, EstimationError>>; 3] {
        let mut out = [None; 3];
        out[self.method.index()] = Some(self.result);
        if let Some(p) = self.paper_start {
            out[Method::Paper.index()] = Some(p);
        }
        out
    }
}

impl Estimator {
    /// The same estimator with another method.
    pub fn with_method(self, method: Method) -> Estimator {
        Estimator { method, ..self }
    }

    /// Estimates the platform pose from the readings of rays aimed by `aim` (Eq. 2-11, or the
    /// maximum-likelihood fit started from the paper's estimate), from the warm start `warm`
    /// (updated).
    pub fn estimate(&self, aim: &Aim, readings: &Readings, warm: &mut EstimatorWarm) -> Estimates {
        let (pfp, cfg) = (&self.platform_from_psd, &self.config);
        let (result, paper_start) = match self.method {
            Method::Paper => (paper(aim, readings, pfp, cfg, warm), None),
            Method::PaperLsq => (paper(aim, readings, pfp, &cfg.least_squares(), warm), None),
            Method::Ml => {
                let start = paper(aim, readings, pfp, cfg, warm);
                let from = start.as_ref().ok().map(|e| &e.world_from_psd);
                let ml = ml::estimate(aim, readings, pfp, cfg, &self.noise, from);
                (ml, Some(start))
            }
        };
        Estimates {
            method: self.method,
            result,
            paper_start,
        }
    }

    /// The maximum-likelihood fit from the paper's estimate `paper_start` (when it succeeded) and
    /// the planar hypotheses: the second half of [`Method::Ml`]'s [`Estimator::estimate`], for
    /// a study that has the paper's estimate of the same readings already.
    pub fn ml_from(
        &self,
        aim: &Aim,
        readings: &Readings,
        paper_start: &Result<Estimate, EstimationError>,
    ) -> Result<Estimate, EstimationError> {
        let from = paper_start.as_ref().ok().map(|e| &e.world_from_psd);
        ml::estimate(
            aim,
            readings,
            &self.platform_from_psd,
            &self.config,
            &self.noise,
            from,
        )
    }
}

/// The four rays of the paper's estimator (rays 1-4 of Eq. 6-7): their directions, their
/// lengths at the desired pose, and their readings.
#[derive(Clone, Copy, Debug)]
struct Quad {
    directions: [Vec3; RAYS],
    lengths_mm: [f64; RAYS],
}

type QuadReadings = [[f64; 2]; RAYS];

impl Quad {
    fn of(aim: &Aim, readings: &Readings) -> (Quad, QuadReadings) {
        let k = aim.paper_rays;
        (
            Quad {
                directions: k.map(|i| aim.directions[i]),
                lengths_mm: k.map(|i| aim.lengths_mm[i]),
            },
            k.map(|i| readings[i]),
        )
    }
}

/// The paper's recipe (Eq. 2-11) with its repairs, from the warm start `warm`.
fn paper(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
    warm: &mut EstimatorWarm,
) -> Result<Estimate, EstimationError> {
    if !usable(aim, readings) {
        return Err(EstimationError::NonFinite);
    }
    let (quad, quad_readings) = Quad::of(aim, readings);
    let recipe = ray_lengths(&quad, &quad_readings, cfg, warm)
        .and_then(|(d, m)| finish(aim, &quad, readings, platform_from_psd, cfg, d, m));
    let repaired = || repair(aim, &quad, &quad_readings, readings, platform_from_psd, cfg);
    // Each estimate comes with its reading residual (`finish` computed it on its frame).
    let found = match recipe {
        Err(e) if e.is_repairable() => repaired().ok_or(e),
        // Exact readings reproduced only loosely: a root polished where two roots nearly merge.
        Ok((e, loose)) if cfg.noise_mm == 0.0 && loose > LOOSE_EXACT_RESIDUAL_MM => {
            match repaired() {
                Some((r, tight)) if tight < loose => Ok((r, tight)),
                _ => Ok((e, loose)),
            }
        }
        done => done,
    };
    found.map(|(e, residual_mm)| {
        if cfg.noise_mm == 0.0
            && (faces_the_source(aim, &e.world_from_psd) || residual_mm > POLISH_RESIDUAL_MM)
        {
            polished(aim, readings, platform_from_psd, e)
        } else {
            e
        }
    })
}

/// With exact readings, an estimate whose PSD normal lies within this angle (rad, 3 deg) of the
/// mean ray is polished on the readings ([`polished`]).
///
/// Facing the source, the PSD's tilt hardly changes the ray lengths (a tilt `t` changes them by
/// about `t` times the target spacing times the angle off face-on), and a triangle's true root and
/// its mirror merge: the cosine-law roots carry the readings' rounding into the tilt amplified,
/// up to 1.6e-8 deg about 1 deg from face-on (the committed `proptest-regressions/` cases) while
/// the estimate still reproduces every reading to 4e-11 mm. Random poses face the source this
/// closely in about 3% of the estimates (`tests/exact_readings.rs`, default targets), so the
/// polish costs little on average. Under noise the recipe's estimate is returned unchanged.
pub(crate) const FACE_ON_POLISH_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// With exact readings, an estimate that misses a reading by more than this (mm, about 30 times
/// the rounding of a reading) is polished on the readings too: a target triangle nearly collinear
/// makes Eq. 9 carry a root's rounding into the angles (1.4e-8 deg with a random four-point
/// list). Fewer than 1 in 10^4 estimates with the default targets.
const POLISH_RESIDUAL_MM: f64 = 1e-12;

/// Whether the PSD normal of `world_from_psd` is within [`FACE_ON_POLISH_RAD`] of the mean ray.
fn faces_the_source(aim: &Aim, world_from_psd: &Isometry) -> bool {
    let n = world_from_psd.rot.column(1);
    let m = aim.mean_direction();
    n.dot(m).abs() >= FACE_ON_POLISH_RAD.cos() * n.norm() * m.norm()
}

/// An estimate from exact readings refined by Gauss-Newton on the readings themselves
/// ([`ml::polish`]), kept when it reproduces them more closely (the pose the readings determine,
/// to their rounding level); otherwise `e` unchanged. The ray lengths stay the cosine law's.
fn polished(aim: &Aim, readings: &Readings, platform_from_psd: &Isometry, e: Estimate) -> Estimate {
    let Some(p) = ml::polish(aim, readings, &e.world_from_psd) else {
        return e;
    };
    if !(reading_residual(aim, readings, &p) < reading_residual(aim, readings, &e.world_from_psd)) {
        return e;
    }
    let pose = Pose::from_isometry(&p.compose(&platform_from_psd.inverse()));
    if !pose.is_finite() {
        return e;
    }
    Estimate {
        pose,
        world_from_psd: p,
        ..e
    }
}

/// The paper's estimate by its recipe alone, without the complete-root repair of a failure: kept
/// for the bench that prices the repair (`benches/core.rs`); not part of the API.
#[doc(hidden)]
pub fn estimate_without_repair(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
) -> Result<Estimate, EstimationError> {
    if !usable(aim, readings) {
        return Err(EstimationError::NonFinite);
    }
    let (quad, quad_readings) = Quad::of(aim, readings);
    let (d, m) = ray_lengths(&quad, &quad_readings, cfg, &mut EstimatorWarm::default())?;
    finish(aim, &quad, readings, platform_from_psd, cfg, d, m).map(|(e, _)| e)
}

/// With exact readings an estimate that misses a reading by more than this (mm) is checked against
/// the complete root set (a good root reproduces them to about 1e-12 mm).
const LOOSE_EXACT_RESIDUAL_MM: f64 = 1e-10;

/// One reading per ray, every reading and direction finite.
fn usable(aim: &Aim, readings: &Readings) -> bool {
    readings.len() == aim.len()
        && readings.iter().flatten().all(|v| v.is_finite())
        && aim.directions().iter().all(|u| u.is_finite())
}

/// Eq. 9-11 and Eq. 2 from the ray lengths, checked against every reading; with the largest
/// difference between a reading and its prediction (mm).
fn finish(
    aim: &Aim,
    quad: &Quad,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
    lengths_mm: [f64; RAYS],
    mismatch_mm: f64,
) -> Result<(Estimate, f64), EstimationError> {
    let world_from_psd_raw = solve_eq9(aim, quad, &lengths_mm, readings, cfg.eq9)?;
    // Eq. 11, then W_T_Da rebuilt from the Euler angles, then Eq. 2.
    let psd_pose = Pose::from_isometry(&world_from_psd_raw);
    let world_from_psd = psd_pose.to_isometry();
    let residual_mm = reading_residual(aim, readings, &world_from_psd);
    if !(residual_mm <= cfg.consistency_tol_mm()) {
        return Err(EstimationError::Inconsistent { residual_mm });
    }
    let platform = world_from_psd.compose(&platform_from_psd.inverse());
    let pose = Pose::from_isometry(&platform);
    if !pose.is_finite() {
        return Err(EstimationError::NonFinite);
    }
    let estimate = Estimate {
        pose,
        world_from_psd,
        lengths_mm,
        mismatch_mm,
    };
    Ok((estimate, residual_mm))
}

/// Whether an estimate picked the planar mirror solution: its PSD normal is closer to the true
/// normal reflected about the mean ray than to the true normal.
pub fn picks_mirror(aim: &Aim, true_psd: &Isometry, estimated_psd: &Isometry) -> bool {
    let m = aim.mean_direction();
    let n = true_psd.rot.column(1);
    let reflected = m * (2.0 * n.dot(m)) - n;
    let e = estimated_psd.rot.column(1);
    e.dot(reflected) > e.dot(n)
}

/// Ray lengths from Eq. 6 and Eq. 7, disambiguated by the shared `(d_1, d_3)`.
fn ray_lengths(
    aim: &Quad,
    r: &QuadReadings,
    cfg: &EstimatorConfig,
    warm: &mut EstimatorWarm,
) -> Result<([f64; RAYS], f64), EstimationError> {
    let tri = TRIANGLES.map(|(_, rays)| Triangle::new(rays, aim, r));
    let start = |t: &Triangle| t.rays.map(|k| aim.lengths_mm[k]);
    let a = tri[0].solve(System::Eq6, start(&tri[0]), &mut warm.triangles[0]);
    let b = tri[1].solve(System::Eq7, start(&tri[1]), &mut warm.triangles[1]);
    if let (Ok(a), Ok(b)) = (&a, &b) {
        let m = mismatch(a, b);
        if m <= cfg.share_tol_mm() && !cfg.searches_mirrors() {
            return Ok((combine(a, b), m));
        }
    }
    // Search: each system seeded from the plane of the other's root (a shared root gives the
    // whole PSD plane, hence all four lengths), and in exhaustive mode from its own mirror plane.
    let seeded = |t: &Triangle, sys: System, other: &Root, other_rays: [usize; 3]| match other {
        Ok(o) => t.solve(sys, plane_lengths(aim, other_rays, o, t.rays), &mut None),
        Err(e) => Err(*e),
    };
    let mirrored = |t: &Triangle, sys: System, own: &Root| match own {
        Ok(p) if cfg.searches_mirrors() => t.solve(sys, t.mirror_start(aim, p), &mut None),
        Ok(_) => Err(EstimationError::NonFinite),
        Err(e) => Err(*e),
    };
    let (a_seeded, a_mirror) = (
        seeded(&tri[0], System::Eq6, &b, tri[1].rays),
        mirrored(&tri[0], System::Eq6, &a),
    );
    let (b_seeded, b_mirror) = (
        seeded(&tri[1], System::Eq7, &a, tri[0].rays),
        mirrored(&tri[1], System::Eq7, &b),
    );
    let pairs = Pairs::of(&[a, a_seeded, a_mirror], &[b, b_seeded, b_mirror]);
    pairs.decide(aim, r, cfg)
}

/// The pairs of a root of Eq. 6 and one of Eq. 7: the closest (its four lengths and mismatch),
/// the mismatch of the closest distinct runner-up, and the first failure met.
struct Pairs {
    best: Option<([f64; RAYS], f64)>,
    runner_up: f64,
    first_err: Option<EstimationError>,
}

type Root = Result<[f64; 3], EstimationError>;

impl Pairs {
    fn of(ra: &[Root; 3], rb: &[Root; 3]) -> Pairs {
        let mut out = Pairs {
            best: None,
            runner_up: f64::INFINITY,
            first_err: None,
        };
        for x in ra {
            for y in rb {
                match (x, y) {
                    (Ok(x), Ok(y)) => out.add(x, y),
                    (Err(e), _) | (_, Err(e)) => {
                        out.first_err.get_or_insert(*e);
                    }
                }
            }
        }
        out
    }

    fn add(&mut self, x: &[f64; 3], y: &[f64; 3]) {
        let m = mismatch(x, y);
        match self.best {
            Some((bl, bm)) if m >= bm => {
                if !same_root(&bl, &combine(x, y)) {
                    self.runner_up = self.runner_up.min(m);
                }
            }
            Some((bl, bm)) => {
                if !same_root(&bl, &combine(x, y)) {
                    self.runner_up = self.runner_up.min(bm);
                }
                self.best = Some((combine(x, y), m));
            }
            None => self.best = Some((combine(x, y), m)),
        }
    }

    /// The lengths: the closest pair when it shares `(d_1, d_3)` (and is not ambiguous with exact
    /// readings), else the joint system's root.
    fn decide(
        self,
        aim: &Quad,
        r: &QuadReadings,
        cfg: &EstimatorConfig,
    ) -> Result<([f64; RAYS], f64), EstimationError> {
        match self.best {
            None => {
                // Neither system gave a usable pair: the joint system from the desired lengths.
                joint_solve(aim, r, aim.lengths_mm, cfg.share_tol_mm())
                    .map(|d| (d, 0.0))
                    .ok_or(self.first_err.unwrap_or(EstimationError::NonFinite))
            }
            Some((start, m)) if m > cfg.share_tol_mm() => [start, aim.lengths_mm]
                .iter()
                .find_map(|s| joint_solve(aim, r, *s, cfg.share_tol_mm()))
                .map(|d| (d, 0.0))
                .ok_or(EstimationError::SystemsDisagree { mismatch_mm: m }),
            Some(_) if cfg.noise_mm == 0.0 && self.runner_up <= cfg.agreement_tol_mm => {
                Err(EstimationError::Ambiguous {
                    mismatch_mm: self.runner_up,
                })
            }
            Some(found) => Ok(found),
        }
    }
}

/// Lengths of rays 1-4 from a root of Eq. 6 and one of Eq. 7.
fn combine(a: &[f64; 3], b: &[f64; 3]) -> [f64; RAYS] {
    [a[0], a[1], a[2], b[2]]
}

/// Disagreement of the shared `(d_1, d_3)`: in both triangles d_1 is the first unknown and d_3
/// is `rays[2]` of Eq. 6, `rays[1]` of Eq. 7.
fn mismatch(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).abs().max((a[2] - b[1]).abs())
}

/// The repair of a failed recipe (issue 16): every root of each system
/// ([`cosine_law::roots`]); the pairs whose shared lengths agree within
/// [`EstimatorConfig::share_tol_mm`] are tried from the closest. Under noise the first whose
/// estimate reproduces the readings wins (as in the recipe, the closest pair); with exact readings
/// the one that reproduces them best (near a pose where two roots of a triangle merge, both can
/// pass the consistency test, microns apart). No ambiguity is reported: a mirror does not
/// reproduce every reading. The estimate and its reading residual (mm); None when no pair passes.
fn repair(
    aim: &Aim,
    quad: &Quad,
    qr: &QuadReadings,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
) -> Option<(Estimate, f64)> {
    let [ra, rb] = TRIANGLES.map(|(_, rays)| {
        let t = Triangle::new(rays, quad, qr);
        cosine_law::roots(&t.chord_sq, &t.e_sq)
    });
    const MOST: usize = cosine_law::MAX_ROOTS * cosine_law::MAX_ROOTS;
    let mut pairs = [([0.0; RAYS], 0.0); MOST];
    let mut n = 0;
    for a in ra.as_slice() {
        for b in rb.as_slice() {
            let m = mismatch(a, b);
            if m <= cfg.share_tol_mm() {
                pairs[n] = (combine(a, b), m);
                n += 1;
            }
        }
    }
    let pairs = &mut pairs[..n];
    pairs.sort_unstable_by(|x, y| x.1.total_cmp(&y.1));
    let mut found: Option<(Estimate, f64)> = None;
    for &(lengths, m) in pairs.iter() {
        if cfg.noise_mm != 0.0 {
            match finish(aim, quad, readings, platform_from_psd, cfg, lengths, m) {
                Ok(e) => return Some(e),
                Err(_) => continue,
            }
        }
        // Exact readings: also the pair polished on all six pairs of hits, which stay well
        // conditioned where one triangle's two roots merge and its root is accurate to ~1e-8 mm.
        let joint = joint_solve(quad, qr, lengths, cfg.share_tol_mm());
        for lengths in [Some(lengths), joint].into_iter().flatten() {
            let Ok(e) = finish(aim, quad, readings, platform_from_psd, cfg, lengths, m) else {
                continue;
            };
            if found.is_none_or(|(_, best)| e.1 < best) {
                found = Some(e);
            }
        }
    }
    found
}

/// Largest difference (mm) between a reading and the hit predicted by `world_from_psd`.
pub(crate) fn reading_residual(aim: &Aim, readings: &Readings, world_from_psd: &Isometry) -> f64 {
    let n = world_from_psd.rot.column(1);
    let along = n.dot(world_from_psd.trans);
    let mut worst = 0.0f64;
    for (u, r) in aim.directions().iter().zip(readings.iter()) {
        let local = world_from_psd.inverse_transform_point(*u * (along / n.dot(*u)));
        worst = worst
            .max((local.0[0] - r[0]).abs())
            .max((local.0[2] - r[1]).abs());
    }
    worst
}

/// The pairs of Eq. 6 and Eq. 7 together (the shared pair (1, 3) once), and the diagonal (2, 4)
/// that neither uses: without it a mirror configuration can satisfy the other five.
const JOINT_PAIRS: [(usize, usize); 6] = [(0, 1), (1, 2), (0, 2), (2, 3), (0, 3), (1, 3)];

/// The cosine law over all six pairs of hits (Eq. 6 and Eq. 7 together, plus the diagonal (2, 4)),
/// solved for `(d_1 .. d_4)` by Gauss-Newton (normal equations on faer),
/// from the closest pair the separate solves found. Near a pose where a triangle's two roots
/// merge (the PSD nearly square to that triangle's rays) each system alone is ill-conditioned,
/// and the separate roots can disagree by more than the tolerance although the readings are
/// exact; the joint system is not degenerate there. Accepted only when every pair's implied
/// hit distance matches its reading within `tol_mm`.
fn joint_solve(
    aim: &Quad,
    r: &QuadReadings,
    start: [f64; RAYS],
    tol_mm: f64,
) -> Option<[f64; RAYS]> {
    let mut chord_sq = [0.0; 6];
    let mut e = [0.0; 6];
    for (k, &(i, j)) in JOINT_PAIRS.iter().enumerate() {
        chord_sq[k] = (aim.directions[i] - aim.directions[j]).norm_sq();
        e[k] = ((r[i][0] - r[j][0]).powi(2) + (r[i][1] - r[j][1]).powi(2)).sqrt();
    }
    let e_sq = e.map(|v| v * v);
    let floor = residual_floor(&e_sq);
    let mut d = start;
    for _ in 0..NEWTON_MAX_ITERATIONS {
        let mut residual = 0.0f64;
        let mut jtj = [0.0; 16];
        let mut jtg = [0.0; 4];
        for (k, &(i, j)) in JOINT_PAIRS.iter().enumerate() {
            let diff = d[i] - d[j];
            let g = diff * diff + d[i] * d[j] * chord_sq[k] - e_sq[k];
            residual = residual.max(g.abs());
            let mut row = [0.0; 4];
            row[i] = 2.0 * diff + d[j] * chord_sq[k];
            row[j] = -2.0 * diff + d[i] * chord_sq[k];
            for a in 0..4 {
                jtg[a] += row[a] * g;
                for b in 0..4 {
                    jtj[b * 4 + a] += row[a] * row[b];
                }
            }
        }
        if residual <= floor {
            break;
        }
        linalg::solve_in_place(&mut jtj, 4, &mut jtg, 1).ok()?;
        let mut size = 0.0f64;
        for k in 0..4 {
            d[k] -= jtg[k];
            size = size.max(jtg[k].abs());
        }
        if !size.is_finite() {
            return None;
        }
        if size <= NEWTON_STEP_TOL_MM {
            break;
        }
    }
    // Accepted when every pair's implied hit distance matches its reading (also after the
    // iteration limit: near-degenerate poses stall at the rounding level without meeting the
    // step test).
    let consistent = JOINT_PAIRS.iter().enumerate().all(|(k, &(i, j))| {
        let diff = d[i] - d[j];
        let implied = (diff * diff + d[i] * d[j] * chord_sq[k]).max(0.0).sqrt();
        (implied - e[k]).abs() <= tol_mm
    });
    (consistent && d.iter().all(|&v| v > 0.0)).then_some(d)
}

/// Rounding level (mm^2) of cosine-law residuals whose right-hand sides are `e_sq`.
fn residual_floor(e_sq: &[f64]) -> f64 {
    8.0 * f64::EPSILON * e_sq.iter().fold(1.0f64, |m, v| m.max(*v))
}

/// A converged root, if every length is positive.
fn admissible(system: System, d: [f64; 3]) -> Result<[f64; 3], EstimationError> {
    if d.iter().all(|&v| v > 0.0) {
        Ok(d)
    } else {
        Err(EstimationError::NoAdmissibleRoot { system })
    }
}

/// Lengths along `want` rays to the plane through the hits `root` of rays `rays`.
fn plane_lengths(aim: &Quad, rays: [usize; 3], root: &[f64; 3], want: [usize; 3]) -> [f64; 3] {
    let p = [0, 1, 2].map(|k| aim.directions[rays[k]] * root[k]);
    let n = (p[1] - p[0]).cross(p[2] - p[0]);
    let along = n.dot(p[0]);
    want.map(|r| along / n.dot(aim.directions[r]))
}

/// True when two length vectors are the same root (within 1e-7 mm per ray).
fn same_root(a: &[f64; RAYS], b: &[f64; RAYS]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-7)
}

/// Eq. 9: `r_k1 x_Li + r_k3 z_Li + t_k = w_ik` for each world axis k, from three hits (rays 1-3
/// of the paper's four) or by least squares over every hit; then Eq. 10 for the second column.
/// With more than four rays the hits of the others lie where they meet the plane of the
/// least-squares fit to the four.
fn solve_eq9(
    aim: &Aim,
    quad: &Quad,
    lengths_mm: &[f64; RAYS],
    r: &Readings,
    mode: Eq9Mode,
) -> Result<Isometry, EstimationError> {
    let quad_hits = [0, 1, 2, 3].map(|i| quad.directions[i] * lengths_mm[i]); // Eq. 4
    let quad_rows = aim.paper_rays.map(|i| [r[i][0], r[i][1], 1.0]);
    let (a, b) = match mode {
        Eq9Mode::ThreeHits => (
            [quad_rows[0], quad_rows[1], quad_rows[2]],
            [quad_hits[0].0, quad_hits[1].0, quad_hits[2].0],
        ),
        Eq9Mode::LeastSquares if aim.len() == RAYS => {
            linalg::normal_equations3(&quad_rows, &quad_hits.map(|h| h.0))
        }
        Eq9Mode::LeastSquares => {
            let (a4, b4) = linalg::normal_equations3(&quad_rows, &quad_hits.map(|h| h.0));
            let plane = eq9_solve(&a4, &b4)?;
            let n = plane.rot.column(1);
            let along = n.dot(plane.trans);
            let mut rows = [[0.0; 3]; crate::sensing::MAX_RAYS];
            let mut rhs = [[0.0; 3]; crate::sensing::MAX_RAYS];
            for (i, u) in aim.directions().iter().enumerate() {
                rows[i] = [r[i][0], r[i][1], 1.0];
                let q = aim.paper_rays.iter().position(|&k| k == i);
                rhs[i] = match q {
                    Some(q) => quad_hits[q].0,
                    None => (*u * (along / n.dot(*u))).0,
                };
            }
            linalg::normal_equations3(&rows[..aim.len()], &rhs[..aim.len()])
        }
    };
    eq9_solve(&a, &b)
}

/// Solves Eq. 9's 3x3 system `A X = B` (one column of `B` per world axis) and applies Eq. 10.
fn eq9_solve(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> Result<Isometry, EstimationError> {
    // Column-major A and B for faer: A[i][j] at j*3+i.
    let mut am = [0.0; 9];
    let mut bm = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            am[j * 3 + i] = a[i][j];
            bm[j * 3 + i] = b[i][j];
        }
    }
    linalg::solve_in_place(&mut am, 3, &mut bm, 3).map_err(|_| EstimationError::SingularEq9)?;
    // Column k of the solution (world axis k) holds (r_k1, r_k3, t_k).
    let c1 = Vec3::new(bm[0], bm[3], bm[6]);
    let c3 = Vec3::new(bm[1], bm[4], bm[7]);
    let t = Vec3::new(bm[2], bm[5], bm[8]);
    let c2 = c3.cross(c1); // Eq. 10
    Ok(Isometry::new(Rot3::from_columns(c1, c2, c3), t))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensing::Sensing;

    /// The paper's estimate from a cold start.
    fn estimate(
        aim: &Aim,
        readings: &Readings,
        platform_from_psd: &Isometry,
        cfg: &EstimatorConfig,
    ) -> Result<Estimate, EstimationError> {
        paper(
            aim,
            readings,
            platform_from_psd,
            cfg,
            &mut EstimatorWarm::default(),
        )
    }

    fn setup(actual: Pose, desired: Pose) -> (Aim, Readings) {
        let s = Sensing::default();
        let aim = s.aim(&desired.to_isometry());
        let r = s.read(&aim, &actual.to_isometry()).unwrap();
        (aim, r)
    }

    #[test]
    fn exact_readings_give_the_exact_pose() {
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let actual = Pose::new(9.19, 306.12, -10.23, -5.12, 7.15, -2.05);
        let (aim, r) = setup(actual, desired);
        for eq9 in [Eq9Mode::ThreeHits, Eq9Mode::LeastSquares] {
            for exhaustive in [false, true] {
                let cfg = EstimatorConfig {
                    eq9,
                    exhaustive,
                    ..Default::default()
                };
                let e = estimate(&aim, &r, &Isometry::IDENTITY, &cfg).unwrap();
                for i in 0..6 {
                    assert!(
                        (e.pose.0[i] - actual.0[i]).abs() < 1e-9,
                        "{eq9:?} {:?}",
                        e.pose
                    );
                }
            }
        }
    }

    #[test]
    fn mirror_root_is_found_and_rejected() {
        // Start Newton of both systems near the mirror plane: the full search must still land on
        // the shared pair.
        let desired = Pose::new(0.0, 300.0, 0.0, 8.0, 0.0, 6.0);
        let actual = Pose::new(0.1, 300.1, -0.1, 8.1, 0.1, 6.1);
        let (aim, r) = setup(actual, desired);
        let (quad, qr) = Quad::of(&aim, &r);
        let tri = Triangle::new([0, 1, 2], &quad, &qr);
        let truth = tri
            .solve(
                System::Eq6,
                [aim.lengths_mm[0], aim.lengths_mm[1], aim.lengths_mm[2]],
                &mut None,
            )
            .unwrap();
        let mirror = tri
            .solve(System::Eq6, tri.mirror_start(&quad, &truth), &mut None)
            .unwrap();
        assert!(
            (mirror[0] - truth[0]).abs() > 1e-3,
            "mirror {mirror:?} truth {truth:?}"
        );
        let (g, _) = tri.eval(&mirror);
        assert!(g.iter().all(|v| v.abs() < 1e-9));
        let cfg = EstimatorConfig {
            exhaustive: true,
            ..Default::default()
        };
        let e = estimate(&aim, &r, &Isometry::IDENTITY, &cfg).unwrap();
        for i in 0..6 {
            assert!((e.pose.0[i] - actual.0[i]).abs() < 1e-9);
        }
    }

    #[test]
    fn wrong_primary_root_is_repaired_by_the_other_system() {
        // Found in a batch (default experiment, trial 258): the PSD nearly faces the source, the two
        // roots of Eq. 6 are close, and Newton from the desired lengths lands on the wrong one.
        let desired = Pose::new(
            -0.265521467,
            300.428975345,
            -9.499828264,
            -1.804048241,
            4.520404818,
            1.055146282,
        );
        let dx = [
            -0.263803992,
            0.020976907,
            -0.360384408,
            -0.533290339,
            0.096242373,
            -0.002658280,
        ];
        let actual = Pose(std::array::from_fn(|i| desired.0[i] + dx[i]));
        let (aim, r) = setup(actual, desired);
        let (quad, qr) = Quad::of(&aim, &r);
        let tri = Triangle::new([0, 1, 2], &quad, &qr);
        let primary = tri
            .solve(
                System::Eq6,
                [aim.lengths_mm[0], aim.lengths_mm[1], aim.lengths_mm[2]],
                &mut None,
            )
            .unwrap();
        let d1_true = actual.to_isometry().rot.column(1).dot(actual.position_mm())
            / actual.to_isometry().rot.column(1).dot(aim.directions[0]);
        assert!(
            (primary[0] - d1_true).abs() > 0.1,
            "the primary root is the wrong one: {primary:?}"
        );
        let e = estimate(&aim, &r, &Isometry::IDENTITY, &EstimatorConfig::default()).unwrap();
        for i in 0..6 {
            assert!((e.pose.0[i] - actual.0[i]).abs() < 1e-9, "{:?}", e.pose);
        }
    }

    /// Issue 16: with exact readings Newton from the desired lengths, its repairs and the joint
    /// solve all missed the shared root (`SystemsDisagree { mismatch_mm: 0.0240 }`).
    #[test]
    fn exact_readings_with_six_listed_targets_find_the_shared_root() {
        use crate::pprs::Pprs;
        use crate::sensing::Targets;
        let m = Pprs::paper();
        let desired = Pose::new(
            -3.214131625565444,
            289.1516600395274,
            -10.66396281786324,
            -1.0817175195067543,
            8.10995233224972,
            0.9216499856265619,
        );
        let dx = [
            0.0,
            0.0,
            0.0,
            -0.29712159351541334,
            0.0,
            -0.16870907671387378,
        ];
        let actual = Pose(std::array::from_fn(|i| desired.0[i] + dx[i]));
        let s = Sensing::with_targets(Targets::parse("list:-4,-4;4,-4;4,4;-4,4;0,6;6,0").unwrap());
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let r = s
            .read(&aim, &m.world_from_psd(&actual.to_isometry()))
            .unwrap();
        for cfg in [
            EstimatorConfig::default(),
            EstimatorConfig::default().least_squares(),
        ] {
            let e = estimate(&aim, &r, &m.platform_from_psd, &cfg);
            let e = e.unwrap_or_else(|err| panic!("{:?}: {err:?}", cfg.eq9));
            let d = e.pose.offset_from(&actual);
            assert!(d.iter().all(|v| v.abs() < 1e-8), "{:?}: {d:?}", cfg.eq9);
        }
    }

    /// Under noise the recipe decides whenever it succeeds: the repair changes nothing there.
    #[test]
    fn under_noise_a_successful_recipe_is_the_answer() {
        use crate::pprs::Pprs;
        use crate::sensing::SensorNoise;
        let m = Pprs::paper();
        let s = Sensing {
            noise: SensorNoise {
                psd_sigma_mm: 1e-3,
                ..SensorNoise::EXACT
            },
            ..Sensing::default()
        };
        let cfg = EstimatorConfig {
            noise_mm: 1e-3,
            ..Default::default()
        };
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let psd = m.world_from_psd(&desired.to_isometry());
        let mut successes = 0;
        for index in 0..200 {
            let mut rng = crate::experiment::streams::sensing_rng(16, index);
            let r = s.read_noisy(&aim, &psd, &mut rng).unwrap();
            let recipe = estimate_without_repair(&aim, &r, &m.platform_from_psd, &cfg);
            if let Ok(want) = recipe {
                successes += 1;
                assert_eq!(estimate(&aim, &r, &m.platform_from_psd, &cfg), Ok(want));
            }
        }
        assert!(successes >= 190, "{successes} of 200");
    }

    #[test]
    fn collinear_hits_are_singular() {
        let desired = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0);
        let s = Sensing {
            targets: crate::sensing::Targets::new(&[
                [-4.0, 0.0],
                [0.0, 0.0],
                [4.0, 0.0],
                [0.0, 4.0],
            ])
            .unwrap(),
            ..Sensing::default()
        };
        let aim = s.aim(&desired.to_isometry());
        let r = s.read(&aim, &desired.to_isometry()).unwrap();
        let e = estimate(&aim, &r, &Isometry::IDENTITY, &EstimatorConfig::default());
        assert_eq!(e, Err(EstimationError::SingularEq9));
    }

    #[test]
    fn non_finite_readings() {
        let desired = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0);
        let (aim, mut r) = setup(desired, desired);
        r[2][1] = f64::NAN;
        assert_eq!(
            estimate(&aim, &r, &Isometry::IDENTITY, &EstimatorConfig::default()),
            Err(EstimationError::NonFinite)
        );
    }
}
