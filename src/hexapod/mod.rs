//! The 6-UPS Gough-Stewart hexapod of docs/mechanisms.md: geometry, closed-form inverse kinematics,
//! forward kinematics by Newton on faer, the twist Jacobian, and its implementation of the
//! mechanism seam (`seam.rs`).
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

mod forward;
mod params;
mod seam;

use crate::geometry::{Isometry, Pose, Vec3};
use crate::linalg::LuFactors;
use params::{check_distinct, geometry_keys, leg_keys, validate_numbers, PREFIX};

pub use forward::{HexFkError, HexFkSolution, HexWarm, FK_MAX_ITERATIONS, FK_TOL_MM};
pub use params::{HexapodError, HexapodGeometry, HexapodParams, COINCIDENT_MM};
pub use seam::{JOINT_NAMES, KIND, ROUND_TRIP_TOL};

/// Shortest leg (mm) anywhere a leg is used: at home, in IK, in commanded FK joints.
pub const MIN_LEG_MM: f64 = 1.0;

/// The home pose is singular when Hadamard's ratio of the twist Jacobian with its moment columns
/// divided by the platform radius `L = max |p_i|`, `|det J| / L^3 / prod_i |row i|` (rows
/// `[n_i, (R p_i) x n_i / L]`, each of norm 1 to sqrt 2), is below this. The ratio is in `[0, 1]`,
/// independent of the geometry's scale, and small exactly where the rows are nearly dependent.
/// The default geometry has 0.46; legs 1 deg from parallel (Rb = Rp, psi_i = theta_i + 1 deg)
/// have 6e-6.
pub const SINGULAR_RATIO: f64 = 1e-6;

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
    /// LU factors of the FK Jacobian at home: the first Newton step of every cold start.
    home_factors: Option<LuFactors<6>>,
}

impl Hexapod {
    /// Validates `params` and precomputes the joints, the home legs, the home determinant and the
    /// FK Jacobian's factors at home. Besides the numbers' own checks: no two coincident joints,
    /// every leg at least [`MIN_LEG_MM`] long at home and at the end of its stroke
    /// (`home length - joint_limit_mm`), and a home pose away from a singularity.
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
            home_factors: None,
        };
        let iso = home.to_isometry();
        let legs = hex.legs(&iso);
        check_home_legs(&params, &legs)?;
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
        // None only if faer's pivot check fails where Hadamard's ratio passed: the cold FK then
        // factors at home itself (and reports the singular step as it would).
        hex.home_factors = forward::factor_at(&legs, &iso, 0.0).ok();
        Ok(hex)
    }

    /// The default hexapod of `docs/mechanisms.md`.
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

/// Every leg at least [`MIN_LEG_MM`] long at home, and still that long at the end of its stroke.
fn check_home_legs(params: &HexapodParams, legs: &[Leg; 6]) -> Result<(), HexapodError> {
    if let Some(i) = legs.iter().position(|l| !(l.length_mm >= MIN_LEG_MM)) {
        return Err(HexapodError::ShortLeg {
            keys: leg_keys(params, i),
            leg: i,
            length_mm: legs[i].length_mm,
        });
    }
    let (leg, home_length_mm) =
        legs.iter()
            .map(|l| l.length_mm)
            .enumerate()
            .fold(
                (0, f64::INFINITY),
                |m, (i, l)| if l < m.1 { (i, l) } else { m },
            );
    let limit = params.joint_limit_mm;
    let shortest_mm = home_length_mm - limit;
    if !(shortest_mm >= MIN_LEG_MM) {
        return Err(HexapodError::StrokeTooLong {
            key: format!("{PREFIX}.joint_limit_mm"),
            value: limit,
            leg,
            home_length_mm,
            shortest_mm,
            max_limit_mm: home_length_mm - MIN_LEG_MM,
        });
    }
    Ok(())
}

/// Rows `[n_i, arm_i x n_i]` (legs at least [`MIN_LEG_MM`] long).
fn twist_jacobian(legs: &[Leg; 6]) -> [[f64; 6]; 6] {
    legs.map(|l| {
        let n = l.d * (1.0 / l.length_mm);
        let m = l.arm.cross(n);
        [n.0[0], n.0[1], n.0[2], m.0[0], m.0[1], m.0[2]]
    })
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
}
