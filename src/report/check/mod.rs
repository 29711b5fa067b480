//! Regression checks: a summary against a golden summary.
//!
//! **Identical mode** (same engine name and version, same `experiment_hash`, same trials: the
//! `trial_range` and `missing_ranges`): the run is deterministic, so every field but `timing`
//! must be identical, and any difference fails.
//!
//! **Statistical mode** (another engine version, experiment or set of trials, or on request):
//! each statistic must agree within a test of its sampling noise. With `n` trials and `x` events,
//! - **rates** (each outcome and failure detail, convergence, start flags, sampler acceptance)
//!   pass a two-proportion z-test: `|p1 - p2| <= z sqrt(p (1 - p) (1/n1 + 1/n2))`, `p` pooled;
//! - **means** (each final and first offset, the convergence iteration) pass
//!   `|m1 - m2| <= sigmas sqrt(s1^2/n1 + s2^2/n2)` (standard errors from both standard
//!   deviations and counts; trials are independent, so the CLT applies);
//! - **quantiles** `q_p` (p50, p90, p95, p99 of the same) pass a two-sample rank test read off
//!   the sketches: with `h` the sample whose p-quantile is larger and `l` the other, pass when
//!   `Q_h(w) <= q_l + (2 alpha + rtol) max(|q_l|, |q_h|)`, where `w` is the lower end of the
//!   Wilson score interval at `z` of the proportion `p` over `n1 n2 / (n1 + n2)` trials. This is
//!   the sampling allowance: under no change, the fraction of sample `h` below `q_l` is `p` up
//!   to a noise of standard deviation `sqrt(p (1 - p) (1/n1 + 1/n2))`, so more than `p - w` below
//!   `p` is a change. It needs no density estimate, follows skewed tails, works for integer
//!   statistics, and Wilson's interval (unlike `p - z sd`) stays honest when few trials lie
//!   beyond a tail quantile: replicated same-distribution samples of 300 and of 2000 fail at
//!   about the nominal rate at the median and below it in the tails (`check/tests.rs`).
//!   `alpha` is the sketch's `quantile_relative_accuracy`: each reported quantile is within
//!   `alpha` of its exact order statistic, so two differ by up to `2 alpha` for that alone.
//!   `rtol` (default 0) is extra relative slack.
//!
//! Per-measurement estimation errors are correlated within a trial, so count-based standard
//! errors would understate their noise; they are compared in identical mode only.

mod render;
mod rows;

use std::fmt;

use serde_json::Value;

use crate::report::read::{self, Document};
use crate::summary::Summary;

pub use rows::{Kind, Row};

/// How close statistics must be in statistical mode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Critical |z| of the rate tests and of the quantiles' rank allowance (default 4).
    pub z: f64,
    /// Standard errors allowed between means (default 4).
    pub sigmas: f64,
    /// Extra relative slack of quantiles (default 0).
    pub quantile_rtol: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            z: 4.0,
            sigmas: 4.0,
            quantile_rtol: 0.0,
        }
    }
}

/// Input that cannot be checked (exit status 2).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    /// A file is not a summary.
    #[error("{file}: {reason}")]
    Invalid {
        /// The file.
        file: String,
        /// Why.
        reason: String,
    },
    /// The two summaries cannot be compared.
    #[error("{0}")]
    Incomparable(String),
}

/// A summary read for checking, with its experiment as JSON (it may be another version's).
pub type Loaded = Document<Summary<Value>>;

/// Parses a summary (see [`crate::report::read`]); one without trials cannot be checked.
pub fn read(name: &str, text: &str) -> Result<Loaded, CheckError> {
    let invalid = |reason: String| CheckError::Invalid {
        file: name.to_string(),
        reason,
    };
    let loaded = read::single(name, text).map_err(|e| invalid(e.problem.to_string()))?;
    if loaded.summary.trials == 0 {
        return Err(invalid("holds no trials".into()));
    }
    Ok(loaded)
}

/// One difference between two JSON documents.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct JsonDifference {
    /// Where, e.g. `outcomes.converged` or `state.final_offset.axes[0].sum`.
    pub path: String,
    /// The first document's value (compact, shortened), or `(absent)`.
    pub left: String,
    /// The second document's value.
    pub right: String,
}

impl fmt::Display for JsonDifference {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {} -> {}", self.path, self.left, self.right)
    }
}

fn short(v: Option<&Value>) -> String {
    let Some(v) = v else {
        return "(absent)".into();
    };
    let s = v.to_string();
    if s.chars().count() <= 40 {
        s
    } else {
        format!("{}...", s.chars().take(37).collect::<String>())
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn diff_into(
    a: Option<&Value>,
    b: Option<&Value>,
    path: String,
    out: &mut Vec<JsonDifference>,
    limit: usize,
) {
    if out.len() >= limit {
        return;
    }
    match (a, b) {
        (Some(Value::Object(x)), Some(Value::Object(y))) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            for k in keys {
                diff_into(x.get(k), y.get(k), join(&path, k), out, limit);
            }
        }
        (Some(Value::Array(x)), Some(Value::Array(y))) => {
            for i in 0..x.len().max(y.len()) {
                diff_into(x.get(i), y.get(i), format!("{path}[{i}]"), out, limit);
            }
        }
        (a, b) if a != b => out.push(JsonDifference {
            path,
            left: short(a),
            right: short(b),
        }),
        _ => {}
    }
}

/// The leaf-level differences between `a` and `b` (object keys sorted), at most `limit`.
pub fn json_differences(a: &Value, b: &Value, limit: usize) -> Vec<JsonDifference> {
    let mut out = Vec::new();
    diff_into(Some(a), Some(b), String::new(), &mut out, limit);
    out
}

/// How the summaries were compared.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Same engine and experiment: every field but `timing` must match.
    Identical,
    /// Compared statistically, for this reason.
    Statistical(String),
}

/// The outcome of a check.
#[derive(Clone, Debug)]
pub struct Report {
    /// The summary checked.
    pub summary: String,
    /// The golden summary.
    pub golden: String,
    /// How they were compared.
    pub mode: Mode,
    /// The tolerances of the statistical comparison.
    pub tolerances: Tolerances,
    /// Identical mode: the fields that differ (golden -> summary), outside `state`.
    pub differences: Vec<JsonDifference>,
    /// Identical mode: how many leaves under `state` differ.
    pub state_differences: usize,
    /// Where the experiments differ (golden -> summary), a few.
    pub experiment_differences: Vec<JsonDifference>,
    /// Every statistical comparison (informative in identical mode).
    pub rows: Vec<Row>,
}

impl Report {
    /// True when the summary agrees with the golden one.
    pub fn passed(&self) -> bool {
        match self.mode {
            Mode::Identical => self.differences.is_empty() && self.state_differences == 0,
            Mode::Statistical(_) => self.rows.iter().all(|r| r.passed),
        }
    }

    /// The readable table; `all` lists every statistic, not only those that moved.
    pub fn render(&self, all: bool) -> String {
        render::report(self, all)
    }
}

fn without_timing(v: &Value) -> Value {
    let mut v = v.clone();
    if let Some(o) = v.as_object_mut() {
        o.remove("timing");
    }
    v
}

fn mode(s: &Summary<Value>, g: &Summary<Value>, statistical: bool) -> Mode {
    if s.engine != g.engine {
        Mode::Statistical(format!(
            "engine {} {} against {} {}",
            s.engine.name, s.engine.version, g.engine.name, g.engine.version
        ))
    } else if s.experiment_hash != g.experiment_hash {
        Mode::Statistical(format!(
            "experiment {} against {}",
            s.experiment_hash, g.experiment_hash
        ))
    } else if s.experiment != g.experiment {
        // The hash agrees but the echoed experiments do not: one file was edited.
        Mode::Statistical("the echoed experiments differ (same experiment_hash)".into())
    } else if (s.trial_range, &s.missing_ranges) != (g.trial_range, &g.missing_ranges) {
        let r = |x: &Summary<Value>| {
            let mut t = format!("{}..{}", x.trial_range.start, x.trial_range.end);
            if !x.missing_ranges.is_empty() {
                t.push_str(" (partial)");
            }
            t
        };
        Mode::Statistical(format!("trials {} against {}", r(s), r(g)))
    } else if statistical {
        Mode::Statistical("--statistical".into())
    } else {
        Mode::Identical
    }
}

/// The `kind` of an experiment's `mechanism` echo: a 3xPPRS echoes none.
fn mechanism_kind(experiment: &Value) -> &str {
    experiment
        .get("mechanism")
        .and_then(|m| m.get("kind"))
        .and_then(Value::as_str)
        .unwrap_or(crate::pprs::KIND)
}

/// Checks `summary` against `golden`; `statistical` forces the statistical comparison; summaries
/// of different mechanisms (kinds) are refused.
pub fn check(
    summary: &Loaded,
    golden: &Loaded,
    tol: Tolerances,
    statistical: bool,
) -> Result<Report, CheckError> {
    let (s, g) = (&summary.summary, &golden.summary);
    if s.engine.name != g.engine.name {
        return Err(CheckError::Incomparable(format!(
            "{} was written by {}, {} by {}",
            summary.name, s.engine.name, golden.name, g.engine.name
        )));
    }
    let (kind, golden_kind) = (mechanism_kind(&s.experiment), mechanism_kind(&g.experiment));
    if kind != golden_kind {
        return Err(CheckError::Incomparable(format!(
            "mechanism differs: {kind} in {}, {golden_kind} in {}: a summary is checked against \
             one of the same mechanism",
            summary.name, golden.name
        )));
    }
    let mode = mode(s, g, statistical);
    let (mut differences, mut state_differences) = (Vec::new(), 0);
    if mode == Mode::Identical {
        let all = json_differences(
            &without_timing(&golden.value),
            &without_timing(&summary.value),
            usize::MAX,
        );
        let (state, rest): (Vec<_>, Vec<_>) =
            all.into_iter().partition(|d| d.path.starts_with("state."));
        differences = rest;
        state_differences = state.len();
    }
    Ok(Report {
        summary: summary.name.clone(),
        golden: golden.name.clone(),
        mode,
        tolerances: tol,
        differences,
        state_differences,
        experiment_differences: json_differences(&g.experiment, &s.experiment, 5),
        rows: rows::compare(s, g, tol),
    })
}

#[cfg(test)]
pub(crate) mod tests;
