//! The layout designer: which `N` target points on the PSD to aim the rays at, chosen to minimize
//! a criterion of the Fisher information (`crate::fisher`) over the experiment's desired poses.
//!
//! The problem (`Problem`): `M` desired poses (drawn from the experiment's desired box with the
//! sampler's admissibility, trial `i` from trial `i`'s pose stream of the design seed, or a cases
//! experiment's listed poses), the sensor model, the loop's tolerances, and the square
//! `|x_L|, |z_L| <= a` where every target may lie ([`margin`]: `a` is the PSD's half-size less the
//! largest distance a ray's hit moves from its target over the loop's first move, taken over at
//! least [`MARGIN_PAIRS`] pose pairs: the design's and further ones from the same streams). At each pose
//! the layout's bound covariance is `C = F^-1` ([`crate::fisher::crlb`]), scaled per axis by the
//! tolerance (`C_s = T^-1 C T^-1`, `T = diag(tol_mm x 3, tol_deg x 3)`). The criteria, means over
//! the poses (A-, E- and D-optimal design, Pukelsheim, *Optimal Design of Experiments*, 1993,
//! ch. 6, with the worst axis standing in for the largest eigenvalue):
//! - `a`: `tr C_s` (the sum of the squared bounds over their tolerances);
//! - `e`: `max_k C_s[k][k]` (the worst axis);
//! - `d`: `ln det C_s`;
//! - `reach`: the share of poses whose bound is within the tolerance on every axis (maximized;
//!   the search minimizes `-share` plus a tie-break below `1 / (2 M)`: the mean over poses of
//!   `g / (1 + g)` with `g` the worst axis's bound over its tolerance).
//!
//! The search (`search`): the targets are `a sin(p)` of free parameters `p` (every `p` a layout
//! within the square), minimized by argmin's Nelder-Mead from several starts: the experiment's own
//! layout (clamped into the square), a ring, and seeded random layouts; the best is polished by a
//! restart. The criterion is evaluated over the poses with rayon in the caller's pool, per pose
//! into a list reduced in pose order, so a seed gives the same layout at any thread count.

mod criterion;
mod document;
pub mod margin;
mod plot;
mod poses;
mod search;

use serde::Serialize;

pub use criterion::{Evaluation, Problem};
pub use document::{BeforeAfter, DesignDocument};
pub use margin::Margin;
pub use plot::design_svg;

use crate::experiment::ExperimentSpec;
use crate::geometry::Pose;
use crate::sensing::{Targets, MAX_RAYS, MIN_RAYS};

/// Largest `poses` (M) of a design.
pub const MAX_POSES: usize = 100_000;
/// Pairs the margin is taken over, at least: the design's poses and further pairs from the same
/// streams (so with the experiment's seed, its first trials' own pose pairs).
pub const MARGIN_PAIRS: usize = 4096;
/// Default number of desired poses.
pub const DEFAULT_POSES: usize = 128;
/// Default number of starts of the search.
pub const DEFAULT_STARTS: usize = 6;
/// Largest number of starts.
pub const MAX_STARTS: usize = 1000;
/// Default Nelder-Mead iterations per start.
pub const DEFAULT_MAX_ITERATIONS: u64 = 4000;
/// Targets are written in steps of `1 / TARGETS_PER_MM` mm (0.1 um), rounded by dividing by it so
/// that a written target is the double nearest its decimal.
pub const TARGETS_PER_MM: f64 = 10_000.0;

/// What the layout is chosen to optimize (see the module's text).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Criterion {
    /// Mean trace of the tolerance-scaled bound covariance (minimized).
    A,
    /// Mean worst tolerance-scaled axis variance (minimized).
    E,
    /// Mean log-determinant of the tolerance-scaled bound covariance (minimized).
    D,
    /// Share of poses whose bound is within the tolerance on every axis (maximized).
    Reach,
}

impl Criterion {
    /// Every criterion, in the order of its names.
    pub const ALL: [Criterion; 4] = [Criterion::A, Criterion::E, Criterion::D, Criterion::Reach];

    /// Its name: `a`, `e`, `d`, `reach`.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::A => "a",
            Criterion::E => "e",
            Criterion::D => "d",
            Criterion::Reach => "reach",
        }
    }

    /// The criterion of a name.
    pub fn parse(name: &str) -> Result<Criterion, DesignError> {
        Criterion::ALL
            .into_iter()
            .find(|c| c.name() == name)
            .ok_or_else(|| DesignError::Criterion(name.to_string()))
    }

    /// True when larger is better (`reach`).
    pub fn maximized(self) -> bool {
        self == Criterion::Reach
    }
}

/// How to design: the number of rays, the criterion, the poses, the seed and the search's effort.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DesignSettings {
    /// Number of target points `N` (`MIN_RAYS..=MAX_RAYS`).
    pub rays: usize,
    /// The criterion.
    pub criterion: Criterion,
    /// Number of desired poses `M` drawn from the box (`1..=MAX_POSES`); a cases experiment
    /// uses its listed desired poses instead.
    pub poses: usize,
    /// Seed of the pose draws and the random starts.
    pub seed: u64,
    /// Starts of the search (`1..=MAX_STARTS`).
    pub starts: usize,
    /// Nelder-Mead iterations per start (`>= 1`).
    pub max_iterations: u64,
}

impl DesignSettings {
    /// The defaults for `spec`: its number of targets, criterion `a`, [`DEFAULT_POSES`], its seed.
    pub fn for_spec(spec: &ExperimentSpec) -> DesignSettings {
        DesignSettings {
            rays: spec.sensing.targets_mm.len(),
            criterion: Criterion::A,
            poses: DEFAULT_POSES,
            seed: spec.seed,
            starts: DEFAULT_STARTS,
            max_iterations: DEFAULT_MAX_ITERATIONS,
        }
    }

    /// Checks every range.
    pub fn validate(&self) -> Result<(), DesignError> {
        if !(MIN_RAYS..=MAX_RAYS).contains(&self.rays) {
            return Err(DesignError::Rays(self.rays));
        }
        if !(1..=MAX_POSES).contains(&self.poses) {
            return Err(DesignError::Poses(self.poses));
        }
        if !(1..=MAX_STARTS).contains(&self.starts) {
            return Err(DesignError::Starts(self.starts));
        }
        if self.max_iterations == 0 {
            return Err(DesignError::MaxIterations(self.max_iterations));
        }
        Ok(())
    }
}

/// Why a layout could not be designed. Each variant names the setting or key and its value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DesignError {
    /// `rays` outside `MIN_RAYS..=MAX_RAYS`.
    #[error("rays = {0}: need {MIN_RAYS} to {MAX_RAYS} target points")]
    Rays(usize),
    /// `poses` outside `1..=MAX_POSES`.
    #[error("poses = {0}: need 1 to {MAX_POSES} desired poses")]
    Poses(usize),
    /// `starts` outside `1..=MAX_STARTS`.
    #[error("starts = {0}: need 1 to {MAX_STARTS} starts")]
    Starts(usize),
    /// `max_iterations` of 0.
    #[error("max_iterations = {0}: need at least 1")]
    MaxIterations(u64),
    /// An unknown criterion name.
    #[error("criterion = '{0}': unknown (a, e, d or reach)")]
    Criterion(String),
    /// The experiment's readings are exact: there is no bound to design for.
    #[error(
        "sensing.psd_noise_um = 0: the experiment's readings are exact (no sensor model), so \
         there is no Cramér-Rao bound to design for: set psd_noise_um, psd_resolution_um or \
         pointing_noise_urad above 0"
    )]
    ExactReadings,
    /// The margin leaves no room on the PSD.
    #[error(
        "sensing.psd_half_size_mm = {half_size_mm}: too small for any layout: over the \
         experiment's poses a ray's hit moves up to {margin_mm:.4} mm from its target, so no \
         target keeps every ray on the PSD"
    )]
    PsdTooSmall {
        /// The PSD's half-size (mm).
        half_size_mm: f64,
        /// The margin (mm).
        margin_mm: f64,
    },
    /// The experiment's box yielded no admissible pose.
    #[error("poses: desired pose {index}: {reason}")]
    Sampling {
        /// The pose index.
        index: usize,
        /// Why.
        reason: String,
    },
    /// No pose's bound exists for any start of the search (broken invariant or a degenerate set-up).
    #[error("the search failed: {0}")]
    Search(String),
    /// The worker pool could not be built.
    #[error("threads: {0}")]
    Threads(String),
}

/// Per axis, the bound's mean and worst over the poses (mm, deg).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AxisBounds {
    /// Mean over the poses of the bound's standard deviation, per axis (x, y, z, gamma, beta, alpha).
    pub mean: [f64; 6],
    /// Largest over the poses, per axis.
    pub max: [f64; 6],
}

/// A layout's figures over the problem's poses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LayoutReport {
    /// The target points (mm).
    pub targets_mm: Vec<[f64; 2]>,
    /// The criterion's value (for `reach`, the share); `None` (null) when a pose has no bound.
    pub criterion: Option<f64>,
    /// The bound per axis.
    pub bound: AxisBounds,
    /// Share of poses whose bound is within the tolerance on every axis.
    pub share_within_tolerance: f64,
    /// Poses whose bound does not exist (a ray parallel to the PSD, a singular information).
    pub poses_without_bound: usize,
}

/// One start of the search and how it ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StartReport {
    /// `own`, `ring`, `random`, or `polish`.
    pub kind: &'static str,
    /// The cost the search minimized at its end.
    pub cost: f64,
    /// Nelder-Mead iterations.
    pub iterations: u64,
    /// Why it stopped (argmin's termination reason).
    pub stopped: String,
}

/// A designed layout, against the experiment's own.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Design {
    /// The settings it was designed with.
    pub settings: DesignSettings,
    /// The margin and the square the targets lie in.
    pub margin: Margin,
    /// The designed layout's figures (its `targets_mm` ready for `[sensing]`).
    pub after: LayoutReport,
    /// The experiment's own layout's figures.
    pub before: LayoutReport,
    /// The search's starts.
    pub starts: Vec<StartReport>,
    /// The loop's tolerance per axis (mm, deg): what the bounds are scaled by.
    #[serde(skip)]
    pub tolerance: [f64; 6],
    /// The desired poses designed over.
    #[serde(skip)]
    pub poses: Vec<Pose>,
    /// Per pose, the designed layout's bound (NaN where none).
    #[serde(skip)]
    pub bound_after: Vec<[f64; 6]>,
    /// Per pose, the experiment's layout's bound (NaN where none).
    #[serde(skip)]
    pub bound_before: Vec<[f64; 6]>,
}

/// A worker pool of `threads` workers (0: all cores).
pub fn pool(threads: usize) -> Result<rayon::ThreadPool, DesignError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if threads > 0 {
        builder = builder.num_threads(threads);
    }
    builder
        .build()
        .map_err(|e| DesignError::Threads(e.to_string()))
}

/// Designs a layout for `spec` (see the module's text), with `threads` workers (0: all cores).
pub fn design(
    spec: &ExperimentSpec,
    settings: &DesignSettings,
    threads: usize,
) -> Result<Design, DesignError> {
    settings.validate()?;
    if spec.sensing.noise().is_exact() {
        return Err(DesignError::ExactReadings);
    }
    let pool = pool(threads)?;
    pool.install(|| design_in_pool(spec, settings))
}

fn design_in_pool(spec: &ExperimentSpec, settings: &DesignSettings) -> Result<Design, DesignError> {
    let pairs = poses::pairs(spec, settings.seed, settings.poses.max(MARGIN_PAIRS))?;
    let margin = margin::margin(spec, &pairs);
    if !(margin.usable_half_size_mm > 0.0) {
        return Err(DesignError::PsdTooSmall {
            half_size_mm: spec.sensing.psd_half_size_mm,
            margin_mm: margin.margin_mm,
        });
    }
    // Random poses: the first `poses` pairs; cases: every listed pair.
    let count = if spec.random_poses() {
        settings.poses
    } else {
        pairs.len()
    };
    let desired: Vec<Pose> = pairs.iter().take(count).map(|p| p.desired).collect();
    let problem = Problem::new(spec, desired, settings.criterion);
    let own = Targets::new(&spec.sensing.targets_mm).unwrap_or_default();
    let (targets, starts) = search::search(&problem, &own, margin.usable_half_size_mm, settings)?;
    let mut pasted = spec.clone();
    pasted.sensing.targets_mm = targets.as_slice().to_vec();
    pasted
        .validate()
        .map_err(|e| DesignError::Search(format!("the layout is not a valid [sensing]: {e}")))?;
    let (after, bound_after) = problem.report(&targets);
    let (before, bound_before) = problem.report(&own);
    Ok(Design {
        settings: *settings,
        margin,
        after,
        before,
        starts,
        tolerance: problem.tolerance(),
        poses: problem.poses().to_vec(),
        bound_after,
        bound_before,
    })
}

#[cfg(test)]
mod tests;
