//! `losloc merge`: summaries of shards of one experiment into the summary of the whole.

use std::process::ExitCode;

use losloc::report::merge as merging;
use losloc::report::read::read_text;

use super::output::{emit, temp_for};
use super::{usage, Failure};
use crate::cli::MergeArgs;
use crate::signals;

pub fn merge(args: MergeArgs) -> Result<ExitCode, Failure> {
    let tmp = temp_for(args.output.as_deref(), "-o")?;
    // A stopping signal while the inputs are read removes the temporary file and exits.
    signals::remove_and_exit_on_signal(tmp.iter().map(|t| t.path().to_owned()).collect())
        .map_err(Failure::Runtime)?;
    let mut merger = merging::Merger::new();
    for p in &args.inputs {
        let part = merging::read_part(&p.display().to_string(), &read_text(p)?).map_err(usage)?;
        merger.add(&part).map_err(usage)?;
    }
    let summary = merger.finish(args.allow_partial).map_err(usage)?;
    if !summary.missing_ranges.is_empty() {
        eprintln!(
            "warning: partial merge: no summary covers trials {} (listed under missing_ranges)",
            merging::describe_ranges(&summary.missing_ranges)
        );
    }
    emit(&summary.to_json()?, tmp, args.output.as_deref())?;
    Ok(ExitCode::SUCCESS)
}
