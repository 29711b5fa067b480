//! The batch engine: the typed, validated experiment file ([`spec`], with its `[sweep]` part in
//! [`spec::sweep`]), pose sampling ([`sampling`]) and the per-trial random streams ([`streams`]) (re-exported
//! from [`crate::draws`]), the
//! runner that turns a spec into trials and a summary ([`runner`]), its typed per-trial rows
//! ([`rows`]), shards ([`shard`]) and the
//! sweep runner ([`sweep`]).
//!
//! An experiment file is TOML, checked once into an [`ExperimentSpec`]: unknown keys are errors,
//! every value is range-checked, and the resolved spec (all defaults filled in) is what the
//! summaries echo.

pub mod app;
pub mod calibration;
pub mod rows;
pub mod runner;
pub mod shard;
pub mod spec;
mod study;
pub mod sweep;

pub use crate::draws::{sampling, streams};
pub use spec::{ExperimentSpec, PoseSource, SpecError};
