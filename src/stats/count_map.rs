//! Strict deserialization of `{key: count}` maps shared by the sketch and
//! the histogram: duplicate keys and zero counts are rejected, so that every
//! accepted map is in canonical form and re-serializes identically.

use serde::de::{self, Deserialize, Deserializer, MapAccess, Visitor};
use std::collections::btree_map::{BTreeMap, Entry};
use std::fmt;
use std::marker::PhantomData;

/// Visitor building a `BTreeMap<K, u64>` of positive counts.
struct CountMapVisitor<K>(PhantomData<K>);

impl<'de, K> Visitor<'de> for CountMapVisitor<K>
where
    K: Deserialize<'de> + Ord + fmt::Display,
{
    type Value = BTreeMap<K, u64>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a map from integer keys (as strings) to positive counts")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<Self::Value, A::Error> {
        let mut out = BTreeMap::new();
        while let Some((key, count)) = access.next_entry::<K, u64>()? {
            if count == 0 {
                return Err(de::Error::custom(format_args!("zero count for key {key}")));
            }
            match out.entry(key) {
                Entry::Vacant(slot) => {
                    slot.insert(count);
                }
                Entry::Occupied(slot) => {
                    return Err(de::Error::custom(format_args!(
                        "duplicate key {}",
                        slot.key()
                    )));
                }
            }
        }
        Ok(out)
    }
}

/// Deserializes a strict count map (for `#[serde(deserialize_with)]`).
pub(super) fn deserialize<'de, D, K>(deserializer: D) -> Result<BTreeMap<K, u64>, D::Error>
where
    D: Deserializer<'de>,
    K: Deserialize<'de> + Ord + fmt::Display,
{
    deserializer.deserialize_map(CountMapVisitor(PhantomData))
}

/// Total of the counts, or an error if it does not fit in a `u64`.
pub(super) fn checked_total<'a, E: de::Error>(
    counts: impl IntoIterator<Item = &'a u64>,
) -> Result<u64, E> {
    counts
        .into_iter()
        .try_fold(0u64, |acc, &c| acc.checked_add(c))
        .ok_or_else(|| E::custom("total count overflows u64"))
}
