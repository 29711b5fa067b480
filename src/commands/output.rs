//! Writing the commands' outputs: through a temporary file beside the target, renamed into place,
//! so that a failure or a signal never leaves a partial file.

use std::io::Write;
use std::path::Path;

use tempfile::NamedTempFile;

use super::Failure;

/// The temporary file for `path` (given by `flag`), made before the work starts so that a path
/// that cannot be written is refused before it.
pub fn temp_beside(path: &Path, flag: &str) -> Result<NamedTempFile, Failure> {
    losloc::report::io::temp_beside(path).map_err(|e| {
        Failure::Usage(format!(
            "{flag} {}: cannot write there: {e}",
            path.display()
        ))
    })
}

/// [`temp_beside`] of an optional path.
pub fn temp_for(path: Option<&Path>, flag: &str) -> Result<Option<NamedTempFile>, Failure> {
    path.map(|p| temp_beside(p, flag)).transpose()
}

/// Renames the temporary file into `path`.
pub fn persist(tmp: NamedTempFile, path: &Path) -> Result<(), Failure> {
    losloc::report::io::persist(tmp, path)
        .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))
}

/// Writes `text` through the temporary file prepared for `path` (then renamed), or to stdout.
pub fn emit(text: &str, tmp: Option<NamedTempFile>, path: Option<&Path>) -> Result<(), Failure> {
    match (tmp, path) {
        (Some(mut tmp), Some(path)) => {
            tmp.write_all(text.as_bytes())
                .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))?;
            persist(tmp, path)
        }
        _ => {
            print!("{text}");
            Ok(())
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_file(path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    losloc::report::io::write_atomic(path, bytes)
        .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))
}
