//! Aggregated statistics of a batch of trials and the JSON summary built from them.
//!
//! An [`Accumulator`] holds only exact, mergeable state (integer counts, exact sums, min/max,
//! sketches with integer bucket counts: see [`crate::stats`]), so merging accumulators in any order
//! or grouping gives the same bits. The [`Summary`] is derived from an accumulator alone, which is
//! why a summary is identical at any thread count and why shard summaries merge exactly: each
//! carries its accumulator under `state`. Non-deterministic figures live under `timing` only.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::localization::{IterationRecord, Observer, Outcome, OutcomeKind, TrialResult};
use crate::stats::{Histogram, Keyed, LogSketch, Moments, ScalarSummary, SKETCH_RELATIVE_ACCURACY};

pub mod calibration;
pub mod detail;
pub mod map;
pub mod sensing;

pub use detail::{Counted, Detail, DetailCounts};
pub use sensing::{EstimatorSummary, SensingStats, SensingSummary};

/// Version of the summary's JSON layout and of the meaning of its mergeable state. 2: quantile
/// sketches index buckets by the cubically interpolated mapping (`stats::sketch`), so bucket
/// indices of version 1 summaries mean other buckets and the two never merge. 3: the state
/// counts outcomes and failure details by name (`outcomes` and `details` are maps, no positional
/// slots and no `extra_details`), a joint's detail under the mechanism's own joint name
/// (`joint_limit_l1` for the hexapod's first leg, not the 3xPPRS's `joint_limit_s1`), and the
/// echoed `[mechanism]` always names its `kind`. 4: the state keeps where the platform really
/// ends (`true_offset`, `true_offset_ended`, the counts within tolerance), which a summary of
/// schema 3 cannot supply.
pub const SCHEMA_VERSION: u32 = 4;

/// Names of the six offset axes, in the order of a pose vector.
pub const AXES: [&str; 6] = ["x_mm", "y_mm", "z_mm", "gamma_deg", "beta_deg", "alpha_deg"];

/// Statistics of an offset-like 6-vector: per axis, and as translation and rotation norms.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OffsetStats {
    /// Per axis, in the order of [`AXES`].
    pub axes: [Moments; 6],
    /// `sqrt(x^2 + y^2 + z^2)` (mm).
    pub translation_norm_mm: Moments,
    /// `sqrt(gamma^2 + beta^2 + alpha^2)` (deg).
    pub rotation_norm_deg: Moments,
}

impl OffsetStats {
    /// Adds one 6-vector.
    pub fn add(&mut self, v: &[f64; 6]) {
        self.add_keyed(&v.map(Keyed::new));
    }

    /// Adds one 6-vector whose sketch buckets were found before (e.g. by the observer that
    /// sketched the same offsets per iteration); the same as [`OffsetStats::add`] of the values.
    pub fn add_keyed(&mut self, v: &[Keyed; 6]) {
        for (m, x) in self.axes.iter_mut().zip(v) {
            m.add_keyed(*x);
        }
        let v = v.map(Keyed::value);
        self.translation_norm_mm
            .add((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        self.rotation_norm_deg
            .add((v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt());
    }
    /// Adds one 6-vector whose sketch buckets and norms were found before (to add the same
    /// vector to several blocks); the same as [`OffsetStats::add`] of its values.
    pub fn add_offset(&mut self, v: &KeyedOffset) {
        for (m, x) in self.axes.iter_mut().zip(&v.axes) {
            m.add_keyed(*x);
        }
        self.translation_norm_mm.add_keyed(v.translation_norm_mm);
        self.rotation_norm_deg.add_keyed(v.rotation_norm_deg);
    }

    /// Merges another accumulator into this one.
    pub fn merge(&mut self, o: &OffsetStats) {
        for (m, x) in self.axes.iter_mut().zip(&o.axes) {
            m.merge(x);
        }
        self.translation_norm_mm.merge(&o.translation_norm_mm);
        self.rotation_norm_deg.merge(&o.rotation_norm_deg);
    }
    /// The derived statistics.
    pub fn summary(&self) -> OffsetSummary {
        OffsetSummary {
            x_mm: self.axes[0].summary(),
            y_mm: self.axes[1].summary(),
            z_mm: self.axes[2].summary(),
            gamma_deg: self.axes[3].summary(),
            beta_deg: self.axes[4].summary(),
            alpha_deg: self.axes[5].summary(),
            translation_norm_mm: self.translation_norm_mm.summary(),
            rotation_norm_deg: self.rotation_norm_deg.summary(),
        }
    }
}

/// A 6-vector with the sketch buckets of its values and of its norms, found once.
#[derive(Clone, Copy, Debug)]
pub struct KeyedOffset {
    axes: [Keyed; 6],
    translation_norm_mm: Keyed,
    rotation_norm_deg: Keyed,
}

impl KeyedOffset {
    /// The buckets of `v` and of its translation and rotation norms.
    pub fn new(v: &[f64; 6]) -> KeyedOffset {
        KeyedOffset {
            axes: v.map(Keyed::new),
            translation_norm_mm: Keyed::new((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()),
            rotation_norm_deg: Keyed::new((v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt()),
        }
    }
}

/// Derived statistics of an offset-like 6-vector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OffsetSummary {
    /// x (mm).
    pub x_mm: ScalarSummary,
    /// y (mm).
    pub y_mm: ScalarSummary,
    /// z (mm).
    pub z_mm: ScalarSummary,
    /// gamma, rotation about x (deg).
    pub gamma_deg: ScalarSummary,
    /// beta, rotation about y (deg).
    pub beta_deg: ScalarSummary,
    /// alpha, rotation about z (deg).
    pub alpha_deg: ScalarSummary,
    /// Translation norm (mm).
    pub translation_norm_mm: ScalarSummary,
    /// Rotation norm (deg): the norm of the three angle offsets.
    pub rotation_norm_deg: ScalarSummary,
}

/// The exact, mergeable state of a batch.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Accumulator {
    /// Trials recorded.
    pub trials: u64,
    /// Count per outcome, in the order of [`OutcomeKind::ALL`] (see [`Accumulator::outcome_count`]),
    /// written by name.
    #[serde(with = "named_outcomes")]
    pub outcomes: [u64; 8],
    /// Count per failure detail, by name (non-zero only).
    pub details: DetailCounts,
    /// Measurement at which converged trials converged.
    pub converged_at: Histogram,
    /// Measurements made per trial (all trials).
    pub measurements: Histogram,
    /// Offset at the last measurement of converged trials (the residual).
    pub final_offset: OffsetStats,
    /// Offset at the first measurement (after the long-range move), all trials that made one.
    pub first_offset: OffsetStats,
    /// Estimated minus true pose at the last measurement of every trial that made one.
    pub estimation_error: OffsetStats,
    /// True minus desired pose at the last measurement of converged trials.
    #[serde(default)]
    pub true_offset: OffsetStats,
    /// True minus desired pose at the last measurement of every trial that ended with an
    /// estimate (converged, at the limit of measurements, or with an unreachable correction).
    #[serde(default)]
    pub true_offset_ended: OffsetStats,
    /// Converged trials whose true offset is within the tolerance.
    #[serde(default)]
    pub true_within_tolerance_converged: u64,
    /// Trials that ended with an estimate whose true offset is within the tolerance.
    #[serde(default)]
    pub true_within_tolerance_ended: u64,
    /// Trials whose start pose needs joints beyond their stroke.
    pub start_beyond_joint_limits: u64,
    /// Trials whose start pose lies beyond a singularity from home.
    pub start_beyond_singularity: u64,
    /// Rejected draws of start poses.
    pub start_rejections: u64,
    /// Rejected draws of desired poses.
    pub desired_rejections: u64,
    /// Per measurement k (index k - 1), per axis: the absolute offset of every trial that made
    /// measurement k.
    #[serde(default)]
    pub per_iteration: Vec<[LogSketch; 6]>,
    /// Sensing statistics (only with a sensor model on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensing: Option<Box<SensingStats>>,
    /// The calibration study's statistics (only with `[calibration]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<Box<calibration::CalibrationStats>>,
}

/// The state's outcome counts as a map from [`OutcomeKind::name`] to the count (every kind, in
/// name order); a kind missing from the map counts 0, an unknown name is an error.
mod named_outcomes {
    use std::collections::BTreeMap;

    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use crate::localization::OutcomeKind;

    pub fn serialize<S: Serializer>(counts: &[u64; 8], s: S) -> Result<S::Ok, S::Error> {
        let map: BTreeMap<&str, u64> = OutcomeKind::ALL
            .iter()
            .map(|k| (k.name(), counts[*k as usize]))
            .collect();
        map.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[u64; 8], D::Error> {
        let map = BTreeMap::<String, u64>::deserialize(d)?;
        let mut counts = [0; 8];
        for (name, c) in map {
            let kind = OutcomeKind::ALL
                .into_iter()
                .find(|k| k.name() == name)
                .ok_or_else(|| serde::de::Error::custom(format!("unknown outcome `{name}`")))?;
            counts[kind as usize] = c;
        }
        Ok(counts)
    }
}

impl Accumulator {
    /// Trials that ended with outcome `kind`.
    pub fn outcome_count(&self, kind: OutcomeKind) -> u64 {
        self.outcomes[kind as usize]
    }

    /// Trials that failed with the detail named `name` (`joint_limit_l3`, `fk_singular`).
    pub fn detail_count(&self, name: &str) -> u64 {
        self.details.get(name)
    }

    /// Records a finished trial.
    pub fn record(&mut self, r: &TrialResult) {
        self.record_known(r, &KnownOffsets::default());
    }

    /// [`Accumulator::record`], reusing the sketch buckets of offsets seen before.
    fn record_known(&mut self, r: &TrialResult, known: &KnownOffsets) {
        self.trials += 1;
        self.outcomes[r.outcome.kind() as usize] += 1;
        if let Some(d) = Detail::of(&r.outcome) {
            self.details.count(d);
        }
        if r.bound_above_tolerance.is_some() {
            self.sensing.get_or_insert_with(Default::default).trial(r);
        }
        self.measurements.add(r.iterations as u32);
        if let Outcome::Converged { at } = r.outcome {
            self.converged_at.add(at as u32);
            if let Some(o) = &r.final_offset {
                self.final_offset.add_keyed(&keyed(o, known.last.as_ref()));
            }
        }
        if let Some(o) = &r.first_offset {
            self.first_offset.add_keyed(&keyed(o, known.first.as_ref()));
        }
        if let Some(e) = &r.final_estimation_error {
            self.estimation_error.add(e);
        }
        let ended = matches!(
            r.outcome,
            Outcome::Converged { .. }
                | Outcome::IterationLimit
                | Outcome::CorrectionUnreachable { .. }
        );
        if let (true, Some(t)) = (ended, &r.final_true_offset) {
            let within = u64::from(r.true_within_tolerance == Some(true));
            // The sketch buckets found once for both blocks (the same values, the same buckets).
            let keyed = KeyedOffset::new(t);
            self.true_offset_ended.add_offset(&keyed);
            self.true_within_tolerance_ended += within;
            if matches!(r.outcome, Outcome::Converged { .. }) {
                self.true_offset.add_offset(&keyed);
                self.true_within_tolerance_converged += within;
            }
        }
        self.start_beyond_joint_limits += u64::from(r.start_flags.beyond_joint_limits);
        self.start_beyond_singularity += u64::from(r.start_flags.beyond_singularity);
    }

    /// The accumulator's observer of a trial: each measurement's absolute offsets per iteration,
    /// a study's comparisons and bounds, and the finished trial ([`Accumulator::record`]) all
    /// reach the accumulator through it.
    pub fn observer(&mut self) -> IterationObserver<'_> {
        IterationObserver {
            acc: self,
            known: KnownOffsets::default(),
        }
    }

    /// Merges another accumulator into this one (exact: order and grouping do not matter).
    pub fn merge(&mut self, o: &Accumulator) {
        self.trials += o.trials;
        for (a, b) in self.outcomes.iter_mut().zip(&o.outcomes) {
            *a += b;
        }
        self.details.merge(&o.details);
        self.converged_at.merge(&o.converged_at);
        self.measurements.merge(&o.measurements);
        self.final_offset.merge(&o.final_offset);
        self.first_offset.merge(&o.first_offset);
        self.estimation_error.merge(&o.estimation_error);
        self.true_offset.merge(&o.true_offset);
        self.true_offset_ended.merge(&o.true_offset_ended);
        self.true_within_tolerance_converged += o.true_within_tolerance_converged;
        self.true_within_tolerance_ended += o.true_within_tolerance_ended;
        self.start_beyond_joint_limits += o.start_beyond_joint_limits;
        self.start_beyond_singularity += o.start_beyond_singularity;
        self.start_rejections += o.start_rejections;
        self.desired_rejections += o.desired_rejections;
        if let Some(os) = &o.sensing {
            self.sensing.get_or_insert_with(Default::default).merge(os);
        }
        if let Some(oc) = &o.calibration {
            self.calibration
                .get_or_insert_with(Default::default)
                .merge(oc);
        }
        if self.per_iteration.len() < o.per_iteration.len() {
            self.per_iteration
                .resize_with(o.per_iteration.len(), Default::default);
        }
        for (a, b) in self.per_iteration.iter_mut().zip(&o.per_iteration) {
            for (x, y) in a.iter_mut().zip(b) {
                x.merge(y);
            }
        }
    }
}

/// The offsets of a trial's first and latest measurement with their sketch buckets, as the
/// observer found them: the trial's first and final offset are the same values, so recording the
/// trial reuses the buckets instead of finding them again.
#[derive(Clone, Copy, Default)]
struct KnownOffsets {
    first: Option<[Keyed; 6]>,
    last: Option<[Keyed; 6]>,
}

/// `v` with the sketch buckets of its values: those of `known` where it holds the same value (the
/// same bits, hence the same bucket), found afresh otherwise.
fn keyed(v: &[f64; 6], known: Option<&[Keyed; 6]>) -> [Keyed; 6] {
    std::array::from_fn(|i| match known {
        Some(k) if k[i].value().to_bits() == v[i].to_bits() => k[i],
        _ => Keyed::new(v[i]),
    })
}

/// Records the absolute offsets of every measurement, per iteration (allocates only the first time
/// a worker's accumulator sees iteration k).
pub struct IterationObserver<'a> {
    acc: &'a mut Accumulator,
    known: KnownOffsets,
}

impl Observer for IterationObserver<'_> {
    fn iteration(&mut self, r: &IterationRecord) {
        let k = r.iteration.max(1);
        let per = &mut self.acc.per_iteration;
        if per.len() < k {
            per.resize_with(k, Default::default);
        }
        let offset = r.offset.map(Keyed::new);
        for (sketch, v) in per[k - 1].iter_mut().zip(&offset) {
            sketch.add_keyed(v.abs());
        }
        self.known.first.get_or_insert(offset);
        self.known.last = Some(offset);
    }
    fn comparison(&mut self, c: &crate::localization::Comparison, crlb_std: Option<&[f64; 6]>) {
        self.acc
            .sensing
            .get_or_insert_with(Default::default)
            .measurement(c, crlb_std);
    }
    fn finished(&mut self, result: &TrialResult) {
        self.acc.record_known(result, &self.known);
    }
}

/// Absolute offset of one axis at one iteration: median and 5-95% band (sketch quantiles).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AbsOffsetBand {
    /// 5th percentile.
    pub p05: Option<f64>,
    /// Median.
    pub p50: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
}

/// Offsets at one measurement index across trials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationProfile {
    /// 1-based measurement index.
    pub iteration: usize,
    /// Trials that made this measurement.
    pub count: u64,
    /// Per axis (keys of [`AXES`]): absolute offset band.
    pub abs_offset: BTreeMap<String, AbsOffsetBand>,
}

fn profile(per: &[[LogSketch; 6]]) -> Vec<IterationProfile> {
    per.iter()
        .enumerate()
        .map(|(k, axes)| IterationProfile {
            iteration: k + 1,
            count: axes[0].count(),
            abs_offset: AXES
                .iter()
                .zip(axes)
                .map(|(name, s)| {
                    let band = AbsOffsetBand {
                        p05: s.quantile(0.05),
                        p50: s.quantile(0.5),
                        p95: s.quantile(0.95),
                    };
                    ((*name).to_string(), band)
                })
                .collect(),
        })
        .collect()
}

/// The engine that wrote a summary.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Engine {
    /// "losloc".
    pub name: String,
    /// The crate version.
    pub version: String,
}

impl Engine {
    /// This engine.
    pub fn current() -> Engine {
        Engine {
            name: env!("CARGO_PKG_NAME").into(),
            version: env!("CARGO_PKG_VERSION").into(),
        }
    }
}

/// A half-open range of trial indices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct TrialRange {
    /// First index.
    pub start: u64,
    /// One past the last index.
    pub end: u64,
}

impl TrialRange {
    /// Number of trials.
    pub fn len(&self) -> u64 {
        self.end - self.start
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// Convergence-iteration statistics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IterationsSummary {
    /// Measurement at convergence -> number of trials that converged there.
    pub histogram: BTreeMap<u32, u64>,
    /// Converged trials.
    pub converged: u64,
    /// Share of all trials that converged.
    pub convergence_rate: Option<f64>,
    /// Mean measurement index at convergence.
    pub mean: Option<f64>,
    /// Median.
    pub p50: Option<u32>,
    /// 90th percentile.
    pub p90: Option<u32>,
    /// 95th percentile.
    pub p95: Option<u32>,
    /// 99th percentile.
    pub p99: Option<u32>,
    /// Largest.
    pub max: Option<u32>,
}

/// Where the platform really ends: the true offset (true minus desired pose) at each trial's
/// last measurement, beside `final_offset`'s estimate of it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueOffsetSummary {
    /// Converged trials (as `final_offset`).
    pub converged: OffsetSummary,
    /// Every trial that ended with an estimate (converged, at the limit of measurements, or with
    /// an unreachable correction).
    pub ended_with_estimate: OffsetSummary,
    /// How many of them are truly within the tolerance.
    pub within_tolerance: TrueWithinTolerance,
}

/// Trials whose true offset is within the tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrueWithinTolerance {
    /// Converged trials truly within it.
    pub converged: u64,
    /// Trials that ended with an estimate truly within it.
    pub ended_with_estimate: u64,
    /// `ended_with_estimate` over all trials (null without trials).
    pub share_of_trials: Option<f64>,
}

/// Start-pose flags.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct StartFlagCounts {
    /// Trials whose start pose needs joints beyond their stroke.
    pub beyond_joint_limits: u64,
    /// Trials whose start pose lies beyond a singularity from home.
    pub beyond_singularity: u64,
}

/// Rejection-sampling counts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SamplerSummary {
    /// Rejected start-pose draws.
    pub start_rejections: u64,
    /// Rejected desired-pose draws.
    pub desired_rejections: u64,
    /// Accepted draws over all draws (null for explicit cases).
    pub acceptance_rate: Option<f64>,
}

/// Wall-clock facts of a run: the only non-deterministic part of a summary.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Wall time of the batch (s).
    pub wall_s: f64,
    /// Trials per second.
    pub trials_per_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// Host name, if known.
    pub host: Option<String>,
    /// Other per-run facts (shard source, ...).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub facts: BTreeMap<String, String>,
}

/// A batch summary, as written to JSON.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary<E> {
    /// Version of this layout.
    pub schema_version: u32,
    /// The engine.
    pub engine: Engine,
    /// The fully resolved experiment.
    pub experiment: E,
    /// FNV-1a 64 of the experiment's canonical JSON and the engine version, hex.
    pub experiment_hash: String,
    /// The trials this summary covers.
    pub trial_range: TrialRange,
    /// Ranges of the experiment's trials that are missing (partial summaries only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_ranges: Vec<TrialRange>,
    /// Number of trials.
    pub trials: u64,
    /// Outcome name -> count (sums to `trials`).
    pub outcomes: BTreeMap<String, u64>,
    /// Failure detail -> count (non-zero only).
    pub outcome_details: BTreeMap<String, u64>,
    /// Convergence iterations.
    pub iterations: IterationsSummary,
    /// Residual offset (estimated minus desired) at convergence, converged trials.
    pub final_offset: OffsetSummary,
    /// Offset after the first (long-range) move.
    pub first_offset: OffsetSummary,
    /// Estimated minus true pose at each trial's last measurement.
    pub estimation_error: OffsetSummary,
    /// Where the platform really ends (true minus desired pose).
    pub true_offset: TrueOffsetSummary,
    /// Per measurement index: how many trials made it and their absolute offsets (median, 5-95%).
    pub per_iteration: Vec<IterationProfile>,
    /// Start-pose flags.
    pub start_flags: StartFlagCounts,
    /// Rejection sampling.
    pub sampler: SamplerSummary,
    /// Relative accuracy of every quantile of a continuous statistic (sketch).
    pub quantile_relative_accuracy: f64,
    /// Sensing statistics (only with a sensor model on): the Cramér-Rao bound at the desired pose
    /// against the tolerance, and what the experiment's study asked for (`[sensing] compare`,
    /// `bound`): the compared estimators on the same readings, the bound per measurement.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensing: Option<SensingSummary>,
    /// Maps of the trials over two axes of the desired pose (only when the experiment asks for
    /// one, `[map]`): per bin, the trials, outcomes, convergence, residuals and bound, each map
    /// with its own exact mergeable state ([`map::MapSummary`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub maps: Vec<map::MapSummary>,
    /// The calibration study (only with `[calibration]`): per group how often the readings
    /// identify it and its identification error, and the loop believing each trial's
    /// calibration beside the loop believing the model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<calibration::CalibrationSummary>,
    /// The exact mergeable state everything above is derived from.
    pub state: Accumulator,
    /// Non-deterministic facts of the run.
    pub timing: Option<Timing>,
}

/// Outcome name -> count, every kind.
fn outcomes_of(acc: &Accumulator) -> BTreeMap<String, u64> {
    OutcomeKind::ALL
        .iter()
        .map(|k| (k.name().to_string(), acc.outcome_count(*k)))
        .collect()
}

/// The convergence iterations of `acc`.
fn iterations_of(acc: &Accumulator) -> IterationsSummary {
    let h = &acc.converged_at;
    let converged = h.count();
    IterationsSummary {
        histogram: h.iter().collect(),
        converged,
        convergence_rate: (acc.trials > 0).then(|| converged as f64 / acc.trials as f64),
        mean: h.mean(),
        p50: h.quantile(0.5),
        p90: h.quantile(0.9),
        p95: h.quantile(0.95),
        p99: h.quantile(0.99),
        max: h.quantile(1.0),
    }
}

/// Where the platform of `acc`'s trials really ends.
fn true_offset_of(acc: &Accumulator) -> TrueOffsetSummary {
    TrueOffsetSummary {
        converged: acc.true_offset.summary(),
        ended_with_estimate: acc.true_offset_ended.summary(),
        within_tolerance: TrueWithinTolerance {
            converged: acc.true_within_tolerance_converged,
            ended_with_estimate: acc.true_within_tolerance_ended,
            share_of_trials: (acc.trials > 0)
                .then(|| acc.true_within_tolerance_ended as f64 / acc.trials as f64),
        },
    }
}

/// FNV-1a 64-bit hash, hex.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The `experiment_hash` of a summary: [`fnv1a_hex`] of `name@version:` followed by the
/// experiment's compact JSON.
///
/// # Errors
/// When the experiment does not serialize (its `Serialize` fails).
pub fn experiment_hash<E: Serialize>(
    engine: &Engine,
    experiment: &E,
) -> Result<String, serde_json::Error> {
    let canonical = serde_json::to_string(experiment)?;
    Ok(fnv1a_hex(
        format!("{}@{}:{}", engine.name, engine.version, canonical).as_bytes(),
    ))
}

/// Pretty JSON of `value` with a trailing newline.
///
/// # Errors
/// When `value` does not serialize.
pub fn pretty_json<T: Serialize>(value: &T) -> Result<String, serde_json::Error> {
    let mut s = serde_json::to_string_pretty(value)?;
    s.push('\n');
    Ok(s)
}

impl<E: Serialize> Summary<E> {
    /// Derives a summary from an accumulator.
    ///
    /// # Errors
    /// When the experiment does not serialize (for its `experiment_hash`).
    pub fn build(
        experiment: E,
        range: TrialRange,
        acc: Accumulator,
        random_poses: bool,
    ) -> Result<Summary<E>, serde_json::Error> {
        let engine = Engine::current();
        let experiment_hash = experiment_hash(&engine, &experiment)?;
        let outcomes = outcomes_of(&acc);
        let outcome_details = acc.details.by_name();
        let iterations = iterations_of(&acc);
        let pose_draws = 2 * acc.trials + acc.start_rejections + acc.desired_rejections;
        Ok(Summary {
            schema_version: SCHEMA_VERSION,
            engine,
            experiment,
            experiment_hash,
            trial_range: range,
            missing_ranges: Vec::new(),
            trials: acc.trials,
            outcomes,
            outcome_details,
            iterations,
            final_offset: acc.final_offset.summary(),
            first_offset: acc.first_offset.summary(),
            estimation_error: acc.estimation_error.summary(),
            true_offset: true_offset_of(&acc),
            per_iteration: profile(&acc.per_iteration),
            start_flags: StartFlagCounts {
                beyond_joint_limits: acc.start_beyond_joint_limits,
                beyond_singularity: acc.start_beyond_singularity,
            },
            sampler: SamplerSummary {
                start_rejections: acc.start_rejections,
                desired_rejections: acc.desired_rejections,
                acceptance_rate: (random_poses && pose_draws > 0)
                    .then(|| (2 * acc.trials) as f64 / pose_draws as f64),
            },
            quantile_relative_accuracy: SKETCH_RELATIVE_ACCURACY,
            sensing: acc.sensing.as_ref().map(|s| s.summary()),
            calibration: acc.calibration.as_ref().map(|c| c.summary(&acc)),
            maps: Vec::new(),
            state: acc,
            timing: None,
        })
    }

    /// The summary with the grids of `map` (if any) under `maps`.
    pub fn with_map(mut self, map: Option<map::MapState>) -> Self {
        self.maps = map.map(map::MapSummary::of).into_iter().collect();
        self
    }

    /// Pretty JSON with a trailing newline.
    ///
    /// # Errors
    /// When the summary does not serialize.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        pretty_json(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::EstimationError;
    use crate::mechanism::FkError;
    use crate::sensing::PsdMiss;

    fn trial(outcome: Outcome) -> TrialResult {
        TrialResult {
            outcome,
            converged_at: None,
            iterations: 1,
            first_offset: None,
            final_offset: None,
            final_estimation_error: None,
            final_true_offset: None,
            true_within_tolerance: None,
            desired_joints_mm: [0.0; 6],
            start_joints_mm: [0.0; 6],
            start_flags: Default::default(),
            desired_crlb_std: None,
            bound_above_tolerance: None,
        }
    }

    #[test]
    fn details_are_counted_by_name() {
        let mut acc = Accumulator::default();
        let mut record = |outcome| acc.record(&trial(outcome));
        for e in [
            EstimationError::SingularEq9,
            EstimationError::NonFinite,
            EstimationError::Inconsistent { residual_mm: 1.0 },
            EstimationError::NoStart,
        ] {
            record(Outcome::EstimationFailed {
                iteration: 1,
                error: e,
            });
        }
        record(Outcome::FkFailed {
            iteration: 1,
            error: FkError::Singular { iteration: 0 },
        });
        record(Outcome::PsdMiss {
            iteration: 1,
            miss: PsdMiss::off_area(7),
        });
        assert_eq!(acc.outcome_count(OutcomeKind::EstimationFailed), 4);
        assert_eq!(acc.outcomes[5], 4);
        let names = [
            "estimation_inconsistent",
            "estimation_no_start",
            "estimation_non_finite",
            "estimation_singular_eq9",
            "fk_singular",
            "psd_miss_ray5_or_later",
        ];
        // The state writes both as maps by name, every outcome and the non-zero details.
        let json = serde_json::to_value(&acc).unwrap();
        assert_eq!(json["outcomes"]["estimation_failed"], 4);
        assert_eq!(json["outcomes"]["converged"], 0);
        let details = json["details"].as_object().unwrap();
        assert_eq!(details.keys().collect::<Vec<_>>(), names);
        let back: Accumulator = serde_json::from_value(json).unwrap();
        assert_eq!(back, acc);
        let s = Summary::build((), TrialRange { start: 0, end: 6 }, acc, true).unwrap();
        for name in names {
            assert_eq!(s.outcome_details[name], 1, "{name}");
        }
        assert_eq!(s.outcome_details.len(), 6);
        assert_eq!(s.outcomes["estimation_failed"], 4);
    }

    #[test]
    fn a_state_with_an_unknown_outcome_is_refused() {
        let mut json = serde_json::to_value(Accumulator::default()).unwrap();
        json["outcomes"]["teleported"] = 1.into();
        let e = serde_json::from_value::<Accumulator>(json).unwrap_err();
        assert!(
            e.to_string().contains("unknown outcome `teleported`"),
            "{e}"
        );
    }

    #[test]
    fn merge_equals_sequential() {
        let mut a = Accumulator::default();
        let mut b = Accumulator::default();
        let mut all = Accumulator::default();
        for k in 0..50u32 {
            let off = [
                f64::from(k) * 1e-5,
                -1e-6,
                3e-7,
                1e-4,
                -2e-5,
                f64::from(k % 7) * 1e-6,
            ];
            let r = TrialResult {
                outcome: if k % 5 == 0 {
                    Outcome::IterationLimit
                } else {
                    Outcome::Converged {
                        at: 3 + (k % 2) as usize,
                    }
                },
                converged_at: None,
                iterations: 3,
                first_offset: Some(off),
                final_offset: Some(off),
                final_estimation_error: Some(off),
                final_true_offset: Some(off),
                true_within_tolerance: Some(true),
                desired_joints_mm: [0.0; 6],
                start_joints_mm: [0.0; 6],
                start_flags: Default::default(),
                desired_crlb_std: None,
                bound_above_tolerance: None,
            };
            all.record(&r);
            if k < 20 {
                a.record(&r)
            } else {
                b.record(&r)
            }
        }
        let mut ab = a.clone();
        ab.merge(&b);
        let mut ba = b;
        ba.merge(&a);
        assert_eq!(
            serde_json::to_string(&ab).unwrap(),
            serde_json::to_string(&all).unwrap()
        );
        assert_eq!(
            serde_json::to_string(&ba).unwrap(),
            serde_json::to_string(&all).unwrap()
        );
        assert_eq!(all.outcomes[0], 40);
        assert_eq!(all.converged_at.count(), 40);
    }
}
