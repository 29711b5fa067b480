//! The reproduction report: runs the paper's experiments and sets losloc's results beside the
//! paper's Table 1, the Table 1 case with noise (Figure 5) and Table B1, in Markdown with SVG
//! figures.
//!
//! The experiments are the shipped files `experiments/paper-table1.toml`,
//! `paper-table1-noise.toml` and `paper-b1.toml` (embedded at build time), run as they are; the
//! only variations are views of the same trials: the noise case measured eight times without
//! stopping (Figure 5), Table B1 also with `loop.start_mode = "from-home"`, and Table B1 without
//! noise (which explains its iteration counts). Nothing is tuned to the paper's printed numbers.
//! A last section runs the Table 1 motion on the default 6-UPS hexapod (`docs/mechanisms.md`): the
//! two Table 1 experiments with `[mechanism] kind = "6-UPS"` ([`HEXAPOD_TABLE1_TOML`],
//! [`HEXAPOD_TABLE1_NOISE_TOML`]), beside the 3xPPRS; the paper has no numbers for it.
//! Every trial is seeded, figures are deterministic, and the text has no dates or timings, so the
//! same code gives the same bytes: `tests/reproduce.rs` checks `docs/REPRODUCTION.md` and
//! `docs/figures/` against a fresh run.

mod b1;
mod hexapod;
mod markdown;
pub mod paper;
mod run;
mod table1;
mod text;

use std::path::{Path, PathBuf};

use crate::experiment::runner::RunError;
use crate::experiment::{ExperimentSpec, SpecError};
use crate::localization::StartMode;
use crate::report::plot::{self, PlotError};

pub use hexapod::{HEXAPOD_TABLE1_NOISE_TOML, HEXAPOD_TABLE1_TOML};
pub use run::{run_all, RunRecord, TrialRecord};

/// File name of the report in its folder.
pub const REPORT_FILE: &str = "REPRODUCTION.md";
/// Folder of the figures, beside the report.
pub const FIGURES_DIR: &str = "figures";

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
    /// Writing a file failed.
    #[error("{}: {error}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The error.
        error: std::io::Error,
    },
}

fn spec(text: &str, file: &str) -> Result<ExperimentSpec, ReproduceError> {
    ExperimentSpec::from_toml_str(text, &format!("experiments/{file}"))
        .map_err(|e| ReproduceError::Spec(Box::new(e)))
}

/// Everything the report shows.
pub(crate) struct Reproduction {
    pub table1: table1::Table1,
    pub noise: table1::Table1Noise,
    pub exact: b1::B1Mode,
    pub home: b1::B1Mode,
    pub hexapod: hexapod::HexapodTable1,
}

impl Reproduction {
    fn compute(threads: usize) -> Result<Reproduction, ReproduceError> {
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

/// The report's text and figures, not yet written.
#[derive(Clone, Debug, PartialEq)]
pub struct ReportFiles {
    /// `REPRODUCTION.md`.
    pub markdown: String,
    /// `(file name, SVG)` of each figure, to be written under [`FIGURES_DIR`].
    pub figures: Vec<(String, String)>,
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

fn figures(r: &Reproduction) -> Result<Vec<(String, String)>, ReproduceError> {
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

/// Runs the paper's experiments on `threads` worker threads (0: all cores; the report is the same
/// at any count) and makes the report (text and figures), without writing them.
pub fn generate(threads: usize) -> Result<ReportFiles, ReproduceError> {
    let r = Reproduction::compute(threads)?;
    Ok(ReportFiles {
        markdown: text::render(&r),
        figures: figures(&r)?,
    })
}

/// `bytes` complete in a temporary file beside `path`, to be renamed to it.
fn stage(
    path: PathBuf,
    bytes: &[u8],
) -> Result<(tempfile::NamedTempFile, PathBuf), ReproduceError> {
    use std::io::Write;
    let io = |error| ReproduceError::Io {
        path: path.clone(),
        error,
    };
    let mut tmp = crate::report::io::temp_beside(&path).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    Ok((tmp, path))
}

/// Runs the paper's experiments (as [`generate`]) and writes `out_dir/REPRODUCTION.md` and its
/// figures under `out_dir/figures/` (creating the folders); returns the files written, report
/// first.
pub fn write_report(out_dir: &Path, threads: usize) -> Result<Vec<PathBuf>, ReproduceError> {
    let files = generate(threads)?;
    let fig_dir = out_dir.join(FIGURES_DIR);
    std::fs::create_dir_all(&fig_dir).map_err(|error| ReproduceError::Io {
        path: fig_dir.clone(),
        error,
    })?;
    // Every file complete under a temporary name first, then renamed one by one: a failure
    // leaves no report without its figures.
    let mut staged = vec![stage(out_dir.join(REPORT_FILE), files.markdown.as_bytes())?];
    for (name, svg) in &files.figures {
        staged.push(stage(fig_dir.join(name), svg.as_bytes())?);
    }
    staged
        .into_iter()
        .map(|(tmp, path)| {
            crate::report::io::persist(tmp, &path)
                .map(|()| path.clone())
                .map_err(|error| ReproduceError::Io { path, error })
        })
        .collect()
}
