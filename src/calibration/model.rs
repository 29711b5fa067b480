//! The prediction of `docs/calibration.md` on the simulation's own forward model: the machine of
//! the parameter values is built by [`MachineValues::build`] (what every trial's machine is built
//! by), its platform placed by the mechanism's FK at `q + offset` ([`Built::fk_joints`]), the
//! rays sent through [`crate::as_built::Steering::sent`], read in
//! [`crate::as_built::BuiltLos::reading_frame`] by [`front_hit`] and the PSD's response, the
//! functions an exact trial reading runs.

use crate::as_built::{Built, MachineValues};
use crate::geometry::{Isometry, Pose, Vec3};
use crate::mechanism::{DerivativeError, FkError, JointsMm, Kinematics};
use crate::sensing::front_hit;

use super::params::{with_values, Parameter};
use super::CalibrationError;

/// One ray of a pose: its commanded direction, its reading and the reading's standard deviation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// The commanded unit direction (world), from the file's steering angles.
    pub commanded: Vec3,
    /// The reading `[x, z]` (mm).
    pub read_mm: [f64; 2],
    /// Each coordinate's standard deviation (mm).
    pub sigma_mm: f64,
}

/// One measurement pose: the controller's joints and its rays.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseRays {
    /// The pose's number in the file.
    pub pose: u64,
    /// The controller's joints (mm).
    pub q_mm: JointsMm,
    /// Its rays.
    pub rays: Vec<Ray>,
}

/// The commanded unit direction of steering angles `[ax, az]`: `normalize(tan ax, 1, tan az)`
/// (the inverse of `ax = atan2(u_x, u_y)`, `az = atan2(u_z, u_y)`).
pub fn commanded_direction([ax, az]: [f64; 2]) -> Vec3 {
    Vec3::new(ax.tan(), 1.0, az.tan()).normalized()
}

/// The steering angles `[ax, az]` of the unit direction `u`.
pub fn steering_angles(u: Vec3) -> [f64; 2] {
    let [x, y, z] = u.0;
    [x.atan2(y), z.atan2(y)]
}

/// The forward model of a campaign: the model, the values not fitted, and the readings.
pub struct Problem<'a, M> {
    /// The experiment's mechanism (the model).
    pub model: &'a M,
    /// The values every parameter not fitted keeps, and the start of those fitted.
    pub base: MachineValues,
    /// The fitted parameters.
    pub params: &'a [Parameter],
    /// The poses and their rays.
    pub poses: &'a [PoseRays],
}

/// Why the model cannot predict a reading at some parameter values.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PredictionError {
    /// The machine cannot be built to the geometry.
    #[error("the machine cannot be built: {0}")]
    Build(#[from] crate::as_built::BuildError),
    /// The FK of a pose failed.
    #[error("the FK of pose {pose} failed: {error}")]
    Fk {
        /// The pose's number.
        pose: u64,
        /// Why.
        error: FkError,
    },
    /// The derivatives through the FK cannot be taken.
    #[error("the derivatives of the FK cannot be taken: {0}")]
    Derivative(#[from] DerivativeError),
    /// The joints' derivative with respect to the pose (`dG/dP`) is singular at a pose.
    #[error("the FK of pose {pose} is singular: its joints' derivative cannot be inverted")]
    Singular {
        /// The pose's number.
        pose: u64,
    },
    /// A ray does not meet the PSD's face.
    #[error("ray {ray} of pose {pose} does not meet the PSD's face")]
    Miss {
        /// The pose's number.
        pose: u64,
        /// The ray (0-based within the pose).
        ray: usize,
    },
}

impl<M: Kinematics> Problem<'_, M> {
    /// Number of readings' coordinates (residuals).
    pub fn len(&self) -> usize {
        self.poses.iter().map(|p| 2 * p.rays.len()).sum()
    }

    /// True without readings.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The machine of the parameter values `theta`.
    pub fn machine(&self, theta: &[f64]) -> Result<Built<M>, PredictionError> {
        Ok(with_values(self.params, &self.base, theta).build(self.model)?)
    }

    /// The platform's true pose at every pose on `built`: the FK of `q + shift`, cold from home
    /// (a pure function of the values, whatever was solved before).
    pub fn true_poses(&self, built: &Built<M>) -> Result<Vec<Pose>, PredictionError> {
        let m = built.mechanism(self.model);
        self.poses
            .iter()
            .map(|p| {
                let sol = m.forward_cold(&built.fk_joints(&p.q_mm)).map_err(|error| {
                    PredictionError::Fk {
                        pose: p.pose,
                        error,
                    }
                })?;
                Ok(sol.pose)
            })
            .collect()
    }

    /// The PSD frame (`world_from_psd`) of every pose on `built` ([`Problem::true_poses`]).
    pub fn psd_frames(&self, built: &Built<M>) -> Result<Vec<Isometry>, PredictionError> {
        let m = built.mechanism(self.model);
        Ok(self
            .true_poses(built)?
            .iter()
            .map(|pose| m.world_from_psd(&pose.to_isometry()))
            .collect())
    }

    /// The whitened residuals `(predicted - read) / sigma` of every ray on `built`, whose poses'
    /// PSD frames are `frames`, into `out` (x then z per ray, in file order of the poses).
    pub fn residuals_into(
        &self,
        built: &Built<M>,
        frames: &[Isometry],
        out: &mut Vec<f64>,
    ) -> Result<(), PredictionError> {
        out.clear();
        let los = &built.los;
        for (p, world_from_psd) in self.poses.iter().zip(frames) {
            let frame = los.reading_frame(world_from_psd);
            for (ray, r) in p.rays.iter().enumerate() {
                let sent = los.steering.map_or(r.commanded, |st| st.sent(r.commanded));
                let hit =
                    front_hit(&frame, sent).ok_or(PredictionError::Miss { pose: p.pose, ray })?;
                let reading = los.response.map_or(hit, |resp| resp.read(hit));
                out.push((reading[0] - r.read_mm[0]) / r.sigma_mm);
                out.push((reading[1] - r.read_mm[1]) / r.sigma_mm);
            }
        }
        Ok(())
    }

    /// The whitened residuals at `theta`.
    pub fn residuals(&self, theta: &[f64]) -> Result<Vec<f64>, PredictionError> {
        let built = self.machine(theta)?;
        let frames = self.psd_frames(&built)?;
        let mut out = Vec::with_capacity(self.len());
        self.residuals_into(&built, &frames, &mut out)?;
        Ok(out)
    }

    /// The Jacobian of the whitened residuals at `theta` by central differences (column-major:
    /// column `j` at `j * len()`), each parameter moved by its step: the reference that
    /// [`Problem::jacobian`] (closed form) is checked against. A parameter of the LOS system
    /// reuses the PSD frames of `theta` (it does not move the platform).
    pub fn central_jacobian(&self, theta: &[f64]) -> Result<Vec<f64>, PredictionError> {
        let n = self.len();
        let frames = self.psd_frames(&self.machine(theta)?)?;
        let mut jac = vec![0.0; n * theta.len()];
        for j in 0..self.params.len() {
            self.central_column(theta, &frames, j, &mut jac[j * n..(j + 1) * n])?;
        }
        Ok(jac)
    }

    /// Column `j` of [`Problem::central_jacobian`] into `col`; `frames` are the PSD frames of
    /// `theta`.
    pub(super) fn central_column(
        &self,
        theta: &[f64],
        frames: &[Isometry],
        j: usize,
        col: &mut [f64],
    ) -> Result<(), PredictionError> {
        let n = self.len();
        let (mut plus, mut minus) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut at = theta.to_vec();
        let p = &self.params[j];
        let h = p.step;
        for (x, out) in [(theta[j] + h, &mut plus), (theta[j] - h, &mut minus)] {
            at[j] = x;
            let built = self.machine(&at)?;
            if p.slot.moves_the_platform() {
                self.residuals_into(&built, &self.psd_frames(&built)?, out)?;
            } else {
                self.residuals_into(&built, frames, out)?;
            }
        }
        for (c, (a, b)) in col.iter_mut().zip(plus.iter().zip(&minus)) {
            *c = (a - b) / (2.0 * h);
        }
        Ok(())
    }
}

/// `CalibrationError` of a prediction at the start.
impl From<PredictionError> for CalibrationError {
    fn from(e: PredictionError) -> CalibrationError {
        CalibrationError::Prediction(e)
    }
}
