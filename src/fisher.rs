//! The Fisher information of the platform pose from the PSD readings, and the Cramér-Rao lower
//! bound (CRLB) on the standard deviation of any unbiased estimate of it.
//!
//! Reading `i` is `h_i(P) = (c1 . w_i, c3 . w_i)` with `w_i = t_i u_i - o`, `t_i = n . o / n . u_i`
//! (`c1, n, c3` the PSD frame's axes and `o` its origin in the world, `u_i` the ray). Perturbing
//! the PSD frame by a translation `d` and a small rotation `omega` about world axes
//! (`R -> (I + [omega]x) R`, `o -> o + d`), with `k = c . u / n . u`:
//! `dh_c = (k n - c) . d + (c x w - k n x w) . omega` for `c = c1, c3`.
//! The platform pose `P = (x, y, z, gamma, beta, alpha)` (mm, deg) moves the PSD by
//! `d = e_x` etc. for the translations and by `omega = e_z`, `Rz(alpha) e_y`,
//! `Rz(alpha) Ry(beta) e_x` (times pi/180) with `d = omega x (o - p)` for the angles.
//!
//! With reading noise of covariance `S_i` per ray (PSD noise `sigma^2 I` and pointing error
//! `sigma_p^2 G_i (I - u u^T) G_i^T` with `G_i = dh_i/du_i = t_i (c - k n)^T`, both drawn per
//! reading and divided by the `M` readings averaged; quantization to steps `res` after the
//! Gaussian errors, as a Gaussian approximation with the variance of the average of `M` rounded
//! readings, `res^2 / (12 M) + (M - 1) / M * C` per coordinate, where the rounding errors of two
//! readings of the same position have covariance
//! `C = sum_{k >= 1} res^2 / (2 pi^2 k^2) exp(-4 pi^2 k^2 s^2 / res^2)`, `s^2` that coordinate's
//! Gaussian variance per reading: `C -> res^2 / 12` as `s / res -> 0`, where averaging removes no
//! rounding error, see [`crate::sensing::quantizer_error_covariance_mm2`]), the Fisher
//! information is `F = sum_i J_i^T S_i^-1 J_i` and the bound is `sqrt(diag(F^-1))` (Kay,
//! *Fundamentals of Statistical Signal Processing: Estimation Theory*, 1993, Eq. 3.31). `F` is
//! inverted after symmetric diagonal scaling (faer's LU, [`crate::linalg::solve_in_place`]):
//! along the narrow bundle its entries span several orders of magnitude.

use crate::geometry::{Isometry, Pose, Rot3, Vec3};
use crate::linalg;
use crate::sensing::{perpendicular_basis, Aim, SensorNoise};

/// The PSD-frame geometry of one ray's hit.
#[derive(Clone, Copy)]
pub(crate) struct Hit {
    /// `w = hit - o` (mm).
    w: Vec3,
    /// `t`: distance along the ray (mm).
    t: f64,
    /// `n . u`.
    nu: f64,
}

#[inline(always)]
fn hit(world_from_psd: &Isometry, u: Vec3) -> Option<Hit> {
    let n = world_from_psd.rot.column(1);
    let o = world_from_psd.trans;
    let nu = n.dot(u);
    let t = n.dot(o) / nu;
    if !(t > 0.0 && t.is_finite()) {
        return None;
    }
    Some(Hit {
        w: u * t - o,
        t,
        nu,
    })
}

/// Reading of ray `u` at `world_from_psd` and the geometry of its hit, the first half of
/// [`local_jacobian`] (the same arithmetic): `None` when the ray misses the plane.
#[inline(always)]
pub(crate) fn local_reading(world_from_psd: &Isometry, u: Vec3) -> Option<([f64; 2], Hit)> {
    let h = hit(world_from_psd, u)?;
    let r = &world_from_psd.rot;
    Some(([r.column(0).dot(h.w), r.column(2).dot(h.w)], h))
}

/// The derivative of ray `u`'s reading at its hit `h` ([`local_reading`]), the second half of
/// [`local_jacobian`] (the same arithmetic).
#[inline(always)]
pub(crate) fn local_derivative(world_from_psd: &Isometry, u: Vec3, h: &Hit) -> [[f64; 6]; 2] {
    let r = &world_from_psd.rot;
    let n = r.column(1);
    let mut jac = [[0.0; 6]; 2];
    for (row, c) in [r.column(0), r.column(2)].into_iter().enumerate() {
        let k = c.dot(u) / h.nu;
        let dd = n * k - c;
        let dw = c.cross(h.w) - n.cross(h.w) * k;
        jac[row] = [dd.0[0], dd.0[1], dd.0[2], dw.0[0], dw.0[1], dw.0[2]];
    }
    jac
}

/// Reading of ray `u` and its derivative with respect to a perturbation `(d, omega)` of the PSD
/// frame (2 x 6, columns `d_x, d_y, d_z, omega_x, omega_y, omega_z`). `None` when the ray misses
/// the plane.
pub fn local_jacobian(world_from_psd: &Isometry, u: Vec3) -> Option<([f64; 2], [[f64; 6]; 2])> {
    let (reading, h) = local_reading(world_from_psd, u)?;
    Some((reading, local_derivative(world_from_psd, u, &h)))
}

/// `(d, omega)` of the PSD frame per unit of each platform pose component (mm, deg).
pub fn pose_to_local(pose: &Pose, world_from_psd: &Isometry) -> [[f64; 6]; 6] {
    let [_, _, _, g, b, a] = pose.0.map(|v| v.to_radians());
    let _ = g;
    let lever = world_from_psd.trans - pose.position_mm();
    let deg = std::f64::consts::PI / 180.0;
    let omega_alpha = Vec3::new(0.0, 0.0, 1.0);
    let omega_beta = Rot3::rz(a).apply(Vec3::new(0.0, 1.0, 0.0));
    let omega_gamma = Rot3::rz(a)
        .compose(&Rot3::ry(b))
        .apply(Vec3::new(1.0, 0.0, 0.0));
    let mut cols = [[0.0; 6]; 6];
    for (k, col) in cols.iter_mut().take(3).enumerate() {
        col[k] = 1.0;
    }
    for (k, om) in [(3, omega_gamma), (4, omega_beta), (5, omega_alpha)] {
        let om = om * deg;
        let d = om.cross(lever);
        cols[k] = [d.0[0], d.0[1], d.0[2], om.0[0], om.0[1], om.0[2]];
    }
    cols
}

/// Reading of ray `u` and its derivative with respect to the platform pose (2 x 6, mm and deg).
pub fn pose_jacobian(
    pose: &Pose,
    world_from_psd: &Isometry,
    u: Vec3,
) -> Option<([f64; 2], [[f64; 6]; 2])> {
    let (reading, local) = local_jacobian(world_from_psd, u)?;
    let map = pose_to_local(pose, world_from_psd);
    let mut jac = [[0.0; 6]; 2];
    for row in 0..2 {
        for (k, col) in map.iter().enumerate() {
            jac[row][k] = (0..6).map(|j| local[row][j] * col[j]).sum();
        }
    }
    Some((reading, jac))
}

/// Covariance (mm^2) of ray `u`'s averaged reading at `world_from_psd` under `noise`, or `None`
/// when the ray misses the plane: `(sigma^2 I + sigma_p^2 G (I - u u^T) G^T) / M` from the
/// Gaussian errors, drawn anew for each of the `M` readings, plus per coordinate the quantization
/// part [`SensorNoise::quantization_variance_mm2`] of that coordinate's per-reading Gaussian
/// variance (position-averaged: the rounding errors of the two coordinates are uncorrelated, and
/// uncorrelated with the Gaussian errors).
pub fn reading_covariance(
    noise: &SensorNoise,
    world_from_psd: &Isometry,
    u: Vec3,
) -> Option<[[f64; 2]; 2]> {
    let g = noise.psd_sigma_mm.powi(2);
    let m = f64::from(noise.readings_per_ray.max(1));
    let v = g / m;
    let mut s = [[v, 0.0], [0.0, v]];
    // Pointing variance of one reading, per coordinate.
    let mut pointing = [0.0; 2];
    if !reading_covariance_is_uniform(noise) {
        let h = hit(world_from_psd, u)?;
        let r = &world_from_psd.rot;
        let n = r.column(1);
        let g = [r.column(0), r.column(2)].map(|c| (c - n * (c.dot(u) / h.nu)) * h.t);
        let (e1, e2) = perpendicular_basis(u);
        let one = noise.pointing_sigma_rad.powi(2);
        let p = one / m;
        for e in [e1, e2] {
            let ge = [g[0].dot(e), g[1].dot(e)];
            for i in 0..2 {
                pointing[i] += one * ge[i] * ge[i];
                for j in 0..2 {
                    s[i][j] += p * ge[i] * ge[j];
                }
            }
        }
    }
    for (k, row) in s.iter_mut().enumerate() {
        row[k] += noise.quantization_variance_mm2(g + pointing[k]);
    }
    Some(s)
}

/// True when [`reading_covariance`] is the same for every ray and every pose under `noise` (no
/// pointing error: PSD noise and quantization alone), so one evaluation serves every ray.
pub fn reading_covariance_is_uniform(noise: &SensorNoise) -> bool {
    // `reading_covariance` adds its pointing term exactly when this is false.
    !(noise.pointing_sigma_rad > 0.0)
}

/// Inverse of a symmetric positive definite 2x2 matrix, or `None`.
pub fn inverse2(s: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
    if !(det > 0.0 && det.is_finite() && s[0][0] > 0.0) {
        return None;
    }
    Some([
        [s[1][1] / det, -s[0][1] / det],
        [-s[1][0] / det, s[0][0] / det],
    ])
}

/// The Cramér-Rao bound of a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    /// Fisher information (pose units: mm, deg).
    pub fisher: [[f64; 6]; 6],
    /// Its inverse: the bound on the covariance.
    pub covariance: [[f64; 6]; 6],
    /// `sqrt(diag(covariance))` (mm, deg).
    pub std: [f64; 6],
}

/// The Fisher information of the platform pose `pose` (whose PSD is at `world_from_psd`) from
/// the readings of `aim`'s rays under `noise`. `None` when readings are exact or a ray misses.
pub fn fisher(
    aim: &Aim,
    noise: &SensorNoise,
    pose: &Pose,
    world_from_psd: &Isometry,
) -> Option<[[f64; 6]; 6]> {
    if noise.is_exact() {
        return None;
    }
    let mut f = [[0.0; 6]; 6];
    for u in aim.directions() {
        let (_, j) = pose_jacobian(pose, world_from_psd, *u)?;
        let w = inverse2(&reading_covariance(noise, world_from_psd, *u)?)?;
        // f += J^T W J
        let wj: [[f64; 6]; 2] =
            std::array::from_fn(|r| std::array::from_fn(|c| w[r][0] * j[0][c] + w[r][1] * j[1][c]));
        for (a, row) in f.iter_mut().enumerate() {
            for (b, v) in row.iter_mut().enumerate() {
                *v += j[0][a] * wj[0][b] + j[1][a] * wj[1][b];
            }
        }
    }
    Some(f)
}

/// Inverse of a symmetric positive definite 6x6 matrix after scaling it to unit diagonal.
pub fn inverse6(f: &[[f64; 6]; 6]) -> Option<[[f64; 6]; 6]> {
    let mut d = [0.0; 6];
    for k in 0..6 {
        if !(f[k][k] > 0.0 && f[k][k].is_finite()) {
            return None;
        }
        d[k] = 1.0 / f[k][k].sqrt();
    }
    let mut a = [0.0; 36];
    let mut b = [0.0; 36];
    for i in 0..6 {
        for j in 0..6 {
            a[j * 6 + i] = d[i] * f[i][j] * d[j];
        }
        b[i * 6 + i] = 1.0;
    }
    linalg::solve_in_place(&mut a, 6, &mut b, 6).ok()?;
    Some(std::array::from_fn(|i| {
        std::array::from_fn(|j| d[i] * b[j * 6 + i] * d[j])
    }))
}

/// The Cramér-Rao bound of `pose` (see [`fisher`]); `None` for exact readings, a missing ray or a
/// singular information matrix.
pub fn crlb(
    aim: &Aim,
    noise: &SensorNoise,
    pose: &Pose,
    world_from_psd: &Isometry,
) -> Option<Bound> {
    let fisher = fisher(aim, noise, pose, world_from_psd)?;
    let covariance = inverse6(&fisher)?;
    let std = std::array::from_fn(|k| covariance[k][k].max(0.0).sqrt());
    Some(Bound {
        fisher,
        covariance,
        std,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pprs::Pprs;
    use crate::sensing::{Sensing, Targets};

    const TABLE1_DESIRED: Pose = Pose([9.0, 306.0, -10.0, -5.0, 7.0, -2.0]);

    fn psd_noise(um: f64) -> SensorNoise {
        SensorNoise {
            psd_sigma_mm: um * 1e-3,
            ..SensorNoise::EXACT
        }
    }

    fn bound_at(pose: &Pose, targets: Targets, noise: SensorNoise) -> Bound {
        let m = Pprs::paper();
        let psd = m.world_from_psd(&pose.to_isometry());
        let aim = Sensing::with_targets(targets).aim(&psd);
        crlb(&aim, &noise, pose, &psd).unwrap()
    }

    #[test]
    fn analytic_jacobian_matches_central_differences() {
        let m = Pprs::paper();
        let s = Sensing::with_targets(Targets::ring(7, 6.0).unwrap());
        let desired = TABLE1_DESIRED;
        let aim = s.aim(&m.world_from_psd(&desired.to_isometry()));
        let pose = Pose::new(9.3, 305.8, -10.2, -4.7, 7.4, -2.3);
        let psd = m.world_from_psd(&pose.to_isometry());
        let read = |p: &Pose| {
            s.read(&aim, &m.world_from_psd(&p.to_isometry()))
                .expect("on the PSD")
        };
        let mut worst = 0.0f64;
        for (ray, u) in aim.directions().iter().enumerate() {
            let (reading, j) = pose_jacobian(&pose, &psd, *u).unwrap();
            let exact = read(&pose);
            assert!((reading[0] - exact[ray][0]).abs() < 1e-12);
            assert!((reading[1] - exact[ray][1]).abs() < 1e-12);
            for k in 0..6 {
                let h = 1e-4;
                let (mut plus, mut minus) = (pose, pose);
                plus.0[k] += h;
                minus.0[k] -= h;
                let (rp, rm) = (read(&plus), read(&minus));
                for c in 0..2 {
                    let fd = (rp[ray][c] - rm[ray][c]) / (2.0 * h);
                    let err = (fd - j[c][k]).abs() / (1.0 + j[c][k].abs());
                    worst = worst.max(err);
                }
            }
        }
        assert!(worst < 1e-6, "worst relative difference {worst:e}");
    }

    #[test]
    fn fisher_matches_central_differences_with_pointing_noise() {
        // F from the analytic Jacobian against F from a finite-difference Jacobian, with a noise
        // model whose covariance is not isotropic. The weights themselves (`reading_covariance`)
        // are checked against measured `read_noisy` covariances in `tests/sensing.rs`
        // (`averaged_quantized_readings_have_the_modelled_covariance`).
        let m = Pprs::paper();
        let s = Sensing::default();
        let pose = TABLE1_DESIRED;
        let psd = m.world_from_psd(&pose.to_isometry());
        let aim = s.aim(&psd);
        let noise = SensorNoise {
            psd_sigma_mm: 0.5e-3,
            pointing_sigma_rad: 2e-6,
            readings_per_ray: 3,
            ..SensorNoise::EXACT
        };
        let f = fisher(&aim, &noise, &pose, &psd).unwrap();
        let mut fd = [[0.0; 6]; 6];
        for u in aim.directions() {
            let w = inverse2(&reading_covariance(&noise, &psd, *u).unwrap()).unwrap();
            let mut j = [[0.0; 6]; 2];
            for k in 0..6 {
                let h = 1e-4;
                let (mut plus, mut minus) = (pose, pose);
                plus.0[k] += h;
                minus.0[k] -= h;
                let one = |p: &Pose| s.read(&aim, &m.world_from_psd(&p.to_isometry())).unwrap();
                let ray = aim.directions().iter().position(|v| v == u).unwrap();
                for c in 0..2 {
                    j[c][k] = (one(&plus)[ray][c] - one(&minus)[ray][c]) / (2.0 * h);
                }
            }
            for a in 0..6 {
                for b in 0..6 {
                    for r in 0..2 {
                        for c in 0..2 {
                            fd[a][b] += j[r][a] * w[r][c] * j[c][b];
                        }
                    }
                }
            }
        }
        for a in 0..6 {
            for b in 0..6 {
                let scale = (f[a][a] * f[b][b]).sqrt();
                assert!(
                    (f[a][b] - fd[a][b]).abs() <= 1e-6 * scale,
                    "F[{a}][{b}] = {} vs {}",
                    f[a][b],
                    fd[a][b]
                );
            }
        }
        let inv = inverse6(&f).unwrap();
        for a in 0..6 {
            for b in 0..6 {
                let v: f64 = (0..6).map(|k| f[a][k] * inv[k][b]).sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((v - want).abs() < 1e-6, "F F^-1 [{a}][{b}] = {v}");
            }
        }
    }

    #[test]
    fn table1_bound_matches_the_independent_figures() {
        // The independent figures per 1 um of reading noise at the Table 1 desired pose:
        // x 1.2 um, y 38 um, z 1.5 um, gamma 0.17 deg, beta 0.012 deg, alpha 0.17 deg.
        let b = bound_at(&TABLE1_DESIRED, Targets::PAPER, psd_noise(1.0));
        let want = [1.2e-3, 38e-3, 1.5e-3, 0.17, 0.012, 0.17];
        for k in 0..6 {
            let rel = b.std[k] / want[k];
            assert!(
                (0.85..1.15).contains(&rel),
                "axis {k}: {} vs {} (ratio {rel})",
                b.std[k],
                want[k]
            );
        }
        // The bound scales linearly with the noise.
        let b10 = bound_at(&TABLE1_DESIRED, Targets::PAPER, psd_noise(10.0));
        for k in 0..6 {
            assert!((b10.std[k] / b.std[k] - 10.0).abs() < 1e-6);
        }
    }

    #[test]
    fn spreading_the_targets_lowers_the_angular_bound() {
        let b4 = bound_at(&TABLE1_DESIRED, Targets::PAPER, psd_noise(1.0));
        let b8 = bound_at(&TABLE1_DESIRED, Targets::square(8.0), psd_noise(1.0));
        let b15 = bound_at(&TABLE1_DESIRED, Targets::square(15.0), psd_noise(1.0));
        for k in [3, 5] {
            let drop = 1.0 - b8.std[k] / b4.std[k];
            assert!((0.4..=0.6).contains(&drop), "axis {k}: lowered by {drop}");
            let factor = b4.std[k] / b15.std[k];
            assert!(
                (4.5..7.0).contains(&factor),
                "axis {k}: divided by {factor}"
            );
        }
    }

    #[test]
    fn exact_readings_have_no_bound() {
        let m = Pprs::paper();
        let psd = m.world_from_psd(&TABLE1_DESIRED.to_isometry());
        let aim = Sensing::default().aim(&psd);
        assert!(crlb(&aim, &SensorNoise::EXACT, &TABLE1_DESIRED, &psd).is_none());
    }
}
