//! The version is one number everywhere a user reads it: the crate's manifest, the Python
//! package's (maturin takes the wheel's version from `python/Cargo.toml`; `pyproject.toml` may
//! declare it too), and `CITATION.cff`, which says what to cite. The licence files the manifest
//! declares exist.

use std::fs;
use std::path::PathBuf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn read(path: &str) -> String {
    fs::read_to_string(root().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn toml_file(path: &str) -> toml::Table {
    read(path).parse().unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// `[section] key` of a TOML file, as a string.
fn toml_str(table: &toml::Table, section: &str, key: &str) -> Option<String> {
    table.get(section)?.get(key)?.as_str().map(str::to_string)
}

/// The value of a top-level `key:` of a YAML file (unquoted), the first one.
fn yaml_top_level(text: &str, key: &str) -> Option<String> {
    text.lines().find_map(|line| {
        let rest = line.strip_prefix(key)?.strip_prefix(':')?;
        Some(
            rest.trim()
                .trim_matches(|c| c == '"' || c == '\'')
                .to_string(),
        )
    })
}

#[test]
fn citation_python_and_crate_have_one_version() {
    let crate_version =
        toml_str(&toml_file("Cargo.toml"), "package", "version").expect("Cargo.toml version");
    let citation = yaml_top_level(&read("CITATION.cff"), "version").expect("CITATION.cff version");
    assert_eq!(citation, crate_version, "CITATION.cff against Cargo.toml");
    // The README's citation in words names the same version.
    let in_words = format!("- losloc, version {crate_version}, the losloc developers");
    assert!(
        read("README.md").contains(&in_words),
        "the README's 'Citing' lacks {in_words:?}"
    );

    // The wheel's version: maturin reads python/Cargo.toml (pyproject's `dynamic = ["version"]`).
    let python_crate = toml_str(&toml_file("python/Cargo.toml"), "package", "version")
        .expect("python/Cargo.toml version");
    assert_eq!(
        python_crate, crate_version,
        "python/Cargo.toml against Cargo.toml"
    );
    let pyproject = toml_file("python/pyproject.toml");
    match toml_str(&pyproject, "project", "version") {
        Some(v) => assert_eq!(v, crate_version, "python/pyproject.toml against Cargo.toml"),
        None => {
            let dynamic = pyproject["project"]["dynamic"]
                .as_array()
                .expect("pyproject.toml: a [project] version or dynamic = [\"version\"]");
            assert!(
                dynamic.iter().any(|v| v.as_str() == Some("version")),
                "{dynamic:?}"
            );
        }
    }
}

#[test]
fn the_version_reader_reads_what_it_compares() {
    // The YAML reader finds the top-level key, not a nested one or another key's prefix.
    let text = "cff-version: 1.2.0\nreferences:\n  - version: \"9\"\nversion: \"0.1.0\"\n";
    assert_eq!(yaml_top_level(text, "version").as_deref(), Some("0.1.0"));
    assert_eq!(yaml_top_level("title: x\n", "version"), None);
}

#[test]
fn the_declared_licences_are_in_the_repository() {
    let license = toml_str(&toml_file("Cargo.toml"), "package", "license").expect("license");
    assert_eq!(license, "MIT OR Apache-2.0");
    let mit = read("LICENSE-MIT");
    assert!(mit.starts_with("MIT License\n"), "LICENSE-MIT");
    assert!(mit.contains("Copyright (c) 2026 the losloc developers"));
    let apache = read("LICENSE-APACHE");
    assert!(apache.contains("Apache License\n                        Version 2.0, January 2004"));
    assert!(apache.contains("END OF TERMS AND CONDITIONS"));
    let citation = read("CITATION.cff");
    for license in ["  - MIT\n", "  - Apache-2.0\n"] {
        assert!(citation.contains(license), "CITATION.cff lacks {license:?}");
    }
}

#[test]
fn the_descriptions_and_the_help_name_every_shipped_mechanism() {
    use losloc::experiment::spec::MECHANISM_KINDS;
    let manifest = toml_file("Cargo.toml");
    let pyproject = toml_file("python/pyproject.toml");
    let help = assert_cmd::Command::cargo_bin("losloc")
        .expect("the losloc binary is built")
        .arg("--help")
        .output()
        .expect("losloc --help runs");
    assert!(help.status.success(), "losloc --help: {:?}", help.status);
    let texts = [
        (
            "Cargo.toml description",
            toml_str(&manifest, "package", "description").unwrap_or_default(),
        ),
        (
            "python/pyproject.toml description",
            toml_str(&pyproject, "project", "description").unwrap_or_default(),
        ),
        (
            "losloc --help",
            String::from_utf8_lossy(&help.stdout).into_owned(),
        ),
    ];
    assert!(MECHANISM_KINDS.len() >= 2, "{MECHANISM_KINDS:?}");
    for (what, text) in &texts {
        for kind in MECHANISM_KINDS {
            assert!(text.contains(kind), "{what} does not name {kind}: {text:?}");
        }
    }
}
