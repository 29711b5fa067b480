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
mod eq9;
mod ippe;
pub mod ml;
mod paper;

use paper::*;
pub use paper::{estimate_without_repair, picks_mirror};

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
    /// The platform's frame in the world that `pose` was read from (`world_from_psd` times the
    /// PSD's frame in the platform's, inverted), which the correction's IK starts from.
    pub world_from_platform: Isometry,
    /// Ray lengths (mm): rays 1-3 from Eq. 6, ray 4 from Eq. 7.
    pub lengths_mm: [f64; RAYS],
    /// `max(|d_1^A - d_1^B|, |d_3^A - d_3^B|)` of the chosen pair (mm).
    pub mismatch_mm: f64,
    /// The maximum-likelihood fit that gave the estimate: its iterations and why it stopped
    /// (`None` for the paper's recipe).
    pub fit: Option<FitReport>,
}

/// How a maximum-likelihood fit ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FitReport {
    /// Levenberg-Marquardt iterations.
    pub iterations: usize,
    /// Why it stopped.
    pub termination: ml::Termination,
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
