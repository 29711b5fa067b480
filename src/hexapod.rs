//! The 6-UPS Gough-Stewart hexapod of `MECHANISMS.md`: geometry, closed-form inverse kinematics,
//! forward kinematics by Newton on faer, the twist Jacobian and the admissibility test.
//!
//! Leg `i` joins the base joint `b_i` (world frame) and the platform joint `p_i` (reported platform
//! frame); its length is `l_i(P) = |R(P) p_i + t(P) - b_i|` and its joint `q_i = l_i(P) - l_i(home)`.
//! The Jacobian of the leg lengths with respect to a world twist `(v, w)` (the platform origin's
//! velocity, then the angular velocity) has rows `[n_i, (R p_i) x n_i]`, `n_i` the unit leg vector
//! from `b_i` towards the platform joint. Forward kinematics is Newton on the pose's own six
//! numbers `[x, y, z, gamma, beta, alpha]`: the twist Jacobian times the map `E` from Euler-angle
//! rates to the angular velocity, `w = R e_x gamma' + Rz(alpha) e_y beta' + e_z alpha'` (columns:
//! `R`'s first column, `(-sin alpha, cos alpha, 0)`, `e_z`). Reference: Merlet, *Parallel Robots*
//! (2nd ed., 2006), ch. 4-5.
//!
//! Why the Euler angles and not a twist update `R <- exp([w]) R`: the Newton iterate is then the
//! returned [`Pose`] itself, so the convergence test is made on exactly the pose that
//! [`Hexapod::inverse`] will see (no rotation-to-angles conversion after convergence, which would
//! move the legs by a few ulps), and a step costs no Rodrigues formula and no `atan2`. `E` is
//! singular only at `|beta| = 90 deg`, far outside the workspace (`|beta| <= 40.1 deg` along its
//! axis); a Newton step there reports [`HexFkError::Singular`].

use serde::{Deserialize, Serialize};

use crate::geometry::{Isometry, Pose, Vec3};
use crate::linalg::solve_in_place;

/// Shortest leg (mm) anywhere a leg is used: at home, in IK, in commanded FK joints.
pub const MIN_LEG_MM: f64 = 1.0;

/// Two base joints (or two platform joints) closer than this (mm) are coincident.
pub const COINCIDENT_MM: f64 = 1e-6;

/// The home pose is singular when Hadamard's ratio of the twist Jacobian with its moment columns
/// divided by the platform radius `L = max |p_i|`, `|det J| / L^3 / prod_i |row i|` (rows
/// `[n_i, (R p_i) x n_i / L]`, each of norm 1 to sqrt 2), is below this. The ratio is in `[0, 1]`,
/// independent of the geometry's scale, and small exactly where the rows are nearly dependent.
/// The default geometry has 0.46; legs 1 deg from parallel (Rb = Rp, psi_i = theta_i + 1 deg)
/// have 6e-6.
pub const SINGULAR_RATIO: f64 = 1e-6;

/// FK converges when every leg length matches within this (mm).
pub const FK_TOL_MM: f64 = 1e-12;

/// Newton steps at most in [`Hexapod::forward`].
pub const FK_MAX_ITERATIONS: usize = 30;

/// Admissibility's cold-FK round trip: every pose component within this (mm / deg).
pub const ROUND_TRIP_TOL: f64 = 1e-7;

/// `MECHANISMS.md`'s symmetric defaults: Rb, Rp (mm), bb, bp (deg).
const DEFAULT_SYMMETRIC: [f64; 4] = [150.0, 75.0, 10.0, 10.0];

/// Key-path prefix of every parameter (the experiment file's `[mechanism]` table).
const PREFIX: &str = "mechanism";

/// The joints' positions: the symmetric design of `MECHANISMS.md` or a user's datasheet points.
// Copy and allocation-free on purpose: the joints variant is 288 bytes, built once per run.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HexapodGeometry {
    /// Base joints at radius `Rb`, angles `theta`; platform joints at radius `Rp`, angles `psi`.
    Symmetric {
        /// `Rb` (mm).
        base_radius_mm: f64,
        /// `Rp` (mm).
        platform_radius_mm: f64,
        /// `bb` (deg): `theta = [-bb, bb, 120 - bb, 120 + bb, 240 - bb, 240 + bb]`.
        base_half_angle_deg: f64,
        /// `bp` (deg): `psi = [-60 + bp, 60 - bp, 60 + bp, 180 - bp, 180 + bp, 300 - bp]`.
        platform_half_angle_deg: f64,
    },
    /// Datasheet points `(a, b, c)` in the hexapod's base and platform frames (z from the base
    /// towards the platform), leg `i` joining `base_joints_mm[i]` and `platform_joints_mm[i]`.
    Joints {
        /// Base (universal) joints in the base frame (mm).
        base_joints_mm: [[f64; 3]; 6],
        /// Platform (spherical) joints in the platform frame (mm).
        platform_joints_mm: [[f64; 3]; 6],
    },
}

impl HexapodGeometry {
    /// The default symmetric design: Rb = 150, Rp = 75 mm, bb = bp = 10 deg.
    pub const DEFAULT: HexapodGeometry = HexapodGeometry::Symmetric {
        base_radius_mm: DEFAULT_SYMMETRIC[0],
        platform_radius_mm: DEFAULT_SYMMETRIC[1],
        base_half_angle_deg: DEFAULT_SYMMETRIC[2],
        platform_half_angle_deg: DEFAULT_SYMMETRIC[3],
    };

    /// The joints as datasheet points (base frame, platform frame); the symmetric design gives
    /// `(Rb cos theta_i, Rb sin theta_i, 0)` and `(Rp cos psi_i, Rp sin psi_i, 0)`.
    pub fn datasheet_joints(&self) -> ([[f64; 3]; 6], [[f64; 3]; 6]) {
        match *self {
            HexapodGeometry::Joints {
                base_joints_mm,
                platform_joints_mm,
            } => (base_joints_mm, platform_joints_mm),
            HexapodGeometry::Symmetric {
                base_radius_mm: rb,
                platform_radius_mm: rp,
                base_half_angle_deg: bb,
                platform_half_angle_deg: bp,
            } => {
                let theta = [-bb, bb, 120.0 - bb, 120.0 + bb, 240.0 - bb, 240.0 + bb];
                let psi = [
                    -60.0 + bp,
                    60.0 - bp,
                    60.0 + bp,
                    180.0 - bp,
                    180.0 + bp,
                    300.0 - bp,
                ];
                let on_circle = |r: f64, deg: f64| {
                    let (s, c) = deg.to_radians().sin_cos();
                    [r * c, r * s, 0.0]
                };
                (
                    theta.map(|t| on_circle(rb, t)),
                    psi.map(|p| on_circle(rp, p)),
                )
            }
        }
    }
}

/// Everything that defines a hexapod. Serialized flat, with the keys of the experiment file's
/// `[mechanism]` table: the four symmetric keys or `base_joints_mm` and `platform_joints_mm`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawHexapodParams", into = "RawHexapodParams")]
pub struct HexapodParams {
    /// Where the joints are.
    pub geometry: HexapodGeometry,
    /// `H`: the base lies this far behind the PSD plane at home (mm).
    pub home_height_mm: f64,
    /// Every joint is limited to `[-limit, limit]` (mm).
    pub joint_limit_mm: f64,
    /// `D`: distance of the LOS source from the PSD at home (mm).
    pub source_distance_mm: f64,
}

impl Default for HexapodParams {
    /// `MECHANISMS.md`'s defaults: [`HexapodGeometry::DEFAULT`], H = 180, limit 30, D = 300 mm.
    fn default() -> Self {
        HexapodParams {
            geometry: HexapodGeometry::DEFAULT,
            home_height_mm: 180.0,
            joint_limit_mm: 30.0,
            source_distance_mm: 300.0,
        }
    }
}

/// [`HexapodParams`] as written: every key optional (defaults filled in), at most one geometry.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHexapodParams {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base_radius_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    platform_radius_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base_half_angle_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    platform_half_angle_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base_joints_mm: Option<[[f64; 3]; 6]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    platform_joints_mm: Option<[[f64; 3]; 6]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    home_height_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    joint_limit_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source_distance_mm: Option<f64>,
}

impl TryFrom<RawHexapodParams> for HexapodParams {
    type Error = HexapodError;
    fn try_from(r: RawHexapodParams) -> Result<Self, HexapodError> {
        let d = HexapodParams::default();
        let symmetric = [
            ("base_radius_mm", r.base_radius_mm),
            ("platform_radius_mm", r.platform_radius_mm),
            ("base_half_angle_deg", r.base_half_angle_deg),
            ("platform_half_angle_deg", r.platform_half_angle_deg),
        ];
        let geometry = match (r.base_joints_mm, r.platform_joints_mm) {
            (None, None) => {
                let [rb, rp, bb, bp] = DEFAULT_SYMMETRIC;
                HexapodGeometry::Symmetric {
                    base_radius_mm: r.base_radius_mm.unwrap_or(rb),
                    platform_radius_mm: r.platform_radius_mm.unwrap_or(rp),
                    base_half_angle_deg: r.base_half_angle_deg.unwrap_or(bb),
                    platform_half_angle_deg: r.platform_half_angle_deg.unwrap_or(bp),
                }
            }
            (Some(base), Some(platform)) => {
                if let Some((key, Some(value))) = symmetric.iter().find(|(_, v)| v.is_some()) {
                    return Err(HexapodError::BothGeometries {
                        key: format!("{PREFIX}.{key}"),
                        value: *value,
                    });
                }
                HexapodGeometry::Joints {
                    base_joints_mm: base,
                    platform_joints_mm: platform,
                }
            }
            (Some(_), None) => return Err(missing("platform_joints_mm", "base_joints_mm")),
            (None, Some(_)) => return Err(missing("base_joints_mm", "platform_joints_mm")),
        };
        Ok(HexapodParams {
            geometry,
            home_height_mm: r.home_height_mm.unwrap_or(d.home_height_mm),
            joint_limit_mm: r.joint_limit_mm.unwrap_or(d.joint_limit_mm),
            source_distance_mm: r.source_distance_mm.unwrap_or(d.source_distance_mm),
        })
    }
}

fn missing(key: &str, given: &str) -> HexapodError {
    HexapodError::MissingJoints {
        key: format!("{PREFIX}.{key}"),
        given: format!("{PREFIX}.{given}"),
    }
}

impl From<HexapodParams> for RawHexapodParams {
    fn from(p: HexapodParams) -> Self {
        let mut r = RawHexapodParams {
            home_height_mm: Some(p.home_height_mm),
            joint_limit_mm: Some(p.joint_limit_mm),
            source_distance_mm: Some(p.source_distance_mm),
            ..RawHexapodParams::default()
        };
        match p.geometry {
            HexapodGeometry::Symmetric {
                base_radius_mm,
                platform_radius_mm,
                base_half_angle_deg,
                platform_half_angle_deg,
            } => {
                r.base_radius_mm = Some(base_radius_mm);
                r.platform_radius_mm = Some(platform_radius_mm);
                r.base_half_angle_deg = Some(base_half_angle_deg);
                r.platform_half_angle_deg = Some(platform_half_angle_deg);
            }
            HexapodGeometry::Joints {
                base_joints_mm,
                platform_joints_mm,
            } => {
                r.base_joints_mm = Some(base_joints_mm);
                r.platform_joints_mm = Some(platform_joints_mm);
            }
        }
        r
    }
}

/// Parameters that do not make a hexapod. Every message starts with the key path and its value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HexapodError {
    /// A number that is NaN or infinite.
    #[error("{key} = {value}: must be a finite number")]
    NonFinite {
        /// Key path, e.g. `mechanism.base_joints_mm[3]`.
        key: String,
        /// The value as written.
        value: String,
    },
    /// A number outside its range.
    #[error("{key} = {value}: must be {range}")]
    OutOfRange {
        /// Key path.
        key: String,
        /// The value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// Two base joints or two platform joints at the same point.
    #[error(
        "{key} = {value:?} and {other_key} = {other:?} are {distance_mm:e} mm apart: two joints \
         must be at least 1e-6 mm apart"
    )]
    CoincidentJoints {
        /// Key path of the later joint (or of the parameter that placed it).
        key: String,
        /// Its datasheet point (mm).
        value: [f64; 3],
        /// Key path of the earlier joint.
        other_key: String,
        /// Its datasheet point (mm).
        other: [f64; 3],
        /// Their distance (mm).
        distance_mm: f64,
    },
    /// A leg shorter than [`MIN_LEG_MM`] at home.
    #[error(
        "{keys}: leg {leg} (0-based) is {length_mm} mm long at home; legs must be at least 1 mm"
    )]
    ShortLeg {
        /// The parameters that place the leg, with their values.
        keys: String,
        /// 0-based leg index.
        leg: usize,
        /// Its home length (mm).
        length_mm: f64,
    },
    /// The home pose is at (or too near) a direct-kinematic singularity.
    #[error(
        "{keys}: the home pose is at a direct-kinematic singularity of this geometry (twist \
         Jacobian det = {det:e}; normalized by the platform radius L, |det| / (L^3 prod of row \
         norms) = {ratio:e} < 1e-6)"
    )]
    SingularHome {
        /// The geometry's parameters, with their values.
        keys: String,
        /// Determinant of the twist Jacobian at home.
        det: f64,
        /// Hadamard's ratio (see [`SINGULAR_RATIO`]).
        ratio: f64,
    },
    /// Both the symmetric keys and the joint lists were given.
    #[error(
        "{key} = {value} conflicts with mechanism.base_joints_mm / mechanism.platform_joints_mm: \
         give the symmetric geometry (base_radius_mm, platform_radius_mm, base_half_angle_deg, \
         platform_half_angle_deg) or the joints, not both"
    )]
    BothGeometries {
        /// Key path of the symmetric key given.
        key: String,
        /// Its value.
        value: f64,
    },
    /// One joint list without the other.
    #[error("{key} is missing: {given} was given, and the joints need both lists")]
    MissingJoints {
        /// The missing key path.
        key: String,
        /// The key path that was given.
        given: String,
    },
}

/// Why a pose has no inverse kinematics.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HexIkError {
    /// The pose is not finite.
    #[error("the pose is not finite")]
    NonFinite,
    /// A leg would be shorter than [`MIN_LEG_MM`].
    #[error("leg {leg} (0-based) would be {length_mm} mm long; legs must be at least 1 mm")]
    ShortLeg {
        /// 0-based leg index.
        leg: usize,
        /// Its length (mm).
        length_mm: f64,
    },
}

/// Why forward kinematics found no pose, with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HexFkError {
    /// Newton did not match every leg within [`FK_TOL_MM`] in [`FK_MAX_ITERATIONS`] steps.
    #[error(
        "FK did not converge in {iterations} Newton steps (largest leg error {residual_mm:e} mm)"
    )]
    NotConverged {
        /// Newton steps done.
        iterations: usize,
        /// Largest leg-length error at the end (mm).
        residual_mm: f64,
    },
    /// The Jacobian was singular at a Newton iterate.
    #[error("FK met a singular Jacobian at Newton step {iteration}")]
    Singular {
        /// 0-based Newton step.
        iteration: usize,
    },
    /// The joints or the start pose are not finite (`iteration` 0), or an iterate stopped being.
    #[error("FK met a non-finite value at Newton step {iteration}")]
    NonFinite {
        /// 0-based Newton step.
        iteration: usize,
    },
    /// The joints command a leg shorter than [`MIN_LEG_MM`] (`iteration` `None`), or a Newton
    /// iterate passed through a pose where one is.
    #[error("FK: leg {leg} (0-based) is {length_mm} mm long (at Newton step {iteration:?}); legs must be at least 1 mm")]
    ShortLeg {
        /// `None` for the commanded length, else the 0-based Newton step.
        iteration: Option<usize>,
        /// 0-based leg index.
        leg: usize,
        /// The leg's length (mm).
        length_mm: f64,
    },
}

/// A forward-kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HexFkSolution {
    /// The platform pose.
    pub pose: Pose,
    /// Newton steps taken (0 when the start pose already matches).
    pub iterations: usize,
    /// Largest `|IK(pose)_i - q_i|` (mm), at most [`FK_TOL_MM`].
    pub residual_mm: f64,
}

/// Which admissibility test a pose failed (the first, in this order), or that it passed all.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HexVerdict {
    /// Every test passed.
    Admissible,
    /// No inverse kinematics.
    NoIk(HexIkError),
    /// A joint beyond its limit minus the margin.
    BeyondLimits {
        /// 0-based joint.
        joint: usize,
        /// Its value (mm).
        value_mm: f64,
        /// The limit minus the margin (mm).
        limit_mm: f64,
    },
    /// The twist Jacobian's determinant does not have home's sign.
    OtherSide {
        /// The determinant at the pose.
        det: f64,
    },
    /// The cold FK from home failed.
    ColdFkFailed(HexFkError),
    /// The cold FK from home converged to another pose.
    ColdFkElsewhere {
        /// Largest component of the offset (mm / deg).
        offset: f64,
    },
}

impl HexVerdict {
    /// True for [`HexVerdict::Admissible`].
    pub fn is_admissible(&self) -> bool {
        matches!(self, HexVerdict::Admissible)
    }
}

/// A validated hexapod with its precomputed joints and home state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hexapod {
    params: HexapodParams,
    /// World base joints `b_i`.
    base: [Vec3; 6],
    /// Platform joints `p_i` in the reported platform frame.
    platform: [Vec3; 6],
    home_lengths_mm: [f64; 6],
    home: Pose,
    home_det: f64,
}

impl Hexapod {
    /// Validates `params` and precomputes the joints, the home legs and the home determinant.
    pub fn new(params: HexapodParams) -> Result<Hexapod, HexapodError> {
        validate_numbers(&params)?;
        let (base_ds, platform_ds) = params.geometry.datasheet_joints();
        check_distinct(&params, &base_ds, "base_joints_mm")?;
        check_distinct(&params, &platform_ds, "platform_joints_mm")?;
        let far = params.source_distance_mm + params.home_height_mm;
        // Datasheet (a, b, c): world base joint (a, D + H - c, b), platform joint (a, -c, b).
        let base = base_ds.map(|[a, b, c]| Vec3::new(a, far - c, b));
        let platform = platform_ds.map(|[a, b, c]| Vec3::new(a, -c, b));
        let home = Pose::new(0.0, params.source_distance_mm, 0.0, 0.0, 0.0, 0.0);
        let mut hex = Hexapod {
            params,
            base,
            platform,
            home_lengths_mm: [0.0; 6],
            home,
            home_det: 0.0,
        };
        let legs = hex.legs(&home.to_isometry());
        for (i, leg) in legs.iter().enumerate() {
            if !(leg.length_mm >= MIN_LEG_MM) {
                return Err(HexapodError::ShortLeg {
                    keys: leg_keys(&params, i),
                    leg: i,
                    length_mm: leg.length_mm,
                });
            }
        }
        hex.home_lengths_mm = legs.map(|l| l.length_mm);
        let jac = twist_jacobian(&legs);
        let det = det6(&jac);
        let radius_mm = platform.iter().fold(0.0f64, |m, p| m.max(p.norm()));
        let ratio = hadamard_ratio(&jac, det, radius_mm);
        if !(ratio >= SINGULAR_RATIO) {
            return Err(HexapodError::SingularHome {
                keys: geometry_keys(&params),
                det,
                ratio,
            });
        }
        hex.home_det = det;
        Ok(hex)
    }

    /// The default hexapod of `MECHANISMS.md`.
    pub fn default_geometry() -> Hexapod {
        match Hexapod::new(HexapodParams::default()) {
            Ok(h) => h,
            Err(e) => unreachable!("the default hexapod is valid: {e}"),
        }
    }

    /// The parameters it was built from.
    pub fn params(&self) -> &HexapodParams {
        &self.params
    }
    /// The home pose `(0, D, 0, 0, 0, 0)`.
    pub fn home_pose(&self) -> Pose {
        self.home
    }
    /// Joint stroke: every `|q_i| <= joint_limit_mm`.
    pub fn joint_limit_mm(&self) -> f64 {
        self.params.joint_limit_mm
    }
    /// World base joints `b_i` (mm).
    pub fn base_joints(&self) -> &[Vec3; 6] {
        &self.base
    }
    /// Platform joints `p_i` in the reported platform frame (mm).
    pub fn platform_joints(&self) -> &[Vec3; 6] {
        &self.platform
    }
    /// Leg lengths at home (mm).
    pub fn home_lengths_mm(&self) -> &[f64; 6] {
        &self.home_lengths_mm
    }
    /// Determinant of the twist Jacobian at home.
    pub fn home_det(&self) -> f64 {
        self.home_det
    }
    /// Its sign (+1 or -1).
    pub fn home_det_sign(&self) -> f64 {
        self.home_det.signum()
    }

    /// Closed-form inverse kinematics: `q_i = l_i(P) - l_i(home)` (mm). Limits are not checked.
    pub fn inverse(&self, pose: &Pose) -> Result<[f64; 6], HexIkError> {
        if !pose.is_finite() {
            return Err(HexIkError::NonFinite);
        }
        let legs = self.legs(&pose.to_isometry());
        check_legs(&legs)?;
        Ok(std::array::from_fn(|i| {
            legs[i].length_mm - self.home_lengths_mm[i]
        }))
    }

    /// Jacobian of the leg lengths with respect to a world twist `(v, w)`: row `i` is
    /// `[n_i, (R p_i) x n_i]`, rows in leg order, columns `(v, w)`.
    pub fn jacobian(&self, pose: &Pose) -> Result<[[f64; 6]; 6], HexIkError> {
        if !pose.is_finite() {
            return Err(HexIkError::NonFinite);
        }
        let legs = self.legs(&pose.to_isometry());
        check_legs(&legs)?;
        Ok(twist_jacobian(&legs))
    }

    /// Determinant of [`Hexapod::jacobian`].
    pub fn determinant(&self, pose: &Pose) -> Result<f64, HexIkError> {
        Ok(det6(&self.jacobian(pose)?))
    }

    /// Sign of [`Hexapod::determinant`] (+1, -1, or 0 on a singularity).
    pub fn det_sign(&self, pose: &Pose) -> Result<f64, HexIkError> {
        let det = self.determinant(pose)?;
        Ok(if det == 0.0 { 0.0 } else { det.signum() })
    }

    /// Forward kinematics by Newton from `start` (warm start; cold start: [`Hexapod::home_pose`]),
    /// until every leg matches `q` within [`FK_TOL_MM`]. Allocates nothing.
    pub fn forward(&self, q: &[f64; 6], start: &Pose) -> Result<HexFkSolution, HexFkError> {
        if !(q.iter().all(|v| v.is_finite()) && start.is_finite()) {
            return Err(HexFkError::NonFinite { iteration: 0 });
        }
        for i in 0..6 {
            let length_mm = self.home_lengths_mm[i] + q[i];
            if !(length_mm >= MIN_LEG_MM) {
                return Err(HexFkError::ShortLeg {
                    iteration: None,
                    leg: i,
                    length_mm,
                });
            }
        }
        let mut pose = *start;
        let mut residual_mm = f64::INFINITY;
        for it in 0..=FK_MAX_ITERATIONS {
            let iso = pose.to_isometry();
            let legs = self.legs(&iso);
            // f_i = IK(pose)_i - q_i, with IK's own arithmetic.
            let f: [f64; 6] =
                std::array::from_fn(|i| (legs[i].length_mm - self.home_lengths_mm[i]) - q[i]);
            residual_mm = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !residual_mm.is_finite() {
                return Err(HexFkError::NonFinite { iteration: it });
            }
            if residual_mm <= FK_TOL_MM {
                return Ok(HexFkSolution {
                    pose,
                    iterations: it,
                    residual_mm,
                });
            }
            if it == FK_MAX_ITERATIONS {
                break;
            }
            if let Err(HexIkError::ShortLeg { leg, length_mm }) = check_legs(&legs) {
                return Err(HexFkError::ShortLeg {
                    iteration: Some(it),
                    leg,
                    length_mm,
                });
            }
            let mut a = euler_jacobian_col_major(&legs, &iso, pose.0[5].to_radians());
            let mut step = f;
            if solve_in_place(&mut a, 6, &mut step, 1).is_err() {
                return Err(HexFkError::Singular { iteration: it });
            }
            for k in 0..3 {
                pose.0[k] -= step[k];
                pose.0[3 + k] -= step[3 + k].to_degrees();
            }
        }
        Err(HexFkError::NotConverged {
            iterations: FK_MAX_ITERATIONS,
            residual_mm,
        })
    }

    /// [`Hexapod::forward`] cold-started from home.
    pub fn forward_cold(&self, q: &[f64; 6]) -> Result<HexFkSolution, HexFkError> {
        self.forward(q, &self.home)
    }

    /// `MECHANISMS.md`'s admissibility, with the first test that fails: IK exists, every
    /// `|q_i| <= limit - margin_mm`, the twist Jacobian's determinant has home's sign, and the
    /// cold FK from home returns the pose within [`ROUND_TRIP_TOL`] (mm / deg).
    pub fn admissibility(&self, pose: &Pose, margin_mm: f64) -> HexVerdict {
        let q = match self.inverse(pose) {
            Ok(q) => q,
            Err(e) => return HexVerdict::NoIk(e),
        };
        let limit_mm = self.params.joint_limit_mm - margin_mm;
        if let Some(joint) = q.iter().position(|v| !(v.abs() <= limit_mm)) {
            return HexVerdict::BeyondLimits {
                joint,
                value_mm: q[joint],
                limit_mm,
            };
        }
        let det = match self.determinant(pose) {
            Ok(det) => det,
            Err(e) => return HexVerdict::NoIk(e),
        };
        if !(det * self.home_det > 0.0) {
            return HexVerdict::OtherSide { det };
        }
        match self.forward_cold(&q) {
            Err(e) => HexVerdict::ColdFkFailed(e),
            Ok(sol) => {
                let offset = sol
                    .pose
                    .offset_from(pose)
                    .iter()
                    .fold(0.0f64, |m, v| m.max(v.abs()));
                if offset <= ROUND_TRIP_TOL {
                    HexVerdict::Admissible
                } else {
                    HexVerdict::ColdFkElsewhere { offset }
                }
            }
        }
    }

    /// True when [`Hexapod::admissibility`] finds the pose admissible.
    pub fn admissible(&self, pose: &Pose, margin_mm: f64) -> bool {
        self.admissibility(pose, margin_mm).is_admissible()
    }

    /// Every leg at the platform placement `world_from_platform`.
    fn legs(&self, world_from_platform: &Isometry) -> [Leg; 6] {
        std::array::from_fn(|i| {
            let arm = world_from_platform.transform_vector(self.platform[i]);
            let d = arm + world_from_platform.trans - self.base[i];
            Leg {
                arm,
                d,
                length_mm: d.norm(),
            }
        })
    }
}

/// One leg at a placement: the platform joint's arm `R p_i`, the leg vector `d_i` from `b_i`
/// to the platform joint, and its length.
#[derive(Clone, Copy, Debug)]
struct Leg {
    arm: Vec3,
    d: Vec3,
    length_mm: f64,
}

fn check_legs(legs: &[Leg; 6]) -> Result<(), HexIkError> {
    match legs.iter().position(|l| !(l.length_mm >= MIN_LEG_MM)) {
        Some(leg) => Err(HexIkError::ShortLeg {
            leg,
            length_mm: legs[leg].length_mm,
        }),
        None => Ok(()),
    }
}

/// Rows `[n_i, arm_i x n_i]` (legs at least [`MIN_LEG_MM`] long).
fn twist_jacobian(legs: &[Leg; 6]) -> [[f64; 6]; 6] {
    legs.map(|l| {
        let n = l.d * (1.0 / l.length_mm);
        let m = l.arm.cross(n);
        [n.0[0], n.0[1], n.0[2], m.0[0], m.0[1], m.0[2]]
    })
}

/// The Jacobian with respect to `[x, y, z]` (mm) and `[gamma, beta, alpha]` (rad), column-major:
/// the twist Jacobian's moment part times `E = [R e_x, (-sin alpha, cos alpha, 0), e_z]`.
fn euler_jacobian_col_major(legs: &[Leg; 6], iso: &Isometry, alpha_rad: f64) -> [f64; 36] {
    let (sa, ca) = alpha_rad.sin_cos();
    let axes = [
        iso.rot.column(0),
        Vec3::new(-sa, ca, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
    ];
    let mut a = [0.0; 36];
    for (i, l) in legs.iter().enumerate() {
        let n = l.d * (1.0 / l.length_mm);
        let m = l.arm.cross(n);
        for k in 0..3 {
            a[i + 6 * k] = n.0[k];
            a[i + 6 * (3 + k)] = m.dot(axes[k]);
        }
    }
    a
}

/// Determinant by Gaussian elimination with partial pivoting (`linalg` has no determinant).
fn det6(m: &[[f64; 6]; 6]) -> f64 {
    let mut a = *m;
    let mut det = 1.0;
    for k in 0..6 {
        let p = (k..6)
            .max_by(|&i, &j| a[i][k].abs().total_cmp(&a[j][k].abs()))
            .unwrap_or(k);
        if a[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            a.swap(p, k);
            det = -det;
        }
        det *= a[k][k];
        for i in k + 1..6 {
            let f = a[i][k] / a[k][k];
            for j in k..6 {
                a[i][j] -= f * a[k][j];
            }
        }
    }
    det
}

/// `|det| / prod_j |column j|`: 1 for orthogonal columns, 0 on a singularity.
/// `|det J| / L^3 / prod_i |row i|` with the moment columns divided by `L` (see
/// [`SINGULAR_RATIO`]): 1 for orthogonal rows, 0 on a singularity.
fn hadamard_ratio(m: &[[f64; 6]; 6], det: f64, radius_mm: f64) -> f64 {
    let rows: f64 = m
        .iter()
        .map(|r| {
            let moment = (r[3] * r[3] + r[4] * r[4] + r[5] * r[5]) / (radius_mm * radius_mm);
            (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + moment).sqrt()
        })
        .product();
    let ratio = det.abs() / radius_mm.powi(3) / rows;
    if ratio.is_finite() {
        ratio
    } else {
        0.0
    }
}

fn validate_numbers(p: &HexapodParams) -> Result<(), HexapodError> {
    const HALF_ANGLE: &str = "strictly between 0 and 60 (deg)";
    match p.geometry {
        HexapodGeometry::Symmetric {
            base_radius_mm,
            platform_radius_mm,
            base_half_angle_deg,
            platform_half_angle_deg,
        } => {
            positive("base_radius_mm", base_radius_mm)?;
            positive("platform_radius_mm", platform_radius_mm)?;
            for (key, v) in [
                ("base_half_angle_deg", base_half_angle_deg),
                ("platform_half_angle_deg", platform_half_angle_deg),
            ] {
                finite(key, v)?;
                if !(v > 0.0 && v < 60.0) {
                    return Err(out_of_range(key, v, HALF_ANGLE));
                }
            }
        }
        HexapodGeometry::Joints {
            base_joints_mm,
            platform_joints_mm,
        } => {
            for (key, pts) in [
                ("base_joints_mm", base_joints_mm),
                ("platform_joints_mm", platform_joints_mm),
            ] {
                if let Some(i) = pts.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
                    return Err(HexapodError::NonFinite {
                        key: format!("{PREFIX}.{key}[{i}]"),
                        value: format!("{:?}", pts[i]),
                    });
                }
            }
        }
    }
    positive("home_height_mm", p.home_height_mm)?;
    positive("joint_limit_mm", p.joint_limit_mm)?;
    positive("source_distance_mm", p.source_distance_mm)?;
    Ok(())
}

fn finite(key: &str, v: f64) -> Result<(), HexapodError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(HexapodError::NonFinite {
            key: format!("{PREFIX}.{key}"),
            value: v.to_string(),
        })
    }
}

fn positive(key: &str, v: f64) -> Result<(), HexapodError> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(out_of_range(key, v, "positive (mm)"))
    }
}

fn out_of_range(key: &str, value: f64, range: &'static str) -> HexapodError {
    HexapodError::OutOfRange {
        key: format!("{PREFIX}.{key}"),
        value,
        range,
    }
}

/// Two datasheet points of one list closer than [`COINCIDENT_MM`]: an error naming both.
fn check_distinct(p: &HexapodParams, pts: &[[f64; 3]; 6], list: &str) -> Result<(), HexapodError> {
    for j in 1..6 {
        for i in 0..j {
            let d = Vec3(pts[j]) - Vec3(pts[i]);
            let distance_mm = d.norm();
            if !(distance_mm >= COINCIDENT_MM) {
                let (key, other_key) = match p.geometry {
                    HexapodGeometry::Joints { .. } => (
                        format!("{PREFIX}.{list}[{j}]"),
                        format!("{PREFIX}.{list}[{i}]"),
                    ),
                    HexapodGeometry::Symmetric { .. } => {
                        let (angle, which) = if list == "base_joints_mm" {
                            ("base_half_angle_deg", "base")
                        } else {
                            ("platform_half_angle_deg", "platform")
                        };
                        (
                            format!("{}: {which} joint {j}", symmetric_key(p, angle)),
                            format!("{which} joint {i}"),
                        )
                    }
                };
                return Err(HexapodError::CoincidentJoints {
                    key,
                    value: pts[j],
                    other_key,
                    other: pts[i],
                    distance_mm,
                });
            }
        }
    }
    Ok(())
}

/// The four symmetric keys and their values (none for a user's joints).
fn symmetric_values(g: &HexapodGeometry) -> Option<[(&'static str, f64); 4]> {
    match *g {
        HexapodGeometry::Symmetric {
            base_radius_mm,
            platform_radius_mm,
            base_half_angle_deg,
            platform_half_angle_deg,
        } => Some([
            ("base_radius_mm", base_radius_mm),
            ("platform_radius_mm", platform_radius_mm),
            ("base_half_angle_deg", base_half_angle_deg),
            ("platform_half_angle_deg", platform_half_angle_deg),
        ]),
        HexapodGeometry::Joints { .. } => None,
    }
}

/// `mechanism.KEY = VALUE` for a symmetric key.
fn symmetric_key(p: &HexapodParams, key: &str) -> String {
    let value = symmetric_values(&p.geometry)
        .and_then(|kv| kv.iter().find(|(k, _)| *k == key).map(|(_, v)| *v))
        .unwrap_or(f64::NAN);
    format!("{PREFIX}.{key} = {value}")
}

/// The parameters that place leg `i`, with their values.
fn leg_keys(p: &HexapodParams, i: usize) -> String {
    let h = format!("{PREFIX}.home_height_mm = {}", p.home_height_mm);
    match p.geometry {
        HexapodGeometry::Joints {
            base_joints_mm,
            platform_joints_mm,
        } => format!(
            "{PREFIX}.base_joints_mm[{i}] = {:?}, {PREFIX}.platform_joints_mm[{i}] = {:?}, {h}",
            base_joints_mm[i], platform_joints_mm[i]
        ),
        HexapodGeometry::Symmetric { .. } => format!("{}, {h}", geometry_keys(p)),
    }
}

/// Every geometry parameter, with its value.
fn geometry_keys(p: &HexapodParams) -> String {
    let h = format!("{PREFIX}.home_height_mm = {}", p.home_height_mm);
    match p.geometry {
        HexapodGeometry::Joints {
            base_joints_mm,
            platform_joints_mm,
        } => format!(
            "{PREFIX}.base_joints_mm = {base_joints_mm:?}, \
             {PREFIX}.platform_joints_mm = {platform_joints_mm:?}, {h}"
        ),
        HexapodGeometry::Symmetric { .. } => {
            let mut s: Vec<String> = symmetric_values(&p.geometry)
                .into_iter()
                .flatten()
                .map(|(k, v)| format!("{PREFIX}.{k} = {v}"))
                .collect();
            s.push(h);
            s.join(", ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_legs_and_determinant() {
        let h = Hexapod::default_geometry();
        for l in h.home_lengths_mm() {
            assert!((l - 208.06008755).abs() < 5e-9, "{l}");
        }
        assert!((h.home_det() + 1.468e6).abs() < 1e3, "{}", h.home_det());
        assert_eq!(h.home_det_sign(), -1.0);
        assert_eq!(h.det_sign(&h.home_pose()), Ok(-1.0));
        assert_eq!(h.inverse(&h.home_pose()), Ok([0.0; 6]));
        // Base joints H behind the PSD plane, platform joints in it.
        assert!(h.base_joints().iter().all(|b| b.0[1] == 480.0));
        assert!(h.platform_joints().iter().all(|p| p.0[1] == 0.0));
    }

    #[test]
    fn ik_failures() {
        let h = Hexapod::default_geometry();
        let nan = Pose::new(f64::NAN, 300.0, 0.0, 0.0, 0.0, 0.0);
        assert_eq!(h.inverse(&nan), Err(HexIkError::NonFinite));
        assert_eq!(h.jacobian(&nan), Err(HexIkError::NonFinite));
        // The platform moved so that its joint 4 sits 0.5 mm in front of base joint 4.
        let (b, p) = (h.base_joints()[4], h.platform_joints()[4]);
        let pose = Pose::new(
            b.0[0] - p.0[0],
            b.0[1] - 0.5,
            b.0[2] - p.0[2],
            0.0,
            0.0,
            0.0,
        );
        let e = h.inverse(&pose).unwrap_err();
        assert!(
            matches!(e, HexIkError::ShortLeg { leg: 4, length_mm } if (length_mm - 0.5).abs() < 1e-12),
            "{e:?}"
        );
        assert_eq!(h.determinant(&pose), Err(e));
        assert!(
            e.to_string().starts_with("leg 4 (0-based) would be 0.5"),
            "{e}"
        );
    }

    #[test]
    fn fk_failures() {
        let h = Hexapod::default_geometry();
        let home = h.home_pose();
        assert_eq!(
            h.forward(&[f64::NAN; 6], &home),
            Err(HexFkError::NonFinite { iteration: 0 })
        );
        assert_eq!(
            h.forward(
                &[0.0; 6],
                &Pose::new(0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0)
            ),
            Err(HexFkError::NonFinite { iteration: 0 })
        );
        let e = h.forward(&[0.0, 0.0, -207.5, 0.0, 0.0, 0.0], &home);
        assert!(
            matches!(e, Err(HexFkError::ShortLeg { iteration: None, leg: 2, length_mm })
                if (length_mm - 0.56).abs() < 0.01),
            "{e:?}"
        );
        // Euler rates are degenerate at beta = 90 deg: the first step is singular.
        let gimbal = Pose::new(0.0, 300.0, 0.0, 0.0, 90.0, 0.0);
        assert_eq!(
            h.forward(&[1.0; 6], &gimbal),
            Err(HexFkError::Singular { iteration: 0 })
        );
        // Leg 0 400 mm long and leg 1 108 mm: farther apart than the platform and base allow.
        let e = h.forward(&[192.0, -100.0, 0.0, 0.0, 0.0, 0.0], &home);
        assert!(
            matches!(
                e,
                Err(HexFkError::NotConverged { .. } | HexFkError::Singular { .. })
            ),
            "{e:?}"
        );
    }

    #[test]
    fn fk_of_home_and_of_a_motion() {
        let h = Hexapod::default_geometry();
        let sol = h.forward_cold(&[0.0; 6]).unwrap();
        assert_eq!(
            (sol.pose, sol.iterations, sol.residual_mm),
            (h.home_pose(), 0, 0.0)
        );
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let q = h.inverse(&desired).unwrap();
        let sol = h.forward_cold(&q).unwrap();
        assert!(
            sol.iterations <= 5 && sol.residual_mm <= FK_TOL_MM,
            "{sol:?}"
        );
        let d = sol.pose.offset_from(&desired);
        assert!(d.iter().all(|v| v.abs() < 1e-10), "{d:?}");
        assert_eq!(h.admissibility(&desired, 0.5), HexVerdict::Admissible);
    }

    #[test]
    fn params_serde() {
        let d = HexapodParams::default();
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(
            json,
            "{\"base_radius_mm\":150.0,\"platform_radius_mm\":75.0,\"base_half_angle_deg\":10.0,\
             \"platform_half_angle_deg\":10.0,\"home_height_mm\":180.0,\"joint_limit_mm\":30.0,\
             \"source_distance_mm\":300.0}"
        );
        assert_eq!(serde_json::from_str::<HexapodParams>(&json).unwrap(), d);
        assert_eq!(serde_json::from_str::<HexapodParams>("{}").unwrap(), d);
        let (base, platform) = HexapodGeometry::DEFAULT.datasheet_joints();
        let joints = HexapodParams {
            geometry: HexapodGeometry::Joints {
                base_joints_mm: base,
                platform_joints_mm: platform,
            },
            ..d
        };
        let json = serde_json::to_string(&joints).unwrap();
        assert_eq!(
            serde_json::from_str::<HexapodParams>(&json).unwrap(),
            joints
        );
        let err = |s: &str| {
            serde_json::from_str::<HexapodParams>(s)
                .unwrap_err()
                .to_string()
        };
        assert!(err("{\"link_mm\":1}").contains("unknown field `link_mm`"));
        let both = json.replacen('{', "{\"base_radius_mm\":100.0,", 1);
        assert!(err(&both).starts_with("mechanism.base_radius_mm = 100 conflicts with"));
        let one = format!(
            "{{\"base_joints_mm\":{}}}",
            serde_json::to_string(&base).unwrap()
        );
        assert!(err(&one).starts_with("mechanism.platform_joints_mm is missing"));
        let five = format!(
            "{{\"base_joints_mm\":{},\"platform_joints_mm\":{}}}",
            serde_json::to_string(&base[..5]).unwrap(),
            serde_json::to_string(&platform).unwrap()
        );
        assert!(
            err(&five).contains("expected an array of length 6"),
            "{}",
            err(&five)
        );
    }
}
