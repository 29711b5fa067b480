//! Every document reference in the repository points inside it: a clone on its own has every
//! page that the README, the docs, the code's comments and messages, the Python package, the
//! experiments, the tests, the scripts and the generated reports cite.
//!
//! Two kinds of reference are checked in every text file under those places:
//! - a path ending in `.md` (`docs/model.md`, `BENCHMARKS.md`, `../README.md`), optionally with a
//!   `#section`, and any path starting with `docs/`, wherever it stands (prose, a comment, a
//!   string, a markdown link's text);
//! - a markdown link's target `[text](target)` in a `.md` file (relative to that file).
//!
//! A path resolves when it exists relative to the repository root, to the file's own folder, or
//! (a bare file name such as `REPRODUCTION.md`) to `docs/`. A `#section` must be the GitHub anchor
//! of a heading of the page it points to. Paths with a placeholder (`{name}`, `*`, `DIR/`) and
//! absolute paths and URLs are not references to the repository and are skipped.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// Where references are looked for (files and folders, relative to the repository root).
const SCANNED: &[&str] = &[
    "README.md",
    "BENCHMARKS.md",
    "CHANGELOG.md",
    "CITATION.cff",
    "Cargo.toml",
    ".ci",
    "docs",
    "src",
    "python",
    "experiments",
    "tests",
    "scripts",
    "benches",
    "fuzz",
];

/// The extensions of the text files read (and `.ci/run`, which has none).
const TEXT_EXTENSIONS: &[&str] = &[
    "md", "rs", "py", "pyi", "toml", "sh", "sbatch", "cff", "txt", "yml", "yaml", "json",
];

/// Folders never read: build outputs, caches and the fuzzers' corpora.
const SKIPPED_DIRS: &[&str] = &[
    "target",
    "__pycache__",
    ".pytest_cache",
    "corpus",
    "artifacts",
];

/// Placeholder folders of command-line help and docs (`losloc reproduce --out DIR` writes
/// `DIR/REPRODUCTION.md`), not paths in the repository.
const PLACEHOLDER_PREFIXES: &[&str] = &["DIR/", "out_dir/"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn is_text(path: &Path) -> bool {
    match path.extension().and_then(|e| e.to_str()) {
        Some(ext) => TEXT_EXTENSIONS.contains(&ext),
        None => path.file_name().is_some_and(|n| n == "run"),
    }
}

fn collect(path: &Path, out: &mut Vec<PathBuf>) {
    if path.is_dir() {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if SKIPPED_DIRS.contains(&name) {
            return;
        }
        let mut entries: Vec<PathBuf> = fs::read_dir(path)
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
            .map(|e| e.expect("a directory entry").path())
            .collect();
        entries.sort();
        for e in entries {
            collect(&e, out);
        }
    } else if path.is_file() && is_text(path) {
        out.push(path.to_path_buf());
    }
}

/// The files scanned (the ones of [`SCANNED`] that exist).
fn scanned_files(root: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for s in SCANNED {
        collect(&root.join(s), &mut files);
    }
    files
}

/// A character that can be part of a referenced path.
fn path_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/' | '{' | '}' | '*' | '#')
}

/// Every maximal run of path characters in `text` that names a `.md` file or starts with
/// `docs/`, with its line number.
fn path_tokens(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            if !path_char(chars[i]) {
                i += 1;
                continue;
            }
            let start = i;
            while i < chars.len() && path_char(chars[i]) {
                i += 1;
            }
            // A URL's path (`https://host/x.md`) is not a repository path.
            let after_scheme = start >= 1 && chars[start - 1] == ':';
            let token: String = chars[start..i].iter().collect();
            let token = token.trim_end_matches('.').to_string();
            let (file, _) = split_anchor(&token);
            let md = file.ends_with(".md") && file.len() > ".md".len();
            if !after_scheme && (md || file.starts_with("docs/")) {
                found.push((n + 1, token));
            }
        }
    }
    found
}

/// Every markdown link target `[text](target)` in `text`, with its line number.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut found = Vec::new();
    let mut in_fence = false;
    for (n, line) in text.lines().enumerate() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence {
            continue;
        }
        let mut rest = line;
        while let Some(at) = rest.find("](") {
            let after = &rest[at + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].split_whitespace().next().unwrap_or("");
            found.push((n + 1, target.to_string()));
            rest = &after[end..];
        }
    }
    found
}

fn split_anchor(reference: &str) -> (&str, Option<&str>) {
    match reference.split_once('#') {
        Some((file, anchor)) => (file, Some(anchor)),
        None => (reference, None),
    }
}

/// A reference that is not a path in the repository: a URL, an e-mail, an absolute path, a
/// placeholder.
fn not_a_repository_path(file: &str) -> bool {
    file.contains("://")
        || file.starts_with("mailto:")
        || file.starts_with('/')
        || file.contains(['{', '}', '*'])
        || PLACEHOLDER_PREFIXES.iter().any(|p| file.starts_with(p))
}

/// The GitHub anchors of a markdown page's headings (lower case, punctuation dropped, spaces as
/// hyphens, `-1`, `-2` for repeats).
fn anchors(page: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    let mut in_fence = false;
    for line in page.lines() {
        if line.trim_start().starts_with("```") {
            in_fence = !in_fence;
            continue;
        }
        if in_fence || !line.starts_with('#') {
            continue;
        }
        let title = line.trim_start_matches('#');
        if !title.starts_with(' ') {
            continue;
        }
        let slug: String = title
            .trim()
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        let mut unique = slug.clone();
        let mut k = 1;
        while seen.contains(&unique) {
            unique = format!("{slug}-{k}");
            k += 1;
        }
        seen.insert(unique);
    }
    seen
}

/// Where `file` (a reference written in `from`) lies, if it exists.
fn resolve(root: &Path, from: &Path, file: &str) -> Option<PathBuf> {
    let dir = from.parent().unwrap_or(root);
    let mut candidates = vec![root.join(file), dir.join(file)];
    if !file.contains('/') {
        candidates.push(root.join("docs").join(file));
    }
    candidates.into_iter().find(|p| p.exists())
}

/// What is wrong with one reference, if anything.
fn check(root: &Path, from: &Path, reference: &str) -> Option<String> {
    let (file, anchor) = split_anchor(reference);
    if not_a_repository_path(file) {
        return None;
    }
    let target = if file.is_empty() {
        from.to_path_buf() // `#section` of the page itself
    } else {
        match resolve(root, from, file) {
            Some(p) => p,
            None => return Some(format!("`{file}` does not exist in the repository")),
        }
    };
    let anchor = anchor.filter(|a| !a.is_empty())?;
    if target.extension().is_some_and(|e| e == "md") {
        let page = fs::read_to_string(&target).ok()?;
        if !anchors(&page).contains(anchor) {
            return Some(format!(
                "`{}` has no section `#{anchor}`",
                target.strip_prefix(root).unwrap_or(&target).display()
            ));
        }
    }
    None
}

/// Every dangling reference of the files under `root`, as `path:line: reference: why`.
fn dangling(root: &Path) -> Vec<String> {
    let mut problems = Vec::new();
    for path in scanned_files(root) {
        let Ok(text) = fs::read_to_string(&path) else {
            continue;
        };
        let mut refs: BTreeSet<(usize, String)> = path_tokens(&text).into_iter().collect();
        if path.extension().is_some_and(|e| e == "md") {
            refs.extend(link_targets(&text));
        }
        for (line, reference) in refs {
            if let Some(why) = check(root, &path, &reference) {
                let shown = path.strip_prefix(root).unwrap_or(&path).display();
                problems.push(format!("{shown}:{line}: {reference}: {why}"));
            }
        }
    }
    problems
}

#[test]
fn every_reference_points_inside_the_repository() {
    let problems = dangling(&root());
    assert!(
        problems.is_empty(),
        "{} reference(s) to files or sections the repository does not have:\n{}",
        problems.len(),
        problems.join("\n")
    );
}

#[test]
fn the_scan_reads_the_places_it_names() {
    // The places the issue names are all read, and hold references that resolve: the test above
    // cannot pass by reading nothing.
    let root = root();
    let files = scanned_files(&root);
    let rel: Vec<String> = files
        .iter()
        .map(|p| p.strip_prefix(&root).unwrap().display().to_string())
        .collect();
    for expected in [
        "README.md",
        "docs/model.md",
        "docs/mechanisms.md",
        "docs/REPRODUCTION.md",
        "src/commands/reproduce/text.rs",
        "src/pprs/mod.rs",
        "python/tests/test_hexapod.py",
        "experiments/paper-b1.toml",
        "tests/table1.rs",
        "scripts/slurm/README.md",
    ] {
        assert!(rel.iter().any(|r| r == expected), "{expected} not scanned");
    }
    let readme = fs::read_to_string(root.join("README.md")).unwrap();
    let refs: Vec<String> = path_tokens(&readme).into_iter().map(|(_, r)| r).collect();
    assert!(refs.iter().any(|r| r == "docs/model.md"), "{refs:?}");
    assert!(link_targets(&readme)
        .iter()
        .any(|(_, t)| t == "docs/mechanisms.md#adding-a-mechanism"));
}

#[test]
fn a_dangling_reference_is_reported() {
    // A small tree with good references and bad ones of each kind. The bad names are built at
    // run time (`{md}`), so that this file's own text holds no dangling reference.
    let md = ".md";
    let dir = tempfile::tempdir().unwrap();
    let root = dir.path();
    fs::create_dir_all(root.join("docs")).unwrap();
    fs::create_dir_all(root.join("src")).unwrap();
    let page = "# The model\n\n## Frames\n\n```text\n## Units\n```\n";
    fs::write(root.join(format!("docs/model{md}")), page).unwrap();
    let readme = format!(
        "See [the model](docs/model{md}#frames) and `docs/model{md}`.\n\
         Also [gone](docs/gone{md}), `shared/MODEL{md}` and [a section](docs/model{md}#units).\n\
         Not references: https://example.org/x{md}, `DIR/REPRODUCTION{md}`, `docs/{{name}}.svg`.\n"
    );
    fs::write(root.join(format!("README{md}")), readme).unwrap();
    let lib = format!("//! Frames of `MODEL{md}`; see docs/model{md} and docs/figures/.\n");
    fs::write(root.join("src/lib.rs"), lib).unwrap();
    let problems = dangling(root);
    let expect = [
        format!("README{md}:2: docs/gone{md}: `docs/gone{md}` does not exist in the repository"),
        format!(
            "README{md}:2: shared/MODEL{md}: `shared/MODEL{md}` does not exist in the repository"
        ),
        format!("README{md}:2: docs/model{md}#units: `docs/model{md}` has no section `#units`"),
        format!("src/lib.rs:1: MODEL{md}: `MODEL{md}` does not exist in the repository"),
        "src/lib.rs:1: docs/figures/: `docs/figures/` does not exist in the repository".to_string(),
    ];
    for e in &expect {
        assert!(
            problems.iter().any(|p| p == e),
            "missing {e:?} in {problems:#?}"
        );
    }
    assert_eq!(problems.len(), expect.len(), "{problems:#?}");
}

#[test]
fn anchors_follow_github() {
    let page =
        "# losloc\n## The paper's column order\n## 5. The Table 1 motion (no paper numbers)\n\
                ```text\n# not a heading\n```\n## Frames\n## Frames\n";
    let a = anchors(page);
    for want in [
        "losloc",
        "the-papers-column-order",
        "5-the-table-1-motion-no-paper-numbers",
        "frames",
        "frames-1",
    ] {
        assert!(a.contains(want), "{want} not in {a:?}");
    }
    assert!(!a.contains("not-a-heading"));
}
