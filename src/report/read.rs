//! Reading summaries back: the one place that parses a summary's text, checks its
//! `schema_version` and deserializes it (for `merge`, `check`, `plot` and the binary).
//!
//! A summary file holds either the summary of one experiment ([`Summary`], what `losloc run` and
//! `losloc merge` write) or a sweep's ([`SweepSummary`]: one summary per point, told apart by its
//! `points`). Every error names the file and what is wrong with it: unreadable, not JSON, another
//! schema, a missing or mistyped field (with its path), or a sweep where one experiment's summary
//! is needed.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::experiment::sweep::SweepSummary;
use crate::experiment::ExperimentSpec;
use crate::summary::{Summary, SCHEMA_VERSION};

/// Why a file could not be read as a summary.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{file}: {problem}")]
pub struct ReadError {
    /// The file, as messages name it.
    pub file: String,
    /// What is wrong with it.
    pub problem: Problem,
}

/// What is wrong with a file that is not a readable summary.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Problem {
    /// It cannot be read (the I/O error's text).
    #[error("{0}")]
    Io(String),
    /// It is not JSON (the parser's message).
    #[error("not valid JSON (truncated?): {0}")]
    NotJson(String),
    /// Its `schema_version` is not this engine's.
    #[error(
        "not a losloc summary of schema {SCHEMA_VERSION} (schema_version: {found}); this engine \
         (losloc {}) reads schema {SCHEMA_VERSION} only: rerun the experiment it echoes with this \
         engine to regenerate it",
        env!("CARGO_PKG_VERSION")
    )]
    Schema {
        /// The value found (JSON text), or `none`.
        found: String,
    },
    /// A field is missing or has the wrong type.
    #[error("not a losloc summary: {path}: {message}")]
    Shape {
        /// Where, e.g. `iterations.mean` (`.` for the top level).
        path: String,
        /// What serde said.
        message: String,
    },
    /// A key appears twice in one object (JSON readers disagree on which one counts).
    #[error("not a losloc summary: {0} (edited?)")]
    DuplicateKey(String),
    /// A trial's report (`losloc trial --json`), not a summary.
    #[error(
        "a trial report (`losloc trial --json`), not a summary: give a summary written by \
         `losloc run` or `losloc merge`"
    )]
    TrialReport,
    /// A sweep's summary where the summary of one experiment is needed.
    #[error(
        "a sweep summary (one summary per point, under `points`), not the summary of one \
         experiment"
    )]
    Sweep,
}

/// A summary file's text, read: its name, the whole document and what it deserializes into.
#[derive(Clone, Debug)]
pub struct Document<T> {
    /// The file, as messages name it.
    pub name: String,
    /// The whole file as JSON.
    pub value: Value,
    /// The summary.
    pub summary: T,
}

/// A summary file: one experiment's or a sweep's.
#[derive(Clone, Debug, PartialEq)]
pub enum SummaryFile {
    /// One experiment's summary (`losloc run`, `losloc merge`).
    Single(Box<Summary<ExperimentSpec>>),
    /// A sweep's summary (`losloc run` of an experiment with a `[sweep]`).
    Sweep(Box<SweepSummary>),
}

fn failure(name: &str, problem: Problem) -> ReadError {
    ReadError {
        file: name.to_string(),
        problem,
    }
}

/// The text of the file at `path`.
pub fn read_text(path: &Path) -> Result<String, ReadError> {
    std::fs::read_to_string(path)
        .map_err(|e| failure(&path.display().to_string(), Problem::Io(e.to_string())))
}

/// Refuses a JSON object that holds a key twice: deserialized as a seed, it visits every value
/// and keeps the keys of each object it is in.
struct NoDuplicateKeys<'a> {
    /// Where the value is, e.g. `outcomes` (empty at the top).
    path: &'a str,
}

impl<'de> serde::de::DeserializeSeed<'de> for NoDuplicateKeys<'_> {
    type Value = ();

    fn deserialize<D: serde::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de> serde::de::Visitor<'de> for NoDuplicateKeys<'_> {
    type Value = ();

    fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str("any JSON value")
    }

    fn visit_bool<E>(self, _: bool) -> Result<(), E> {
        Ok(())
    }
    fn visit_i64<E>(self, _: i64) -> Result<(), E> {
        Ok(())
    }
    fn visit_u64<E>(self, _: u64) -> Result<(), E> {
        Ok(())
    }
    fn visit_f64<E>(self, _: f64) -> Result<(), E> {
        Ok(())
    }
    fn visit_str<E>(self, _: &str) -> Result<(), E> {
        Ok(())
    }
    fn visit_unit<E>(self) -> Result<(), E> {
        Ok(())
    }

    fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<(), A::Error> {
        let mut i = 0usize;
        loop {
            let path = format!("{}[{i}]", self.path);
            if seq
                .next_element_seed(NoDuplicateKeys { path: &path })?
                .is_none()
            {
                return Ok(());
            }
            i += 1;
        }
    }

    fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<(), A::Error> {
        let mut seen = std::collections::HashSet::new();
        while let Some(key) = map.next_key::<String>()? {
            let path = if self.path.is_empty() {
                key.clone()
            } else {
                format!("{}.{key}", self.path)
            };
            if !seen.insert(key) {
                return Err(serde::de::Error::custom(format!("duplicate key {path}")));
            }
            map.next_value_seed(NoDuplicateKeys { path: &path })?;
        }
        Ok(())
    }
}

/// Whether `value` is what `losloc trial --json` writes.
fn is_trial_report(value: &Value) -> bool {
    value.get("schema_version").is_none()
        && value.get("outcome").is_some_and(Value::is_string)
        && value.get("desired_pose").is_some()
        && value.get("iterations").is_some_and(Value::is_array)
}

/// The text as JSON, with this engine's `schema_version` and no key twice in an object.
fn document(name: &str, text: &str) -> Result<Value, ReadError> {
    let value: Value =
        serde_json::from_str(text).map_err(|e| failure(name, Problem::NotJson(e.to_string())))?;
    let mut de = serde_json::Deserializer::from_str(text);
    serde::de::DeserializeSeed::deserialize(NoDuplicateKeys { path: "" }, &mut de)
        .map_err(|e| failure(name, Problem::DuplicateKey(e.to_string())))?;
    if is_trial_report(&value) {
        return Err(failure(name, Problem::TrialReport));
    }
    match value.get("schema_version") {
        Some(v) if v.as_u64() == Some(u64::from(SCHEMA_VERSION)) => Ok(value),
        found => Err(failure(
            name,
            Problem::Schema {
                found: found.map_or_else(|| "none".to_string(), Value::to_string),
            },
        )),
    }
}

/// `value` deserialized, a failure naming the path of the field at fault.
fn deserialize<T: DeserializeOwned>(name: &str, value: &Value) -> Result<T, ReadError> {
    serde_path_to_error::deserialize(value).map_err(|e| {
        failure(
            name,
            Problem::Shape {
                path: e.path().to_string(),
                message: e.inner().to_string(),
            },
        )
    })
}

fn is_sweep(value: &Value) -> bool {
    value.get("points").is_some()
}

/// The summary of one experiment in `text` (file `name`), its experiment read as `E`
/// ([`ExperimentSpec`], or [`Value`] for another engine version's); a sweep's is refused.
pub fn single<E: DeserializeOwned>(
    name: &str,
    text: &str,
) -> Result<Document<Summary<E>>, ReadError> {
    let value = document(name, text)?;
    if is_sweep(&value) {
        return Err(failure(name, Problem::Sweep));
    }
    let summary = deserialize(name, &value)?;
    Ok(Document {
        name: name.to_string(),
        value,
        summary,
    })
}

impl SummaryFile {
    /// The summary in `text` (file `name`): a sweep's when it has `points`, else one experiment's.
    pub fn parse(name: &str, text: &str) -> Result<SummaryFile, ReadError> {
        let value = document(name, text)?;
        Ok(if is_sweep(&value) {
            SummaryFile::Sweep(Box::new(deserialize(name, &value)?))
        } else {
            SummaryFile::Single(Box::new(deserialize(name, &value)?))
        })
    }

    /// The summary in the file at `path` (named by its path in messages).
    pub fn read(path: &Path) -> Result<SummaryFile, ReadError> {
        SummaryFile::parse(&path.display().to_string(), &read_text(path)?)
    }

    /// One experiment's summary; a sweep's is refused.
    pub fn into_single(self, name: &str) -> Result<Summary<ExperimentSpec>, ReadError> {
        match self {
            SummaryFile::Single(s) => Ok(*s),
            SummaryFile::Sweep(_) => Err(failure(name, Problem::Sweep)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::sweep::run_sweep;

    fn summary_text() -> String {
        crate::report::check::tests::summary_text(20, 1, 0.02)
    }

    fn sweep_text() -> String {
        let spec = ExperimentSpec::from_toml_str(
            "name = \"s\"\ntrials = 10\n[sweep]\nestimator = [\"paper\", \"ml\"]\n",
            "s.toml",
        )
        .unwrap();
        run_sweep(&spec, 1, None).unwrap().to_json().unwrap()
    }

    fn problem(r: Result<SummaryFile, ReadError>) -> (String, Problem) {
        let e = r.unwrap_err();
        (e.to_string(), e.problem)
    }

    #[test]
    fn a_summary_and_a_sweep_are_told_apart() {
        let text = summary_text();
        let SummaryFile::Single(s) = SummaryFile::parse("s.json", &text).unwrap() else {
            panic!("one experiment's summary");
        };
        assert_eq!(s.trials, 20);
        let d = single::<Value>("s.json", &text).unwrap();
        assert_eq!(d.summary.trials, 20);
        assert_eq!(d.value["trials"], 20);
        let sweep = sweep_text();
        let SummaryFile::Sweep(w) = SummaryFile::parse("w.json", &sweep).unwrap() else {
            panic!("a sweep summary");
        };
        assert_eq!(w.points.len(), 2);
        assert_eq!(w.points[1].values["estimator"], "ml");
        let e = single::<ExperimentSpec>("w.json", &sweep).unwrap_err();
        assert_eq!(e.problem, Problem::Sweep);
        assert!(e.to_string().starts_with("w.json: a sweep summary"), "{e}");
        let e = SummaryFile::Sweep(w).into_single("w.json").unwrap_err();
        assert_eq!(e.problem, Problem::Sweep);
    }

    #[test]
    fn errors_name_the_file_and_what_is_wrong() {
        let text = summary_text();
        let (m, p) = problem(SummaryFile::parse("t.json", &text[..text.len() / 2]));
        assert!(matches!(p, Problem::NotJson(_)), "{p:?}");
        assert!(
            m.starts_with("t.json: not valid JSON (truncated?): "),
            "{m}"
        );
        let (m, _) = problem(SummaryFile::parse("t.json", "{\"a\": 1}"));
        assert_eq!(
            m,
            format!(
                "t.json: not a losloc summary of schema {SCHEMA_VERSION} (schema_version: \
                 none); this engine (losloc {}) reads schema {SCHEMA_VERSION} only: rerun the \
                 experiment it echoes with this engine to regenerate it",
                env!("CARGO_PKG_VERSION")
            )
        );
        let old = text.replacen(
            &format!("\"schema_version\": {SCHEMA_VERSION}"),
            "\"schema_version\": \"1\"",
            1,
        );
        let (_, p) = problem(SummaryFile::parse("t.json", &old));
        assert_eq!(
            p,
            Problem::Schema {
                found: "\"1\"".into()
            }
        );
        // The experiment's `trials` comes first in the file.
        let mistyped = text.replacen("\"trials\": 20", "\"trials\": \"20\"", 1);
        let (m, p) = problem(SummaryFile::parse("t.json", &mistyped));
        assert!(
            matches!(&p, Problem::Shape { path, .. } if path == "experiment.trials"),
            "{p:?}"
        );
        assert!(
            m.starts_with("t.json: not a losloc summary: experiment.trials: "),
            "{m}"
        );
        let e = SummaryFile::read(Path::new("/nonexistent/x.json")).unwrap_err();
        assert!(matches!(e.problem, Problem::Io(_)), "{e:?}");
        assert_eq!(e.file, "/nonexistent/x.json");
    }

    #[test]
    fn a_sweep_point_with_a_value_neither_number_nor_name_is_refused() {
        let sweep = sweep_text();
        let bad = sweep.replacen("\"estimator\": \"paper\"", "\"estimator\": [1]", 1);
        assert_ne!(bad, sweep);
        let (m, p) = problem(SummaryFile::parse("w.json", &bad));
        assert!(
            matches!(&p, Problem::Shape { path, .. } if path.starts_with("points[0].values")),
            "{p:?}"
        );
        assert!(
            m.starts_with("w.json: not a losloc summary: points[0]"),
            "{m}"
        );
    }
}
