//! The report's Markdown, Table B1 sections: per-mode tables and notes, why the iteration counts
//! disagree (noise-free residuals), and the maximum offsets.

use std::fmt::Write as _;

use losloc::localization::StartFlags;
use losloc::report::reproduce::b1::quantile;
use losloc::report::reproduce::{paper, B1Mode, CaseStats, NoiseFree, Reproduction};

use super::markdown::{f6, f6o, int, pct, pct_f, sci, Table};
use super::text::{figure, list};

fn flagged(r: &Reproduction, pick: impl Fn(&CaseStats) -> bool) -> Vec<String> {
    r.exact
        .cases
        .iter()
        .filter(|c| pick(c))
        .map(|c| c.label.clone())
        .collect()
}

pub(super) fn b1(r: &Reproduction) -> String {
    let joints = flagged(r, |c| c.flags.beyond_joint_limits);
    let sing = flagged(r, |c| c.flags.beyond_singularity);
    let mut s = String::from("## 3. Table B1: 20 cases with noise\n\n");
    let _ = write!(
        s,
        "`experiments/paper-b1.toml`: the paper's 20 (start, desired) pairs, {} seeds each, \
stopping at convergence, in both start modes: *exact* (the platform starts at IK(start)) and \
*from home* (it starts at (1 + eta) IK(start), having reached the start from home with the same \
error). Columns: the share of seeds converging at measurement k; \"seeds at paper's k\": the \
share converging at exactly the paper's count; \"max mm\" and \"max deg\": max(|x|, |y|, |z|) \
and max(|gamma|, |beta|, |alpha|) at the converging measurement, the paper's \"maximum offset\" \
columns, as the median and 95th percentile over the converged seeds (order statistics of rank \
floor(q (n - 1))); \"rank\": the share of losloc's converged seeds whose maximum offset is at most \
the paper's. Start column: **J** the start pose needs joints beyond +-30 mm ({}), **S** it lies \
beyond a direct-kinematic singularity from home ({}); the loop runs them anyway, because it never \
needs forward kinematics at the start pose.\n\n",
        int(r.exact.cases.first().map_or(0, |c| c.seeds)),
        list(&joints),
        list(&sing)
    );
    for (title, m) in [
        ("3.1 Exact start", &r.exact),
        ("3.2 Start from home", &r.home),
    ] {
        let _ = write!(s, "### {title}\n\n");
        s.push_str(&mode_table(m));
        s.push('\n');
        s.push_str(&mode_notes(m));
        s.push_str(&figure(
            &format!("b1-{}-cases.svg", m.mode.name()),
            &format!(
                "Table B1, start mode {}: share of seeds per case by convergence iteration",
                m.mode.name()
            ),
        ));
        s.push_str(&figure(
            &format!("b1-{}-summary.svg", m.mode.name()),
            &format!(
                "Table B1, start mode {}: convergence profile, iterations and residuals over all seeds",
                m.mode.name()
            ),
        ));
    }
    s
}

fn mode_notes(m: &B1Mode) -> String {
    let mut s = String::new();
    let differ: Vec<String> = m
        .cases
        .iter()
        .filter(|c| c.modal() != Some(c.paper.iterations as usize))
        .map(|c| {
            let k = c.modal().map_or("none".into(), |k| k.to_string());
            format!("{} (losloc {k}, paper {})", c.label, c.paper.iterations)
        })
        .collect();
    let earliest = m
        .cases
        .iter()
        .filter_map(|c| c.histogram.keys().next().copied())
        .min();
    let failures = m.failures();
    let _ = write!(
        s,
        "The most common losloc count differs from the paper's in {} of 20 cases: {}. ",
        differ.len(),
        list(&differ)
    );
    if let Some(k) = earliest {
        let _ = write!(s, "No seed converges before measurement {k}. ");
    }
    if failures.is_empty() {
        s.push_str("Every seed of every case converges. ");
    } else {
        let f: Vec<String> = failures
            .iter()
            .map(|(k, v)| format!("{k}: {}", int(*v)))
            .collect();
        let _ = write!(s, "Seeds that do not converge: {}. ", list(&f));
    }
    let chance = m.chance_all_match();
    let never: Vec<String> = m
        .cases
        .iter()
        .filter(|c| c.at_paper_count() == 0)
        .map(|c| c.label.clone())
        .collect();
    if never.is_empty() {
        let _ = write!(
            s,
            "With one seed per case, as the paper ran it, losloc would print the paper's column \
of counts with probability {} (the product of the per-case shares).\n\n",
            sci(chance)
        );
    } else {
        let _ =
            write!(
            s,
            "With one seed per case, as the paper ran it, losloc would never print the paper's \
column of counts: {} {} at the paper's count in {} seeds.\n\n",
            list(&never),
            if never.len() == 1 { "never converges" } else { "never converge" },
            int(m.cases.first().map_or(0, |c| c.seeds))
        );
    }
    s
}

pub(super) fn why(r: &Reproduction) -> String {
    let mut s = String::from("### 3.3 Why the iteration counts disagree\n\n");
    s.push_str(
        "Without noise the offsets shrink by about -eta per measurement, so the offset at \
measurement 3, after two corrections, is about eta^3 = 8e-6 times the first move ([docs/model.md](model.md#what-the-papers-tables-become)); \
from home, move 1 ends at (1 + eta) IK(desired), so the first offset is about eta times the \
desired pose's displacement from home, and the same factors follow. Whether a case can converge at 3 is decided by that noise-free residual; noise of the order of \
the tolerance then moves the cases near the threshold either way. The table gives, per case, the \
noise-free convergence measurement and the noise-free maximum offsets at measurement 3 over \
their tolerances (above 1: not converged at 3 without noise); a case's \"noise-free ratio\" below \
is the larger of its two numbers:\n\n",
    );
    s.push_str(&render_noise_free(&r.exact, &r.home));
    s.push('\n');
    for (name, m) in [("exact start", &r.exact), ("start from home", &r.home)] {
        s.push_str(&threshold_notes(name, m));
    }
    s.push_str(
        "Nothing is adjusted to close the gap: the conventions are fixed by Table 1, which losloc \
reproduces to the printed precision, and eta, sigma and the tolerances are the values the paper \
states for Table B1 (its heading). The disagreement is reported, not fitted.\n\n",
    );
    s
}

fn threshold_notes(name: &str, m: &B1Mode) -> String {
    let above: Vec<&CaseStats> = m
        .cases
        .iter()
        .filter(|c| c.noise_free_ratio() > 1.0)
        .collect();
    let labels: Vec<String> = above.iter().map(|c| c.label.clone()).collect();
    let share4 = |c: &CaseStats| c.buckets()[1] as f64 / c.seeds.max(1) as f64;
    let lo = above
        .iter()
        .map(|c| share4(c))
        .fold(f64::INFINITY, f64::min);
    let hi = above.iter().map(|c| share4(c)).fold(0.0f64, f64::max);
    let mut s = format!(
        "*{name}*: the noise-free offset at measurement 3 exceeds the tolerance in {} cases ({})",
        above.len(),
        list(&labels)
    );
    if !above.is_empty() {
        let _ = write!(
            s,
            "; they converge at 4 for {:.1}% to {:.1}% of seeds",
            100.0 * lo,
            100.0 * hi
        );
    }
    s.push_str(". ");
    let fours: Vec<&CaseStats> = m.cases.iter().filter(|c| c.paper.iterations == 4).collect();
    for f in fours {
        let r4 = f.noise_free_ratio();
        let bigger: Vec<String> = m
            .cases
            .iter()
            .filter(|c| c.paper.iterations == 3 && c.noise_free_ratio() > r4)
            .map(|c| c.label.clone())
            .collect();
        if bigger.is_empty() {
            let _ = write!(
                s,
                "The paper's only 4, {}, has a noise-free ratio of {r4:.2}, the largest of all cases, \
so here the paper's ordering of the cases is the model's.",
                f.label
            );
        } else {
            let _ = write!(
                s,
                "The paper's only 4, {}, has a noise-free ratio of {r4:.2}, while {} ({}) have larger \
ones and the paper prints 3 for them: no threshold on the noise-free residual sorts the cases \
as the paper does.",
                f.label,
                bigger.len(),
                list(&bigger)
            );
        }
    }
    s.push_str("\n\n");
    s
}

pub(super) fn offsets(r: &Reproduction) -> String {
    let mut s = String::from("### 3.4 Maximum offsets at convergence\n\n");
    let range = |f: fn(&paper::B1Case) -> f64| {
        let v = paper::TABLE_B1.iter().map(f);
        let lo = v.clone().fold(f64::INFINITY, f64::min);
        (lo, v.fold(0.0f64, f64::max))
    };
    let (mm_lo, mm_hi) = range(|c| c.max_offset_mm);
    let (deg_lo, deg_hi) = range(|c| c.max_offset_deg);
    let _ = write!(
        s,
        "The paper's maximum offsets range from {} to {} mm and from {} to {} deg, within the \
tolerance like losloc's, which are bounded by it by definition.\n\n",
        f6(mm_lo),
        f6(mm_hi),
        f6(deg_lo),
        f6(deg_hi)
    );
    for (name, m) in [("Exact start", &r.exact), ("Start from home", &r.home)] {
        s.push_str(&offset_notes(name, m));
    }
    s
}

fn offset_notes(name: &str, m: &B1Mode) -> String {
    let (in_mm, in_deg) = m.paper_inside_5_95();
    let cases = m.cases.iter().filter(|c| c.paper_rank().is_some()).count();
    let beyond: Vec<&CaseStats> = m
        .cases
        .iter()
        .filter(|c| c.paper_rank().is_some_and(|(mm, _)| mm > 0.95))
        .collect();
    let labels: Vec<String> = beyond
        .iter()
        .map(|c| {
            let k = c.modal().map_or("-".into(), |k| k.to_string());
            format!("{} (losloc mostly at {k})", c.label)
        })
        .collect();
    let mut s = format!(
        "*{name}*: the paper's maximum offset lies between losloc's 5th and 95th percentile in {} \
of {} cases in mm and in {} in deg (18 of 20 are expected if the paper's values were draws from losloc's distribution); the paper's mm value \
is above losloc's 95th percentile in {}",
        in_mm,
        cases,
        in_deg,
        list(&labels)
    );
    let later = beyond
        .iter()
        .all(|c| c.modal().is_some_and(|k| k > c.paper.iterations as usize));
    if !beyond.is_empty() && later {
        s.push_str(
            ". In each of them losloc mostly needs one correction more than the paper: its residual \
is then the noise floor after that correction, smaller than the residual just under the tolerance \
that the paper prints at measurement 3",
        );
    }
    s.push_str(".\n\n");
    s
}

/// One start mode's table: per case the paper's row and losloc's distribution over the seeds,
/// then all cases pooled.
fn mode_table(m: &B1Mode) -> String {
    let mut t = Table::new(&[
        "case",
        "start",
        ">paper: k",
        ">paper: max offset (mm, deg)",
        ">k <= 3",
        ">k = 4",
        ">k >= 5",
        ">not conv.",
        ">seeds at paper's k",
        ">max mm: median / p95",
        ">max deg: median / p95",
        ">paper's value: rank (mm, deg)",
    ]);
    let median_p95 = |v: &[f64]| format!("{} / {}", f6o(quantile(v, 0.5)), f6o(quantile(v, 0.95)));
    for c in &m.cases {
        let [a, b, d, e] = c.buckets();
        let rank = c
            .paper_rank()
            .map_or("-".into(), |(m, g)| format!("{}, {}", pct_f(m), pct_f(g)));
        t.row(vec![
            c.label.clone(),
            flags(&c.flags),
            c.paper.iterations.to_string(),
            format!(
                "{}, {}",
                f6(c.paper.max_offset_mm),
                f6(c.paper.max_offset_deg)
            ),
            pct(a, c.seeds),
            pct(b, c.seeds),
            pct(d, c.seeds),
            pct(e, c.seeds),
            pct(c.at_paper_count(), c.seeds),
            median_p95(&c.max_mm),
            median_p95(&c.max_deg),
            rank,
        ]);
    }
    let n = m.seeds();
    let [a, b, d, e] = m.buckets();
    let at_paper: u64 = m.cases.iter().map(|c| c.at_paper_count()).sum();
    let (all_mm, all_deg) = m.pooled_max_offsets();
    t.row(vec![
        format!("all ({} seeds)", int(n)),
        String::new(),
        String::new(),
        String::new(),
        pct(a, n),
        pct(b, n),
        pct(d, n),
        pct(e, n),
        pct(at_paper, n),
        median_p95(&all_mm),
        median_p95(&all_deg),
        String::new(),
    ]);
    t.render()
}

/// `J` beyond the joint limits, `S` beyond a singularity from home, `-` neither.
fn flags(f: &StartFlags) -> String {
    let mut s = String::new();
    if f.beyond_joint_limits {
        s.push('J');
    }
    if f.beyond_singularity {
        s.push('S');
    }
    if s.is_empty() {
        s.push('-');
    }
    s
}

/// The noise-free table of both modes side by side.
fn render_noise_free(exact: &B1Mode, home: &B1Mode) -> String {
    let mut t = Table::new(&[
        "case",
        "start",
        ">paper: k",
        ">exact: noise-free k",
        ">exact: k = 3 max offset / tolerance (mm, deg)",
        ">from home: noise-free k",
        ">from home: k = 3 max offset / tolerance (mm, deg)",
    ]);
    let k = |n: &NoiseFree| n.converged_at.map_or("> 4".into(), |k| k.to_string());
    let r = |n: &NoiseFree| {
        n.k3_over_tolerance
            .map_or("-".into(), |(m, d)| format!("{m:.2}, {d:.2}"))
    };
    for (a, b) in exact.cases.iter().zip(&home.cases) {
        t.row(vec![
            a.label.clone(),
            flags(&a.flags),
            a.paper.iterations.to_string(),
            k(&a.noise_free),
            r(&a.noise_free),
            k(&b.noise_free),
            r(&b.noise_free),
        ]);
    }
    t.render()
}
