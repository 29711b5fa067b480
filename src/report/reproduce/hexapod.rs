//! The paper's Table 1 motion on the default 6-UPS hexapod (`docs/mechanisms.md`), beside the
//! 3xPPRS: noise-free (the offsets per measurement, like Table 1) and with the paper's noise over
//! 1,000 seeds. The paper has no numbers for the hexapod; the comparison is with losloc's own
//! 3xPPRS.
//!
//! The experiments are [`HEXAPOD_TABLE1_TOML`] and [`HEXAPOD_TABLE1_NOISE_TOML`]: `paper-table1.toml` and
//! `paper-table1-noise.toml` with `[mechanism] kind = "6-UPS"` (the default hexapod) and their own
//! names, nothing else changed (`tests/reproduce.rs` checks it). They run through the same
//! library path as the 3xPPRS's ([`Table1::compute`], [`Table1Noise::compute`]).

use super::b1::{max_offsets, quantile};
use super::run::RunRecord;
use super::table1::{Table1, Table1Noise};
use super::{spec, ReproduceError};

/// The Table 1 motion on the default hexapod, systematic error only: `paper-table1.toml` with
/// `[mechanism] kind = "6-UPS"`.
pub const HEXAPOD_TABLE1_TOML: &str = r#"# The paper's Table 1 motion on the default 6-UPS hexapod (docs/mechanisms.md): systematic error
# only (eta = 0.02, no noise), start at home (0, 300, 0, 0, 0, 0), desired
# (9, 306, -10, -5, 7, -2); five measurements, all of them run. The paper has no numbers for
# this mechanism. One trial (1 case x 1 repeat).

name = "hexapod-table1"
seed = 1

[mechanism]
kind = "6-UPS"

[actuation]
eta = 0.02
sigma_um = 0.0

[loop]
max_iterations = 5
run_all = true

[poses]
source = "cases"
repeats = 1
cases = [
  { label = "table1", start = [0, 300, 0, 0, 0, 0], desired = [9, 306, -10, -5, 7, -2] },
]
"#;

/// The Table 1 motion on the default hexapod with the paper's noise, 1,000 seeds:
/// `paper-table1-noise.toml` with `[mechanism] kind = "6-UPS"`.
pub const HEXAPOD_TABLE1_NOISE_TOML: &str = r#"# The paper's Table 1 motion on the default 6-UPS hexapod (docs/mechanisms.md) with the paper's
# noise: eta = 0.02, sigma = 0.0333 um, start at home (0, 300, 0, 0, 0, 0), desired
# (9, 306, -10, -5, 7, -2), default loop (stops at convergence, at most 10 measurements).
# 1000 repeats, the same seeds as paper-table1-noise.toml. The paper has no numbers for this
# mechanism.

name = "hexapod-table1-noise"
seed = 1

[mechanism]
kind = "6-UPS"

[actuation]
eta = 0.02
sigma_um = 0.0333

[poses]
source = "cases"
repeats = 1000
cases = [
  { label = "table1", start = [0, 300, 0, 0, 0, 0], desired = [9, 306, -10, -5, 7, -2] },
]
"#;

/// The hexapod's Table 1 motion, noise-free and with noise.
#[derive(Clone, Debug)]
pub struct HexapodTable1 {
    /// Systematic error only ([`HEXAPOD_TABLE1_TOML`]).
    pub table1: Table1,
    /// With the paper's noise ([`HEXAPOD_TABLE1_NOISE_TOML`]).
    pub noise: Table1Noise,
}

impl HexapodTable1 {
    /// Runs both experiments on `threads` worker threads (0: all cores).
    ///
    /// # Errors
    /// An embedded experiment does not validate, or a batch failed.
    pub fn compute(threads: usize) -> Result<HexapodTable1, ReproduceError> {
        let t1 = spec(HEXAPOD_TABLE1_TOML, "hexapod-table1.toml (embedded)")?;
        let t1n = spec(
            HEXAPOD_TABLE1_NOISE_TOML,
            "hexapod-table1-noise.toml (embedded)",
        )?;
        Ok(HexapodTable1 {
            table1: Table1::compute(&t1)?,
            noise: Table1Noise::compute(&t1n, threads)?,
        })
    }
}

/// The maximum offsets (`max(|x|, |y|, |z|)` mm, `max(|gamma|, |beta|, |alpha|)` deg) at the
/// converging measurement of every converged trial of a run, ascending.
#[derive(Clone, Debug)]
pub struct ConvergedOffsets {
    /// `max(|x|, |y|, |z|)` (mm), ascending.
    pub max_mm: Vec<f64>,
    /// `max(|gamma|, |beta|, |alpha|)` (deg), ascending.
    pub max_deg: Vec<f64>,
}

impl ConvergedOffsets {
    /// The maxima of `run`'s converged trials.
    pub fn of(run: &RunRecord) -> ConvergedOffsets {
        let (mut max_mm, mut max_deg): (Vec<f64>, Vec<f64>) = run
            .trials
            .iter()
            .filter_map(|t| {
                let k = t.result.converged_at?;
                t.offsets.get(k - 1).map(max_offsets)
            })
            .unzip();
        max_mm.sort_by(f64::total_cmp);
        max_deg.sort_by(f64::total_cmp);
        ConvergedOffsets { max_mm, max_deg }
    }

    /// Converged trials.
    pub fn count(&self) -> u64 {
        self.max_mm.len() as u64
    }

    /// The `q` quantiles (rank `floor(q (n - 1))`) of the (mm, deg) maxima.
    pub fn quantile(&self, q: f64) -> (Option<f64>, Option<f64>) {
        (quantile(&self.max_mm, q), quantile(&self.max_deg, q))
    }
}

/// The smallest and largest ratio of a row of offsets to the previous one, over every axis and
/// the rows `2 / 1` to `last / last - 1` (1-based); none when a row is missing.
pub fn ratio_range(rows: &[[f64; 6]], last: usize) -> Option<(f64, f64)> {
    if rows.len() < last || last < 2 {
        return None;
    }
    let ratios = (1..last).flat_map(|k| (0..6).map(move |a| rows[k][a] / rows[k - 1][a]));
    Some(
        ratios.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), r| {
            (lo.min(r), hi.max(r))
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ratio_range_covers_every_axis_of_the_rows_asked() {
        let rows = [
            [1.0, 2.0, -4.0, 1.0, 1.0, 1.0],
            [-0.02, -0.04, 0.1, -0.01, -0.02, -0.02],
            [0.0004, 0.0008, -0.002, 0.0002, 0.0004, 0.0004],
            [9.0; 6],
        ];
        let (lo, hi) = ratio_range(&rows, 3).unwrap();
        assert!((lo - -0.025).abs() < 1e-12, "{lo}");
        assert!((hi - -0.01).abs() < 1e-12, "{hi}");
        assert!(ratio_range(&rows, 5).is_none());
        assert!(ratio_range(&rows, 1).is_none());
    }
}
