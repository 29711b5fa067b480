//! The failure details counted beside the outcomes: which forward-kinematics or estimator failure,
//! which joint beyond its stroke, which ray off the PSD. Each has one name, given here, under which
//! summaries count it (`outcome_details`, and the state's `details`): a joint's is
//! `joint_limit_<name>` with the mechanism's own joint name (`joint_limit_s1` .. `joint_limit_u3`
//! for the 3xPPRS, `joint_limit_l1` .. `joint_limit_l6` for the hexapod).

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::estimation::EstimationError;
use crate::localization::Outcome;
use crate::mechanism::{BuildError, FkError};

/// A failure detail of an [`Outcome`] other than a joint's ([`Counted::Joint`] names those by
/// the mechanism's joints).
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
    /// [`EstimationError::NoStart`].
    EstimationNoStart,
    /// Ray 1 missed the PSD.
    PsdMissRay1,
    /// Ray 2 missed the PSD.
    PsdMissRay2,
    /// Ray 3 missed the PSD.
    PsdMissRay3,
    /// Ray 4 missed the PSD.
    PsdMissRay4,
    /// A ray after the fourth missed the PSD.
    PsdMissRay5OrLater,
    /// A ray met the PSD's back face: counted for the trial's first ray that did.
    PsdBackFace,
    /// [`BuildError::Unsupported`].
    MachineUnsupported,
    /// [`BuildError::NotFinite`].
    MachineNotFinite,
    /// [`BuildError::CoincidentJoints`].
    MachineCoincidentJoints,
    /// [`BuildError::ShortLeg`].
    MachineShortLeg,
    /// [`BuildError::SingularHome`].
    MachineSingularHome,
    /// [`BuildError::Invalid`].
    MachineInvalid,
}

/// What a trial's outcome counts under: a detail of [`Detail`], or joint `index` of a
/// mechanism whose joints are `names`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Counted {
    /// A detail with a fixed name.
    Fixed(Detail),
    /// A joint beyond its stroke.
    Joint {
        /// 0-based joint index.
        index: usize,
        /// The mechanism's joint names.
        names: &'static [&'static str; 6],
    },
}

impl Counted {
    /// The name summaries count it under.
    pub fn name(&self) -> String {
        match self {
            Counted::Fixed(d) => d.name().to_string(),
            Counted::Joint { index, names } => joint_detail_name(names, *index),
        }
    }
}

/// `joint_limit_<name>` of 0-based joint `index`.
fn joint_detail_name(names: &[&'static str; 6], index: usize) -> String {
    format!("joint_limit_{}", names.get(index).copied().unwrap_or("?"))
}

impl Detail {
    /// Every detail, in declaration order.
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
        Detail::EstimationNoStart,
        Detail::PsdMissRay1,
        Detail::PsdMissRay2,
        Detail::PsdMissRay3,
        Detail::PsdMissRay4,
        Detail::PsdMissRay5OrLater,
        Detail::PsdBackFace,
        Detail::MachineUnsupported,
        Detail::MachineNotFinite,
        Detail::MachineCoincidentJoints,
        Detail::MachineShortLeg,
        Detail::MachineSingularHome,
        Detail::MachineInvalid,
    ];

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
            Detail::EstimationNoStart => "estimation_no_start",
            Detail::PsdMissRay1 => "psd_miss_ray1",
            Detail::PsdMissRay2 => "psd_miss_ray2",
            Detail::PsdMissRay3 => "psd_miss_ray3",
            Detail::PsdMissRay4 => "psd_miss_ray4",
            Detail::PsdMissRay5OrLater => "psd_miss_ray5_or_later",
            Detail::PsdBackFace => "psd_back_face",
            Detail::MachineUnsupported => "machine_unsupported",
            Detail::MachineNotFinite => "machine_not_finite",
            Detail::MachineCoincidentJoints => "machine_coincident_joints",
            Detail::MachineShortLeg => "machine_short_leg",
            Detail::MachineSingularHome => "machine_singular_home",
            Detail::MachineInvalid => "machine_invalid",
        }
    }

    /// The detail named `name`, if a fixed one has it.
    pub fn named(name: &str) -> Option<Detail> {
        Detail::ALL.into_iter().find(|d| d.name() == name)
    }

    /// What an outcome counts under; `None` for the outcomes that have no detail (converged,
    /// iteration limit, correction unreachable).
    pub fn of(outcome: &Outcome) -> Option<Counted> {
        match outcome {
            Outcome::FkFailed { error, .. } => Some(Counted::Fixed(Detail::of_fk(error))),
            Outcome::EstimationFailed { error, .. } => {
                Some(Counted::Fixed(Detail::of_estimation(error)))
            }
            Outcome::JointLimitExceeded { error, .. } => Some(Counted::Joint {
                index: error.joint,
                names: error.names,
            }),
            Outcome::PsdMiss { miss, .. } if miss.back_face => {
                Some(Counted::Fixed(Detail::PsdBackFace))
            }
            Outcome::PsdMiss { miss, .. } => Some(Counted::Fixed(Detail::of_ray(miss.ray))),
            Outcome::MachineInvalid { error } => Some(Counted::Fixed(Detail::of_build(error))),
            _ => None,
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

    fn of_build(error: &BuildError) -> Detail {
        match error {
            BuildError::Unsupported => Detail::MachineUnsupported,
            BuildError::NotFinite => Detail::MachineNotFinite,
            BuildError::CoincidentJoints => Detail::MachineCoincidentJoints,
            BuildError::ShortLeg => Detail::MachineShortLeg,
            BuildError::SingularHome => Detail::MachineSingularHome,
            _ => Detail::MachineInvalid,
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
}

/// Counts per detail name: what a batch's state keeps. Counting allocates nothing (fixed slots;
/// a joint's slot with the mechanism's names, taken from its first joint-limit failure); a state
/// read back keeps the joint details by name. Its JSON, its equality and [`DetailCounts::by_name`]
/// are by name, whatever the form.
#[derive(Clone, Debug, Default)]
pub struct DetailCounts {
    fixed: [u64; Detail::ALL.len()],
    joints: [u64; 6],
    names: Option<&'static [&'static str; 6]>,
    named: BTreeMap<String, u64>,
}

impl DetailCounts {
    /// Counts one detail.
    pub fn count(&mut self, c: Counted) {
        match c {
            Counted::Fixed(d) => self.fixed[d as usize] += 1,
            Counted::Joint { index, names } => match self.names {
                Some(n) if !std::ptr::eq(n, names) && *n != *names => {
                    *self
                        .named
                        .entry(joint_detail_name(names, index))
                        .or_default() += 1;
                }
                _ => {
                    self.names = Some(names);
                    self.joints[index.min(5)] += 1;
                }
            },
        }
    }

    /// Count of a fixed detail.
    pub fn fixed(&self, d: Detail) -> u64 {
        self.fixed[d as usize]
    }

    /// Every non-zero count by name.
    pub fn by_name(&self) -> BTreeMap<String, u64> {
        let mut out = self.named.clone();
        for (d, c) in Detail::ALL.iter().zip(self.fixed) {
            if c > 0 {
                *out.entry(d.name().to_string()).or_default() += c;
            }
        }
        if let Some(names) = self.names {
            for (i, c) in self.joints.iter().enumerate() {
                if *c > 0 {
                    *out.entry(joint_detail_name(names, i)).or_default() += c;
                }
            }
        }
        out
    }

    /// The count under `name` (0 when none).
    pub fn get(&self, name: &str) -> u64 {
        self.by_name().get(name).copied().unwrap_or(0)
    }

    /// Adds another batch's counts (exact).
    pub fn merge(&mut self, o: &DetailCounts) {
        for (a, b) in self.fixed.iter_mut().zip(o.fixed) {
            *a += b;
        }
        for (k, v) in &o.named {
            *self.named.entry(k.clone()).or_default() += v;
        }
        if let Some(names) = o.names {
            for (index, c) in o.joints.iter().enumerate() {
                if *c > 0 {
                    self.add_joint(names, index, *c);
                }
            }
        }
    }

    fn add_joint(&mut self, names: &'static [&'static str; 6], index: usize, c: u64) {
        match self.names {
            Some(n) if *n != *names => {
                *self
                    .named
                    .entry(joint_detail_name(names, index))
                    .or_default() += c;
            }
            _ => {
                self.names = Some(names);
                self.joints[index] += c;
            }
        }
    }
}

impl PartialEq for DetailCounts {
    fn eq(&self, o: &DetailCounts) -> bool {
        self.by_name() == o.by_name()
    }
}

impl Serialize for DetailCounts {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.by_name().serialize(s)
    }
}

impl<'de> Deserialize<'de> for DetailCounts {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let map = BTreeMap::<String, u64>::deserialize(d)?;
        let mut out = DetailCounts::default();
        for (name, c) in map {
            match Detail::named(&name) {
                Some(detail) => out.fixed[detail as usize] = c,
                None if name.starts_with("joint_limit_") => {
                    out.named.insert(name, c);
                }
                None => {
                    return Err(serde::de::Error::custom(format!(
                        "unknown failure detail `{name}`"
                    )))
                }
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::JointLimitError;
    use crate::sensing::PsdMiss;

    #[test]
    fn all_lists_every_detail_once_in_declaration_order() {
        for (i, d) in Detail::ALL.iter().enumerate() {
            assert_eq!(*d as usize, i, "{d:?}");
            assert_eq!(Detail::named(d.name()), Some(*d));
        }
        let mut names: Vec<&str> = Detail::ALL.iter().map(|d| d.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), Detail::ALL.len());
        assert_eq!(Detail::named("joint_limit_s1"), None);
    }

    fn joint(names: &'static [&'static str; 6], joint: usize) -> Outcome {
        Outcome::JointLimitExceeded {
            iteration: 1,
            error: JointLimitError {
                joint,
                names,
                value_mm: 31.0,
                limit_mm: 30.0,
            },
        }
    }

    #[test]
    fn joints_and_rays_map_to_their_names() {
        for names in [&crate::pprs::JOINT_NAMES, &crate::hexapod::JOINT_NAMES] {
            for (index, name) in names.iter().enumerate() {
                let c = Detail::of(&joint(names, index)).unwrap();
                assert_eq!(c.name(), format!("joint_limit_{name}"));
            }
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

    #[test]
    fn counts_are_by_name_in_every_form() {
        let hexapod = &crate::hexapod::JOINT_NAMES;
        let pprs = &crate::pprs::JOINT_NAMES;
        let mut a = DetailCounts::default();
        a.count(Detail::of(&joint(hexapod, 2)).unwrap());
        a.count(Detail::of(&joint(hexapod, 2)).unwrap());
        a.count(Counted::Fixed(Detail::FkSingular));
        let json = serde_json::to_string(&a).unwrap();
        assert_eq!(json, r#"{"fk_singular":1,"joint_limit_l3":2}"#);
        // Read back, the joint counts are kept by name; merged with slot counts of the same
        // names they add up under one name.
        let back: DetailCounts = serde_json::from_str(&json).unwrap();
        assert_eq!(back, a);
        let mut merged = back.clone();
        merged.merge(&a);
        assert_eq!(merged.get("joint_limit_l3"), 4);
        assert_eq!(merged.get("fk_singular"), 2);
        // Another mechanism's joints count under their own names, never another's slot.
        let mut b = a.clone();
        b.count(Detail::of(&joint(pprs, 2)).unwrap());
        assert_eq!(b.get("joint_limit_s3"), 1);
        assert_eq!(b.get("joint_limit_l3"), 2);
        // An unknown name is refused.
        let e = serde_json::from_str::<DetailCounts>(r#"{"fk_wrong":1}"#).unwrap_err();
        assert!(
            e.to_string().contains("unknown failure detail `fk_wrong`"),
            "{e}"
        );
    }
}
