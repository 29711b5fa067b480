//! Shared generators for property tests: admissible poses of the paper's mechanism.
#![allow(dead_code)]

use losloc::kinematics::Mechanism;
use losloc::Pose;
use proptest::prelude::*;

/// A pose uniform in home +- (half_mm, half_deg).
pub fn pose_in_box(half_mm: f64, half_deg: f64) -> impl Strategy<Value = Pose> {
    let t = -half_mm..=half_mm;
    let r = -half_deg..=half_deg;
    (t.clone(), t.clone(), t, r.clone(), r.clone(), r)
        .prop_map(|(x, y, z, g, b, a)| Pose::new(x, 300.0 + y, z, g, b, a))
}

/// True when the pose is reachable: IK on the working branch, joints within the limits, on the
/// working assembly mode, and cold-start FK returns it.
pub fn admissible(m: &Mechanism, p: &Pose) -> bool {
    let Ok(ik) = m.inverse(p) else { return false };
    if m.check_limits(&ik.joints).is_err() || !m.in_working_mode(&ik.joints, &ik.phi) {
        return false;
    }
    match m.forward_pose(&ik.joints, &m.home_phi()) {
        Ok((back, _)) => back.offset_from(p).iter().all(|d| d.abs() < 1e-6),
        Err(_) => false,
    }
}

/// An admissible pose in home +- (20 mm, 15 deg).
pub fn admissible_pose() -> impl Strategy<Value = Pose> {
    let m = Mechanism::paper();
    pose_in_box(20.0, 15.0).prop_filter("admissible", move |p| admissible(&m, p))
}
