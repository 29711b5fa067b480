//! `losloc reproduce`: runs the paper's experiments and writes DIR/REPRODUCTION.md.

use std::process::ExitCode;

use losloc::report::reproduce::{self, ReproduceError};

use super::Failure;
use crate::cli::ReproduceArgs;

pub fn reproduce(args: ReproduceArgs) -> Result<ExitCode, Failure> {
    let written = reproduce::write_report(&args.out).map_err(|e| match e {
        ReproduceError::Io { .. } => Failure::Usage(format!("--out {}: {e}", args.out.display())),
        other => Failure::Runtime(other.to_string()),
    })?;
    for path in &written {
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}
