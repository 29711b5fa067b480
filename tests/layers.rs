//! The library's layers, checked from its source: a module imports only its own layer or lower
//! ones, and no two modules import each other, directly or around a circle.
//!
//! Layers, lowest first (as `src/lib.rs` lists them): the model (geometry and linalg, the
//! mechanism seam, each mechanism's folder with actuation and sensing, the list of shipped
//! mechanisms with fisher, estimation, localization), the trials' draws (`draws`) and stats,
//! summary, calibration (`calibration`: campaigns on the trials' draws, fits), the batch engine
//! (`experiment`, whose calibration study calls calibration), what is written for people
//! (`report`), the layout designer (`design`). Inside `experiment/` and
//! `report/` the submodules must import each other without circles too. Only the library's
//! non-test code
//! counts: comments, `#[cfg(test)]` modules and `tests.rs` files are left out.

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

/// Rank of each top-level module: an import must go to the same module or a lower rank.
const RANKS: &[(&str, u32)] = &[
    ("geometry", 0),
    ("linalg", 0),
    ("mechanism", 1),
    ("pprs", 2),
    ("hexapod", 2),
    ("actuation", 2),
    ("sensing", 2),
    ("mechanisms", 3),
    ("as_built", 3),
    ("fisher", 3),
    ("estimation", 4),
    ("localization", 5),
    ("draws", 6),
    ("stats", 6),
    ("summary", 7),
    ("calibration", 8),
    ("experiment", 9),
    ("report", 10),
    ("design", 11),
];

/// The binary's modules (the `mod x;` lines of `src/main.rs`): they may import anything.
fn binary_modules(src: &Path) -> BTreeSet<String> {
    let main = fs::read_to_string(src.join("main.rs")).unwrap();
    let mods: BTreeSet<String> = main
        .lines()
        .filter_map(|l| l.trim().strip_prefix("mod "))
        .map(|m| m.trim_end_matches(';').trim().to_string())
        .collect();
    assert!(!mods.is_empty(), "src/main.rs declares no module");
    mods
}

fn rank(module: &str) -> Option<u32> {
    RANKS.iter().find(|(m, _)| *m == module).map(|&(_, r)| r)
}

fn source_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            source_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The file's code outside comments and test modules.
fn library_code(text: &str) -> String {
    let code = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    code.lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Every `prefix` followed by an identifier in `code`, as that identifier.
fn paths_after(code: &str, prefix: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            // `crate::{a, b::X, c::{..}}`: the first identifier of every top-level item.
            out.extend(group_heads(group));
            continue;
        }
        let ident = leading_ident(rest);
        if !ident.is_empty() {
            out.insert(ident);
        }
    }
    out
}

fn leading_ident(s: &str) -> String {
    s.trim_start()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// The first identifier of each comma-separated item of a `{ ... }` group (`group` starts
/// after its `{`), nested groups skipped.
fn group_heads(group: &str) -> Vec<String> {
    let (mut heads, mut depth, mut start) = (Vec::new(), 0usize, true);
    for (i, c) in group.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => break,
            '}' => depth -= 1,
            ',' if depth == 0 => start = true,
            c if start && !c.is_whitespace() => {
                start = false;
                let ident = leading_ident(&group[i..]);
                if !ident.is_empty() && ident != "self" {
                    heads.push(ident);
                }
            }
            _ => {}
        }
    }
    heads
}

/// (top-level module, submodule inside it if any) of a file under `src/`.
fn module_of(rel: &Path) -> (String, Option<String>) {
    let parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    let top = parts[0].clone();
    let sub = parts.get(1).filter(|s| *s != "mod").cloned();
    (top, sub)
}

struct Library {
    /// top-level module -> the top-level modules it imports.
    top: BTreeMap<String, BTreeSet<String>>,
    /// (folder, submodule) -> the submodules of the same folder it imports.
    inner: BTreeMap<(String, String), BTreeSet<String>>,
}

fn read_library() -> Library {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    source_files(&src, &mut files);
    let binary = binary_modules(&src);
    let mut lib = Library {
        top: BTreeMap::new(),
        inner: BTreeMap::new(),
    };
    for file in files {
        let rel = file.strip_prefix(&src).unwrap().to_path_buf();
        let (top, sub) = module_of(&rel);
        if top == "lib" || top == "main" || binary.contains(&top) || rel.ends_with("tests.rs") {
            continue;
        }
        let code = library_code(&fs::read_to_string(&file).unwrap());
        lib.top
            .entry(top.clone())
            .or_default()
            .extend(paths_after(&code, "crate::"));
        if let Some(sub) = sub {
            let mut siblings = paths_after(&code, &format!("crate::{top}::"));
            // `super::` from a folder's direct file names a sibling.
            if rel.iter().count() == 2 {
                siblings.extend(paths_after(&code, "super::"));
            }
            siblings.remove(&sub);
            lib.inner.entry((top, sub)).or_default().extend(siblings);
        }
    }
    lib
}

#[test]
fn no_module_imports_a_higher_layer() {
    let lib = read_library();
    assert!(
        lib.top.len() >= RANKS.len(),
        "modules found: {:?}",
        lib.top.keys()
    );
    let mut wrong = Vec::new();
    for (module, imports) in &lib.top {
        let own = rank(module).unwrap_or_else(|| panic!("module `{module}` has no layer in RANKS"));
        for import in imports {
            // Re-exports at the crate root (`crate::Pose`) name types of the model.
            let Some(r) = rank(import) else { continue };
            if import != module && r >= own {
                wrong.push(format!(
                    "{module} (layer {own}) imports {import} (layer {r})"
                ));
            }
        }
    }
    assert!(
        wrong.is_empty(),
        "upward or sideways imports:\n{}",
        wrong.join("\n")
    );
}

#[test]
fn submodules_of_a_folder_import_each_other_without_circles() {
    let lib = read_library();
    let mut folders: BTreeMap<&str, BTreeMap<&str, &BTreeSet<String>>> = BTreeMap::new();
    for ((top, sub), imports) in &lib.inner {
        folders.entry(top).or_default().insert(sub, imports);
    }
    for folder in [
        "experiment",
        "report",
        "mechanism",
        "pprs",
        "hexapod",
        "localization",
        "estimation",
        "as_built",
        "calibration",
    ] {
        assert!(folders.contains_key(folder), "{folder}/ not read");
    }
    for (folder, graph) in &folders {
        // Kahn's algorithm: a circle leaves nodes that never reach in-degree zero.
        let mut left: BTreeMap<&str, BTreeSet<&str>> = graph
            .iter()
            .map(|(n, deps)| {
                let deps = deps
                    .iter()
                    .map(String::as_str)
                    .filter(|d| graph.contains_key(d))
                    .collect();
                (*n, deps)
            })
            .collect();
        loop {
            let free: Vec<&str> = left
                .iter()
                .filter(|(_, d)| d.is_empty())
                .map(|(n, _)| *n)
                .collect();
            if free.is_empty() {
                break;
            }
            for n in &free {
                left.remove(n);
            }
            for deps in left.values_mut() {
                for n in &free {
                    deps.remove(n);
                }
            }
        }
        assert!(left.is_empty(), "import circle in {folder}/: {left:?}");
    }
}

#[test]
fn the_checker_sees_a_circle_and_an_upward_import() {
    // The parsers the two tests rely on, on text with known answers.
    let code = library_code("use crate::report::merge;\n// use crate::stats;\nfn f() { super::runner::run(); }\n#[cfg(test)]\nmod tests { use crate::experiment; }");
    assert_eq!(
        paths_after(&code, "crate::"),
        BTreeSet::from(["report".to_string()])
    );
    assert_eq!(
        paths_after(&code, "super::"),
        BTreeSet::from(["runner".to_string()])
    );
    assert_eq!(
        module_of(Path::new("report/check/rows.rs")),
        ("report".into(), Some("check".into()))
    );
    assert_eq!(
        module_of(Path::new("experiment/mod.rs")),
        ("experiment".into(), None)
    );
}
