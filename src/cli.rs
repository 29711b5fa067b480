//! Command-line parsing: every clap type of the binary, and the checks that turn flags into typed
//! options. It imports nothing of `commands`, which imports it.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
use losloc::estimation::Method;
use losloc::experiment::app::MAX_THREADS;
use losloc::experiment::calibration as setup;
use losloc::experiment::shard::Shard;
use losloc::experiment::spec::MECHANISM_KINDS;
use losloc::report::trial::{self, Range, TrialOption};
use losloc::sensing::Targets;

/// Monte Carlo studies of line-of-sight localization of parallel kinematic mechanisms (the paper's
/// 3xPPRS, a 6-UPS Gough-Stewart hexapod).
#[derive(Debug, Parser)]
#[command(name = "losloc", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one localization trial and print its offsets per iteration (like the paper's Table 1).
    Trial(TrialArgs),
    /// Run an experiment (a batch of trials) and write its JSON summary.
    Run(RunArgs),
    /// Merge summaries of shards of one experiment into the summary of the whole.
    Merge(MergeArgs),
    /// Check a summary against a golden one (exit 0: agree, 1: regression, 2: bad input).
    Check(CheckArgs),
    /// Draw a summary (or a sweep) as SVG: convergence profile, iterations, residuals.
    Plot(PlotArgs),
    /// Run the paper's experiments and write DIR/REPRODUCTION.md with its figures.
    Reproduce(ReproduceArgs),
    /// Choose the LOS target points on the PSD that minimize a criterion of the Cramér-Rao bound
    /// over the experiment's desired poses, and write them (JSON) with what they buy.
    Design(DesignArgs),
    /// Simulate a calibration campaign: trial I's machine as built, driven to N poses, its LOS
    /// readings written as a readings file (and FILE's .truth.json beside it).
    Campaign(CampaignArgs),
    /// Fit the machine's as-built values to a readings file (docs/calibration.md).
    Calibrate(CalibrateArgs),
}

/// How `losloc campaign` chooses its poses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PoseDesignArg {
    /// Uniform in the experiment's desired box, admissible.
    Random,
    /// Chosen greedily from ten times as many admissible candidates to maximize the determinant
    /// of the identification's Fisher information (at the experiment's explicit values).
    DOptimal,
}

#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// Experiment file (TOML): the machine, its tolerances, the sensing, the desired box.
    pub experiment: PathBuf,
    /// Measurement poses.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=setup::MAX_POSES as i64))]
    pub poses: u32,
    /// The trial whose machine is measured (its as-built draws).
    #[arg(long, default_value_t = 0)]
    pub index: u64,
    /// How the poses are chosen.
    #[arg(long, value_enum, default_value_t = PoseDesignArg::Random)]
    pub design: PoseDesignArg,
    /// The readings file to write (and FILE's stem + .truth.json: the drawn values).
    #[arg(short, long, value_name = "FILE.csv")]
    pub output: PathBuf,
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Experiment file (TOML): the model the fit starts from, its tolerances (the prior).
    pub experiment: PathBuf,
    /// The readings file (CSV, docs/calibration.md).
    #[arg(value_name = "FILE.csv")]
    pub readings: PathBuf,
    /// The groups fitted, comma-separated: joint-offsets, geometry, source, steering,
    /// psd-mounting, psd-scale, psd-distortion [default: all].
    #[arg(long, value_name = "GROUPS")]
    pub fit: Option<String>,
    /// Poses (the file's last ones) left out of the fit, for their prediction error.
    #[arg(long, value_name = "K", default_value_t = 0)]
    pub holdout: usize,
    /// Print the fitted values on stdout as an experiment fragment ([machine], [sensing]).
    #[arg(long)]
    pub toml: bool,
    /// Write the report (JSON) here, atomically [default: stdout, unless --toml].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct RunArgs {
    /// Experiment file (TOML) [default: the embedded default experiment, experiments/default.toml].
    pub experiment: Option<PathBuf>,
    /// Write the summary here (atomically) [default: stdout; on a terminal, runs/NAME.json with
    /// NAME the experiment's name, and a short report on stdout].
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Print the summary (JSON) on stdout even on a terminal, instead of the short report and
    /// runs/NAME.json (off a terminal, stdout gets the JSON anyway).
    #[arg(long, conflicts_with = "output")]
    pub json: bool,
    /// Worker threads [default: all cores].
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_THREADS as i64))]
    pub threads: Option<u32>,
    /// Override the number of trials (random poses only).
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=(i64::MAX as u64)))]
    pub trials: Option<u64>,
    /// Override the master seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stream one CSV row per trial to this file.
    #[arg(long, value_name = "FILE.csv")]
    pub trials_out: Option<PathBuf>,
    /// No progress bar, no report (on a terminal) and no end-of-run lines.
    #[arg(short, long)]
    pub quiet: bool,
    /// Print a progress line on stderr (trials done, trials/s, elapsed, ETA) when the first
    /// chunk completes and then every SECONDS seconds, on a terminal or not (for batch logs);
    /// replaces the bar.
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true, value_parser = parse_log_every)]
    pub log_every: Option<u64>,
    /// Run shard K of N (K from 0): the K-th of N contiguous, chunk-aligned trial ranges
    /// [default: from a Slurm job array's SLURM_ARRAY_TASK_* variables, else every trial].
    #[arg(long, value_name = "K/N", allow_hyphen_values = true, value_parser = parse_shard)]
    pub shard: Option<Shard>,
    /// In a Kubernetes Indexed Job: run shard JOB_COMPLETION_INDEX of N (the Job's completions).
    #[arg(long, value_name = "N", conflicts_with = "shard",
          value_parser = clap::value_parser!(u64).range(1..))]
    pub shard_count: Option<u64>,
    /// Write `"timing": null` (for committed golden files, which then change only with results).
    #[arg(long)]
    pub no_timing: bool,
    /// On SIGINT (Ctrl-C), SIGTERM (scancel, a time limit) or SIGHUP, write a summary of the
    /// trials completed so far (its `trial_range` says which; `merge --allow-partial` accepts it)
    /// instead of nothing. The exit status is 128 + the signal either way (130, 143, 129).
    #[arg(long)]
    pub partial_on_interrupt: bool,
}

#[derive(Debug, Args)]
pub struct MergeArgs {
    /// Summaries of shards of one experiment, in any order.
    #[arg(required = true, value_name = "SUMMARY.json")]
    pub inputs: Vec<PathBuf>,
    /// Write the merged summary here (atomically) instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Merge even if some trials are covered by no summary; the result lists them under
    /// `missing_ranges`.
    #[arg(long)]
    pub allow_partial: bool,
}

#[derive(Debug, Args)]
pub struct CheckArgs {
    /// The summary to check.
    #[arg(value_name = "SUMMARY.json")]
    pub summary: PathBuf,
    /// The golden summary to check it against.
    #[arg(long, value_name = "GOLDEN.json")]
    pub against: PathBuf,
    /// Critical |z| of rate tests and of quantiles' rank allowance.
    #[arg(long, default_value_t = 4.0, allow_hyphen_values = true, value_parser = parse_in(Range::Positive))]
    pub z: f64,
    /// Standard errors allowed between means.
    #[arg(long, default_value_t = 4.0, allow_hyphen_values = true, value_parser = parse_in(Range::Positive))]
    pub sigmas: f64,
    /// Extra relative slack of quantiles, beyond twice the sketch accuracy and the rank allowance.
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_in(Range::NonNegative))]
    pub quantile_rtol: f64,
    /// Compare statistically even when the engine and experiment are the same.
    #[arg(long)]
    pub statistical: bool,
    /// List every statistic, not only those that moved.
    #[arg(long)]
    pub all: bool,
}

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
    /// Draw one statistic of the summary's map (`[map]`) as a heatmap over its two axes: a
    /// dotted path into the map's grids, e.g. convergence_rate, trials, outcomes.converged,
    /// converged_at_mean, final_offset.x_mm.rms, sensing.bound.gamma_deg.mean,
    /// sensing.above_tolerance_share.any.
    #[arg(long, value_name = "STATISTIC", conflicts_with = "sweep")]
    pub map: Option<String>,
}

#[derive(Debug, Args)]
pub struct ReproduceArgs {
    /// Folder for REPRODUCTION.md and its figures/ (created if missing).
    #[arg(long, value_name = "DIR", default_value = "docs")]
    pub out: PathBuf,
    /// Worker threads [default: all cores]; the report is the same at any count.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub threads: Option<u32>,
}

/// `losloc design --criterion`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CriterionArg {
    /// Mean trace of the bound covariance, each axis scaled by its tolerance (minimized).
    A,
    /// Mean worst axis of the scaled bound covariance (minimized).
    E,
    /// Mean log-determinant of the scaled bound covariance (minimized).
    D,
    /// Share of poses whose bound is within the tolerance on every axis (maximized).
    Reach,
}

impl CriterionArg {
    pub fn criterion(self) -> losloc::design::Criterion {
        use losloc::design::Criterion;
        match self {
            CriterionArg::A => Criterion::A,
            CriterionArg::E => Criterion::E,
            CriterionArg::D => Criterion::D,
            CriterionArg::Reach => Criterion::Reach,
        }
    }
}

#[derive(Debug, Args)]
pub struct DesignArgs {
    /// Experiment file (TOML), with a sensor model on [default: the embedded default experiment,
    /// whose readings are exact and so has no bound to design for].
    pub experiment: Option<PathBuf>,
    /// Number of target points [default: the experiment's].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(losloc::sensing::MIN_RAYS as i64..=losloc::sensing::MAX_RAYS as i64))]
    pub rays: Option<u32>,
    /// The criterion of the bound to optimize.
    #[arg(long, value_enum, default_value_t = CriterionArg::A)]
    pub criterion: CriterionArg,
    /// Desired poses drawn from the experiment's box (a cases experiment uses its listed poses).
    #[arg(long, value_name = "M", default_value_t = losloc::design::DEFAULT_POSES as u32,
          value_parser = clap::value_parser!(u32).range(1..=losloc::design::MAX_POSES as i64))]
    pub poses: u32,
    /// Seed of the pose draws and of the search's random starts [default: the experiment's].
    #[arg(long)]
    pub seed: Option<u64>,
    /// Starts of the search (the experiment's layout, a ring, then random layouts).
    #[arg(long, default_value_t = losloc::design::DEFAULT_STARTS as u32,
          value_parser = clap::value_parser!(u32).range(1..=losloc::design::MAX_STARTS as i64))]
    pub starts: u32,
    /// Nelder-Mead iterations per start.
    #[arg(long, value_name = "N", default_value_t = losloc::design::DEFAULT_MAX_ITERATIONS,
          value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub max_iterations: u64,
    /// The layout to compare against and start from instead of the experiment's targets_mm:
    /// square:H, ring:N:R or list:x1,z1;x2,z2;... (mm).
    #[arg(long, value_name = "PATTERN", allow_hyphen_values = true, value_parser = parse_targets)]
    pub targets: Option<TargetsArg>,
    /// Worker threads [default: all cores]; the design is the same at any count.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=MAX_THREADS as i64))]
    pub threads: Option<u32>,
    /// Also draw the layout on the PSD and its bound map beside the experiment's (SVG).
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Write the design (JSON) here (atomically) instead of stdout.
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum StartModeArg {
    /// The platform starts exactly at IK(start).
    Exact,
    /// The platform starts at (1 + eta) IK(start): it reached the start from home with the same error.
    FromHome,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum EstimatorArg {
    /// The paper's: two cosine-law systems on four rays, Eq. 9 on three hits.
    Paper,
    /// The paper's ray lengths, then Eq. 9 by least squares over every hit.
    PaperLsq,
    /// Maximum likelihood over every ray, weighted by the sensor model.
    Ml,
}

impl EstimatorArg {
    pub fn method(self) -> Method {
        match self {
            EstimatorArg::Paper => Method::Paper,
            EstimatorArg::PaperLsq => Method::PaperLsq,
            EstimatorArg::Ml => Method::Ml,
        }
    }
}

/// `--targets PATTERN`: the pattern as given (for messages) and its points (boxed: `Targets`
/// holds room for every ray inline).
#[derive(Clone, Debug, PartialEq)]
pub struct TargetsArg {
    pub pattern: String,
    pub targets: Box<Targets>,
}

#[derive(Debug, Args)]
pub struct TrialArgs {
    /// Start pose x,y,z,gamma,beta,alpha (mm, deg) [default: home, 0,300,0,0,0,0].
    #[arg(long, value_name = "X,Y,Z,GAMMA,BETA,ALPHA", allow_hyphen_values = true, value_parser = parse_pose)]
    pub start: Option<[f64; 6]>,
    /// Desired pose x,y,z,gamma,beta,alpha (mm, deg).
    #[arg(long, value_name = "X,Y,Z,GAMMA,BETA,ALPHA", allow_hyphen_values = true, value_parser = parse_pose,
          required_unless_present_any = ["from_experiment", "index"])]
    pub desired: Option<[f64; 6]>,
    /// Replay trial --index of this experiment exactly (its poses, noise stream and settings).
    #[arg(long, value_name = "FILE", requires = "index", conflicts_with_all = ["mechanism", "start", "desired", "eta", "sigma_um", "seed", "start_mode", "tolerance_mm", "tolerance_deg", "max_iterations", "estimator", "psd_noise_um", "psd_resolution_um", "pointing_noise_urad", "readings_per_ray", "targets"])]
    pub from_experiment: Option<PathBuf>,
    /// Trial index to replay with --from-experiment (which it needs).
    // Not `requires = "from_experiment"`: clap would then also ask for --desired; the command
    // says what --index needs.
    #[arg(long, allow_hyphen_values = true, value_parser = parse_index)]
    pub index: Option<u64>,
    /// The mechanism, in its default geometry (docs/mechanisms.md): the paper's 3xPPRS or the 6-UPS
    /// hexapod. A mechanism of other dimensions (your own hexapod's joints): describe it in an
    /// experiment's [mechanism] table and replay a trial of it with --from-experiment, which
    /// takes the experiment's mechanism (so the two flags exclude each other).
    #[arg(long, value_name = "KIND", default_value = MECHANISM_KINDS[0],
          value_parser = clap::builder::PossibleValuesParser::new(MECHANISM_KINDS))]
    pub mechanism: String,
    /// Systematic actuator error per mm of move (> -1, <= 1).
    #[arg(long, default_value_t = trial::DEFAULT_ETA, allow_hyphen_values = true, value_parser = parse_option(TrialOption::Eta))]
    pub eta: f64,
    /// Standard deviation of the joint noise per move, in micrometres (0 disables noise).
    #[arg(long, default_value_t = trial::DEFAULT_SIGMA_UM, allow_hyphen_values = true, value_parser = parse_option(TrialOption::SigmaUm))]
    pub sigma_um: f64,
    /// Seed of the noise stream (the stream of trial 0 of an experiment with this seed).
    #[arg(long, default_value_t = trial::DEFAULT_SEED)]
    pub seed: u64,
    /// Largest number of measurements.
    #[arg(long, default_value_t = trial::DEFAULT_MAX_ITERATIONS, allow_hyphen_values = true, value_parser = parse_count(TrialOption::MaxIterations))]
    pub max_iterations: u32,
    /// Run exactly N measurements, without stopping at convergence.
    #[arg(long, value_name = "N", conflicts_with = "max_iterations", allow_hyphen_values = true, value_parser = parse_count(TrialOption::Iterations))]
    pub iterations: Option<u32>,
    /// Where the platform starts.
    #[arg(long, value_enum, default_value_t = StartModeArg::Exact)]
    pub start_mode: StartModeArg,
    /// Translation tolerance (mm, > 0).
    #[arg(long, default_value_t = trial::DEFAULT_TOLERANCE_MM, allow_hyphen_values = true, value_parser = parse_option(TrialOption::ToleranceMm))]
    pub tolerance_mm: f64,
    /// Rotation tolerance (deg, > 0).
    #[arg(long, default_value_t = trial::DEFAULT_TOLERANCE_DEG, allow_hyphen_values = true, value_parser = parse_option(TrialOption::ToleranceDeg))]
    pub tolerance_deg: f64,
    /// The pose estimator.
    #[arg(long, value_enum, default_value_t = EstimatorArg::Paper)]
    pub estimator: EstimatorArg,
    /// The LOS targets on the PSD: square:H (corners at +-H mm), ring:N:R (N points on a circle
    /// of R mm) or list:x1,z1;x2,z2;... (mm), 4 to 64 points [default: the paper's square:4].
    #[arg(long, value_name = "PATTERN", allow_hyphen_values = true, value_parser = parse_targets)]
    pub targets: Option<TargetsArg>,
    /// Standard deviation of the PSD reading noise per coordinate, in micrometres (0: exact).
    #[arg(long, value_name = "UM", default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_option(TrialOption::PsdNoiseUm))]
    pub psd_noise_um: f64,
    /// Quantization step of each PSD coordinate, in micrometres (0: none).
    #[arg(long, value_name = "UM", default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_option(TrialOption::PsdResolutionUm))]
    pub psd_resolution_um: f64,
    /// Standard deviation of the galvanometer pointing error per ray and axis, in microradians.
    #[arg(long, value_name = "URAD", default_value_t = 0.0, allow_hyphen_values = true, value_parser = parse_option(TrialOption::PointingNoiseUrad))]
    pub pointing_noise_urad: f64,
    /// Readings averaged per ray.
    #[arg(long, value_name = "M", default_value_t = 1, allow_hyphen_values = true, value_parser = parse_count(TrialOption::ReadingsPerRay))]
    pub readings_per_ray: u32,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Also write the output to this file (atomically).
    #[arg(short, long, value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Also draw the offsets per iteration (log scale, with the tolerance) to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
}

/// `v` for a message: plain, or in exponent form when very large or very small (`1e300`, not
/// three hundred digits).
pub fn fmt_num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-6..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// `--log-every SECONDS`: whole seconds, 1 to 86,400.
fn parse_log_every(s: &str) -> Result<u64, String> {
    let range = "whole seconds from 1 to 86400 (a day)";
    match s.trim().parse::<u64>() {
        Ok(v) if (1..=86_400).contains(&v) => Ok(v),
        Ok(v) => Err(format!("{v} is out of range: {range}")),
        Err(_) => Err(format!("'{s}' is not {range}")),
    }
}

/// `--index I`: a trial index, 0 or more (its upper end is the experiment's, checked with it).
fn parse_index(s: &str) -> Result<u64, String> {
    match s.trim().parse::<i128>() {
        Ok(v) if v < 0 => Err(format!("{v} is out of range: trial indices start at 0")),
        Ok(v) => u64::try_from(v).map_err(|_| format!("{v} is out of range: at most {}", u64::MAX)),
        Err(_) => Err(format!(
            "'{s}' is not a trial index (a whole number from 0)"
        )),
    }
}

fn parse_f64(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("'{s}' is not finite"))
    }
}

/// Six comma-separated finite numbers.
pub fn parse_pose(s: &str) -> Result<[f64; 6], String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 6 {
        return Err(format!(
            "expected 6 comma-separated numbers x,y,z,gamma,beta,alpha, got {}",
            parts.len()
        ));
    }
    let mut p = [0.0; 6];
    for (v, part) in p.iter_mut().zip(parts) {
        *v = parse_f64(part)?;
    }
    Ok(p)
}

/// A target pattern (the syntax of `Targets::parse`); its points are checked against the PSD
/// later, with the rest of the sensing set-up.
fn parse_targets(s: &str) -> Result<TargetsArg, String> {
    let targets = Targets::parse(s).map_err(|e| {
        let why = e.to_string();
        let prefix = format!("targets '{s}': ");
        why.strip_prefix(&prefix).unwrap_or(&why).to_string()
    })?;
    Ok(TargetsArg {
        pattern: s.to_string(),
        targets: Box::new(targets),
    })
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    s.parse::<Shard>().map_err(|e| match e {
        losloc::experiment::shard::ShardError::BadSpec { reason, .. } => reason,
        other => other.to_string(),
    })
}

/// A number in `range` (the library's rules: [`Range`]), refused as `VALUE must be RULE`.
fn parse_in(range: Range) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    move |s| {
        let v = parse_f64(s)?;
        if range.admits(v) {
            Ok(v)
        } else {
            Err(format!("{} must be {}", fmt_num(v), range.rule()))
        }
    }
}

/// A flag of `losloc trial` for a numeric option, checked by the option's range in the library's
/// one table of them ([`TrialOption::range`], which `TrialOptions::validate` checks too).
fn parse_option(
    option: TrialOption,
) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync + 'static {
    parse_in(option.range())
}

/// A count flag of `losloc trial` (a whole number), checked as [`parse_option`] checks.
fn parse_count(
    option: TrialOption,
) -> impl Fn(&str) -> Result<u32, String> + Clone + Send + Sync + 'static {
    move |s| {
        let v: i128 = s
            .trim()
            .parse()
            .map_err(|_| format!("'{s}' is not a whole number"))?;
        let range = option.range();
        match u32::try_from(v) {
            Ok(n) if range.admits(n.into()) => Ok(n),
            _ => Err(format!("{v} must be {}", range.rule())),
        }
    }
}
