//! A 6-PUS hexaglide, written outside the library against its public API only.
//!
//! Six sliders run on three parallel rails (world x, two sliders each); a leg of fixed length
//! joins each slider's universal joint to a spherical joint of the platform. The platform frame is the PSD frame (as
//! for the hexapod): the PSD faces the source at home `(0, D, 0, 0, 0, 0)`, and the rails lie
//! `H` behind it, so the legs never cross the rays.
//!
//! - Slider `i` moves along `a_i + s_i e` (`e = x`), `a_i` its position at home; its joint is
//!   `q_i = s_i` (mm, 0 at home).
//! - IK (closed form): with the platform joint `P_i = R p_i + t` and `w = P_i - a_i`,
//!   `|w - s e|^2 = L_i^2` gives `s = e.w + sigma_i sqrt((e.w)^2 - |w|^2 + L_i^2)`, `sigma_i` the
//!   side of the platform joint its slider sits on at home (the working branch).
//! - Jacobian of the sliders with respect to a world twist `(v, w)`: row `i` is
//!   `[u_i, r_i x u_i] / (u_i . e)`, `u_i = P_i - a_i - s_i e` the leg, `r_i = R p_i`.
//! - FK: Newton on a twist applied to the current pose (`t += v`, `R <- exp([w]) R`), a 6x6 LU
//!   solve per step on faer, warm-started from the previous pose, cold from home; converged when
//!   every slider matches within 1e-12 mm. A root where the Jacobian's determinant has the other
//!   sign than at home is another assembly mode.
//!
//! `main.rs` runs it; `tests/hexaglide.rs` includes this file and tests it. Adding this
//! mechanism changed no file of the library.

// `!(x > y)` is deliberate: it rejects NaN, which `x <= y` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over the six legs' arrays read like the equations.
#![allow(clippy::needless_range_loop)]

use faer::linalg::solvers::Solve;
use faer::Mat;
use losloc::geometry::{Isometry, Rot3, Vec3};
use losloc::mechanism::{FkError, ForwardSolution, IkError, IkSolution, JointsMm, Kinematics};
use losloc::Pose;
use serde::Serialize;

/// Slider convergence of the FK (mm).
const FK_TOL_MM: f64 = 1e-12;
/// Newton steps before the FK gives up.
const FK_MAX_ITERATIONS: usize = 30;
/// The rail direction (world x).
const RAIL: Vec3 = Vec3([1.0, 0.0, 0.0]);

/// The hexaglide's dimensions (mm, deg).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HexaglideParams {
    /// Distance from the source to the PSD at home.
    pub source_distance_mm: f64,
    /// How far behind the PSD plane the rails lie.
    pub rail_depth_mm: f64,
    /// Radius of the platform joints.
    pub platform_radius_mm: f64,
    /// Angles of the platform joints in the PSD plane.
    pub platform_angles_deg: [f64; 6],
    /// Rail heights (world z): three rails, two sliders each.
    pub rail_heights_mm: [f64; 6],
    /// Along the rail, how far each slider sits from its platform joint at home.
    pub slider_offset_mm: f64,
    /// Every slider is limited to `[-limit, limit]`.
    pub joint_limit_mm: f64,
}

impl Default for HexaglideParams {
    fn default() -> Self {
        HexaglideParams {
            source_distance_mm: 300.0,
            rail_depth_mm: 100.0,
            platform_radius_mm: 75.0,
            platform_angles_deg: [-50.0, 50.0, 70.0, 170.0, 190.0, 290.0],
            rail_heights_mm: [-100.0, -100.0, 0.0, 0.0, 100.0, 100.0],
            slider_offset_mm: 60.0,
            joint_limit_mm: 30.0,
        }
    }
}

/// A hexaglide with its precomputed joints, legs and home state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hexaglide {
    params: HexaglideParams,
    /// Platform joints `p_i` in the platform (PSD) frame.
    platform: [Vec3; 6],
    /// Slider positions at home `a_i` (world).
    rails: [Vec3; 6],
    /// The working branch: `+1` when slider `i` sits at larger x than its platform joint.
    sigma: [f64; 6],
    legs_mm: [f64; 6],
    home: Pose,
    home_det: f64,
}

impl Hexaglide {
    /// The hexaglide of `params`: sliders alternate sides of their platform joints.
    pub fn new(params: HexaglideParams) -> Result<Hexaglide, String> {
        let home = Pose::new(0.0, params.source_distance_mm, 0.0, 0.0, 0.0, 0.0);
        let world_from_home = home.to_isometry();
        let mut h = Hexaglide {
            params,
            platform: [Vec3::ZERO; 6],
            rails: [Vec3::ZERO; 6],
            sigma: [0.0; 6],
            legs_mm: [0.0; 6],
            home,
            home_det: 0.0,
        };
        for i in 0..6 {
            let (s, c) = params.platform_angles_deg[i].to_radians().sin_cos();
            let p = Vec3([
                params.platform_radius_mm * c,
                0.0,
                params.platform_radius_mm * s,
            ]);
            let joint = world_from_home.transform_point(p);
            let sigma = if i % 2 == 0 { 1.0 } else { -1.0 };
            let rail = Vec3([
                joint.0[0] + sigma * params.slider_offset_mm,
                joint.0[1] + params.rail_depth_mm,
                params.rail_heights_mm[i],
            ]);
            h.platform[i] = p;
            h.rails[i] = rail;
            h.sigma[i] = sigma;
            h.legs_mm[i] = (joint - rail).norm();
        }
        h.home_det = h
            .jacobian(&world_from_home, &[0.0; 6])
            .map(|j| determinant(&j))
            .map_err(|e| e.to_string())?;
        if !(h.home_det.abs() > 1e-3) {
            return Err(format!("singular at home (det {:.3e})", h.home_det));
        }
        Ok(h)
    }

    /// The sliders of the platform at `world_from_platform` (closed form).
    fn sliders(&self, world_from_platform: &Isometry) -> Result<JointsMm, IkError> {
        let mut q = [0.0; 6];
        for i in 0..6 {
            let w = world_from_platform.transform_point(self.platform[i]) - self.rails[i];
            let along = w.dot(RAIL);
            let disc = along * along - w.norm_sq() + self.legs_mm[i] * self.legs_mm[i];
            if !(disc > 0.0) {
                return Err(IkError::Unreachable {
                    part: "leg",
                    index: i,
                    quantity: "(e.w)^2 - |w|^2 + L^2 (mm^2)",
                    value: disc,
                    allowed: "positive values (the leg reaches its rail)",
                });
            }
            q[i] = along + self.sigma[i] * disc.sqrt();
        }
        Ok(q)
    }

    /// The sliders' twist Jacobian at `world_from_platform` with sliders `q`.
    fn jacobian(
        &self,
        world_from_platform: &Isometry,
        q: &JointsMm,
    ) -> Result<[[f64; 6]; 6], FkError> {
        let mut j = [[0.0; 6]; 6];
        for i in 0..6 {
            let r = world_from_platform.rot.apply(self.platform[i]);
            let leg = world_from_platform.trans + r - self.rails[i] - RAIL * q[i];
            let along = leg.dot(RAIL);
            if !(along.abs() > 1e-9 * leg.norm()) {
                return Err(FkError::Singular { iteration: 0 });
            }
            let m = r.cross(leg);
            for k in 0..3 {
                j[i][k] = leg.0[k] / along;
                j[i][3 + k] = m.0[k] / along;
            }
        }
        Ok(j)
    }

    /// Newton from `start` to the sliders `q`: the pose and the steps taken.
    fn solve(&self, q: &JointsMm, start: &Pose) -> Result<(Pose, usize), FkError> {
        if !(q.iter().all(|v| v.is_finite()) && start.is_finite()) {
            return Err(FkError::Singular { iteration: 0 });
        }
        let mut frame = start.to_isometry();
        let mut residual = f64::INFINITY;
        for iteration in 0..=FK_MAX_ITERATIONS {
            let at = self
                .sliders(&frame)
                .map_err(|_| FkError::Singular { iteration })?;
            let r: [f64; 6] = std::array::from_fn(|i| q[i] - at[i]);
            residual = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if residual <= FK_TOL_MM {
                let pose = Pose::from_isometry(&frame);
                let det = determinant(&self.jacobian(&frame, q)?);
                if !(det * self.home_det > 0.0) {
                    return Err(FkError::WrongAssembly {
                        det,
                        jacobian: "J",
                        home_positive: self.home_det > 0.0,
                    });
                }
                return Ok((pose, iteration));
            }
            if iteration == FK_MAX_ITERATIONS {
                break;
            }
            let j = self
                .jacobian(&frame, &at)
                .map_err(|_| FkError::Singular { iteration })?;
            let a = Mat::from_fn(6, 6, |r, c| j[r][c]);
            let b = Mat::from_fn(6, 1, |k, _| r[k]);
            let step = a.partial_piv_lu().solve(&b);
            let d: [f64; 6] = std::array::from_fn(|k| step[(k, 0)]);
            if !d.iter().all(|v| v.is_finite()) {
                return Err(FkError::Singular { iteration });
            }
            frame = Isometry::new(
                rotation(Vec3([d[3], d[4], d[5]])).compose(&frame.rot),
                frame.trans + Vec3([d[0], d[1], d[2]]),
            );
        }
        Err(FkError::NotConverged {
            iterations: FK_MAX_ITERATIONS,
            residual,
            unit: "mm",
        })
    }
}

/// The rotation `exp([w])` (Rodrigues).
fn rotation(w: Vec3) -> Rot3 {
    let angle = w.norm();
    if angle == 0.0 {
        return Rot3::IDENTITY;
    }
    let k = w * (1.0 / angle);
    let (s, c) = angle.sin_cos();
    let v = 1.0 - c;
    let [x, y, z] = k.0;
    Rot3([
        [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
        [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
        [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
    ])
}

/// The determinant of a 6x6 matrix (faer).
fn determinant(j: &[[f64; 6]; 6]) -> f64 {
    Mat::from_fn(6, 6, |r, c| j[r][c]).determinant()
}

impl Kinematics for Hexaglide {
    type Warm = Pose;

    fn kind(&self) -> &'static str {
        "6-PUS hexaglide"
    }

    fn joint_names(&self) -> &'static [&'static str; 6] {
        &["s1", "s2", "s3", "s4", "s5", "s6"]
    }

    fn home_pose(&self) -> Pose {
        self.home
    }

    fn joint_limit_mm(&self) -> f64 {
        self.params.joint_limit_mm
    }

    fn inverse(&self, pose: &Pose) -> Result<IkSolution<Pose>, IkError> {
        if !pose.is_finite() {
            return Err(IkError::NonFinite);
        }
        Ok(IkSolution {
            joints: self.sliders(&pose.to_isometry())?,
            warm: *pose,
        })
    }

    fn cold_start(&self) -> Pose {
        self.home
    }

    fn forward(&self, q: &JointsMm, warm: &mut Pose) -> Result<ForwardSolution, FkError> {
        let (pose, iterations) = self.solve(q, warm)?;
        *warm = pose;
        Ok(ForwardSolution { pose, iterations })
    }

    fn home_side(&self, ik: &IkSolution<Pose>) -> bool {
        self.jacobian(&ik.warm.to_isometry(), &ik.joints)
            .is_ok_and(|j| determinant(&j) * self.home_det > 0.0)
    }
}
