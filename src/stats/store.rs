//! [`Store`]: the dense bucket counts of one sign of a [`LogSketch`](super::LogSketch).
//!
//! The counts of the buckets `offset .. offset + len` lie in one vector covering exactly the range
//! from the smallest to the largest index seen. They are exact integers, saturating at
//! `u64::MAX`, held as a `u32` low part per bucket (half the memory of `u64`, so the buckets a
//! batch keeps touching, about 80 sketches of a few hundred hot buckets each, take half the cache)
//! plus, for the buckets that passed `u32::MAX`, the rest (a multiple of 2^32) in a map that
//! stays empty below 2^32 values in a bucket. Adding one is an increment of the low part and a
//! carry test. How the counts are held is invisible outside: the counts, equality and the
//! serialized form are those of plain `u64` counts.

use serde::{Serialize, Serializer};
use std::collections::BTreeMap;

/// Largest multiple of 2^32 in a `u64`: a saturated count is this plus `u32::MAX`.
const HIGH_MAX: u64 = u64::MAX - u32::MAX as u64;

/// Dense counts of the buckets `offset .. offset + low.len()`.
///
/// Invariant: either the range is empty or its first and last counts are non-zero, so equal
/// contents have equal representations.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(super) struct Store {
    offset: i32,
    /// Count of each bucket of the range modulo 2^32.
    low: Vec<u32>,
    /// Bucket index -> count minus its low part (non-zero multiples of 2^32 only).
    high: BTreeMap<i32, u64>,
}

impl Store {
    /// An empty store.
    pub(super) const fn new() -> Self {
        Store {
            offset: 0,
            low: Vec::new(),
            high: BTreeMap::new(),
        }
    }

    /// Count of the bucket at position `i` of the range.
    fn count_at(&self, i: usize) -> u64 {
        let high = if self.high.is_empty() {
            0
        } else {
            let k = self.offset + i as i32; // the range has < 2^31 buckets
            self.high.get(&k).copied().unwrap_or(0)
        };
        high + u64::from(self.low[i])
    }

    /// Sets the count of the bucket at position `i` of the range.
    fn set_at(&mut self, i: usize, count: u64) {
        self.low[i] = count as u32; // the low 32 bits
        let k = self.offset + i as i32;
        match count - u64::from(count as u32) {
            0 => self.high.remove(&k),
            high => self.high.insert(k, high),
        };
    }

    /// Adds one to bucket `k`: inside the range an increment of its low part and a carry test;
    /// outside it (or on a carry) the cold path.
    #[inline]
    pub(super) fn increment(&mut self, k: i32) {
        let i = k.wrapping_sub(self.offset) as usize; // huge if k < offset
        match self.low.get_mut(i) {
            Some(slot) => {
                let (v, carry) = slot.overflowing_add(1);
                *slot = v;
                if carry {
                    self.carry(i);
                }
            }
            None => self.add_outside(k),
        }
    }

    /// The low part of position `i` wrapped from `u32::MAX` to 0: 2^32 more in its high part,
    /// or the count stays at `u64::MAX` (cold path).
    #[cold]
    #[inline(never)]
    fn carry(&mut self, i: usize) {
        let k = self.offset + i as i32;
        let high = self.high.entry(k).or_insert(0);
        if *high < HIGH_MAX {
            *high += 1 << 32;
        } else {
            self.low[i] = u32::MAX; // saturated
        }
    }

    /// [`Store::increment`] of a bucket outside the range (cold path).
    #[cold]
    #[inline(never)]
    fn add_outside(&mut self, k: i32) {
        self.add(k, 1);
    }

    /// Adds `n > 0` to bucket `k` (saturating at `u64::MAX`).
    pub(super) fn add(&mut self, k: i32, n: u64) {
        if k.wrapping_sub(self.offset) as usize >= self.low.len() {
            self.cover(k);
        }
        let i = (k - self.offset) as usize;
        self.set_at(i, self.count_at(i).saturating_add(n));
    }

    /// Grows the range to include bucket `k`.
    fn cover(&mut self, k: i32) {
        if self.low.is_empty() {
            self.offset = k;
            self.low.push(0);
        } else if k < self.offset {
            let extra = (self.offset - k) as usize;
            self.low.splice(0..0, std::iter::repeat_n(0, extra));
            self.offset = k;
        } else {
            self.low.resize((k - self.offset) as usize + 1, 0);
        }
    }

    /// Grows the range to include `first ..= last`.
    pub(super) fn cover_range(&mut self, first: i32, last: i32) {
        for k in [first, last] {
            if k.wrapping_sub(self.offset) as usize >= self.low.len() {
                self.cover(k);
            }
        }
    }

    /// Adds all counts of `other` (exact; counts saturate at `u64::MAX`).
    pub(super) fn merge(&mut self, other: &Store) {
        let Some(last) = other.last_index() else {
            return;
        };
        self.cover_range(other.offset, last);
        let start = (other.offset - self.offset) as usize;
        for (j, &theirs) in other.low.iter().enumerate() {
            let i = start + j;
            let (sum, carry) = self.low[i].overflowing_add(theirs);
            if carry || !self.high.is_empty() || !other.high.is_empty() {
                let count = self.count_at(i).saturating_add(other.count_at(j));
                self.set_at(i, count);
            } else {
                self.low[i] = sum;
            }
        }
    }

    /// Largest bucket index in the range, `None` if empty.
    pub(super) fn last_index(&self) -> Option<i32> {
        let len = i32::try_from(self.low.len()).ok()?;
        (len > 0).then(|| self.offset + len - 1)
    }

    /// Non-empty buckets `(index, count)` in increasing index order.
    pub(super) fn iter(&self) -> impl DoubleEndedIterator<Item = (i32, u64)> + '_ {
        let offset = self.offset;
        (0..self.low.len())
            .map(|i| (i, self.count_at(i)))
            .filter(|&(_, c)| c != 0)
            .map(move |(i, c)| (offset + i as i32, c)) // the range has < 2^31 buckets
    }
}

impl Serialize for Store {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_map(self.iter())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn store_of(counts: &[(i32, u64)]) -> Store {
        let mut s = Store::new();
        counts.iter().for_each(|&(k, n)| s.add(k, n));
        s
    }

    fn counts(s: &Store) -> Vec<(i32, u64)> {
        s.iter().collect()
    }

    #[test]
    fn increments_grow_the_range_both_ways() {
        let mut s = Store::new();
        for k in [5, 5, -3, 12, 5] {
            s.increment(k);
        }
        assert_eq!(counts(&s), [(-3, 1), (5, 3), (12, 1)]);
        assert_eq!((s.offset, s.low.len(), s.last_index()), (-3, 16, Some(12)));
        assert!(s.high.is_empty());
        assert_eq!(s, store_of(&[(12, 1), (5, 3), (-3, 1)]));
    }

    /// A count past `u32::MAX` stays exact, by increment, by add and by merge, wherever the
    /// range grows afterwards.
    #[test]
    fn counts_past_u32_stay_exact() {
        let full = u64::from(u32::MAX);
        let mut s = store_of(&[(7, full), (9, 2)]);
        assert!(s.high.is_empty());
        s.increment(7);
        assert_eq!(counts(&s), [(7, full + 1), (9, 2)]);
        s.increment(7);
        s.increment(3);
        s.increment(12);
        assert_eq!(counts(&s), [(3, 1), (7, full + 2), (9, 2), (12, 1)]);
        assert_eq!(s, store_of(&[(3, 1), (7, full + 2), (9, 2), (12, 1)]));

        let (mut a, b) = (store_of(&[(1, full - 1), (3, 1)]), store_of(&[(1, 2)]));
        a.merge(&b);
        assert_eq!(counts(&a), [(1, full + 1), (3, 1)]);
        let mut n = store_of(&[(2, 1), (1, 5)]);
        n.merge(&a);
        assert_eq!(counts(&n), [(1, full + 6), (2, 1), (3, 1)]);
        // Merges that fit in the low parts keep the map empty.
        let mut c = store_of(&[(1, full - 2)]);
        c.merge(&store_of(&[(1, 2), (4, 1)]));
        assert!(c.high.is_empty());
        assert_eq!(counts(&c), [(1, full), (4, 1)]);
        // Twice 2^32 + 3 in one bucket, built by merging.
        let mut d = store_of(&[(0, (1 << 32) + 3)]);
        d.merge(&d.clone());
        assert_eq!(counts(&d), [(0, (1 << 33) + 6)]);
    }

    #[test]
    fn counts_saturate_at_u64_max() {
        let mut s = store_of(&[(0, u64::MAX - 1), (1, 1)]);
        s.increment(0);
        assert_eq!(counts(&s), [(0, u64::MAX), (1, 1)]);
        s.increment(0);
        s.add(0, 5);
        assert_eq!(counts(&s), [(0, u64::MAX), (1, 1)]);
        let mut t = store_of(&[(0, 3)]);
        t.merge(&s);
        assert_eq!(counts(&t), [(0, u64::MAX), (1, 1)]);
        let mut u = store_of(&[(0, 1 << 40)]);
        u.merge(&s);
        assert_eq!(u, s);
    }
}
