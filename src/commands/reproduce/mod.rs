//! `losloc reproduce`: runs the paper's experiments (the library's
//! [`Reproduction`](losloc::report::reproduce::Reproduction)) and writes DIR/REPRODUCTION.md, its
//! prose built here from the computed numbers, and the library's figures: the folder is checked
//! first, every file is written to a temporary file beside its name, and only when all are
//! complete are they renamed into place, one by one.

mod b1_text;
mod hexapod_text;
mod markdown;
mod text;

use std::path::PathBuf;

use losloc::report::reproduce::{self, Reproduction};

use super::output;
use super::Failure;
use crate::cli::ReproduceArgs;

/// File name of the report in its folder.
const REPORT_FILE: &str = "REPRODUCTION.md";
/// Folder of the figures, beside the report.
const FIGURES_DIR: &str = "figures";

pub fn reproduce(args: ReproduceArgs) -> Result<u8, Failure> {
    let listing = output::prepare_one(output::Dest::stdout(), &[])?;
    output::check_folder("--out", &args.out, REPORT_FILE, FIGURES_DIR)?;
    let runtime = |e: reproduce::ReproduceError| Failure::Runtime(e.to_string());
    let r = Reproduction::compute(args.threads.map_or(0, |t| t as usize)).map_err(runtime)?;
    let markdown = text::render(&r);
    let figures = reproduce::figures(&r).map_err(runtime)?;
    let mut all: Vec<(PathBuf, &[u8])> = vec![(REPORT_FILE.into(), markdown.as_bytes())];
    for (name, svg) in &figures {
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
