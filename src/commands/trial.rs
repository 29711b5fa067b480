//! `losloc trial`: one localization trial, from flags (on either mechanism's default geometry) or
//! replayed from an experiment (on its mechanism), printed as the paper's Table 1 (or JSON),
//! optionally drawn.

use std::path::Path;

use losloc::experiment::runner::{RunError, TrialContext};
use losloc::experiment::{ExperimentSpec, SpecError};
use losloc::localization::{PoseError, StartMode};
use losloc::mechanism::Kinematics;
use losloc::report::trial::{self as trials, TrialOptions, TrialReport, TrialSetup};
use losloc::{Localizer, Pose};

use super::output::{self, Dest};
use super::plot::write_trial_plot;
use super::{load_spec, Failure};
use crate::cli::{StartModeArg, TrialArgs};

/// A trial ready to run: the localizer, its poses, the streams of trial `index` of an experiment
/// of master seed `seed` (so that it replays exactly as in `losloc run`), and its report's set-up.
struct Trial {
    loc: Localizer,
    start: Pose,
    desired: Pose,
    seed: u64,
    index: u64,
    setup: Option<TrialSetup>,
}

/// The trial options of `losloc trial`'s flags.
fn trial_options(args: &TrialArgs) -> Result<TrialOptions, Failure> {
    // clap's value parser admits only the kinds of `MECHANISM_KINDS`; each has a default.
    let mechanism = trials::default_mechanism(&args.mechanism).ok_or_else(|| {
        Failure::Usage(format!(
            "--mechanism {}: no default geometry for this kind",
            args.mechanism
        ))
    })?;
    let opts = TrialOptions {
        mechanism,
        eta: args.eta,
        sigma_um: args.sigma_um,
        max_iterations: args.max_iterations,
        iterations: args.iterations,
        start_mode: match args.start_mode {
            StartModeArg::Exact => StartMode::Exact,
            StartModeArg::FromHome => StartMode::FromHome,
        },
        tolerance_mm: args.tolerance_mm,
        tolerance_deg: args.tolerance_deg,
        method: args.estimator.method(),
        targets_mm: args.targets.as_ref().map(|t| t.targets.as_slice().to_vec()),
        psd_noise_um: args.psd_noise_um,
        psd_resolution_um: args.psd_resolution_um,
        pointing_noise_urad: args.pointing_noise_urad,
        readings_per_ray: args.readings_per_ray,
    };
    // clap's parsers checked each flag by the library's table of ranges as they read it (so its
    // message names the flag); the options' own check, by the same table, stays the last word.
    opts.validate().map_err(|e| {
        Failure::Usage(format!(
            "--{} {}: must be {}",
            e.option.replace('_', "-"),
            e.value,
            e.rule
        ))
    })?;
    Ok(opts)
}

/// The sensing set-up and estimator of `losloc trial`'s flags, as the keys of an experiment (so
/// that the flags map to the library as `[sensing]` and `[estimator]` do), checked by the
/// experiment's rules.
fn trial_setup(args: &TrialArgs, opts: &TrialOptions) -> Result<ExperimentSpec, Failure> {
    trials::setup(opts, "losloc trial").map_err(|e| match (&e, &args.targets) {
        (
            SpecError::Invalid {
                path,
                value,
                reason,
                ..
            },
            Some(t),
        ) if path.starts_with("sensing.targets_mm") => Failure::Usage(format!(
            "--targets {}: expands to {path} = {value}: {reason}",
            t.pattern
        )),
        _ => Failure::Usage(e.to_string()),
    })
}

/// Trial `index` of the experiment at `path`: its poses, streams and settings.
fn from_experiment(path: &Path, index: u64) -> Result<Trial, Failure> {
    let spec = load_spec(Some(path))?;
    if let Some(sweep) = &spec.sweep {
        return Err(Failure::Usage(format!(
            "--from-experiment {}: has a [sweep] of {} points; a trial replays one experiment: \
             set the point's values in a copy without [sweep]",
            path.display(),
            sweep.len()
        )));
    }
    if index >= spec.trials() {
        return Err(Failure::Usage(format!(
            "--index {index}: {} has {} trials (0..{})",
            path.display(),
            spec.trials(),
            spec.trials()
        )));
    }
    let ctx = TrialContext::new(&spec);
    let poses = ctx.poses(index).map_err(|e| {
        // Name the case (as the file does), not the trial it became.
        Failure::Usage(match (&e, spec.case_of_trial(index)) {
            (RunError::Pose { error, .. }, Some((i, _))) => format!(
                "{}: poses.cases[{i}]: {error} (trial {index})",
                path.display()
            ),
            _ => format!("{}: {e}", path.display()),
        })
    })?;
    Ok(Trial {
        // A trial's report, as from flags: the bound at every measurement (the experiment's study
        // is a batch's; it draws no random numbers, so the trial replays alike).
        loc: trials::localizer(&spec),
        start: poses.input.start,
        desired: poses.input.desired,
        seed: spec.seed,
        index,
        setup: trials::report_setup(&spec),
    })
}

/// The trial of the flags: trial 0 of an experiment of seed `--seed`.
fn from_flags(args: &TrialArgs) -> Result<Trial, Failure> {
    let opts = trial_options(args)?;
    let spec = trial_setup(args, &opts)?;
    let loc = trials::localizer(&spec);
    let start = args
        .start
        .map(Pose)
        .unwrap_or_else(|| loc.mechanism.home_pose());
    Ok(Trial {
        loc,
        start,
        desired: Pose(args.desired.unwrap_or_default()),
        seed: args.seed,
        index: 0,
        setup: trials::report_setup(&spec),
    })
}

fn fmt_pose(p: &[f64; 6]) -> String {
    p.iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// Runs the trial on the batch's streams and reports it; a pose it cannot reach is the fault of
/// the flag that gave it.
fn report(t: Trial) -> Result<TrialReport, Failure> {
    let mut report = trials::run(&t.loc, &t.start, &t.desired, t.seed, t.index).map_err(|e| {
        let flag = match e {
            PoseError::StartUnreachable(_) => format!("--start {}", fmt_pose(&t.start.0)),
            _ => format!("--desired {}", fmt_pose(&t.desired.0)),
        };
        Failure::Usage(format!("{flag}: {e}"))
    })?;
    report.setup = t.setup;
    Ok(report)
}

/// The table, or pretty JSON with a trailing newline.
fn render(report: &TrialReport, json: bool) -> Result<String, Failure> {
    if !json {
        return Ok(report.render_table());
    }
    let mut s =
        serde_json::to_string_pretty(report).map_err(|e| Failure::Runtime(e.to_string()))?;
    s.push('\n');
    Ok(s)
}

pub fn trial(args: TrialArgs) -> Result<u8, Failure> {
    if let (Some(index), None) = (args.index, &args.from_experiment) {
        return Err(Failure::Usage(format!(
            "--index needs --from-experiment FILE: --index {index} names a trial of that experiment"
        )));
    }
    let mut dests = Vec::new();
    dests.extend(args.output.as_deref().map(|p| Dest::new("-o", p)));
    dests.extend(args.plot.as_deref().map(|p| Dest::new("--plot", p)));
    dests.push(Dest::stdout());
    let inputs: Vec<(&str, &Path)> = args
        .from_experiment
        .iter()
        .map(|p| ("the experiment", p.as_path()))
        .collect();
    let mut outs = output::prepare(&dests, &inputs)?.into_iter();
    let file_out = args.output.as_ref().and_then(|_| outs.next());
    let plot_out = args.plot.as_ref().and_then(|_| outs.next());
    let stdout = outs
        .next()
        .ok_or_else(|| Failure::Runtime("no stdout output (a bug)".into()))?;
    let t = match &args.from_experiment {
        Some(path) => from_experiment(path, args.index.unwrap_or(0))?,
        None => from_flags(&args)?,
    };
    let config = t.loc.config;
    let report = report(t)?;
    if let Some(out) = plot_out {
        write_trial_plot(out, &report, &config)?;
    }
    let text = render(&report, args.json)?;
    if let Some(out) = file_out {
        out.write_all(text.as_bytes())?;
    }
    stdout.write_all(text.as_bytes())?;
    Ok(0)
}
