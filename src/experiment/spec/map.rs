//! `[map]`: bin the trials over two axes of the desired pose (see [`crate::summary::map`]).
//!
//! The bins divide the experiment's desired-pose box evenly: for random poses, home +-
//! `desired_half_width_mm` on x, y, z and +- `desired_half_width_deg` on the angles; for listed
//! cases, the smallest box around the cases' desired poses. An axis whose range is a single value
//! (a half-width of 0, or cases that all share the value) spans that value +- 0.5 (mm or deg), so
//! its trials fall into its middle bin. Each point of a `[sweep]` carries its own map (the same
//! axes and bins; a point that changes the desired box, which no sweep axis does today, would bin
//! over its own box).

use serde::{Deserialize, Serialize};

use super::{ExperimentSpec, PoseSource, SpecError};
use crate::summary::map::{MapGeometry, PoseAxis, MAX_BINS};

/// `[map]`: the two axes of the desired pose to map over, and the bins along each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapSpec {
    /// Two distinct axes of `x, y, z, gamma, beta, alpha`: the grids' rows, then columns.
    pub axes: Vec<PoseAxis>,
    /// Bins along each axis (`1..=512` each).
    pub bins: Vec<u64>,
}

/// Half of the range an axis with a single value spans (mm or deg).
const DEGENERATE_HALF_RANGE: f64 = 0.5;

fn names(axes: &[PoseAxis]) -> String {
    let n: Vec<String> = axes.iter().map(|a| format!("{:?}", a.name())).collect();
    format!("[{}]", n.join(", "))
}

/// Checks `[map]`'s rules, naming `origin`.
pub(super) fn validate(m: &MapSpec, origin: &str) -> Result<(), SpecError> {
    let invalid = |path: &str, value: String, reason: String| SpecError::Invalid {
        origin: origin.to_string(),
        path: path.to_string(),
        value,
        reason,
    };
    if m.axes.len() != 2 {
        return Err(invalid(
            "map.axes",
            names(&m.axes),
            "must list two axes of the desired pose (x, y, z, gamma, beta, alpha), e.g. \
             [\"x\", \"z\"]"
                .into(),
        ));
    }
    if m.axes[0] == m.axes[1] {
        return Err(invalid(
            "map.axes",
            names(&m.axes),
            "must be two different axes".into(),
        ));
    }
    if m.bins.len() != 2 {
        let v: Vec<String> = m.bins.iter().map(u64::to_string).collect();
        return Err(invalid(
            "map.bins",
            format!("[{}]", v.join(", ")),
            "must give the bins along each of the two axes, e.g. [24, 24]".into(),
        ));
    }
    for (k, b) in m.bins.iter().enumerate() {
        if !(1..=u64::from(MAX_BINS)).contains(b) {
            return Err(invalid(
                &format!("map.bins[{k}]"),
                b.to_string(),
                format!("must be in 1..={MAX_BINS}"),
            ));
        }
    }
    Ok(())
}

/// `[lo, hi]` of the values, widened to `v +- 0.5` when they are one value.
fn span(values: impl Iterator<Item = f64>) -> [f64; 2] {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    });
    if lo < hi {
        [lo, hi]
    } else {
        [lo - DEGENERATE_HALF_RANGE, lo + DEGENERATE_HALF_RANGE]
    }
}

impl ExperimentSpec {
    /// The geometry of the experiment's `[map]` (see the [module documentation](self)); `None`
    /// without one (or for a spec that breaks its rules, which validation rules out).
    pub fn map_geometry(&self) -> Option<MapGeometry> {
        let m = self.map.as_ref()?;
        let axes: [PoseAxis; 2] = m.axes.as_slice().try_into().ok()?;
        let bins: [u64; 2] = m.bins.as_slice().try_into().ok()?;
        let bins = bins.map(|b| u32::try_from(b).unwrap_or(0));
        let home = self.home_pose().0;
        let range = axes.map(|a| match &self.poses {
            PoseSource::Random(r) => {
                let hw = if a.index() < 3 {
                    r.desired_half_width_mm
                } else {
                    r.desired_half_width_deg
                };
                let c = home[a.index()];
                span([c - hw, c + hw].into_iter())
            }
            PoseSource::Cases(c) => span(c.cases.iter().map(|case| case.desired[a.index()])),
        });
        let g = MapGeometry { axes, bins, range };
        g.is_valid().then_some(g)
    }
}
