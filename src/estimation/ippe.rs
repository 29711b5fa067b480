//! The two planar-pose hypotheses of the PSD seen from the source: Infinitesimal Plane-based Pose
//! Estimation (IPPE, Collins & Bartoli 2014, "Infinitesimal Plane-Based Pose Estimation", IJCV
//! 109:252-286, Algorithm 1).
//!
//! The source at the world origin is treated as a calibrated pinhole camera and the PSD plane as a
//! planar target. The bundle is narrow (a few degrees), so the plane's pose has the classic
//! two-fold ambiguity: the true pose and a "mirror" whose normal is (nearly) the true normal
//! reflected about the line of sight explain the readings almost equally well. IPPE returns both
//! in closed form; the maximum-likelihood estimator refines each.
//!
//! Conventions:
//! - Camera frame `C`: a rotation whose columns `(e1, e2, w)` are right-handed, `w` the mean ray
//!   direction [`Aim::mean_direction`] and `e1, e2` from [`perpendicular_basis`]. A world direction
//!   `u` has camera coordinates `c = C^T u` and normalized image coordinates
//!   `v = (c_x / c_z, c_y / c_z)` (unit focal length, looking along `+w`).
//! - IPPE's plane frame: the plane is its `z = 0` plane, with model points `(x_L, z_L, 0)` centred
//!   on their mean. Its axes `X, Y` are the PSD's `x, z` axes, so its normal `Z = X x Y` is minus
//!   the PSD's `y` axis (the PSD's normal).
//! - IPPE's rotation `R` and translation `t` map plane coordinates into the camera frame:
//!   `c = R p + t`.
//!
//! Steps: (1) image coordinates of the rays; (2) centred plane coordinates, Hartley-normalized
//! with the image coordinates; (3) the plane-to-image homography by DLT with `h33 = 1` (8x8 normal
//! equations); (4) IPPE's closed-form decomposition of the homography's Jacobian at the plane
//! origin into two rotations; (5) for each, the translation by linear least squares on the
//! collinearity of every hit with its ray; (6) the PSD frame from IPPE's.

use crate::geometry::{Isometry, Rot3, Vec3};
use crate::linalg;
use crate::sensing::{perpendicular_basis, Aim, Readings, MAX_RAYS};

/// Fewest correspondences a homography needs.
const MIN_POINTS: usize = 4;

/// A point set whose 2x2 scatter has `det <= COLLINEAR_RTOL * lambda_max^2` (smallest over largest
/// principal spread squared below this) is treated as collinear.
const COLLINEAR_RTOL: f64 = 1e-10;

/// The two planar-pose hypotheses (IPPE, Collins & Bartoli 2014) of a plane seen from the origin:
/// for each, `world_from_psd`. None when the points are degenerate (collinear) or the numbers are
/// not finite.
///
/// The hypotheses come in order of their PSD-plane residual (the sum over rays of the squared
/// distance between the reading and the ray's hit on the hypothesis' plane, in its frame): the
/// better one first. Both rotations are orthonormal and right-handed. Exact readings give the true
/// pose as one of the two up to rounding (see the tests for the accuracy achieved).
pub(crate) fn planar_hypotheses(aim: &Aim, readings: &Readings) -> Option<[Isometry; 2]> {
    let n = aim.len();
    if !(MIN_POINTS..=MAX_RAYS).contains(&n) || readings.len() != n {
        return None;
    }
    let dirs = aim.directions();
    if !(readings.iter().flatten().all(|v| v.is_finite()) && dirs.iter().all(|u| u.is_finite())) {
        return None;
    }

    // (1) The camera frame and the normalized image coordinates.
    let w = aim.mean_direction();
    if !w.is_finite() {
        return None;
    }
    let (e1, e2) = perpendicular_basis(w);
    let cam = Rot3::from_columns(e1, e2, w);
    let mut img = [[0.0; 2]; MAX_RAYS];
    for (v, u) in img.iter_mut().zip(dirs) {
        let c = cam.apply_transpose(*u);
        if !(c.0[2] > 0.0) {
            return None;
        }
        *v = [c.0[0] / c.0[2], c.0[1] / c.0[2]];
    }
    let img = &img[..n];

    // (2) Centred plane coordinates; Hartley normalization of both point sets.
    let p_mean = centroid(readings);
    let mut plane = [[0.0; 2]; MAX_RAYS];
    for (p, r) in plane.iter_mut().zip(readings.iter()) {
        *p = [r[0] - p_mean[0], r[1] - p_mean[1]];
    }
    let plane = &plane[..n];
    let plane_norm = Normalization::of(plane)?;
    let img_norm = Normalization::of(img)?;

    // (3) The homography plane -> image, then (4) IPPE's two rotations (camera from plane).
    let h = homography(plane, img, &plane_norm, &img_norm)?;
    let rotations = ippe_rotations(&h)?;

    // (5), (6) Each rotation in the PSD's axes, its translation, the PSD origin.
    let mut out = [Isometry::IDENTITY; 2];
    for (iso, r) in out.iter_mut().zip(&rotations) {
        let world = cam.compose(r);
        let rot = psd_rotation(world.column(0), world.column(1))?;
        let centre = translation(&rot, dirs, plane)?;
        let origin = centre - rot.apply(Vec3::new(p_mean[0], 0.0, p_mean[1]));
        *iso = Isometry::new(rot, origin);
    }
    if !out
        .iter()
        .all(|h| h.trans.is_finite() && h.rot.0.iter().flatten().all(|v| v.is_finite()))
    {
        return None;
    }
    let residuals = out.map(|h| plane_residual_sq(&h, aim, readings));
    if residuals[1].total_cmp(&residuals[0]).is_lt() {
        out.swap(0, 1);
    }
    Some(out)
}

/// The mean of 2-D points.
fn centroid(points: &[[f64; 2]]) -> [f64; 2] {
    let s = points
        .iter()
        .fold([0.0; 2], |s, p| [s[0] + p[0], s[1] + p[1]]);
    let k = 1.0 / points.len() as f64;
    [s[0] * k, s[1] * k]
}

/// Hartley's normalization of a 2-D point set: `p' = scale * (p - mean)`, with the mean distance of
/// `p'` from the origin `sqrt(2)`.
#[derive(Clone, Copy, Debug)]
struct Normalization {
    mean: [f64; 2],
    scale: f64,
}

impl Normalization {
    /// The normalization of `points`; None for a collinear (or coincident) set or non-finite
    /// numbers.
    fn of(points: &[[f64; 2]]) -> Option<Normalization> {
        let mean = centroid(points);
        let (mut sxx, mut sxy, mut syy, mut dist) = (0.0, 0.0, 0.0, 0.0);
        for p in points {
            let (x, y) = (p[0] - mean[0], p[1] - mean[1]);
            sxx += x * x;
            sxy += x * y;
            syy += y * y;
            dist += x.hypot(y);
        }
        // Principal spreads of the scatter: det = l_min * l_max.
        let half_trace = 0.5 * (sxx + syy);
        let l_max = half_trace + (0.5 * (sxx - syy)).hypot(sxy);
        let det = sxx * syy - sxy * sxy;
        if !(det > COLLINEAR_RTOL * l_max * l_max && dist > 0.0) {
            return None;
        }
        let scale = std::f64::consts::SQRT_2 * points.len() as f64 / dist;
        scale.is_finite().then_some(Normalization { mean, scale })
    }

    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.scale * (p[0] - self.mean[0]),
            self.scale * (p[1] - self.mean[1]),
        ]
    }
}

/// The homography `H` (row-major) with `img_i ~ H [plane_i; 1]`: DLT with `h33 = 1` on the
/// normalized points (least squares through the 8x8 normal equations), then the normalizations
/// undone: `H = T_img^-1 H_n T_plane`.
fn homography(
    plane: &[[f64; 2]],
    img: &[[f64; 2]],
    plane_norm: &Normalization,
    img_norm: &Normalization,
) -> Option<[[f64; 3]; 3]> {
    // Unknowns h = (h11, h12, h13, h21, h22, h23, h31, h32). Each point gives two rows:
    // [x, y, 1, 0, 0, 0, -u x, -u y] h = u and [0, 0, 0, x, y, 1, -v x, -v y] h = v.
    let mut ata = [0.0; 64];
    let mut atb = [0.0; 8];
    for (p, q) in plane.iter().zip(img) {
        let [x, y] = plane_norm.apply(*p);
        let [u, v] = img_norm.apply(*q);
        let rows = [
            ([x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y], u),
            ([0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y], v),
        ];
        for (row, rhs) in &rows {
            for j in 0..8 {
                atb[j] += row[j] * rhs;
                for i in 0..8 {
                    ata[i + 8 * j] += row[i] * row[j];
                }
            }
        }
    }
    linalg::solve_in_place(&mut ata, 8, &mut atb, 1).ok()?;
    let hn = [
        [atb[0], atb[1], atb[2]],
        [atb[3], atb[4], atb[5]],
        [atb[6], atb[7], 1.0],
    ];
    // M = H_n T_plane (T_plane scales x and y; the plane points are already centred on their
    // mean, which the normalization's mean matches up to rounding: keep it exact anyway).
    let (sp, mp) = (plane_norm.scale, plane_norm.mean);
    let mut m = [[0.0; 3]; 3];
    for r in 0..3 {
        m[r][0] = hn[r][0] * sp;
        m[r][1] = hn[r][1] * sp;
        m[r][2] = hn[r][2] - sp * (hn[r][0] * mp[0] + hn[r][1] * mp[1]);
    }
    // H = T_img^-1 M, T_img^-1 = [[1/s, 0, m_u], [0, 1/s, m_v], [0, 0, 1]].
    let (si, mi) = (1.0 / img_norm.scale, img_norm.mean);
    let mut h = [[0.0; 3]; 3];
    for c in 0..3 {
        h[0][c] = si * m[0][c] + mi[0] * m[2][c];
        h[1][c] = si * m[1][c] + mi[1] * m[2][c];
        h[2][c] = m[2][c];
    }
    h.iter().flatten().all(|v| v.is_finite()).then_some(h)
}

/// IPPE's two rotations (camera from plane) from the homography plane -> image (Collins & Bartoli,
/// Algorithm 1, as in their reference `IPPE_dec`): `v` the image of the plane origin, `J` the
/// homography's Jacobian there, `R_v` the rotation taking the z axis onto the unit vector along
/// `[v; 1]`, `B = [I2, -v] R_v[:, 0..2]`, `A = B^-1 J`, `gamma` the largest singular value of `A`,
/// `R22 = A / gamma` completed by `b` (from `I - R22^T R22`) and `[c; a] = [R22_1; b1] x [R22_2;
/// b2]` into `R1 = R_v [[R22, c], [b^T, a]]` and `R2 = R_v [[R22, -c], [-b^T, a]]`.
fn ippe_rotations(h: &[[f64; 3]; 3]) -> Option<[Rot3; 2]> {
    let h33 = h[2][2];
    if !(h33.abs() > 0.0) {
        return None;
    }
    let v = [h[0][2] / h33, h[1][2] / h33];
    let mut jac = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            jac[i][j] = (h[i][j] - h[2][j] * v[i]) / h33;
        }
    }

    // R_v = I + sin(th) K + (1 - cos(th)) K^2 with K = [[0, v], [-v^T, 0]] / |v|, cos(th) = 1/s,
    // s = |[v; 1]|. Written without dividing by |v|: sin(th) K = K0 / s and
    // (1 - cos(th)) K^2 = K0^2 / (s (s + 1)), K0 = [[0, v], [-v^T, 0]]; identity at v = 0.
    let s = (1.0 + v[0] * v[0] + v[1] * v[1]).sqrt();
    let q = 1.0 / (s * (s + 1.0));
    let rv = Rot3([
        [1.0 - q * v[0] * v[0], -q * v[0] * v[1], v[0] / s],
        [-q * v[0] * v[1], 1.0 - q * v[1] * v[1], v[1] / s],
        [-v[0] / s, -v[1] / s, 1.0 / s],
    ]);
    let r = &rv.0;
    let b = [
        [r[0][0] - v[0] * r[2][0], r[0][1] - v[0] * r[2][1]],
        [r[1][0] - v[1] * r[2][0], r[1][1] - v[1] * r[2][1]],
    ];
    let det_b = b[0][0] * b[1][1] - b[0][1] * b[1][0];
    if !(det_b.abs() > 0.0) {
        return None;
    }
    let b_inv = [
        [b[1][1] / det_b, -b[0][1] / det_b],
        [-b[1][0] / det_b, b[0][0] / det_b],
    ];
    let mut a = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            a[i][j] = b_inv[i][0] * jac[0][j] + b_inv[i][1] * jac[1][j];
        }
    }
    // Largest singular value of A from A A^T.
    let aat00 = a[0][0] * a[0][0] + a[0][1] * a[0][1];
    let aat01 = a[0][0] * a[1][0] + a[0][1] * a[1][1];
    let aat11 = a[1][0] * a[1][0] + a[1][1] * a[1][1];
    let gamma = (0.5 * (aat00 + aat11 + (aat00 - aat11).hypot(2.0 * aat01))).sqrt();
    if !(gamma > 0.0 && gamma.is_finite()) {
        return None;
    }
    let r22 = [
        [a[0][0] / gamma, a[0][1] / gamma],
        [a[1][0] / gamma, a[1][1] / gamma],
    ];
    // h = I - R22^T R22 is positive semi-definite of rank <= 1 (R22's largest singular value is
    // 1); a diagonal entry can only fall below zero by rounding.
    let h11 = 1.0 - r22[0][0] * r22[0][0] - r22[1][0] * r22[1][0];
    let h22 = 1.0 - r22[0][1] * r22[0][1] - r22[1][1] * r22[1][1];
    let h12 = -(r22[0][0] * r22[0][1] + r22[1][0] * r22[1][1]);
    let b1 = h11.max(0.0).sqrt();
    let mut b2 = h22.max(0.0).sqrt();
    if h12 < 0.0 {
        b2 = -b2;
    }
    let d = Vec3::new(r22[0][0], r22[1][0], b1).cross(Vec3::new(r22[0][1], r22[1][1], b2));
    let [c1, c2, a3] = d.0;
    let m1 = Rot3([
        [r22[0][0], r22[0][1], c1],
        [r22[1][0], r22[1][1], c2],
        [b1, b2, a3],
    ]);
    let m2 = Rot3([
        [r22[0][0], r22[0][1], -c1],
        [r22[1][0], r22[1][1], -c2],
        [-b1, -b2, a3],
    ]);
    Some([rv.compose(&m1), rv.compose(&m2)])
}

/// The PSD's rotation (world from PSD) from the world directions of IPPE's plane axes `X` (the
/// PSD's x) and `Y` (the PSD's z): the two made orthonormal symmetrically, the PSD's y (normal)
/// `z x x`.
fn psd_rotation(x: Vec3, z: Vec3) -> Option<Rot3> {
    let (mut x, mut z) = (x.normalized(), z.normalized());
    for _ in 0..2 {
        let e = 0.5 * x.dot(z);
        (x, z) = ((x - z * e).normalized(), (z - x * e).normalized());
    }
    let y = z.cross(x);
    let rot = Rot3::from_columns(x, y, z);
    rot.0.iter().flatten().all(|v| v.is_finite()).then_some(rot)
}

/// The world position of the plane point at the readings' mean, by linear least squares on the
/// collinearity of every hit with its ray: the hit `t + rot (x, 0, z)` (centred `x, z`) minus its
/// projection on the ray `u` vanishes, `(I - u u^T) (t + rot p) = 0` (the condition
/// `[v; 1] x (R p + t) = 0` with each ray weighted to unit length). Normal equations
/// `sum (I - u u^T) t = -sum (I - u u^T) rot p`, solved by faer.
fn translation(rot: &Rot3, dirs: &[Vec3], plane: &[[f64; 2]]) -> Option<Vec3> {
    let mut m = [0.0; 9];
    let mut rhs = [0.0; 3];
    for (u, p) in dirs.iter().zip(plane) {
        let q = rot.apply(Vec3::new(p[0], 0.0, p[1]));
        let uq = u.dot(q);
        for i in 0..3 {
            rhs[i] -= q.0[i] - u.0[i] * uq;
            for j in 0..3 {
                let eye = if i == j { 1.0 } else { 0.0 };
                m[i + 3 * j] += eye - u.0[i] * u.0[j];
            }
        }
    }
    linalg::solve_in_place(&mut m, 3, &mut rhs, 1).ok()?;
    Some(Vec3(rhs))
}

/// Sum over rays of the squared distance (mm^2) between the reading and the ray's hit on the PSD
/// at `world_from_psd`, in its frame; infinite when a ray misses the plane or hits behind the
/// source.
fn plane_residual_sq(world_from_psd: &Isometry, aim: &Aim, readings: &Readings) -> f64 {
    let normal = world_from_psd.rot.column(1);
    let mut sum = 0.0;
    for (u, r) in aim.directions().iter().zip(readings.iter()) {
        let t = normal.dot(world_from_psd.trans) / normal.dot(*u);
        if !(t > 0.0 && t.is_finite()) {
            return f64::INFINITY;
        }
        let local = world_from_psd.inverse_transform_point(*u * t);
        sum += (local.0[0] - r[0]).powi(2) + (local.0[2] - r[1]).powi(2);
    }
    sum
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use crate::sensing::{Sensing, Targets};

    /// Largest entry of `a - b`.
    fn rot_err(a: &Rot3, b: &Rot3) -> f64 {
        a.0.iter()
            .flatten()
            .zip(b.0.iter().flatten())
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
    }

    /// Largest component of `a - b`.
    fn vec_err(a: Vec3, b: Vec3) -> f64 {
        (a - b).0.iter().fold(0.0f64, |m, v| m.max(v.abs()))
    }

    fn angle_deg(a: Vec3, b: Vec3) -> f64 {
        a.cross(b).norm().atan2(a.dot(b)).to_degrees()
    }

    /// Largest distance (mm) between a reading and the ray's hit on the hypothesis' plane.
    fn max_reprojection(h: &Isometry, aim: &Aim, readings: &Readings) -> f64 {
        let normal = h.rot.column(1);
        let mut worst = 0.0f64;
        for (u, r) in aim.directions().iter().zip(readings.iter()) {
            let t = normal.dot(h.trans) / normal.dot(*u);
            assert!(t > 0.0 && t.is_finite());
            let local = h.inverse_transform_point(*u * t);
            assert!(local.0[1].abs() < 1e-9);
            worst = worst.max((local.0[0] - r[0]).hypot(local.0[2] - r[1]));
        }
        worst
    }

    fn sensings() -> [Sensing; 4] {
        [
            Sensing::default(),
            Sensing::with_targets(Targets::ring(12, 6.0).unwrap()),
            Sensing::with_targets(Targets::ring(5, 8.0).unwrap()),
            Sensing::with_targets(Targets::parse("list:-7,-6;6,-7;7,5;-5,7;1,2;-3,0").unwrap()),
        ]
    }

    /// (desired, actual) PSD poses: x, y, z (mm), gamma, beta, alpha (deg).
    const CASES: [(Pose, Pose); 6] = [
        (
            Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0),
            Pose::new(9.3, 305.6, -9.8, -4.7, 7.4, -2.3),
        ),
        (
            Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0),
            Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0),
        ),
        (
            Pose::new(-12.0, 295.0, 8.0, 15.0, -10.0, 5.0),
            Pose::new(-11.6, 295.4, 8.3, 14.5, -9.6, 5.4),
        ),
        (
            Pose::new(5.0, 310.0, 14.0, -12.0, 15.0, 12.0),
            Pose::new(5.2, 309.5, 13.7, -12.4, 14.6, 12.5),
        ),
        (
            Pose::new(20.0, 290.0, -15.0, 8.0, -15.0, -10.0),
            Pose::new(19.7, 290.3, -14.8, 8.3, -14.7, -10.4),
        ),
        // Nearly fronto-parallel to the line of sight: the two hypotheses nearly coincide.
        (
            Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0),
            Pose::new(0.2, 300.3, -0.1, 0.4, -0.3, 0.2),
        ),
    ];

    #[test]
    fn exact_readings_give_the_true_pose_first_and_its_mirror() {
        let (mut worst_rot, mut worst_trans) = (0.0f64, 0.0f64);
        for s in sensings() {
            for (desired, actual) in CASES {
                let truth = actual.to_isometry();
                let aim = s.aim(&desired.to_isometry());
                let r = s.read(&aim, &truth).unwrap();
                let hyps = planar_hypotheses(&aim, &r).unwrap();
                let [best, mirror] = hyps;
                let (er, et) = (
                    rot_err(&best.rot, &truth.rot),
                    vec_err(best.trans, truth.trans),
                );
                worst_rot = worst_rot.max(er);
                worst_trans = worst_trans.max(et);
                for h in &hyps {
                    // Orthonormal and right-handed.
                    let m = h.rot.transpose().compose(&h.rot);
                    assert!(rot_err(&m, &Rot3::IDENTITY) < 1e-14, "{m:?}");
                    let (x, y, z) = (h.rot.column(0), h.rot.column(1), h.rot.column(2));
                    assert!(vec_err(x.cross(y), z) < 1e-14);
                }
                // The mirror: its normal is the true normal reflected about the line of sight.
                let los = aim.mean_direction();
                let n = truth.rot.column(1);
                let reflected = los * (2.0 * n.dot(los)) - n;
                let tilt = angle_deg(n, los);
                let apart = angle_deg(mirror.rot.column(1), n);
                let off = angle_deg(mirror.rot.column(1), reflected);
                eprintln!(
                    "n={} {:?}: rot {er:.1e} trans {et:.1e} mm; tilt {tilt:.2} deg, \
                     mirror {apart:.2} deg away, {off:.3} deg off the reflection",
                    s.targets.len(),
                    actual.0
                );
                assert!(er < 1e-11 && et < 1e-8, "{er:e} {et:e}");
                if tilt > 2.0 {
                    assert!(
                        apart > 1.5 * tilt && off < 0.1 * tilt,
                        "{apart} {off} {tilt}"
                    );
                }
            }
        }
        eprintln!("worst: rotation {worst_rot:.1e}, translation {worst_trans:.1e} mm");
    }

    #[test]
    fn both_hypotheses_reproduce_the_readings() {
        for s in sensings() {
            for (desired, actual) in CASES {
                let truth = actual.to_isometry();
                let aim = s.aim(&desired.to_isometry());
                let r = s.read(&aim, &truth).unwrap();
                let [best, mirror] = planar_hypotheses(&aim, &r).unwrap();
                let (eb, em) = (
                    max_reprojection(&best, &aim, &r),
                    max_reprojection(&mirror, &aim, &r),
                );
                let los = aim.mean_direction();
                let tilt = angle_deg(truth.rot.column(1), los).to_radians();
                let rmax = r.iter().fold(0.0f64, |m, p| m.max(p[0].hypot(p[1])));
                let scale = rmax * rmax / truth.trans.norm() * (2.0 * tilt).sin();
                let ratio = em / scale;
                eprintln!(
                    "n={} {:?}: best {eb:.1e} mm, mirror {em:.1e} mm = {ratio:.3} r^2/d sin(2 tilt)",
                    r.len(),
                    actual.0
                );
                assert!(eb < 1e-9, "{eb:e}");
                // The mirror misses by a second-order (perspective) amount: about half of
                // r_max^2 / d * sin(2 tilt) (0.44 to 0.65 over these cases; a few um to 0.13 mm).
                assert!(ratio > 0.3 && ratio < 1.0, "{em:e} mm, {ratio}");

                assert!(plane_residual_sq(&best, &aim, &r) <= plane_residual_sq(&mirror, &aim, &r));
            }
        }
    }

    #[test]
    fn degenerate_or_non_finite_readings_give_none() {
        let s = Sensing::with_targets(Targets::ring(12, 6.0).unwrap());
        let psd = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0).to_isometry();
        let aim = s.aim(&psd);
        let good = s.read(&aim, &psd).unwrap();
        assert!(planar_hypotheses(&aim, &good).is_some());
        // Collinear readings.
        let mut line = good;
        for (k, p) in line.iter_mut().enumerate() {
            let t = k as f64 - 5.5;
            *p = [0.7 * t - 1.0, -0.4 * t + 2.0];
        }
        assert!(planar_hypotheses(&aim, &line).is_none());
        // Collinear but for ~8 nm across ~9 mm: a spread ratio of ~3e-6, below sqrt(COLLINEAR_RTOL).
        let mut thin = line;
        for (k, p) in thin.iter_mut().enumerate() {
            let off = if k % 2 == 0 { 1e-5 } else { -1e-5 };
            *p = [p[0] + 0.4 * off, p[1] + 0.7 * off];
        }
        assert!(planar_hypotheses(&aim, &thin).is_none());
        // Coincident readings.
        let mut same = good;
        same.iter_mut().for_each(|p| *p = [1.0, 2.0]);
        assert!(planar_hypotheses(&aim, &same).is_none());
        // Collinear targets read exactly.
        let l = Sensing::with_targets(Targets::parse("list:-6,-3;-2,-1;2,1;6,3;8,4").unwrap());
        let laim = l.aim(&psd);
        let lr = l.read(&laim, &psd).unwrap();
        assert!(planar_hypotheses(&laim, &lr).is_none());
        // Non-finite readings.
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for k in 0..2 {
                let mut r = good;
                r[3][k] = bad;
                assert!(planar_hypotheses(&aim, &r).is_none());
            }
        }
        // A reading count that does not match the rays.
        let short = Readings::from_slice(&good[..11]).unwrap();
        assert!(planar_hypotheses(&aim, &short).is_none());
    }

    #[test]
    fn noisy_readings_still_give_two_finite_hypotheses() {
        use rand::SeedableRng;
        // 1 um of PSD noise: the closed form stays defined and one hypothesis stays near the truth.
        // The bounds are what this seeded run shows with some margin (worst 1.8 deg, 0.13 mm):
        // the tilt of a plane seen through a 1.5-6 deg bundle is ill-conditioned, most of all
        // near fronto-parallel (last case), which the ml refinement has to live with too.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for base in sensings() {
            let s = Sensing {
                noise: crate::sensing::SensorNoise {
                    psd_sigma_mm: 1e-3,
                    ..Default::default()
                },
                ..base
            };
            for (desired, actual) in CASES {
                let truth = actual.to_isometry();
                let aim = s.aim(&desired.to_isometry());
                for _ in 0..50 {
                    let r = s.read_noisy(&aim, &truth, &mut rng).unwrap();
                    let hyps = planar_hypotheses(&aim, &r).unwrap();
                    let e = hyps.map(|h| angle_deg(h.rot.column(1), truth.rot.column(1)));
                    let k = if e[0] <= e[1] { 0 } else { 1 };
                    let et = vec_err(hyps[k].trans, truth.trans);
                    assert!(e[k] < 3.0 && et < 0.3, "{e:?} {et}");
                    for h in &hyps {
                        let m = h.rot.transpose().compose(&h.rot);
                        assert!(rot_err(&m, &Rot3::IDENTITY) < 1e-14);
                    }
                }
            }
        }
    }
}
