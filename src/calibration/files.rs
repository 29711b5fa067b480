//! A campaign's two files as `losloc campaign` writes them (the readings file, with comment lines
//! saying how it was made, and the truth file beside it), for every caller (the CLI, the Python
//! bindings) to write the same bytes.

use std::path::{Path, PathBuf};

use super::campaign::{Campaign, Design};
use super::{readings, sections};

/// `x.csv`'s truth file: `x.truth.json`.
pub fn truth_path(csv: &Path) -> PathBuf {
    csv.with_extension("truth.json")
}

impl Campaign {
    /// The readings file of `losloc campaign` ([`readings::write`]): comment lines naming the
    /// engine, the experiment `experiment` and its design, and the truth file `truth_file`, then
    /// the rows.
    pub fn readings_file(&self, experiment: &str, design: &Design, truth_file: &str) -> String {
        let comments =
            [
                format!("losloc {} campaign", env!("CARGO_PKG_VERSION")),
                format!(
                "experiment {experiment} (seed {}), trial {}'s machine, {} poses in the desired \
                 box (design {}), {} redrawn",
                design.seed,
                design.index,
                design.poses,
                if design.d_optimal { "d-optimal" } else { "random" },
                self.redrawn
            ),
                format!("the drawn as-built values: {truth_file}"),
            ];
        readings::write(&self.rows, &comments)
    }

    /// The truth file's document: every value of the machine measured in the keys and units of
    /// the as-built sections ([`sections::all`]), with the experiment's name and the trial.
    pub fn truth_document(&self, experiment: &str, index: u64) -> serde_json::Value {
        let mut values = sections::all(&self.truth);
        values["experiment"] = experiment.into();
        values["trial"] = index.into();
        values
    }

    /// The truth file's text: [`Campaign::truth_document`] as pretty JSON with a trailing newline.
    ///
    /// # Errors
    /// When it does not serialize (a broken invariant).
    pub fn truth_json(&self, experiment: &str, index: u64) -> serde_json::Result<String> {
        let mut s = serde_json::to_string_pretty(&self.truth_document(experiment, index))?;
        s.push('\n');
        Ok(s)
    }
}
