//! `losloc run` and the batch runner: byte-identical summaries at any thread count, summary
//! invariants, every shipped experiment (scaled down), the Table 1 noise distribution, the trial
//! CSV (order, consistency with the summary, the library and `losloc trial` replays), common
//! random numbers, overrides, output-file safety, and exact sharding at the library level.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::{
    dir_entries, losloc, losloc_ok, losloc_output, parse_json, repo_path, same_six, six_numbers,
};
use losloc::experiment::runner::{self, RunError, RunOptions, TrialContext, CSV_HEADER};
use losloc::experiment::{ExperimentSpec, PoseSource};
use losloc::summary::{Accumulator, Summary, TrialRange, SCHEMA_VERSION};
use serde_json::Value;

/// `losloc run ARGS -q -o DIR/NAME`, returning the summary file's text.
fn run_to_file(dir: &Path, name: &str, args: &[&str]) -> String {
    let out = dir.join(name);
    let mut all = vec!["run", "-q", "-o", out.to_str().unwrap()];
    all.extend(args);
    let printed = losloc_ok(&all);
    assert!(printed.is_empty(), "with -o nothing is printed: {printed}");
    std::fs::read_to_string(&out).unwrap()
}

/// The summary text before its `"timing"` key.
fn before_timing(text: &str) -> &str {
    let at = text
        .find("\"timing\"")
        .unwrap_or_else(|| panic!("no timing key in:\n{text}"));
    &text[..at]
}

/// The summary without its `timing` key.
fn without_timing(text: &str) -> Value {
    let mut v = parse_json(text);
    assert!(
        v.as_object_mut().unwrap().remove("timing").is_some(),
        "no timing key"
    );
    v
}

fn as_u64(v: &Value, what: &str) -> u64 {
    v.as_u64()
        .unwrap_or_else(|| panic!("{what} is not an integer: {v}"))
}

/// Checks what every summary promises; returns the outcome counts.
fn check_summary(v: &Value, trials: u64) -> BTreeMap<String, u64> {
    check_summary_with(v, trials, true)
}

/// [`check_summary`]; `has_state`: false for sweep points, which leave out the mergeable state.
fn check_summary_with(v: &Value, trials: u64, has_state: bool) -> BTreeMap<String, u64> {
    assert_eq!(
        as_u64(&v["schema_version"], "schema_version"),
        u64::from(SCHEMA_VERSION)
    );
    assert_eq!(v["engine"]["name"], "losloc");
    assert!(
        v["engine"]["version"]
            .as_str()
            .is_some_and(|s| !s.is_empty()),
        "engine.version: {}",
        v["engine"]["version"]
    );
    assert_eq!(as_u64(&v["trials"], "trials"), trials);
    assert_eq!(as_u64(&v["trial_range"]["start"], "trial_range.start"), 0);
    assert_eq!(as_u64(&v["trial_range"]["end"], "trial_range.end"), trials);
    assert_eq!(
        as_u64(&v["experiment"]["trials"], "experiment.trials"),
        trials
    );
    // The fully resolved experiment: defaults filled in.
    let exp = &v["experiment"];
    assert!(exp["actuation"]["sigma_um"].is_number(), "{exp}");
    assert!(exp["actuation"]["eta"].is_number(), "{exp}");
    // Each kind's own keys, after its kind (schema 3 echoes every kind's).
    match exp["mechanism"]["kind"].as_str() {
        Some("3xPPRS") => assert!(exp["mechanism"]["link_mm"].is_number(), "{exp}"),
        Some("6-UPS") => assert!(exp["mechanism"]["home_height_mm"].is_number(), "{exp}"),
        other => panic!("mechanism kind {other:?}: {exp}"),
    }
    assert!(exp["loop"]["tolerance_mm"].is_number(), "{exp}");
    assert!(exp["poses"]["source"].is_string(), "{exp}");
    assert!(exp["seed"].is_u64(), "{exp}");

    let outcomes: BTreeMap<String, u64> = v["outcomes"]
        .as_object()
        .expect("outcomes is an object")
        .iter()
        .map(|(k, c)| (k.clone(), as_u64(c, k)))
        .collect();
    assert!(outcomes.contains_key("converged"), "{outcomes:?}");
    assert_eq!(outcomes.values().sum::<u64>(), trials, "{outcomes:?}");
    let it = &v["iterations"];
    let hist: u64 = it["histogram"]
        .as_object()
        .expect("iterations.histogram is an object")
        .iter()
        .map(|(k, c)| {
            assert!(k.parse::<u32>().is_ok_and(|n| n >= 1), "histogram key {k}");
            as_u64(c, k)
        })
        .sum();
    let converged = as_u64(&it["converged"], "iterations.converged");
    assert_eq!(hist, converged);
    assert_eq!(converged, outcomes["converged"]);
    let state_trials = if has_state { trials } else { 0 };
    assert_eq!(as_u64(&v["state"]["trials"], "state.trials"), state_trials);
    outcomes
}

/// One parsed row of the trial CSV.
#[derive(Debug, Clone, PartialEq)]
struct Row {
    index: u64,
    start: [f64; 6],
    desired: [f64; 6],
    outcome: String,
    converged_at: Option<u64>,
    measurements: u64,
    last_offset: Option<[f64; 6]>,
    first_offset: Option<[f64; 6]>,
    true_offset: Option<[f64; 6]>,
}

fn six(fields: &[&str]) -> [f64; 6] {
    let mut out = [0.0; 6];
    for (o, f) in out.iter_mut().zip(fields) {
        *o = f.parse().unwrap_or_else(|_| panic!("not a number: {f:?}"));
    }
    out
}

/// Parses a trial CSV: checks the header and the column count of every row.
fn parse_csv(text: &str) -> Vec<Row> {
    let mut lines = text.lines();
    let header = lines.next().expect("a header");
    assert_eq!(format!("{header}\n"), CSV_HEADER);
    let columns = header.split(',').count();
    assert_eq!(columns, 34);
    assert!(header.starts_with("index,start_x_mm,"), "{header}");
    lines
        .map(|line| {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), columns, "row {line}");
            let offset = |at: usize| {
                let cells = &f[at..at + 6];
                (!cells.iter().all(|s| s.is_empty())).then(|| six(cells))
            };
            Row {
                index: f[0].parse().expect("index"),
                start: six(&f[1..7]),
                desired: six(&f[7..13]),
                outcome: f[13].to_string(),
                converged_at: (!f[14].is_empty()).then(|| f[14].parse().expect("converged_at")),
                measurements: f[15].parse().expect("measurements"),
                last_offset: offset(16),
                first_offset: offset(22),
                true_offset: offset(28),
            }
        })
        .collect()
}

fn outcome_counts(rows: &[Row]) -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    for r in rows {
        *m.entry(r.outcome.clone()).or_insert(0) += 1;
    }
    m
}

/// Rows in index order 0..n.
fn check_order(rows: &[Row], n: u64) {
    assert_eq!(rows.len() as u64, n);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.index, i as u64, "row {i} holds trial {}", r.index);
    }
}

/// Outcome counts of a summary with the zero entries left out (as a CSV count has them).
fn nonzero(m: &BTreeMap<String, u64>) -> BTreeMap<String, u64> {
    m.iter()
        .filter(|(_, c)| **c > 0)
        .map(|(k, c)| (k.clone(), *c))
        .collect()
}

/// Writes `text` to `dir/name` and returns the path.
fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `text` with every `repeats = N` line set to `repeats = min(N, cap)`.
fn cap_repeats(text: &str, cap: u64) -> String {
    let mut changed = 0;
    let out: Vec<String> = text
        .lines()
        .map(|l| match l.trim().strip_prefix("repeats = ") {
            Some(n) => {
                let n: u64 = n
                    .split('#')
                    .next()
                    .unwrap()
                    .trim()
                    .replace('_', "")
                    .parse()
                    .unwrap();
                changed += 1;
                format!("repeats = {}", n.min(cap))
            }
            None => l.to_string(),
        })
        .collect();
    assert_eq!(changed, 1, "expected one repeats line in:\n{text}");
    out.join("\n") + "\n"
}

#[test]
fn summary_is_byte_identical_at_any_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let csv = |n: &str| d.join(n).to_str().unwrap().to_string();
    let (c1, c2, c3) = (csv("t1.csv"), csv("t2.csv"), csv("t2b.csv"));
    let one = run_to_file(
        d,
        "t1.json",
        &["--trials", "3000", "--threads", "1", "--trials-out", &c1],
    );
    let two = run_to_file(
        d,
        "t2.json",
        &["--trials", "3000", "--threads", "2", "--trials-out", &c2],
    );
    let again = run_to_file(
        d,
        "t2b.json",
        &["--trials", "3000", "--threads", "2", "--trials-out", &c3],
    );
    assert_eq!(before_timing(&one), before_timing(&two), "1 vs 2 threads");
    assert_eq!(
        before_timing(&two),
        before_timing(&again),
        "2 threads twice"
    );
    let v1 = without_timing(&one);
    assert_eq!(
        serde_json::to_string(&v1).unwrap(),
        serde_json::to_string(&without_timing(&two)).unwrap()
    );
    assert_eq!(
        serde_json::to_string(&without_timing(&two)).unwrap(),
        serde_json::to_string(&without_timing(&again)).unwrap()
    );
    // The timing block is the only difference, and it says how many threads ran.
    assert_eq!(parse_json(&one)["timing"]["threads"].as_u64(), Some(1));
    assert_eq!(parse_json(&two)["timing"]["threads"].as_u64(), Some(2));
    let outcomes = check_summary(&v1, 3000);

    // The trial CSV is identical too, in index order across chunks of 1024.
    let t1 = std::fs::read_to_string(&c1).unwrap();
    assert_eq!(t1, std::fs::read_to_string(&c2).unwrap());
    assert_eq!(t1, std::fs::read_to_string(&c3).unwrap());
    let rows = parse_csv(&t1);
    check_order(&rows, 3000);
    assert_eq!(outcome_counts(&rows), nonzero(&outcomes));
}

#[test]
fn summary_echoes_the_resolved_experiment_and_its_invariants() {
    let dir = tempfile::tempdir().unwrap();
    let path = repo_path("experiments/default.toml");
    let text = run_to_file(
        dir.path(),
        "s.json",
        &[path.to_str().unwrap(), "--trials", "300", "--threads", "1"],
    );
    let v = parse_json(&text);
    check_summary(&v, 300);
    let mut spec = ExperimentSpec::from_file(&path).unwrap();
    spec.trials = 300;
    assert_eq!(v["experiment"], serde_json::to_value(&spec).unwrap());
    assert_eq!(
        v["experiment"]["actuation"]["sigma_um"].as_f64(),
        Some(0.0333)
    );
    // The embedded default is the same experiment: same summary.
    let embedded = run_to_file(dir.path(), "e.json", &["--trials", "300", "--threads", "1"]);
    assert_eq!(before_timing(&embedded), before_timing(&text));
    // Without -o the summary goes to stdout.
    let printed = losloc_ok(&["run", "-q", "--trials", "300", "--threads", "1"]);
    assert_eq!(before_timing(&printed), before_timing(&text));
}

#[test]
fn every_shipped_experiment_runs_scaled_down() {
    let dir = tempfile::tempdir().unwrap();
    let mut files: Vec<PathBuf> = std::fs::read_dir(repo_path("experiments"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    assert!(files.len() >= 5, "shipped experiments: {files:?}");
    let (mut random, mut cases) = (0, 0);
    for file in &files {
        let name = file.file_name().unwrap().to_str().unwrap();
        let spec = ExperimentSpec::from_file(file).unwrap_or_else(|e| panic!("{name}: {e}"));
        let (path, args, trials): (PathBuf, Vec<&str>, u64) = match &spec.poses {
            PoseSource::Random(_) => {
                random += 1;
                (file.clone(), vec!["--trials", "200"], 200)
            }
            PoseSource::Cases(c) => {
                cases += 1;
                let text = std::fs::read_to_string(file).unwrap();
                let small = write(dir.path(), name, &cap_repeats(&text, 5));
                let small_spec = ExperimentSpec::from_file(&small).unwrap();
                let n = c.cases.len() as u64 * c.repeats.min(5);
                assert_eq!(small_spec.trials(), n, "{name}");
                (small, vec![], n)
            }
        };
        let mut all = vec![path.to_str().unwrap(), "--threads", "2"];
        all.extend(args);
        let text = run_to_file(dir.path(), &format!("{name}.json"), &all);
        let v = parse_json(&text);
        assert_eq!(
            v["experiment"]["name"].as_str(),
            Some(spec.name.as_str()),
            "{name}"
        );
        match &spec.sweep {
            // A sweep writes one summary per point of the product, in order.
            Some(_) => {
                let points = v["points"].as_array().expect("a sweep summary has points");
                assert_eq!(
                    points.len(),
                    losloc::experiment::spec::sweep::points(&spec).len(),
                    "{name}"
                );
                for p in points {
                    check_summary_with(&p["summary"], trials, false);
                    assert!(!p["values"].as_object().unwrap().is_empty(), "{name}");
                }
            }
            None => {
                check_summary(&v, trials);
            }
        }
    }
    assert!(random >= 2 && cases >= 3, "random {random}, cases {cases}");
}

#[test]
fn table1_with_noise_converges_at_three_about_three_times_in_four() {
    let dir = tempfile::tempdir().unwrap();
    let path = repo_path("experiments/paper-table1-noise.toml");
    let text = run_to_file(dir.path(), "n.json", &[path.to_str().unwrap()]);
    let v = parse_json(&text);
    let outcomes = check_summary(&v, 1000);
    assert_eq!(outcomes["converged"], 1000, "{outcomes:?}");
    let hist: BTreeMap<u32, u64> = v["iterations"]["histogram"]
        .as_object()
        .unwrap()
        .iter()
        .map(|(k, c)| (k.parse().unwrap(), c.as_u64().unwrap()))
        .collect();
    let at3 = hist.get(&3).copied().unwrap_or(0) as f64 / 1000.0;
    assert!((0.70..=0.80).contains(&at3), "share at 3: {at3} ({hist:?})");
    assert!(hist.keys().all(|&k| (3..=5).contains(&k)), "{hist:?}");
    assert!(v["iterations"]["max"].as_u64().unwrap() <= 5);
}

#[test]
fn table1_systematic_only_is_one_trial_converged_at_three() {
    let dir = tempfile::tempdir().unwrap();
    let path = repo_path("experiments/paper-table1.toml");
    let csv = dir.path().join("t.csv");
    let text = run_to_file(
        dir.path(),
        "t.json",
        &[
            path.to_str().unwrap(),
            "--trials-out",
            csv.to_str().unwrap(),
        ],
    );
    let v = parse_json(&text);
    let outcomes = check_summary(&v, 1);
    assert_eq!(outcomes["converged"], 1);
    assert_eq!(v["iterations"]["histogram"], serde_json::json!({"3": 1}));
    let rows = parse_csv(&std::fs::read_to_string(&csv).unwrap());
    check_order(&rows, 1);
    assert_eq!(rows[0].converged_at, Some(3));
    // run_all: all five measurements are made.
    assert_eq!(rows[0].measurements, 5);
    assert_eq!(rows[0].start, [0.0, 300.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(rows[0].desired, [9.0, 306.0, -10.0, -5.0, 7.0, -2.0]);
}

#[test]
fn trial_csv_matches_summary_library_and_replays() {
    let dir = tempfile::tempdir().unwrap();
    let exp = repo_path("experiments/default.toml");
    let csv = dir.path().join("t.csv");
    let text = run_to_file(
        dir.path(),
        "s.json",
        &[
            exp.to_str().unwrap(),
            "--trials",
            "20",
            "--threads",
            "1",
            "--trials-out",
            csv.to_str().unwrap(),
        ],
    );
    let outcomes = check_summary(&parse_json(&text), 20);
    let rows = parse_csv(&std::fs::read_to_string(&csv).unwrap());
    check_order(&rows, 20);
    assert_eq!(outcome_counts(&rows), nonzero(&outcomes));

    let spec = ExperimentSpec::from_file(&exp).unwrap();
    let ctx = TrialContext::new(&spec);
    for r in &rows {
        let p = ctx.poses(r.index).unwrap();
        assert_eq!(r.start, p.input.start.0, "trial {} start", r.index);
        assert_eq!(r.desired, p.input.desired.0, "trial {} desired", r.index);
        assert_eq!(r.converged_at.is_some(), r.outcome == "converged", "{r:?}");
    }
    for i in [0u64, 5, 17] {
        let r = &rows[i as usize];
        let v = parse_json(&losloc_ok(&[
            "trial",
            "--from-experiment",
            exp.to_str().unwrap(),
            "--index",
            &i.to_string(),
            "--json",
        ]));
        // Same digits in both files; see same_f64 for why the JSON side may be 1 ulp off.
        let (js, jd) = (
            six_numbers(&v["start_pose"], "start_pose"),
            six_numbers(&v["desired_pose"], "desired_pose"),
        );
        assert!(
            same_six(&js, &r.start),
            "trial {i}: {js:?} vs {:?}",
            r.start
        );
        assert!(
            same_six(&jd, &r.desired),
            "trial {i}: {jd:?} vs {:?}",
            r.desired
        );
        assert_eq!(v["outcome"].as_str(), Some(r.outcome.as_str()), "trial {i}");
        assert_eq!(v["converged_at"].as_u64(), r.converged_at, "trial {i}");
        let its = v["iterations"].as_array().unwrap();
        assert_eq!(its.len() as u64, r.measurements, "trial {i}");
        let last = its.last().map(|it| six_numbers(&it["offset"], "offset"));
        match (last, r.last_offset) {
            (None, None) => {}
            (Some(j), Some(c)) => assert!(same_six(&j, &c), "trial {i}: {j:?} vs {c:?}"),
            (j, c) => panic!("trial {i}: replay's last offset {j:?}, CSV's {c:?}"),
        }
        let first = its.first().map(|it| six_numbers(&it["offset"], "offset"));
        match (first, r.first_offset) {
            (None, None) => {}
            (Some(j), Some(c)) => assert!(same_six(&j, &c), "trial {i}: {j:?} vs {c:?}"),
            (j, c) => panic!("trial {i}: replay's first offset {j:?}, CSV's {c:?}"),
        }
        let true_last = its
            .last()
            .map(|it| six_numbers(&it["true_offset"], "true_offset"));
        match (true_last, r.true_offset) {
            (None, None) => {}
            (Some(j), Some(c)) => assert!(same_six(&j, &c), "trial {i}: {j:?} vs {c:?}"),
            (j, c) => panic!("trial {i}: replay's true offset {j:?}, CSV's {c:?}"),
        }
    }
}

#[test]
fn same_seed_different_eta_draws_the_same_poses() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(repo_path("experiments/default.toml")).unwrap();
    assert_eq!(
        text.matches("\neta = 0.02\n").count(),
        1,
        "default.toml changed"
    );
    let other = write(
        dir.path(),
        "eta.toml",
        &text.replace("\neta = 0.02\n", "\neta = 0.05\n"),
    );
    let base = write(dir.path(), "base.toml", &text);
    let run = |exp: &Path, tag: &str| {
        let csv = dir.path().join(format!("{tag}.csv"));
        let s = run_to_file(
            dir.path(),
            &format!("{tag}.json"),
            &[
                exp.to_str().unwrap(),
                "--trials",
                "50",
                "--threads",
                "1",
                "--trials-out",
                csv.to_str().unwrap(),
            ],
        );
        (
            parse_json(&s),
            parse_csv(&std::fs::read_to_string(csv).unwrap()),
        )
    };
    let (sa, a) = run(&base, "a");
    let (sb, b) = run(&other, "b");
    assert_eq!(sb["experiment"]["actuation"]["eta"].as_f64(), Some(0.05));
    assert_eq!(sa["experiment"]["actuation"]["eta"].as_f64(), Some(0.02));
    check_order(&a, 50);
    check_order(&b, 50);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.start, y.start, "trial {}", x.index);
        assert_eq!(x.desired, y.desired, "trial {}", x.index);
    }
    // eta took effect: the residuals differ.
    assert!(
        a.iter()
            .zip(&b)
            .any(|(x, y)| x.last_offset != y.last_offset),
        "eta 0.02 and 0.05 gave identical trials"
    );
}

#[test]
fn seed_override_changes_poses_and_is_echoed() {
    let dir = tempfile::tempdir().unwrap();
    let run = |seed: Option<&str>, tag: &str| {
        let csv = dir.path().join(format!("{tag}.csv"));
        let mut args = vec![
            "--trials",
            "10",
            "--threads",
            "1",
            "--trials-out",
            csv.to_str().unwrap(),
        ];
        if let Some(s) = seed {
            args.extend(["--seed", s]);
        }
        let s = run_to_file(dir.path(), &format!("{tag}.json"), &args);
        (
            parse_json(&s),
            parse_csv(&std::fs::read_to_string(&csv).unwrap()),
        )
    };
    let (s1, a) = run(None, "default");
    let (s1b, a1) = run(Some("1"), "one");
    let (s2, b) = run(Some("2"), "two");
    assert_eq!(s1["experiment"]["seed"].as_u64(), Some(1));
    assert_eq!(s2["experiment"]["seed"].as_u64(), Some(2));
    assert_eq!(a, a1, "--seed 1 is the default seed");
    assert_eq!(
        without_timing(&s1.to_string()),
        without_timing(&s1b.to_string())
    );
    for (x, y) in a.iter().zip(&b) {
        assert_ne!(x.start, y.start, "trial {}", x.index);
        assert_ne!(x.desired, y.desired, "trial {}", x.index);
    }
    assert_ne!(s1["experiment_hash"], s2["experiment_hash"]);
}

#[test]
fn trials_override_on_a_cases_experiment_is_an_error() {
    for file in ["experiments/paper-b1.toml", "experiments/paper-table1.toml"] {
        let dir = tempfile::tempdir().unwrap();
        let out_path = dir.path().join("s.json");
        let out = losloc_output(&[
            "run",
            "-q",
            file,
            "--trials",
            "5",
            "-o",
            out_path.to_str().unwrap(),
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file}: {stderr}");
        assert!(stderr.contains("--trials"), "{file}: {stderr}");
        assert!(
            dir_entries(dir.path()).is_empty(),
            "{file}: {:?}",
            dir_entries(dir.path())
        );
    }
}

#[test]
fn output_in_a_missing_folder_fails_before_running_and_creates_nothing() {
    let (dir, specs) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    // An experiment whose first trial fails at once, loudly: no pose within 0.001 mm of the
    // joints' home positions, one draw allowed. A run that reached any trial would stop with
    // "trial 0: no admissible start pose" instead of the output error.
    let never = specs.path().join("never.toml");
    std::fs::write(
        &never,
        "name = \"never\"\nseed = 1\ntrials = 1000000000\n\
         [poses]\njoint_margin_mm = 29.999\nmax_draws = 1\n",
    )
    .unwrap();
    let run = |o: &std::path::Path, t: &std::path::Path| {
        losloc()
            .args([
                "run",
                never.to_str().unwrap(),
                "-q",
                "-o",
                o.to_str().unwrap(),
                "--trials-out",
                t.to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    let trial_error = "trial 0: no admissible start pose";
    // With writable outputs the first trial runs and fails.
    let out = run(&dir.path().join("ok.json"), &dir.path().join("ok.csv"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains(trial_error), "{stderr}");
    assert!(
        dir_entries(dir.path()).is_empty(),
        "{:?}",
        dir_entries(dir.path())
    );
    let missing = dir.path().join("no-such-dir");
    let bad = missing.join("s.json");
    let good_csv = dir.path().join("t.csv");
    let good_json = dir.path().join("s.json");
    let bad_csv = missing.join("t.csv");
    for (o, t, flag) in [
        (&bad, &good_csv, "-o"),
        (&good_json, &bad_csv, "--trials-out"),
    ] {
        let out = run(o, t);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{flag}: {stderr}");
        assert!(stderr.contains(flag), "{flag}: {stderr}");
        assert!(stderr.contains("no-such-dir"), "{flag}: {stderr}");
        assert!(
            !stderr.contains(trial_error),
            "{flag}: a trial ran: {stderr}"
        );
        assert!(!missing.exists(), "{flag}: created the folder");
        assert!(
            dir_entries(dir.path()).is_empty(),
            "{flag}: left {:?}",
            dir_entries(dir.path())
        );
    }
}

#[test]
fn successful_run_leaves_only_its_outputs() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("t.csv");
    run_to_file(
        dir.path(),
        "s.json",
        &[
            "--trials",
            "50",
            "--threads",
            "2",
            "--trials-out",
            csv.to_str().unwrap(),
        ],
    );
    let entries = dir_entries(dir.path());
    assert_eq!(entries, vec!["s.json".to_string(), "t.csv".to_string()]);
    assert!(!entries
        .iter()
        .any(|e| e.starts_with(".losloc-") || e.ends_with(".tmp")));
    // Running again replaces the outputs in place.
    run_to_file(
        dir.path(),
        "s.json",
        &[
            "--trials",
            "60",
            "--threads",
            "2",
            "--trials-out",
            csv.to_str().unwrap(),
        ],
    );
    assert_eq!(dir_entries(dir.path()), entries);
    let rows = parse_csv(&std::fs::read_to_string(&csv).unwrap());
    check_order(&rows, 60);
}

fn run_range(spec: &ExperimentSpec, start: u64, end: u64, threads: usize) -> Accumulator {
    runner::run(
        spec,
        TrialRange { start, end },
        RunOptions {
            threads,
            progress: None,
            rows: None,
            cancel: None,
        },
    )
    .unwrap_or_else(|e| panic!("{start}..{end}: {e}"))
}

fn merged(parts: &[&Accumulator]) -> Accumulator {
    let mut acc = Accumulator::default();
    for p in parts {
        acc.merge(p);
    }
    acc
}

#[test]
fn runner_shards_merge_exactly() {
    let spec = ExperimentSpec::default_experiment();
    let whole = run_range(&spec, 0, 2500, 2);
    assert_eq!(whole.trials, 2500);
    let want = serde_json::to_string(&whole).unwrap();
    let a = run_range(&spec, 0, 1024, 1);
    let b = run_range(&spec, 1024, 2048, 2);
    let c = run_range(&spec, 2048, 2500, 1);
    assert_eq!(serde_json::to_string(&merged(&[&a, &b, &c])).unwrap(), want);
    assert_eq!(serde_json::to_string(&merged(&[&c, &b, &a])).unwrap(), want);
    // Shards that do not line up with the chunks merge exactly too.
    let d = run_range(&spec, 0, 700, 1);
    let e = run_range(&spec, 700, 2500, 2);
    assert_eq!(serde_json::to_string(&merged(&[&e, &d])).unwrap(), want);
    // So do the summaries derived from them.
    let range = TrialRange {
        start: 0,
        end: 2500,
    };
    let s1 = Summary::build(spec.clone(), range, whole, true)
        .unwrap()
        .to_json()
        .unwrap();
    let s2 = Summary::build(spec.clone(), range, merged(&[&b, &a, &c]), true)
        .unwrap()
        .to_json()
        .unwrap();
    assert_eq!(s1, s2);
    // Different trials give a different accumulator (the comparison can fail).
    assert_ne!(serde_json::to_string(&merged(&[&a, &b])).unwrap(), want);
}

#[test]
fn runner_rejects_a_range_outside_the_experiment() {
    let spec = ExperimentSpec::from_file(&repo_path("experiments/paper-table1.toml")).unwrap();
    let err = runner::run(
        &spec,
        TrialRange { start: 0, end: 2 },
        RunOptions {
            threads: 1,
            progress: None,
            rows: None,
            cancel: None,
        },
    )
    .expect_err("range 0..2 of a 1-trial experiment");
    assert!(matches!(err, RunError::Range { trials: 1, .. }), "{err}");
}

#[test]
fn summary_state_reads_back_as_the_runners_accumulator() {
    let dir = tempfile::tempdir().unwrap();
    let text = run_to_file(
        dir.path(),
        "s.json",
        &["--trials", "1500", "--threads", "2"],
    );
    let v = parse_json(&text);
    let state: Accumulator =
        serde_json::from_str(&serde_json::to_string(&v["state"]).unwrap()).expect("state parses");
    let mut spec = ExperimentSpec::default_experiment();
    spec.trials = 1500;
    let lib = run_range(&spec, 0, 1500, 1);
    assert_eq!(state, lib);
    assert_eq!(
        serde_json::to_string(&state).unwrap(),
        serde_json::to_string(&lib).unwrap()
    );
    // Its halves, read back the same way, merge into it (what a shard merge does).
    let s0 = run_to_file(
        dir.path(),
        "a.json",
        &["--trials", "1500", "--threads", "1"],
    );
    assert_eq!(before_timing(&s0), before_timing(&text));
    let (a, b) = (
        run_range(&spec, 0, 1024, 1),
        run_range(&spec, 1024, 1500, 1),
    );
    let round = |acc: &Accumulator| -> Accumulator {
        serde_json::from_str(&serde_json::to_string(acc).unwrap()).unwrap()
    };
    assert_eq!(merged(&[&round(&b), &round(&a)]), state);
}
