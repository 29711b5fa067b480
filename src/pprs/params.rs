//! The 3xPPRS's `[mechanism]` keys (`link_mm`, `platform_radius_mm`, `base_radius_mm`,
//! `source_distance_mm`, `joint_limit_mm`), as the experiment file gives them; the experiment's
//! checks (`crate::experiment`) validate them, [`PprsParams::mechanism`] builds the mechanism.

use serde::{Deserialize, Serialize};

use super::{Geometry, Pprs};

/// The 3xPPRS's `[mechanism]`: dimensions (mm) and joint stroke.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PprsParams {
    /// Link length L (mm).
    pub link_mm: f64,
    /// Platform radius Rp (mm).
    pub platform_radius_mm: f64,
    /// Base radius Rb (mm).
    pub base_radius_mm: f64,
    /// Distance of the LOS source from the PSD at home (mm).
    pub source_distance_mm: f64,
    /// Every joint is limited to `[-limit, limit]` (mm).
    pub joint_limit_mm: f64,
}

impl Default for PprsParams {
    fn default() -> Self {
        let g = Geometry::PAPER;
        PprsParams {
            link_mm: g.link_mm,
            platform_radius_mm: g.platform_radius_mm,
            base_radius_mm: g.base_radius_mm,
            source_distance_mm: g.source_distance_mm,
            joint_limit_mm: 30.0,
        }
    }
}

impl PprsParams {
    /// The mechanism of these parameters (any dimensions; the experiment's checks decide which
    /// make sense).
    pub fn mechanism(&self) -> Pprs {
        let geometry = Geometry {
            link_mm: self.link_mm,
            platform_radius_mm: self.platform_radius_mm,
            base_radius_mm: self.base_radius_mm,
            source_distance_mm: self.source_distance_mm,
        };
        Pprs::new(geometry, self.joint_limit_mm)
    }
}
