//! The cold FK from home, in the revolute angles: the admissibility's criterion, solved as
//! version 0.4.0 solved every FK (Newton on Eq. A10 in `phi`, the same iteration), so that the
//! sampler accepts and rejects the same draws as it always has. The sampler's solve takes its
//! sines and cosines from [`crate::geometry::sin_cos`]; the criterion as first written
//! ([`super::admissible_cold_fk`], libm's, as 0.4.0) is kept beside it, and
//! `tests/admissibility.rs` checks that both decide each of 10^5 draws alike in the default box
//! and in a wider one where the cold FK rejects.
//!
//! The correction loop's FK (warm, a correction step from the last root) solves in the joints'
//! heights (`super`'s module docs): the same root, cheaper steps. From home, the two Newton
//! iterations are not the same path: in the heights a long first step can leave the branch
//! (`h_i > L_i`, no square root), where in the angles it comes back, so the set of poses
//! whose cold FK converges would change (2,864 failures on 10^5 default-box draws, against
//! 284). The criterion "a cold FK from home returns the pose" is defined by the angles' Newton,
//! and stays there.

use std::f64::consts::FRAC_PI_2;

use super::{det3, Pprs, FK_MAX_ITERATIONS, FK_STEP_TOL};

/// Where the cold FK takes its sines and cosines from: [`crate::geometry::sin_cos`] (the
/// sampler's) or libm's `f64::sin_cos` (the criterion as first written).
pub(super) type Trig = fn(f64) -> (f64, f64);

/// libm's sine and cosine, as 0.4.0 took them.
pub(super) fn libm_sin_cos(x: f64) -> (f64, f64) {
    x.sin_cos()
}
use crate::geometry::Vec3;
use crate::linalg;
use crate::mechanism::{FkError, JointsMm};

impl Pprs {
    /// Spherical joint `i` in the root frame for joints `q` and revolute angle `phi` (Eq. A7),
    /// with its derivative with respect to `phi`.
    #[inline(always)]
    fn chain_point_angle(&self, q: &JointsMm, i: usize, phi: f64, trig: Trig) -> (Vec3, Vec3) {
        let (link, radius) = (self.links_mm[i], self.radii_mm[i]);
        let (sp, cp) = trig(phi);
        let (c, s) = (self.cos_theta[i], self.sin_theta[i]);
        let a = radius + q[3 + i] - link * cp;
        let b = q[i];
        let h = link * sp;
        let da = link * sp;
        let dh = link * cp;
        (
            Vec3::new(c * a - s * b, s * a + c * b, h),
            Vec3::new(c * da, s * da, dh),
        )
    }

    /// Residuals of Eq. A10 for pairs (1,2), (2,3), (1,3) at the angles `phi`, their Jacobian
    /// d/d(phi) (row-major), and the spherical joints they were computed from.
    #[inline(always)]
    fn constraints_angle(
        &self,
        q: &JointsMm,
        phi: &[f64; 3],
        trig: Trig,
    ) -> ([f64; 3], [[f64; 3]; 3], [Vec3; 3]) {
        self.pair_constraints([
            self.chain_point_angle(q, 0, phi[0], trig),
            self.chain_point_angle(q, 1, phi[1], trig),
            self.chain_point_angle(q, 2, phi[2], trig),
        ])
    }

    /// Residuals of Eq. A10 at the angles `phi` and their analytic Jacobian d/d(phi) (exposed
    /// for tests and diagnostics).
    pub fn constraint_jacobian(&self, q: &JointsMm, phi: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
        let (f, jac, _) = self.constraints_angle(q, phi, crate::geometry::sin_cos);
        (f, jac)
    }

    /// True when `phi` is on the working assembly mode connected to home: `0 < phi_i < pi/2` and
    /// the constraint Jacobian's determinant has home's sign.
    pub fn in_working_mode(&self, q: &JointsMm, phi: &[f64; 3]) -> bool {
        self.in_working_mode_with(q, phi, crate::geometry::sin_cos)
    }

    /// [`Pprs::in_working_mode`] with the sines and cosines of `trig`.
    pub(super) fn in_working_mode_with(&self, q: &JointsMm, phi: &[f64; 3], trig: Trig) -> bool {
        let (_, jac, _) = self.constraints_angle(q, phi, trig);
        phi.iter().all(|&p| p > 0.0 && p < FRAC_PI_2) && det3(&jac) * self.home_det_sign > 0.0
    }

    /// The cold FK's first half: Newton on Eq. A10 in the angles from home's, without factors,
    /// and the working-mode check. Returns Newton's root (`x` holds `phi`) and the spherical
    /// joints of its last evaluation, which is at the root.
    pub(super) fn solve_angles_cold(
        &self,
        q: &JointsMm,
        trig: Trig,
    ) -> Result<(linalg::NewtonRoot, [Vec3; 3]), FkError> {
        self.solve_in_angles(q, self.home_phi(), trig)
    }

    /// Newton on Eq. A10 in the angles from `start`, without factors, and the working-mode
    /// check (the cold FK from home's angles; the loop's FK where its heights' Newton fails).
    pub(super) fn solve_in_angles(
        &self,
        q: &JointsMm,
        start: [f64; 3],
        trig: Trig,
    ) -> Result<(linalg::NewtonRoot, [Vec3; 3]), FkError> {
        // Residuals are differences of squared lengths near l^2: their rounding level.
        let floor = 8.0 * f64::EPSILON * self.geometry.edge_mm().powi(2);
        let mut points = [Vec3::ZERO; 3];
        let eval = |phi: &[f64; 3]| {
            let (f, jac, p) = self.constraints_angle(q, phi, trig);
            points = p;
            (f, jac)
        };
        let lu = &mut None;
        match linalg::newton3(start, eval, floor, FK_STEP_TOL, FK_MAX_ITERATIONS, lu) {
            Ok(root) => {
                let (phi, det) = (root.x, det3(&root.jacobian));
                if phi.iter().all(|&p| p > 0.0 && p < FRAC_PI_2) && det * self.home_det_sign > 0.0 {
                    Ok((root, points))
                } else {
                    Err(FkError::WrongAssembly {
                        det,
                        jacobian: "d(A10)/d(phi)",
                        home_positive: self.home_det_sign > 0.0,
                    })
                }
            }
            Err(e) => Err(super::newton_failure(e)),
        }
    }
}
