//! Experiments: the typed, validated experiment file ([`spec`]), pose sampling ([`sampling`]) and
//! the runner that turns a spec into trials ([`runner`]).
//!
//! An experiment file is TOML, checked once into an [`ExperimentSpec`]: unknown keys are errors,
//! every value is range-checked, and the resolved spec (all defaults filled in) is what the
//! summaries echo.

pub mod runner;
pub mod sampling;
pub mod spec;
pub mod sweep;

pub use spec::{ExperimentSpec, PoseSource, SpecError};
