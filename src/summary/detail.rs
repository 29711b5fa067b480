//! The failure details counted beside the outcomes: which forward-kinematics or estimator failure,
//! which joint beyond its stroke, which ray off the PSD. Each has one name, given here, under which
//! summaries count it (`outcome_details`).

use crate::estimation::EstimationError;
use crate::kinematics::FkError;
use crate::localization::Outcome;

/// A failure detail of an [`Outcome`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Detail {
    /// Forward kinematics did not converge.
    FkNotConverged,
    /// Forward kinematics met a singular Jacobian.
    FkSingular,
    /// Forward kinematics converged to another assembly mode.
    FkWrongAssembly,
    /// [`EstimationError::NotConverged`].
    EstimationNotConverged,
    /// [`EstimationError::NoAdmissibleRoot`].
    EstimationNoAdmissibleRoot,
    /// [`EstimationError::SingularSystem`].
    EstimationSingularSystem,
    /// [`EstimationError::SystemsDisagree`].
    EstimationSystemsDisagree,
    /// [`EstimationError::Ambiguous`].
    EstimationAmbiguous,
    /// [`EstimationError::SingularEq9`].
    EstimationSingularEq9,
    /// [`EstimationError::Inconsistent`].
    EstimationInconsistent,
    /// [`EstimationError::NonFinite`].
    EstimationNonFinite,
    /// Joint s1 beyond its stroke.
    JointLimitS1,
    /// Joint s2 beyond its stroke.
    JointLimitS2,
    /// Joint s3 beyond its stroke.
    JointLimitS3,
    /// Joint u1 beyond its stroke.
    JointLimitU1,
    /// Joint u2 beyond its stroke.
    JointLimitU2,
    /// Joint u3 beyond its stroke.
    JointLimitU3,
    /// Ray 1 missed the PSD.
    PsdMissRay1,
    /// Ray 2 missed the PSD.
    PsdMissRay2,
    /// Ray 3 missed the PSD.
    PsdMissRay3,
    /// Ray 4 missed the PSD.
    PsdMissRay4,
    /// [`EstimationError::NoStart`] (added after the first layout).
    EstimationNoStart,
    /// A ray after the fourth missed the PSD (added after the first layout).
    PsdMissRay5OrLater,
    /// A ray met the PSD's back face (added after the first layout): counted for the trial's
    /// first ray that did.
    PsdBackFace,
}

/// Where the accumulator counts a detail: its state keeps the first layout's counts under
/// `details` and those added later under `extra_details`, so older summaries keep their layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Slot {
    /// Index into `details`.
    First(usize),
    /// Index into `extra_details`.
    Extra(usize),
}

impl Detail {
    /// Every detail, in the order of the accumulator's state: the first layout's
    /// [`FIRST_LAYOUT`](Self::FIRST_LAYOUT), then those added later.
    pub const ALL: [Detail; 24] = [
        Detail::FkNotConverged,
        Detail::FkSingular,
        Detail::FkWrongAssembly,
        Detail::EstimationNotConverged,
        Detail::EstimationNoAdmissibleRoot,
        Detail::EstimationSingularSystem,
        Detail::EstimationSystemsDisagree,
        Detail::EstimationAmbiguous,
        Detail::EstimationSingularEq9,
        Detail::EstimationInconsistent,
        Detail::EstimationNonFinite,
        Detail::JointLimitS1,
        Detail::JointLimitS2,
        Detail::JointLimitS3,
        Detail::JointLimitU1,
        Detail::JointLimitU2,
        Detail::JointLimitU3,
        Detail::PsdMissRay1,
        Detail::PsdMissRay2,
        Detail::PsdMissRay3,
        Detail::PsdMissRay4,
        Detail::EstimationNoStart,
        Detail::PsdMissRay5OrLater,
        Detail::PsdBackFace,
    ];

    /// How many of [`ALL`](Self::ALL) the first layout of the state has.
    pub const FIRST_LAYOUT: usize = 21;

    /// The name summaries count it under.
    pub fn name(self) -> &'static str {
        match self {
            Detail::FkNotConverged => "fk_not_converged",
            Detail::FkSingular => "fk_singular",
            Detail::FkWrongAssembly => "fk_wrong_assembly",
            Detail::EstimationNotConverged => "estimation_not_converged",
            Detail::EstimationNoAdmissibleRoot => "estimation_no_admissible_root",
            Detail::EstimationSingularSystem => "estimation_singular_system",
            Detail::EstimationSystemsDisagree => "estimation_systems_disagree",
            Detail::EstimationAmbiguous => "estimation_ambiguous",
            Detail::EstimationSingularEq9 => "estimation_singular_eq9",
            Detail::EstimationInconsistent => "estimation_inconsistent",
            Detail::EstimationNonFinite => "estimation_non_finite",
            Detail::JointLimitS1 => "joint_limit_s1",
            Detail::JointLimitS2 => "joint_limit_s2",
            Detail::JointLimitS3 => "joint_limit_s3",
            Detail::JointLimitU1 => "joint_limit_u1",
            Detail::JointLimitU2 => "joint_limit_u2",
            Detail::JointLimitU3 => "joint_limit_u3",
            Detail::PsdMissRay1 => "psd_miss_ray1",
            Detail::PsdMissRay2 => "psd_miss_ray2",
            Detail::PsdMissRay3 => "psd_miss_ray3",
            Detail::PsdMissRay4 => "psd_miss_ray4",
            Detail::EstimationNoStart => "estimation_no_start",
            Detail::PsdMissRay5OrLater => "psd_miss_ray5_or_later",
            Detail::PsdBackFace => "psd_back_face",
        }
    }

    /// The detail of an outcome; `None` for the outcomes that have none (converged, iteration
    /// limit, correction unreachable).
    pub fn of(outcome: &Outcome) -> Option<Detail> {
        match outcome {
            Outcome::FkFailed { error, .. } => Some(Detail::of_fk(error)),
            Outcome::EstimationFailed { error, .. } => Some(Detail::of_estimation(error)),
            Outcome::JointLimitExceeded { error, .. } => Some(Detail::of_joint(error.joint)),
            Outcome::PsdMiss { miss, .. } if miss.back_face => Some(Detail::PsdBackFace),
            Outcome::PsdMiss { miss, .. } => Some(Detail::of_ray(miss.ray)),
            _ => None,
        }
    }

    /// The joint-limit detail of 0-based joint `joint` of `[s1, s2, s3, u1, u2, u3]`.
    fn of_joint(joint: usize) -> Detail {
        match joint {
            0 => Detail::JointLimitS1,
            1 => Detail::JointLimitS2,
            2 => Detail::JointLimitS3,
            3 => Detail::JointLimitU1,
            4 => Detail::JointLimitU2,
            _ => Detail::JointLimitU3,
        }
    }

    /// The PSD-miss detail of 0-based ray `ray`.
    fn of_ray(ray: usize) -> Detail {
        match ray {
            0 => Detail::PsdMissRay1,
            1 => Detail::PsdMissRay2,
            2 => Detail::PsdMissRay3,
            3 => Detail::PsdMissRay4,
            _ => Detail::PsdMissRay5OrLater,
        }
    }

    fn of_fk(error: &FkError) -> Detail {
        match error {
            FkError::NotConverged { .. } => Detail::FkNotConverged,
            FkError::Singular { .. } => Detail::FkSingular,
            FkError::WrongAssembly { .. } => Detail::FkWrongAssembly,
        }
    }

    fn of_estimation(error: &EstimationError) -> Detail {
        match error {
            EstimationError::NotConverged { .. } => Detail::EstimationNotConverged,
            EstimationError::NoAdmissibleRoot { .. } => Detail::EstimationNoAdmissibleRoot,
            EstimationError::SingularSystem { .. } => Detail::EstimationSingularSystem,
            EstimationError::SystemsDisagree { .. } => Detail::EstimationSystemsDisagree,
            EstimationError::Ambiguous { .. } => Detail::EstimationAmbiguous,
            EstimationError::SingularEq9 => Detail::EstimationSingularEq9,
            EstimationError::Inconsistent { .. } => Detail::EstimationInconsistent,
            EstimationError::NonFinite => Detail::EstimationNonFinite,
            EstimationError::NoStart => Detail::EstimationNoStart,
        }
    }

    /// Where the accumulator's state counts it.
    pub(crate) fn slot(self) -> Slot {
        let i = self as usize;
        if i < Detail::FIRST_LAYOUT {
            Slot::First(i)
        } else {
            Slot::Extra(i - Detail::FIRST_LAYOUT)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::{JointLimitError, JOINT_NAMES};
    use crate::sensing::PsdMiss;

    #[test]
    fn all_lists_every_detail_once_in_declaration_order() {
        for (i, d) in Detail::ALL.iter().enumerate() {
            assert_eq!(*d as usize, i, "{d:?}");
        }
        let mut names: Vec<&str> = Detail::ALL.iter().map(|d| d.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Detail::ALL.len());
        assert_eq!(Detail::PsdMissRay4.slot(), Slot::First(20));
        assert_eq!(Detail::EstimationNoStart.slot(), Slot::Extra(0));
        assert_eq!(Detail::PsdMissRay5OrLater.slot(), Slot::Extra(1));
        assert_eq!(Detail::PsdBackFace.slot(), Slot::Extra(2));
    }

    #[test]
    fn joints_and_rays_map_to_their_names() {
        for (joint, name) in JOINT_NAMES.iter().enumerate() {
            let error = JointLimitError {
                joint,
                names: &JOINT_NAMES,
                value_mm: 31.0,
                limit_mm: 30.0,
            };
            let o = Outcome::JointLimitExceeded {
                iteration: 1,
                error,
            };
            assert_eq!(
                Detail::of(&o).unwrap().name(),
                format!("joint_limit_{name}")
            );
        }
        for ray in 0..6 {
            let o = Outcome::PsdMiss {
                iteration: 1,
                miss: PsdMiss::off_area(ray),
            };
            let want = if ray < 4 {
                format!("psd_miss_ray{}", ray + 1)
            } else {
                "psd_miss_ray5_or_later".to_string()
            };
            assert_eq!(Detail::of(&o).unwrap().name(), want);
            let back = Outcome::PsdMiss {
                iteration: 1,
                miss: PsdMiss::from_behind(ray),
            };
            assert_eq!(Detail::of(&back).unwrap().name(), "psd_back_face");
        }
        assert_eq!(Detail::of(&Outcome::IterationLimit), None);
    }
}
