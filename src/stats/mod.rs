//! Exact, mergeable statistics whose summaries are byte-identical however the
//! work is split.
//!
//! A Monte Carlo run may be spread over any number of threads or shards, and
//! partial results may be merged in any order. Ordinary floating-point sums
//! depend on that order (`(a + b) + c != a + (b + c)`), so their JSON output
//! would change with the thread count. Every accumulator here is instead
//! **exact**:
//!
//! * [`ExactSum`] holds the exact sum of `f64` values as a wide fixed-point
//!   integer (units of `2^-1074`), so merging is exactly commutative and
//!   associative, and its rounding to `f64` is a function of the exact value.
//! * [`LogSketch`] and [`Histogram`] hold integer counts per bucket.
//! * [`Moments`] combines a count, exact sums of values and of squares,
//!   min/max in IEEE total order and a sketch.
//!
//! Consequently the summary of trials `0..N` equals the merge of the
//! summaries (mergeable states) of `0..k` and `k..N`, bit for bit, and a
//! state serialized to JSON and read back merges exactly like the original.
//! Derived numbers are deterministic functions of the exact state: the mean
//! is the exact sum divided by the count, correctly rounded; the standard
//! deviation uses the exact numerator `n Σx² - (Σx)²`; bucket indices use a
//! bucket mapping built from IEEE basic operations.
//!
//! Quantiles come from [`LogSketch`], a DDSketch-style log-bucketed sketch:
//! a reported quantile is within relative error
//! [`SKETCH_RELATIVE_ACCURACY`] (0.5%) of the exact order statistic of rank
//! `floor(q (n - 1))`; magnitudes below [`SKETCH_ZERO_THRESHOLD`] are
//! reported as 0. [`Moments::quantile`] additionally clamps to `[min, max]`.
//!
//! None of the serialized forms contains NaN or infinities as JSON numbers.
//!
//! ```
//! use losloc::stats::Moments;
//!
//! let data: Vec<f64> = (0..1000).map(|i| (i as f64 * 0.37).sin()).collect();
//! let mut whole = Moments::new();
//! data.iter().for_each(|&x| whole.add(x));
//!
//! // Two shards, merged in either order, give byte-identical JSON.
//! let (mut a, mut b) = (Moments::new(), Moments::new());
//! data[..300].iter().for_each(|&x| a.add(x));
//! data[300..].iter().for_each(|&x| b.add(x));
//! b.merge(&a);
//! let json = serde_json::to_string(&whole.summary()).unwrap();
//! assert_eq!(serde_json::to_string(&b.summary()).unwrap(), json);
//!
//! // The mergeable state survives a JSON round trip exactly.
//! let state: Moments = serde_json::from_str(&serde_json::to_string(&b).unwrap()).unwrap();
//! assert_eq!(state, whole);
//! ```

mod bignum;
mod count_map;
pub mod exact_sum;
mod histogram;
mod moments;
pub mod sketch;
mod store;

pub use exact_sum::{ExactSum, ParseExactSumError};
pub use histogram::Histogram;
pub use moments::{Moments, ScalarSummary};
pub use sketch::{Keyed, LogSketch, SKETCH_GAMMA, SKETCH_RELATIVE_ACCURACY, SKETCH_ZERO_THRESHOLD};
