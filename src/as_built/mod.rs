//! The machine and the LOS system as built (`docs/as-built.md`).
//!
//! The controller and the estimator keep the nominal model; what is physical (where the
//! platform really is for the controller's joints, where a ray really goes, what the PSD really
//! reads) is a trial's [`Built`] machine: the mechanism built to other dimensions, joint zero
//! errors, a proportional error per joint, backlash, and the LOS system's source, steering, PSD
//! mounting and PSD response. An [`AsBuilt`] says how a run's machines differ from the model:
//! explicit values, and tolerances drawn per trial from the trial's `machine` stream
//! (`crate::experiment::streams::machine_rng`).
//!
//! Every transform whose values are all at their defaults is skipped, not applied as an
//! identity: with an [`AsBuilt::NOMINAL`] description a trial is today's trial bit for bit.

mod belief;
mod los;

pub use belief::Belief;
pub use los::{BuiltLos, LosErrors, LosSigmas, PsdResponse, Steering};

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

pub use crate::mechanism::{BuildError, GeometryValues, MAX_GEOMETRY};
use crate::mechanism::{JointsMm, Kinematics};

/// Standard deviations of the tolerances drawn per trial (library units: mm, rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tolerances {
    /// Every geometry value ([`Kinematics::geometry_sigma`] of it), mm.
    pub geometry_sigma_mm: f64,
    /// Every joint offset, mm.
    pub joint_offset_sigma_mm: f64,
    /// Every joint's proportional error around its mean.
    pub eta_sigma: f64,
    /// The LOS system's terms.
    pub los: LosSigmas,
}

impl Tolerances {
    /// True when any standard deviation is positive (trials then draw their machine).
    pub fn any(&self) -> bool {
        self.geometry_sigma_mm > 0.0
            || self.joint_offset_sigma_mm > 0.0
            || self.eta_sigma > 0.0
            || self.los.any()
    }
}

/// How a run's machines differ from the model: explicit values (the mean of every draw) and
/// tolerances. Library units: mm, rad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AsBuilt {
    /// The geometry as built (`None`: the model's).
    pub geometry: Option<GeometryValues>,
    /// Joint zero errors: a joint the controller believes at `q` stands at `q + offset` (mm).
    pub joint_offset_mm: JointsMm,
    /// The proportional error per joint (`None`: the actuation's one `eta` for every joint).
    pub eta: Option<[f64; 6]>,
    /// The play between motor and output of every joint (mm, >= 0).
    pub backlash_mm: f64,
    /// The LOS system's errors.
    pub los: LosErrors,
    /// The tolerances drawn per trial.
    pub tolerances: Tolerances,
}

impl Default for AsBuilt {
    fn default() -> Self {
        AsBuilt::NOMINAL
    }
}

/// `n` standard-normal draws into `out`, each times `sigma` added where `sigma > 0` (the draws
/// are made either way, so that one tolerance moves no other's draws).
fn perturb<R: Rng + ?Sized>(out: &mut [f64], sigma: impl Fn(usize) -> f64, rng: &mut R) {
    for (i, v) in out.iter_mut().enumerate() {
        let z: f64 = StandardNormal.sample(rng);
        let s = sigma(i);
        if s > 0.0 {
            *v += s * z;
        }
    }
}

impl AsBuilt {
    /// The model itself.
    pub const NOMINAL: AsBuilt = AsBuilt {
        geometry: None,
        joint_offset_mm: [0.0; 6],
        eta: None,
        backlash_mm: 0.0,
        los: LosErrors::NONE,
        tolerances: Tolerances {
            geometry_sigma_mm: 0.0,
            joint_offset_sigma_mm: 0.0,
            eta_sigma: 0.0,
            los: LosSigmas::NONE,
        },
    };

    /// True when trials draw their machine (a tolerance is set).
    pub fn draws(&self) -> bool {
        self.tolerances.any()
    }

    /// The machine of one trial of `model` with actuation error `eta`: the explicit values,
    /// plus the tolerance draws from `rng` when given (in the order of `docs/as-built.md`:
    /// geometry, joint offsets, eta, source offset, steering gain, steering offset, PSD offset,
    /// PSD rotation, PSD scale; every draw made whatever its sigma).
    ///
    /// # Errors
    /// When the mechanism cannot be built to the geometry.
    pub fn build<M: Kinematics, R: Rng + ?Sized>(
        &self,
        model: &M,
        eta: f64,
        rng: Option<&mut R>,
    ) -> Result<Built<M>, BuildError> {
        self.values(model, eta, rng).build(model)
    }

    /// The values of one trial's machine (what [`AsBuilt::build`] builds): the explicit values
    /// plus the tolerance draws from `rng` when given, in the order of [`AsBuilt::build`].
    pub fn values<M: Kinematics, R: Rng + ?Sized>(
        &self,
        model: &M,
        eta: f64,
        rng: Option<&mut R>,
    ) -> MachineValues {
        let mut v = MachineValues {
            geometry: self.geometry.unwrap_or(model.geometry()),
            joint_offset_mm: self.joint_offset_mm,
            eta: self.eta.unwrap_or([eta; 6]),
            backlash_mm: self.backlash_mm,
            los: self.los,
        };
        if let Some(rng) = rng {
            let t = &self.tolerances;
            let mean = v.geometry;
            perturb(
                v.geometry.as_mut_slice(),
                |i| model.geometry_sigma(t.geometry_sigma_mm, i, &mean),
                rng,
            );
            perturb(&mut v.joint_offset_mm, |_| t.joint_offset_sigma_mm, rng);
            perturb(&mut v.eta, |_| t.eta_sigma, rng);
            v.los.perturb(&t.los, rng);
        }
        v
    }
}

/// The values one machine is built from (explicit and drawn): library units, mm and rad (the
/// geometry in the mechanism's own units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MachineValues {
    /// The geometry ([`Kinematics::geometry`]'s order and units).
    pub geometry: GeometryValues,
    /// Joint zero errors (mm).
    pub joint_offset_mm: JointsMm,
    /// The proportional error of each joint.
    pub eta: [f64; 6],
    /// The play of every joint (mm).
    pub backlash_mm: f64,
    /// The LOS system's errors.
    pub los: LosErrors,
}

impl MachineValues {
    /// The machine of these values on `model`: every transform whose values equal the model's
    /// (bit for bit) is skipped.
    ///
    /// # Errors
    /// When the mechanism cannot be built to the geometry.
    pub fn build<M: Kinematics>(&self, model: &M) -> Result<Built<M>, BuildError> {
        let nominal = model.geometry();
        let offsets = self.joint_offset_mm;
        let (mechanism, shift) = if self.geometry.same_bits(&nominal) {
            (None, None)
        } else {
            let (m, shift) = model.built(&self.geometry)?;
            (Some(m), Some(shift))
        };
        let joint_shift_mm = match (shift, offsets.iter().any(|v| *v != 0.0)) {
            (None, false) => None,
            (None, true) => Some(offsets),
            (Some(s), _) => Some(std::array::from_fn(|i| s[i] + offsets[i])),
        };
        Ok(Built {
            mechanism,
            joint_shift_mm,
            gains: self.eta.map(|e| 1.0 + e),
            backlash_mm: self.backlash_mm,
            los: self.los.built(),
        })
    }
}

/// One trial's physical machine: what the platform, the rays and the PSD really do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Built<M> {
    /// The mechanism as built (`None`: the model).
    pub mechanism: Option<M>,
    /// Added to the joints' outputs before the FK (joint offsets, and for the hexapod the
    /// difference of the model's and the machine's home legs); `None`: nothing.
    pub joint_shift_mm: Option<JointsMm>,
    /// `1 + eta_i` per joint.
    pub gains: [f64; 6],
    /// The play of every joint (mm).
    pub backlash_mm: f64,
    /// The LOS system as built.
    pub los: BuiltLos,
}

impl<M> Built<M> {
    /// The mechanism the platform really is: the machine's, or `model`.
    pub fn mechanism<'a>(&'a self, model: &'a M) -> &'a M {
        self.mechanism.as_ref().unwrap_or(model)
    }

    /// The joints the FK of the machine takes for the outputs `q`.
    pub fn fk_joints(&self, q: &JointsMm) -> JointsMm {
        match &self.joint_shift_mm {
            None => *q,
            Some(s) => std::array::from_fn(|i| q[i] + s[i]),
        }
    }
}

/// Each joint's motor and its output with the play between them (`docs/as-built.md`): the output
/// follows the motor by the play operator `y <- min(max(y, m - b/2), m + b/2)`, the slack taken up
/// in the direction of each joint's first nonzero move (which then loses nothing). Until its first
/// move a joint's output stands at its motor. Without play the output is the motor, and only it
/// is kept.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    motor: JointsMm,
    output: JointsMm,
    engaged: [bool; 6],
    half_play_mm: f64,
}

impl Drive {
    /// Motors and outputs at `q`, play `backlash_mm`, no slack taken up yet.
    pub fn new(q: JointsMm, backlash_mm: f64) -> Drive {
        Drive {
            motor: q,
            output: q,
            engaged: [false; 6],
            half_play_mm: backlash_mm / 2.0,
        }
    }

    /// The motors (mm).
    pub fn motor(&self) -> &JointsMm {
        if self.half_play_mm == 0.0 {
            &self.output
        } else {
            &self.motor
        }
    }

    /// The outputs (mm): what the joint limits and the FK see.
    pub fn output(&self) -> &JointsMm {
        &self.output
    }

    /// Moves the motors by `step` (which changes them in place) and lets the outputs follow.
    pub fn drive(&mut self, step: impl FnOnce(&mut JointsMm)) {
        if self.half_play_mm == 0.0 {
            step(&mut self.output);
            return;
        }
        let before = self.motor;
        step(&mut self.motor);
        self.follow(&before);
    }

    /// The outputs follow the motors, which stood at `before`.
    fn follow(&mut self, before: &JointsMm) {
        let b = self.half_play_mm;
        for i in 0..6 {
            let m = self.motor[i];
            if !self.engaged[i] {
                let dm = m - before[i];
                if dm == 0.0 {
                    self.output[i] = m;
                    continue;
                }
                self.engaged[i] = true;
                self.output[i] = before[i] - dm.signum() * b;
            }
            self.output[i] = self.output[i].max(m - b).min(m + b);
        }
    }
}

#[cfg(test)]
mod tests;
