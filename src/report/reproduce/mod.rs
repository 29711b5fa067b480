//! The reproduction report's numbers and figures: runs the paper's experiments and computes what
//! sets losloc's results beside the paper's Table 1, the Table 1 case with noise (Figure 5) and
//! Table B1, as typed data ([`Reproduction`]), and draws its SVG figures ([`figures`]). The
//! report's prose (the Markdown that `losloc reproduce` writes) is the binary's: it is built from
//! these numbers alone.
//!
//! The experiments are the shipped files `experiments/paper-table1.toml`,
//! `paper-table1-noise.toml` and `paper-b1.toml` (embedded at build time), run as they are; the
//! only variations are views of the same trials: the noise case measured eight times without
//! stopping (Figure 5), Table B1 also with `loop.start_mode = "from-home"`, and Table B1 without
//! noise (which explains its iteration counts). Nothing is tuned to the paper's printed numbers.
//! A last section runs the Table 1 motion on the default 6-UPS hexapod (`docs/mechanisms.md`): the
//! two Table 1 experiments with `[mechanism] kind = "6-UPS"` ([`HEXAPOD_TABLE1_TOML`],
//! [`HEXAPOD_TABLE1_NOISE_TOML`]), beside the 3xPPRS; the paper has no numbers for it.
//! Every trial is seeded and figures are deterministic, so the same code gives the same bytes:
//! `tests/reproduce.rs` checks `docs/REPRODUCTION.md` and `docs/figures/` against a fresh run of
//! `losloc reproduce`.

pub mod b1;
pub mod hexapod;
pub mod paper;
mod run;
pub mod table1;

use crate::experiment::runner::RunError;
use crate::experiment::{ExperimentSpec, SpecError};
use crate::localization::StartMode;
use crate::report::plot::{self, PlotError};

pub use b1::{B1Mode, CaseStats, NoiseFree};
pub use hexapod::{HexapodTable1, HEXAPOD_TABLE1_NOISE_TOML, HEXAPOD_TABLE1_TOML};
pub use run::{run_all, RunRecord, TrialRecord};
pub use table1::{Table1, Table1Noise, RUN_ALL};

/// `experiments/paper-table1.toml`.
pub const TABLE1_TOML: &str = include_str!("../../../experiments/paper-table1.toml");
/// `experiments/paper-table1-noise.toml`.
pub const TABLE1_NOISE_TOML: &str = include_str!("../../../experiments/paper-table1-noise.toml");
/// `experiments/paper-b1.toml`.
pub const B1_TOML: &str = include_str!("../../../experiments/paper-b1.toml");

/// Why the report could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReproduceError {
    /// A shipped experiment file does not parse or validate.
    #[error("{0}")]
    Spec(Box<SpecError>),
    /// A batch failed.
    #[error("{0}")]
    Run(RunError),
    /// A shipped experiment is not the paper's (its poses changed).
    #[error("{0}")]
    Experiment(String),
    /// A figure could not be drawn.
    #[error("{0}")]
    Plot(#[from] PlotError),
}

fn spec(text: &str, file: &str) -> Result<ExperimentSpec, ReproduceError> {
    ExperimentSpec::from_toml_str(text, &format!("experiments/{file}"))
        .map_err(|e| ReproduceError::Spec(Box::new(e)))
}

/// Everything the report shows, computed.
#[derive(Clone, Debug)]
pub struct Reproduction {
    /// Table 1: `experiments/paper-table1.toml`.
    pub table1: Table1,
    /// Table 1 with noise (Figure 5): `experiments/paper-table1-noise.toml`.
    pub noise: Table1Noise,
    /// Table B1, exact start: `experiments/paper-b1.toml`.
    pub exact: B1Mode,
    /// Table B1, start from home.
    pub home: B1Mode,
    /// The Table 1 motion on the default 6-UPS hexapod.
    pub hexapod: HexapodTable1,
}

impl Reproduction {
    /// Runs the paper's experiments on `threads` worker threads (0: all cores; the numbers are
    /// the same at any count).
    ///
    /// # Errors
    /// A shipped experiment does not validate or is not the paper's, or a batch failed.
    pub fn compute(threads: usize) -> Result<Reproduction, ReproduceError> {
        let t1 = spec(TABLE1_TOML, "paper-table1.toml")?;
        let t1n = spec(TABLE1_NOISE_TOML, "paper-table1-noise.toml")?;
        let b1 = spec(B1_TOML, "paper-b1.toml")?;
        Ok(Reproduction {
            table1: table1::Table1::compute(&t1)?,
            noise: table1::Table1Noise::compute(&t1n, threads)?,
            exact: b1::B1Mode::compute(&b1, StartMode::Exact, threads)?,
            home: b1::B1Mode::compute(&b1, StartMode::FromHome, threads)?,
            hexapod: hexapod::HexapodTable1::compute(threads)?,
        })
    }
}

fn case_shares(mode: &b1::B1Mode) -> Vec<plot::CaseShares> {
    mode.cases
        .iter()
        .map(|c| {
            let b = c.buckets();
            let n = c.seeds.max(1) as f64;
            plot::CaseShares {
                label: c.label.trim_start_matches("B1-").to_string(),
                shares: b.map(|v| v as f64 / n),
                note: c.paper.iterations.to_string(),
            }
        })
        .collect()
}

/// The report's figures, `(file name, SVG)`, in the order the report shows them.
///
/// # Errors
/// A figure could not be drawn.
pub fn figures(r: &Reproduction) -> Result<Vec<(String, String)>, ReproduceError> {
    let tol = plot::Tolerance {
        mm: r.noise.tolerance.tolerance_mm,
        deg: r.noise.tolerance.tolerance_deg,
    };
    let mut out = vec![
        (
            "table1.svg".to_string(),
            plot::trial_svg_with_tolerance(&r.table1.report, tol)?,
        ),
        (
            "table1-noise-profile.svg".to_string(),
            plot::profile_svg(&r.noise.all.summary)?,
        ),
        (
            "table1-noise-iterations.svg".to_string(),
            plot::iterations_svg(&r.noise.stop.summary)?,
        ),
    ];
    for mode in [&r.exact, &r.home] {
        let name = mode.mode.name();
        let title = format!(
            "Table B1, start mode {name}: share of 1,000 seeds per case by convergence iteration (above each bar: the paper's count)"
        );
        out.push((
            format!("b1-{name}-cases.svg"),
            plot::case_shares_svg(&title, &case_shares(mode))?,
        ));
        out.push((
            format!("b1-{name}-summary.svg"),
            plot::summary_svg(&mode.run.summary)?,
        ));
    }
    out.push((
        "hexapod-table1.svg".to_string(),
        plot::trial_svg_with_tolerance(&r.hexapod.table1.report, tol)?,
    ));
    out.push((
        "hexapod-table1-noise-iterations.svg".to_string(),
        plot::iterations_svg(&r.hexapod.noise.stop.summary)?,
    ));
    Ok(out)
}
