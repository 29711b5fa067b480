//! The joint vector every mechanism shares and its stroke check.

/// Six actuated joints (mm), `q = 0` at home, in the mechanism's own order
/// ([`Kinematics::joint_names`](super::Kinematics::joint_names)).
pub type JointsMm = [f64; 6];

/// The name of 0-based joint `joint` (`?` beyond the six).
fn joint_name(names: &[&'static str; 6], joint: usize) -> &'static str {
    names.get(joint).copied().unwrap_or("?")
}

/// A joint beyond its stroke.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "joint {} = {value_mm:.6} mm beyond +-{limit_mm} mm",
    joint_name(.names, *.joint)
)]
pub struct JointLimitError {
    /// 0-based joint index in the mechanism's joint order (`names`). A summary counts it under
    /// `joint_limit_<name>`.
    pub joint: usize,
    /// The mechanism's joint names (`s1 .. u3` for the 3xPPRS, `l1 .. l6` for the hexapod).
    pub names: &'static [&'static str; 6],
    /// Its value in mm.
    pub value_mm: f64,
    /// The limit in mm.
    pub limit_mm: f64,
}

impl JointLimitError {
    /// The joint's name.
    pub fn joint_name(&self) -> &'static str {
        joint_name(self.names, self.joint)
    }
}

/// Checks every joint against `[-limit_mm, limit_mm]`; reports the first one beyond (or NaN).
pub fn joints_within(
    q: &JointsMm,
    limit_mm: f64,
    names: &'static [&'static str; 6],
) -> Result<(), JointLimitError> {
    match q.iter().position(|v| !(v.abs() <= limit_mm)) {
        Some(joint) => Err(JointLimitError {
            joint,
            names,
            value_mm: q[joint],
            limit_mm,
        }),
        None => Ok(()),
    }
}
