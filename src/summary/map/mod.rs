//! Maps: a batch's trials binned over two axes of the desired pose (`[map] axes`, `bins`), each
//! bin with its own exact, mergeable statistics, so that a map shows *where* in the workspace the
//! loop converges, how fast, how close, and where the Cramér-Rao bound exceeds the tolerance.
//!
//! A [`MapState`] holds the map's [`MapGeometry`] (the two axes, the bins per axis and the range
//! each axis spans) and, per bin that saw a trial, a [`BinStats`]: counts, a count map and exact
//! sums only ([`crate::stats::ExactSum`]), so merging states in any order or grouping gives the
//! same bits, as for the [`crate::summary::Accumulator`]. A trial falls into the bin of its desired
//! pose: along each axis, bin `k` of `n` holds the values `lo + k (hi - lo) / n <= v < lo + (k + 1)
//! (hi - lo) / n`, the upper edge `hi` in the last bin (a value outside `[lo, hi]`, which the
//! experiments' poses never are, goes to the nearest end bin). The derived statistics, one grid
//! per statistic (row `i`: bin `i` of the first axis, column `j`: bin `j` of the second), are
//! [`MapSummary`] ([`grids`]).
//!
//! Memory: each bin that a worker's trials reach holds about 10 KB of exact sums; a state of
//! `n0 x n1` bins also keeps one pointer per bin.

pub mod grids;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::localization::{Outcome, OutcomeKind, TrialResult};
use crate::stats::{ExactSum, Histogram};

pub use grids::{MapSummary, MeanRms};

/// Number of outcome kinds ([`OutcomeKind::ALL`]).
const OUTCOMES: usize = OutcomeKind::ALL.len();

/// Largest number of bins along one axis of a map.
pub const MAX_BINS: u32 = 512;

/// An axis of the desired pose that a map bins over.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PoseAxis {
    /// x (mm).
    X,
    /// y (mm).
    Y,
    /// z (mm).
    Z,
    /// gamma, rotation about x (deg).
    Gamma,
    /// beta, rotation about y (deg).
    Beta,
    /// alpha, rotation about z (deg).
    Alpha,
}

impl PoseAxis {
    /// Every axis, in the order of a pose vector.
    pub const ALL: [PoseAxis; 6] = [
        PoseAxis::X,
        PoseAxis::Y,
        PoseAxis::Z,
        PoseAxis::Gamma,
        PoseAxis::Beta,
        PoseAxis::Alpha,
    ];

    /// Its index in a pose vector `[x, y, z, gamma, beta, alpha]`.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Its name in experiment files (`"x"`, `"gamma"`).
    pub fn name(self) -> &'static str {
        ["x", "y", "z", "gamma", "beta", "alpha"][self.index()]
    }

    /// Its unit: `"mm"` for x, y, z, `"deg"` for the angles.
    pub fn unit(self) -> &'static str {
        if self.index() < 3 {
            "mm"
        } else {
            "deg"
        }
    }

    /// Its name with its unit, as the summary's offsets name it (`"x_mm"`, `"gamma_deg"`).
    pub fn key(self) -> &'static str {
        crate::summary::AXES[self.index()]
    }
}

/// Where a map's bins lie: two distinct axes of the desired pose, the bins along each, and the
/// range `[lo, hi]` (`lo < hi`, finite) each axis's bins divide evenly.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapGeometry {
    /// The two axes: the first indexes the grids' rows, the second their columns.
    pub axes: [PoseAxis; 2],
    /// Bins along each axis (`1..=MAX_BINS`).
    pub bins: [u32; 2],
    /// `[lo, hi]` per axis, in the axis's unit.
    pub range: [[f64; 2]; 2],
}

impl MapGeometry {
    /// Whether the geometry is usable: distinct axes, `1..=MAX_BINS` bins, finite `lo < hi`.
    pub fn is_valid(&self) -> bool {
        self.axes[0] != self.axes[1]
            && self.bins.iter().all(|b| (1..=MAX_BINS).contains(b))
            && self
                .range
                .iter()
                .all(|[lo, hi]| lo.is_finite() && hi.is_finite() && lo < hi)
    }

    /// Number of bins.
    pub fn len(&self) -> usize {
        self.bins[0] as usize * self.bins[1] as usize
    }

    /// Whether there are no bins (never, for a valid geometry).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bin of `v` along axis `a` (see the [module documentation](self)).
    fn bin_along(&self, a: usize, v: f64) -> usize {
        let [lo, hi] = self.range[a];
        let n = self.bins[a];
        let t = (v - lo) / (hi - lo) * f64::from(n);
        // `as` saturates (and maps NaN to 0): values outside the range go to an end bin.
        (t.floor().max(0.0) as u64).min(u64::from(n - 1)) as usize
    }

    /// The flat index (`i * bins[1] + j`) of the bin of a desired pose `[x, y, z, gamma, beta,
    /// alpha]`.
    pub fn bin_of(&self, desired: &[f64; 6]) -> usize {
        let i = self.bin_along(0, desired[self.axes[0].index()]);
        let j = self.bin_along(1, desired[self.axes[1].index()]);
        i * self.bins[1] as usize + j
    }

    /// The `bins + 1` edges of axis `a`: `lo + k (hi - lo) / n`, the last exactly `hi`.
    pub fn edges(&self, a: usize) -> Vec<f64> {
        let [lo, hi] = self.range[a];
        let n = self.bins[a];
        (0..=n)
            .map(|k| {
                if k == n {
                    hi
                } else {
                    lo + (hi - lo) * f64::from(k) / f64::from(n)
                }
            })
            .collect()
    }
}

/// Exact count, sum and sum of squares of finite values (non-finite ones only counted): the mean
/// and the root mean square, mergeable. The square is split error-free into two doubles (fused
/// multiply-add), so the sum of squares is exact unless a square underflows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeanSquare {
    /// Finite values added.
    pub count: u64,
    /// Their exact sum.
    pub sum: ExactSum,
    /// The exact sum of their squares.
    pub sum_sq: ExactSum,
    /// Non-finite values seen (left out of the sums).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub non_finite: u64,
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

impl MeanSquare {
    /// Adds one value.
    pub fn add(&mut self, x: f64) {
        if !x.is_finite() {
            self.non_finite += 1;
            return;
        }
        self.count += 1;
        self.sum.add(x);
        let square = x * x;
        self.sum_sq.add(square);
        if square.is_finite() {
            self.sum_sq.add(x.mul_add(x, -square));
        }
    }

    /// Adds everything of `o`.
    pub fn merge(&mut self, o: &MeanSquare) {
        self.count += o.count;
        self.sum.merge(&o.sum);
        self.sum_sq.merge(&o.sum_sq);
        self.non_finite += o.non_finite;
    }

    /// The exact mean, correctly rounded; `None` when empty.
    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum.to_f64_div(self.count))
    }

    /// The root mean square: the square root of the correctly rounded mean square; `None` when
    /// empty or not finite.
    pub fn rms(&self) -> Option<f64> {
        let r = (self.count > 0).then(|| self.sum_sq.to_f64_div(self.count).sqrt())?;
        r.is_finite().then_some(r)
    }
}

/// The names of an offset block's series: the six axes ([`crate::summary::AXES`]), then the
/// translation and rotation norms.
pub const OFFSET_SERIES: [&str; 8] = [
    "x_mm",
    "y_mm",
    "z_mm",
    "gamma_deg",
    "beta_deg",
    "alpha_deg",
    "translation_norm_mm",
    "rotation_norm_deg",
];

/// Mean and mean square of an offset-like 6-vector, per axis and as translation and rotation
/// norms (the series of the summary's offset blocks, [`crate::summary::OffsetStats`]).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OffsetMeans {
    /// Per axis, in the order of [`crate::summary::AXES`].
    pub axes: [MeanSquare; 6],
    /// `sqrt(x^2 + y^2 + z^2)` (mm).
    pub translation_norm_mm: MeanSquare,
    /// `sqrt(gamma^2 + beta^2 + alpha^2)` (deg).
    pub rotation_norm_deg: MeanSquare,
}

impl OffsetMeans {
    /// Adds one 6-vector.
    pub fn add(&mut self, v: &[f64; 6]) {
        for (m, x) in self.axes.iter_mut().zip(v) {
            m.add(*x);
        }
        self.translation_norm_mm
            .add((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
        self.rotation_norm_deg
            .add((v[3] * v[3] + v[4] * v[4] + v[5] * v[5]).sqrt());
    }

    /// Adds everything of `o`.
    pub fn merge(&mut self, o: &OffsetMeans) {
        for (a, b) in self.axes.iter_mut().zip(&o.axes) {
            a.merge(b);
        }
        self.translation_norm_mm.merge(&o.translation_norm_mm);
        self.rotation_norm_deg.merge(&o.rotation_norm_deg);
    }

    /// Series `k` of [`OFFSET_SERIES`]: an axis (0-5), the translation norm (6), the rotation
    /// norm (7, and beyond).
    pub fn series(&self, k: usize) -> &MeanSquare {
        match k {
            0..=5 => &self.axes[k],
            6 => &self.translation_norm_mm,
            _ => &self.rotation_norm_deg,
        }
    }
}

/// A bin's sensing statistics (with a sensor model on): the Cramér-Rao bound at the desired pose
/// and how often it exceeds the tolerance.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinSensing {
    /// Trials with a bound.
    pub trials: u64,
    /// Per axis: the bound's standard deviation at the desired pose (mm, deg).
    pub bound: [MeanSquare; 6],
    /// Per axis: trials whose bound exceeds the axis's tolerance.
    pub above_tolerance: [u64; 6],
    /// Trials whose bound exceeds the tolerance on some axis.
    pub above_tolerance_any: u64,
}

impl BinSensing {
    fn add(&mut self, bound: Option<&[f64; 6]>, above: &[bool; 6]) {
        self.trials += 1;
        if let Some(b) = bound {
            for (m, x) in self.bound.iter_mut().zip(b) {
                m.add(*x);
            }
        }
        for (c, a) in self.above_tolerance.iter_mut().zip(above) {
            *c += u64::from(*a);
        }
        self.above_tolerance_any += u64::from(above.iter().any(|a| *a));
    }

    fn merge(&mut self, o: &BinSensing) {
        self.trials += o.trials;
        for (a, b) in self.bound.iter_mut().zip(&o.bound) {
            a.merge(b);
        }
        for (a, b) in self.above_tolerance.iter_mut().zip(&o.above_tolerance) {
            *a += b;
        }
        self.above_tolerance_any += o.above_tolerance_any;
    }
}

/// The exact statistics of one bin's trials.
///
/// An offset block is one [`OffsetMeans`] field: to add one, add the field, its line in
/// [`BinStats::record`] and in [`BinStats::merge`], and its grids' field in [`MapSummary`] (one
/// line in [`MapSummary::of`]); the plot's statistics follow from the grids.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinStats {
    /// Trials recorded.
    pub trials: u64,
    /// Count per outcome, in the order of [`OutcomeKind::ALL`], written by name (non-zero only).
    #[serde(with = "outcome_counts")]
    pub outcomes: [u64; OUTCOMES],
    /// Measurement at which converged trials converged.
    pub converged_at: Histogram,
    /// Offset at the last measurement of converged trials (the residual, as the summary's
    /// `final_offset`).
    pub final_offset: OffsetMeans,
    /// Where the platform really ends, the true pose minus the desired, of converged trials (the
    /// summary's `true_offset.converged`; the final offset's equal on a machine built as modelled).
    pub true_offset: OffsetMeans,
    /// Trials that ended with an estimate (converged, at the iteration limit, or with an
    /// unreachable correction) whose true pose is within the tolerance (the summary's
    /// `true_offset.within_tolerance.ended_with_estimate`).
    pub truly_within_tolerance: u64,
    /// Sensing statistics (only with a sensor model on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensing: Option<BinSensing>,
}

impl BinStats {
    /// Records a finished trial (what the summary's accumulator counts of it).
    pub fn record(&mut self, r: &TrialResult) {
        self.trials += 1;
        self.outcomes[r.outcome.kind() as usize] += 1;
        if let Outcome::Converged { at } = r.outcome {
            self.converged_at.add(u32::try_from(at).unwrap_or(u32::MAX));
            if let Some(o) = &r.final_offset {
                self.final_offset.add(o);
            }
            if let Some(t) = &r.final_true_offset {
                self.true_offset.add(t);
            }
        }
        let ended = matches!(
            r.outcome,
            Outcome::Converged { .. }
                | Outcome::IterationLimit
                | Outcome::CorrectionUnreachable { .. }
        );
        if ended && r.final_true_offset.is_some() {
            self.truly_within_tolerance += u64::from(r.true_within_tolerance == Some(true));
        }
        if let Some(above) = &r.bound_above_tolerance {
            self.sensing
                .get_or_insert_with(Default::default)
                .add(r.desired_crlb_std.as_ref(), above);
        }
    }

    /// Adds everything of `o`.
    pub fn merge(&mut self, o: &BinStats) {
        self.trials += o.trials;
        for (a, b) in self.outcomes.iter_mut().zip(&o.outcomes) {
            *a += b;
        }
        self.converged_at.merge(&o.converged_at);
        self.final_offset.merge(&o.final_offset);
        self.true_offset.merge(&o.true_offset);
        self.truly_within_tolerance += o.truly_within_tolerance;
        if let Some(s) = &o.sensing {
            self.sensing.get_or_insert_with(Default::default).merge(s);
        }
    }

    /// Trials that ended with outcome `kind`.
    pub fn outcome_count(&self, kind: OutcomeKind) -> u64 {
        self.outcomes[kind as usize]
    }
}

/// The outcome counts as a map from [`OutcomeKind::name`] to a non-zero count; an unknown name
/// is an error.
mod outcome_counts {
    use std::collections::BTreeMap;

    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use super::OUTCOMES;
    use crate::localization::OutcomeKind;

    pub fn serialize<S: Serializer>(counts: &[u64; OUTCOMES], s: S) -> Result<S::Ok, S::Error> {
        let map: BTreeMap<&str, u64> = OutcomeKind::ALL
            .iter()
            .map(|k| (k.name(), counts[*k as usize]))
            .filter(|(_, c)| *c > 0)
            .collect();
        map.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<[u64; OUTCOMES], D::Error> {
        let map = BTreeMap::<String, u64>::deserialize(d)?;
        let mut counts = [0; OUTCOMES];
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

/// Why two map states do not merge.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("the maps differ in their axes, bins or ranges ({a:?} against {b:?})")]
pub struct MapMismatch {
    /// One geometry.
    pub a: MapGeometry,
    /// The other.
    pub b: MapGeometry,
}

/// The exact, mergeable state of a map: its geometry and the statistics of every bin a trial
/// reached (serialized sparse, as `bins: [{"bin": [i, j], "stats": {...}}, ...]` in index order).
#[derive(Clone, Debug, PartialEq)]
pub struct MapState {
    geometry: MapGeometry,
    /// One slot per bin, flat index `i * bins[1] + j`; `None` until a trial reaches it.
    cells: Vec<Option<Box<BinStats>>>,
}

impl MapState {
    /// An empty map of `geometry` (which must be valid: [`MapGeometry::is_valid`]).
    pub fn new(geometry: MapGeometry) -> MapState {
        MapState {
            geometry,
            cells: vec![None; geometry.len()],
        }
    }

    /// Its geometry.
    pub fn geometry(&self) -> &MapGeometry {
        &self.geometry
    }

    /// Records a finished trial whose desired pose is `desired` (allocates only the first time
    /// this state sees the bin, or a new convergence measurement in it).
    pub fn record(&mut self, desired: &[f64; 6], r: &TrialResult) {
        let k = self.geometry.bin_of(desired);
        if let Some(cell) = self.cells.get_mut(k) {
            cell.get_or_insert_with(Default::default).record(r);
        }
    }

    /// Adds another state of the same geometry (exact: order and grouping do not matter).
    ///
    /// # Errors
    /// When the geometries differ (nothing is merged then).
    pub fn merge(&mut self, o: &MapState) -> Result<(), MapMismatch> {
        if self.geometry != o.geometry {
            return Err(MapMismatch {
                a: self.geometry,
                b: o.geometry,
            });
        }
        for (a, b) in self.cells.iter_mut().zip(&o.cells) {
            if let Some(b) = b {
                a.get_or_insert_with(Default::default).merge(b);
            }
        }
        Ok(())
    }

    /// The statistics of bin `(i, j)`; `None` when no trial reached it (or it is outside).
    pub fn bin(&self, i: usize, j: usize) -> Option<&BinStats> {
        let [_, n1] = self.geometry.bins;
        if j >= n1 as usize {
            return None;
        }
        self.cells.get(i * n1 as usize + j)?.as_deref()
    }

    /// Every bin a trial reached, with its `(i, j)`, in index order.
    pub fn bins(&self) -> impl Iterator<Item = ([usize; 2], &BinStats)> + '_ {
        let n1 = self.geometry.bins[1] as usize;
        self.cells
            .iter()
            .enumerate()
            .filter_map(move |(k, c)| c.as_deref().map(|c| ([k / n1, k % n1], c)))
    }

    /// Trials recorded, over every bin.
    pub fn trials(&self) -> u64 {
        self.bins().map(|(_, b)| b.trials).sum()
    }
}

/// The serialized form of a [`MapState`].
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MapStateRepr<B> {
    geometry: MapGeometry,
    bins: Vec<SparseBin<B>>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SparseBin<B> {
    bin: [u32; 2],
    stats: B,
}

impl Serialize for MapState {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        MapStateRepr {
            geometry: self.geometry,
            bins: self
                .bins()
                .map(|([i, j], stats)| SparseBin {
                    bin: [i as u32, j as u32],
                    stats,
                })
                .collect(),
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for MapState {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        let repr = MapStateRepr::<BinStats>::deserialize(d)?;
        let g = repr.geometry;
        if !g.is_valid() {
            return Err(D::Error::custom(format!(
                "invalid map geometry {g:?}: two distinct axes, 1..={MAX_BINS} bins each, \
                 finite ranges lo < hi"
            )));
        }
        let mut state = MapState::new(g);
        let mut last = None;
        for SparseBin { bin: [i, j], stats } in repr.bins {
            if i >= g.bins[0] || j >= g.bins[1] {
                return Err(D::Error::custom(format!(
                    "map bin [{i}, {j}] is outside its {} x {} bins",
                    g.bins[0], g.bins[1]
                )));
            }
            let k = i as usize * g.bins[1] as usize + j as usize;
            if last.is_some_and(|l| l >= k) || stats.trials == 0 {
                return Err(D::Error::custom(format!(
                    "map bin [{i}, {j}]: bins must be listed once each, in index order, and \
                     hold trials"
                )));
            }
            last = Some(k);
            state.cells[k] = Some(Box::new(stats));
        }
        Ok(state)
    }
}

#[cfg(test)]
mod tests;
