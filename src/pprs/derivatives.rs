//! The 3xPPRS's [`Kinematics::joint_derivatives`](crate::mechanism::Kinematics::joint_derivatives)
//! in closed form. Chain `i`'s spherical joint at the pose, in the root frame, is `p_i`, and
//! `loc = Rz(theta_i)^T p_i`; the IK (Eq. A6-A9) is `s_i = loc_y` and
//! `u_i = loc_x - Rb_i + sqrt(L_i^2 - loc_z^2)`. A world twist `(v, w)` moves the joint's world
//! point `x_i` by `v + w x (x_i - t)`; `du_i = dloc_x - tan(phi_i) dloc_z`. Per geometry value:
//! `du_i / dL_i = 1 / cos(phi_i)`, `du_i / dRb_i = -1`, and per degree of `theta_i`
//! `dloc = (loc_y, -loc_x, 0) pi / 180`. The build shifts no joint.

use super::{IkError, Pprs};
use crate::geometry::{Pose, Vec3};
use crate::mechanism::{self, DerivativeError, JointDerivatives};

impl Pprs {
    /// `dG/dP` and (with `with_geometry`) `dG/dg` at `pose` (the module's doc).
    pub(super) fn joint_derivatives_at(
        &self,
        pose: &Pose,
        with_geometry: bool,
    ) -> Result<JointDerivatives, DerivativeError> {
        if !pose.is_finite() {
            return Err(mechanism::IkError::from(IkError::NonFinite).into());
        }
        let world_from_platform = pose.to_isometry();
        let rc = self.root_from_centroid(&world_from_platform);
        let world_from_centroid = world_from_platform.compose(&self.platform_from_centroid);
        let axes = pose.angle_axes().map(|w| w * 1f64.to_radians());
        let root_rot = self.root_from_world.rot;
        let mut out = JointDerivatives::ZERO;
        for i in 0..3 {
            let cp = self.platform_joint(i);
            let p = rc.transform_point(cp);
            let (c, s) = (self.cos_theta[i], self.sin_theta[i]);
            let loc = [c * p.0[0] + s * p.0[1], -s * p.0[0] + c * p.0[1], p.0[2]];
            let link = self.links_mm[i];
            let cos_link = (link * link - loc[2] * loc[2]).sqrt();
            if !(loc[2] > 0.0 && cos_link > 0.0) {
                let sin_phi = loc[2] / link;
                return Err(
                    mechanism::IkError::from(IkError::OffBranch { chain: i, sin_phi }).into(),
                );
            }
            let tan_phi = loc[2] / cos_link;
            let arm = world_from_centroid.transform_point(cp) - world_from_platform.trans;
            for k in 0..6 {
                let dx = if k < 3 {
                    Vec3(std::array::from_fn(|a| if a == k { 1.0 } else { 0.0 }))
                } else {
                    axes[k - 3].cross(arm)
                };
                let dp = root_rot.apply(dx);
                let dloc = [
                    c * dp.0[0] + s * dp.0[1],
                    -s * dp.0[0] + c * dp.0[1],
                    dp.0[2],
                ];
                out.pose[i][k] = dloc[1];
                out.pose[3 + i][k] = dloc[0] - tan_phi * dloc[2];
            }
            if with_geometry {
                out.geometry[i][3 + i] = link / cos_link;
                out.geometry[3 + i][3 + i] = -1.0;
                let per_deg = 1f64.to_radians();
                out.geometry[6 + i][i] = -loc[0] * per_deg;
                out.geometry[6 + i][3 + i] = loc[1] * per_deg;
            }
        }
        Ok(out)
    }
}
