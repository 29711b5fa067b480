//! `losloc check` as CI uses it: an identical rerun passes (exit 0), a real change of the model
//! (eta 0.02 -> 0.025) is a regression (exit 1) with a table of what moved, a rerun with another
//! seed passes the statistical comparison, and bad input is exit 2. Also: the committed golden
//! summary is of the committed CI experiment.
//!
//! Why these sizes are robust. 1500 trials per run. Changing eta from 0.02 to 0.025 makes the
//! error of every move 25% larger: the mean first-offset norm moves by about 16 standard errors
//! and the mean convergence iteration by about 20 (38 of 99 statistics fail), far beyond the 4
//! allowed, so the change is caught whatever the seed. With another seed and no change, each of
//! the 99 statistics is a test whose false-alarm rate is at most about that of |N(0,1)| > 4
//! (6e-5; the quantile tests are at or below it, see `src/check.rs`), so the whole check raises a
//! false alarm with probability below 1% (none in 301 seeds tried against seed 11); and since
//! every run is seeded, the outcome is fixed: it cannot flake from run to run.

use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

use losloc::experiment::ExperimentSpec;
use losloc::summary::{experiment_hash, Engine};
use serde_json::Value;

const SHARD_VARS: [&str; 4] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "JOB_COMPLETION_INDEX",
];

fn crate_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn losloc(args: &[&str]) -> Output {
    let mut c = assert_cmd::Command::cargo_bin("losloc").expect("the losloc binary is built");
    c.timeout(Duration::from_secs(300)).args(args);
    for v in SHARD_VARS {
        c.env_remove(v);
    }
    c.output().expect("losloc runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

/// A seeded 1500-trial experiment with this eta and seed, run into `dir/name.json`.
fn run(dir: &Path, name: &str, eta: f64, seed: u64, threads: &str) -> PathBuf {
    let exp = dir.join(format!("{name}.toml"));
    let toml =
        format!("name = \"check\"\nseed = {seed}\ntrials = 1500\n[actuation]\neta = {eta}\n");
    std::fs::write(&exp, toml).unwrap();
    let out = dir.join(format!("{name}.json"));
    let o = losloc(&["run", s(&exp), "-q", "-o", s(&out), "--threads", threads]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    out
}

/// `losloc check SUMMARY --against GOLDEN ARGS`: exit status and stdout.
fn check(summary: &Path, golden: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let mut all = vec!["check", s(summary), "--against", s(golden)];
    all.extend(args);
    let o = losloc(&all);
    (o.status.code(), text(&o.stdout), text(&o.stderr))
}

#[test]
fn check_passes_a_rerun_and_catches_a_change_of_eta() {
    let dir = tempfile::tempdir().unwrap();
    let golden = run(dir.path(), "golden", 0.02, 11, "2");
    // An identical rerun (other thread count): identical mode, exit 0.
    let rerun = run(dir.path(), "rerun", 0.02, 11, "1");
    let (code, out, err) = check(&rerun, &golden, &[]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("mode: identical"), "{out}");
    assert!(
        out.contains("identical: every field but timing matches"),
        "{out}"
    );
    assert!(out.ends_with("check: ok\n"), "{out}");
    // eta 0.025: a regression, exit 1, with the change and the statistics that moved.
    let eta = run(dir.path(), "eta", 0.025, 11, "2");
    let (code, out, err) = check(&eta, &golden, &[]);
    assert_eq!(code, Some(1), "{out}{err}");
    assert!(
        out.contains("experiment differs: actuation.eta: 0.02 -> 0.025"),
        "{out}"
    );
    assert!(out.contains("mode: statistical"), "{out}");
    let fail = |stat: &str| {
        out.lines()
            .any(|l| l.trim_start().starts_with(&format!("{stat} ")) && l.ends_with("FAIL"))
    };
    assert!(fail("iterations.mean"), "{out}");
    assert!(fail("first_offset.translation_norm_mm.mean"), "{out}");
    assert!(out.ends_with("check: REGRESSION\n"), "{out}");
    // Forcing the statistical comparison of identical runs passes with nothing moved.
    let (code, out, _) = check(&rerun, &golden, &["--statistical", "--all"]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("all within their limits"), "{out}");
}

#[test]
fn another_seed_passes_the_statistical_comparison() {
    let dir = tempfile::tempdir().unwrap();
    let golden = run(dir.path(), "golden", 0.02, 11, "2");
    let other = run(dir.path(), "other", 0.02, 12, "2");
    let (code, out, err) = check(&other, &golden, &[]);
    assert_eq!(code, Some(0), "{out}{err}");
    assert!(out.contains("experiment differs: seed: 11 -> 12"), "{out}");
    assert!(out.contains("mode: statistical"), "{out}");
    assert!(out.contains("all within their limits"), "{out}");
    // The comparison is not vacuous: with a tiny z it fails.
    let (code, out, _) = check(&other, &golden, &["--z", "0.01", "--sigmas", "0.01"]);
    assert_eq!(code, Some(1), "{out}");
}

/// An edited deterministic field no longer follows from the summary's state: `check` refuses the
/// file as `merge` does (exit 2, merge's message) instead of judging it.
#[test]
fn an_edited_deterministic_field_is_refused_as_merge_refuses_it() {
    let dir = tempfile::tempdir().unwrap();
    let golden = run(dir.path(), "golden", 0.02, 11, "2");
    // Edit the text (a serde_json round trip may change the last digit of a float).
    let g = std::fs::read_to_string(&golden).unwrap();
    let v: Value = serde_json::from_str(&g).unwrap();
    let n = v["outcomes"]["converged"].as_u64().unwrap();
    let was = format!("\"outcomes\": {{\n    \"converged\": {n},");
    assert!(g.contains(&was), "{was}");
    let now = format!("\"outcomes\": {{\n    \"converged\": {},", n - 1);
    let edited = dir.path().join("edited.json");
    std::fs::write(&edited, g.replacen(&was, &now, 1)).unwrap();
    let (code, out, err) = check(&edited, &golden, &[]);
    assert_eq!(code, Some(2), "{out}{err}");
    assert!(out.is_empty(), "a verdict on a damaged file: {out}");
    assert!(
        err.starts_with(&format!(
            "Error: {}: its statistics do not follow from its state (edited or damaged?): ",
            edited.display()
        )),
        "{err}"
    );
    assert!(err.contains("outcomes.converged"), "{err}");
}

#[test]
fn bad_input_is_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let golden = run(dir.path(), "golden", 0.02, 11, "2");
    let g = std::fs::read_to_string(&golden).unwrap();
    let cut = dir.path().join("cut.json");
    std::fs::write(&cut, &g[..g.len() / 2]).unwrap();
    let not = dir.path().join("not.json");
    std::fs::write(&not, "{\"experiment\": {}}\n").unwrap();
    let missing = dir.path().join("missing.json");
    for (summary, against, named) in [
        (&cut, &golden, &cut),
        (&golden, &cut, &cut),
        (&not, &golden, &not),
        (&golden, &missing, &missing),
    ] {
        let (code, out, err) = check(summary, against, &[]);
        assert_eq!(code, Some(2), "{out}{err}");
        assert!(
            err.starts_with(&format!("Error: {}", named.display())),
            "{err}"
        );
    }
    for (bad, flag) in [
        ("--z=0", "--z"),
        ("--sigmas=-1", "--sigmas"),
        ("--quantile-rtol=x", "--quantile-rtol"),
    ] {
        let (code, _, err) = check(&golden, &golden, &[bad]);
        assert_eq!(code, Some(2), "{err}");
        assert!(err.contains(flag), "{err}");
    }
}

#[test]
fn the_committed_golden_is_of_the_committed_ci_experiment() {
    let golden: Value = serde_json::from_str(
        &std::fs::read_to_string(crate_path("tests/golden/ci-small.json")).unwrap(),
    )
    .unwrap();
    let spec = ExperimentSpec::from_file(&crate_path("experiments/ci-small.toml")).unwrap();
    let hash = experiment_hash(&Engine::current(), &spec).unwrap();
    assert_eq!(
        golden["experiment_hash"], hash,
        "regenerate: scripts/update-golden.sh"
    );
    assert_eq!(golden["engine"]["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(
        golden["timing"],
        Value::Null,
        "goldens are written with --no-timing"
    );
}
