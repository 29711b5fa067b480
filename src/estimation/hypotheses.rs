//! The two planar-pose hypotheses of the PSD (IPPE): being written on branch `ippe`.

use crate::geometry::Isometry;
use crate::sensing::{Aim, Readings};

/// The two planar-pose hypotheses `world_from_psd` (placeholder: none yet).
pub(crate) fn planar_hypotheses(_aim: &Aim, _readings: &Readings) -> Option<[Isometry; 2]> {
    None
}
