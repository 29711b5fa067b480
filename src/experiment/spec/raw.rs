//! The experiment file as written, before defaults: top-level counts optional and `[poses]` one
//! flat table whose keys are checked against its `source` here, so that serde keeps the key path
//! of every error inside it (its internally tagged enums do not).

use serde::Deserialize;

use super::{
    validate, ActuationSpec, Case, CasesSpec, EstimatorSpec, ExperimentSpec, LoopSpec,
    MechanismSpec, PoseSource, RandomPoses, SensingSpec, SpecError, DEFAULT_REPEATS, DEFAULT_SEED,
    DEFAULT_TRIALS,
};

/// The file as written: top-level counts optional, `[poses]` flat so that every error inside it
/// keeps its key path (serde's internally tagged enums lose it).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSpec {
    name: Option<String>,
    seed: Option<u64>,
    trials: Option<u64>,
    #[serde(default)]
    mechanism: MechanismSpec,
    #[serde(default)]
    actuation: ActuationSpec,
    #[serde(default)]
    sensing: SensingSpec,
    #[serde(default)]
    estimator: EstimatorSpec,
    #[serde(default, rename = "loop")]
    r#loop: LoopSpec,
    #[serde(default)]
    poses: RawPoses,
    sweep: Option<crate::experiment::sweep::SweepSpec>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
enum SourceKind {
    #[default]
    Random,
    Cases,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawPoses {
    #[serde(default)]
    source: SourceKind,
    start_half_width_mm: Option<f64>,
    start_half_width_deg: Option<f64>,
    desired_half_width_mm: Option<f64>,
    desired_half_width_deg: Option<f64>,
    joint_margin_mm: Option<f64>,
    max_draws: Option<u64>,
    repeats: Option<u64>,
    cases: Option<Vec<Case>>,
}

impl RawPoses {
    fn resolve(self, origin: &str) -> Result<PoseSource, SpecError> {
        let misplaced = |key: &str, value: String, source: &str| SpecError::Invalid {
            origin: origin.to_string(),
            path: format!("poses.{key}"),
            value,
            reason: format!("only allowed with poses.source = \"{source}\""),
        };
        match self.source {
            SourceKind::Random => {
                if let Some(r) = self.repeats {
                    return Err(misplaced("repeats", r.to_string(), "cases"));
                }
                if let Some(c) = &self.cases {
                    let n = c.len();
                    let value = format!("[{n} case{}]", if n == 1 { "" } else { "s" });
                    return Err(misplaced("cases", value, "cases"));
                }
                let d = RandomPoses::default();
                Ok(PoseSource::Random(RandomPoses {
                    start_half_width_mm: self.start_half_width_mm.unwrap_or(d.start_half_width_mm),
                    start_half_width_deg: self
                        .start_half_width_deg
                        .unwrap_or(d.start_half_width_deg),
                    desired_half_width_mm: self
                        .desired_half_width_mm
                        .unwrap_or(d.desired_half_width_mm),
                    desired_half_width_deg: self
                        .desired_half_width_deg
                        .unwrap_or(d.desired_half_width_deg),
                    joint_margin_mm: self.joint_margin_mm.unwrap_or(d.joint_margin_mm),
                    max_draws: self.max_draws.unwrap_or(d.max_draws),
                }))
            }
            SourceKind::Cases => {
                let floats = [
                    ("start_half_width_mm", self.start_half_width_mm),
                    ("start_half_width_deg", self.start_half_width_deg),
                    ("desired_half_width_mm", self.desired_half_width_mm),
                    ("desired_half_width_deg", self.desired_half_width_deg),
                    ("joint_margin_mm", self.joint_margin_mm),
                ];
                if let Some((key, Some(v))) = floats.iter().find(|(_, v)| v.is_some()) {
                    return Err(misplaced(key, validate::fmt_f64(*v), "random"));
                }
                if let Some(v) = self.max_draws {
                    return Err(misplaced("max_draws", v.to_string(), "random"));
                }
                let cases = self.cases.ok_or_else(|| SpecError::Missing {
                    origin: origin.to_string(),
                    path: "poses.cases".to_string(),
                })?;
                Ok(PoseSource::Cases(CasesSpec {
                    repeats: self.repeats.unwrap_or(DEFAULT_REPEATS),
                    cases,
                }))
            }
        }
    }
}

/// Fills in the defaults of `raw`: the resolved spec (not yet validated).
pub(super) fn resolve(raw: RawSpec, origin: &str) -> Result<ExperimentSpec, SpecError> {
    let name = raw.name.ok_or_else(|| SpecError::Missing {
        origin: origin.to_string(),
        path: "name".to_string(),
    })?;
    let poses = raw.poses.resolve(origin)?;
    let trials = match (&poses, raw.trials) {
        (_, Some(t)) => t,
        (PoseSource::Random(_), None) => DEFAULT_TRIALS,
        (PoseSource::Cases(c), None) => (c.cases.len() as u64).saturating_mul(c.repeats),
    };
    Ok(ExperimentSpec {
        name,
        seed: raw.seed.unwrap_or(DEFAULT_SEED),
        trials,
        mechanism: raw.mechanism,
        actuation: raw.actuation,
        sensing: raw.sensing,
        estimator: raw.estimator,
        r#loop: raw.r#loop,
        poses,
        sweep: raw.sweep,
    })
}
