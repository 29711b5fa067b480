//! The derivatives a calibration's Jacobian takes through the FK, by the implicit function
//! theorem. The FK of the machine built to geometry `g` at joints `q_fk = q + offset` returns the
//! pose `P` that solves `G(P, g) = q + offset`, where `G(P, g) = IK_g(P) - shift(g)` is the IK of
//! the machine as built less the build's shift ([`Kinematics::built`]). So
//! `dP = (dG/dP)^-1 (d offset - dG/dg dg)`: what [`Kinematics::joint_derivatives`] gives is
//! `dG/dP` and `dG/dg` at each pose. Default: central differences of [`Kinematics::inverse`]
//! (and of [`Kinematics::built`] for the geometry), so a mechanism of a user's own needs nothing
//! more, as long as its IK is its FK's inverse as built; the hexapod writes them in closed form,
//! the 3xPPRS takes the default (its IK and FK agree as built, with the platform's joints at the
//! model's 0, 120, 240 deg whatever the rails' angles), and a mechanism whose IK is not its FK's
//! inverse declines ([`DerivativeError::NotTheFkInverse`]: its platform's columns are then taken
//! by central differences through the FK).

use super::{BuildError, GeometryValues, IkError, Kinematics, MAX_GEOMETRY};
use crate::geometry::Pose;

/// The central-difference step of a pose component (mm, deg) in the default derivatives: far
/// above the IK's rounding (1e-13 mm on 300 mm legs), far below its curvature's scale.
pub const POSE_STEP: f64 = 1e-3;

/// The step of a geometry value in the default derivatives: [`Kinematics::geometry_sigma`] of
/// this many mm.
pub const GEOMETRY_STEP_MM: f64 = 1e-3;

/// `dG/dP` and `dG/dg` at one pose (`G` as in the module's doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointDerivatives {
    /// `pose[i][k] = dG_i / dP_k`: joint `i` (mm) per pose component `k` (mm, deg).
    pub pose: [[f64; 6]; 6],
    /// `geometry[j][i] = dG_i / dg_j`: joint `i` per geometry value `j` (zero beyond the
    /// geometry's values, and everywhere when they were not asked for).
    pub geometry: [[f64; 6]; MAX_GEOMETRY],
}

impl JointDerivatives {
    /// All zero.
    pub const ZERO: JointDerivatives = JointDerivatives {
        pose: [[0.0; 6]; 6],
        geometry: [[0.0; 6]; MAX_GEOMETRY],
    };
}

/// Why the derivatives cannot be taken.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DerivativeError {
    /// A machine of a nearby geometry cannot be built.
    #[error("a machine of a nearby geometry cannot be built: {0}")]
    Build(#[from] BuildError),
    /// The IK fails at or near a pose.
    #[error("the IK fails near the pose: {0}")]
    Ik(#[from] IkError),
    /// The machine given is not the model's kind (a dispatching mechanism).
    #[error("the machine is not a mechanism of the model's kind")]
    OtherKind,
    /// The mechanism's IK is not its FK's inverse as built, so `G` is not what its FK solves: a
    /// caller differentiates through the FK itself.
    #[error("the mechanism's IK is not its FK's inverse as built")]
    NotTheFkInverse,
}

/// The default of [`Kinematics::joint_derivatives`]: central differences of `machine`'s IK
/// ([`POSE_STEP`]) and, with `with_geometry`, of the IK of `model` built to `geometry` moved by
/// one step ([`GEOMETRY_STEP_MM`]) each way, less its shift.
///
/// # Errors
/// When the IK fails near a pose, or a nearby machine cannot be built.
pub fn by_differences<M: Kinematics>(
    model: &M,
    machine: &M,
    geometry: &GeometryValues,
    poses: &[Pose],
    with_geometry: bool,
) -> Result<Vec<JointDerivatives>, DerivativeError> {
    let mut out = vec![JointDerivatives::ZERO; poses.len()];
    for (d, pose) in out.iter_mut().zip(poses) {
        for k in 0..6 {
            let column = central(|s| {
                let mut p = *pose;
                p.0[k] += s * POSE_STEP;
                Ok(machine.inverse(&p)?.joints)
            })?;
            for i in 0..6 {
                d.pose[i][k] = column[i] / (2.0 * POSE_STEP);
            }
        }
    }
    if with_geometry {
        for j in 0..geometry.len() {
            let h = model.geometry_sigma(GEOMETRY_STEP_MM, j, geometry);
            let (mut plus, mut minus) = (*geometry, *geometry);
            plus.as_mut_slice()[j] += h;
            minus.as_mut_slice()[j] -= h;
            let (up, down) = (model.built(&plus)?, model.built(&minus)?);
            for (d, pose) in out.iter_mut().zip(poses) {
                let (a, b) = (up.0.inverse(pose)?.joints, down.0.inverse(pose)?.joints);
                for i in 0..6 {
                    let (ga, gb) = (a[i] - up.1[i], b[i] - down.1[i]);
                    d.geometry[j][i] = (ga - gb) / (2.0 * h);
                }
            }
        }
    }
    Ok(out)
}

/// `f(+1) - f(-1)`.
fn central(
    f: impl Fn(f64) -> Result<[f64; 6], DerivativeError>,
) -> Result<[f64; 6], DerivativeError> {
    let (a, b) = (f(1.0)?, f(-1.0)?);
    Ok(std::array::from_fn(|i| a[i] - b[i]))
}
