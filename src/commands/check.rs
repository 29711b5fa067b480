//! `losloc check`: a summary against a golden one (exit 0: agree, 1: regression, 2: bad input).

use std::path::Path;

use losloc::report::check as checks;
use losloc::report::read::read_text;

use super::output;
use super::{usage, validate_summary, Failure};
use crate::cli::CheckArgs;

pub fn check(args: CheckArgs) -> Result<u8, Failure> {
    let inputs = [
        ("the summary", args.summary.as_path()),
        ("the golden summary", args.against.as_path()),
    ];
    let out = output::prepare_one(output::Dest::stdout(), &inputs)?;
    let load = |p: &Path| -> Result<checks::Loaded, Failure> {
        let (name, text) = (p.display().to_string(), read_text(p)?);
        let loaded = checks::read(&name, &text).map_err(usage)?;
        validate_summary(&name, &text, &loaded.summary.engine)?;
        Ok(loaded)
    };
    let summary = load(&args.summary)?;
    let golden = load(&args.against)?;
    let tol = checks::Tolerances {
        z: args.z,
        sigmas: args.sigmas,
        quantile_rtol: args.quantile_rtol,
    };
    let report = checks::check(&summary, &golden, tol, args.statistical).map_err(usage)?;
    out.write_all(report.render(args.all).as_bytes())?;
    Ok(if report.passed() { 0 } else { 1 })
}
