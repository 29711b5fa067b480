//! The readable table of a [`Report`].

use std::fmt::Write;

use super::{Kind, Mode, Report, Row};

/// Passing rows listed (those that moved most), besides every failing one.
const TOP: usize = 10;

/// A number in a fixed width: plain decimals for moderate magnitudes, else scientific.
fn num(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a) {
        format!("{v:.6}")
    } else {
        format!("{v:.4e}")
    }
}

/// The width of a column headed `header` over `cells`: the longest of them all.
fn width<'a>(header: &str, cells: impl Iterator<Item = &'a str>) -> usize {
    cells.map(str::len).fold(header.len(), usize::max)
}

fn table(rows: &[&Row], out: &mut String) {
    let width = width("statistic", rows.iter().map(|r| r.statistic.as_str()));
    let _ = writeln!(
        out,
        "  {:width$}  {:>12}  {:>12}  {:>12}  {:>12}  {:>10}  result",
        "statistic", "golden", "summary", "diff", "limit", "diff/limit"
    );
    for r in rows {
        let ratio = r.ratio();
        let ratio = if ratio.is_finite() {
            format!("{ratio:.2}")
        } else {
            "inf".into()
        };
        let _ = writeln!(
            out,
            "  {:width$}  {:>12}  {:>12}  {:>12}  {:>12}  {:>10}  {}",
            r.statistic,
            num(r.golden),
            num(r.summary),
            num(r.diff()),
            num(r.allowed),
            ratio,
            if r.passed { "ok" } else { "FAIL" }
        );
    }
}

fn identical(report: &Report, out: &mut String) {
    let n = report.differences.len() + report.state_differences;
    if n == 0 {
        out.push_str("identical: every field but timing matches\n");
        return;
    }
    let _ = writeln!(out, "FAIL: {n} fields differ (golden -> summary)");
    let width = width("field", report.differences.iter().map(|d| d.path.as_str()));
    let _ = writeln!(
        out,
        "  {:width$}  {:>40}  {:>40}",
        "field", "golden", "summary"
    );
    for d in report.differences.iter().take(30) {
        let _ = writeln!(out, "  {:width$}  {:>40}  {:>40}", d.path, d.left, d.right);
    }
    if report.differences.len() > 30 {
        let _ = writeln!(out, "  ... and {} more", report.differences.len() - 30);
    }
    if report.state_differences > 0 {
        let _ = writeln!(
            out,
            "  and {} under state (the exact accumulators)",
            report.state_differences
        );
    }
}

fn kind_counts(rows: &[Row]) -> String {
    let count = |k: Kind| rows.iter().filter(|r| r.kind == k).count();
    format!(
        "{} rates, {} means, {} quantiles",
        count(Kind::Rate),
        count(Kind::Mean),
        count(Kind::Quantile)
    )
}

/// The report as text.
pub(super) fn report(r: &Report, all: bool) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "check {} against golden {}", r.summary, r.golden);
    for d in &r.experiment_differences {
        let _ = writeln!(out, "  experiment differs: {d}");
    }
    let t = r.tolerances;
    let failed = r.rows.iter().filter(|x| !x.passed).count();
    match &r.mode {
        Mode::Identical => {
            out.push_str("mode: identical (same engine and experiment)\n");
            identical(r, &mut out);
            out.push_str("statistically (for information):\n");
        }
        Mode::Statistical(why) => {
            let _ = writeln!(out, "mode: statistical ({why})");
        }
    }
    let _ = writeln!(
        out,
        "  {} statistics ({}), z = {}, sigmas = {}, quantile rtol = {}: {}",
        r.rows.len(),
        kind_counts(&r.rows),
        t.z,
        t.sigmas,
        t.quantile_rtol,
        if failed == 0 {
            "all within their limits".to_string()
        } else {
            format!("{failed} outside their limits")
        }
    );
    let mut shown: Vec<&Row> = r.rows.iter().collect();
    shown.sort_by(|a, b| b.ratio().total_cmp(&a.ratio()));
    if !all {
        let mut passing = 0;
        shown.retain(|x| {
            passing += usize::from(x.passed);
            !x.passed || (passing <= TOP && x.ratio() > 0.0)
        });
    }
    if !shown.is_empty() {
        table(&shown, &mut out);
    }
    let hidden = r.rows.len() - shown.len();
    if hidden > 0 {
        let _ = writeln!(out, "  {hidden} more, which moved less (--all lists them)");
    }
    let _ = writeln!(
        out,
        "{}",
        if r.passed() {
            "check: ok"
        } else {
            "check: REGRESSION"
        }
    );
    out
}
