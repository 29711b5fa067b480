//! `losloc run` on a terminal: the summary (JSON) goes to a file (`-o`, or by default
//! `runs/NAME.json`) and stdout gets a short report for people, at most [`MAX_LINES`] lines: the
//! headline, the convergence histogram, the final offsets' quantiles and where the JSON went. Off
//! a terminal, or with `--json`, stdout gets the JSON as before, so pipes and scripts keep working.
//!
//! With `--quiet` the JSON still goes to its file, and nothing is printed.
//!
//! The report cannot be mistaken for data: its first line starts with `losloc run:` (not JSON, not
//! CSV), and its last two lines name the file that holds the summary and say that the report is
//! not it. Its lines fit 80 columns.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

use indicatif::HumanCount;
use losloc::experiment::sweep::SweepSummary;
use losloc::experiment::ExperimentSpec;
use losloc::stats::ScalarSummary;
use losloc::summary::Summary;

use super::Failure;

/// The most lines the report has (one screen).
pub const MAX_LINES: usize = 40;

/// The folder of the default summary files, relative to the working folder.
pub const RUNS_DIR: &str = "runs";

/// The most histogram rows shown; later measurements are added up in the last row.
const MAX_BINS: usize = 15;

/// The most sweep points listed; the rest are counted.
const MAX_POINTS: usize = 30;

/// Where the summary goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Mode {
    /// The JSON on stdout or in `-o FILE`, as off a terminal.
    Json,
    /// The JSON in this file, and the short report on stdout.
    Report {
        /// The summary's file.
        file: PathBuf,
        /// Whether the file is the default one (`runs/NAME.json`), not `-o`'s.
        default: bool,
    },
}

/// How `run` writes: the short report when stdout is a terminal and neither `--json` nor `-o -`
/// asks for the JSON on stdout.
pub fn mode(output: Option<&Path>, json: bool, spec: &ExperimentSpec, file: Option<&Path>) -> Mode {
    if json || output == Some(Path::new("-")) || !std::io::stdout().is_terminal() {
        return Mode::Json;
    }
    match output {
        Some(p) => Mode::Report {
            file: p.to_path_buf(),
            default: false,
        },
        None => Mode::Report {
            file: Path::new(RUNS_DIR).join(format!("{}.json", file_stem(spec, file))),
            default: true,
        },
    }
}

/// NAME of `runs/NAME.json`: the experiment's name, else the file's stem, else `run`; every
/// character but letters, digits, `.`, `_` and `-` replaced by `_`, and no leading dot.
pub fn file_stem(spec: &ExperimentSpec, file: Option<&Path>) -> String {
    let stem = file
        .and_then(Path::file_stem)
        .map(|s| s.to_string_lossy().into_owned());
    let name = Some(spec.name.trim().to_string())
        .filter(|n| !n.is_empty())
        .or(stem)
        .unwrap_or_else(|| "run".to_string());
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let clean = clean.trim_start_matches('.').to_string();
    if clean.is_empty() {
        "run".to_string()
    } else {
        clean
    }
}

/// Makes `runs/` for the default file (before the work, so that its destination can be checked).
pub fn make_runs_dir(file: &Path) -> Result<(), Failure> {
    let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) else {
        return Ok(());
    };
    std::fs::create_dir_all(dir).map_err(|e| {
        Failure::Usage(format!(
            "{}: cannot make the folder for the summary: {e} (give -o FILE, or --json for stdout)",
            dir.display()
        ))
    })
}

/// `1.23e-4`: three significant digits, or `-`.
fn sci(v: Option<f64>) -> String {
    v.map_or("-".to_string(), |v| format!("{v:.2e}"))
}

/// `99.7%` of `part` in `whole`, or `-`.
fn share(part: u64, whole: u64) -> String {
    if whole == 0 {
        return "-".to_string();
    }
    format!("{:.1}%", 100.0 * part as f64 / whole as f64)
}

/// The last lines: where the JSON went.
fn where_it_went(lines: &mut Vec<String>, file: &Path) {
    lines.push(format!("summary (JSON): {}", file.display()));
    lines.push("(a report for people, not the summary: --json or a pipe prints the JSON)".into());
}

/// The histogram's rows (measurement, trials), at most [`MAX_BINS`]: later measurements are
/// added up into the last row, labelled `>=k`.
fn bins(histogram: &BTreeMap<u32, u64>) -> Vec<(String, u64)> {
    let mut rows: Vec<(String, u64)> = Vec::new();
    for (i, (&k, &n)) in histogram.iter().enumerate() {
        if i + 1 < MAX_BINS || histogram.len() <= MAX_BINS {
            rows.push((k.to_string(), n));
        } else if i + 1 == MAX_BINS {
            rows.push((format!(">={k}"), n));
        } else if let Some(last) = rows.last_mut() {
            last.1 += n;
        }
    }
    rows
}

/// One row of the quantiles' table.
fn quantile_row(label: &str, s: &ScalarSummary) -> String {
    format!(
        "  {label:<17}{:>10}{:>10}{:>10}{:>10}{:>10}",
        sci(s.p50),
        sci(s.p90),
        sci(s.p95),
        sci(s.p99),
        sci(s.max)
    )
}

/// The report of one experiment's summary, written to `file`.
pub fn report(summary: &Summary<ExperimentSpec>, origin: &str, file: &Path) -> String {
    let mut lines = Vec::new();
    let exp = &summary.experiment;
    let range = summary.trial_range;
    let partial = if range.start != 0 || range.end != exp.trials() {
        format!(
            " (trials {}..{} of {})",
            range.start,
            range.end,
            exp.trials()
        )
    } else {
        String::new()
    };
    lines.push(format!(
        "losloc run: {} ({origin}), {} trials{partial}, seed {}",
        exp.name,
        HumanCount(summary.trials),
        exp.seed
    ));
    let it = &summary.iterations;
    let others: Vec<String> = summary
        .outcomes
        .iter()
        .filter(|(k, &n)| k.as_str() != "converged" && n > 0)
        .map(|(k, n)| format!("{k} {}", HumanCount(*n)))
        .collect();
    lines.push(format!(
        "converged: {} of {} ({}), mean {} measurements",
        HumanCount(it.converged),
        HumanCount(summary.trials),
        share(it.converged, summary.trials),
        it.mean.map_or("-".to_string(), |m| format!("{m:.2}")),
    ));
    lines.push(format!(
        "not converged: {}",
        if others.is_empty() {
            "none".to_string()
        } else {
            others.join(", ")
        }
    ));
    let rows = bins(&it.histogram);
    if !rows.is_empty() {
        lines.push("measurement at convergence: trials".to_string());
        let most = rows.iter().map(|r| r.1).max().unwrap_or(1).max(1);
        for (k, n) in rows {
            let width = (40 * n).div_ceil(most) as usize;
            lines.push(format!(
                "  {k:>4} {:>10} {:>6}  {}",
                HumanCount(n).to_string(),
                share(n, it.converged),
                "#".repeat(width)
            ));
        }
    }
    let f = &summary.final_offset;
    lines.push(format!(
        "final offset of the {} converged trials:",
        HumanCount(f.translation_norm_mm.count)
    ));
    lines.push(format!(
        "  {:<17}{:>10}{:>10}{:>10}{:>10}{:>10}",
        "", "p50", "p90", "p95", "p99", "max"
    ));
    lines.push(quantile_row("|translation| mm", &f.translation_norm_mm));
    lines.push(quantile_row("|rotation| deg", &f.rotation_norm_deg));
    if let Some(t) = &summary.timing {
        lines.push(format!(
            "{:.2} s wall, {} trials/s, {} threads",
            t.wall_s,
            HumanCount(t.trials_per_s.round() as u64),
            t.threads
        ));
    }
    where_it_went(&mut lines, file);
    finish(lines)
}

/// The report of a sweep's summary, written to `file`: one row per point (at most
/// [`MAX_POINTS`]).
pub fn sweep_report(sweep: &SweepSummary, origin: &str, file: &Path) -> String {
    let mut lines = Vec::new();
    let keys: Vec<String> = sweep
        .points
        .first()
        .map(|p| p.values.keys().cloned().collect())
        .unwrap_or_default();
    let trials: u64 = sweep.points.iter().map(|p| p.summary.trials).sum();
    lines.push(format!(
        "losloc run: {} ({origin}), a sweep of {} points, {} trials",
        sweep.experiment.name,
        sweep.points.len(),
        HumanCount(trials)
    ));
    let widths: Vec<usize> = keys.iter().map(|k| k.len().max(8)).collect();
    let mut header: String = keys
        .iter()
        .zip(&widths)
        .map(|(k, w)| format!("  {k:>w$}"))
        .collect();
    header.push_str(&format!("{:>12}{:>12}", "converged", "mean meas."));
    lines.push(header);
    for p in sweep.points.iter().take(MAX_POINTS) {
        let mut row: String = keys
            .iter()
            .zip(&widths)
            .map(|(k, w)| {
                let v = match p.values.get(k) {
                    Some(losloc::experiment::spec::sweep::SweepValue::Number(v)) => v.to_string(),
                    Some(losloc::experiment::spec::sweep::SweepValue::Text(s)) => s.clone(),
                    None => "-".to_string(),
                };
                format!("  {v:>w$}")
            })
            .collect();
        let s = &p.summary;
        row.push_str(&format!(
            "{:>12}{:>12}",
            share(s.iterations.converged, s.trials),
            s.iterations
                .mean
                .map_or("-".to_string(), |m| format!("{m:.2}"))
        ));
        lines.push(row);
    }
    if sweep.points.len() > MAX_POINTS {
        lines.push(format!(
            "  ... and {} more points (in the summary)",
            sweep.points.len() - MAX_POINTS
        ));
    }
    if let Some(t) = &sweep.timing {
        lines.push(format!("{:.2} s wall, {} threads", t.wall_s, t.threads));
    }
    where_it_went(&mut lines, file);
    finish(lines)
}

fn finish(lines: Vec<String>) -> String {
    debug_assert!(lines.len() <= MAX_LINES, "{} lines", lines.len());
    let mut text = lines.join("\n");
    text.push('\n');
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_histogram_is_cut_into_at_most_max_bins_rows_that_add_up() {
        let h: BTreeMap<u32, u64> = (1..=40).map(|k| (k, u64::from(k))).collect();
        let rows = bins(&h);
        assert_eq!(rows.len(), MAX_BINS);
        assert_eq!(rows[MAX_BINS - 1].0, format!(">={MAX_BINS}"));
        let total: u64 = rows.iter().map(|r| r.1).sum();
        assert_eq!(total, h.values().sum::<u64>());
        let short: BTreeMap<u32, u64> = [(3, 5), (4, 7)].into();
        assert_eq!(bins(&short), vec![("3".into(), 5), ("4".into(), 7)]);
    }

    #[test]
    fn the_default_file_is_named_for_the_experiment_and_safe() {
        let mut spec = ExperimentSpec::default_experiment();
        assert_eq!(file_stem(&spec, None), "default");
        spec.name = "../a b/c".into();
        assert_eq!(file_stem(&spec, None), "_a_b_c");
        spec.name = "  ".into();
        assert_eq!(file_stem(&spec, Some(Path::new("x/my-run.toml"))), "my-run");
        assert_eq!(file_stem(&spec, None), "run");
    }

    #[test]
    fn a_sweep_of_many_points_keeps_to_one_screen() {
        let toml = "name = \"s\"\ntrials = 64\n[sweep]\neta = [0.001, 0.002, 0.003, 0.004, 0.005, \
                    0.006, 0.007, 0.008, 0.009, 0.01, 0.011, 0.012]\nsigma_um = [0.01, 0.02, 0.03, 0.04]\n";
        let spec = ExperimentSpec::from_toml_str(toml, "s.toml").expect("a sweep");
        let request = losloc::experiment::app::Request {
            threads: 1,
            ..Default::default()
        };
        let sweep = losloc::experiment::app::run_sweep(&spec, request).expect("runs");
        assert_eq!(sweep.points.len(), 48);
        let text = sweep_report(&sweep, "s.toml", Path::new("runs/s.json"));
        assert!(text.lines().count() <= MAX_LINES, "{text}");
        assert!(text.contains("and 18 more points"), "{text}");
        assert!(text.starts_with("losloc run: s (s.toml), a sweep of 48 points, 3,072 trials\n"));
        assert!(text
            .lines()
            .nth(1)
            .is_some_and(|l| l.contains("eta") && l.contains("sigma_um")));
        assert!(text.contains("\nsummary (JSON): runs/s.json\n(a report for people"));
        assert!(text.lines().all(|l| l.chars().count() <= 80), "{text}");
    }
}
