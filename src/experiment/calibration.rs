//! An experiment resolved into what [`campaign::campaign`] and [`calibrate`] take: the campaign's
//! [`Design`] (the experiment's desired box, margin, draws and seed), the fit's [`Start`] (the
//! experiment's explicit as-built values and tolerances) and [`Options`] (the groups, the
//! held-out poses, the sensor model's sigma). `losloc campaign`, `losloc calibrate` and the
//! Python bindings resolve an experiment by these functions, and word their errors by the flag or
//! keyword the value came from (`--index 7: ...`, `index=7: ...`).
//!
//! [`campaign::campaign`]: crate::calibration::campaign::campaign
//! [`calibrate`]: crate::calibration::calibrate

use crate::calibration::campaign::Design;
use crate::calibration::{Group, Options, Start};
use crate::draws::sampling::PoseBox;
use crate::draws::streams::TrialRng;
use crate::experiment::spec::PoseSource;
use crate::experiment::ExperimentSpec;
use crate::localization::Localizer;
use crate::mechanism::Kinematics;

/// Why an experiment, a trial index or a list of groups cannot be resolved. The message leaves
/// out what names the value (the experiment's origin, the flag or the keyword): the caller
/// prefixes it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SetupError {
    /// An experiment with a `[sweep]`: a campaign or a calibration is of one machine.
    #[error(
        "has a [sweep] of {points} points; {command} measures one experiment's machine: set the \
         point's values in a copy without [sweep]"
    )]
    Sweep {
        /// The sweep's points.
        points: usize,
        /// What refuses it (`a campaign`, `a calibration`).
        command: &'static str,
    },
    /// A number of poses out of `1..=MAX_POSES`.
    #[error("a campaign measures 1 to {MAX_POSES} poses")]
    Poses {
        /// The number asked for.
        poses: usize,
    },
    /// The experiment lists its poses as cases.
    #[error(
        "a campaign draws its poses in [poses]'s desired box, and this experiment lists cases \
         (source = \"cases\")"
    )]
    Cases,
    /// A trial index beyond the experiment's trials.
    #[error("the experiment has {trials} trials (0 to {})", trials.saturating_sub(1))]
    Index {
        /// The index asked for.
        index: u64,
        /// The experiment's trials.
        trials: u64,
    },
    /// A group name that is not one of [`Group::ALL`]'s.
    #[error("unknown group `{name}` (known: {})", known_groups())]
    UnknownGroup {
        /// The name given.
        name: String,
    },
    /// A list of groups that names none.
    #[error("no group named")]
    NoGroup,
}

/// The most poses a campaign measures.
pub const MAX_POSES: usize = 100_000;

/// Refuses an experiment with a `[sweep]` for `command` (`a campaign`, `a calibration`).
///
/// # Errors
/// [`SetupError::Sweep`].
pub fn one_machine(spec: &ExperimentSpec, command: &'static str) -> Result<(), SetupError> {
    match &spec.sweep {
        Some(sweep) => Err(SetupError::Sweep {
            points: sweep.len(),
            command,
        }),
        None => Ok(()),
    }
}

/// The groups' names, comma-separated.
fn known_groups() -> String {
    let known: Vec<&str> = Group::ALL.iter().map(|g| g.name()).collect();
    known.join(", ")
}

/// The campaign of `poses` poses on trial `index`'s machine of `spec` (drawn as taken, or
/// chosen d-optimally).
///
/// # Errors
/// [`SetupError::Cases`] when the experiment lists cases, [`SetupError::Index`] when `index` is
/// not one of its trials, [`SetupError::Poses`] for `poses` out of `1..=MAX_POSES`.
pub fn design(
    spec: &ExperimentSpec,
    index: u64,
    poses: usize,
    d_optimal: bool,
) -> Result<Design, SetupError> {
    let PoseSource::Random(r) = &spec.poses else {
        return Err(SetupError::Cases);
    };
    if !(1..=MAX_POSES).contains(&poses) {
        return Err(SetupError::Poses { poses });
    }
    if index >= spec.trials() {
        return Err(SetupError::Index {
            index,
            trials: spec.trials(),
        });
    }
    Ok(Design {
        home: spec.home_pose(),
        pose_box: PoseBox {
            half_width_mm: r.desired_half_width_mm,
            half_width_deg: r.desired_half_width_deg,
        },
        margin_mm: r.joint_margin_mm,
        max_draws: r.max_draws,
        seed: spec.seed,
        index,
        poses,
        d_optimal,
    })
}

/// The groups `names` name (surrounding spaces trimmed, empty names skipped, each group once),
/// in the order of the parameter vector; every group for `None`.
///
/// # Errors
/// A name that is no group's, or a list that names none.
pub fn groups<'a>(
    names: Option<impl IntoIterator<Item = &'a str>>,
) -> Result<Vec<Group>, SetupError> {
    let Some(names) = names else {
        return Ok(Group::ALL.to_vec());
    };
    let mut out = Vec::new();
    for name in names.into_iter().map(str::trim).filter(|s| !s.is_empty()) {
        let g = Group::parse(name).ok_or_else(|| SetupError::UnknownGroup {
            name: name.to_string(),
        })?;
        if !out.contains(&g) {
            out.push(g);
        }
    }
    if out.is_empty() {
        return Err(SetupError::NoGroup);
    }
    out.sort();
    Ok(out)
}

/// What a calibration on `loc` (an experiment's localizer) starts from: its mechanism, its
/// explicit as-built values (nothing drawn) and its tolerances.
pub fn start<M: Kinematics>(loc: &Localizer<M>) -> Start<'_, M> {
    Start {
        model: &loc.mechanism,
        values: loc
            .as_built
            .values::<_, TrialRng>(&loc.mechanism, loc.actuation.eta, None),
        tolerances: loc.as_built.tolerances,
    }
}

/// The options of a fit of `groups` with `holdout` poses held out, on `spec` (whose localizer is
/// `loc`): a reading without `sigma_mm` weighs with the sensor model's sigma at the source
/// distance, or [`crate::calibration::DEFAULT_SIGMA_MM`] without a sensor model.
pub fn options<M>(
    spec: &ExperimentSpec,
    loc: &Localizer<M>,
    groups: Vec<Group>,
    holdout: usize,
) -> Options {
    let noise = loc.sensing.noise;
    Options {
        groups,
        holdout,
        sensor_sigma_mm: (!noise.is_exact())
            .then(|| noise.reading_sigma_mm(spec.mechanism.source_distance_mm())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn groups_are_trimmed_deduplicated_and_sorted() {
        let all = groups(None::<[&str; 0]>).unwrap();
        assert_eq!(all, Group::ALL.to_vec());
        let g = groups(Some(" steering, joint-offsets,,steering ".split(','))).unwrap();
        assert_eq!(g, vec![Group::JointOffsets, Group::Steering]);
        let e = groups(Some(["joint-offset"])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "unknown group `joint-offset` (known: joint-offsets, geometry, source, steering, \
             psd-mounting, psd-scale, psd-distortion)"
        );
        assert_eq!(groups(Some([" ", ""])).unwrap_err(), SetupError::NoGroup);
    }

    #[test]
    fn an_index_beyond_the_trials_is_refused() {
        let spec = ExperimentSpec::default_experiment();
        let n = spec.trials();
        let e = design(&spec, n, 4, false).unwrap_err();
        assert_eq!(
            e,
            SetupError::Index {
                index: n,
                trials: n
            }
        );
        assert_eq!(
            e.to_string(),
            format!("the experiment has {n} trials (0 to {})", n - 1)
        );
        let d = design(&spec, n - 1, 4, true).unwrap();
        assert_eq!(
            (d.index, d.poses, d.d_optimal, d.seed),
            (n - 1, 4, true, spec.seed)
        );
    }
}
