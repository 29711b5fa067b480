//! losloc: line-of-sight localization of a 3xPPRS parallel kinematic mechanism.
pub mod stats;
