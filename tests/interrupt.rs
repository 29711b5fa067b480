//! Ctrl-C during `losloc run`: the workers stop at the next wave of chunks, nothing is written
//! under the final name (unless `--partial-on-interrupt`), and the exit status is 130.
#![cfg(unix)]

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn interrupt_run(extra: &[&str], out: &std::path::Path) -> (Option<i32>, Duration) {
    let bin = assert_cmd::cargo::cargo_bin("losloc");
    let mut child = Command::new(bin)
        .current_dir(common::repo_path("."))
        .args([
            "run",
            "experiments/monte-carlo-1m.toml",
            "-q",
            "--threads",
            "2",
            "-o",
        ])
        .arg(out)
        .args(extra)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("losloc starts");
    // A million trials take seconds; interrupt well before the end.
    std::thread::sleep(Duration::from_millis(1500));
    let sent = Instant::now();
    let status = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .expect("kill runs");
    assert!(status.success());
    let code = child.wait().expect("losloc exits").code();
    (code, sent.elapsed())
}

#[test]
fn sigint_stops_promptly_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("summary.json");
    let (code, took) = interrupt_run(&[], &out);
    assert_eq!(code, Some(130));
    assert!(
        took < Duration::from_secs(3),
        "stopped {took:?} after SIGINT"
    );
    assert!(!out.exists(), "no summary under the final name");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no temporary file left"
    );
}

#[test]
fn sigint_with_partial_writes_a_mergeable_partial_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("partial.json");
    let (code, _) = interrupt_run(&["--partial-on-interrupt"], &out);
    assert_eq!(code, Some(130));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let start = v["trial_range"]["start"].as_u64().unwrap();
    let end = v["trial_range"]["end"].as_u64().unwrap();
    assert_eq!(start, 0);
    assert!(
        end > 0 && end < 1_000_000 && end % 1024 == 0,
        "covers whole chunks: {end}"
    );
    assert_eq!(v["trials"].as_u64(), Some(end));
    // It merges as a partial result.
    let merged = dir.path().join("merged.json");
    common::losloc()
        .args(["merge", "--allow-partial", "-o"])
        .arg(&merged)
        .arg(&out)
        .assert()
        .success();
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(m["missing_ranges"][0]["start"].as_u64(), Some(end));
}
