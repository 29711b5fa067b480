//! `losloc check`: a summary against a golden one (exit 0: agree, 1: regression, 2: bad input).

use std::path::Path;
use std::process::ExitCode;

use losloc::report::check as checks;
use losloc::report::read::read_text;

use super::{usage, Failure};
use crate::cli::CheckArgs;

pub fn check(args: CheckArgs) -> Result<ExitCode, Failure> {
    let load = |p: &Path| checks::read(&p.display().to_string(), &read_text(p)?).map_err(usage);
    let summary = load(&args.summary)?;
    let golden = load(&args.against)?;
    let tol = checks::Tolerances {
        z: args.z,
        sigmas: args.sigmas,
        quantile_rtol: args.quantile_rtol,
    };
    let report = checks::check(&summary, &golden, tol, args.statistical).map_err(usage)?;
    print!("{}", report.render(args.all));
    Ok(if report.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
