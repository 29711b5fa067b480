//! `losloc plot`: one summary's figure, or a sweep's (a sweep summary, or several summaries
//! against a key of their experiments); and the `--plot` file of `losloc trial`.

use std::path::{Path, PathBuf};

use losloc::localization::LoopConfig;
use losloc::report::plot::{self, SweepSample, Tolerance};
use losloc::report::read::{read_text, SummaryFile};
use losloc::report::trial::TrialReport;

use super::output::{self, Dest, Output};
use super::{usage, validate_summary, validate_sweep, Failure};
use crate::cli::{FigureArg, PlotArgs};

/// The summary file at `path`, read and validated (see [`validate_summary`]).
fn read_summary(path: &Path) -> Result<SummaryFile, Failure> {
    let (name, text) = (path.display().to_string(), read_text(path)?);
    let file = SummaryFile::parse(&name, &text)?;
    match &file {
        SummaryFile::Single(s) => validate_summary(&name, &text, &s.engine)?,
        SummaryFile::Sweep(w) => validate_sweep(&name, w)?,
    }
    Ok(file)
}

/// Bad input, naming the file.
fn in_file(path: &Path) -> impl Fn(plot::PlotError) -> Failure + '_ {
    move |e| Failure::Usage(format!("{}: {e}", path.display()))
}

/// A sweep summary's figure, against `key` or its first numeric swept parameter (a named one,
/// such as `estimator`, labels lines).
fn sweep_summary_figure(
    path: &Path,
    samples: &[SweepSample],
    key: Option<&str>,
) -> Result<String, Failure> {
    let first_numeric = || {
        samples.first().and_then(|s| {
            s.values
                .iter()
                .find(|(_, v)| v.as_f64().is_some())
                .map(|(k, _)| k.clone())
        })
    };
    let x = key
        .map(str::to_string)
        .or_else(first_numeric)
        .ok_or_else(|| {
            Failure::Usage(format!(
                "{}: the sweep has no numeric parameter to plot against",
                path.display()
            ))
        })?;
    plot::sweep_svg(&x, samples).map_err(in_file(path))
}

/// Several summaries against the parameter at dotted `key` of their experiments.
fn summaries_sweep_figure(inputs: &[PathBuf], key: &str) -> Result<String, Failure> {
    let samples = inputs
        .iter()
        .map(|p| {
            let s = read_summary(p)?.into_single(&p.display().to_string())?;
            SweepSample::from_summary(key, &s).map_err(in_file(p))
        })
        .collect::<Result<Vec<_>, _>>()?;
    plot::sweep_svg(key, &samples).map_err(usage)
}

/// The figure of one input: a sweep summary's, or the chosen figure of one experiment's summary.
fn one_input_figure(path: &Path, args: &PlotArgs) -> Result<String, Failure> {
    let key = args.sweep.as_deref();
    let s = match (read_summary(path)?, key) {
        (SummaryFile::Sweep(_), _) if args.map.is_some() => {
            return Err(Failure::Usage(format!(
                "{}: a sweep summary: --map draws one summary's map (run one point, e.g.                  without [sweep])",
                path.display()
            )))
        }
        (SummaryFile::Sweep(w), _) => {
            return sweep_summary_figure(path, &plot::sweep_samples(&w), key)
        }
        (SummaryFile::Single(_), Some(k)) => return summaries_sweep_figure(&args.inputs, k),
        (SummaryFile::Single(s), None) => s,
    };
    if let Some(statistic) = args.map.as_deref() {
        return plot::map_svg(&s, statistic).map_err(in_file(path));
    }
    match args.figure {
        FigureArg::All => plot::summary_svg(&s),
        FigureArg::Profile => plot::profile_svg(&s),
        FigureArg::Iterations => plot::iterations_svg(&s),
        FigureArg::Residuals => plot::residuals_svg(&s),
    }
    .map_err(in_file(path))
}

/// `losloc plot`: one summary's figure, or a sweep's.
pub fn plot(args: PlotArgs) -> Result<u8, Failure> {
    let inputs: Vec<(&str, &Path)> = args
        .inputs
        .iter()
        .map(|p| ("a summary to plot", p.as_path()))
        .collect();
    let out = output::prepare_one(Dest::new("-o", &args.output), &inputs)?;
    let svg = match (args.inputs.as_slice(), args.sweep.as_deref()) {
        ([one], _) => one_input_figure(one, &args)?,
        (inputs, Some(k)) => summaries_sweep_figure(inputs, k)?,
        (_, None) => {
            return Err(Failure::Usage(
                "several summaries make a sweep: add --sweep KEY (e.g. --sweep actuation.eta)"
                    .into(),
            ))
        }
    };
    out.write_all(svg.as_bytes())?;
    Ok(0)
}

/// `losloc trial --plot FILE.svg`: the trial's offsets with the loop's tolerance lines.
pub fn write_trial_plot(
    out: Output,
    report: &TrialReport,
    config: &LoopConfig,
) -> Result<(), Failure> {
    let tol = Tolerance {
        mm: config.tolerance_mm,
        deg: config.tolerance_deg,
    };
    let svg = plot::trial_svg_with_tolerance(report, tol).map_err(usage)?;
    out.write_all(svg.as_bytes())
}
