//! The random draws of a run's trials, below the batch engine so that every layer that replays a
//! trial (the engine, a calibration campaign) draws the same numbers: the per-trial random
//! streams ([`streams`]), admissible pose sampling ([`sampling`]) and each trial's machine as
//! built ([`machine_of_trial`]).

pub mod sampling;
pub mod streams;

use crate::as_built::{BuildError, Built, MachineValues};
use crate::localization::Localizer;
use crate::mechanism::Kinematics;

/// The machine of trial `index` of an experiment of master seed `seed`: its tolerance draws from
/// the trial's machine stream when the localizer's as-built description has any, the explicit
/// values otherwise. Every path that runs an experiment's trial builds its machine here.
///
/// # Errors
/// When the mechanism cannot be built to the (drawn) dimensions.
pub fn machine_of_trial<M: Kinematics>(
    localizer: &Localizer<M>,
    seed: u64,
    index: u64,
) -> Result<Built<M>, BuildError> {
    if localizer.as_built.draws() {
        localizer.machine(Some(&mut streams::machine_rng(seed, index)))
    } else {
        localizer.machine::<streams::TrialRng>(None)
    }
}

/// The values trial `index`'s machine is built from ([`machine_of_trial`] builds them): its
/// tolerance draws from the same stream, the explicit values otherwise.
pub fn machine_values_of_trial<M: Kinematics>(
    localizer: &Localizer<M>,
    seed: u64,
    index: u64,
) -> MachineValues {
    let (ab, m, eta) = (
        &localizer.as_built,
        &localizer.mechanism,
        localizer.actuation.eta,
    );
    if ab.draws() {
        ab.values(m, eta, Some(&mut streams::machine_rng(seed, index)))
    } else {
        ab.values::<M, streams::TrialRng>(m, eta, None)
    }
}
