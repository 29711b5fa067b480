//! [`LogSketch`]: a mergeable quantile sketch with a relative-error bound
//! (DDSketch-style, without bucket collapsing).
//!
//! **Bucket mapping** (DDSketch's cubically interpolated index mapping,
//! Masson, Rim and Lee, "DDSketch", VLDB 2019, and its reference
//! implementations): write a magnitude `x >= SKETCH_ZERO_THRESHOLD` as
//! `x = 2^e (1 + s)`, `s` in `[0, 1)` (its exponent and mantissa bits), and
//! let `f(x) = e + P(s)` with the cubic `P(s) = ((A s + B) s + C) s`,
//! `A = 6/35`, `B = -3/5`, `C = 10/7`. `P(0) = 0` and `P(1) = 1`, so `f` is a
//! continuous, increasing approximation of `log2 x`. Value `x` falls into
//! bucket `k = ceil(M f(x))` of the store for its sign, `M = 0.7 / ln γ`,
//! `γ = (1 + α) / (1 - α)`, `α = SKETCH_RELATIVE_ACCURACY`.
//!
//! **Why the relative error is at most α.** The slope of `f` against
//! `log2 x` is `ln 2 (1 + s) P'(s)`, a cubic in `s` whose minimum on `[0, 1]`
//! is `(10/7) ln 2`, reached at `s = 0` and `s = 2/3` (the critical points
//! solve `27 s^2 - 24 s + 4 = 0`). A bucket spans `1/M` in `f`, hence at most
//! `(1/M) / ((10/7) ln 2) = log2 γ` in `log2 x`: its bounds satisfy
//! `hi <= γ lo`. Its representative `2 lo hi / (lo + hi)` is then within
//! relative error `(γ - 1) / (γ + 1) = α` of every value in the bucket. The
//! tests check the slope bound and every one of the ≈ 141,000 buckets.
//!
//! The index costs a few IEEE multiplications and additions on the bits of
//! `x` (no logarithm), so bucket indices are bit-identical on every
//! platform. Representatives invert `f` by Newton's method on the cubic,
//! also with basic operations only. Smaller magnitudes (and zeros) go to a
//! separate zero bucket, represented by 0. Counts are exact integers (`u64`
//! in every count a sketch reports), so merging is exact, commutative and
//! associative.
//!
//! Storage is dense per sign (a `Store`, `src/stats/store.rs`): a vector covering
//! exactly the bucket range from the smallest to the largest index seen,
//! with `u32` counts until a count needs more. Adding to a bucket inside the
//! range is an index computation and an increment, without a branch on the
//! sign (the two stores are indexed by the sign bit); only a value outside
//! the range grows the vector (amortized, so allocation is rare once the
//! range has been seen). Memory is 4 bytes per bucket of the range (8 past
//! `u32` counts): ≈ 233 buckets (0.9 KiB) per factor of 10 between the
//! smallest and largest magnitude of each sign, at most ≈ 141 000 buckets
//! (0.55 MiB) for data spanning the whole range `1e-300 ..= f64::MAX`. When
//! several sketches take the same value, its bucket is found once
//! ([`Keyed`]).
//!
//! Serialized form (bucket indices as string keys, sorted numerically):
//! `{"positive":{"-12":5,"230":1},"negative":{"0":2},"zero":3}`.

use super::count_map;
use super::store::Store;
use serde::{de, Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;

/// Relative accuracy α of [`LogSketch`] quantiles: every reported quantile is
/// within a factor `1 ± α` of an element of the requested rank.
pub const SKETCH_RELATIVE_ACCURACY: f64 = 0.005;
/// Bucket growth factor γ = (1 + α) / (1 - α).
pub const SKETCH_GAMMA: f64 = (1.0 + SKETCH_RELATIVE_ACCURACY) / (1.0 - SKETCH_RELATIVE_ACCURACY);
/// Magnitudes below this value are counted in the zero bucket.
pub const SKETCH_ZERO_THRESHOLD: f64 = 1e-300;
/// Smallest bucket index (that of [`SKETCH_ZERO_THRESHOLD`]).
pub const SKETCH_MIN_INDEX: i32 = bucket_index(SKETCH_ZERO_THRESHOLD);
/// Largest bucket index (that of `f64::MAX`).
pub const SKETCH_MAX_INDEX: i32 = bucket_index(f64::MAX);

/// Coefficients of the cubic `P(s) = ((A s + B) s + C) s` that stands in for `log2(1 + s)`.
const CUBIC_A: f64 = 6.0 / 35.0;
const CUBIC_B: f64 = -3.0 / 5.0;
const CUBIC_C: f64 = 10.0 / 7.0;
/// Minimum over `s` in `[0, 1]` of the slope `ln 2 (1 + s) P'(s)` of `f` against `log2 x`.
const MIN_SLOPE: f64 = CUBIC_C * std::f64::consts::LN_2;
/// `ln γ`, computed with [`portable_ln`].
const LN_GAMMA: f64 = portable_ln(SKETCH_GAMMA);
/// `M = 1 / (MIN_SLOPE log2 γ) = 0.7 / ln γ`: bucket `k` holds the `x` with `k - 1 < M f(x) <= k`.
const MULTIPLIER: f64 = 1.0 / (MIN_SLOPE * (LN_GAMMA / std::f64::consts::LN_2));
/// Number of terms of the atanh series in [`portable_ln`].
const LN_TERMS: u32 = 12;
/// Mask of the 52 mantissa bits of an `f64`.
const MANTISSA_MASK: u64 = (1u64 << 52) - 1;

/// Natural logarithm of a positive, finite, normal `x`, using only IEEE
/// basic operations (deterministic on every platform, error of a few ulp).
/// Used once, for the constant [`LN_GAMMA`].
///
/// Writes `x = 2^e m` with `m` in `(√½, √2]` and sums the series
/// `ln m = 2 Σ s^(2j+1) / (2j+1)` with `s = (m-1)/(m+1)`, `|s| < 0.172`.
const fn portable_ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & MANTISSA_MASK) | (1023u64 << 52));
    if m > std::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let mut j = LN_TERMS - 1;
    let mut acc = 1.0 / (2 * LN_TERMS - 1) as f64;
    while j > 0 {
        j -= 1;
        acc = acc * s2 + 1.0 / (2 * j + 1) as f64;
    }
    e as f64 * std::f64::consts::LN_2 + 2.0 * s * acc
}

/// `P(s)`, the cubic stand-in for `log2(1 + s)` on `[0, 1]`.
#[inline]
const fn cubic(s: f64) -> f64 {
    ((CUBIC_A * s + CUBIC_B) * s + CUBIC_C) * s
}

/// `f(x) = e + P(s)` for a positive, finite, normal `x = 2^e (1 + s)`.
#[inline]
const fn approx_log2(x: f64) -> f64 {
    let bits = x.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let s = f64::from_bits((bits & MANTISSA_MASK) | (1023u64 << 52)) - 1.0; // exact
    e as f64 + cubic(s)
}

/// Bucket index `ceil(M f(x))` of a magnitude `>= SKETCH_ZERO_THRESHOLD`.
#[inline]
const fn bucket_index(magnitude: f64) -> i32 {
    let r = MULTIPLIER * approx_log2(magnitude);
    let t = r as i64; // truncation toward zero
    (if (t as f64) < r { t + 1 } else { t }) as i32
}

/// The key of the zero bucket in [`Keyed`] (below every bucket index).
const ZERO_KEY: i32 = i32::MIN;

/// A value together with the sketch bucket of its magnitude, found once ([`Keyed::new`]) for
/// every sketch that takes the value or its magnitude ([`LogSketch::add_keyed`],
/// `Moments::add_keyed`): the bucket index does not depend on the sign, so `x` and `|x|` share it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Keyed {
    x: f64,
    /// `bucket_index(|x|)`, or [`ZERO_KEY`] below the zero threshold (meaningless when `x` is
    /// not finite: every add ignores such values).
    key: i32,
}

impl Keyed {
    /// `x` and the bucket of `|x|`.
    #[inline]
    pub fn new(x: f64) -> Keyed {
        let magnitude = x.abs();
        let key = if magnitude < SKETCH_ZERO_THRESHOLD {
            ZERO_KEY
        } else {
            bucket_index(magnitude)
        };
        Keyed { x, key }
    }

    /// The value.
    #[inline]
    pub fn value(self) -> f64 {
        self.x
    }

    /// `|x|` with the same bucket.
    #[inline]
    pub fn abs(self) -> Keyed {
        Keyed {
            x: self.x.abs(),
            key: self.key,
        }
    }
}

/// `2^e` for `e` in `-1022 ..= 1023` (exact).
fn pow2(e: i64) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// `f^-1(y)` as `(e, 1 + s)` with `y = e + P(s)`, `s` in `[0, 1)`: the exponent and the
/// mantissa of the magnitude whose `f` is `y`. Newton's method on the cubic (`P' >= 26/35`).
fn inverse_approx_log2(y: f64) -> (i64, f64) {
    let e = y.floor();
    let t = y - e; // exact: |y| < 2^11
    let mut s = t;
    for _ in 0..8 {
        let derivative = (3.0 * CUBIC_A * s + 2.0 * CUBIC_B) * s + CUBIC_C;
        let next = (s - (cubic(s) - t) / derivative).clamp(0.0, 1.0);
        if next == s {
            break;
        }
        s = next;
    }
    (e as i64, 1.0 + s)
}

/// Bounds `(lo, hi)` of bucket `k` as `(e_lo, m_lo, e_hi, m_hi)`, magnitude `2^e m`.
fn bucket_bounds(k: i32) -> (i64, f64, i64, f64) {
    let (e_lo, m_lo) = inverse_approx_log2(f64::from(k - 1) / MULTIPLIER);
    let (e_hi, m_hi) = inverse_approx_log2(f64::from(k) / MULTIPLIER);
    (e_lo, m_lo, e_hi, m_hi)
}

/// Representative value `2 lo hi / (lo + hi)` of bucket `k` (clamped to `f64::MAX`).
fn representative(k: i32) -> f64 {
    let (e_lo, m_lo, e_hi, m_hi) = bucket_bounds(k);
    // hi / lo without forming hi (it is 2^1024 for the last bucket): a bucket spans less than
    // an octave, so e_hi - e_lo is 0 or 1.
    let ratio = if e_hi > e_lo { 2.0 * m_hi } else { m_hi } / m_lo;
    let scaled = m_lo * (2.0 * ratio / (1.0 + ratio));
    // 2^e_lo in two exact steps, so that e_lo = 1023 cannot overflow before the clamp.
    (scaled * pow2(e_lo / 2) * pow2(e_lo - e_lo / 2)).min(f64::MAX)
}

/// Rank `floor(q (n - 1))` used for quantiles; requires `q` in `[0, 1]`, `n > 0`.
pub(super) fn quantile_rank(q: f64, n: u64) -> u64 {
    ((q * (n - 1) as f64).floor() as u64).min(n - 1)
}

/// Mergeable quantile sketch with relative accuracy [`SKETCH_RELATIVE_ACCURACY`].
/// See the [module documentation](self). Min and max are not tracked.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct LogSketch {
    /// The positive values' store (index 0) and the negative values' (index 1): indexed by the
    /// sign bit, so that adding a value does not branch on its sign.
    stores: [Store; 2],
    zero: u64,
    /// Total of all counts (derived, not serialized).
    count: u64,
}

impl LogSketch {
    /// An empty sketch.
    pub const fn new() -> Self {
        LogSketch {
            stores: [Store::new(), Store::new()],
            zero: 0,
            count: 0,
        }
    }

    /// Adds one value. Non-finite values are ignored (not counted).
    #[inline]
    pub fn add(&mut self, x: f64) {
        self.add_keyed(Keyed::new(x));
    }

    /// Adds one value whose bucket was found before ([`Keyed::new`]); the same as
    /// [`LogSketch::add`] of `value.value()`. Non-finite values are ignored (not counted).
    #[inline]
    pub fn add_keyed(&mut self, value: Keyed) {
        if !value.x.is_finite() {
            return;
        }
        if value.key == ZERO_KEY {
            self.zero = self.zero.saturating_add(1);
        } else {
            // A magnitude at or above the threshold: positive exactly when the sign bit is clear.
            let store = &mut self.stores[usize::from(value.x.is_sign_negative())];
            store.increment(value.key);
        }
        self.count = self.count.saturating_add(1);
    }

    /// Adds all counts of `other` (exact; counts saturate at `u64::MAX`).
    pub fn merge(&mut self, other: &LogSketch) {
        for (mine, theirs) in self.stores.iter_mut().zip(&other.stores) {
            mine.merge(theirs);
        }
        self.zero = self.zero.saturating_add(other.zero);
        self.count = self.count.saturating_add(other.count);
    }

    /// Number of values added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Whether no value was added.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Number of values in the zero bucket (`|x| < SKETCH_ZERO_THRESHOLD`).
    pub fn zero_count(&self) -> u64 {
        self.zero
    }

    /// Number of distinct non-empty buckets (excluding the zero bucket).
    pub fn bucket_count(&self) -> usize {
        self.stores.iter().map(|s| s.iter().count()).sum()
    }

    /// Approximate value of the element of rank `floor(q (count - 1))`
    /// (0-based, ascending), as its bucket's representative value: within
    /// relative error [`SKETCH_RELATIVE_ACCURACY`] of the exact order
    /// statistic, and exactly 0 for the zero bucket. `None` if the sketch is
    /// empty or `q` is not in `[0, 1]`.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        if self.count == 0 || !(0.0..=1.0).contains(&q) {
            return None;
        }
        let rank = quantile_rank(q, self.count);
        let mut seen = 0u64;
        let [positive, negative] = &self.stores;
        for (k, c) in negative.iter().rev() {
            seen = seen.saturating_add(c);
            if rank < seen {
                return Some(-representative(k));
            }
        }
        seen = seen.saturating_add(self.zero);
        if rank < seen {
            return Some(0.0);
        }
        for (k, c) in positive.iter() {
            seen = seen.saturating_add(c);
            if rank < seen {
                return Some(representative(k));
            }
        }
        None // unreachable: `count` is the total of the buckets
    }
}

/// Borrowed serialized form of a [`LogSketch`].
#[derive(Serialize)]
struct SketchRef<'a> {
    positive: &'a Store,
    negative: &'a Store,
    zero: u64,
}

/// Owned serialized form of a [`LogSketch`], before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SketchRepr {
    #[serde(deserialize_with = "count_map::deserialize")]
    positive: BTreeMap<i32, u64>,
    #[serde(deserialize_with = "count_map::deserialize")]
    negative: BTreeMap<i32, u64>,
    zero: u64,
}

impl Serialize for LogSketch {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        SketchRef {
            positive: &self.stores[0],
            negative: &self.stores[1],
            zero: self.zero,
        }
        .serialize(serializer)
    }
}

/// Builds a store from a validated map (keys within the index range).
fn store_from_map(map: &BTreeMap<i32, u64>) -> Store {
    let mut store = Store::new();
    if let (Some((&first, _)), Some((&last, _))) = (map.first_key_value(), map.last_key_value()) {
        store.cover_range(first, last);
        for (&k, &c) in map {
            store.add(k, c);
        }
    }
    store
}

impl<'de> Deserialize<'de> for LogSketch {
    /// Rejects unknown or missing fields, duplicate keys, zero counts,
    /// bucket indices outside `[SKETCH_MIN_INDEX, SKETCH_MAX_INDEX]` and
    /// totals that overflow `u64`.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let repr = SketchRepr::deserialize(deserializer)?;
        let valid = SKETCH_MIN_INDEX..=SKETCH_MAX_INDEX;
        let mut keys = repr.positive.keys().chain(repr.negative.keys());
        if let Some(k) = keys.find(|k| !valid.contains(k)) {
            return Err(de::Error::custom(format_args!(
                "bucket index {k} out of range"
            )));
        }
        let zero = [repr.zero];
        let values = repr.positive.values().chain(repr.negative.values());
        let count = count_map::checked_total(values.chain(&zero))?;
        Ok(LogSketch {
            stores: [
                store_from_map(&repr.positive),
                store_from_map(&repr.negative),
            ],
            zero: repr.zero,
            count,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TOLERANCE: f64 = SKETCH_RELATIVE_ACCURACY * (1.0 + 1e-9);

    fn sketch_of(values: &[f64]) -> LogSketch {
        let mut s = LogSketch::new();
        values.iter().for_each(|&v| s.add(v));
        s
    }

    /// Checks every percentile against the exact order statistic.
    fn check_quantiles(values: &[f64]) {
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let sketch = sketch_of(values);
        assert_eq!(sketch.count(), values.len() as u64);
        for i in 0..=100 {
            let q = f64::from(i) / 100.0;
            let exact = sorted[quantile_rank(q, sorted.len() as u64) as usize];
            let approx = sketch.quantile(q).unwrap();
            if exact.abs() < SKETCH_ZERO_THRESHOLD {
                assert_eq!(approx, 0.0, "q = {q}");
            } else {
                let err = (approx - exact).abs() / exact.abs();
                assert!(
                    err <= TOLERANCE,
                    "q = {q}: exact {exact}, approx {approx}, err {err}"
                );
            }
        }
    }

    #[test]
    fn portable_ln_is_accurate() {
        let mut x = 1e-300f64;
        while x < 1e300 {
            for y in [x, x * 1.0001, x * 0.9999, 1.0 + x.min(0.5)] {
                let (got, want) = (portable_ln(y), y.ln());
                assert!(
                    (got - want).abs() <= 4e-16 * want.abs().max(1.0),
                    "ln({y:e}): {got} vs {want}"
                );
            }
            x *= 1.37;
        }
        assert_eq!(portable_ln(1.0), 0.0);
        assert!((LN_GAMMA - SKETCH_GAMMA.ln()).abs() < 1e-18);
    }

    /// The slope of `f` against `log2 x`, `ln 2 (1 + s) P'(s)`, never falls below
    /// [`MIN_SLOPE`], the constant the multiplier is built on, and reaches it at `s = 0, 2/3`.
    #[test]
    fn slope_bound_holds() {
        let slope = |s: f64| {
            let derivative = (3.0 * CUBIC_A * s + 2.0 * CUBIC_B) * s + CUBIC_C;
            std::f64::consts::LN_2 * (1.0 + s) * derivative
        };
        let n = 1_000_000;
        let min = (0..=n)
            .map(|i| slope(f64::from(i) / f64::from(n)))
            .fold(f64::INFINITY, f64::min);
        assert!(min >= MIN_SLOPE * (1.0 - 1e-15), "{min} < {MIN_SLOPE}");
        assert!((slope(0.0) - MIN_SLOPE).abs() < 1e-15);
        assert!((slope(2.0 / 3.0) - MIN_SLOPE).abs() < 1e-15);
        assert!(slope(1.0) > MIN_SLOPE && slope(2.0 / 9.0) > MIN_SLOPE);
        assert_eq!(cubic(0.0), 0.0);
        assert_eq!(cubic(1.0), 1.0);
        assert!((MULTIPLIER * SKETCH_GAMMA.ln() - 0.7).abs() < 1e-15);
    }

    /// Every bucket from the smallest to the largest index spans at most a factor γ, contains
    /// the values between its bounds, and is represented within α of both bounds: the
    /// relative-accuracy guarantee, bucket by bucket.
    #[test]
    fn every_bucket_spans_at_most_gamma() {
        let magnitude = |e: i64, m: f64| m * pow2(e / 2) * pow2(e - e / 2);
        for k in SKETCH_MIN_INDEX..=SKETCH_MAX_INDEX {
            let (e_lo, m_lo, e_hi, m_hi) = bucket_bounds(k);
            assert!(e_hi - e_lo <= 1, "bucket {k}");
            let ratio = if e_hi > e_lo { 2.0 * m_hi } else { m_hi } / m_lo;
            assert!(
                ratio > 1.0 && ratio <= SKETCH_GAMMA * (1.0 + 1e-12),
                "bucket {k}: {ratio}"
            );
            let lo = magnitude(e_lo, m_lo);
            let rep = representative(k);
            assert!((rep - lo) / lo <= TOLERANCE, "bucket {k}");
            // Values strictly inside the bucket map to it.
            let inside = lo * ratio.sqrt();
            if inside.is_finite() {
                assert_eq!(bucket_index(inside), k, "{inside:e}");
                assert!((rep - inside).abs() / inside <= TOLERANCE);
            }
            if e_hi < 1024 {
                let hi = magnitude(e_hi, m_hi);
                assert!((hi - rep) / hi <= TOLERANCE, "bucket {k}");
                assert!(bucket_index(hi * (1.0 - 1e-12)) == k, "{hi:e}");
                assert!(bucket_index(hi * (1.0 + 1e-12)) == k + 1, "{hi:e}");
            }
        }
    }

    #[test]
    fn every_value_is_near_its_representative() {
        let mut x = SKETCH_ZERO_THRESHOLD;
        while x.is_finite() {
            for y in [x, x * 1.003, f64::MAX]
                .into_iter()
                .filter(|y| y.is_finite())
            {
                let rep = representative(bucket_index(y));
                assert!(rep.is_finite());
                assert!((rep - y).abs() / y <= TOLERANCE, "{y:e} -> {rep:e}");
            }
            x *= 1.0071;
        }
        assert_eq!(bucket_index(1.0), 0);
        assert_eq!(bucket_index(SKETCH_GAMMA * 1.000_000_1), 2);
        const { assert!(SKETCH_MIN_INDEX < -68_000 && SKETCH_MAX_INDEX > 70_000) };
        assert!(representative(SKETCH_MAX_INDEX) >= f64::MAX * (1.0 - SKETCH_RELATIVE_ACCURACY));
    }

    /// A value's bucket found once ([`Keyed`]) and added to the sketches of the value and of its
    /// magnitude gives the same sketches as adding the values.
    #[test]
    fn keyed_adds_equal_plain_adds() {
        let mut values: Vec<f64> = (-3000..3000)
            .map(|i| f64::from(i) * 1.37e-4 * (f64::from(i) * 0.1).sin())
            .collect();
        values.extend([0.0, -0.0, 1e-310, -1e-300, f64::MAX, -f64::MAX, 5e-324]);
        values.extend([f64::NAN, f64::INFINITY, f64::NEG_INFINITY]);
        let (mut plain, mut keyed) = (LogSketch::new(), LogSketch::new());
        let (mut plain_abs, mut keyed_abs) = (LogSketch::new(), LogSketch::new());
        for &v in &values {
            let k = Keyed::new(v);
            assert_eq!(k.value().to_bits(), v.to_bits());
            assert_eq!(k.abs().value().to_bits(), v.abs().to_bits());
            plain.add(v);
            keyed.add_keyed(k);
            plain_abs.add(v.abs());
            keyed_abs.add_keyed(k.abs());
        }
        assert_eq!(keyed, plain);
        assert_eq!(keyed_abs, plain_abs);
        assert_eq!(plain.count(), values.len() as u64 - 3);
        assert_eq!(
            serde_json::to_string(&keyed).unwrap(),
            serde_json::to_string(&plain).unwrap()
        );
        assert_eq!(
            serde_json::to_string(&keyed_abs).unwrap(),
            serde_json::to_string(&plain_abs).unwrap()
        );
        // Both signs were exercised; the magnitudes all went to the positive store.
        let [positive, negative] = &plain.stores;
        assert!(positive.iter().count() > 100 && negative.iter().count() > 100);
        assert_eq!(plain_abs.stores[1].iter().count(), 0);
    }

    /// Counts past `u32::MAX` (held wide inside the stores) read, merge and serialize exactly.
    #[test]
    fn counts_past_u32_are_exact() {
        let big = u64::from(u32::MAX);
        let json = format!(r#"{{"positive":{{"0":{big}}},"negative":{{"70":{big}}},"zero":0}}"#);
        let mut s: LogSketch = serde_json::from_str(&json).unwrap();
        s.add(1.0);
        s.add(-2.0);
        s.add(-2.0);
        let mut merged = s.clone();
        merged.merge(&s);
        assert_eq!(
            serde_json::to_string(&merged).unwrap(),
            format!(
                r#"{{"positive":{{"0":{}}},"negative":{{"70":{}}},"zero":0}}"#,
                2 * (big + 1),
                2 * (big + 2)
            )
        );
        assert_eq!(merged.count(), 2 * (2 * big + 3));
        assert_eq!(merged.quantile(0.0), Some(-representative(70)));
        assert_eq!(merged.quantile(1.0), Some(representative(0)));
    }

    #[test]
    fn quantiles_of_positive_range() {
        check_quantiles(&(1..=10_000).map(f64::from).collect::<Vec<_>>());
    }

    #[test]
    fn quantiles_of_negative_and_mixed_data() {
        check_quantiles(&(1..=10_000).map(|i| -f64::from(i)).collect::<Vec<_>>());
        let mut mixed: Vec<f64> = (-5000..=5000).map(|i| f64::from(i) * 0.37).collect();
        mixed.extend([0.0, -0.0, 1e-310, -1e-305, 1e300, -1e-290]);
        check_quantiles(&mixed);
        let s = sketch_of(&mixed);
        assert_eq!(s.zero_count(), 5);
        assert!(s.quantile(0.0).unwrap() < -1849.0 * (1.0 - TOLERANCE));
    }

    #[test]
    fn merge_of_halves_equals_whole() {
        let values: Vec<f64> = (0..20_000)
            .map(|i| (f64::from(i) * 0.731).sin() * 1e3)
            .collect();
        let whole = sketch_of(&values);
        for split in [0, 1, 7_777, 20_000] {
            let (a, b) = values.split_at(split);
            let mut ab = sketch_of(a);
            ab.merge(&sketch_of(b));
            let mut ba = sketch_of(b);
            ba.merge(&sketch_of(a));
            assert_eq!(ab, whole);
            assert_eq!(ba, whole);
            assert_eq!(
                serde_json::to_string(&ab).unwrap(),
                serde_json::to_string(&whole).unwrap()
            );
        }
    }

    #[test]
    fn empty_sketch_and_invalid_q() {
        let empty = LogSketch::new();
        assert!(empty.is_empty());
        assert_eq!(empty.quantile(0.5), None);
        assert_eq!(
            serde_json::to_string(&empty).unwrap(),
            r#"{"positive":{},"negative":{},"zero":0}"#
        );
        let s = sketch_of(&[1.0, f64::NAN, f64::INFINITY]);
        assert_eq!(s.count(), 1);
        for q in [-0.1, 1.1, f64::NAN] {
            assert_eq!(s.quantile(q), None);
        }
        assert_eq!(s.quantile(1.0), s.quantile(0.0));
    }

    #[test]
    fn serde_round_trip() {
        let s = sketch_of(&[-2.0, -2.0, 0.0, 1.0, 1.5, 1e10]);
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(
            json,
            r#"{"positive":{"0":1,"41":1,"2326":1},"negative":{"70":2},"zero":1}"#
        );
        let back: LogSketch = serde_json::from_str(&json).unwrap();
        assert_eq!(back, s);
        assert_eq!(back.count(), 6);
        assert_eq!(serde_json::to_string(&back).unwrap(), json);
    }

    #[test]
    fn extreme_ranges_and_insertion_order() {
        let values = [1e-300, f64::MAX, -1e-300, -f64::MAX, 1.0, 5e-324, -0.0];
        let forward = sketch_of(&values);
        let mut reversed = values;
        reversed.reverse();
        assert_eq!(sketch_of(&reversed), forward);
        assert_eq!(forward.bucket_count(), 5);
        let json = serde_json::to_string(&forward).unwrap();
        let back: LogSketch = serde_json::from_str(&json).unwrap();
        assert_eq!(back, forward);
        check_quantiles(&values);
        assert_eq!(
            forward.quantile(1.0).unwrap(),
            representative(SKETCH_MAX_INDEX)
        );
    }

    #[test]
    fn malformed_json_is_rejected() {
        let too_big = format!(
            r#"{{"positive":{{"{}":1}},"negative":{{}},"zero":0}}"#,
            SKETCH_MAX_INDEX + 1
        );
        let overflow = format!(
            r#"{{"positive":{{"1":{}}},"negative":{{}},"zero":1}}"#,
            u64::MAX
        );
        for bad in [
            r#"{"positive":{"1":0},"negative":{},"zero":0}"#,
            r#"{"positive":{"1":1,"1":2},"negative":{},"zero":0}"#,
            r#"{"positive":{"x":1},"negative":{},"zero":0}"#,
            r#"{"positive":{"1.5":1},"negative":{},"zero":0}"#,
            r#"{"positive":{"1":-1},"negative":{},"zero":0}"#,
            r#"{"positive":{},"negative":{},"zero":0,"extra":1}"#,
            r#"{"positive":{},"negative":{}}"#,
            r#"{"positive":[],"negative":{},"zero":0}"#,
            r#"[]"#,
            too_big.as_str(),
            overflow.as_str(),
        ] {
            assert!(
                serde_json::from_str::<LogSketch>(bad).is_err(),
                "accepted {bad}"
            );
        }
    }
}
