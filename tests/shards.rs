//! Shards and merge as a user drives them: `losloc run --shard K/N`, a simulated Slurm job array
//! and a Kubernetes Indexed Job, then `losloc merge` in any order, byte-identical (timing aside)
//! to the single run; and every refusal (overlap, a shard twice, a gap, another experiment, a
//! truncated file): exit 2, the file named, no output written. `--allow-partial` lists the gap.
//! The scripts of `scripts/slurm/` run with bash and a simulated array (and a stand-in `sbatch`).

use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::Duration;

use serde_json::Value;

/// Variables that choose a shard; cleared for every run so that the tests behave the same
/// inside a Slurm job array or a Kubernetes Indexed Job.
const SHARD_VARS: [&str; 7] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "SLURM_ARRAY_JOB_ID",
    "JOB_COMPLETION_INDEX",
];

/// 3500 trials: 4 chunks of 1024 (the last holds 428); 3 shards hold 1, 1 and 2 chunks.
const EXPERIMENT: &str = "name = \"shards\"\nseed = 42\ntrials = 3500\n";

fn losloc(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = assert_cmd::Command::cargo_bin("losloc").expect("the losloc binary is built");
    c.timeout(Duration::from_secs(300)).args(args);
    for v in SHARD_VARS {
        c.env_remove(v);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("losloc runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn ok(args: &[&str], env: &[(&str, &str)]) -> Output {
    let o = losloc(args, env);
    assert!(
        o.status.success(),
        "losloc {args:?} failed:\n{}",
        stderr(&o)
    );
    o
}

fn s(p: &Path) -> &str {
    p.to_str().expect("UTF-8 path")
}

struct Study {
    dir: tempfile::TempDir,
    experiment: PathBuf,
}

impl Study {
    fn new(text: &str) -> Study {
        let dir = tempfile::tempdir().unwrap();
        let experiment = dir.path().join("exp.toml");
        std::fs::write(&experiment, text).unwrap();
        Study { dir, experiment }
    }

    fn path(&self, name: &str) -> PathBuf {
        self.dir.path().join(name)
    }

    /// `losloc run EXPERIMENT -q -o NAME ARGS` with `env`; returns the output path.
    fn run(&self, name: &str, args: &[&str], env: &[(&str, &str)]) -> PathBuf {
        let out = self.path(name);
        let mut all = vec![
            "run",
            s(&self.experiment),
            "-q",
            "-o",
            s(&out),
            "--threads",
            "2",
        ];
        all.extend(args);
        ok(&all, env);
        out
    }

    fn shard(&self, k: u64, n: u64) -> PathBuf {
        let spec = format!("{k}/{n}");
        self.run(&format!("shard-{k}-of-{n}.json"), &["--shard", &spec], &[])
    }

    fn merge(&self, inputs: &[&Path], out: &str, extra: &[&str]) -> Output {
        let out = self.path(out);
        let mut args = vec!["merge"];
        args.extend(inputs.iter().map(|p| s(p)));
        args.extend(["-o", s(&out)]);
        args.extend(extra);
        losloc(&args, &[])
    }

    /// Asserts a refused merge: exit 2, stderr naming `names`, no output, no temporary file.
    fn refused(&self, inputs: &[&Path], names: &[&Path], reason: &str) {
        let before = entries(self.dir.path());
        let o = self.merge(inputs, "refused.json", &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.starts_with("Error: "), "{err}");
        assert!(err.contains(reason), "expected {reason:?} in: {err}");
        for n in names {
            assert!(
                err.contains(s(n)),
                "expected {} named in: {err}",
                n.display()
            );
        }
        assert!(!self.path("refused.json").exists());
        assert_eq!(
            entries(self.dir.path()),
            before,
            "a refused merge leaves no file"
        );
    }
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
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

fn json(p: &Path) -> Value {
    serde_json::from_str(&read(p)).expect("JSON")
}

fn range(v: &Value) -> (u64, u64) {
    let r = &v["trial_range"];
    (r["start"].as_u64().unwrap(), r["end"].as_u64().unwrap())
}

#[test]
fn shards_merged_in_any_order_equal_the_single_run() {
    let st = Study::new(EXPERIMENT);
    let whole = st.run("whole.json", &[], &[]);
    let shards: Vec<PathBuf> = (0..3).map(|k| st.shard(k, 3)).collect();
    let want = [(0, 1024), (1024, 2048), (2048, 3500)];
    for (k, (p, r)) in shards.iter().zip(want).enumerate() {
        let v = json(p);
        assert_eq!(range(&v), r);
        assert_eq!(v["trials"], r.1 - r.0);
        assert_eq!(v["timing"]["facts"]["shard"], format!("{k}/3"));
        assert_eq!(v["timing"]["facts"]["shard_source"], "flag");
    }
    let o = st.merge(&[&shards[2], &shards[0], &shards[1]], "merged.json", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    let merged = st.path("merged.json");
    assert_eq!(deterministic(&merged), deterministic(&whole));
    let facts = &json(&merged)["timing"]["facts"];
    assert_eq!(facts["merged_inputs"], "3");
    assert_eq!(facts["merged_shards"], "0/3,1/3,2/3");
    // Without -o the merge is printed; the same bytes.
    let o = losloc(&["merge", s(&shards[1]), s(&shards[2]), s(&shards[0])], &[]);
    let printed = String::from_utf8(o.stdout).unwrap();
    assert!(printed.starts_with(&deterministic(&whole)));
    // The comparison can fail: two shards are not the whole.
    let o = st.merge(&[&shards[0], &shards[1]], "two.json", &["--allow-partial"]);
    assert!(o.status.success());
    assert_ne!(deterministic(&st.path("two.json")), deterministic(&whole));
}

#[test]
fn an_empty_shard_is_allowed_and_merges() {
    // 5 shards of 4 chunks: shard 0/5 holds none.
    let st = Study::new(EXPERIMENT);
    let whole = st.run("whole.json", &[], &[]);
    let shards: Vec<PathBuf> = (0..5).map(|k| st.shard(k, 5)).collect();
    let v = json(&shards[0]);
    assert_eq!((range(&v), &v["trials"]), ((0, 0), &Value::from(0)));
    let inputs: Vec<&Path> = shards.iter().rev().map(PathBuf::as_path).collect();
    let o = st.merge(&inputs, "merged.json", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        deterministic(&st.path("merged.json")),
        deterministic(&whole)
    );
    // Two empty shards at the same place are still told apart by their shard numbers.
    let o = st.merge(&[&shards[0], &shards[0]], "twice.json", &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is given twice"), "{}", stderr(&o));
}

#[test]
fn a_simulated_slurm_array_merges_to_the_single_run() {
    let st = Study::new(EXPERIMENT);
    let whole = st.run("whole.json", &[], &[]);
    // sbatch --array=1-3: ids 1, 2, 3 run shards 0/3, 1/3, 2/3.
    let shards: Vec<PathBuf> = (1..=3)
        .map(|id: u64| {
            let id_s = id.to_string();
            let env = [
                ("SLURM_ARRAY_TASK_ID", id_s.as_str()),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
                ("SLURM_ARRAY_JOB_ID", "4242"),
            ];
            let p = st.run(&format!("shard-{id}.json"), &[], &env);
            let v = json(&p);
            let facts = &v["timing"]["facts"];
            assert_eq!(facts["shard"], format!("{}/3", id - 1));
            assert_eq!(facts["shard_source"], "slurm");
            assert_eq!(facts["slurm_array_task_id"], id_s);
            assert_eq!(facts["slurm_array_job_id"], "4242");
            p
        })
        .collect();
    let o = st.merge(&[&shards[1], &shards[2], &shards[0]], "merged.json", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        deterministic(&st.path("merged.json")),
        deterministic(&whole)
    );
    // --shard wins over the array's variables.
    let env = [
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    let p = st.run("flag.json", &["--shard", "0/1"], &env);
    assert_eq!(deterministic(&p), deterministic(&whole));
}

#[test]
fn a_kubernetes_indexed_job_takes_its_index() {
    let st = Study::new(EXPERIMENT);
    let p = st.run(
        "k8s.json",
        &["--shard-count", "3"],
        &[("JOB_COMPLETION_INDEX", "2")],
    );
    let v = json(&p);
    assert_eq!(range(&v), (2048, 3500));
    assert_eq!(v["timing"]["facts"]["shard_source"], "k8s");
    assert_eq!(v["timing"]["facts"]["shard"], "2/3");
}

#[test]
fn bad_shards_are_usage_errors_naming_the_flag_or_variable() {
    let st = Study::new(EXPERIMENT);
    let out = st.path("never.json");
    let exp = s(&st.experiment);
    for bad in ["3/3", "1/0", "-1/2", "x", "1/2x", "1/2/3", ""] {
        let flag = format!("--shard={bad}");
        let o = losloc(&["run", exp, "-q", "-o", s(&out), &flag], &[]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("--shard") && err.contains(&format!("'{bad}'")),
            "{bad}: {err}"
        );
    }
    // Separated from its flag, a negative K is still read as the value.
    let o = losloc(&["run", exp, "-q", "-o", s(&out), "--shard", "-1/2"], &[]);
    assert!(stderr(&o).contains("'-1/2'"), "{}", stderr(&o));
    let slurm = |id: &str, count: &str| {
        let env = [
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_ARRAY_TASK_COUNT", count),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ];
        losloc(&["run", exp, "-q", "-o", s(&out)], &env)
    };
    for (id, count, named) in [
        ("x", "3", "SLURM_ARRAY_TASK_ID='x'"),
        ("1", "three", "SLURM_ARRAY_TASK_COUNT='three'"),
        ("5", "3", "SLURM_ARRAY_TASK_ID='5'"),
    ] {
        let o = slurm(id, count);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.starts_with(&format!("Error: {named}")), "{err}");
    }
    let o = losloc(
        &["run", exp, "-q", "-o", s(&out)],
        &[("JOB_COMPLETION_INDEX", "1")],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--shard-count"), "{}", stderr(&o));
    let o = losloc(
        &["run", exp, "-q", "--shard", "0/2", "--shard-count", "2"],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists());
}

#[test]
fn merge_refuses_overlaps_repeats_gaps_other_experiments_and_damage() {
    let st = Study::new(EXPERIMENT);
    let shards: Vec<PathBuf> = (0..3).map(|k| st.shard(k, 3)).collect();
    let (a, b, c) = (&shards[0], &shards[1], &shards[2]);
    // Shard 0/2 covers 0..2048: it overlaps 0/3 and 1/3.
    let half = st.shard(0, 2);
    st.refused(
        &[c, &half, b],
        &[&half, b],
        "overlap: both cover trials 1024..2048",
    );
    // The same file twice, and the same shard under another name.
    st.refused(&[a, b, c, b], &[b], "is given twice");
    let copy = st.path("copy-of-1.json");
    std::fs::copy(b, &copy).unwrap();
    st.refused(&[a, b, c, &copy], &[b, &copy], "are the same shard 1/3");
    // A gap, with the missing trials and shard named.
    st.refused(
        &[c, a],
        &[],
        "no summary covers trials 1024..2048 (1024 trials) (shard 1/3)",
    );
    // Another experiment: the same file with another seed.
    let other = Study::new(&EXPERIMENT.replace("seed = 42", "seed = 43"));
    let other_b = other.shard(1, 3);
    st.refused(
        &[a, &other_b, c],
        &[&other_b, a],
        "is a different experiment",
    );
    st.refused(&[a, &other_b, c], &[], "seed: 42 -> 43");
    // A shard written by another engine version.
    let old = st.path("old-engine.json");
    let version = format!("\"version\": \"{}\"", env!("CARGO_PKG_VERSION"));
    assert!(read(b).contains(&version));
    std::fs::write(
        &old,
        read(b).replacen(&version, "\"version\": \"0.0.1\"", 1),
    )
    .unwrap();
    st.refused(&[a, &old, c], &[&old], "written by losloc 0.0.1");
    // A truncated file (a shard cut short), and a file that is not a summary.
    let cut = st.path("cut.json");
    let text = read(b);
    std::fs::write(&cut, &text[..text.len() / 3]).unwrap();
    st.refused(&[a, &cut, c], &[&cut], "not valid JSON (truncated?)");
    let exp_json = st.path("not-a-summary.json");
    std::fs::write(&exp_json, "{\"name\": \"shards\"}\n").unwrap();
    st.refused(&[a, &exp_json], &[&exp_json], "not a losloc summary");
    let missing = st.path("missing.json");
    st.refused(&[a, &missing], &[&missing], "");
}

#[test]
fn allow_partial_lists_the_missing_range_and_merges_again() {
    let st = Study::new(EXPERIMENT);
    let whole = st.run("whole.json", &[], &[]);
    let (a, c) = (st.shard(0, 3), st.shard(2, 3));
    let o = st.merge(&[&c, &a], "partial.json", &["--allow-partial"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("partial merge: no summary covers trials 1024..2048"));
    let partial = st.path("partial.json");
    let v = json(&partial);
    assert_eq!(range(&v), (0, 3500));
    assert_eq!(
        v["missing_ranges"],
        serde_json::json!([{"start": 1024, "end": 2048}])
    );
    assert_eq!(v["trials"], 3500 - 1024);
    // The complete summaries have no missing_ranges key at all.
    assert!(json(&whole).get("missing_ranges").is_none());
    // The partial summary and the rerun shard merge into the whole.
    let b = st.shard(1, 3);
    let o = st.merge(&[&b, &partial], "filled.json", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        deterministic(&st.path("filled.json")),
        deterministic(&whole)
    );
}

/// Runs a script of `scripts/slurm/` with bash, with the shard variables cleared, then `env`.
fn script(name: &str, env: &[(&str, &str)]) -> Output {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scripts/slurm")
        .join(name);
    let mut c = std::process::Command::new("bash");
    c.arg(path).env("LOSLOC", env!("CARGO_BIN_EXE_losloc"));
    for v in SHARD_VARS {
        c.env_remove(v);
    }
    c.envs(env.iter().copied());
    c.output().expect("bash runs")
}

#[test]
fn the_slurm_scripts_run_an_array_rerun_a_task_and_merge() {
    let st = Study::new(EXPERIMENT);
    let whole = st.run("whole.json", &[], &[]);
    let results = st.path("results");
    let (exp, out) = (s(&st.experiment).to_string(), s(&results).to_string());
    let task = |id: &str, extra: &[(&str, &str)]| {
        let mut env = vec![
            ("EXPERIMENT", exp.as_str()),
            ("OUT", out.as_str()),
            ("SLURM_ARRAY_TASK_ID", id),
            ("SLURM_CPUS_PER_TASK", "2"),
        ];
        env.extend(extra);
        let o = script("losloc-array.sbatch", &env);
        assert!(o.status.success(), "task {id}: {}", stderr(&o));
    };
    // submit.sh's array: --array=0-2 with SHARDS=3.
    let array = [
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
    ];
    for id in ["0", "1", "2"] {
        task(id, &[&[("SHARDS", "3")], &array[..]].concat());
    }
    let merge = || script("losloc-merge.sbatch", &[("OUT", out.as_str())]);
    let o = merge();
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = results.join("merged.json");
    assert_eq!(deterministic(&merged), deterministic(&whole));
    // A lost shard: the merge refuses and names it; nothing is written.
    std::fs::remove_file(&merged).unwrap();
    std::fs::remove_file(results.join("shard-1.json")).unwrap();
    let o = merge();
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("(shard 1/3)"), "{}", stderr(&o));
    assert!(!merged.exists());
    // Its rerun (sbatch --array=1: an array of one task) runs shard 1/3 again, thanks to SHARDS.
    let rerun = [
        ("SLURM_ARRAY_TASK_COUNT", "1"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    task("1", &[&[("SHARDS", "3")], &rerun[..]].concat());
    assert!(merge().status.success());
    assert_eq!(deterministic(&merged), deterministic(&whole));
    // Without SHARDS, the tasks of a whole array take K and N from the array.
    std::fs::remove_dir_all(&results).unwrap();
    let array = [
        ("SLURM_ARRAY_TASK_COUNT", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
    ];
    for id in ["1", "2", "3"] {
        task(id, &array);
    }
    assert!(merge().status.success());
    assert_eq!(deterministic(&merged), deterministic(&whole));
}

#[test]
fn submit_sh_submits_the_array_then_the_merge_after_it() {
    let st = Study::new(EXPERIMENT);
    // A stand-in sbatch: logs its arguments and the variables it would export, prints a job id.
    let bin = st.path("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = st.path("sbatch.log");
    let fake = format!(
        "#!/usr/bin/env bash\necho \"$* | $EXPERIMENT | $OUT | $SHARDS\" >> '{}'\n\
         n=$(wc -l < '{}'); echo \"$((1000 + n));cluster\"\n",
        log.display(),
        log.display()
    );
    let sbatch = bin.join("sbatch");
    std::fs::write(&sbatch, fake).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&sbatch, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let results = st.path("results");
    let submit = |args: &[&str]| run_submit(&path, args);
    let o = submit(&[s(&st.experiment), s(&results), "20", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let calls = read(&log);
    let lines: Vec<&str> = calls.lines().collect();
    assert_eq!(lines.len(), 2, "{calls}");
    assert!(
        lines[0].contains("--array=0-19 --cpus-per-task=4"),
        "{calls}"
    );
    assert!(lines[0].contains("losloc-array.sbatch"), "{calls}");
    assert!(lines[0].ends_with(&format!("| {} | {} | 20", s(&st.experiment), s(&results))));
    assert!(lines[1].contains("--dependency=afterok:1001 "), "{calls}");
    assert!(lines[1].contains("losloc-merge.sbatch"), "{calls}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("array job 1001"));
    // A bad experiment fails before anything is submitted.
    let bad = st.path("bad.toml");
    std::fs::write(&bad, "name = \"bad\"\nsede = 1\n").unwrap();
    let o = submit(&[s(&bad), s(&results)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("sede"), "{}", stderr(&o));
    assert_eq!(read(&log).lines().count(), 2, "nothing more was submitted");
}

/// Writes an executable `name` into `bin` that runs `body` (bash).
fn stand_in(bin: &Path, name: &str, body: &str) {
    let p = bin.join(name);
    std::fs::write(&p, format!("#!/usr/bin/env bash\n{body}\n")).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
    }
}

#[test]
fn submit_sh_refuses_what_slurm_would_never_run_before_creating_anything() {
    let st = Study::new(EXPERIMENT);
    // Stand-ins: a cluster with MaxArraySize 8 and nodes of at most 4 CPUs.
    let bin = st.path("bin");
    std::fs::create_dir(&bin).unwrap();
    let log = st.path("sbatch.log");
    stand_in(
        &bin,
        "sbatch",
        &format!(
            "echo \"$*\" >> '{}'; n=$(wc -l < '{}'); echo $((2000 + n))",
            log.display(),
            log.display()
        ),
    );
    stand_in(
        &bin,
        "scontrol",
        "printf 'MaxArraySize            = 8\\nMaxJobCount             = 10000\\n'",
    );
    stand_in(&bin, "sinfo", "printf '2\\n4+\\n'");
    let path = format!(
        "{}:{}",
        bin.display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let results = st.path("results");
    let submit = |args: &[&str]| run_submit(&path, args);
    let (exp, out) = (s(&st.experiment), s(&results));
    for (args, want) in [
        (vec![exp, out, "0", "1"], "SHARDS 0: must be at least 1"),
        (vec![exp, out, "x", "1"], "SHARDS 'x': not a whole number"),
        (
            vec![exp, out, "9", "1"],
            "SHARDS 9: this cluster's MaxArraySize is 8",
        ),
        (
            vec![exp, out, "8", "5"],
            "CPUS_PER_TASK 5: the largest node has 4 CPUs",
        ),
        (
            vec![exp, out, "8", "0"],
            "CPUS_PER_TASK 0: must be at least 1",
        ),
    ] {
        let o = submit(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
        assert!(!results.exists(), "{args:?} created {out}");
    }
    assert!(!log.exists(), "nothing was submitted");
    // --force submits the larger request with a warning; the output names both jobs and how to
    // watch them without accounting.
    let o = submit(&["--force", exp, out, "8", "5"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("warning: CPUS_PER_TASK 5: the largest node has 4 CPUs"),
        "{}",
        stderr(&o)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("submitted array job 2001 (8 tasks x 5 CPUs) and merge job 2002"),
        "{stdout}"
    );
    assert!(stdout.contains("squeue -j 2001,2002"), "{stdout}");
    assert!(stdout.contains("scontrol show job 2002"), "{stdout}");
    assert!(read(&log)
        .lines()
        .next()
        .unwrap()
        .contains("--array=0-7 --cpus-per-task=5"));
    // At the limit: 8 shards of MaxArraySize 8, 4 CPUs.
    let o = submit(&[exp, out, "8", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn slurm_ids_are_recorded_whatever_decided_the_shard() {
    let st = Study::new(EXPERIMENT);
    // submit.sh's path: --shard decides inside an array task.
    let env = [
        ("SLURM_JOB_ID", "5003"),
        ("SLURM_ARRAY_JOB_ID", "5000"),
        ("SLURM_ARRAY_TASK_ID", "2"),
        ("SLURM_ARRAY_TASK_COUNT", "5"),
        ("SLURM_ARRAY_TASK_MIN", "0"),
    ];
    let v = json(&st.run("flag.json", &["--shard", "2/5"], &env));
    let facts = &v["timing"]["facts"];
    assert_eq!(facts["shard"], "2/5");
    assert_eq!(facts["shard_source"], "flag");
    assert_eq!(facts["slurm_job_id"], "5003");
    assert_eq!(facts["slurm_array_job_id"], "5000");
    assert_eq!(facts["slurm_array_task_id"], "2");
    // A plain Slurm job (no array) running every trial: no shard, the job id still.
    let v = json(&st.run("job.json", &[], &[("SLURM_JOB_ID", "6001")]));
    let facts = v["timing"]["facts"].as_object().expect("facts");
    assert!(facts.get("shard").is_none(), "{facts:?}");
    assert!(facts.get("shard_source").is_none(), "{facts:?}");
    assert_eq!(facts["slurm_job_id"], "6001");
}

/// Runs `scripts/slurm/submit.sh args...` with `PATH` (stand-ins for Slurm's commands first) and
/// this build's binary as `LOSLOC`.
fn run_submit(path: &str, args: &[&str]) -> std::process::Output {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/slurm/submit.sh");
    std::process::Command::new("bash")
        .arg(script)
        .args(args)
        .env("PATH", path)
        .env("LOSLOC", env!("CARGO_BIN_EXE_losloc"))
        .output()
        .expect("bash runs")
}
