//! The JSON a design is written as (`losloc design -o design.json`): the layout under
//! `targets_mm`, ready for an experiment's `[sensing]`, and what it buys against the experiment's
//! own layout.

use serde::Serialize;

use super::{AxisBounds, Design, DesignSettings, Margin, StartReport};
use crate::experiment::ExperimentSpec;

/// A value for the experiment's own layout and for the designed one.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BeforeAfter<T> {
    /// The experiment's own targets.
    pub before: T,
    /// The designed targets.
    pub after: T,
}

/// The written design.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DesignDocument {
    /// The engine that designed it (`losloc 0.2.0`).
    pub engine: String,
    /// The experiment's name.
    pub experiment: String,
    /// The designed target points `(x_L, z_L)` (mm): paste into `[sensing] targets_mm`.
    pub targets_mm: Vec<[f64; 2]>,
    /// The same as a line of TOML for `[sensing]`.
    pub sensing_toml: String,
    /// The criterion's name (`a`, `e`, `d`, `reach`).
    pub criterion: &'static str,
    /// Its value for each layout (null where a pose has no bound); `reach` is maximized, the
    /// others minimized.
    pub criterion_value: BeforeAfter<Option<f64>>,
    /// The axes of the bounds' arrays.
    pub axes: [&'static str; 6],
    /// Per axis, the Cramér-Rao bound's mean and largest standard deviation over the poses (mm,
    /// deg), for each layout.
    pub bound_std: BeforeAfter<AxisBounds>,
    /// Share of poses whose bound is within the loop's tolerance on every axis.
    pub share_within_tolerance: BeforeAfter<f64>,
    /// Poses without a bound (a singular information).
    pub poses_without_bound: BeforeAfter<usize>,
    /// The experiment's own target points (mm).
    pub experiment_targets_mm: Vec<[f64; 2]>,
    /// The seed of the pose draws and the random starts.
    pub seed: u64,
    /// Number of desired poses designed over.
    pub poses: usize,
    /// The settings.
    pub settings: DesignSettings,
    /// The margin and the square the targets lie in.
    pub margin: Margin,
    /// The search's starts, in order, then the polish.
    pub search: Vec<StartReport>,
}

impl Design {
    /// The document of this design of `spec`.
    pub fn document(&self, spec: &ExperimentSpec) -> DesignDocument {
        DesignDocument {
            engine: format!("losloc {}", env!("CARGO_PKG_VERSION")),
            experiment: spec.name.clone(),
            targets_mm: self.after.targets_mm.clone(),
            sensing_toml: toml_line(&self.after.targets_mm),
            criterion: self.settings.criterion.name(),
            criterion_value: BeforeAfter {
                before: self.before.criterion,
                after: self.after.criterion,
            },
            axes: crate::summary::AXES,
            bound_std: BeforeAfter {
                before: self.before.bound.clone(),
                after: self.after.bound.clone(),
            },
            share_within_tolerance: BeforeAfter {
                before: self.before.share_within_tolerance,
                after: self.after.share_within_tolerance,
            },
            poses_without_bound: BeforeAfter {
                before: self.before.poses_without_bound,
                after: self.after.poses_without_bound,
            },
            experiment_targets_mm: self.before.targets_mm.clone(),
            seed: self.settings.seed,
            poses: self.poses.len(),
            settings: self.settings,
            margin: self.margin,
            search: self.starts.clone(),
        }
    }

    /// [`Design::document`] as pretty JSON with a trailing newline.
    pub fn to_json(&self, spec: &ExperimentSpec) -> String {
        let mut s = serde_json::to_string_pretty(&self.document(spec))
            .expect("a design serializes (numbers and names only)");
        s.push('\n');
        s
    }
}

/// `targets_mm = [[x1, z1], [x2, z2], ...]` (shortest round-trip decimals).
pub fn toml_line(points: &[[f64; 2]]) -> String {
    let pts: Vec<String> = points
        .iter()
        .map(|p| format!("[{:?}, {:?}]", p[0], p[1]))
        .collect();
    format!("targets_mm = [{}]", pts.join(", "))
}
