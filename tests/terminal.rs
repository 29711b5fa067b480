//! `losloc run` on a terminal (a pseudo-terminal made by `script` of util-linux): the README's
//! first command shows a short report of at most 40 lines, the JSON going to `runs/NAME.json`;
//! off a terminal, or with `--json`, stdout is the JSON summary as before, with the same bytes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_losloc");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The README's first `losloc` command (the first line of a `sh` block that runs `losloc` or
/// `target/release/losloc`), without its comment, as its arguments.
fn readme_first_command() -> Vec<String> {
    let readme = std::fs::read_to_string(root().join("README.md")).expect("README.md");
    let mut in_sh = false;
    for line in readme.lines() {
        if line.starts_with("```") {
            in_sh = line == "```sh" && !in_sh;
            continue;
        }
        if !in_sh {
            continue;
        }
        let command = line.split(" #").next().unwrap_or("").trim();
        let mut words = command.split_whitespace();
        if let Some("losloc" | "target/release/losloc") = words.next() {
            return words.map(String::from).collect();
        }
    }
    panic!("README.md has no sh block running losloc");
}

/// A shell word, quoted.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Runs the binary with `args` in `dir` under a pseudo-terminal (stdout and stderr on it).
fn on_terminal(dir: &Path, args: &[&str]) -> Output {
    let mut line = quote(BIN);
    for a in args {
        line.push(' ');
        line.push_str(&quote(a));
    }
    Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .current_dir(dir)
        .env("COLUMNS", "100")
        .stdin(Stdio::null())
        .output()
        .expect("script (util-linux) runs: the terminal tests need it")
}

/// Runs the binary with `args` in `dir`, stdout a pipe.
fn piped(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN)
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .output()
        .expect("losloc runs")
}

/// The lines a terminal shows after `bytes`, non-empty ones only: a small emulation of what the
/// progress bar uses (carriage return, line feed, cursor up and down `ESC[nA`/`ESC[nB`, erase
/// line `ESC[2K`), so that a bar drawn and erased leaves nothing, as on a real terminal.
fn screen_lines(bytes: &[u8]) -> Vec<String> {
    let text = String::from_utf8_lossy(bytes);
    let mut rows: Vec<Vec<char>> = vec![Vec::new()];
    let (mut row, mut col) = (0usize, 0usize);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\n' => {
                row += 1;
                col = 0;
                if rows.len() <= row {
                    rows.push(Vec::new());
                }
            }
            '\r' => col = 0,
            '\u{1b}' if chars.peek() == Some(&'[') => {
                chars.next();
                let mut param = String::new();
                let mut last = ' ';
                for d in chars.by_ref() {
                    if ('@'..='~').contains(&d) {
                        last = d;
                        break;
                    }
                    param.push(d);
                }
                let n: usize = param.parse().unwrap_or(1);
                match last {
                    'A' => row = row.saturating_sub(n),
                    'B' => {
                        row += n;
                        while rows.len() <= row {
                            rows.push(Vec::new());
                        }
                    }
                    'K' => rows[row].clear(),
                    _ => {}
                }
            }
            c => {
                let line = &mut rows[row];
                if line.len() <= col {
                    line.resize(col + 1, ' ');
                }
                line[col] = c;
                col += 1;
            }
        }
    }
    rows.into_iter()
        .map(|r| r.into_iter().collect::<String>().trim_end().to_string())
        .filter(|l| !l.is_empty())
        .collect()
}

#[test]
fn the_terminal_emulation_erases_what_the_bar_erases() {
    let shown = screen_lines(b"bar 1\n\x1b[1A\r\x1b[2Kbar 2\n\x1b[1A\r\x1b[2Kreport\r\nend\r\n");
    assert_eq!(shown, ["report", "end"]);
}

#[test]
fn the_readme_first_command_shows_a_report_on_one_screen_and_the_json_in_runs() {
    let args = readme_first_command();
    assert_eq!(args.first().map(String::as_str), Some("run"), "{args:?}");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let dir = tempfile::tempdir().unwrap();
    let out = on_terminal(dir.path(), &args);
    assert!(out.status.success(), "{out:?}");
    let lines = screen_lines(&out.stdout);
    assert!(
        lines.len() <= 40 && lines.len() >= 8,
        "{} lines:\n{}",
        lines.len(),
        lines.join("\n")
    );
    let text = lines.join("\n");
    // The report, not data: its headline first, where the JSON went last.
    assert!(
        lines[0].starts_with("losloc run: default (<embedded default>), 10,000 trials, seed 1"),
        "{text}"
    );
    for part in [
        "converged: 9,972 of 10,000 (99.7%), mean 3.66 measurements",
        "not converged: joint_limit_exceeded 28",
        "measurement at convergence: trials",
        "p50",
        "|translation| mm",
        "|rotation| deg",
    ] {
        assert!(text.contains(part), "{part} in\n{text}");
    }
    let n = lines.len();
    assert_eq!(lines[n - 2], "summary (JSON): runs/default.json", "{text}");
    assert!(
        lines[n - 1].starts_with("(a report for people, not the summary"),
        "{text}"
    );
    assert!(
        lines.iter().all(|l| l.chars().count() <= 80),
        "80 columns:\n{text}"
    );
    assert!(!text.contains('{'), "no JSON on the terminal:\n{text}");
    // The README shows this report as it is, the wall time and rate aside.
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let shown = readme
        .split_once("```text\nlosloc run: default")
        .and_then(|(_, b)| b.split_once("\n```"))
        .map(|(b, _)| format!("losloc run: default{b}"))
        .expect("the README's report");
    let timing = |l: &&str| !l.contains(" s wall, ");
    assert_eq!(
        shown.lines().filter(timing).collect::<Vec<_>>(),
        text.lines().filter(timing).collect::<Vec<_>>(),
        "the README's report is this command's"
    );
    let json = std::fs::read_to_string(dir.path().join("runs/default.json")).expect("the JSON");
    let v: serde_json::Value = serde_json::from_str(&json).expect("a JSON summary");
    assert_eq!(v["schema_version"], 3);
    assert_eq!(v["outcomes"]["converged"], 9972);

    // Without a terminal: the JSON on stdout, and no runs/.
    let dir = tempfile::tempdir().unwrap();
    let out = piped(dir.path(), &args);
    assert!(out.status.success(), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    assert_eq!(v["outcomes"]["converged"], 9972);
    assert!(!dir.path().join("runs").exists());
}

#[test]
fn the_file_holds_the_bytes_stdout_would_and_json_or_o_dash_keeps_stdout_json() {
    let args = ["run", "--trials", "1024", "--no-timing", "--threads", "1"];
    let dir = tempfile::tempdir().unwrap();
    let piped_json = piped(dir.path(), &args).stdout;
    assert!(piped_json.starts_with(b"{\n"));
    let out = on_terminal(dir.path(), &args);
    assert!(out.status.success(), "{out:?}");
    let file = std::fs::read(dir.path().join("runs/default.json")).unwrap();
    assert_eq!(file, piped_json, "the same summary, byte for byte");
    // -q: the same file, and nothing on the terminal.
    std::fs::remove_file(dir.path().join("runs/default.json")).unwrap();
    let mut quiet = args.to_vec();
    quiet.push("-q");
    let out = on_terminal(dir.path(), &quiet);
    assert!(out.status.success(), "{out:?}");
    assert_eq!(screen_lines(&out.stdout), Vec::<String>::new());
    let file = std::fs::read(dir.path().join("runs/default.json")).unwrap();
    assert_eq!(file, piped_json, "-q: the same summary");
    // -o FILE on a terminal: the report names it; no runs/default.json is rewritten.
    std::fs::remove_file(dir.path().join("runs/default.json")).unwrap();
    let mut with_o = args.to_vec();
    with_o.extend(["-o", "mine.json"]);
    let out = on_terminal(dir.path(), &with_o);
    let lines = screen_lines(&out.stdout);
    assert!(
        lines.iter().any(|l| l == "summary (JSON): mine.json"),
        "{lines:?}"
    );
    assert_eq!(
        std::fs::read(dir.path().join("mine.json")).unwrap(),
        piped_json
    );
    assert!(!dir.path().join("runs/default.json").exists());
    // --json and -o - put the JSON on the terminal, as before.
    for flag in [["--json", ""], ["-o", "-"]] {
        let mut a = args.to_vec();
        a.extend(flag.iter().filter(|f| !f.is_empty()));
        let out = on_terminal(dir.path(), &a);
        assert!(out.status.success(), "{out:?}");
        let text = String::from_utf8_lossy(&out.stdout).replace("\r\n", "\n");
        // The JSON first (after -o -, stderr's end-of-run lines may follow it on the terminal).
        let v: serde_json::Value =
            serde_json::Deserializer::from_str(text.trim_start_matches(|c| c != '{'))
                .into_iter()
                .next()
                .expect("a value")
                .unwrap_or_else(|e| panic!("{flag:?}: JSON on the terminal: {e}"));
        assert_eq!(v["trials"], 1024);
    }
    // --json with -o is a usage error.
    let out = piped(dir.path(), &["run", "--json", "-o", "x.json"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
}

#[test]
fn a_sweep_on_a_terminal_lists_its_points_and_writes_runs_name_json() {
    let dir = tempfile::tempdir().unwrap();
    let exp = dir.path().join("tiny-sweep.toml");
    std::fs::write(
        &exp,
        "name = \"tiny-sweep\"\ntrials = 64\n[sweep]\neta = [0.01, 0.02]\n",
    )
    .unwrap();
    let exp = exp.to_str().unwrap();
    let out = on_terminal(dir.path(), &["run", exp, "--no-timing"]);
    assert!(out.status.success(), "{out:?}");
    let lines = screen_lines(&out.stdout);
    assert!(lines.len() <= 40, "{lines:?}");
    assert!(
        lines[0].starts_with("losloc run: tiny-sweep") && lines[0].contains("a sweep of 2 points"),
        "{lines:?}"
    );
    assert!(
        lines.iter().any(|l| l.trim_start().starts_with("0.01")),
        "{lines:?}"
    );
    let file = std::fs::read(dir.path().join("runs/tiny-sweep.json")).unwrap();
    assert_eq!(file, piped(dir.path(), &["run", exp, "--no-timing"]).stdout);
}

#[test]
fn a_default_folder_that_cannot_be_made_is_refused_before_the_work() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("runs"), "a file, not a folder").unwrap();
    let out = on_terminal(dir.path(), &["run", "--trials", "64"]);
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("runs: cannot make the folder for the summary") && text.contains("-o FILE"),
        "{text}"
    );
}
