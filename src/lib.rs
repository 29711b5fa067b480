#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// `!(x <= limit)` is deliberate throughout: it rejects NaN, which `x > limit` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over several fixed-size arrays at once read like the paper's equations.
#![allow(clippy::needless_range_loop)]

pub mod actuation;
pub mod check;
pub mod estimation;
pub mod experiment;
pub mod fisher;
pub mod geometry;
pub mod hexapod;
pub mod io;
pub mod kinematics;
pub mod linalg;
pub mod localization;
pub mod merge;
pub mod plot;
pub mod report;
pub mod reproduce;
pub mod sensing;
pub mod shard;
pub mod stats;
pub mod streams;
pub mod summary;
pub mod trial;

pub use geometry::Pose;
pub use localization::{Localizer, Outcome, TrialResult};
