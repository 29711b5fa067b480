//! [`Histogram`]: exact counts of small non-negative integers.

use super::count_map;
use super::sketch::quantile_rank;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;

/// Values below this are counted in a dense vector (an index and an increment per value), the
/// others in a map.
const DENSE: u32 = 64;

/// Exact histogram of `u32` values (e.g. iteration counts).
///
/// Serialized as a JSON object from value (as a string key, sorted
/// numerically) to count, e.g. `{"3":10,"12":1}`; buckets with zero counts
/// are never serialized, so the form is canonical. Deserialization rejects
/// duplicate keys, zero counts and totals overflowing `u64`.
#[derive(Clone, Debug, Default)]
pub struct Histogram {
    /// Counts of the values `0 .. dense.len()` (all below [`DENSE`]), zeros included.
    dense: Vec<u64>,
    /// Non-zero counts of the values from [`DENSE`] on.
    sparse: BTreeMap<u32, u64>,
    /// Total of the counts (derived, not serialized).
    total: u64,
}

impl PartialEq for Histogram {
    /// Equality of the counts (however they are stored).
    fn eq(&self, other: &Self) -> bool {
        self.total == other.total && self.iter().eq(other.iter())
    }
}

impl Eq for Histogram {}

impl Histogram {
    /// An empty histogram.
    pub const fn new() -> Self {
        Histogram {
            dense: Vec::new(),
            sparse: BTreeMap::new(),
            total: 0,
        }
    }

    /// Adds one occurrence of `value`.
    pub fn add(&mut self, value: u32) {
        self.add_n(value, 1);
    }

    /// Adds `n` occurrences of `value` (counts saturate at `u64::MAX`).
    pub fn add_n(&mut self, value: u32, n: u64) {
        if n == 0 {
            return;
        }
        let slot = if value < DENSE {
            let i = value as usize;
            if i >= self.dense.len() {
                self.dense.resize(i + 1, 0);
            }
            &mut self.dense[i]
        } else {
            self.sparse.entry(value).or_insert(0)
        };
        *slot = slot.saturating_add(n);
        self.total = self.total.saturating_add(n);
    }

    /// Adds all counts of `other`.
    pub fn merge(&mut self, other: &Histogram) {
        for (v, n) in other.iter() {
            self.add_n(v, n);
        }
    }

    /// Total number of occurrences.
    pub fn count(&self) -> u64 {
        self.total
    }

    /// Whether the histogram is empty.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Number of occurrences of `value`.
    pub fn get(&self, value: u32) -> u64 {
        if value < DENSE {
            self.dense.get(value as usize).copied().unwrap_or(0)
        } else {
            self.sparse.get(&value).copied().unwrap_or(0)
        }
    }

    /// `(value, count)` pairs with non-zero counts, in increasing value order.
    pub fn iter(&self) -> impl Iterator<Item = (u32, u64)> + '_ {
        let dense = self.dense.iter().enumerate();
        let dense = dense.filter(|&(_, &n)| n != 0).map(|(v, &n)| (v as u32, n)); // v < DENSE
        dense.chain(self.sparse.iter().map(|(&v, &n)| (v, n)))
    }

    /// Smallest value, `None` if empty.
    pub fn min(&self) -> Option<u32> {
        self.iter().next().map(|(v, _)| v)
    }

    /// Largest value, `None` if empty.
    pub fn max(&self) -> Option<u32> {
        let last_dense = || self.dense.iter().rposition(|&n| n != 0).map(|v| v as u32);
        self.sparse.keys().next_back().copied().or_else(last_dense)
    }

    /// Mean value: the exact integer total (as `u128`) divided by the count,
    /// each converted to `f64` (exact for totals below 2^53). `None` if empty.
    pub fn mean(&self) -> Option<f64> {
        if self.total == 0 {
            return None;
        }
        let sum: u128 = self
            .iter()
            .map(|(v, n)| u128::from(v) * u128::from(n))
            .sum();
        Some(sum as f64 / self.total as f64)
    }

    /// Exact value of rank `floor(q (count - 1))` (0-based, ascending);
    /// `None` if empty or `q` is not in `[0, 1]`.
    pub fn quantile(&self, q: f64) -> Option<u32> {
        if self.total == 0 || !(0.0..=1.0).contains(&q) {
            return None;
        }
        let rank = quantile_rank(q, self.total);
        let mut seen = 0u64;
        self.iter().find_map(|(v, n)| {
            seen = seen.saturating_add(n);
            (rank < seen).then_some(v)
        })
    }
}

impl Serialize for Histogram {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.iter())
    }
}

impl<'de> Deserialize<'de> for Histogram {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let counts: BTreeMap<u32, u64> = count_map::deserialize(deserializer)?;
        count_map::checked_total::<D::Error>(counts.values())?; // so that no count saturates
        let mut h = Histogram::new();
        counts.into_iter().for_each(|(v, n)| h.add_n(v, n));
        Ok(h)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hist_of(values: &[u32]) -> Histogram {
        let mut h = Histogram::new();
        values.iter().for_each(|&v| h.add(v));
        h
    }

    #[test]
    fn exact_statistics() {
        let values: Vec<u32> = (0..1000).map(|i| (i * 7919) % 37).collect();
        let h = hist_of(&values);
        let mut sorted = values.clone();
        sorted.sort_unstable();
        assert_eq!(h.count(), 1000);
        for i in 0..=100 {
            let q = f64::from(i) / 100.0;
            assert_eq!(h.quantile(q), Some(sorted[quantile_rank(q, 1000) as usize]));
        }
        let mean = values.iter().map(|&v| f64::from(v)).sum::<f64>() / 1000.0;
        assert_eq!(h.mean(), Some(mean));
        assert_eq!(
            (h.min(), h.max(), h.get(0), h.get(99)),
            (Some(0), Some(36), 28, 0)
        );
        assert_eq!(Histogram::new().quantile(0.5), None);
        assert_eq!(Histogram::new().mean(), None);
        assert_eq!(h.quantile(1.5), None);
    }

    #[test]
    fn merge_and_serde() {
        let (a, b) = (hist_of(&[3, 3, 12, 0]), hist_of(&[12, 4_000_000_000]));
        let mut ab = a.clone();
        ab.merge(&b);
        let mut ba = b.clone();
        ba.merge(&a);
        assert_eq!(ab, ba);
        let json = serde_json::to_string(&ab).unwrap();
        assert_eq!(json, r#"{"0":1,"3":2,"12":2,"4000000000":1}"#);
        let back: Histogram = serde_json::from_str(&json).unwrap();
        assert_eq!((back.count(), &back), (6, &ab));
        for bad in [
            r#"{"1":0}"#,
            r#"{"-1":1}"#,
            r#"{"a":1}"#,
            r#"{"1":1,"1":1}"#,
            r#"[1]"#,
            r#"{"4294967296":1}"#,
        ] {
            assert!(
                serde_json::from_str::<Histogram>(bad).is_err(),
                "accepted {bad}"
            );
        }
        // Dense and sparse values together, merged across the boundary.
        let (c, d) = (hist_of(&[63, 64, 1, 1000]), hist_of(&[64, 63, 0]));
        let mut cd = c.clone();
        cd.merge(&d);
        assert_eq!(
            serde_json::to_string(&cd).unwrap(),
            r#"{"0":1,"1":1,"63":2,"64":2,"1000":1}"#
        );
        assert_eq!(
            (cd.min(), cd.max(), cd.get(63), cd.get(64)),
            (Some(0), Some(1000), 2, 2)
        );
        assert_eq!(hist_of(&[5, 2]).max(), Some(5));
        assert_eq!(
            (Histogram::new().min(), Histogram::new().max()),
            (None, None)
        );
        assert_eq!(
            cd,
            serde_json::from_str(&serde_json::to_string(&cd).unwrap()).unwrap()
        );
        assert_ne!(cd, c);
        let overflow = format!(r#"{{"1":{},"2":1}}"#, u64::MAX);
        assert!(serde_json::from_str::<Histogram>(&overflow).is_err());
    }
}
