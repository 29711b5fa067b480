//! Errors of the experiment file: what is wrong, where (origin, key path, line) and with which value.
//!
//! Serde's messages are translated here: `unknown field` becomes [`SpecError::UnknownKey`] with the
//! closest known key (Jaro-Winkler similarity, as clap does), `unknown variant` becomes
//! [`SpecError::UnknownVariant`], the rest [`SpecError::Type`] with the key path from
//! `serde_path_to_error` and the line from the TOML span.

use std::fmt;

/// A position in the experiment file (1-based) and the text of that line.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// 1-based line.
    pub line: usize,
    /// 1-based column (in characters).
    pub column: usize,
    /// The line's text, trimmed.
    pub text: String,
}

impl Location {
    /// The location of byte offset `offset` in `text`.
    pub fn of_offset(text: &str, offset: usize) -> Location {
        let offset = offset.min(text.len());
        let before = text.get(..offset).unwrap_or(text);
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let line_end = text[line_start..]
            .find('\n')
            .map_or(text.len(), |i| line_start + i);
        let column = before[line_start..].chars().count() + 1;
        Location {
            line: before.matches('\n').count() + 1,
            column,
            text: excerpt(&text[line_start..line_end], column),
        }
    }
}

/// The line, trimmed, or at most [`EXCERPT_CHARS`] characters of it around `column`.
fn excerpt(line: &str, column: usize) -> String {
    let chars: Vec<char> = line.chars().collect();
    if chars.len() <= EXCERPT_CHARS {
        return line.trim().to_string();
    }
    let from = column
        .saturating_sub(EXCERPT_CHARS / 2)
        .min(chars.len() - EXCERPT_CHARS);
    let to = from + EXCERPT_CHARS;
    let mut out: String = chars[from..to].iter().collect();
    if from > 0 {
        out.insert_str(0, "...");
    }
    if to < chars.len() {
        out.push_str("...");
    }
    out
}

/// Longest excerpt of a line that an error message quotes.
const EXCERPT_CHARS: usize = 80;

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "line {}, column {}: `{}`",
            self.line, self.column, self.text
        )
    }
}

/// Why an experiment file or spec was rejected. Every message names the origin (a file path or
/// `<embedded default>`) and, where there is one, the key path (`actuation.sigma_um`,
/// `poses.cases[3].start`, 0-based indices) and the offending value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SpecError {
    /// The file could not be read.
    #[error("{origin}: cannot read: {message}")]
    Io {
        /// The file.
        origin: String,
        /// The operating system's message.
        message: String,
    },
    /// The text is not valid TOML (includes integers outside the 64-bit signed range).
    #[error("{origin}: invalid TOML: {message}{}", at(.location))]
    Syntax {
        /// The file.
        origin: String,
        /// The TOML parser's message.
        message: String,
        /// Where, when the parser says.
        location: Option<Location>,
    },
    /// A key that the format does not have.
    #[error(
        "{origin}: unknown key '{path}'{}{}",
        did_you_mean(.suggestion, '\''),
        known_keys(.known)
    )]
    UnknownKey {
        /// The file.
        origin: String,
        /// Full path of the unknown key (`actuation.sigma`).
        path: String,
        /// The unknown key itself (`sigma`).
        key: String,
        /// The closest known key at that level, if one is close.
        suggestion: Option<String>,
        /// The known keys at that level.
        known: Vec<String>,
    },
    /// A string value outside its set (`eq9`, `start_mode`, `poses.source`).
    #[error(
        "{origin}: {path} = \"{value}\": must be one of {}{}",
        quoted(.expected, '"'),
        did_you_mean(.suggestion, '"')
    )]
    UnknownVariant {
        /// The file.
        origin: String,
        /// Key path.
        path: String,
        /// The value given.
        value: String,
        /// The allowed values.
        expected: Vec<String>,
        /// The closest allowed value, if one is close.
        suggestion: Option<String>,
    },
    /// A required key is absent.
    #[error("{origin}: {path}: required key is missing")]
    Missing {
        /// The file.
        origin: String,
        /// Key path.
        path: String,
    },
    /// A value of the wrong type or out of its type's range (serde's message).
    #[error("{origin}: {}: {message}{}", or_top_level(.path), at(.location))]
    Type {
        /// The file.
        origin: String,
        /// Key path.
        path: String,
        /// Serde's message, which includes the value.
        message: String,
        /// Where, when known.
        location: Option<Location>,
    },
    /// `[mechanism]` that makes no mechanism of its kind (the message names the key and value).
    #[error("{origin}: {message}")]
    Mechanism {
        /// The file.
        origin: String,
        /// Key path of the first key the message names.
        path: String,
        /// What is wrong, starting with the key path and its value.
        message: String,
    },
    /// A value of the right type outside its allowed range.
    #[error("{origin}: {path} = {value}: {reason}")]
    Invalid {
        /// The file.
        origin: String,
        /// Key path.
        path: String,
        /// The value, as TOML would write it.
        value: String,
        /// What it must be.
        reason: String,
    },
}

impl SpecError {
    /// A `[mechanism]` error whose message starts with the key path (`mechanism.x = ...`).
    pub(crate) fn mechanism(origin: &str, message: String) -> SpecError {
        let path = message
            .split([' ', ',', ':', '='])
            .next()
            .unwrap_or("mechanism")
            .to_string();
        SpecError::Mechanism {
            origin: origin.to_string(),
            path,
            message,
        }
    }

    /// The origin (file path or `<embedded default>`) the error refers to.
    pub fn origin(&self) -> &str {
        match self {
            SpecError::Io { origin, .. }
            | SpecError::Syntax { origin, .. }
            | SpecError::UnknownKey { origin, .. }
            | SpecError::UnknownVariant { origin, .. }
            | SpecError::Missing { origin, .. }
            | SpecError::Type { origin, .. }
            | SpecError::Invalid { origin, .. }
            | SpecError::Mechanism { origin, .. } => origin,
        }
    }

    /// The key path the error refers to, if any.
    pub fn path(&self) -> Option<&str> {
        match self {
            SpecError::Io { .. } | SpecError::Syntax { .. } => None,
            SpecError::UnknownKey { path, .. }
            | SpecError::UnknownVariant { path, .. }
            | SpecError::Missing { path, .. }
            | SpecError::Type { path, .. }
            | SpecError::Invalid { path, .. }
            | SpecError::Mechanism { path, .. } => Some(path),
        }
    }
}

/// `'a', 'b'` (with `quote` around each item).
fn quoted(items: &[String], quote: char) -> String {
    let list: Vec<String> = items.iter().map(|i| format!("{quote}{i}{quote}")).collect();
    list.join(", ")
}

/// ` (at line 3, column 5: `...`)`, or nothing without a location.
fn at(location: &Option<Location>) -> String {
    location
        .as_ref()
        .map_or(String::new(), |l| format!(" (at {l})"))
}

/// `; did you mean 'x'?`, or nothing without a suggestion.
fn did_you_mean(suggestion: &Option<String>, quote: char) -> String {
    suggestion.as_ref().map_or(String::new(), |s| {
        format!("; did you mean {quote}{s}{quote}?")
    })
}

/// ` (known keys here: 'a', 'b')`, or nothing for no known keys.
fn known_keys(known: &[String]) -> String {
    if known.is_empty() {
        return String::new();
    }
    format!(" (known keys here: {})", quoted(known, '\''))
}

/// The key path, or `(top level)` for the empty path.
fn or_top_level(path: &str) -> &str {
    if path.is_empty() {
        "(top level)"
    } else {
        path
    }
}

/// The candidate most similar to `given`, if any is similar enough (Jaro-Winkler > 0.7).
pub(crate) fn closest(given: &str, candidates: &[String]) -> Option<String> {
    candidates
        .iter()
        .map(|c| (strsim::jaro_winkler(given, c), c))
        .filter(|(score, _)| *score > 0.7)
        .fold(
            None,
            |best: Option<(f64, &String)>, (score, c)| match best {
                Some((b, _)) if b >= score => best,
                _ => Some((score, c)),
            },
        )
        .map(|(_, c)| c.clone())
}

/// Splits serde's `unknown field `x`, expected one of `a`, `b`` (or `unknown variant ...`) into
/// the name given and the names expected. `None` when `message` is not of that form.
pub(crate) fn parse_unknown(message: &str, what: &str) -> Option<(String, Vec<String>)> {
    let rest = message.strip_prefix(&format!("unknown {what} `"))?;
    let end = rest.find('`')?;
    let given = rest[..end].to_string();
    let expected = rest[end + 1..]
        .split('`')
        .skip(1)
        .step_by(2)
        .map(str::to_string)
        .collect();
    Some((given, expected))
}

/// `parent.key`, or `key` at the top level.
pub(crate) fn join_path(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key.to_string()
    } else {
        format!("{parent}.{key}")
    }
}

/// Translates a serde error at `path` (from `serde_path_to_error`) into a [`SpecError`].
pub(crate) fn from_serde(
    origin: &str,
    text: &str,
    path: &str,
    error: &toml::de::Error,
) -> SpecError {
    let origin = origin.to_string();
    let message = error.message().trim().to_string();
    let location = error.span().map(|s| Location::of_offset(text, s.start));
    if let Some((key, known)) = parse_unknown(&message, "field") {
        let parent = parent_of(path, &key);
        return SpecError::UnknownKey {
            origin,
            path: join_path(parent, &key),
            suggestion: closest(&key, &known),
            key,
            known,
        };
    }
    if let Some((value, expected)) = parse_unknown(&message, "variant") {
        return SpecError::UnknownVariant {
            origin,
            path: path.to_string(),
            suggestion: closest(&value, &expected),
            value,
            expected,
        };
    }
    if let Some(field) = message
        .strip_prefix("missing field `")
        .and_then(|r| r.strip_suffix('`'))
    {
        return SpecError::Missing {
            path: join_path(path, field),
            origin,
        };
    }
    SpecError::Type {
        origin,
        path: path.to_string(),
        message: plain_type_names(&message),
        location,
    }
}

/// Serde names a section by its Rust type (`expected struct MechanismSpec`): say `a table`.
fn plain_type_names(message: &str) -> String {
    match message.find("expected struct ") {
        Some(i) => {
            let rest = &message[i + "expected struct ".len()..];
            let end = rest
                .find(|c: char| !c.is_alphanumeric() && c != '_')
                .unwrap_or(rest.len());
            format!("{}expected a table{}", &message[..i], &rest[end..])
        }
        None => message.to_string(),
    }
}

/// The path of the table holding `key`: `path` itself, or `path` less a trailing `.key`
/// (where the path tracker has already recorded the unknown key).
fn parent_of<'a>(path: &'a str, key: &str) -> &'a str {
    if path == key {
        ""
    } else {
        path.strip_suffix(key)
            .and_then(|p| p.strip_suffix('.'))
            .unwrap_or(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_serde_unknown_messages() {
        let (k, e) = parse_unknown(
            "unknown field `sigma`, expected `eta` or `sigma_um`",
            "field",
        )
        .unwrap();
        assert_eq!(k, "sigma");
        assert_eq!(e, ["eta", "sigma_um"]);
        let (k, e) =
            parse_unknown("unknown field `x`, expected one of `a`, `b`, `c`", "field").unwrap();
        assert_eq!((k.as_str(), e.len()), ("x", 3));
        let (k, e) = parse_unknown("unknown field `x`, there are no fields", "field").unwrap();
        assert_eq!((k.as_str(), e.len()), ("x", 0));
        assert!(parse_unknown("invalid type: string", "field").is_none());
    }

    #[test]
    fn suggests_close_keys_only() {
        let known = ["eta".to_string(), "sigma_um".to_string()];
        assert_eq!(closest("sigma", &known).as_deref(), Some("sigma_um"));
        assert_eq!(closest("etta", &known).as_deref(), Some("eta"));
        assert_eq!(closest("qqqqqq", &known), None);
    }

    #[test]
    fn locates_offsets() {
        let at = Location::of_offset("a = 1\n  bb = 2\n", 8);
        assert_eq!((at.line, at.column, at.text.as_str()), (2, 3, "bb = 2"));
        let long = format!("x = [{}]", "1, ".repeat(100));
        let at = Location::of_offset(&long, 150);
        assert_eq!(at.column, 151);
        assert_eq!(at.text.chars().count(), EXCERPT_CHARS + 6);
        assert!(at.text.starts_with("...") && at.text.ends_with("..."));
    }

    #[test]
    fn names_tables_plainly() {
        assert_eq!(
            plain_type_names("invalid type: integer `3`, expected struct MechanismSpec"),
            "invalid type: integer `3`, expected a table"
        );
        assert_eq!(plain_type_names("invalid length 5"), "invalid length 5");
    }
}
