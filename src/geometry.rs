//! Poses, rigid transforms and fixed X-Y-Z Euler angles (the paper's Eq. 8, 11).
//!
//! A pose vector is `P = [x, y, z, gamma, beta, alpha]` in millimetres and degrees, with the rotation
//! `R = Rz(alpha) * Ry(beta) * Rx(gamma)` (fixed X-Y-Z angles about the reference frame's axes). Its
//! inverse is the paper's Eq. 11: `beta = atan2(-r31, sqrt(r11^2 + r21^2))`,
//! `alpha = atan2(r21 / cos beta, r11 / cos beta)`, `gamma = atan2(r32 / cos beta, r33 / cos beta)`.
//! Inside the crate angles are radians; [`Pose`] is the only type that carries degrees.

use std::ops::{Add, Mul, Neg, Sub};

mod trig;
pub use trig::sin_cos;

/// A 3-vector (a point or a direction; the transform methods say which).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec3(pub [f64; 3]);

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3([0.0; 3]);

    /// Builds a vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3([x, y, z])
    }
    /// Dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.0[0] * o.0[0] + self.0[1] * o.0[1] + self.0[2] * o.0[2]
    }
    /// Cross product `self x o`.
    pub fn cross(self, o: Vec3) -> Vec3 {
        let [a1, a2, a3] = self.0;
        let [b1, b2, b3] = o.0;
        Vec3([a2 * b3 - a3 * b2, a3 * b1 - a1 * b3, a1 * b2 - a2 * b1])
    }
    /// Euclidean norm.
    pub fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }
    /// Squared Euclidean norm.
    pub fn norm_sq(self) -> f64 {
        self.dot(self)
    }
    /// `self / |self|`.
    pub fn normalized(self) -> Vec3 {
        self * (1.0 / self.norm())
    }
    /// True when every component is finite.
    pub fn is_finite(self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] + o.0[0], self.0[1] + o.0[1], self.0[2] + o.0[2]])
    }
}
impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3([self.0[0] - o.0[0], self.0[1] - o.0[1], self.0[2] - o.0[2]])
    }
}
impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        Vec3([-self.0[0], -self.0[1], -self.0[2]])
    }
}
impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        Vec3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
}

/// A 3x3 rotation matrix, row-major: `m[r][c]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rot3(pub [[f64; 3]; 3]);

impl Rot3 {
    /// The identity rotation.
    pub const IDENTITY: Rot3 = Rot3([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);

    /// Rotation about x by `a` radians.
    pub fn rx(a: f64) -> Rot3 {
        let (s, c) = sin_cos(a);
        Rot3([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    }
    /// Rotation about y by `a` radians.
    pub fn ry(a: f64) -> Rot3 {
        let (s, c) = sin_cos(a);
        Rot3([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    }
    /// Rotation about z by `a` radians (Eq. A8).
    pub fn rz(a: f64) -> Rot3 {
        let (s, c) = sin_cos(a);
        Rot3([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    }
    /// `Rz(alpha) * Ry(beta) * Rx(gamma)` from fixed X-Y-Z angles in radians.
    pub fn from_euler_xyz(gamma: f64, beta: f64, alpha: f64) -> Rot3 {
        let (sg, cg) = sin_cos(gamma);
        let (sb, cb) = sin_cos(beta);
        let (sa, ca) = sin_cos(alpha);
        Rot3::from_euler_sin_cos((sg, cg), (sb, cb), (sa, ca))
    }
    /// [`Rot3::from_euler_xyz`] from the angles' sines and cosines.
    fn from_euler_sin_cos(
        (sg, cg): (f64, f64),
        (sb, cb): (f64, f64),
        (sa, ca): (f64, f64),
    ) -> Rot3 {
        Rot3([
            [ca * cb, ca * sb * sg - sa * cg, ca * sb * cg + sa * sg],
            [sa * cb, sa * sb * sg + ca * cg, sa * sb * cg - ca * sg],
            [-sb, cb * sg, cb * cg],
        ])
    }
    /// Fixed X-Y-Z angles `(gamma, beta, alpha)` in radians, by the paper's Eq. 11.
    ///
    /// Exact inverse of [`Rot3::from_euler_xyz`] for `|beta| < 90 deg`; the gimbal-lock case
    /// `cos beta = 0` is outside the mechanism's reach (|beta| < 40 deg) and returns `alpha = 0`.
    pub fn to_euler_xyz(&self) -> (f64, f64, f64) {
        let m = &self.0;
        let cb = (m[0][0] * m[0][0] + m[1][0] * m[1][0]).sqrt();
        let beta = (-m[2][0]).atan2(cb);
        if cb == 0.0 {
            return ((-m[1][2]).atan2(m[1][1]), beta, 0.0);
        }
        // Dividing both atan2 arguments by cos(beta) > 0 does not change the angle (Eq. 11).
        let alpha = m[1][0].atan2(m[0][0]);
        let gamma = m[2][1].atan2(m[2][2]);
        (gamma, beta, alpha)
    }
    /// The rotation of this matrix's Euler angles, `from_euler_xyz(to_euler_xyz())` (Eq. 11,
    /// then Eq. 8: what makes a nearly orthonormal matrix a rotation), from the angles' sines and
    /// cosines read off the matrix as `to_euler_xyz`'s `atan2(y, x)` would take them,
    /// `(y, x) / |(y, x)|`: no arctangent and no sine. At the gimbal lock (`cos beta = 0`) and
    /// for a matrix that is not finite, through the angles.
    pub fn euler_rebuilt(&self) -> Rot3 {
        let m = &self.0;
        let cb2 = m[0][0] * m[0][0] + m[1][0] * m[1][0];
        let cb = cb2.sqrt();
        let nb = (cb2 + m[2][0] * m[2][0]).sqrt();
        let ng = (m[2][1] * m[2][1] + m[2][2] * m[2][2]).sqrt();
        if !(cb > 0.0 && cb.is_finite() && nb.is_finite() && ng > 0.0 && ng.is_finite()) {
            let (g, b, a) = self.to_euler_xyz();
            return Rot3::from_euler_xyz(g, b, a);
        }
        Rot3::from_euler_sin_cos(
            (m[2][1] / ng, m[2][2] / ng),
            (-m[2][0] / nb, cb / nb),
            (m[1][0] / cb, m[0][0] / cb),
        )
    }
    /// The rotation by the rotation vector `omega` (angle `|omega|` radians about `omega / |omega|`,
    /// Rodrigues' formula); the identity for the zero vector.
    pub fn from_rotation_vector(omega: Vec3) -> Rot3 {
        let theta = omega.norm();
        let k = if theta > 0.0 {
            omega * (1.0 / theta)
        } else {
            Vec3::ZERO
        };
        let (s, c) = sin_cos(theta);
        let v = 1.0 - c;
        let [x, y, z] = k.0;
        Rot3([
            [c + x * x * v, x * y * v - z * s, x * z * v + y * s],
            [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
            [z * x * v - y * s, z * y * v + x * s, c + z * z * v],
        ])
    }
    /// Builds a rotation from its three columns.
    pub fn from_columns(c1: Vec3, c2: Vec3, c3: Vec3) -> Rot3 {
        Rot3([
            [c1.0[0], c2.0[0], c3.0[0]],
            [c1.0[1], c2.0[1], c3.0[1]],
            [c1.0[2], c2.0[2], c3.0[2]],
        ])
    }
    /// Column `c`.
    pub fn column(&self, c: usize) -> Vec3 {
        Vec3([self.0[0][c], self.0[1][c], self.0[2][c]])
    }
    /// The transpose (the inverse of a rotation).
    pub fn transpose(&self) -> Rot3 {
        let m = &self.0;
        Rot3([
            [m[0][0], m[1][0], m[2][0]],
            [m[0][1], m[1][1], m[2][1]],
            [m[0][2], m[1][2], m[2][2]],
        ])
    }
    /// `self * v`.
    pub fn apply(&self, v: Vec3) -> Vec3 {
        let m = &self.0;
        Vec3([
            m[0][0] * v.0[0] + m[0][1] * v.0[1] + m[0][2] * v.0[2],
            m[1][0] * v.0[0] + m[1][1] * v.0[1] + m[1][2] * v.0[2],
            m[2][0] * v.0[0] + m[2][1] * v.0[1] + m[2][2] * v.0[2],
        ])
    }
    /// `self^T * v`.
    pub fn apply_transpose(&self, v: Vec3) -> Vec3 {
        Vec3([
            self.column(0).dot(v),
            self.column(1).dot(v),
            self.column(2).dot(v),
        ])
    }
    /// Matrix product `self * o`.
    pub fn compose(&self, o: &Rot3) -> Rot3 {
        Rot3::from_columns(
            self.apply(o.column(0)),
            self.apply(o.column(1)),
            self.apply(o.column(2)),
        )
    }
}

/// A rigid transform `b_from_a`: maps coordinates in frame a to frame b (`p_b = rot * p_a + trans`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Isometry {
    /// Orientation of frame a's axes in frame b.
    pub rot: Rot3,
    /// Origin of frame a in frame b.
    pub trans: Vec3,
}

impl Isometry {
    /// The identity transform.
    pub const IDENTITY: Isometry = Isometry {
        rot: Rot3::IDENTITY,
        trans: Vec3::ZERO,
    };

    /// Builds a transform from a rotation and a translation.
    pub const fn new(rot: Rot3, trans: Vec3) -> Self {
        Isometry { rot, trans }
    }
    /// Maps a point (rotation and translation).
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rot.apply(p) + self.trans
    }
    /// Maps a direction (rotation only).
    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.rot.apply(v)
    }
    /// Maps a point of frame b back into frame a.
    pub fn inverse_transform_point(&self, p: Vec3) -> Vec3 {
        self.rot.apply_transpose(p - self.trans)
    }
    /// `c_from_a = self(c_from_b) * o(b_from_a)`.
    pub fn compose(&self, o: &Isometry) -> Isometry {
        Isometry {
            rot: self.rot.compose(&o.rot),
            trans: self.transform_point(o.trans),
        }
    }
    /// The inverse transform `a_from_b`.
    pub fn inverse(&self) -> Isometry {
        let rt = self.rot.transpose();
        Isometry {
            rot: rt,
            trans: -rt.apply(self.trans),
        }
    }
}

/// A 6-DOF pose vector `[x, y, z, gamma, beta, alpha]` in mm and degrees (fixed X-Y-Z angles).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Pose(pub [f64; 6]);

impl Pose {
    /// Builds a pose from position (mm) and fixed X-Y-Z angles (deg).
    pub const fn new(
        x_mm: f64,
        y_mm: f64,
        z_mm: f64,
        gamma_deg: f64,
        beta_deg: f64,
        alpha_deg: f64,
    ) -> Self {
        Pose([x_mm, y_mm, z_mm, gamma_deg, beta_deg, alpha_deg])
    }
    /// Position in mm.
    pub fn position_mm(&self) -> Vec3 {
        Vec3([self.0[0], self.0[1], self.0[2]])
    }
    /// The transform `reference_from_frame` that this pose describes.
    pub fn to_isometry(&self) -> Isometry {
        let [_, _, _, g, b, a] = self.0;
        Isometry {
            rot: Rot3::from_euler_xyz(g.to_radians(), b.to_radians(), a.to_radians()),
            trans: self.position_mm(),
        }
    }
    /// The pose vector of a transform (Eq. 11).
    pub fn from_isometry(t: &Isometry) -> Pose {
        let (g, b, a) = t.rot.to_euler_xyz();
        let p = t.trans.0;
        Pose([
            p[0],
            p[1],
            p[2],
            g.to_degrees(),
            b.to_degrees(),
            a.to_degrees(),
        ])
    }
    /// Component-wise `self - o`, with angle differences wrapped into (-180, 180] deg.
    pub fn offset_from(&self, o: &Pose) -> [f64; 6] {
        let mut d = [0.0; 6];
        for (i, di) in d.iter_mut().enumerate() {
            let v = self.0[i] - o.0[i];
            *di = if i < 3 { v } else { wrap_deg(v) };
        }
        d
    }
    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.0.iter().all(|v| v.is_finite())
    }
    /// The world angular velocity per radian of each angle `(gamma, beta, alpha)`: `R e_x`,
    /// `Rz(alpha) e_y`, `e_z` (`dR / d angle_k = [w_k]x R` for `R = Rz Ry Rx`).
    pub fn angle_axes(&self) -> [Vec3; 3] {
        let [_, _, _, g, b, a] = self.0;
        let rot = Rot3::from_euler_xyz(g.to_radians(), b.to_radians(), a.to_radians());
        let (sa, ca) = sin_cos(a.to_radians());
        [
            rot.column(0),
            Vec3::new(-sa, ca, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ]
    }
}

/// Wraps an angle in degrees into (-180, 180].
pub fn wrap_deg(v: f64) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn euler_matches_elementary_rotations() {
        let (g, b, a) = (0.3, -0.2, 0.7);
        let r = Rot3::rz(a).compose(&Rot3::ry(b)).compose(&Rot3::rx(g));
        let e = Rot3::from_euler_xyz(g, b, a);
        for i in 0..3 {
            for j in 0..3 {
                assert!((r.0[i][j] - e.0[i][j]).abs() < 1e-15);
            }
        }
        let (g2, b2, a2) = e.to_euler_xyz();
        assert!((g - g2).abs() < 1e-15 && (b - b2).abs() < 1e-15 && (a - a2).abs() < 1e-15);
    }

    #[test]
    fn euler_rebuilt_is_the_rotation_of_the_angles() {
        // Perturbed rotations (the raw matrices of Eq. 9 are rotations to rounding and noise),
        // in every quadrant of alpha and gamma; a fixed LCG, the same matrices on every run.
        let mut state: u64 = 7;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..10_000 {
            let r = Rot3::from_euler_xyz(6.0 * next(), 3.0 * next(), 6.0 * next());
            let mut raw = r;
            for row in &mut raw.0 {
                for v in row {
                    *v += 1e-6 * next();
                }
            }
            let (g, b, a) = raw.to_euler_xyz();
            let through_angles = Rot3::from_euler_xyz(g, b, a);
            let rebuilt = raw.euler_rebuilt();
            for i in 0..3 {
                for j in 0..3 {
                    let d = (rebuilt.0[i][j] - through_angles.0[i][j]).abs();
                    assert!(d <= 1e-15, "{raw:?}: {d:e}");
                }
            }
        }
        let nan = Rot3([[f64::NAN; 3]; 3]).euler_rebuilt();
        assert!(nan.0.iter().flatten().all(|v| v.is_nan()));
        // The gimbal lock goes through the angles.
        let lock = Rot3::from_euler_xyz(0.2, std::f64::consts::FRAC_PI_2, 0.0);
        let locked = Rot3([
            [0.0, lock.0[0][1], lock.0[0][2]],
            [0.0, lock.0[1][1], lock.0[1][2]],
            lock.0[2],
        ]);
        let (g, b, a) = locked.to_euler_xyz();
        assert_eq!(locked.euler_rebuilt(), Rot3::from_euler_xyz(g, b, a));
    }

    #[test]
    fn isometry_inverse_and_compose() {
        let t = Pose::new(1.0, 2.0, 3.0, 10.0, -20.0, 30.0).to_isometry();
        let id = t.compose(&t.inverse());
        let p = Vec3::new(0.5, -0.25, 4.0);
        let q = id.transform_point(p);
        assert!((p - q).norm() < 1e-14);
        assert!((t.inverse_transform_point(t.transform_point(p)) - p).norm() < 1e-14);
    }

    #[test]
    fn wrap_deg_ranges() {
        assert_eq!(wrap_deg(10.0), 10.0);
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert!((wrap_deg(359.0) + 1.0).abs() < 1e-12);
        assert!((wrap_deg(-541.0) - 179.0).abs() < 1e-12);
    }
}
