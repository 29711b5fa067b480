//! The Jacobian of the whitened residuals in closed form, with one FK per pose.
//!
//! In the reading frame `F` (the mounted PSD seen from the source), a ray from the local origin
//! `o = -F_R^T F_t` along `d = F_R^T u` meets the face `y = 0` at `h = o + t d`, `t = -o_y / d_y`;
//! a change `(do, dd)` moves the hit by `g - d g_y / d_y`, `g = do + t dd` (its `x` and `z`).
//! Each parameter is a `(do, dd)`: the source's offset `do = F_R^T e_i`; the steering's angle
//! `dd = F_R^T du`, `du = (I - u u^T) dv / |v|` for `v = (tan ax', 1, tan az')`; the mounting's
//! offset `do = -M_R^T e_i` and rotation `do = o x w`, `dd = d x w` with `w = J_r(r) e_i`
//! (Rodrigues' right Jacobian); a world twist `(v, w)` of the platform
//! `do = -F_R^T (v + w x (s - t))`, `dd = F_R^T (u x w)`. The PSD's response multiplies the
//! hit's change by its own Jacobian, and its scale and distortion enter it directly. The pose's
//! change per joint offset and geometry value is the implicit function theorem's
//! `dP = (dG/dP)^-1 (d offset - dG/dg dg)` ([`Kinematics::joint_derivatives`]).

use crate::as_built::Built;
use crate::geometry::{Isometry, Pose, Rot3, Vec3};
use crate::linalg::LuFactors;
use crate::mechanism::{DerivativeError, JointDerivatives, Kinematics};
use crate::sensing::PsdResponse;

use super::model::{PredictionError, Problem, Ray};
use super::params::{with_values, Slot};

/// A ray in the reading frame: `F_R`, the local origin and direction, and the hit's `t`.
struct LocalRay {
    rot: Rot3,
    o: Vec3,
    d: Vec3,
    t: f64,
}

impl LocalRay {
    /// The ray `u` from the origin in the reading frame `frame`; `None` when it does not meet the
    /// face from the front.
    fn new(frame: &Isometry, u: Vec3) -> Option<LocalRay> {
        let o = -frame.rot.apply_transpose(frame.trans);
        let d = frame.rot.apply_transpose(u);
        let t = -o.0[1] / d.0[1];
        (d.0[1] > 0.0 && t > 0.0 && t.is_finite()).then_some(LocalRay {
            rot: frame.rot,
            o,
            d,
            t,
        })
    }

    /// The hit `[x, z]`.
    fn hit(&self) -> [f64; 2] {
        let h = self.o + self.d * self.t;
        [h.0[0], h.0[2]]
    }

    /// The hit's change for a local change `(do, dd)`.
    fn moved(&self, d_o: Vec3, d_d: Vec3) -> [f64; 2] {
        let g = d_o + d_d * self.t;
        let k = g.0[1] / self.d.0[1];
        [g.0[0] - self.d.0[0] * k, g.0[2] - self.d.0[2] * k]
    }

    /// The hit's change for a world twist `(v, w)` of the platform whose origin is `t_mm`, the
    /// source at `s_mm`, the ray along `u`.
    fn twisted(&self, (v, w): (Vec3, Vec3), s_mm: Vec3, t_mm: Vec3, u: Vec3) -> [f64; 2] {
        let d_o = -self.rot.apply_transpose(v + w.cross(s_mm - t_mm));
        self.moved(d_o, self.rot.apply_transpose(u.cross(w)))
    }
}

/// Rodrigues' right Jacobian `J_r(r)`: `exp([r + dr]) = exp([r]) exp([J_r dr])` to first order.
fn right_jacobian(r: Vec3) -> [Vec3; 3] {
    let theta2 = r.norm_sq();
    let theta = theta2.sqrt();
    let (a, b) = if theta < 1e-4 {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        (
            (1.0 - theta.cos()) / theta2,
            (theta - theta.sin()) / (theta2 * theta),
        )
    };
    std::array::from_fn(|i| {
        let e = unit(i);
        e - r.cross(e) * a + r.cross(r.cross(e)) * b
    })
}

/// Unit vector `i` of 3.
fn unit(i: usize) -> Vec3 {
    Vec3(std::array::from_fn(|k| if k == i { 1.0 } else { 0.0 }))
}

/// Unit vector `i` of 6.
fn unit6(i: usize) -> [f64; 6] {
    std::array::from_fn(|k| if k == i { 1.0 } else { 0.0 })
}

/// The PSD's response's Jacobian at the hit `[x, z]` (the identity without one), and the
/// reading's derivatives per `sx`, `sz` and `k`.
fn response_derivatives(
    resp: Option<PsdResponse>,
    [x, z]: [f64; 2],
) -> ([[f64; 2]; 2], [[f64; 2]; 3]) {
    let (s, k) = resp.map_or(([0.0; 2], 0.0), |r| (r.scale_error, r.distortion_per_mm2));
    let (gx, gz) = (1.0 + s[0], 1.0 + s[1]);
    let r2 = x * x + z * z;
    let rho = 1.0 + k * r2;
    let jac = [
        [gx * (rho + 2.0 * k * x * x), gx * 2.0 * k * x * z],
        [gz * 2.0 * k * x * z, gz * (rho + 2.0 * k * z * z)],
    ];
    let params = [[x * rho, 0.0], [0.0, z * rho], [gx * x * r2, gz * z * r2]];
    (jac, params)
}

/// `jac * v`.
fn times(jac: &[[f64; 2]; 2], v: [f64; 2]) -> [f64; 2] {
    [
        jac[0][0] * v[0] + jac[0][1] * v[1],
        jac[1][0] * v[0] + jac[1][1] * v[1],
    ]
}

/// The sent direction of the commanded `u` and its derivatives per sent angle `ax'`, `az'`, with
/// the commanded angles `[ax, az]`.
fn steered(built_los: &crate::as_built::BuiltLos, u: Vec3) -> (Vec3, [Vec3; 2], [f64; 2]) {
    let [x, y, z] = u.0;
    let angles = [x.atan2(y), z.atan2(y)];
    let (gain, offset) = built_los
        .steering
        .map_or(([0.0; 2], [0.0; 2]), |st| (st.gain_error, st.offset_rad));
    let sent_angles: [f64; 2] = std::array::from_fn(|i| (1.0 + gain[i]) * angles[i] + offset[i]);
    let v = Vec3::new(sent_angles[0].tan(), 1.0, sent_angles[1].tan());
    let sent = built_los.steering.map_or(u, |st| st.sent(u));
    let norm = v.norm();
    let du = [0, 2].map(|c| {
        let sec2 = 1.0 + v.0[c] * v.0[c];
        let dv = unit(c) * sec2;
        (dv - sent * sent.dot(dv)) * (1.0 / norm)
    });
    (sent, du, angles)
}

/// What the columns of one pose share: its true pose, its reading frame, its pose changes per
/// platform parameter.
struct PoseFrame {
    pose: Pose,
    frame: Isometry,
    dpose: Vec<[f64; 6]>,
    /// The columns of `J_r` at the mounting's rotation vector.
    mount_jr: [Vec3; 3],
}

impl<M: Kinematics> Problem<'_, M> {
    /// The Jacobian of the whitened residuals at `theta` in closed form (column-major: column
    /// `j` at `j * len()`): one FK per pose, [`Kinematics::joint_derivatives`] for the
    /// parameters that move the platform (the module's doc).
    pub fn jacobian(&self, theta: &[f64]) -> Result<Vec<f64>, PredictionError> {
        let values = with_values(self.params, &self.base, theta);
        let built = values.build(self.model)?;
        let m = built.mechanism(self.model);
        let poses = self.true_poses(&built)?;
        let platform: Vec<Slot> = self
            .params
            .iter()
            .map(|p| p.slot)
            .filter(|s| s.moves_the_platform())
            .collect();
        let with_geometry = platform.iter().any(|s| matches!(s, Slot::Geometry(_)));
        let derivatives = if platform.is_empty() {
            Some(vec![JointDerivatives::ZERO; poses.len()])
        } else {
            match self
                .model
                .joint_derivatives(m, &values.geometry, &poses, with_geometry)
            {
                Ok(d) => Some(d),
                Err(DerivativeError::NotTheFkInverse) => None,
                Err(e) => return Err(e.into()),
            }
        };
        // Declined: the platform's columns by central differences through the FK.
        let through_fk = derivatives.is_none();
        let derivatives = derivatives.unwrap_or_else(|| vec![JointDerivatives::ZERO; poses.len()]);
        let platform = if through_fk { Vec::new() } else { platform };
        let mount_jr = right_jacobian(Vec3(values.los.psd_rotation_rad));
        let n = self.len();
        let mut jac = vec![0.0; n * theta.len()];
        let mut row = 0;
        for ((p, pose), d) in self.poses.iter().zip(&poses).zip(&derivatives) {
            let dpose =
                pose_changes(d, &platform).ok_or(PredictionError::Singular { pose: p.pose })?;
            let frame = built
                .los
                .reading_frame(&m.world_from_psd(&pose.to_isometry()));
            let at = PoseFrame {
                pose: *pose,
                frame,
                dpose,
                mount_jr,
            };
            for (ray, r) in p.rays.iter().enumerate() {
                let columns = self
                    .ray_columns(&built, &at, r)
                    .ok_or(PredictionError::Miss { pose: p.pose, ray })?;
                for (j, c) in columns.iter().enumerate() {
                    jac[j * n + row] = c[0] / r.sigma_mm;
                    jac[j * n + row + 1] = c[1] / r.sigma_mm;
                }
                row += 2;
            }
        }
        if through_fk {
            let frames = self.psd_frames(&built)?;
            for (j, p) in self.params.iter().enumerate() {
                if p.slot.moves_the_platform() {
                    self.central_column(theta, &frames, j, &mut jac[j * n..(j + 1) * n])?;
                }
            }
        }
        Ok(jac)
    }

    /// The derivatives of one ray's reading (mm) per parameter; `None` when it misses.
    fn ray_columns(&self, built: &Built<M>, at: &PoseFrame, r: &Ray) -> Option<Vec<[f64; 2]>> {
        let los = &built.los;
        let (sent, du, angles) = steered(los, r.commanded);
        let ray = LocalRay::new(&at.frame, sent)?;
        let (resp, resp_params) = response_derivatives(los.response, ray.hit());
        let s_mm = los.source_mm.unwrap_or(Vec3::ZERO);
        let t_mm = at.pose.position_mm();
        let axes = at.pose.angle_axes();
        let per_pose: [[f64; 2]; 6] = std::array::from_fn(|k| {
            let twist = if k < 3 {
                (unit(k), Vec3::ZERO)
            } else {
                (Vec3::ZERO, axes[k - 3] * 1f64.to_radians())
            };
            times(&resp, ray.twisted(twist, s_mm, t_mm, sent))
        });
        let mount_rot = los.mount.map_or(Rot3::IDENTITY, |m| m.rot);
        let mut platform = at.dpose.iter();
        let out = self
            .params
            .iter()
            .map(|p| {
                let hit = match p.slot {
                    Slot::JointOffset(_) | Slot::Geometry(_) => {
                        let dp = platform.next().copied().unwrap_or([0.0; 6]);
                        let mut c = [0.0; 2];
                        for k in 0..6 {
                            c[0] += per_pose[k][0] * dp[k];
                            c[1] += per_pose[k][1] * dp[k];
                        }
                        return c;
                    }
                    Slot::Source(i) => ray.moved(ray.rot.apply_transpose(unit(i)), Vec3::ZERO),
                    Slot::SteeringGain(i) => {
                        ray.moved(Vec3::ZERO, ray.rot.apply_transpose(du[i] * angles[i]))
                    }
                    Slot::SteeringOffset(i) => {
                        ray.moved(Vec3::ZERO, ray.rot.apply_transpose(du[i]))
                    }
                    Slot::PsdOffset(i) => {
                        ray.moved(-mount_rot.apply_transpose(unit(i)), Vec3::ZERO)
                    }
                    Slot::PsdRotation(i) => {
                        let w = at.mount_jr[i];
                        ray.moved(ray.o.cross(w), ray.d.cross(w))
                    }
                    Slot::PsdScale(i) => return resp_params[i],
                    Slot::PsdDistortion => return resp_params[2],
                };
                times(&resp, hit)
            })
            .collect();
        Some(out)
    }
}

/// The pose's change per platform parameter (`slots`, in order): `(dG/dP)^-1 e_i` per joint
/// offset `i`, `-(dG/dP)^-1 dG/dg_j` per geometry value `j`; `None` when `dG/dP` is singular.
fn pose_changes(d: &JointDerivatives, slots: &[Slot]) -> Option<Vec<[f64; 6]>> {
    if slots.is_empty() {
        return Some(Vec::new());
    }
    let columns: [[f64; 6]; 6] = std::array::from_fn(|k| std::array::from_fn(|i| d.pose[i][k]));
    let lu = LuFactors::factor(&columns).ok()?;
    slots
        .iter()
        .map(|s| {
            let rhs = match *s {
                Slot::JointOffset(i) => unit6(i),
                Slot::Geometry(j) => d.geometry[j].map(|v| -v),
                _ => [0.0; 6],
            };
            lu.solve(&rhs).ok()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::as_built::{LosErrors, MachineValues, Tolerances};
    use crate::calibration::model::PoseRays;
    use crate::calibration::params::{parameters, Group};
    use crate::hexapod::Hexapod;
    use crate::mechanisms::Mechanism;
    use crate::pprs::Pprs;

    /// A machine with every term away from the model: each geometry value moved (a length by
    /// tens of micrometres, an angle by about as much at the radius), every offset and every LOS
    /// term nonzero.
    fn machine<M: Kinematics>(model: &M) -> MachineValues {
        let mut geometry = model.geometry();
        let mean = geometry;
        for (i, v) in geometry.as_mut_slice().iter_mut().enumerate() {
            *v += model.geometry_sigma(0.03, i, &mean) * ((i as f64) * 1.7).sin();
        }
        MachineValues {
            geometry,
            joint_offset_mm: [0.05, -0.04, 0.03, -0.06, 0.02, 0.07],
            eta: [0.0; 6],
            backlash_mm: 0.0,
            los: LosErrors {
                source_offset_mm: [0.02, -0.03, 0.015],
                steering_gain_error: [2e-4, -1.5e-4],
                steering_offset_rad: [3e-5, -2e-5],
                psd_offset_mm: [0.02, 0.01, -0.025],
                psd_rotation_rad: [5e-5, -4e-5, 6e-5],
                psd_scale_error: [1e-4, -2e-4],
                psd_distortion_per_mm2: 3e-4,
            },
        }
    }

    /// Ten poses about home (millimetres and a degree away), each with four rays aimed at
    /// targets 4 mm from the PSD's centre on the model.
    fn poses<M: Kinematics>(model: &M) -> Vec<PoseRays> {
        let home = model.home_pose();
        (0..10)
            .map(|k| {
                let mut pose = home;
                for (i, v) in pose.0.iter_mut().enumerate() {
                    *v += 2.0 * ((k * 6 + i) as f64 * 0.9).sin();
                }
                let psd = model.world_from_psd(&pose.to_isometry());
                let rays = [[4.0, 4.0], [-4.0, 4.0], [-4.0, -4.0], [4.0, -4.0]]
                    .map(|[x, z]| Ray {
                        commanded: psd.transform_point(Vec3::new(x, 0.0, z)).normalized(),
                        read_mm: [x, z],
                        sigma_mm: 1e-3,
                    })
                    .to_vec();
                let q_mm = model.inverse(&pose).map(|ik| ik.joints);
                PoseRays {
                    pose: k as u64,
                    q_mm: q_mm.unwrap_or([0.0; 6]),
                    rays,
                }
            })
            .collect()
    }

    /// The worst column's largest difference between the closed form and central differences,
    /// relative to the column's largest entry, and the column.
    fn worst_column<M: Kinematics>(model: &M) -> (f64, String) {
        let values = machine(model);
        let params = parameters(model, &values, &Tolerances::default(), &Group::ALL);
        let poses = poses(model);
        let problem = Problem {
            model,
            base: values,
            params: &params,
            poses: &poses,
        };
        let theta = crate::calibration::params::get_all(&params, &values);
        let (exact, central) = match (problem.jacobian(&theta), problem.central_jacobian(&theta)) {
            (Ok(a), Ok(b)) => (a, b),
            (a, b) => panic!("no Jacobian: {a:?} {b:?}"),
        };
        let n = problem.len();
        let mut worst = (0.0, String::new());
        for (j, p) in params.iter().enumerate() {
            let (a, c) = (&exact[j * n..(j + 1) * n], &central[j * n..(j + 1) * n]);
            let scale = c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(scale > 0.0, "{}: a column of zeros", p.name);
            let diff = a
                .iter()
                .zip(c)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            if diff / scale >= worst.0 {
                worst = (diff / scale, p.name.clone());
            }
        }
        worst
    }

    /// The hexapod without its closed-form `joint_derivatives`: a mechanism of a user's own,
    /// which the default's central differences of the IK serve.
    struct Plain(Hexapod);

    impl Kinematics for Plain {
        type Warm = crate::hexapod::HexWarm;
        fn kind(&self) -> &'static str {
            "plain"
        }
        fn joint_names(&self) -> &'static [&'static str; 6] {
            self.0.joint_names()
        }
        fn home_pose(&self) -> Pose {
            Kinematics::home_pose(&self.0)
        }
        fn joint_limit_mm(&self) -> f64 {
            Kinematics::joint_limit_mm(&self.0)
        }
        fn inverse(
            &self,
            pose: &Pose,
        ) -> Result<crate::mechanism::IkSolution<Self::Warm>, crate::mechanism::IkError> {
            Kinematics::inverse(&self.0, pose)
        }
        fn cold_start(&self) -> Self::Warm {
            Kinematics::cold_start(&self.0)
        }
        fn forward(
            &self,
            q: &crate::mechanism::JointsMm,
            warm: &mut Self::Warm,
        ) -> Result<crate::mechanism::ForwardSolution, crate::mechanism::FkError> {
            Kinematics::forward(&self.0, q, warm)
        }
        fn home_side(&self, ik: &crate::mechanism::IkSolution<Self::Warm>) -> bool {
            self.0.home_side(ik)
        }
        fn geometry(&self) -> crate::mechanism::GeometryValues {
            self.0.geometry()
        }
        fn built(
            &self,
            geometry: &crate::mechanism::GeometryValues,
        ) -> Result<(Plain, crate::mechanism::JointsMm), crate::mechanism::BuildError> {
            self.0.built(geometry).map(|(m, shift)| (Plain(m), shift))
        }
    }

    #[test]
    fn the_default_joint_derivatives_serve_a_mechanism_of_its_own() {
        let (worst, name) = worst_column(&Plain(Hexapod::default_geometry()));
        assert!(worst <= 1e-6, "{name}: {worst:e}");
    }

    #[test]
    fn the_closed_form_jacobian_is_the_central_differences_on_the_hexapod() {
        let (worst, name) = worst_column(&Mechanism::Hexapod(Hexapod::default_geometry()));
        assert!(worst <= 1e-6, "{name}: {worst:e}");
    }

    #[test]
    fn the_closed_form_jacobian_is_the_central_differences_on_the_pprs() {
        let (worst, name) = worst_column(&Mechanism::Pprs(Pprs::paper()));
        assert!(worst <= 1e-6, "{name}: {worst:e}");
    }
}
