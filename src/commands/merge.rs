//! `losloc merge`: summaries of shards of one experiment into the summary of the whole.

use std::path::Path;

use losloc::report::merge as merging;
use losloc::report::read::read_text;

use super::output;
use super::{usage, Failure};
use crate::cli::MergeArgs;
use crate::signals;
use crate::stdio::note;

pub fn merge(args: MergeArgs) -> Result<u8, Failure> {
    let inputs: Vec<(&str, &Path)> = args
        .inputs
        .iter()
        .map(|p| ("a summary to merge", p.as_path()))
        .collect();
    let out = output::prepare_one(output::or_stdout("-o", args.output.as_deref()), &inputs)?;
    // A stopping signal while the inputs are read removes the temporary file and exits.
    signals::remove_and_exit_on_signal(out.temp_path().into_iter().collect())
        .map_err(Failure::Runtime)?;
    let mut merger = merging::Merger::new();
    for p in &args.inputs {
        let part = merging::read_part(&p.display().to_string(), &read_text(p)?).map_err(usage)?;
        merger.add(&part).map_err(usage)?;
    }
    let summary = merger.finish(args.allow_partial).map_err(usage)?;
    if !summary.missing_ranges.is_empty() {
        note!(
            "warning: partial merge: no summary covers trials {} (listed under missing_ranges)",
            merging::describe_ranges(&summary.missing_ranges)
        );
    }
    out.write_all(summary.to_json()?.as_bytes())?;
    Ok(0)
}
