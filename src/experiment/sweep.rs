//! Parameter sweeps: an experiment's `[sweep]` table lists values for some parameters, and the
//! experiment runs once per point of their Cartesian product.
//!
//! Every point keeps the experiment's seed, so trial `i` draws the same pose stream and the same
//! noise stream at every point (common random numbers): differences between points are the
//! parameters' effect, not sampling noise. (A point that changes the start box changes the poses
//! drawn from the same stream; a point that changes eta, sigma, tolerances or targets does not.)

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::runner::{self, RunError, RunOptions};
use super::spec::{ExperimentSpec, PoseSource, SpecError};
use crate::summary::{Engine, Summary, Timing, TrialRange, SCHEMA_VERSION};

/// `[sweep]`: values to sweep, per parameter (an empty or absent list does not sweep it).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SweepSpec {
    /// `actuation.eta` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub eta: Vec<f64>,
    /// `actuation.sigma_um` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sigma_um: Vec<f64>,
    /// `loop.tolerance_mm` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tolerance_mm: Vec<f64>,
    /// `loop.tolerance_deg` values.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tolerance_deg: Vec<f64>,
    /// Half-side `h` of a square of targets `(+-h, +-h)` (mm), replacing `sensing.targets_mm`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub target_half_spacing_mm: Vec<f64>,
    /// `poses.start_half_width_mm` values (random poses only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub start_half_width_mm: Vec<f64>,
    /// `poses.start_half_width_deg` values (random poses only).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub start_half_width_deg: Vec<f64>,
}

/// Largest number of points a sweep may expand to.
pub const MAX_SWEEP_POINTS: usize = 10_000;

/// One point of a sweep: the swept values and the experiment to run there.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPoint {
    /// Parameter name -> value at this point.
    pub values: BTreeMap<String, f64>,
    /// The experiment at this point (without its `[sweep]`).
    pub spec: ExperimentSpec,
}

type Apply = fn(&mut ExperimentSpec, f64);

impl SweepSpec {
    /// The swept parameters in expansion order (the last varies fastest), with their values.
    fn axes(&self) -> Vec<(&'static str, &[f64], Apply)> {
        let all: [(&'static str, &[f64], Apply); 7] = [
            ("eta", &self.eta, |s, v| s.actuation.eta = v),
            ("sigma_um", &self.sigma_um, |s, v| s.actuation.sigma_um = v),
            ("tolerance_mm", &self.tolerance_mm, |s, v| {
                s.r#loop.tolerance_mm = v
            }),
            ("tolerance_deg", &self.tolerance_deg, |s, v| {
                s.r#loop.tolerance_deg = v
            }),
            (
                "target_half_spacing_mm",
                &self.target_half_spacing_mm,
                |s, h| s.sensing.targets_mm = vec![[-h, -h], [h, -h], [h, h], [-h, h]],
            ),
            ("start_half_width_mm", &self.start_half_width_mm, |s, v| {
                if let PoseSource::Random(r) = &mut s.poses {
                    r.start_half_width_mm = v;
                }
            }),
            (
                "start_half_width_deg",
                &self.start_half_width_deg,
                |s, v| {
                    if let PoseSource::Random(r) = &mut s.poses {
                        r.start_half_width_deg = v;
                    }
                },
            ),
        ];
        all.into_iter().filter(|(_, v, _)| !v.is_empty()).collect()
    }

    /// Number of points (1 when nothing is swept).
    pub fn len(&self) -> usize {
        self.axes()
            .iter()
            .fold(1usize, |n, (_, v, _)| n.saturating_mul(v.len()))
    }

    /// True when nothing is swept.
    pub fn is_empty(&self) -> bool {
        self.axes().is_empty()
    }
}

/// Checks a sweep against its experiment: each listed value must give a valid experiment, start
/// boxes need random poses, and the product stays below [`MAX_SWEEP_POINTS`].
pub fn validate(spec: &ExperimentSpec, sweep: &SweepSpec, origin: &str) -> Result<(), SpecError> {
    let mut base = spec.clone();
    base.sweep = None;
    for (name, values, apply) in sweep.axes() {
        if name.starts_with("start_half_width") && !matches!(spec.poses, PoseSource::Random(_)) {
            return Err(SpecError::Invalid {
                origin: origin.to_string(),
                path: format!("sweep.{name}"),
                value: format!("{values:?}"),
                reason: "start boxes can only be swept with poses.source = \"random\"".into(),
            });
        }
        for (i, v) in values.iter().enumerate() {
            let mut point = base.clone();
            apply(&mut point, *v);
            point.validate_as(origin).map_err(|e| SpecError::Invalid {
                origin: origin.to_string(),
                path: format!("sweep.{name}[{i}]"),
                value: format!("{v}"),
                reason: match e {
                    SpecError::Invalid { path, reason, .. } => format!("{path} {reason}"),
                    other => other.to_string(),
                },
            })?;
        }
    }
    if sweep.len() > MAX_SWEEP_POINTS {
        return Err(SpecError::Invalid {
            origin: origin.to_string(),
            path: "sweep".into(),
            value: format!("{} points", sweep.len()),
            reason: format!("at most {MAX_SWEEP_POINTS} points"),
        });
    }
    Ok(())
}

/// The points of the experiment's sweep in expansion order (one point, the experiment itself,
/// when it has none).
pub fn points(spec: &ExperimentSpec) -> Vec<SweepPoint> {
    let mut base = spec.clone();
    base.sweep = None;
    let Some(sweep) = &spec.sweep else {
        return vec![SweepPoint {
            values: BTreeMap::new(),
            spec: base,
        }];
    };
    let mut out = vec![SweepPoint {
        values: BTreeMap::new(),
        spec: base,
    }];
    for (name, values, apply) in sweep.axes() {
        let mut next = Vec::with_capacity(out.len() * values.len());
        for p in &out {
            for v in values {
                let mut q = p.clone();
                q.values.insert(name.to_string(), *v);
                apply(&mut q.spec, *v);
                next.push(q);
            }
        }
        out = next;
    }
    out
}

/// One point of a sweep's output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPointSummary {
    /// Parameter name -> value at this point.
    pub values: BTreeMap<String, f64>,
    /// The summary of the experiment at this point (its `state` is left empty: sweep points are
    /// not merged).
    pub summary: Summary<ExperimentSpec>,
}

/// What `losloc run` writes for an experiment with a `[sweep]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Version of the summary layout.
    pub schema_version: u32,
    /// The engine.
    pub engine: Engine,
    /// The experiment, with its sweep.
    pub experiment: ExperimentSpec,
    /// One summary per point, in expansion order.
    pub points: Vec<SweepPointSummary>,
    /// Non-deterministic facts of the whole run.
    pub timing: Option<Timing>,
}

impl SweepSummary {
    /// Pretty JSON with a trailing newline.
    pub fn to_json(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}

/// Runs every point of the experiment's sweep over all its trials (`threads`: 0 for all cores;
/// `progress` is told of each finished chunk, across points).
pub fn run_sweep(
    spec: &ExperimentSpec,
    threads: usize,
    progress: Option<&(dyn Fn(u64) + Sync)>,
) -> Result<SweepSummary, RunError> {
    let mut out = Vec::new();
    for p in points(spec) {
        let range = TrialRange {
            start: 0,
            end: p.spec.trials(),
        };
        let opts = RunOptions {
            threads,
            progress,
            trials_out: None,
            cancel: None,
        };
        let acc = runner::run(&p.spec, range, opts)?;
        let random = matches!(p.spec.poses, PoseSource::Random(_));
        let mut summary = Summary::build(p.spec, range, acc, random);
        // Sweep points are not merged, so they leave out the mergeable state (most of a
        // summary's size); every derived statistic is there.
        summary.state = Default::default();
        out.push(SweepPointSummary {
            values: p.values,
            summary,
        });
    }
    Ok(SweepSummary {
        schema_version: SCHEMA_VERSION,
        engine: Engine::current(),
        experiment: spec.clone(),
        points: out,
        timing: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with_sweep(text: &str) -> Result<ExperimentSpec, SpecError> {
        ExperimentSpec::from_toml_str(&format!("name = \"s\"\ntrials = 10\n{text}"), "test.toml")
    }

    #[test]
    fn product_in_order_with_common_seed() {
        let s = with_sweep("[sweep]\neta = [0.01, 0.02]\nsigma_um = [0.0, 0.1, 1.0]\n").unwrap();
        let pts = points(&s);
        assert_eq!(pts.len(), 6);
        assert_eq!(pts[0].values["eta"], 0.01);
        assert_eq!(pts[0].values["sigma_um"], 0.0);
        assert_eq!(pts[1].values["sigma_um"], 0.1);
        assert_eq!(pts[3].values["eta"], 0.02);
        for p in &pts {
            assert_eq!(p.spec.seed, s.seed);
            assert!(p.spec.sweep.is_none());
            assert_eq!(p.spec.actuation.eta, p.values["eta"]);
            assert_eq!(p.spec.actuation.sigma_um, p.values["sigma_um"]);
        }
    }

    #[test]
    fn no_sweep_is_one_point() {
        let s = with_sweep("").unwrap();
        let pts = points(&s);
        assert_eq!(pts.len(), 1);
        assert!(pts[0].values.is_empty());
        assert_eq!(pts[0].spec, s);
    }

    #[test]
    fn targets_and_boxes_are_applied() {
        let s =
            with_sweep("[sweep]\ntarget_half_spacing_mm = [8.0]\nstart_half_width_deg = [5.0]\n")
                .unwrap();
        let p = &points(&s)[0];
        assert_eq!(p.spec.sensing.targets_mm[2], [8.0, 8.0]);
        let PoseSource::Random(r) = &p.spec.poses else {
            panic!("random")
        };
        assert_eq!(r.start_half_width_deg, 5.0);
    }

    #[test]
    fn sweep_points_share_pose_pairs() {
        // Common random numbers: changing eta keeps every trial's start and desired poses, so the
        // first offsets scale with (almost exactly) eta.
        let s = with_sweep("[sweep]\neta = [0.01, 0.02]\nsigma_um = [0.0]\n").unwrap();
        let out = run_sweep(&s, 1, None).unwrap();
        assert_eq!(out.points.len(), 2);
        let m = |k: usize| {
            out.points[k]
                .summary
                .first_offset
                .translation_norm_mm
                .mean
                .unwrap()
        };
        let ratio = m(1) / m(0);
        assert!(
            (ratio - 2.0).abs() < 0.01,
            "first-move offsets scale with eta: {ratio}"
        );
        assert_eq!(out.points[0].summary.sampler, out.points[1].summary.sampler);
    }

    #[test]
    fn bad_values_name_the_sweep_key() {
        let e = with_sweep("[sweep]\nsigma_um = [0.1, -1.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep.sigma_um[1]") && e.contains("-1"), "{e}");
        let e = with_sweep("[sweep]\ntarget_half_spacing_mm = [20.0]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("sweep.target_half_spacing_mm[0]"), "{e}");
        let e = with_sweep("[sweep]\netta = [0.1]\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("etta"), "{e}");
        let cases = "[poses]\nsource = \"cases\"\nrepeats = 1\ncases = [{ start = [0, 300, 0, 0, 0, 0], desired = [9, 306, -10, -5, 7, -2] }]\n";
        let e = ExperimentSpec::from_toml_str(
            &format!("name = \"s\"\n{cases}[sweep]\nstart_half_width_mm = [1.0]\n"),
            "t.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("sweep.start_half_width_mm"), "{e}");
    }
}
