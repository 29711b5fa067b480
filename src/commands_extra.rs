//! `losloc plot` and `losloc reproduce`, and the `--plot` file of `losloc trial`: arguments
//! (clap) and what they do, on top of `losloc::report::plot` and `losloc::report::reproduce`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use losloc::experiment::ExperimentSpec;
use losloc::localization::LoopConfig;
use losloc::report::plot::{self, SweepSample, Tolerance};
use losloc::report::reproduce::{self, ReproduceError};
use losloc::report::trial::TrialReport;
use losloc::summary::Summary;

use crate::commands::Failure;

/// Which figure `losloc plot` draws from one summary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum FigureArg {
    /// All four panels: convergence profile (translation, rotation), iterations, residuals.
    All,
    /// The convergence profile (median |offset| per axis, 5-95% band, tolerance), like Figure 5.
    Profile,
    /// The histogram of the convergence iteration.
    Iterations,
    /// The residuals at convergence per axis, over the tolerance.
    Residuals,
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A summary from `losloc run` or `losloc merge`; with --sweep, one per point of the sweep
    /// (or one sweep summary).
    #[arg(required = true, value_name = "SUMMARY.json")]
    pub inputs: Vec<PathBuf>,
    /// Write the SVG here (atomically).
    #[arg(short, long, value_name = "FILE.svg")]
    pub output: PathBuf,
    /// Which figure of a single summary.
    #[arg(long, value_enum, default_value_t = FigureArg::All)]
    pub figure: FigureArg,
    /// Draw the mean iterations and the convergence rate of several summaries against this
    /// parameter, a dotted key of their experiment (e.g. actuation.sigma_um). A sweep summary
    /// (one input with `points`) is drawn so without it, against KEY if given (e.g. sigma_um),
    /// else against its first numeric swept parameter; named parameters (estimator) label lines.
    #[arg(long, value_name = "KEY")]
    pub sweep: Option<String>,
}

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Folder for REPRODUCTION.md and its figures/ (created if missing).
    #[arg(long, value_name = "DIR", default_value = "docs")]
    pub out: PathBuf,
}

fn read_json(path: &Path) -> Result<serde_json::Value, Failure> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))?;
    serde_json::from_str(&text)
        .map_err(|e| Failure::Usage(format!("{}: not JSON: {e}", path.display())))
}

fn read_summary(path: &Path, json: serde_json::Value) -> Result<Summary<ExperimentSpec>, Failure> {
    serde_json::from_value(json)
        .map_err(|e| Failure::Usage(format!("{}: not a losloc summary: {e}", path.display())))
}

fn write_svg(path: &Path, svg: &str) -> Result<(), Failure> {
    losloc::report::io::write_atomic(path, svg.as_bytes())
        .map_err(|e| Failure::Runtime(format!("{}: {e}", path.display())))
}

fn plot_failure(e: plot::PlotError) -> Failure {
    Failure::Usage(e.to_string())
}

/// A sweep summary's figure, against `key` or its first numeric swept parameter (a named one,
/// such as `estimator`, labels lines).
fn sweep_summary_figure(
    path: &Path,
    samples: &[SweepSample],
    key: Option<&str>,
) -> Result<String, Failure> {
    let x = match key {
        Some(k) => k.to_string(),
        None => samples
            .first()
            .and_then(|s| {
                s.values
                    .iter()
                    .find(|(_, v)| v.as_f64().is_some())
                    .map(|(k, _)| k.clone())
            })
            .ok_or_else(|| {
                Failure::Usage(format!(
                    "{}: the sweep has no numeric parameter to plot against",
                    path.display()
                ))
            })?,
    };
    plot::sweep_svg(&x, samples).map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))
}

/// Several summaries against the parameter at dotted `key` of their experiments.
fn summaries_sweep_figure(inputs: &[PathBuf], key: &str) -> Result<String, Failure> {
    let samples = inputs
        .iter()
        .map(|p| {
            let s = read_summary(p, read_json(p)?)?;
            SweepSample::from_summary(key, &s)
                .map_err(|e| Failure::Usage(format!("{}: {e}", p.display())))
        })
        .collect::<Result<Vec<_>, _>>()?;
    plot::sweep_svg(key, &samples).map_err(plot_failure)
}

fn summary_figure(
    path: &Path,
    json: serde_json::Value,
    figure: FigureArg,
) -> Result<String, Failure> {
    let s = read_summary(path, json)?;
    match figure {
        FigureArg::All => plot::summary_svg(&s),
        FigureArg::Profile => plot::profile_svg(&s),
        FigureArg::Iterations => plot::iterations_svg(&s),
        FigureArg::Residuals => plot::residuals_svg(&s),
    }
    .map_err(|e| Failure::Usage(format!("{}: {e}", path.display())))
}

/// `losloc plot`: one summary's figure, or a sweep's.
pub fn plot(args: PlotArgs) -> Result<ExitCode, Failure> {
    let key = args.sweep.as_deref();
    let svg =
        match args.inputs.as_slice() {
            [one] => {
                let json = read_json(one)?;
                match (plot::sweep_samples_from_json(&json), key) {
                    (Some(samples), _) => sweep_summary_figure(one, &samples, key)?,
                    (None, Some(k)) => summaries_sweep_figure(&args.inputs, k)?,
                    (None, None) => summary_figure(one, json, args.figure)?,
                }
            }
            inputs => match key {
                Some(k) => summaries_sweep_figure(inputs, k)?,
                None => return Err(Failure::Usage(
                    "several summaries make a sweep: add --sweep KEY (e.g. --sweep actuation.eta)"
                        .into(),
                )),
            },
        };
    write_svg(&args.output, &svg)?;
    Ok(ExitCode::SUCCESS)
}

/// `losloc reproduce`: runs the paper's experiments and writes the report.
pub fn reproduce(args: ReproduceArgs) -> Result<ExitCode, Failure> {
    let written = reproduce::write_report(&args.out).map_err(|e| match e {
        ReproduceError::Io { .. } => Failure::Usage(format!("--out {}: {e}", args.out.display())),
        other => Failure::Runtime(other.to_string()),
    })?;
    for path in &written {
        println!("wrote {}", path.display());
    }
    Ok(ExitCode::SUCCESS)
}

/// `losloc trial --plot FILE.svg`: the trial's offsets with the loop's tolerance lines.
pub fn write_trial_plot(
    path: &Path,
    report: &TrialReport,
    config: &LoopConfig,
) -> Result<(), Failure> {
    let tol = Tolerance {
        mm: config.tolerance_mm,
        deg: config.tolerance_deg,
    };
    let svg = plot::trial_svg_with_tolerance(report, tol).map_err(plot_failure)?;
    write_svg(path, &svg)
}
