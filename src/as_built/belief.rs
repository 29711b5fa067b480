//! What the controller and the estimator believe the machine is (an experiment's `[calibrated]`
//! section, or a calibration study's fit; `docs/calibration.md`): the model, unless a belief says
//! otherwise. The truth stays the trial's [`Built`] machine; a belief changes only what the
//! controller commands and how the estimator reads the PSD.

use super::{BuildError, Built, BuiltLos, MachineValues};
use crate::geometry::{Isometry, Pose, Vec3};
use crate::mechanism::{IkError, IkSolution, JointsMm, Kinematics};

/// The machine the controller and the estimator work with: the static terms of a
/// [`MachineValues`] (geometry, joint offsets, the LOS system; the actuation's eta and play are
/// the truth's alone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Belief<M> {
    /// The believed mechanism (`None`: the model).
    pub mechanism: Option<M>,
    /// The believed difference between the controller's joints and the FK's (joint offsets, and
    /// for the hexapod the home legs'); `None`: none.
    pub joint_shift_mm: Option<JointsMm>,
    /// The believed LOS system.
    pub los: BuiltLos,
}

impl MachineValues {
    /// The belief of these values on `model` (their static terms; built as [`MachineValues::build`]
    /// builds a trial's machine).
    ///
    /// # Errors
    /// When the mechanism cannot be built to the geometry.
    pub fn belief<M: Kinematics>(&self, model: &M) -> Result<Belief<M>, BuildError> {
        let Built {
            mechanism,
            joint_shift_mm,
            los,
            ..
        } = self.build(model)?;
        Ok(Belief {
            mechanism,
            joint_shift_mm,
            los,
        })
    }
}

impl<M: Kinematics> Belief<M> {
    /// The mechanism the controller believes in: the belief's, or `model`.
    pub fn mechanism<'a>(&'a self, model: &'a M) -> &'a M {
        self.mechanism.as_ref().unwrap_or(model)
    }

    /// The joints the controller commands for the platform to stand at `pose`: the believed
    /// mechanism's IK, less the believed joint shift (the encoders' zero errors).
    ///
    /// # Errors
    /// When the believed mechanism cannot reach `pose`.
    pub fn joints(&self, model: &M, pose: &Pose) -> Result<IkSolution<M::Warm>, IkError> {
        let mut ik = self.mechanism(model).inverse(pose)?;
        if let Some(s) = &self.joint_shift_mm {
            ik.joints.iter_mut().zip(s).for_each(|(q, s)| *q -= s);
        }
        Ok(ik)
    }

    /// The frame the rays are aimed at and read in when the platform stands at
    /// `world_from_platform`: the believed PSD, mounted as believed, seen from the believed
    /// source ([`BuiltLos::reading_frame`]).
    pub fn reading_frame(&self, model: &M, world_from_platform: &Isometry) -> Isometry {
        let psd = self.mechanism(model).world_from_psd(world_from_platform);
        self.los.reading_frame(&psd)
    }

    /// `platform_from_psd` of the estimator: the believed mechanism's PSD, mounted as believed
    /// (the frame the estimator finds, before the source's position is added back).
    pub fn platform_from_psd(&self, model: &M) -> Isometry {
        let p = self.mechanism(model).platform_from_psd();
        match &self.los.mount {
            None => p,
            Some(m) => p.compose(m),
        }
    }

    /// The direction to command for a ray to leave along `u` (the believed steering's inverse).
    pub fn commanded(&self, u: Vec3) -> Vec3 {
        match &self.los.steering {
            None => u,
            Some(s) => s.commanded_for(u),
        }
    }

    /// The hit that reads `reading` on the believed PSD (its response's inverse).
    pub fn hit(&self, reading: [f64; 2]) -> [f64; 2] {
        match &self.los.response {
            None => reading,
            Some(r) => r.hit(reading),
        }
    }

    /// The platform pose of an estimate `pose` made in the reading frame: the believed source's
    /// position added back to its translation.
    pub fn from_reading_frame(&self, mut pose: Pose) -> Pose {
        if let Some(s) = self.los.source_mm {
            pose.0.iter_mut().zip(s.0).for_each(|(p, s)| *p += s);
        }
        pose
    }
}
