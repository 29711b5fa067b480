//! Per-trial rows: the typed row ([`TrialRow`]) the batch runner hands, in index order, to the
//! [`RowSink`] of its [`RunOptions`](super::runner::RunOptions), and the sinks the front ends
//! share: the trial CSV ([`CsvRows`], `losloc run --trials-out`) and the kept trials of the
//! reproduction report ([`KeepRows`]).

use std::io::Write;

use crate::geometry::Pose;
use crate::localization::{IterationRecord, Observer, TrialResult};

/// One trial of a batch, as the runner hands it to a [`RowSink`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialRow<'a> {
    /// The trial's index in the experiment.
    pub index: u64,
    /// Its start pose.
    pub start: Pose,
    /// Its desired pose.
    pub desired: Pose,
    /// Its result: the outcome, `converged_at`, the measurements made (`iterations`), the first and
    /// the final offsets, the start's flags.
    pub result: TrialResult,
    /// The offset of every measurement, in order, where the sink asks for them
    /// ([`RowSink::offsets`]); empty otherwise.
    pub offsets: &'a [[f64; 6]],
}

/// Where a batch's trial rows go: called from the thread that runs the batch, in index order, the
/// rows of a wave of chunks before the next wave starts (so nothing holds all trials).
pub trait RowSink {
    /// Whether the rows should carry every measurement's offset ([`TrialRow::offsets`]); off by
    /// default (the runner then keeps none).
    fn offsets(&self) -> bool {
        false
    }
    /// Called once before the first row (also for an empty range).
    ///
    /// # Errors
    /// When the sink cannot take rows (the batch stops with [`super::runner::RunError::Io`]).
    fn begin(&mut self) -> std::io::Result<()> {
        Ok(())
    }
    /// One trial's row.
    ///
    /// # Errors
    /// As [`RowSink::begin`].
    fn row(&mut self, row: &TrialRow<'_>) -> std::io::Result<()>;
    /// Called once after the last row of a batch that ran to its end.
    ///
    /// # Errors
    /// As [`RowSink::begin`].
    fn finish(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// Header of the trial CSV.
pub const CSV_HEADER: &str = "index,start_x_mm,start_y_mm,start_z_mm,start_gamma_deg,start_beta_deg,start_alpha_deg,\
desired_x_mm,desired_y_mm,desired_z_mm,desired_gamma_deg,desired_beta_deg,desired_alpha_deg,outcome,converged_at,\
measurements,final_x_mm,final_y_mm,final_z_mm,final_gamma_deg,final_beta_deg,final_alpha_deg,\
first_x_mm,first_y_mm,first_z_mm,first_gamma_deg,first_beta_deg,first_alpha_deg,\
true_x_mm,true_y_mm,true_z_mm,true_gamma_deg,true_beta_deg,true_alpha_deg\n";

/// The trial CSV ([`CSV_HEADER`], then one line per trial) written to `W`: numbers as Rust prints
/// them (the shortest text that parses back to the same `f64`), an empty cell for a missing
/// `converged_at` or offset. The offsets: the final estimate's from the desired pose
/// (`final_*`), the first measurement's (`first_*`), and where the platform truly ends, the true
/// pose of the last measurement from the desired pose (`true_*`).
pub struct CsvRows<W: Write> {
    out: W,
    line: String,
}

impl<W: Write> CsvRows<W> {
    /// A CSV sink writing to `out`.
    pub fn new(out: W) -> Self {
        CsvRows {
            out,
            line: String::with_capacity(512),
        }
    }

    /// The writer back.
    pub fn into_inner(self) -> W {
        self.out
    }
}

/// The CSV line of `row` into `out` (not cleared), with its newline.
pub fn csv_line(out: &mut String, row: &TrialRow<'_>) {
    use std::fmt::Write as _;
    let r = &row.result;
    let _ = write!(out, "{}", row.index);
    for v in row.start.0.iter().chain(&row.desired.0) {
        let _ = write!(out, ",{v}");
    }
    let _ = write!(out, ",{},", r.outcome.name());
    if let Some(k) = r.converged_at {
        let _ = write!(out, "{k}");
    }
    let _ = write!(out, ",{}", r.iterations);
    for offset in [&r.final_offset, &r.first_offset, &r.final_true_offset] {
        match offset {
            Some(o) => o.iter().for_each(|v| {
                let _ = write!(out, ",{v}");
            }),
            None => out.push_str(",,,,,,"),
        }
    }
    out.push('\n');
}

impl<W: Write> RowSink for CsvRows<W> {
    fn begin(&mut self) -> std::io::Result<()> {
        self.out.write_all(CSV_HEADER.as_bytes())
    }

    fn row(&mut self, row: &TrialRow<'_>) -> std::io::Result<()> {
        self.line.clear();
        csv_line(&mut self.line, row);
        self.out.write_all(self.line.as_bytes())
    }

    fn finish(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// One kept trial: its result and the offset `P_est,k - P_d` of every measurement.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialRecord {
    /// The trial's result.
    pub result: TrialResult,
    /// Offsets of measurements 1, 2, ... (mm, deg).
    pub offsets: Vec<[f64; 6]>,
}

/// Keeps every trial ([`TrialRecord`]), in index order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KeepRows {
    /// The trials so far.
    pub trials: Vec<TrialRecord>,
}

impl RowSink for KeepRows {
    fn offsets(&self) -> bool {
        true
    }

    fn row(&mut self, row: &TrialRow<'_>) -> std::io::Result<()> {
        self.trials.push(TrialRecord {
            result: row.result,
            offsets: row.offsets.to_vec(),
        });
        Ok(())
    }
}

/// An observer keeping every measurement's offset (for [`TrialRow::offsets`]).
pub(crate) struct KeepOffsets<'a>(pub &'a mut Vec<[f64; 6]>);

impl Observer for KeepOffsets<'_> {
    fn iteration(&mut self, r: &IterationRecord) {
        self.0.push(r.offset);
    }
}
