//! Every figure under `docs/` is drawn by one command from committed files and is current:
//! `docs/figures/` is `losloc reproduce --out docs`'s (checked by tests/reproduce.rs), and every
//! other `docs/*.svg` is listed in `docs/summaries/FIGURES` with the `losloc` command that draws
//! it (scripts/update-claims.sh runs them). A line is one of
//!
//! - `FIGURE plot SUMMARY ARGS...`: `losloc plot` of a committed summary of `docs/summaries/`;
//! - `FIGURE run EXPERIMENT plot ARGS...`: the shipped experiment run (`--no-timing`), then
//!   plotted (for summaries too large to commit: a map's exact per-bin state);
//! - `FIGURE design EXPERIMENT ARGS...`: `losloc design`'s `--plot`.
//!
//! This test draws each again and compares the bytes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `(figure, losloc arguments)` of each line of docs/summaries/FIGURES.
fn listed() -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(root().join("docs/summaries/FIGURES")).expect("FIGURES");
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let mut words = l.split_whitespace().map(String::from);
            let figure = words.next().expect("a figure");
            (figure, words.collect())
        })
        .collect()
}

fn losloc(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_losloc"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(out.status.success(), "losloc {args:?}: {out:?}");
    out
}

/// Draws `figure` by its line's arguments into `fresh` (scratch files in `dir`).
fn draw(args: &[String], fresh: &Path, dir: &Path) {
    let fresh = fresh.to_str().unwrap();
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    match a.as_slice() {
        ["plot", rest @ ..] => {
            let mut v = vec!["plot"];
            v.extend(rest);
            v.extend(["-o", fresh]);
            losloc(&v);
        }
        ["run", experiment, "plot", rest @ ..] => {
            let summary = dir.join("summary.json");
            let summary = summary.to_str().unwrap();
            losloc(&["run", experiment, "--quiet", "--no-timing", "-o", summary]);
            let mut v = vec!["plot", summary];
            v.extend(rest);
            v.extend(["-o", fresh]);
            losloc(&v);
        }
        ["design", experiment, rest @ ..] => {
            let doc = dir.join("design.json");
            let mut v = vec!["design", experiment];
            v.extend(rest);
            v.extend(["-o", doc.to_str().unwrap(), "--plot", fresh]);
            losloc(&v);
        }
        _ => panic!("unknown FIGURES line: {args:?}"),
    }
}

#[test]
fn every_docs_figure_is_listed_with_its_command() {
    let figures: Vec<String> = listed().into_iter().map(|(f, _)| f).collect();
    let mut on_disk: Vec<String> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .map(|n| format!("docs/{n}"))
        .collect();
    on_disk.sort();
    let mut sorted = figures.clone();
    sorted.sort();
    assert_eq!(sorted, on_disk, "docs/*.svg and docs/summaries/FIGURES");
    for (figure, args) in listed() {
        let input = &args[1];
        match args[0].as_str() {
            "plot" => assert!(
                input.starts_with("docs/summaries/") && root().join(input).is_file(),
                "{figure}: drawn from a committed summary, not {input}"
            ),
            "run" | "design" => assert!(
                input.starts_with("experiments/") && root().join(input).is_file(),
                "{figure}: drawn from a shipped experiment, not {input}"
            ),
            other => panic!("{figure}: `{other}` is not plot, run or design"),
        }
    }
}

#[test]
fn every_listed_figure_is_current() {
    let dir = tempfile::tempdir().unwrap();
    let mut stale = Vec::new();
    for (figure, args) in listed() {
        let fresh = dir.path().join("fresh.svg");
        draw(&args, &fresh, dir.path());
        let drawn = std::fs::read(&fresh).unwrap();
        let committed = std::fs::read(root().join(&figure)).unwrap();
        if drawn != committed {
            stale.push(figure);
        }
    }
    assert!(
        stale.is_empty(),
        "stale (redraw with scripts/update-claims.sh): {stale:?}"
    );
}
