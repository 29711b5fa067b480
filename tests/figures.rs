//! Every figure under `docs/` is drawn by one command from committed files and is current:
//! `docs/figures/` is `losloc reproduce --out docs`'s (checked by tests/reproduce.rs), and every
//! other `docs/*.svg` is listed in `docs/summaries/FIGURES` with the `losloc` command that draws
//! it from a committed summary of `docs/summaries/` (scripts/update-claims.sh runs them). This
//! test draws each again from the committed summary (no study is rerun) and compares the bytes.

use std::path::PathBuf;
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
        assert_eq!(args.first().map(String::as_str), Some("plot"), "{figure}");
        let input = &args[1];
        assert!(
            input.starts_with("docs/summaries/") && root().join(input).is_file(),
            "{figure}: drawn from a committed summary, not {input}"
        );
    }
}

#[test]
fn every_listed_figure_is_current() {
    let dir = tempfile::tempdir().unwrap();
    let mut stale = Vec::new();
    for (figure, args) in listed() {
        let fresh = dir.path().join("fresh.svg");
        let out = Command::new(env!("CARGO_BIN_EXE_losloc"))
            .args(&args)
            .arg("-o")
            .arg(&fresh)
            .current_dir(root())
            .output()
            .unwrap();
        assert!(out.status.success(), "{figure}: {out:?}");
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
