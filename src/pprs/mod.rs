//! Inverse and forward kinematics of the 3xPPRS mechanism (the paper's Appendix A) and the frames
//! of `docs/model.md`, and its implementation of the mechanism seam ([`crate::mechanism::Kinematics`]).
//!
//! Chain `i` (angle `theta_i = 2 pi (i-1) / 3`) puts its spherical joint at (Eq. A7)
//! `p_i = Rz(theta_i) [Rb + u_i - L cos phi_i, s_i, L sin phi_i]` in the root frame; the platform
//! joints sit at `Cp_i = Rp (cos theta_i, sin theta_i, 0)` in the centroid frame (Eq. A9).
//! Inverse kinematics is closed form; forward kinematics solves the three constraints
//! `|p_i - p_j|^2 = l^2` (Eq. A10, squared: the paper's typo) by Newton, then builds the centroid
//! frame by Eq. A11-A15. Newton's unknowns are the joints' heights `h_i = L sin phi_i` rather than
//! the angles: on the working branch `0 < phi_i < pi/2`, `L cos phi_i = sqrt(L^2 - h_i^2)`, so a
//! step costs three square roots instead of three sines and cosines, with the same root (the
//! same `p_i`), the same working-mode test (`0 < h_i < L`, and the Jacobian's determinant, whose
//! sign the positive factors `dh_i / dphi_i` leave as it is) and the same failures. World pose of the platform frame:
//! `world_from_platform(q) = world_from_root * root_from_centroid(q) * centroid_from_platform`.

use std::f64::consts::{FRAC_PI_2, PI};

use crate::geometry::{Isometry, Pose, Rot3, Vec3};
use crate::linalg;
use crate::mechanism::{self, BuildError, FkError, JointsMm};

mod admissibility;
mod cold;
mod params;
mod seam;

pub use admissibility::{admissible_cold_fk, ROUND_TRIP_TOL};
pub use params::PprsParams;
pub use seam::KIND;

/// The seam's IK solution of the 3xPPRS: the joints and the FK warm start at the pose's own
/// revolute angles (`warm`'s heights).
pub type IkSolution = mechanism::IkSolution<FkWarm>;

/// Dimensions of the mechanism (mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Link length L.
    pub link_mm: f64,
    /// Platform radius Rp (centroid to spherical joint).
    pub platform_radius_mm: f64,
    /// Base radius Rb.
    pub base_radius_mm: f64,
    /// Distance of the LOS source from the PSD at home along world y.
    pub source_distance_mm: f64,
}

impl Geometry {
    /// The paper's dimensions: L = 164, Rp = 34.89, Rb = 150 mm, source 300 mm from home.
    pub const PAPER: Geometry = Geometry {
        link_mm: 164.0,
        platform_radius_mm: 34.89,
        base_radius_mm: 150.0,
        source_distance_mm: 300.0,
    };

    /// Platform edge `l = Rp sqrt(3)` (Eq. A2).
    pub fn edge_mm(&self) -> f64 {
        self.platform_radius_mm * 3f64.sqrt()
    }
    /// `phi` of every chain at home (q = 0): `cos phi0 = (Rb - Rp) / L`.
    pub fn home_phi(&self) -> f64 {
        ((self.base_radius_mm - self.platform_radius_mm) / self.link_mm).acos()
    }
    /// Centroid height at home, `z0 = sqrt(L^2 - (Rb - Rp)^2)`.
    pub fn home_height_mm(&self) -> f64 {
        self.link_mm * self.home_phi().sin()
    }
}

/// Why inverse kinematics has no solution on the working branch.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// The pose is not finite.
    #[error("the pose is not finite")]
    NonFinite,
    /// Chain `chain` (0-based) would need `sin phi = sin_phi`, outside the working branch (0, 1).
    #[error(
        "chain {} would need sin(phi) = {sin_phi:.6}, outside the working branch (0, 1)",
        .chain + 1
    )]
    OffBranch {
        /// 0-based chain index.
        chain: usize,
        /// The required `sin phi`.
        sin_phi: f64,
    },
}

/// Joint names in the order of `[s1, s2, s3, u1, u2, u3]`.
pub const JOINT_NAMES: [&str; 6] = ["s1", "s2", "s3", "u1", "u2", "u3"];

/// A forward-kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkSolution {
    /// `root_from_centroid`.
    pub root_from_centroid: Isometry,
    /// The joints' heights `h_i = L_i sin phi_i` (mm), Newton's unknowns.
    pub heights_mm: [f64; 3],
    /// Newton iterations used.
    pub iterations: usize,
    /// Final largest constraint residual (mm^2).
    pub residual: f64,
}

/// The model's rail directions `theta_i` (deg).
pub const CHAIN_ANGLES_DEG: [f64; 3] = [0.0, 120.0, 240.0];

/// Newton settings for forward kinematics.
const FK_MAX_ITERATIONS: usize = 30;
const FK_STEP_TOL: f64 = 1e-14;

/// The mechanism: dimensions, joint stroke, and the constant frames of `docs/model.md`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pprs {
    /// Dimensions.
    pub geometry: Geometry,
    /// Every joint is limited to `[-limit, limit]` mm.
    pub joint_limit_mm: f64,
    /// `world_from_root = [Rz(+90 deg) | (0, d + Rp/2, -z0)]`.
    world_from_root: Isometry,
    /// `centroid_from_platform = [Rz(-90 deg) | (-Rp/2, 0, 0)]`.
    centroid_from_platform: Isometry,
    /// `platform_from_psd` (identity by default).
    pub platform_from_psd: Isometry,
    /// `world_from_root.inverse()` and `centroid_from_platform.inverse()`, computed once (the IK
    /// of every measurement needs both; the same expression gives the same bits).
    root_from_world: Isometry,
    platform_from_centroid: Isometry,
    cos_theta: [f64; 3],
    sin_theta: [f64; 3],
    /// The platform's joints' directions around its centroid (Eq. A9): the model's 0, 120,
    /// 240 deg, whatever the rails' angles of a machine as built (the platform is one rigid
    /// triangle, and the FK's frame of its three joints, Eq. A11-A15, assumes it).
    platform_cos: [f64; 3],
    platform_sin: [f64; 3],
    home_det_sign: f64,
    /// Per chain: the link `L_i`, the base radius `Rb_i` (mm) and the rails' direction
    /// `theta_i` (deg): the model's `L`, `Rb` and 0, 120, 240 deg, or a machine's as built.
    links_mm: [f64; 3],
    radii_mm: [f64; 3],
    theta_deg: [f64; 3],
}

impl Pprs {
    /// The paper's mechanism with joints limited to +-30 mm.
    pub fn paper() -> Pprs {
        Pprs::new(Geometry::PAPER, 30.0)
    }

    /// A mechanism of the given dimensions and joint stroke, with the frames of `docs/model.md`.
    pub fn new(geometry: Geometry, joint_limit_mm: f64) -> Pprs {
        let rp = geometry.platform_radius_mm;
        let z0 = geometry.home_height_mm();
        let theta = [0.0, 2.0 * PI / 3.0, 4.0 * PI / 3.0];
        let world_from_root = Isometry::new(
            Rot3::rz(FRAC_PI_2),
            Vec3::new(0.0, geometry.source_distance_mm + rp / 2.0, -z0),
        );
        let centroid_from_platform =
            Isometry::new(Rot3::rz(-FRAC_PI_2), Vec3::new(-rp / 2.0, 0.0, 0.0));
        let mut m = Pprs {
            geometry,
            joint_limit_mm,
            world_from_root,
            centroid_from_platform,
            platform_from_psd: Isometry::IDENTITY,
            root_from_world: world_from_root.inverse(),
            platform_from_centroid: centroid_from_platform.inverse(),
            cos_theta: theta.map(f64::cos),
            sin_theta: theta.map(f64::sin),
            platform_cos: theta.map(f64::cos),
            platform_sin: theta.map(f64::sin),
            home_det_sign: 1.0,
            links_mm: [geometry.link_mm; 3],
            radii_mm: [geometry.base_radius_mm; 3],
            theta_deg: CHAIN_ANGLES_DEG,
        };
        let (_, jac, _) = m.constraints_at(&[0.0; 6], &m.cold_start().heights_mm);
        m.home_det_sign = det3(&jac).signum();
        m
    }

    /// Per chain `[L_1..3, Rb_1..3, theta_1..3]` (mm, deg): the 3xPPRS's geometry values
    /// (`docs/as-built.md`).
    pub fn chain_geometry(&self) -> [f64; 9] {
        let (l, r, t) = (self.links_mm, self.radii_mm, self.theta_deg);
        [l[0], l[1], l[2], r[0], r[1], r[2], t[0], t[1], t[2]]
    }

    /// The machine built with chain geometry `[L_1..3, Rb_1..3, theta_1..3]` (Eq. A7 with
    /// `Rz(theta_i)`, `Rb_i` and `L_i`): the platform, the frames and the working branch's side
    /// are the model's, so that the model's `q = 0` is home.
    ///
    /// # Errors
    /// A value that is not finite, or a link or radius that is not positive.
    pub fn with_chain_geometry(&self, g: &[f64; 9]) -> Result<Pprs, BuildError> {
        if !g.iter().all(|v| v.is_finite()) {
            return Err(BuildError::NotFinite);
        }
        if !g[..6].iter().all(|v| *v > 0.0) {
            return Err(BuildError::Invalid {
                reason: "link or radius not positive",
            });
        }
        let theta = [g[6], g[7], g[8]];
        Ok(Pprs {
            links_mm: [g[0], g[1], g[2]],
            radii_mm: [g[3], g[4], g[5]],
            theta_deg: theta,
            cos_theta: theta.map(|t| t.to_radians().cos()),
            sin_theta: theta.map(|t| t.to_radians().sin()),
            ..*self
        })
    }

    /// The home pose of the platform frame in the world (`q = 0`).
    pub fn home_pose(&self) -> Pose {
        Pose::from_isometry(&self.world_from_platform(&self.root_from_centroid_home()))
    }

    fn root_from_centroid_home(&self) -> Isometry {
        Isometry::new(
            Rot3::IDENTITY,
            Vec3::new(0.0, 0.0, self.geometry.home_height_mm()),
        )
    }

    /// `phi` of every chain at home.
    pub fn home_phi(&self) -> [f64; 3] {
        [self.geometry.home_phi(); 3]
    }

    /// `world_from_root = [Rz(+90 deg) | (0, d + Rp/2, -z0)]` (`docs/model.md`).
    pub fn world_from_root(&self) -> Isometry {
        self.world_from_root
    }

    /// `centroid_from_platform = [Rz(-90 deg) | (-Rp/2, 0, 0)]` (`docs/model.md`).
    pub fn centroid_from_platform(&self) -> Isometry {
        self.centroid_from_platform
    }

    /// `world_from_platform` for a given `root_from_centroid`.
    pub fn world_from_platform(&self, root_from_centroid: &Isometry) -> Isometry {
        self.world_from_root
            .compose(root_from_centroid)
            .compose(&self.centroid_from_platform)
    }

    /// `root_from_centroid` for a given `world_from_platform`.
    pub fn root_from_centroid(&self, world_from_platform: &Isometry) -> Isometry {
        self.root_from_world
            .compose(world_from_platform)
            .compose(&self.platform_from_centroid)
    }

    /// `world_from_psd` for a given `world_from_platform`.
    pub fn world_from_psd(&self, world_from_platform: &Isometry) -> Isometry {
        world_from_platform.compose(&self.platform_from_psd)
    }

    /// Platform joint `i` in the centroid frame (Eq. A9).
    fn platform_joint(&self, i: usize) -> Vec3 {
        let rp = self.geometry.platform_radius_mm;
        Vec3::new(rp * self.platform_cos[i], rp * self.platform_sin[i], 0.0)
    }

    /// Closed-form inverse kinematics (Eq. A6-A9) of a world platform pose on the working branch
    /// `0 < phi_i < pi/2`. Joint limits are not checked here: see
    /// [`Kinematics::check_limits`](crate::mechanism::Kinematics::check_limits).
    pub fn inverse(&self, pose: &Pose) -> Result<IkSolution, IkError> {
        if !pose.is_finite() {
            return Err(IkError::NonFinite);
        }
        self.inverse_iso(&pose.to_isometry())
    }

    /// [`Pprs::inverse`] from a `world_from_platform` transform.
    pub fn inverse_iso(&self, world_from_platform: &Isometry) -> Result<IkSolution, IkError> {
        let rc = self.root_from_centroid(world_from_platform);
        let mut joints = [0.0; 6];
        let mut heights = [0.0; 3];
        for i in 0..3 {
            let p = rc.transform_point(self.platform_joint(i));
            let (c, s) = (self.cos_theta[i], self.sin_theta[i]);
            // loc = Rz(theta_i)^T p
            let loc = [c * p.0[0] + s * p.0[1], -s * p.0[0] + c * p.0[1], p.0[2]];
            let sin_phi = loc[2] / self.links_mm[i];
            if !(sin_phi > 0.0 && sin_phi < 1.0) {
                return Err(IkError::OffBranch { chain: i, sin_phi });
            }
            heights[i] = loc[2];
            joints[i] = loc[1];
            joints[3 + i] = loc[0] - self.radii_mm[i] + self.across(i, loc[2]);
        }
        Ok(IkSolution {
            joints,
            warm: FkWarm {
                heights_mm: heights,
                lu: None,
            },
        })
    }

    /// `L_i cos phi_i` of chain `i` at height `h = L_i sin phi_i` on the working branch:
    /// `sqrt(L_i^2 - h^2)`, as `(L_i - h)(L_i + h)` (no cancellation near `h = L_i`); NaN beyond
    /// the link.
    #[inline(always)]
    fn across(&self, i: usize, h: f64) -> f64 {
        let link = self.links_mm[i];
        ((link - h) * (link + h)).sqrt()
    }

    /// Spherical joint `i` in the root frame for joints `q` at height `h = L sin phi` (Eq. A7),
    /// with its derivative with respect to `h`. Always inlined: FK evaluates it three times per
    /// Newton step, and left to the inliner it was sometimes an out-of-line closure call (10-20%
    /// slower FK depending on how unrelated code split into codegen units).
    #[inline(always)]
    fn chain_point(&self, q: &JointsMm, i: usize, h: f64) -> (Vec3, Vec3) {
        let across = self.across(i, h);
        let (c, s) = (self.cos_theta[i], self.sin_theta[i]);
        let a = self.radii_mm[i] + q[3 + i] - across;
        let b = q[i];
        let da = h / across;
        (
            Vec3::new(c * a - s * b, s * a + c * b, h),
            Vec3::new(c * da, s * da, 1.0),
        )
    }

    /// Residuals of Eq. A10 for pairs (1,2), (2,3), (1,3) at heights `h`, their Jacobian
    /// d/dh (row-major), and the spherical joints they were computed from.
    #[inline]
    fn constraints_at(&self, q: &JointsMm, h: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3], [Vec3; 3]) {
        self.pair_constraints([
            self.chain_point(q, 0, h[0]),
            self.chain_point(q, 1, h[1]),
            self.chain_point(q, 2, h[2]),
        ])
    }

    /// Eq. A10 for pairs (1,2), (2,3), (1,3) from the spherical joints and their derivatives
    /// with respect to each chain's own unknown (a height or an angle): the residuals, the
    /// Jacobian (row-major) and the joints.
    #[inline(always)]
    fn pair_constraints(&self, pts: [(Vec3, Vec3); 3]) -> ([f64; 3], [[f64; 3]; 3], [Vec3; 3]) {
        let l2 = self.geometry.edge_mm().powi(2);
        let mut f = [0.0; 3];
        let mut jac = [[0.0; 3]; 3];
        for (row, (i, j)) in [(0, 1), (1, 2), (0, 2)].into_iter().enumerate() {
            let d = pts[i].0 - pts[j].0;
            f[row] = d.norm_sq() - l2;
            jac[row][i] = 2.0 * d.dot(pts[i].1);
            jac[row][j] = -2.0 * d.dot(pts[j].1);
        }
        (f, jac, pts.map(|p| p.0))
    }

    /// The heights `L_i sin phi_i` of the angles `phi`.
    pub fn heights_of(&self, phi: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| self.links_mm[i] * phi[i].sin())
    }

    /// The angles `phi_i = asin(h_i / L_i)` of the heights `h`.
    pub fn angles_of(&self, h: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| (h[i] / self.links_mm[i]).asin())
    }

    /// [`Pprs::in_working_mode`] at heights `h`: `0 < h_i < L_i` and the determinant's sign.
    pub fn in_working_mode_at(&self, q: &JointsMm, h: &[f64; 3]) -> bool {
        let (_, jac, _) = self.constraints_at(q, h);
        self.working(h, &jac)
    }

    /// `0 < h_i < L_i` and the Jacobian `jac` at `h` of home's sign.
    fn working(&self, h: &[f64; 3], jac: &[[f64; 3]; 3]) -> bool {
        h.iter()
            .zip(&self.links_mm)
            .all(|(&v, &l)| v > 0.0 && v < l)
            && det3(jac) * self.home_det_sign > 0.0
    }

    /// Forward kinematics (Eq. A10-A15) by Newton from `warm` (the previous solve's angles and
    /// Jacobian factors; a cold start is [`Pprs::cold_start`]), which it updates: the factors
    /// always, the angles on success. Accepts only the working assembly mode connected to home.
    pub fn forward(&self, q: &JointsMm, warm: &mut FkWarm) -> Result<FkSolution, FkError> {
        let (root, points) = self.solve_angles(q, warm)?;
        Ok(FkSolution {
            // The spherical joints at the root, from Newton's last evaluation (which is at the
            // root): the frame `centroid_frame(q, &root.x)` builds, without recomputing them.
            root_from_centroid: frame_of_points(&points, self.geometry.edge_mm()),
            heights_mm: root.x,
            iterations: root.iterations,
            residual: root.residual,
        })
    }

    /// The first half of [`Pprs::forward`]: Newton on Eq. A10 and the working-mode check,
    /// without building the centroid frame. Returns Newton's root (`x` holds the heights); the same
    /// Newton iterates, the same failures, in the same cases.
    pub fn forward_angles(
        &self,
        q: &JointsMm,
        warm: &mut FkWarm,
    ) -> Result<linalg::NewtonRoot, FkError> {
        self.solve_angles(q, warm).map(|(root, _)| root)
    }

    /// [`Pprs::forward_angles`] with the spherical joints (Eq. A7) of Newton's last evaluation,
    /// which is at the root (`newton3` returns only right after evaluating at its `x`).
    fn solve_angles(
        &self,
        q: &JointsMm,
        warm: &mut FkWarm,
    ) -> Result<(linalg::NewtonRoot, [Vec3; 3]), FkError> {
        // Residuals are differences of squared lengths near l^2: their rounding level.
        let floor = 8.0 * f64::EPSILON * self.geometry.edge_mm().powi(2);
        let mut points = [Vec3::ZERO; 3];
        let eval = |h: &[f64; 3]| {
            let (f, jac, p) = self.constraints_at(q, h);
            points = p;
            (f, jac)
        };
        let lu = &mut warm.lu;
        let step_tol = FK_STEP_TOL * self.geometry.link_mm;
        let start = warm.heights_mm;
        match linalg::newton3(start, eval, floor, step_tol, FK_MAX_ITERATIONS, lu) {
            Ok(root) if self.working(&root.x, &root.jacobian) => {
                warm.heights_mm = root.x;
                return Ok((root, points));
            }
            _ => {}
        }
        // From afar the heights' Newton can step off the branch (`h_i > L_i`) where the angles'
        // comes back: the angles' Newton from the same start decides, as it did before 0.5.0.
        warm.lu = None;
        let (root, points) =
            self.solve_in_angles(q, self.angles_of(&start), crate::geometry::sin_cos)?;
        warm.heights_mm = self.heights_of(&root.x);
        let root = linalg::NewtonRoot {
            x: warm.heights_mm,
            ..root
        };
        Ok((root, points))
    }

    /// A cold start for [`Pprs::forward`]: home's heights, no factors.
    pub fn cold_start(&self) -> FkWarm {
        self.warm_at(&self.home_phi())
    }

    /// A warm start at the angles `phi`, without factors.
    pub fn warm_at(&self, phi: &[f64; 3]) -> FkWarm {
        FkWarm {
            heights_mm: self.heights_of(phi),
            lu: None,
        }
    }

    /// `root_from_centroid` from the joints and solved heights (Eq. A11-A15).
    pub fn centroid_frame(&self, q: &JointsMm, h: &[f64; 3]) -> Isometry {
        let p = [0, 1, 2].map(|i| self.chain_point(q, i, h[i]).0);
        frame_of_points(&p, self.geometry.edge_mm())
    }

    /// Forward kinematics straight to the world pose of the platform frame.
    pub fn forward_pose(
        &self,
        q: &JointsMm,
        warm: &mut FkWarm,
    ) -> Result<(Pose, FkSolution), FkError> {
        let sol = self.forward(q, warm)?;
        Ok((
            Pose::from_isometry(&self.world_from_platform(&sol.root_from_centroid)),
            sol,
        ))
    }
}

/// `root_from_centroid` from the three spherical joints `p` (root frame) of a platform of edge `l`
/// (Eq. A11-A15).
fn frame_of_points(p: &[Vec3; 3], l: f64) -> Isometry {
    let centroid = (p[0] + p[1] + p[2]) * (1.0 / 3.0); // Eq. A11
    let r1 = (p[0] - centroid) * (3f64.sqrt() / l); // Eq. A12
    let r2 = (p[1] - p[2]) * (1.0 / l); // Eq. A13
    let r3 = r1.cross(r2); // Eq. A14
    Isometry::new(Rot3::from_columns(r1, r2, r3), centroid) // Eq. A15
}

/// What a forward solve carries to the next (a warm start): the joints' heights to start from
/// (`L_i sin phi_i`: [`Pprs::warm_at`] makes one from angles) and the Jacobian factors of the
/// last Newton step. The correction loop keeps one per trial; the factors change only the Newton
/// iterates' cost, the heights pick the assembly mode's root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FkWarm {
    /// Heights (mm) the next solve starts from.
    pub heights_mm: [f64; 3],
    lu: Option<linalg::Lu3>,
}

/// The FK's error for a Newton failure on Eq. A10.
fn newton_failure(e: linalg::NewtonFailure) -> FkError {
    match e {
        linalg::NewtonFailure::Singular { iteration } => FkError::Singular { iteration },
        linalg::NewtonFailure::NotConverged {
            iterations,
            residual,
        } => FkError::NotConverged {
            iterations,
            residual,
            unit: "mm^2",
        },
    }
}

/// Determinant of a row-major 3x3 matrix.
pub fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::{JointLimitError, Kinematics};

    #[test]
    fn home_is_the_papers_home() {
        let m = Pprs::paper();
        let home = m.home_pose();
        let expect = [0.0, 300.0, 0.0, 0.0, 0.0, 0.0];
        for i in 0..6 {
            assert!((home.0[i] - expect[i]).abs() < 1e-12, "{home:?}");
        }
        assert!((m.geometry.home_height_mm() - 116.814759).abs() < 1e-6);
        assert!((m.geometry.home_phi().to_degrees() - 45.4211).abs() < 1e-4);
        let ik = m.inverse(&home).unwrap();
        assert!(ik.joints.iter().all(|v| v.abs() < 1e-12), "{ik:?}");
    }

    #[test]
    fn ik_then_fk_round_trip() {
        let m = Pprs::paper();
        let pose = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let ik = m.inverse(&pose).unwrap();
        m.check_limits(&ik.joints).unwrap();
        let (back, sol) = m.forward_pose(&ik.joints, &mut m.cold_start()).unwrap();
        assert!(sol.iterations < 10);
        for i in 0..6 {
            assert!((back.0[i] - pose.0[i]).abs() < 1e-10, "{back:?}");
        }
    }

    #[test]
    fn angles_then_frame_is_the_forward_solution() {
        let m = Pprs::paper();
        let pose = Pose::new(-12.0, 291.0, 8.0, 11.0, -9.0, 13.0);
        let ik = m.inverse(&pose).unwrap();
        let sol = m.forward(&ik.joints, &mut m.cold_start()).unwrap();
        let root = m.forward_angles(&ik.joints, &mut m.cold_start()).unwrap();
        assert_eq!(
            (root.x, root.iterations, root.residual),
            (sol.heights_mm, sol.iterations, sol.residual)
        );
        assert_eq!(
            m.centroid_frame(&ik.joints, &root.x),
            sol.root_from_centroid
        );
        // The same failure, too: joints with no FK solution connected to home.
        let far = [30.0, -30.0, 30.0, 30.0, -30.0, -30.0];
        assert_eq!(
            m.forward_angles(&far, &mut m.cold_start()).map(|r| r.x),
            m.forward(&far, &mut m.cold_start()).map(|s| s.heights_mm)
        );
    }

    #[test]
    fn off_branch_is_an_error() {
        let m = Pprs::paper();
        let e = m
            .inverse(&Pose::new(0.0, 300.0, 200.0, 0.0, 0.0, 0.0))
            .unwrap_err();
        assert!(matches!(e, IkError::OffBranch { .. }));
        assert_eq!(
            m.inverse(&Pose::new(f64::NAN, 300.0, 0.0, 0.0, 0.0, 0.0)),
            Err(IkError::NonFinite)
        );
    }

    #[test]
    fn limits() {
        let m = Pprs::paper();
        assert!(m.check_limits(&[0.0, 30.0, -30.0, 0.0, 0.0, 0.0]).is_ok());
        let e = m
            .check_limits(&[0.0, 30.5, 0.0, 0.0, 0.0, 0.0])
            .unwrap_err();
        assert_eq!(
            e,
            JointLimitError {
                joint: 1,
                names: &JOINT_NAMES,
                value_mm: 30.5,
                limit_mm: m.joint_limit_mm
            }
        );
        // The first joint beyond its stroke is named, whichever side it is on.
        assert_eq!(
            m.check_limits(&[0.0, 0.0, 0.0, 0.0, -30.5, 31.0])
                .unwrap_err()
                .joint,
            4
        );
        let e = m
            .check_limits(&[0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0])
            .unwrap_err();
        assert_eq!(e.joint, 3);
        assert!(e.value_mm.is_nan());
        // A margin narrows the stroke.
        let e = m
            .check_limits_with_margin(&[0.0, 0.0, 29.8, 0.0, 0.0, 0.0], 0.5)
            .unwrap_err();
        assert_eq!((e.joint, e.limit_mm), (2, m.joint_limit_mm - 0.5));
        assert!(m
            .check_limits_with_margin(&[0.0, 0.0, 29.4, 0.0, 0.0, 0.0], 0.5)
            .is_ok());
    }
}
