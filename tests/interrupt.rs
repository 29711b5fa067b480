//! Stopping `losloc run` with a signal: SIGINT (Ctrl-C), SIGTERM (Slurm's `scancel`, time limit
//! and preemption) and SIGHUP stop the workers at the next wave of chunks; nothing is written under
//! the final name and no temporary file is left (unless `--partial-on-interrupt`: then a partial
//! summary that merges with the rest of the trials into the single run); the exit status is
//! 128 + the signal (130, 143, 129). A SIGKILL leaves at most a hidden temporary file that the
//! next run ignores. A study of 10^18 trials starts at once and runs in constant memory.
//!
//! Every test waits for a sign that the run has started (its first progress line, from
//! `--log-every`) before it sends the signal, never for a fixed time.
#![cfg(unix)]

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::{self, Receiver};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Trials per wave with `--threads 1`: 8 chunks of 1024.
const WAVE: u64 = 8 * 1024;
/// Waves of the small study: shard K of `WAVES` is exactly wave K.
const WAVES: u64 = 32;
/// The small study: the default experiment with `WAVES` waves of trials.
const TRIALS: u64 = WAVES * WAVE;
/// How long a run may take to show its first progress line, or to stop after a signal.
const PATIENCE: Duration = Duration::from_secs(120);

/// A `losloc run` in the background, with its stderr lines read on a thread.
struct Running {
    child: Child,
    lines: Receiver<String>,
    stderr: Vec<String>,
}

fn spawn(args: &[&str]) -> Running {
    let mut child = Command::new(assert_cmd::cargo::cargo_bin("losloc"))
        .current_dir(common::crate_root())
        .args(args)
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("losloc starts");
    let stderr = child.stderr.take().expect("stderr is piped");
    let (tx, lines) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    Running {
        child,
        lines,
        stderr: Vec::new(),
    }
}

impl Running {
    /// Waits for the first progress line (the first chunk is done) and returns it.
    fn started(&mut self) -> String {
        let until = Instant::now() + PATIENCE;
        loop {
            let left = until.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                Ok(line) if line.starts_with("progress: ") => {
                    self.stderr.push(line.clone());
                    return line;
                }
                Ok(line) => self.stderr.push(line),
                Err(e) => panic!("no progress line ({e:?}); stderr: {:?}", self.stderr),
            }
        }
    }

    /// Sends `signal` (a `kill` name: INT, TERM, HUP, KILL).
    fn signal(&self, signal: &str) {
        let ok = Command::new("kill")
            .arg(format!("-{signal}"))
            .arg(self.child.id().to_string())
            .status()
            .expect("kill runs")
            .success();
        assert!(ok, "kill -{signal} failed");
    }

    /// Waits for the exit (at most `PATIENCE`); returns the exit code and the rest of stderr.
    fn exit(mut self) -> (Option<i32>, Duration, Vec<String>) {
        let sent = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().expect("waits") {
                let took = sent.elapsed();
                // The reader thread ends with the pipe.
                self.stderr.extend(self.lines.iter());
                return (status.code(), took, self.stderr);
            }
            if sent.elapsed() > PATIENCE {
                let _ = self.child.kill();
                panic!("losloc did not stop within {PATIENCE:?}");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

/// The small study's arguments: one thread, so that a wave is exactly `WAVE` trials.
fn small_run(out: &Path, extra: &[&str]) -> Running {
    let trials = TRIALS.to_string();
    let mut args = vec![
        "run",
        "--trials",
        &trials,
        "--threads",
        "1",
        "--log-every",
        "3600",
        "-o",
    ];
    let out = out.to_str().expect("UTF-8 path");
    args.push(out);
    args.extend(extra);
    spawn(&args)
}

/// Interrupts the small study with `signal` after its first progress line.
fn interrupt_small(signal: &str, out: &Path, extra: &[&str]) -> (Option<i32>, Duration, String) {
    let mut run = small_run(out, extra);
    let line = run.started();
    assert!(
        line.contains(&format!("/{} trials", group(TRIALS))),
        "{line}"
    );
    run.signal(signal);
    let (code, took, stderr) = run.exit();
    (code, took, stderr.join("\n"))
}

/// `n` with thousands separators, as the progress line prints it.
fn group(n: u64) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The summary text before `"timing"` (its last key): everything deterministic, byte for byte.
fn deterministic(p: &Path) -> String {
    let text = read(p);
    let at = text.find("\n  \"timing\": ").expect("a timing key");
    text[..at].to_string()
}

/// The single run of the small study and its shards of `WAVES` (one wave each), made once.
struct Reference {
    dir: tempfile::TempDir,
}

impl Reference {
    fn get() -> &'static Reference {
        static R: OnceLock<Reference> = OnceLock::new();
        R.get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            let whole = dir.path().join("whole.json");
            let trials = TRIALS.to_string();
            common::losloc()
                .args(["run", "-q", "--trials", &trials, "-o"])
                .arg(&whole)
                .assert()
                .success();
            Reference { dir }
        })
    }

    fn whole(&self) -> PathBuf {
        self.dir.path().join("whole.json")
    }

    /// Shard `k` of `WAVES` (run on first use).
    fn shard(&self, k: u64) -> PathBuf {
        let p = self.dir.path().join(format!("shard-{k}.json"));
        // Tests run in parallel: each writes its own copy, atomically, under one name.
        if !p.exists() {
            let trials = TRIALS.to_string();
            let shard = format!("{k}/{WAVES}");
            common::losloc()
                .args(["run", "-q", "--trials", &trials, "--shard", &shard, "-o"])
                .arg(&p)
                .assert()
                .success();
        }
        p
    }
}

fn assert_nothing_left(dir: &Path) {
    assert_eq!(
        common::dir_entries(dir),
        Vec::<String>::new(),
        "no summary and no temporary file left"
    );
}

fn stops_and_writes_nothing(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("summary.json");
    let csv = dir.path().join("trials.csv");
    let csv_s = csv.to_str().unwrap();
    let (got, took, stderr) = interrupt_small(signal, &out, &["--trials-out", csv_s]);
    assert_eq!(got, Some(code), "SIG{signal}: {stderr}");
    assert!(
        took < Duration::from_secs(30),
        "stopped {took:?} after SIG{signal}"
    );
    assert!(
        stderr.contains(&format!("interrupted (SIG{signal}) after trials 0..")),
        "{stderr}"
    );
    assert!(stderr.contains("nothing written"), "{stderr}");
    assert_nothing_left(dir.path());
}

#[test]
fn sigint_stops_with_130_and_leaves_nothing() {
    stops_and_writes_nothing("INT", 130);
}

#[test]
fn sigterm_stops_with_143_and_leaves_nothing() {
    stops_and_writes_nothing("TERM", 143);
}

#[test]
fn sighup_stops_with_129_and_leaves_nothing() {
    stops_and_writes_nothing("HUP", 129);
}

/// With `--partial-on-interrupt`: a partial summary of whole waves that, merged with the shards
/// it lacks, is byte-identical (timing aside) to the single run.
fn partial_merges_to_the_single_run(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("partial.json");
    let (got, _, stderr) = interrupt_small(signal, &out, &["--partial-on-interrupt"]);
    assert_eq!(got, Some(code), "SIG{signal}: {stderr}");
    assert!(
        stderr.contains(&format!(
            "interrupted (SIG{signal}): writing a partial summary of trials 0.."
        )),
        "{stderr}"
    );
    assert_eq!(
        common::dir_entries(dir.path()),
        ["partial.json"],
        "the partial summary, no temporary file"
    );
    let v = common::parse_json(&read(&out));
    let (start, end) = (
        v["trial_range"]["start"].as_u64().unwrap(),
        v["trial_range"]["end"].as_u64().unwrap(),
    );
    assert_eq!(start, 0);
    assert!(
        (WAVE..TRIALS).contains(&end) && end % WAVE == 0,
        "whole waves, stopped before the end: {end}"
    );
    assert_eq!(v["trials"].as_u64(), Some(end));
    // The partial summary and the shards it lacks (shard K of WAVES is wave K).
    let reference = Reference::get();
    let mut inputs = vec![out.clone()];
    inputs.extend((end / WAVE..WAVES).map(|k| reference.shard(k)));
    let merged = dir.path().join("merged.json");
    common::losloc()
        .args(["merge", "-o"])
        .arg(&merged)
        .args(&inputs)
        .assert()
        .success();
    assert_eq!(deterministic(&merged), deterministic(&reference.whole()));
    // Alone, it merges as a partial result that names what is missing.
    let alone = dir.path().join("alone.json");
    common::losloc()
        .args(["merge", "--allow-partial", "-o"])
        .arg(&alone)
        .arg(&out)
        .assert()
        .success();
    let m = common::parse_json(&read(&alone));
    assert_eq!(m["missing_ranges"][0]["start"].as_u64(), Some(end));
    assert_eq!(m["missing_ranges"][0]["end"].as_u64(), Some(TRIALS));
}

#[test]
fn sigint_with_partial_writes_a_summary_that_merges_to_the_single_run() {
    partial_merges_to_the_single_run("INT", 130);
}

#[test]
fn sigterm_with_partial_writes_a_summary_that_merges_to_the_single_run() {
    partial_merges_to_the_single_run("TERM", 143);
}

#[test]
fn sigkill_leaves_only_a_hidden_temporary_file_that_the_next_run_ignores() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("shard-0.json");
    let mut run = small_run(&out, &[]);
    run.started();
    run.signal("KILL");
    let (code, _, _) = run.exit();
    assert_eq!(code, None, "killed by a signal");
    let left = common::dir_entries(dir.path());
    assert_eq!(left.len(), 1, "{left:?}");
    assert!(
        left[0].starts_with(".losloc-") && left[0].ends_with(".tmp"),
        "a hidden temporary file: {left:?}"
    );
    // `merge`'s glob does not match it, and the next run into the folder ignores it.
    assert!(!left[0].starts_with("shard-") && !left[0].ends_with(".json"));
    common::losloc()
        .args(["run", "-q", "--trials", "1000", "--threads", "1", "-o"])
        .arg(&out)
        .assert()
        .success();
    let after = common::dir_entries(dir.path());
    assert_eq!(after, [left[0].clone(), "shard-0.json".to_string()]);
}

/// The peak resident memory of a running process, from `/proc/PID/status` (`VmHWM`), in kB.
fn peak_rss_kb(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[test]
fn a_study_of_10_18_trials_starts_at_once_and_runs_in_constant_memory() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("huge.toml");
    let default = read(&common::repo_path("experiments/default.toml"));
    assert!(default.contains("\ntrials = 10000\n"));
    let huge = default.replace("\ntrials = 10000\n", "\ntrials = 1000000000000000000\n");
    std::fs::write(&spec, huge).unwrap();
    let out = dir.path().join("huge.json");
    let started = Instant::now();
    let mut run = spawn(&[
        "run",
        spec.to_str().unwrap(),
        "--threads",
        "2",
        "--log-every",
        "1",
        "-o",
        out.to_str().unwrap(),
    ]);
    let first = run.started();
    assert!(
        first.contains("/1,000,000,000,000,000,000 trials"),
        "{first}"
    );
    // Let it run a few more waves, then read its peak memory while it still runs.
    let second = run.started();
    assert!(second.starts_with("progress: "), "{second}");
    let peak_kb = peak_rss_kb(run.child.id()).expect("/proc/PID/status has VmHWM");
    eprintln!(
        "10^18 trials: first progress line after {:?}, peak RSS {peak_kb} kB",
        started.elapsed()
    );
    assert!(peak_kb < 50 * 1024, "peak RSS {peak_kb} kB");
    run.signal("TERM");
    let (code, _, stderr) = run.exit();
    assert_eq!(code, Some(143), "{stderr:?}");
    // Only the experiment file is left in the folder: no summary, no temporary file.
    assert_eq!(common::dir_entries(dir.path()), ["huge.toml"]);
}

#[test]
fn a_trial_count_beyond_the_maximum_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("too-many.toml");
    let default = read(&common::repo_path("experiments/default.toml"));
    let bad = default.replace("\ntrials = 10000\n", "\ntrials = 9223372036854775808\n");
    std::fs::write(&spec, bad).unwrap();
    let out = dir.path().join("out.json");
    let o = common::losloc()
        .arg("run")
        .arg(&spec)
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("trials = 9223372036854775808: must be <= 9223372036854775807"),
        "{e}"
    );
    assert_eq!(common::dir_entries(dir.path()), ["too-many.toml"]);
}

// What a run prints besides the summary: nothing off a terminal or with -q; on a terminal, the
// bar and the end-of-run lines.

#[test]
fn off_a_terminal_a_run_prints_nothing_but_what_is_asked() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.json");
    let o = common::losloc()
        .args(["run", "--trials", "3000", "--threads", "1", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    assert_eq!(
        String::from_utf8_lossy(&o.stderr),
        "",
        "stderr off a terminal"
    );
    assert!(o.stdout.is_empty(), "the summary went to -o");
    assert!(out.exists());
    // --log-every asks for progress lines: the first at the first chunk, none more within an hour.
    let o = common::losloc()
        .args([
            "run",
            "--trials",
            "3000",
            "--threads",
            "1",
            "--log-every",
            "3600",
            "-o",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = e.lines().collect();
    assert_eq!(lines.len(), 1, "{e}");
    assert!(
        lines[0].starts_with("progress: 1,024/3,000 trials (34.1%), "),
        "{e}"
    );
    assert!(lines[0].contains(" trials/s, elapsed "), "{e}");
}

/// Runs `losloc args` under a pseudo-terminal (util-linux `script`) and returns what it printed.
fn on_a_terminal(args: &str) -> String {
    let bin = assert_cmd::cargo::cargo_bin("losloc");
    let o = Command::new("script")
        .args(["-qec", &format!("{} {args}", bin.display()), "/dev/null"])
        .current_dir(common::crate_root())
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("JOB_COMPLETION_INDEX")
        .stdin(Stdio::null())
        .output()
        .expect("util-linux `script` runs (it gives losloc a terminal)");
    assert!(o.status.success(), "{o:?}");
    String::from_utf8_lossy(&o.stdout).replace('\r', "")
}

#[test]
fn on_a_terminal_a_run_with_output_ends_with_what_it_wrote_and_the_headline() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("s.json");
    // stdout and stderr on the terminal: the report on stdout names the file and has the headline.
    let report = on_a_terminal(&format!(
        "run --trials 3000 --threads 1 -o {}",
        out.display()
    ));
    assert!(
        report.contains(&format!("\nsummary (JSON): {}\n", out.display())),
        "{report:?}"
    );
    assert!(
        report.contains("converged: 2,990 of 3,000 (99.7%), mean 3.68 measurements\n"),
        "{report:?}"
    );
    // stdout redirected, stderr on the terminal: the end-of-run lines on stderr, as before.
    let text = on_a_terminal(&format!(
        "run --trials 3000 --threads 1 -o {} > /dev/null",
        out.display()
    ));
    let v = common::parse_json(&read(&out));
    let converged = v["iterations"]["converged"].as_u64().unwrap();
    let mean = v["iterations"]["mean"].as_f64().unwrap();
    let wrote = format!("wrote {}\n", out.display());
    assert!(text.contains(&wrote), "{text:?}");
    let headline = format!(
        "3,000 trials: {:.1}% converged, mean {mean:.2} measurements to converge, ",
        100.0 * converged as f64 / 3000.0
    );
    assert!(text.contains(&headline), "{text:?}");
    assert!(text.trim_end().ends_with(" s wall"), "{text:?}");
    // -q: nothing at all (the report neither).
    let quiet = on_a_terminal(&format!(
        "run --trials 3000 --threads 1 -q -o {}",
        out.display()
    ));
    assert_eq!(quiet, "", "-q on a terminal");
}

#[test]
fn a_sweep_stopped_by_sigterm_exits_143_and_leaves_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep.json");
    let mut run = spawn(&[
        "run",
        "experiments/sweep-psd-noise.toml",
        "--threads",
        "1",
        "--log-every",
        "3600",
        "-o",
        out.to_str().unwrap(),
    ]);
    run.started();
    run.signal("TERM");
    let (code, _, stderr) = run.exit();
    assert_eq!(code, Some(143), "{stderr:?}");
    assert_nothing_left(dir.path());
}
