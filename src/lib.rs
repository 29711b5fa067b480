#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
// `!(x <= limit)` is deliberate throughout: it rejects NaN, which `x > limit` would let through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Index loops over several fixed-size arrays at once read like the paper's equations.
#![allow(clippy::needless_range_loop)]

// Layers, lowest first; a module imports only its own layer or lower ones (tests/layers.rs checks):
// 1. the model, flat and named for the paper: geometry, linalg < mechanism (the seam) < pprs,
//    hexapod (one folder per mechanism), actuation, sensing < mechanisms (the shipped list), as_built
//    (the machine as built), fisher < estimation < localization;
// 2. draws (the trials' streams, pose sampling and machines), stats < summary;  3. calibration
//    (campaigns on the trials' draws, and fits from the LOS readings) < experiment (the batch
//    engine, whose calibration study calibrates every trial's machine);  4. report (what is
//    written for people);
// 5. design (the target layout designer, drawn with report's plotting).
pub mod actuation;
pub mod as_built;
pub mod calibration;
pub mod design;
pub mod draws;
pub mod estimation;
pub mod experiment;
pub mod fisher;
pub mod geometry;
pub mod hexapod;
pub mod linalg;
pub mod localization;
pub mod mechanism;
pub mod mechanisms;
pub mod pprs;
pub mod report;
pub mod sensing;
pub mod stats;
pub mod summary;

pub use geometry::Pose;
pub use localization::{Localizer, Outcome, TrialResult};
