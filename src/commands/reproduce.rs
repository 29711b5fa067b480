//! `losloc reproduce`: runs the paper's experiments and writes DIR/REPRODUCTION.md and its
//! figures: the folder is checked first, every file is written to a temporary file beside its
//! name, and only when all are complete are they renamed into place, one by one.

use std::path::PathBuf;

use losloc::report::reproduce::{self, FIGURES_DIR, REPORT_FILE};

use super::output;
use super::Failure;
use crate::cli::ReproduceArgs;

pub fn reproduce(args: ReproduceArgs) -> Result<u8, Failure> {
    let listing = output::prepare_one(output::Dest::stdout(), &[])?;
    output::check_folder("--out", &args.out, REPORT_FILE, FIGURES_DIR)?;
    let files = reproduce::generate(args.threads.map_or(0, |t| t as usize))
        .map_err(|e| Failure::Runtime(e.to_string()))?;
    let mut all: Vec<(PathBuf, &[u8])> = vec![(REPORT_FILE.into(), files.markdown.as_bytes())];
    for (name, svg) in &files.figures {
        all.push((PathBuf::from(FIGURES_DIR).join(name), svg.as_bytes()));
    }
    let written = output::write_folder("--out", &args.out, &all)?;
    let text: String = written
        .iter()
        .map(|p| format!("wrote {}\n", p.display()))
        .collect();
    listing.write_all(text.as_bytes())?;
    Ok(0)
}
