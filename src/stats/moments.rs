//! [`Moments`]: exact, mergeable scalar statistics, and [`ScalarSummary`].

use super::bignum;
use super::exact_sum::ExactSum;
use super::sketch::{Keyed, LogSketch};
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::cmp::Ordering;
use std::fmt;

/// Veltkamp splitting constant `2^27 + 1`.
const SPLITTER: f64 = 134_217_729.0;

/// Error-free product: `a * b = p + e` exactly (barring overflow/underflow),
/// using Dekker's algorithm (IEEE basic operations only, no FMA).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let split = |x: f64| {
        let t = SPLITTER * x;
        let hi = t - (t - x);
        (hi, x - hi)
    };
    let p = a * b;
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// Smaller of two values in the IEEE total order (`-0.0 < +0.0`).
fn total_min(a: f64, b: f64) -> f64 {
    if b.total_cmp(&a) == Ordering::Less {
        b
    } else {
        a
    }
}

/// The IEEE total order of `f64` as the order of `i64` (the key `f64::total_cmp` compares):
/// an involution on the bits, so the key gives back the value with [`total_order_value`].
#[inline]
const fn total_order_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

/// The value of a [`total_order_key`].
#[inline]
const fn total_order_value(key: i64) -> f64 {
    f64::from_bits((key ^ (((key >> 63) as u64) >> 1) as i64) as u64)
}

/// Larger of two values in the IEEE total order.
fn total_max(a: f64, b: f64) -> f64 {
    if b.total_cmp(&a) == Ordering::Greater {
        b
    } else {
        a
    }
}

/// Exact, mergeable accumulator of a scalar statistic.
///
/// Tracks the count, the exact sum, the exact sum of squares (each square is
/// split error-free into two doubles, so the sum of squares is exact unless a
/// square underflows below `2^-1074` or overflows), min, max (in IEEE total
/// order, so `-0.0 < +0.0` and the result is order-independent) and a
/// [`LogSketch`] for quantiles. Non-finite values are not included in any of
/// these; they are only counted ([`Moments::non_finite_count`]).
///
/// Serialized (mergeable state) as
/// `{"count":3,"sum":"0x…","sum_sq":"0x…","min":"-1.5","max":"2.0",
///  "sketch":{…},"non_finite":0}`; `min`/`max` are `null` when empty and are
/// otherwise strings in Rust's shortest round-trip notation (serde_json's
/// default float parser does not guarantee exact round trips).
///
/// Equality compares min and max bit for bit (so it agrees with the JSON).
#[derive(Clone, Debug)]
pub struct Moments {
    count: u64,
    non_finite: u64,
    sum: ExactSum,
    sum_sq: ExactSum,
    /// [`total_order_key`] of the smallest value, of `+inf` when empty (an integer, so that
    /// adding a value takes its minimum without a branch).
    min_key: i64,
    /// [`total_order_key`] of the largest value, of `-inf` when empty.
    max_key: i64,
    sketch: LogSketch,
}

impl PartialEq for Moments {
    fn eq(&self, other: &Self) -> bool {
        self.count == other.count
            && self.non_finite == other.non_finite
            && self.min_key == other.min_key
            && self.max_key == other.max_key
            && self.sum == other.sum
            && self.sum_sq == other.sum_sq
            && self.sketch == other.sketch
    }
}

impl Default for Moments {
    fn default() -> Self {
        Self::new()
    }
}

impl Moments {
    /// An empty accumulator.
    pub const fn new() -> Self {
        Moments {
            count: 0,
            non_finite: 0,
            sum: ExactSum::new(),
            sum_sq: ExactSum::new(),
            min_key: total_order_key(f64::INFINITY),
            max_key: total_order_key(f64::NEG_INFINITY),
            sketch: LogSketch::new(),
        }
    }

    /// Adds one value; a non-finite value only increments the non-finite count.
    #[inline]
    pub fn add(&mut self, x: f64) {
        self.add_keyed(Keyed::new(x));
    }

    /// Adds one value whose sketch bucket was found before ([`Keyed::new`], e.g. once for
    /// several statistics of the same value); the same as [`Moments::add`] of `value.value()`.
    #[inline]
    pub fn add_keyed(&mut self, value: Keyed) {
        let x = value.value();
        if !x.is_finite() {
            self.non_finite = self.non_finite.saturating_add(1);
            return;
        }
        self.count = self.count.saturating_add(1);
        self.sum.add(x);
        let (square, error) = two_prod(x, x);
        self.sum_sq.add(square);
        if square.is_finite() {
            self.sum_sq.add(error);
        }
        let key = total_order_key(x);
        self.min_key = self.min_key.min(key);
        self.max_key = self.max_key.max(key);
        self.sketch.add_keyed(value);
    }

    /// Adds everything accumulated in `other` (exact, order-independent).
    pub fn merge(&mut self, other: &Moments) {
        self.count = self.count.saturating_add(other.count);
        self.non_finite = self.non_finite.saturating_add(other.non_finite);
        self.sum.merge(&other.sum);
        self.sum_sq.merge(&other.sum_sq);
        self.min_key = self.min_key.min(other.min_key);
        self.max_key = self.max_key.max(other.max_key);
        self.sketch.merge(&other.sketch);
    }

    /// Number of (finite) values added.
    pub fn count(&self) -> u64 {
        self.count
    }

    /// Number of non-finite values seen (and otherwise ignored).
    pub fn non_finite_count(&self) -> u64 {
        self.non_finite
    }

    /// Exact sum of the values.
    pub fn sum(&self) -> &ExactSum {
        &self.sum
    }

    /// Exact sum of the squares (see the type documentation).
    pub fn sum_sq(&self) -> &ExactSum {
        &self.sum_sq
    }

    /// The quantile sketch.
    pub fn sketch(&self) -> &LogSketch {
        &self.sketch
    }

    /// Smallest value, `None` if empty.
    pub fn min(&self) -> Option<f64> {
        (self.count > 0).then(|| total_order_value(self.min_key))
    }

    /// Largest value, `None` if empty.
    pub fn max(&self) -> Option<f64> {
        (self.count > 0).then(|| total_order_value(self.max_key))
    }

    /// Mean: the exact sum divided by the count, correctly rounded.
    pub fn mean(&self) -> Option<f64> {
        (self.count > 0).then(|| self.sum.to_f64_div(self.count))
    }

    /// Sample standard deviation (divisor `n - 1`); `None` if `count < 2`,
    /// or if it is not finite (a square overflowed, i.e. some `|x| > 1.3e154`).
    ///
    /// Computed from the exact numerator `n Σx² - (Σx)²` with big-integer
    /// arithmetic, so there is no cancellation: the result is within about
    /// one ulp of the exact standard deviation of the values. (Squares below
    /// about `1e-292` are not exact in `f64`; each then adds an absolute error
    /// below `2^-1074` to `Σx²`, which only matters for spreads near `1e-300`.)
    pub fn std_dev(&self) -> Option<f64> {
        if self.count < 2 || !self.sum_sq.is_finite() {
            return None;
        }
        let n = self.count;
        let (_, a) = self.sum.signed_magnitude(); // Σx in units of 2^-1074
        let (negative, b) = self.sum_sq.signed_magnitude(); // Σx² in units of 2^-1074
        if negative {
            return None;
        }
        // n Σx² - (Σx)² in units of 2^-2148.
        let nb = bignum::shl(&bignum::mul_small(&b, n), 1074);
        let a2 = bignum::mul(&a, &a);
        if bignum::cmp(&nb, &a2) != Ordering::Greater {
            return Some(0.0); // only possible below by underflowed squares
        }
        // q = numerator * 2^(2 PAD) / (n (n - 1)), with plenty of bits.
        const PAD: u64 = 160;
        let mut q = bignum::shl(&bignum::sub(&nb, &a2), 2 * PAD);
        let r1 = bignum::div_small(&mut q, n);
        let r2 = bignum::div_small(&mut q, n - 1);
        // v = q * 2^-t lies in [1, 4) with t even, so sqrt(q) = sqrt(v) 2^(t/2).
        let t = 2 * ((bignum::bit_len(&q) - 1) / 2);
        let v = bignum::round_to_f64(&q, -(t as i64), r1 != 0 || r2 != 0);
        let std = bignum::scale_pow2(v.sqrt(), (t / 2) as i64 - PAD as i64 - 1074);
        std.is_finite().then_some(std)
    }

    /// Approximate quantile from the sketch (see [`LogSketch::quantile`]),
    /// clamped to `[min, max]`. `None` if empty or `q` is not in `[0, 1]`.
    pub fn quantile(&self, q: f64) -> Option<f64> {
        let v = self.sketch.quantile(q)?;
        let (min, max) = (
            total_order_value(self.min_key),
            total_order_value(self.max_key),
        );
        Some(total_min(total_max(v, min), max))
    }

    /// The JSON-friendly summary of this statistic.
    pub fn summary(&self) -> ScalarSummary {
        let finite = |v: Option<f64>| v.filter(|x| x.is_finite());
        ScalarSummary {
            count: self.count,
            mean: finite(self.mean()),
            std: finite(self.std_dev()),
            min: self.min(),
            max: self.max(),
            p50: self.quantile(0.50),
            p90: self.quantile(0.90),
            p95: self.quantile(0.95),
            p99: self.quantile(0.99),
            non_finite: self.non_finite,
        }
    }
}

/// Summary of a [`Moments`] accumulator, for reports.
///
/// Every `Option` is `null` in JSON when undefined (`count == 0`; `std` also
/// when `count < 2` or not finite); no NaN or infinity is ever emitted.
/// `non_finite` is omitted from JSON when zero.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScalarSummary {
    /// Number of finite values.
    pub count: u64,
    /// Mean (correctly rounded).
    pub mean: Option<f64>,
    /// Sample standard deviation (divisor `n - 1`).
    pub std: Option<f64>,
    /// Smallest value.
    pub min: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
    /// Median (sketch, relative error ≤ 0.5%).
    pub p50: Option<f64>,
    /// 90th percentile (sketch).
    pub p90: Option<f64>,
    /// 95th percentile (sketch).
    pub p95: Option<f64>,
    /// 99th percentile (sketch).
    pub p99: Option<f64>,
    /// Number of non-finite values that were excluded.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub non_finite: u64,
}

/// Serde helper: whether a count is zero.
fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// A finite `f64` serialized losslessly as a string.
#[derive(Clone, Copy, Debug, PartialEq)]
struct FloatText(f64);

impl Serialize for FloatText {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(&format_args!("{:?}", self.0))
    }
}

impl<'de> Deserialize<'de> for FloatText {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = FloatText;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a finite number written as a string, e.g. \"-1.5e-7\"")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<FloatText, E> {
                match v.parse::<f64>() {
                    Ok(x) if x.is_finite() => Ok(FloatText(x)),
                    _ => Err(E::custom(format_args!("invalid finite float {v:?}"))),
                }
            }
        }
        deserializer.deserialize_str(V)
    }
}

/// Borrowed serialized form of [`Moments`].
#[derive(Serialize)]
struct MomentsRef<'a> {
    count: u64,
    sum: &'a ExactSum,
    sum_sq: &'a ExactSum,
    min: Option<FloatText>,
    max: Option<FloatText>,
    sketch: &'a LogSketch,
    non_finite: u64,
}

/// Owned serialized form of [`Moments`], before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MomentsRepr {
    count: u64,
    sum: ExactSum,
    sum_sq: ExactSum,
    min: Option<FloatText>,
    max: Option<FloatText>,
    sketch: LogSketch,
    #[serde(default)]
    non_finite: u64,
}

impl Serialize for Moments {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        MomentsRef {
            count: self.count,
            sum: &self.sum,
            sum_sq: &self.sum_sq,
            min: self.min().map(FloatText),
            max: self.max().map(FloatText),
            sketch: &self.sketch,
            non_finite: self.non_finite,
        }
        .serialize(serializer)
    }
}

impl MomentsRepr {
    /// Consistency checks of a deserialized state.
    fn validate(self) -> Result<Moments, &'static str> {
        if self.count != self.sketch.count() {
            return Err("count differs from the sketch's count");
        }
        let (min, max) = match (self.count, self.min, self.max) {
            (0, None, None) => (f64::INFINITY, f64::NEG_INFINITY),
            (0, _, _) => return Err("min/max must be null when count is 0"),
            (_, Some(FloatText(lo)), Some(FloatText(hi))) if lo.total_cmp(&hi).is_le() => (lo, hi),
            _ => return Err("min/max missing or min > max"),
        };
        if self.count == 0 && !(self.sum.is_zero() && self.sum_sq.is_zero()) {
            return Err("non-zero sums with count 0");
        }
        let sq = self.sum_sq.to_f64();
        if !self.sum.is_finite() || sq.is_nan() || sq < 0.0 {
            return Err("invalid sum or sum of squares");
        }
        Ok(Moments {
            count: self.count,
            non_finite: self.non_finite,
            sum: self.sum,
            sum_sq: self.sum_sq,
            min_key: total_order_key(min),
            max_key: total_order_key(max),
            sketch: self.sketch,
        })
    }
}

impl<'de> Deserialize<'de> for Moments {
    /// Rejects malformed or inconsistent states (count vs. sketch, min/max
    /// vs. count, min > max, NaN or negative sums).
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        MomentsRepr::deserialize(deserializer)?
            .validate()
            .map_err(de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random values in `[0, 1)`.
    fn uniform(seed: u64, n: usize) -> Vec<f64> {
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                (s >> 11) as f64 / (1u64 << 53) as f64
            })
            .collect()
    }

    fn moments_of(values: &[f64]) -> Moments {
        let mut m = Moments::new();
        values.iter().for_each(|&v| m.add(v));
        m
    }

    /// Naive two-pass mean and sample standard deviation.
    fn two_pass(values: &[f64]) -> (f64, f64) {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        (mean, (ss / (n - 1.0)).sqrt())
    }

    fn assert_rel(a: f64, b: f64, tol: f64) {
        assert!((a - b).abs() <= tol * b.abs(), "{a} vs {b}");
    }

    #[test]
    fn mean_and_std_match_two_pass() {
        for (seed, scale, offset) in [
            (1, 1.0, 0.0),
            (2, 3.0, 10.0),
            (3, 1e-3, -5.0),
            (4, 1e50, 1e50),
        ] {
            let values: Vec<f64> = uniform(seed, 10_000)
                .iter()
                .map(|u| offset + scale * (u - 0.5))
                .collect();
            let m = moments_of(&values);
            let (mean, std) = two_pass(&values);
            assert_rel(m.mean().unwrap(), mean, 1e-12);
            assert_rel(m.std_dev().unwrap(), std, 1e-12);
        }
    }

    #[test]
    fn std_has_no_cancellation() {
        // x = 2^30 + k 2^-10: exact reference from integers in units of 2^-10.
        let ks: Vec<i64> = uniform(9, 5000)
            .iter()
            .map(|u| (u * 2000.0) as i64 - 1000)
            .collect();
        let values: Vec<f64> = ks
            .iter()
            .map(|&k| 2f64.powi(30) + k as f64 * 2f64.powi(-10))
            .collect();
        let n = ks.len() as i128;
        let (s1, s2): (i128, i128) = ks.iter().fold((0, 0), |(a, b), &k| {
            (a + i128::from(k), b + i128::from(k * k))
        });
        let exact_var = (n * s2 - s1 * s1) as f64 / (n * (n - 1)) as f64;
        let exact_std = exact_var.sqrt() * 2f64.powi(-10);
        let m = moments_of(&values);
        assert_rel(m.std_dev().unwrap(), exact_std, 1e-15);
        let exact_mean = 2f64.powi(30) + (s1 as f64 / n as f64) * 2f64.powi(-10);
        assert!((m.mean().unwrap() - exact_mean).abs() <= 2f64.powi(-23)); // half an ulp
                                                                           // Constant data: exactly zero.
        assert_eq!(moments_of(&[0.1; 1000]).std_dev(), Some(0.0));
        // Tiny and huge magnitudes.
        assert_rel(
            moments_of(&[1e-150, 3e-150]).std_dev().unwrap(),
            2f64.sqrt() * 1e-150,
            1e-15,
        );
        assert_rel(
            moments_of(&[1e150, -1e150]).std_dev().unwrap(),
            2f64.sqrt() * 1e150,
            1e-15,
        );
        assert_eq!(moments_of(&[1e200, 1.0]).std_dev(), None);
    }

    #[test]
    fn merge_grouping_gives_identical_json() {
        let values: Vec<f64> = uniform(5, 9000)
            .iter()
            .map(|u| (u - 0.3) * 1e4 * u)
            .collect();
        let sequential = serde_json::to_string(&moments_of(&values)).unwrap();
        let summary = serde_json::to_string(&moments_of(&values).summary()).unwrap();
        for chunk in [1, 10, 333, 4500, 9000] {
            let parts: Vec<Moments> = values.chunks(chunk).map(moments_of).collect();
            let mut forward = Moments::new();
            parts.iter().for_each(|p| forward.merge(p));
            let mut backward = Moments::new();
            parts.iter().rev().for_each(|p| backward.merge(p));
            let mut pairs: Vec<Moments> = parts
                .chunks(2)
                .map(|c| {
                    let mut m = c[0].clone();
                    c.iter().skip(1).for_each(|x| m.merge(x));
                    m
                })
                .collect();
            pairs.reverse();
            let mut tree = Moments::new();
            pairs.iter().for_each(|p| tree.merge(p));
            for m in [forward, backward, tree] {
                assert_eq!(serde_json::to_string(&m).unwrap(), sequential);
                assert_eq!(serde_json::to_string(&m.summary()).unwrap(), summary);
            }
        }
    }

    #[test]
    fn min_max_ignore_zero_sign_order() {
        let a = moments_of(&[0.0, -0.0]);
        let b = moments_of(&[-0.0, 0.0]);
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
        assert_eq!(a, b);
        assert_ne!(a, moments_of(&[0.0, 0.0]));
        assert_eq!(a.min().unwrap().to_bits(), (-0.0f64).to_bits());
        assert_eq!(a.max().unwrap().to_bits(), 0.0f64.to_bits());
    }

    /// The integer keys of min/max order values as `f64::total_cmp` does and give them back.
    #[test]
    fn total_order_keys_follow_total_cmp() {
        let mut bits = 0x9e37_79b9_7f4a_7c15u64;
        let mut values: Vec<f64> = (0..20_000)
            .map(|_| {
                bits ^= bits << 13;
                bits ^= bits >> 7;
                bits ^= bits << 17;
                f64::from_bits(bits)
            })
            .collect();
        values.extend([
            0.0,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE,
        ]);
        for w in values.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert_eq!(total_order_value(total_order_key(a)).to_bits(), a.to_bits());
            assert_eq!(
                total_order_key(a).cmp(&total_order_key(b)),
                a.total_cmp(&b),
                "{a:e} vs {b:e}"
            );
        }
    }

    #[test]
    fn empty_and_single_summaries() {
        let empty = Moments::new().summary();
        assert_eq!(
            serde_json::to_string(&empty).unwrap(),
            r#"{"count":0,"mean":null,"std":null,"min":null,"max":null,"p50":null,"p90":null,"p95":null,"p99":null}"#
        );
        let one = moments_of(&[2.5]).summary();
        assert_eq!(
            (one.mean, one.std, one.min, one.p99),
            (Some(2.5), None, Some(2.5), Some(2.5))
        );
        let json = serde_json::to_string(&Moments::new()).unwrap();
        assert_eq!(
            json,
            r#"{"count":0,"sum":"0","sum_sq":"0","min":null,"max":null,"sketch":{"positive":{},"negative":{},"zero":0},"non_finite":0}"#
        );
    }

    #[test]
    fn non_finite_values_are_counted_apart() {
        let m = moments_of(&[1.0, f64::NAN, 3.0, f64::INFINITY, f64::NEG_INFINITY]);
        assert_eq!((m.count(), m.non_finite_count()), (2, 3));
        assert_eq!(m.mean(), Some(2.0));
        let s = serde_json::to_string(&m.summary()).unwrap();
        assert!(
            s.ends_with(r#","non_finite":3}"#) && !s.contains("NaN") && !s.contains("inf"),
            "{s}"
        );
    }

    #[test]
    fn quantiles_are_clamped_and_accurate() {
        let values: Vec<f64> = (1..=1000).map(f64::from).collect();
        let m = moments_of(&values);
        assert_eq!(m.quantile(0.0), Some(1.0));
        let top = m.quantile(1.0).unwrap();
        assert!((1000.0 * (1.0 - 0.005)..=1000.0).contains(&top), "{top}");
        let p90 = m.quantile(0.9).unwrap();
        assert!((p90 - 900.0).abs() <= 900.0 * 0.005 + 1e-9, "{p90}");
    }

    #[test]
    fn serde_round_trip_is_lossless() {
        let values: Vec<f64> = uniform(6, 1000)
            .iter()
            .map(|u| (u - 0.5) * 0.1 + 1e-20)
            .collect();
        let m = moments_of(&values);
        let json = serde_json::to_string(&m).unwrap();
        let back: Moments = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        assert_eq!(serde_json::to_string(&back).unwrap(), json);
        let mut merged = back.clone();
        merged.merge(&m);
        let mut direct = m.clone();
        direct.merge(&m);
        assert_eq!(
            serde_json::to_string(&merged).unwrap(),
            serde_json::to_string(&direct).unwrap()
        );
    }

    #[test]
    fn malformed_state_is_rejected() {
        let good = serde_json::to_value(moments_of(&[1.0, 2.0])).unwrap();
        let patch = |field: &str, value: serde_json::Value| {
            let mut v = good.clone();
            v[field] = value;
            v
        };
        for bad in [
            patch("count", 3.into()),
            patch("min", serde_json::Value::Null),
            patch("min", "3.0".into()),
            patch("max", "inf".into()),
            patch("max", 2.0.into()),
            patch("sum", "0xz".into()),
            patch("sum_sq", "nan".into()),
            patch("sum_sq", "-0x1".into()),
            patch("extra", 1.into()),
        ] {
            assert!(
                serde_json::from_value::<Moments>(bad.clone()).is_err(),
                "accepted {bad}"
            );
        }
        assert!(serde_json::from_value::<Moments>(good).is_ok());
    }
}
