//! Outputs as a user meets them: every destination is checked before the work (exit 2, naming
//! the flag and the path), an output is never an input or another output (however the path is
//! spelled: `./` forms, symbolic links, hard links), regular files are replaced atomically (a
//! symlink's target, not the link), FIFOs and devices are written through and stay what they
//! are, stdout's broken pipe ends quietly with 141 and its other errors are exit 1, and `check`
//! refuses exactly the damaged summaries `merge` refuses.

mod common;

use std::collections::BTreeMap;
use std::io::Read;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use proptest::prelude::*;

/// The experiment the tests run: the default one, a few trials.
const TRIALS: &str = "20";

fn s(p: &Path) -> String {
    p.to_str().expect("tempdir paths are UTF-8").to_owned()
}

fn bin() -> PathBuf {
    assert_cmd::cargo::cargo_bin("losloc")
}

/// `losloc args...` in `dir`.
fn losloc_in(dir: &Path, args: &[&str]) -> std::process::Output {
    let mut c = common::losloc();
    c.current_dir(dir).args(args);
    c.output().expect("losloc runs")
}

/// The first line of stderr.
fn first_line(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr)
        .lines()
        .next()
        .unwrap_or("")
        .to_owned()
}

/// Requires exit status `code` and a first stderr line starting with `start`; no panic.
fn expect(out: &std::process::Output, code: i32, start: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(code), "stderr:\n{stderr}");
    assert!(
        first_line(out).starts_with(start),
        "want a first line starting {start:?}, got:\n{stderr}"
    );
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// Every entry of `dir` (name -> (kind, content or link target)), to compare before and after.
fn snapshot(dir: &Path) -> BTreeMap<String, (String, Vec<u8>)> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let e = e.unwrap();
        let p = e.path();
        let meta = std::fs::symlink_metadata(&p).unwrap();
        let ft = meta.file_type();
        let v = if ft.is_symlink() {
            (
                "link".into(),
                s(&std::fs::read_link(&p).unwrap()).into_bytes(),
            )
        } else if ft.is_file() {
            (
                format!("file ino {}", meta.ino()),
                std::fs::read(&p).unwrap(),
            )
        } else if ft.is_dir() {
            ("dir".into(), Vec::new())
        } else if ft.is_fifo() {
            ("fifo".into(), Vec::new())
        } else {
            ("other".into(), Vec::new())
        };
        m.insert(e.file_name().to_string_lossy().into_owned(), v);
    }
    m
}

/// A folder with `in.toml` (the default experiment) and `s.json` (its summary, 20 trials).
fn fixture() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        common::repo_path("experiments/default.toml"),
        dir.path().join("in.toml"),
    )
    .unwrap();
    let out = losloc_in(
        dir.path(),
        &[
            "run",
            "in.toml",
            "--trials",
            TRIALS,
            "--no-timing",
            "-o",
            "s.json",
        ],
    );
    expect(&out, 0, "");
    dir
}

/// Runs a command that must be refused with exit 2 and `start`, and leave `dir` as it was.
fn refused_unchanged(dir: &Path, args: &[&str], start: &str) {
    let before = snapshot(dir);
    let out = losloc_in(dir, args);
    expect(&out, 2, start);
    assert_eq!(snapshot(dir), before, "losloc {args:?} changed {dir:?}");
}

#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let d = fixture();
    let dir = d.path();
    std::os::unix::fs::symlink("in.toml", dir.join("link.toml")).unwrap();
    std::fs::hard_link(dir.join("s.json"), dir.join("hard.json")).unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", "in.toml", "--trials", "5", "-o", "in.toml"],
            "Error: -o in.toml: is also the input in.toml",
        ),
        (
            &[
                "run",
                "in.toml",
                "--trials",
                "5",
                "--trials-out",
                "./in.toml",
            ],
            "Error: --trials-out ./in.toml: is also the input in.toml",
        ),
        (
            &["run", "in.toml", "--trials", "5", "-o", "link.toml"],
            "Error: -o link.toml: is also the input in.toml",
        ),
        (
            &["merge", "s.json", "-o", "hard.json"],
            "Error: -o hard.json: is also the input s.json",
        ),
        (
            &["plot", "s.json", "-o", "s.json"],
            "Error: -o s.json: is also the input s.json",
        ),
        (
            &[
                "trial",
                "--from-experiment",
                "in.toml",
                "--index",
                "0",
                "-o",
                "in.toml",
            ],
            "Error: -o in.toml: is also the input in.toml",
        ),
    ];
    for (args, start) in cases {
        refused_unchanged(dir, args, start);
    }
}

#[test]
fn two_outputs_that_are_one_file_are_refused() {
    let d = fixture();
    let dir = d.path();
    refused_unchanged(
        dir,
        &[
            "run",
            "in.toml",
            "--trials",
            "5",
            "-o",
            "./x",
            "--trials-out",
            "x",
        ],
        "Error: -o ./x and --trials-out x: the same file",
    );
    refused_unchanged(
        dir,
        &[
            "trial",
            "--desired",
            "9,306,-10,-5,7,-2",
            "--plot",
            "x.svg",
            "-o",
            "x.svg",
        ],
        "Error: -o x.svg and --plot x.svg: the same file",
    );
    std::os::unix::fs::symlink("s.json", dir.join("l.json")).unwrap();
    refused_unchanged(
        dir,
        &[
            "run",
            "in.toml",
            "--trials",
            "5",
            "-o",
            "s.json",
            "--trials-out",
            "l.json",
        ],
        "Error: -o s.json and --trials-out l.json: the same file",
    );
}

#[test]
fn destinations_are_checked_before_the_work() {
    let d = fixture();
    let dir = d.path();
    std::fs::create_dir(dir.join("sub")).unwrap();
    std::fs::create_dir(dir.join("clash")).unwrap();
    std::fs::write(dir.join("clash/figures"), b"a file where the figures go").unwrap();
    let long = "n".repeat(300);
    let started = std::time::Instant::now();
    // Ten million trials: were the destination checked at the end, this would take minutes.
    let big = ["run", "in.toml", "--trials", "10000000", "-q"];
    let with = |extra: &[&str]| -> Vec<String> {
        big.iter().chain(extra).map(|s| s.to_string()).collect()
    };
    let cases: Vec<(Vec<String>, String)> = vec![
        (
            with(&["-o", "newdir/"]),
            "Error: -o newdir/: names a folder".into(),
        ),
        (with(&["-o", "sub"]), "Error: -o sub: is a directory".into()),
        (
            with(&["-o", "missing/x.json"]),
            "Error: -o missing/x.json: folder missing does not exist".into(),
        ),
        (
            with(&["--trials-out", "s.json/x"]),
            "Error: --trials-out s.json/x: s.json is not a folder".into(),
        ),
        (
            with(&["-o", &long]),
            format!("Error: -o {long}: file name too long (300 bytes, at most 255)"),
        ),
        (
            vec![
                "merge".into(),
                "s.json".into(),
                "-o".into(),
                "missing/m.json".into(),
            ],
            "Error: -o missing/m.json: folder missing does not exist".into(),
        ),
        (
            vec!["plot".into(), "s.json".into(), "-o".into(), "sub/".into()],
            "Error: -o sub/: is a directory".into(),
        ),
        (
            vec![
                "trial".into(),
                "--desired".into(),
                "9,306,-10,-5,7,-2".into(),
                "--plot".into(),
                "missing/p.svg".into(),
            ],
            "Error: --plot missing/p.svg: folder missing does not exist".into(),
        ),
        (
            vec![
                "trial".into(),
                "--desired".into(),
                "9,306,-10,-5,7,-2".into(),
                "-o".into(),
                "sub".into(),
            ],
            "Error: -o sub: is a directory".into(),
        ),
        (
            vec!["reproduce".into(), "--out".into(), "s.json".into()],
            "Error: --out s.json: is not a folder".into(),
        ),
        (
            vec!["reproduce".into(), "--out".into(), "missing/docs".into()],
            "Error: --out missing/docs: folder missing does not exist".into(),
        ),
        (
            vec!["reproduce".into(), "--out".into(), "clash".into()],
            "Error: --out clash: clash/figures is not a folder".into(),
        ),
    ];
    for (args, start) in &cases {
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        refused_unchanged(dir, &argv, start);
    }
    assert!(
        started.elapsed().as_secs() < 60,
        "refusals took {:?}: the work ran first",
        started.elapsed()
    );
}

/// `cmd` run as the unprivileged user `nobody`, or `None` (with the reason printed) without
/// setpriv.
fn as_nobody(args: &[&str], dir: &Path) -> Option<std::process::Output> {
    if Command::new("setpriv").arg("--version").output().is_err() {
        println!("skipped: setpriv is not installed");
        return None;
    }
    let out = Command::new("setpriv")
        .args(["--reuid=nobody", "--regid=nogroup", "--clear-groups"])
        .arg(bin())
        .args(args)
        .current_dir(dir)
        .output()
        .expect("setpriv runs");
    Some(out)
}

#[test]
fn a_folder_that_cannot_be_written_in_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    // Readable and searchable by all, writable only by its owner (root in CI).
    let locked = dir.path().join("locked");
    std::fs::create_dir(&locked).unwrap();
    let mut perm = std::fs::metadata(dir.path()).unwrap().permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o755);
    std::fs::set_permissions(dir.path(), perm.clone()).unwrap();
    std::fs::set_permissions(&locked, perm).unwrap();
    let target = s(&locked.join("x.json"));
    let Some(out) = as_nobody(
        &["run", "--trials", "10000000", "-q", "-o", &target],
        dir.path(),
    ) else {
        return;
    };
    if out.status.code() == Some(0) {
        // Not refused: the user could write there after all (not root, or no user nobody).
        println!("skipped: nobody can write in {}", locked.display());
        return;
    }
    expect(&out, 2, &format!("Error: -o {target}: cannot write in "));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("Permission denied"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(common::dir_entries(&locked), Vec::<String>::new());
}

#[test]
fn a_symlink_keeps_being_a_link_and_its_target_is_replaced() {
    let d = fixture();
    let dir = d.path();
    std::fs::write(dir.join("target.json"), b"old").unwrap();
    std::os::unix::fs::symlink("target.json", dir.join("link.json")).unwrap();
    std::os::unix::fs::symlink("new.json", dir.join("dangling.json")).unwrap();
    for link in ["link.json", "dangling.json"] {
        let out = losloc_in(dir, &["merge", "s.json", "-o", link]);
        expect(&out, 0, "");
        let meta = std::fs::symlink_metadata(dir.join(link)).unwrap();
        assert!(meta.file_type().is_symlink(), "{link} is no longer a link");
    }
    for target in ["target.json", "new.json"] {
        let merged = std::fs::read(dir.join(target)).unwrap();
        let text = String::from_utf8(merged).unwrap();
        assert!(text.contains("\"schema_version\""), "{target}: {text}");
    }
    // No temporary file left.
    assert!(
        common::dir_entries(dir)
            .iter()
            .all(|n| !n.starts_with(".losloc-")),
        "{:?}",
        common::dir_entries(dir)
    );
}

#[test]
fn a_fifo_is_written_through_and_stays_a_fifo() {
    let d = fixture();
    let dir = d.path();
    let want = std::fs::read_to_string(dir.join("s.json")).unwrap();
    for (flag, extra) in [("-o", None), ("--trials-out", Some("rows.csv"))] {
        let fifo = dir.join("fifo");
        let _ = std::fs::remove_file(&fifo);
        let status = Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(status.success());
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || {
                let mut got = Vec::new();
                std::fs::File::open(&fifo)
                    .unwrap()
                    .read_to_end(&mut got)
                    .unwrap();
                got
            })
        };
        let mut args = vec!["run", "in.toml", "--trials", TRIALS, "--no-timing"];
        match extra {
            None => args.extend(["-o", "fifo"]),
            Some(summary) => args.extend(["-o", summary, flag, "fifo"]),
        }
        let out = losloc_in(dir, &args);
        expect(&out, 0, "");
        let got = String::from_utf8(reader.join().unwrap()).unwrap();
        let ft = std::fs::symlink_metadata(&fifo).unwrap().file_type();
        assert!(ft.is_fifo(), "{flag} fifo: no longer a FIFO");
        if extra.is_none() {
            assert_eq!(got, want, "the reader got another summary");
        } else {
            assert_eq!(got.lines().count(), 21, "header and 20 rows:\n{got}");
        }
    }
}

/// A character device made with mknod in `dir` (root only): `None`, with the reason printed,
/// where it cannot be made.
fn char_device(dir: &Path, name: &str, major: u32, minor: u32) -> Option<PathBuf> {
    let p = dir.join(name);
    let ok = Command::new("mknod")
        .arg(&p)
        .args(["c", &major.to_string(), &minor.to_string()])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        println!("skipped: cannot mknod {} (not root?)", p.display());
        return None;
    }
    Some(p)
}

#[test]
fn a_character_device_is_written_through_and_stays_a_device() {
    let d = fixture();
    let dir = d.path();
    let (Some(null), Some(full)) = (
        char_device(dir, "null", 1, 3),
        char_device(dir, "full", 1, 7),
    ) else {
        return;
    };
    let out = losloc_in(dir, &["merge", "s.json", "-o", "null"]);
    expect(&out, 0, "");
    // Two outputs to one character device are allowed (it keeps nothing).
    let out = losloc_in(
        dir,
        &[
            "run",
            "in.toml",
            "--trials",
            "5",
            "-o",
            "null",
            "--trials-out",
            "null",
        ],
    );
    expect(&out, 0, "");
    let out = losloc_in(dir, &["merge", "s.json", "-o", "full"]);
    expect(
        &out,
        1,
        "Error: -o full: cannot write: No space left on device",
    );
    for p in [&null, &full] {
        let ft = std::fs::symlink_metadata(p).unwrap().file_type();
        assert!(ft.is_char_device(), "{} is no longer a device", p.display());
    }
    // stdout on a full device: exit 1 with a message, no panic.
    let out = Command::new(bin())
        .args(["trial", "--desired", "9,306,-10,-5,7,-2"])
        .stdout(std::fs::File::create(&full).unwrap())
        .output()
        .unwrap();
    expect(
        &out,
        1,
        "Error: stdout: cannot write: No space left on device",
    );
}

/// `losloc args` with its stdout a pipe whose reader is gone before the command starts (closed
/// before the spawn, so however fast the command writes, no write ever finds a reader).
fn into_closed_pipe(dir: &Path, args: &[&str]) -> std::process::Output {
    use std::os::fd::{FromRawFd, OwnedFd};
    let mut fds = [0; 2];
    // SAFETY: `fds` has room for the two descriptors `pipe` writes.
    assert_eq!(unsafe { libc::pipe(fds.as_mut_ptr()) }, 0, "pipe()");
    // SAFETY: both descriptors were just opened by `pipe` and are owned here alone.
    let (reader, writer) = unsafe { (OwnedFd::from_raw_fd(fds[0]), OwnedFd::from_raw_fd(fds[1])) };
    drop(reader);
    Command::new(bin())
        .args(args)
        .current_dir(dir)
        .stdout(Stdio::from(writer))
        .stderr(Stdio::piped())
        .output()
        .unwrap()
}

#[test]
fn a_broken_pipe_ends_quietly_with_141() {
    let d = fixture();
    let dir = d.path();
    for args in [
        &["run", "in.toml", "--trials", "200", "-q"][..],
        &["merge", "s.json"],
        &["check", "s.json", "--against", "s.json"],
        &["trial", "--desired", "9,306,-10,-5,7,-2"],
        &[
            "run",
            "in.toml",
            "--trials",
            "200",
            "-q",
            "-o",
            "x.json",
            "--trials-out",
            "-",
        ],
    ] {
        let out = into_closed_pipe(dir, args);
        assert_eq!(
            out.status.code(),
            Some(141),
            "losloc {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            out.stderr.is_empty(),
            "losloc {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    // The summary of a run whose trial rows went nowhere is not written either.
    assert!(!dir.join("x.json").exists());
}

#[test]
fn a_closed_stdout_is_refused_before_the_work() {
    let d = fixture();
    let dir = d.path();
    for cmd in [
        "\"$0\" run in.toml --trials 10000000 -q >&-",
        "\"$0\" merge s.json >&-",
        "\"$0\" check s.json --against s.json >&-",
    ] {
        let out = Command::new("sh")
            .args(["-c", cmd])
            .arg(bin())
            .current_dir(dir)
            .output()
            .unwrap();
        expect(&out, 2, "Error: stdout: closed");
    }
    // With -o, a run does not need stdout.
    let out = Command::new("sh")
        .args(["-c", "\"$0\" run in.toml --trials 5 -q -o y.json >&-"])
        .arg(bin())
        .current_dir(dir)
        .output()
        .unwrap();
    expect(&out, 0, "");
    assert!(dir.join("y.json").exists());
}

// ---- check reads summaries as merge does -------------------------------------------------------

/// One damage to a summary's text: its name and the edit (`None` where it does not apply).
type Damage = (&'static str, fn(&str) -> Option<String>);

fn replace_first(text: &str, from: &str, to: &str) -> Option<String> {
    text.contains(from).then(|| text.replacen(from, to, 1))
}

/// Every kind of damage: each count, each hash, a statistic, the echo, truncation, duplicates.
const DAMAGES: &[Damage] = &[
    ("converged count", |t| {
        let v: serde_json::Value = serde_json::from_str(t).ok()?;
        let n = v["outcomes"]["converged"].as_u64()?;
        replace_first(
            t,
            &format!("\"converged\": {n},"),
            &format!("\"converged\": {},", n + 2),
        )
    }),
    ("trials", |t| {
        replace_first(
            t,
            &format!("\"trials\": {TRIALS},\n  \"outcomes\""),
            "\"trials\": 21,\n  \"outcomes\"",
        )
    }),
    ("experiment_hash", |t| {
        let v: serde_json::Value = serde_json::from_str(t).ok()?;
        let h = v["experiment_hash"].as_str()?;
        let mut other = h.to_string();
        let last = if other.pop()? == '0' { '1' } else { '0' };
        other.push(last);
        replace_first(t, h, &other)
    }),
    ("echoed eta, hash left alone", |t| {
        replace_first(t, "\"eta\": 0.02", "\"eta\": 0.5")
    }),
    ("iterations.mean", |t| {
        replace_first(t, "\"mean\": ", "\"mean\": 1")
    }),
    ("truncated", |t| Some(t[..t.len() / 2].to_string())),
    ("duplicate key", |t| {
        replace_first(
            t,
            "\"outcomes\": {",
            "\"outcomes\": {\n    \"converged\": 0,",
        )
    }),
    ("schema_version", |t| {
        replace_first(t, "\"schema_version\": 4", "\"schema_version\": 3")
    }),
];

#[test]
fn check_and_merge_refuse_the_same_damaged_summaries() {
    let d = fixture();
    let dir = d.path();
    let text = std::fs::read_to_string(dir.join("s.json")).unwrap();
    for (name, damage) in DAMAGES {
        let bad = damage(&text).unwrap_or_else(|| panic!("damage {name} does not apply"));
        assert_ne!(bad, text, "{name}");
        std::fs::write(dir.join("bad.json"), &bad).unwrap();
        let merged = losloc_in(dir, &["merge", "bad.json"]);
        assert_eq!(
            merged.status.code(),
            Some(2),
            "merge of {name}: {}",
            first_line(&merged)
        );
        let line = first_line(&merged);
        assert!(line.starts_with("Error: bad.json: "), "{name}: {line}");
        let checked = losloc_in(dir, &["check", "bad.json", "--against", "s.json"]);
        expect(&checked, 2, &line);
        assert!(
            checked.stdout.is_empty(),
            "{name}: a verdict on a damaged file"
        );
        let against = losloc_in(dir, &["check", "s.json", "--against", "bad.json"]);
        expect(&against, 2, &line);
        let plotted = losloc_in(dir, &["plot", "bad.json", "-o", "p.svg"]);
        expect(&plotted, 2, &line);
        assert!(!dir.join("p.svg").exists());
    }
    // The undamaged file passes all three.
    expect(
        &losloc_in(dir, &["check", "s.json", "--against", "s.json"]),
        0,
        "",
    );
}

#[test]
fn a_trial_report_is_told_apart_from_a_summary() {
    let d = fixture();
    let dir = d.path();
    let out = losloc_in(
        dir,
        &[
            "trial",
            "--desired",
            "9,306,-10,-5,7,-2",
            "--json",
            "-o",
            "t.json",
        ],
    );
    expect(&out, 0, "");
    let want = "Error: t.json: a trial report (`losloc trial --json`), not a summary";
    expect(&losloc_in(dir, &["merge", "t.json"]), 2, want);
    expect(
        &losloc_in(dir, &["check", "t.json", "--against", "s.json"]),
        2,
        want,
    );
    expect(&losloc_in(dir, &["plot", "t.json", "-o", "p.svg"]), 2, want);
}

// ---- aliases, at random -----------------------------------------------------------------------

/// How an alias of a file is spelled.
#[derive(Clone, Copy, Debug)]
enum Spelling {
    Same,
    DotSlash,
    ThroughFolder,
    Symlink,
    HardLink,
}

fn spelling() -> impl Strategy<Value = Spelling> {
    prop_oneof![
        Just(Spelling::Same),
        Just(Spelling::DotSlash),
        Just(Spelling::ThroughFolder),
        Just(Spelling::Symlink),
        Just(Spelling::HardLink),
    ]
}

/// A name in `dir` for the file `name`, spelled so.
fn alias(dir: &Path, name: &str, how: Spelling, n: usize) -> String {
    match how {
        Spelling::Same => name.to_string(),
        Spelling::DotSlash => format!("./{name}"),
        Spelling::ThroughFolder => format!("sub/../{name}"),
        Spelling::Symlink => {
            let l = format!("sym{n}-{name}");
            std::os::unix::fs::symlink(name, dir.join(&l)).unwrap();
            l
        }
        Spelling::HardLink => {
            let l = format!("hard{n}-{name}");
            match std::fs::hard_link(dir.join(name), dir.join(&l)) {
                Ok(()) => l,
                // A file not yet made has no hard link: spell it the same.
                Err(_) => name.to_string(),
            }
        }
    }
}

/// The commands, each with its input, and its output flags.
const COMMANDS: &[(&str, &str, &[&str])] = &[
    ("run", "in.toml", &["-o", "--trials-out"]),
    ("merge", "s.json", &["-o"]),
    ("plot", "s.json", &["-o"]),
    ("trial", "in.toml", &["-o", "--plot"]),
];

proptest! {
    #![proptest_config(common::proptest_config("proptest-regressions/outputs.txt", 24))]

    /// Some outputs alias the input (or two outputs alias a new file): the command refuses
    /// before running, and nothing in the folder changes.
    #[test]
    fn aliased_outputs_are_refused_and_nothing_changes(
        which in 0..COMMANDS.len(),
        aliases_input in proptest::collection::vec(any::<bool>(), 2),
        spellings in proptest::collection::vec(spelling(), 2),
    ) {
        let (cmd, input, flags) = COMMANDS[which];
        let d = fixture();
        let dir = d.path();
        std::fs::create_dir(dir.join("sub")).unwrap();
        let mut args: Vec<String> = vec![cmd.into()];
        match cmd {
            "trial" => args.extend(["--from-experiment".into(), input.into(), "--index".into(), "0".into()]),
            "run" => args.extend([input.into(), "--trials".into(), "5".into()]),
            _ => args.push(input.into()),
        }
        // Each output aliases the input, or else a new file `new.out` shared by all such outputs.
        let mut any_alias = false;
        let mut new_outputs = 0;
        for (i, flag) in flags.iter().enumerate() {
            // plot's one output aliases its input always.
            let to_input = aliases_input[i] || cmd == "plot";
            let target = if to_input { input } else { "new.out" };
            new_outputs += usize::from(!to_input);
            any_alias |= to_input;
            args.extend([flag.to_string(), alias(dir, target, spellings[i], i)]);
        }
        prop_assume!(any_alias || new_outputs >= 2);
        let before = snapshot(dir);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = losloc_in(dir, &argv);
        let line = first_line(&out);
        prop_assert_eq!(out.status.code(), Some(2), "losloc {:?}: {}", argv, line);
        prop_assert!(
            line.contains("is also the input") || line.contains("the same file"),
            "losloc {:?}: {}", argv, line
        );
        prop_assert_eq!(snapshot(dir), before, "losloc {:?} changed the folder", argv);
    }
}

// ---- the PSD's front ----------------------------------------------------------------------------

/// With the source 10 mm in front of the PSD at home, a desired pose at y = -5 puts the PSD on the
/// source's other side: every ray meets its back face. Such a trial is a miss, counted under its
/// own detail (merged like every other count), never a convergence on readings from behind.
#[test]
fn the_psd_is_not_read_from_behind() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bf.toml"),
        "name = \"back-face\"\nseed = 1\n[mechanism]\nsource_distance_mm = 10\n\
         [poses]\nsource = \"cases\"\nrepeats = 3\ncases = [\n\
         { start = [0, 10, 0, 0, 0, 0], desired = [1, 5, 0, 0, 0, 0] },\n\
         { start = [0, 10, 0, 0, 0, 0], desired = [0, -5, 0, 0, 0, 0] },\n]\n",
    )
    .unwrap();
    let out = losloc_in(
        dir.path(),
        &["run", "bf.toml", "-q", "--no-timing", "-o", "s.json"],
    );
    expect(&out, 0, "");
    let text = std::fs::read_to_string(dir.path().join("s.json")).unwrap();
    let v = common::parse_json(&text);
    // The first case is read from the front and converges; the second only from behind.
    assert_eq!(v["outcomes"]["converged"], 3, "{}", v["outcomes"]);
    assert_eq!(v["outcomes"]["psd_miss"], 3, "{}", v["outcomes"]);
    assert_eq!(
        v["outcome_details"]["psd_back_face"], 3,
        "{}",
        v["outcome_details"]
    );
    // The new count survives merge's re-derivation and check's identical mode.
    let merged = losloc_in(dir.path(), &["merge", "s.json", "-o", "m.json"]);
    expect(&merged, 0, "");
    let m = common::parse_json(&std::fs::read_to_string(dir.path().join("m.json")).unwrap());
    assert_eq!(m["outcome_details"], v["outcome_details"]);
    expect(
        &losloc_in(dir.path(), &["check", "m.json", "--against", "s.json"]),
        0,
        "",
    );
    let trial = losloc_in(
        dir.path(),
        &["trial", "--from-experiment", "bf.toml", "--index", "3"],
    );
    expect(&trial, 0, "");
    let table = String::from_utf8_lossy(&trial.stdout);
    assert!(
        table.contains("outcome: psd_miss: measurement 1: ray 1 met the PSD's back face"),
        "{table}"
    );
}
