//! The statistical comparisons of [`super::check`], one [`Row`] each (see the module docs for
//! the tests and their limits).

use std::collections::BTreeMap;

use serde_json::Value;

use super::Tolerances;
use crate::estimation::Method;
use crate::stats::{Histogram, Moments};
use crate::summary::sensing::EstimatorStats;
use crate::summary::{OffsetStats, SensingStats, Summary, AXES};

/// What a row compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// A rate: two-proportion z-test.
    Rate,
    /// A mean: within `sigmas` standard errors.
    Mean,
    /// A quantile: within the sketch error and the rank allowance.
    Quantile,
}

/// One statistic of the golden summary and of the summary checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// Its path in the summary, e.g. `final_offset.x_mm.mean`.
    pub statistic: String,
    /// What kind of test.
    pub kind: Kind,
    /// The golden value.
    pub golden: f64,
    /// The value checked.
    pub summary: f64,
    /// The largest `|summary - golden|` that passes.
    pub allowed: f64,
    /// `|summary - golden| <= allowed`.
    pub passed: bool,
}

impl Row {
    fn new(statistic: String, kind: Kind, golden: f64, summary: f64, allowed: f64) -> Row {
        let passed = (summary - golden).abs() <= allowed;
        Row {
            statistic,
            kind,
            golden,
            summary,
            allowed,
            passed,
        }
    }

    /// `summary - golden`.
    pub fn diff(&self) -> f64 {
        self.summary - self.golden
    }

    /// `|diff| / allowed`: above 1 fails.
    pub fn ratio(&self) -> f64 {
        let d = self.diff().abs();
        if d == 0.0 {
            0.0
        } else if self.allowed > 0.0 {
            d / self.allowed
        } else {
            f64::INFINITY
        }
    }
}

/// Two-proportion z-test of `x_g / n_g` against `x_s / n_s` (pooled variance).
pub fn rate(statistic: String, (xg, ng): (u64, u64), (xs, ns): (u64, u64), z: f64) -> Row {
    let (ng_f, ns_f) = (ng as f64, ns as f64);
    let p = (xg + xs) as f64 / (ng_f + ns_f);
    let se = (p * (1.0 - p) * (1.0 / ng_f + 1.0 / ns_f)).max(0.0).sqrt();
    Row::new(
        statistic,
        Kind::Rate,
        xg as f64 / ng_f,
        xs as f64 / ns_f,
        z * se,
    )
}

/// Means within `sigmas` standard errors, from both standard deviations and counts.
pub fn mean(statistic: String, g: (f64, f64, u64), s: (f64, f64, u64), sigmas: f64) -> Row {
    let var = |(_, sd, n): (f64, f64, u64)| sd * sd / n as f64;
    let se = (var(g) + var(s)).sqrt();
    Row::new(statistic, Kind::Mean, g.0, s.0, sigmas * se)
}

/// `n1 n2 / (n1 + n2)`: a proportion of that many trials has the variance of the difference of
/// proportions of `n1` and `n2` trials.
fn effective_n(n1: u64, n2: u64) -> f64 {
    let (a, b) = (n1 as f64, n2 as f64);
    a * b / (a + b)
}

/// The lower end of the Wilson score interval of a proportion `p` of `n` trials at `z`; it
/// approaches `p - z sqrt(p (1 - p) / n)` for large `n p (1 - p)` and stays honest in the tails.
pub fn wilson_lower(p: f64, n: f64, z: f64) -> f64 {
    let z2 = z * z;
    let centre = p + z2 / (2.0 * n);
    let half = z * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    ((centre - half) / (1.0 + z2 / n)).clamp(0.0, 1.0)
}

/// Quantile `p >= 0.5` of two samples of `ng` (golden) and `ns` values: passes when the larger
/// of the two p-quantiles, from sample `h`, has `Q_h(p - d) <= ` the smaller one, widened by
/// `relative * max(|q_g|, |q_s|)` (see the module docs).
pub fn quantile(
    statistic: String,
    p: f64,
    (qg, ng): (&dyn Fn(f64) -> Option<f64>, u64),
    (qs, ns): (&dyn Fn(f64) -> Option<f64>, u64),
    relative: f64,
    z: f64,
) -> Option<Row> {
    let (g, s) = (qg(p)?, qs(p)?);
    let (hi, q_hi) = if s >= g { (s, qs) } else { (g, qg) };
    let band = hi - q_hi(wilson_lower(p, effective_n(ng, ns), z))?;
    let allowed = band.max(0.0) + relative * g.abs().max(s.abs());
    Some(Row::new(statistic, Kind::Quantile, g, s, allowed))
}

const QUANTILES: [(f64, &str); 4] = [(0.5, "p50"), (0.9, "p90"), (0.95, "p95"), (0.99, "p99")];

fn counts(m: &BTreeMap<String, u64>, other: &BTreeMap<String, u64>) -> Vec<String> {
    let mut keys: Vec<String> = m.keys().chain(other.keys()).cloned().collect();
    keys.sort();
    keys.dedup();
    keys
}

fn rates(s: &Summary<Value>, g: &Summary<Value>, z: f64, out: &mut Vec<Row>) {
    let (ns, ng) = (s.trials, g.trials);
    let of = |x: u64, y: u64| ((y, ng), (x, ns));
    let (cs, cg) = (s.iterations.converged, g.iterations.converged);
    let (a, b) = of(cs, cg);
    out.push(rate("iterations.convergence_rate".into(), a, b, z));
    for (group, ms, mg) in [
        ("outcomes", &s.outcomes, &g.outcomes),
        ("outcome_details", &s.outcome_details, &g.outcome_details),
    ] {
        for k in counts(ms, mg) {
            let get = |m: &BTreeMap<String, u64>| m.get(&k).copied().unwrap_or(0);
            let (a, b) = of(get(ms), get(mg));
            out.push(rate(format!("{group}.{k}"), a, b, z));
        }
    }
    let (fs, fg) = (s.start_flags, g.start_flags);
    for (name, xs, xg) in [
        (
            "beyond_joint_limits",
            fs.beyond_joint_limits,
            fg.beyond_joint_limits,
        ),
        (
            "beyond_singularity",
            fs.beyond_singularity,
            fg.beyond_singularity,
        ),
    ] {
        let (a, b) = of(xs, xg);
        out.push(rate(format!("start_flags.{name}"), a, b, z));
    }
    if let (Some(_), Some(_)) = (s.sampler.acceptance_rate, g.sampler.acceptance_rate) {
        let draws = |x: &Summary<Value>| {
            let accepted = 2 * x.trials;
            (
                accepted,
                accepted + x.sampler.start_rejections + x.sampler.desired_rejections,
            )
        };
        out.push(rate(
            "sampler.acceptance_rate".into(),
            draws(g),
            draws(s),
            z,
        ));
    }
}

fn moments_rows(
    name: &str,
    s: &Moments,
    g: &Moments,
    tol: Tolerances,
    rel: f64,
    out: &mut Vec<Row>,
) {
    if s.count() < 2 || g.count() < 2 {
        return;
    }
    let stat = |m: &Moments| Some((m.mean()?, m.std_dev()?, m.count()));
    if let (Some(ms), Some(mg)) = (stat(s), stat(g)) {
        out.push(mean(format!("{name}.mean"), mg, ms, tol.sigmas));
    }
    let (qs, qg) = (|p| s.quantile(p), |p| g.quantile(p));
    quantile_rows(name, (&qg, g.count()), (&qs, s.count()), rel, tol.z, out);
}

/// The rows of the [`QUANTILES`] of statistic `name`: `(golden quantile, count)` against
/// `(summary quantile, count)`.
fn quantile_rows(
    name: &str,
    golden: (&dyn Fn(f64) -> Option<f64>, u64),
    summary: (&dyn Fn(f64) -> Option<f64>, u64),
    rel: f64,
    z: f64,
    out: &mut Vec<Row>,
) {
    for (p, label) in QUANTILES {
        out.extend(quantile(
            format!("{name}.{label}"),
            p,
            golden,
            summary,
            rel,
            z,
        ));
    }
}

fn offset_rows(
    group: &str,
    s: &OffsetStats,
    g: &OffsetStats,
    tol: Tolerances,
    rel: f64,
    out: &mut Vec<Row>,
) {
    for (i, axis) in AXES.iter().enumerate() {
        moments_rows(
            &format!("{group}.{axis}"),
            &s.axes[i],
            &g.axes[i],
            tol,
            rel,
            out,
        );
    }
    let t = format!("{group}.translation_norm_mm");
    moments_rows(
        &t,
        &s.translation_norm_mm,
        &g.translation_norm_mm,
        tol,
        rel,
        out,
    );
    let r = format!("{group}.rotation_norm_deg");
    moments_rows(
        &r,
        &s.rotation_norm_deg,
        &g.rotation_norm_deg,
        tol,
        rel,
        out,
    );
}

/// Mean, sample standard deviation and count of a histogram (count >= 2).
fn histogram_stats(h: &Histogram) -> Option<(f64, f64, u64)> {
    let n = h.count();
    let m = h.mean()?;
    if n < 2 {
        return None;
    }
    let ss: f64 = h
        .iter()
        .map(|(v, c)| c as f64 * (f64::from(v) - m).powi(2))
        .sum();
    Some((m, (ss / (n - 1) as f64).sqrt(), n))
}

fn iteration_rows(s: &Histogram, g: &Histogram, tol: Tolerances, rel: f64, out: &mut Vec<Row>) {
    let (Some(ms), Some(mg)) = (histogram_stats(s), histogram_stats(g)) else {
        return;
    };
    out.push(mean("iterations.mean".into(), mg, ms, tol.sigmas));
    let qs = |p| s.quantile(p).map(f64::from);
    let qg = |p| g.quantile(p).map(f64::from);
    quantile_rows(
        "iterations",
        (&qg, g.count()),
        (&qs, s.count()),
        rel,
        tol.z,
        out,
    );
}

/// Every statistical comparison of `s` against the golden `g`.
pub(super) fn compare(s: &Summary<Value>, g: &Summary<Value>, tol: Tolerances) -> Vec<Row> {
    let alpha = s
        .quantile_relative_accuracy
        .max(g.quantile_relative_accuracy);
    let rel = 2.0 * alpha + tol.quantile_rtol;
    let mut out = Vec::new();
    rates(s, g, tol.z, &mut out);
    iteration_rows(
        &s.state.converged_at,
        &g.state.converged_at,
        tol,
        rel,
        &mut out,
    );
    let (ss, gs) = (&s.state, &g.state);
    offset_rows(
        "final_offset",
        &ss.final_offset,
        &gs.final_offset,
        tol,
        rel,
        &mut out,
    );
    offset_rows(
        "first_offset",
        &ss.first_offset,
        &gs.first_offset,
        tol,
        rel,
        &mut out,
    );
    if let (Some(a), Some(b)) = (&ss.sensing, &gs.sensing) {
        sensing_rows(a, b, tol, rel, &mut out);
    }
    out
}

/// The sensing block: the bound at each measurement, whether the tolerance is within its reach,
/// and per estimator its failure and mirror-pick rates and its errors.
fn sensing_rows(s: &SensingStats, g: &SensingStats, tol: Tolerances, rel: f64, out: &mut Vec<Row>) {
    // Only what both summaries computed: the bound per measurement, the compared estimators.
    if s.measurements > 0 && g.measurements > 0 {
        offset_rows("sensing.crlb_std", &s.crlb_std, &g.crlb_std, tol, rel, out);
    }
    // Rates only where both summaries have a denominator.
    let mut push_rate = |name: String, golden: (u64, u64), summary: (u64, u64)| {
        if golden.1 > 0 && summary.1 > 0 {
            out.push(rate(name, golden, summary, tol.z));
        }
    };
    push_rate(
        "sensing.tolerance.bound_above_tolerance_any".into(),
        (g.bound_above_tolerance_any, g.trials),
        (s.bound_above_tolerance_any, s.trials),
    );
    let ok = |e: &EstimatorStats| e.evaluated - e.failed;
    for (m, (es, eg)) in Method::ALL
        .iter()
        .zip(s.estimators.iter().zip(&g.estimators))
    {
        let name = m.name();
        push_rate(
            format!("sensing.estimators.{name}.failure_rate"),
            (eg.failed, eg.evaluated),
            (es.failed, es.evaluated),
        );
        push_rate(
            format!("sensing.estimators.{name}.mirror_pick_rate"),
            (eg.mirror_picks, ok(eg)),
            (es.mirror_picks, ok(es)),
        );
    }
    for (m, (es, eg)) in Method::ALL
        .iter()
        .zip(s.estimators.iter().zip(&g.estimators))
    {
        if es.evaluated == 0 || eg.evaluated == 0 {
            continue;
        }
        let name = m.name();
        offset_rows(
            &format!("sensing.estimators.{name}.error"),
            &es.error,
            &eg.error,
            tol,
            rel,
            out,
        );
    }
}
