//! The derived statistics of a map, one grid per statistic: `grid[i][j]` is bin `i` of the
//! first axis and bin `j` of the second. Counts are integers (0 in an empty bin); means, rates
//! and shares are `null` where the bin has nothing to average (no trial, no converged trial, no
//! bound). Every number is a function of the exact state alone ([`MapState`]), so a map is
//! byte-identical at any thread count and after a merge of shards.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::{BinStats, MapState, MeanSquare, OffsetMeans, OFFSET_SERIES};
use crate::localization::OutcomeKind;
use crate::summary::AXES;

/// A statistic per bin: `grid[i][j]`.
pub type Grid<T> = Vec<Vec<T>>;

/// Mean and root mean square of a series, per bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MeanRms {
    /// The mean (exact sum over count, correctly rounded).
    pub mean: Grid<Option<f64>>,
    /// The root mean square.
    pub rms: Grid<Option<f64>>,
}

/// The sensing grids (only with a sensor model on).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensingGrids {
    /// Per axis ([`AXES`]): the Cramér-Rao bound's standard deviation at the desired pose (mm,
    /// deg): its mean, and its root mean square (the square root of the mean bound variance).
    pub bound: BTreeMap<String, MeanRms>,
    /// Per axis, and `any`: the share of the bin's trials whose bound exceeds the tolerance.
    pub above_tolerance_share: BTreeMap<String, Grid<Option<f64>>>,
}

/// A map of a batch's trials over two axes of the desired pose, as written in the summary's
/// `maps`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MapSummary {
    /// The two axes with their units (`"x_mm"`, `"gamma_deg"`): rows, then columns.
    pub axes: [String; 2],
    /// Bins along each axis.
    pub bins: [u32; 2],
    /// The `bins + 1` bin edges of each axis, in its unit.
    pub edges: [Vec<f64>; 2],
    /// Trials per bin (they sum to the summary's `trials`).
    pub trials: Grid<u64>,
    /// Per outcome name (every outcome): trials per bin.
    pub outcomes: BTreeMap<String, Grid<u64>>,
    /// Converged trials over trials.
    pub convergence_rate: Grid<Option<f64>>,
    /// Mean measurement index at convergence.
    pub converged_at_mean: Grid<Option<f64>>,
    /// Residual offset at convergence (converged trials), per axis and norm: mean and rms.
    pub final_offset: BTreeMap<String, MeanRms>,
    /// Where the platform really ends (true pose minus desired) of converged trials, per axis
    /// and norm: mean and rms (the final offset's on a machine built as modelled).
    pub true_offset: BTreeMap<String, MeanRms>,
    /// The share of the bin's trials that ended with an estimate and are truly within the
    /// tolerance (the summary's `true_offset.within_tolerance.share_of_trials`, per bin).
    pub truly_within_tolerance_share: Grid<Option<f64>>,
    /// Sensing grids (only with a sensor model on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sensing: Option<SensingGrids>,
    /// The exact mergeable state everything above is derived from.
    pub state: MapState,
}

/// `f` of every bin, `empty` where no trial reached it.
fn grid<T: Clone>(s: &MapState, empty: T, f: impl Fn(&BinStats) -> T) -> Grid<T> {
    let [n0, n1] = s.geometry().bins.map(|n| n as usize);
    (0..n0)
        .map(|i| {
            (0..n1)
                .map(|j| s.bin(i, j).map_or_else(|| empty.clone(), &f))
                .collect()
        })
        .collect()
}

fn mean_rms(s: &MapState, series: impl Fn(&BinStats) -> Option<&MeanSquare>) -> MeanRms {
    MeanRms {
        mean: grid(s, None, |b| series(b).and_then(MeanSquare::mean)),
        rms: grid(s, None, |b| series(b).and_then(MeanSquare::rms)),
    }
}

/// Per series of an offset block (`block` of a bin): its mean and rms grids.
fn offset_grids(s: &MapState, block: fn(&BinStats) -> &OffsetMeans) -> BTreeMap<String, MeanRms> {
    OFFSET_SERIES
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let g = mean_rms(s, |b| Some(block(b).series(k)));
            ((*name).to_string(), g)
        })
        .collect()
}

fn share(count: u64, of: u64) -> Option<f64> {
    (of > 0).then(|| count as f64 / of as f64)
}

fn sensing_grids(s: &MapState) -> Option<SensingGrids> {
    s.bins().find(|(_, b)| b.sensing.is_some())?;
    let bound = AXES
        .iter()
        .enumerate()
        .map(|(a, name)| {
            let g = mean_rms(s, |b| b.sensing.as_ref().map(|x| &x.bound[a]));
            ((*name).to_string(), g)
        })
        .collect();
    let mut above: BTreeMap<String, Grid<Option<f64>>> = AXES
        .iter()
        .enumerate()
        .map(|(a, name)| {
            let g = grid(s, None, |b| {
                let x = b.sensing.as_ref()?;
                share(x.above_tolerance[a], x.trials)
            });
            ((*name).to_string(), g)
        })
        .collect();
    let any = grid(s, None, |b| {
        let x = b.sensing.as_ref()?;
        share(x.above_tolerance_any, x.trials)
    });
    above.insert("any".to_string(), any);
    Some(SensingGrids {
        bound,
        above_tolerance_share: above,
    })
}

impl MapSummary {
    /// Derives the grids of a map from its state.
    pub fn of(state: MapState) -> MapSummary {
        let g = *state.geometry();
        let s = &state;
        let outcomes = OutcomeKind::ALL
            .iter()
            .map(|k| (k.name().to_string(), grid(s, 0, |b| b.outcome_count(*k))))
            .collect();
        MapSummary {
            axes: g.axes.map(|a| a.key().to_string()),
            bins: g.bins,
            edges: [g.edges(0), g.edges(1)],
            trials: grid(s, 0, |b| b.trials),
            outcomes,
            convergence_rate: grid(s, None, |b| {
                share(b.outcome_count(OutcomeKind::Converged), b.trials)
            }),
            converged_at_mean: grid(s, None, |b| b.converged_at.mean()),
            final_offset: offset_grids(s, |b| &b.final_offset),
            true_offset: offset_grids(s, |b| &b.true_offset),
            truly_within_tolerance_share: grid(s, None, |b| {
                share(b.truly_within_tolerance, b.trials)
            }),
            sensing: sensing_grids(s),
            state,
        }
    }
}
