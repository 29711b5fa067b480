//! [`ExactSum`]: an exact, order-independent accumulator of `f64` values.
//!
//! Every finite `f64` is an integer multiple of `2^-1074` with magnitude below
//! `2^1024`, i.e. an integer of at most 2098 bits in units of `2^-1074`. The
//! accumulator keeps the running sum as such an integer, spread over
//! [`LIMBS`] signed 64-bit limbs that each nominally hold one base-2^32 digit.
//! Adding a value touches three limbs and defers carries; the limbs are
//! normalized (carries propagated) at the latest every 2^20 additions, far
//! below the 2^30 additions an `i64` limb could absorb.
//!
//! Because the stored value is the exact mathematical sum, [`ExactSum::merge`]
//! is exactly commutative and associative, and everything derived from it
//! ([`ExactSum::to_f64`], the serialized form, equality) depends only on the
//! multiset of values added, never on their order or on how partial sums were
//! grouped.
//!
//! # Limits
//! * Exact while the magnitude of the sum stays below about 2^2248 units
//!   (2^1174): that is any sum of fewer than 2^150 finite values, even all
//!   equal to `f64::MAX` (one value needs at most 2098 bits, the limbs hold
//!   2240 bits plus 40 bits of headroom in the top limb). Beyond that bound
//!   (unreachable in practice) the sum turns into NaN instead of wrapping.
//!   Every non-NaN state serializes and parses back exactly.
//! * Non-finite inputs follow IEEE semantics instead of being summed: once a
//!   NaN was added (or both `+inf` and `-inf`), the sum reads as NaN; once
//!   only `+inf` (resp. `-inf`) was added it reads as `+inf` (`-inf`). The
//!   finite part is then irrelevant and is not serialized.
//! * The sign of zero is not tracked: an exact zero always reads as `+0.0`.
//!
//! # Serialized form
//! A JSON string: `"0"`, or the exact integer in units of `2^-1074` as
//! lowercase hex with optional minus sign, e.g. `"0x10000000000000"` for
//! `2^-1022`; or one of `"nan"`, `"inf"`, `"-inf"`. The form is canonical
//! (equal sums serialize identically). Parsing also accepts upper-case hex
//! digits and leading zeros, and rejects anything else with an error.

use super::bignum;
use serde::de::{self, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;
use std::str::FromStr;

/// Number of 64-bit limbs of an [`ExactSum`] (each holds a base-2^32 digit).
pub const LIMBS: usize = 70;
/// Index of the most significant limb, which carries the sign.
const TOP: usize = LIMBS - 1;
/// Digits of a magnitude: `TOP` regular digits plus the top limb split in two.
const MAG_DIGITS: usize = LIMBS + 1;
/// Normalize once the limbs may exceed this many multiples of 2^32.
const MAX_DIRT: u32 = 1 << 20;
/// Normalized top limbs beyond this magnitude turn the sum into NaN.
const TOP_LIMIT: i64 = 1 << 40;
/// Parsed top limbs must be below this (above any top limb of a non-NaN sum,
/// which is at most `TOP_LIMIT` plus a carry).
const PARSE_TOP_LIMIT: u64 = 1 << 41;

/// Non-finite state of an [`ExactSum`], combined with IEEE semantics.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Special {
    Finite,
    PosInf,
    NegInf,
    NaN,
}

impl Special {
    /// State contributed by one non-finite value.
    fn of(x: f64) -> Self {
        if x.is_nan() {
            Special::NaN
        } else if x > 0.0 {
            Special::PosInf
        } else {
            Special::NegInf
        }
    }

    /// IEEE addition of states (commutative and associative).
    fn combine(self, other: Self) -> Self {
        match (self, other) {
            (Special::Finite, s) | (s, Special::Finite) => s,
            (a, b) if a == b => a,
            _ => Special::NaN,
        }
    }

    /// The value a sum in this state reads as, if not finite.
    fn value(self) -> Option<f64> {
        match self {
            Special::Finite => None,
            Special::PosInf => Some(f64::INFINITY),
            Special::NegInf => Some(f64::NEG_INFINITY),
            Special::NaN => Some(f64::NAN),
        }
    }
}

/// Exact sum of `f64` values; see the [module documentation](self).
///
/// `add` and `merge` never allocate. The struct is about 570 bytes.
#[derive(Clone)]
pub struct ExactSum {
    /// Value = sum of `limbs[i] * 2^(32 i)`, in units of 2^-1074.
    limbs: [i64; LIMBS],
    /// Every limb below `TOP` has magnitude at most `dirt * 2^32`.
    dirt: u32,
    special: Special,
}

impl Default for ExactSum {
    fn default() -> Self {
        Self::new()
    }
}

impl ExactSum {
    /// An empty (zero) sum.
    pub const fn new() -> Self {
        ExactSum {
            limbs: [0; LIMBS],
            dirt: 1,
            special: Special::Finite,
        }
    }

    /// Adds `x` exactly. Non-finite values only update the IEEE state.
    #[inline]
    pub fn add(&mut self, x: f64) {
        let bits = x.to_bits();
        let biased = ((bits >> 52) & 0x7ff) as u32;
        if biased == 0x7ff {
            self.special = self.special.combine(Special::of(x));
            return;
        }
        let fraction = bits & ((1u64 << 52) - 1);
        // x = mantissa * 2^(shift - 1074)
        let (mantissa, shift) = match biased {
            0 => (fraction, 0),
            _ => (fraction | (1u64 << 52), biased - 1),
        };
        if mantissa == 0 {
            return;
        }
        if self.dirt >= MAX_DIRT {
            self.normalize();
            self.check_top();
        }
        self.dirt += 1;
        let wide = u128::from(mantissa) << (shift % 32);
        let i = (shift / 32) as usize; // <= 63, so i + 2 < TOP
        let digits = [
            (wide & 0xffff_ffff) as i64,
            ((wide >> 32) & 0xffff_ffff) as i64,
            (wide >> 64) as i64,
        ];
        // -1 for a negative value, else 0: `(d ^ sign) - sign` is `-d` or `d` without a branch.
        let sign = (bits as i64) >> 63;
        for (limb, d) in self.limbs[i..i + 3].iter_mut().zip(digits) {
            *limb += (d ^ sign) - sign;
        }
    }

    /// Adds the exact value of `other` to `self`.
    pub fn merge(&mut self, other: &ExactSum) {
        if self.dirt + other.dirt > MAX_DIRT {
            self.normalize();
            if other.dirt >= MAX_DIRT {
                let mut clean = other.clone();
                clean.normalize();
                self.add_limbs(&clean);
                return;
            }
        }
        self.add_limbs(other);
    }

    /// Limb-wise addition; requires `self.dirt + other.dirt <= MAX_DIRT`.
    fn add_limbs(&mut self, other: &ExactSum) {
        for (a, b) in self.limbs.iter_mut().zip(&other.limbs) {
            *a += *b;
        }
        self.dirt += other.dirt;
        self.special = self.special.combine(other.special);
        self.check_top();
    }

    /// Turns the sum into NaN if its top limb is out of range (|sum| of about
    /// 2^2248 units); keeps every limb far from `i64` overflow.
    fn check_top(&mut self) {
        if self.limbs[TOP].abs() > TOP_LIMIT {
            self.special = Special::NaN;
            self.limbs[TOP] = 0;
        }
    }

    /// Propagates carries: limbs below `TOP` end up in `[0, 2^32)`.
    fn normalize(&mut self) {
        let mut carry = 0i64;
        for limb in &mut self.limbs[..TOP] {
            let v = *limb + carry;
            *limb = v & 0xffff_ffff;
            carry = v >> 32;
        }
        self.limbs[TOP] += carry;
        self.dirt = 1;
    }

    /// Sign and magnitude (little-endian base-2^32 digits, in units of
    /// 2^-1074) of the finite part. Canonical: depends only on the value.
    pub(super) fn signed_magnitude(&self) -> (bool, [u32; MAG_DIGITS]) {
        let mut t = self.clone();
        t.normalize();
        let negative = t.limbs[TOP] < 0;
        if negative {
            t.limbs.iter_mut().for_each(|l| *l = -*l);
            t.normalize();
        }
        let mut mag = [0u32; MAG_DIGITS];
        for (m, &l) in mag.iter_mut().zip(&t.limbs[..TOP]) {
            *m = l as u32;
        }
        let top = t.limbs[TOP] as u64; // non-negative here
        mag[TOP] = top as u32;
        mag[TOP + 1] = (top >> 32) as u32;
        (negative, mag)
    }

    /// Whether no non-finite value was added (the sum is an exact number).
    pub fn is_finite(&self) -> bool {
        self.special == Special::Finite
    }

    /// Whether the sum is exactly zero (and finite).
    pub fn is_zero(&self) -> bool {
        self.is_finite() && self.signed_magnitude().1.iter().all(|&d| d == 0)
    }

    /// The sum rounded to the nearest `f64` (ties to even); `±inf` if its
    /// magnitude rounds to `2^1024` or more. An exact zero gives `+0.0`.
    pub fn to_f64(&self) -> f64 {
        if let Some(v) = self.special.value() {
            return v;
        }
        let (negative, mag) = self.signed_magnitude();
        let v = bignum::round_to_f64(&mag, -1074, false);
        if negative {
            -v
        } else {
            v
        }
    }

    /// The exact quotient `sum / divisor`, correctly rounded to the nearest
    /// `f64` (ties to even). Never returns `-0.0`. For `divisor == 0` this is
    /// `to_f64() / 0.0` (IEEE: `±inf`, or NaN for a zero sum).
    pub fn to_f64_div(&self, divisor: u64) -> f64 {
        if divisor == 0 {
            return self.to_f64() / 0.0;
        }
        if let Some(v) = self.special.value() {
            return v;
        }
        let (negative, mut mag) = self.signed_magnitude();
        bignum::shl1_in_place(&mut mag); // one extra bit for the rounding decision
        let remainder = bignum::div_small(&mut mag, divisor);
        let v = bignum::round_to_f64(&mag, -1075, remainder != 0);
        if negative && v != 0.0 {
            -v
        } else {
            v
        }
    }

    /// The sum as an unevaluated pair `hi + lo`: `hi = to_f64()` and `lo` is
    /// the rounded remainder (about 106 significant bits in total).
    pub fn to_f64_pair(&self) -> (f64, f64) {
        let hi = self.to_f64();
        if !hi.is_finite() {
            return (hi, 0.0);
        }
        let mut rest = self.clone();
        rest.add(-hi);
        (hi, rest.to_f64())
    }
}

impl PartialEq for ExactSum {
    /// Equality of the represented values (NaN states compare equal).
    fn eq(&self, other: &Self) -> bool {
        match (self.special, other.special) {
            (Special::Finite, Special::Finite) => {
                self.signed_magnitude() == other.signed_magnitude()
            }
            (a, b) => a == b,
        }
    }
}

impl Eq for ExactSum {}

impl fmt::Display for ExactSum {
    /// The canonical serialized form (see the module documentation).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.special {
            Special::NaN => return f.write_str("nan"),
            Special::PosInf => return f.write_str("inf"),
            Special::NegInf => return f.write_str("-inf"),
            Special::Finite => {}
        }
        let (negative, mag) = self.signed_magnitude();
        let Some(top) = mag.iter().rposition(|&d| d != 0) else {
            return f.write_str("0");
        };
        write!(f, "{}0x{:x}", if negative { "-" } else { "" }, mag[top])?;
        mag[..top]
            .iter()
            .rev()
            .try_for_each(|d| write!(f, "{d:08x}"))
    }
}

impl fmt::Debug for ExactSum {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "ExactSum({self} ~ {:e})", self.to_f64())
    }
}

/// Error returned when parsing a malformed [`ExactSum`] string.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("invalid exact sum: {0}")]
pub struct ParseExactSumError(&'static str);

/// Value of at most 16 ASCII hex digits (`None` if longer or not hex).
fn parse_hex(digits: &[u8]) -> Option<u64> {
    if digits.len() > 16 {
        return None;
    }
    digits.iter().try_fold(0u64, |acc, &b| {
        Some((acc << 4) | u64::from(char::from(b).to_digit(16)?))
    })
}

impl FromStr for ExactSum {
    type Err = ParseExactSumError;

    /// Parses the serialized form (see the module documentation).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let mut out = ExactSum::new();
        match s {
            "0" => return Ok(out),
            "nan" | "inf" | "-inf" => {
                out.special = match s {
                    "nan" => Special::NaN,
                    "inf" => Special::PosInf,
                    _ => Special::NegInf,
                };
                return Ok(out);
            }
            _ => {}
        }
        let (negative, body) = match s.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, s),
        };
        let hex = body.strip_prefix("0x").ok_or(ParseExactSumError(
            "expected \"0\", \"[-]0x<hex>\", \"nan\", \"inf\" or \"-inf\"",
        ))?;
        if hex.is_empty() || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
            return Err(ParseExactSumError("expected hex digits after \"0x\""));
        }
        // The low `TOP * 8` hex digits fill the regular limbs, the rest the top limb.
        let hex = hex.trim_start_matches('0').as_bytes();
        let (high, low) = hex.split_at(hex.len().saturating_sub(TOP * 8));
        let top = parse_hex(high).filter(|&t| t < PARSE_TOP_LIMIT);
        let top = top.ok_or(ParseExactSumError("magnitude too large"))?;
        out.limbs[TOP] = top as i64;
        for (limb, chunk) in out.limbs[..TOP].iter_mut().zip(low.rchunks(8)) {
            *limb = parse_hex(chunk).unwrap_or(0) as i64; // digits were checked above
        }
        if negative {
            out.limbs.iter_mut().for_each(|l| *l = -*l);
        }
        Ok(out)
    }
}

impl Serialize for ExactSum {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_str(self)
    }
}

/// Serde visitor parsing the string form.
struct ExactSumVisitor;

impl Visitor<'_> for ExactSumVisitor {
    type Value = ExactSum;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("an exact sum string such as \"-0x1a2b\", \"0\" or \"inf\"")
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<ExactSum, E> {
        v.parse().map_err(E::custom)
    }
}

impl<'de> Deserialize<'de> for ExactSum {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_str(ExactSumVisitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// xorshift64* pseudo-random generator for the tests.
    struct Rng(u64);

    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
        }

        /// Random finite f64 with a random sign and binary exponent in `[lo, hi]`.
        fn float(&mut self, lo: i64, hi: i64) -> f64 {
            let r = self.next();
            let e = lo + (r % ((hi - lo + 1) as u64)) as i64;
            let m = 1.0 + (self.next() >> 11) as f64 / (1u64 << 53) as f64;
            let v = bignum::scale_pow2(m, e);
            if r >> 63 == 1 {
                -v
            } else {
                v
            }
        }

        /// Random finite f64 from random bits.
        fn any_finite(&mut self) -> f64 {
            loop {
                let v = f64::from_bits(self.next());
                if v.is_finite() {
                    return v;
                }
            }
        }

        fn shuffle<T>(&mut self, v: &mut [T]) {
            for i in (1..v.len()).rev() {
                v.swap(i, (self.next() % (i as u64 + 1)) as usize);
            }
        }
    }

    fn sum_of(values: &[f64]) -> ExactSum {
        let mut s = ExactSum::new();
        values.iter().for_each(|&v| s.add(v));
        s
    }

    /// Merges chunk sums of `values` (chunk size `chunk`) as a balanced tree.
    fn tree_sum(values: &[f64], chunk: usize) -> ExactSum {
        let mut parts: Vec<ExactSum> = values.chunks(chunk).map(sum_of).collect();
        while parts.len() > 1 {
            let mut next = Vec::new();
            for pair in parts.chunks(2) {
                let mut s = pair[0].clone();
                if let Some(b) = pair.get(1) {
                    s.merge(b);
                }
                next.push(s);
            }
            parts = next;
        }
        parts.pop().unwrap_or_default()
    }

    #[test]
    fn cancellation_is_exact() {
        assert_eq!(sum_of(&[1e16, 1.0, -1e16]).to_f64(), 1.0);
        assert_eq!(sum_of(&[1e308, 1e-308, -1e308]).to_f64(), 1e-308);
        assert_eq!(sum_of(&[0.1, 0.2, -0.3]).to_f64(), 2f64.powi(-55)); // IEEE: 2^-54
        assert!(sum_of(&[0.5, -0.25, -0.25]).is_zero());
        assert!(!sum_of(&[f64::from_bits(1)]).is_zero());
    }

    #[test]
    fn order_and_grouping_do_not_matter() {
        let mut rng = Rng(42);
        let mut values: Vec<f64> = (0..6000).map(|_| rng.float(-80, 80)).collect();
        values.extend((0..200).map(|_| rng.any_finite()));
        let reference = sum_of(&values);
        let (ref_bits, ref_text) = (reference.to_f64().to_bits(), reference.to_string());
        for round in 0..6 {
            let mut v = values.clone();
            rng.shuffle(&mut v);
            if round == 0 {
                v.reverse();
            }
            for chunk in [1, 7, 100, 6200] {
                let s = tree_sum(&v, chunk);
                assert_eq!(s.to_f64().to_bits(), ref_bits);
                assert_eq!(s.to_string(), ref_text);
                assert_eq!(
                    serde_json::to_string(&s).unwrap(),
                    serde_json::to_string(&reference).unwrap()
                );
                assert_eq!(s, reference);
            }
        }
    }

    #[test]
    fn matches_i128_fixed_point_reference() {
        let mut rng = Rng(7);
        for _ in 0..20 {
            let units: Vec<i64> = (0..10_000)
                .map(|_| (rng.next() >> 13) as i64 - (1i64 << 50))
                .collect();
            let values: Vec<f64> = units.iter().map(|&u| u as f64 * 2f64.powi(-40)).collect();
            let exact: i128 = units.iter().map(|&u| i128::from(u)).sum();
            let s = sum_of(&values);
            assert_eq!(
                s.to_f64().to_bits(),
                (exact as f64 * 2f64.powi(-40)).to_bits()
            );
            // Serialized hex = exact * 2^(1074 - 40) = (exact * 4) followed by 258 hex zeros.
            let sign = if exact < 0 { "-" } else { "" };
            let expected = format!("{sign}0x{:x}{}", exact.unsigned_abs() * 4, "0".repeat(258));
            assert_eq!(
                s.to_string(),
                if exact == 0 {
                    "0".to_string()
                } else {
                    expected
                }
            );
        }
    }

    #[test]
    fn two_term_sums_are_correctly_rounded() {
        let mut rng = Rng(99);
        for i in 0..200_000 {
            let a = if i % 2 == 0 {
                rng.any_finite()
            } else {
                rng.float(-1074, 1023)
            };
            let e =
                ((a.abs().max(1e-300).log2()) as i64 - (rng.next() % 70) as i64).clamp(-1074, 1023);
            let b = if i % 3 == 0 {
                rng.any_finite()
            } else {
                rng.float(e, e)
            };
            let got = sum_of(&[a, b]).to_f64();
            assert!(got == a + b, "{a:e} + {b:e}: got {got:e}, IEEE {:e}", a + b);
            if got != 0.0 {
                assert_eq!(got.to_bits(), (a + b).to_bits());
            }
        }
        // Ties to even, at the top of the range and in the subnormals.
        assert_eq!(sum_of(&[2f64.powi(53), 1.0]).to_f64(), 2f64.powi(53));
        assert_eq!(sum_of(&[2f64.powi(53), 3.0]).to_f64(), 2f64.powi(53) + 4.0);
        assert_eq!(sum_of(&[f64::MAX, 2f64.powi(969)]).to_f64(), f64::MAX);
        assert_eq!(sum_of(&[f64::MAX, 2f64.powi(970)]).to_f64(), f64::INFINITY);
    }

    #[test]
    fn division_is_correctly_rounded() {
        let mut rng = Rng(3);
        for i in 0..100_000 {
            let x = if i % 2 == 0 {
                rng.any_finite()
            } else {
                rng.float(-1074, -1000)
            };
            let d = match i % 3 {
                0 => rng.next() % 1000 + 1,
                1 => rng.next() >> 11, // exactly representable as f64
                _ => 1u64 << (rng.next() % 53),
            }
            .max(1);
            let got = sum_of(&[x]).to_f64_div(d);
            let want = x / d as f64;
            assert!(got == want, "{x:e} / {d}: got {got:e}, want {want:e}");
        }
        assert_eq!(sum_of(&[1.0, 2.0]).to_f64_div(3), 1.0);
        assert_eq!(sum_of(&[f64::MAX, f64::MAX]).to_f64_div(2), f64::MAX);
        assert_eq!(sum_of(&[-f64::from_bits(1)]).to_f64_div(3).to_bits(), 0);
        assert!(ExactSum::new().to_f64_div(0).is_nan());
        assert_eq!(sum_of(&[-1.0]).to_f64_div(0), f64::NEG_INFINITY);
    }

    #[test]
    fn subnormals_are_exact() {
        let tiny = f64::from_bits(1);
        let s = sum_of(&vec![tiny; 1000]);
        assert_eq!(s.to_f64(), f64::from_bits(1000));
        assert_eq!(s.to_string(), "0x3e8");
        let mut t = sum_of(&[f64::MIN_POSITIVE, -tiny]);
        assert_eq!(t.to_f64(), f64::from_bits(f64::MIN_POSITIVE.to_bits() - 1));
        t.add(tiny);
        assert_eq!(t.to_f64(), f64::MIN_POSITIVE);
        assert!(sum_of(&[tiny, -tiny]).is_zero());
    }

    #[test]
    fn extremes_do_not_overflow() {
        assert_eq!(sum_of(&[f64::MAX, f64::MAX, -f64::MAX]).to_f64(), f64::MAX);
        assert_eq!(sum_of(&[f64::MAX, f64::MAX]).to_f64(), f64::INFINITY);
        assert_eq!(sum_of(&[-f64::MAX, -f64::MAX]).to_f64(), f64::NEG_INFINITY);
        // 2^64 copies of MAX (built by doubling) minus the same amount of MAX.
        let mut big = sum_of(&[f64::MAX]);
        for _ in 0..64 {
            big.merge(&big.clone());
        }
        assert_eq!(big.to_f64(), f64::INFINITY);
        let text = big.to_string();
        let back: ExactSum = text.parse().unwrap();
        assert_eq!(back, big);
        let mut neg = sum_of(&[-f64::MAX]);
        for _ in 0..64 {
            neg.merge(&neg.clone());
        }
        assert_eq!(neg.to_f64(), f64::NEG_INFINITY);
        big.merge(&neg);
        assert!(big.is_zero());
        big.add(1.5);
        assert_eq!(big.to_f64(), 1.5);
        // 2^150 copies of MAX are still exact and round-trip; 2^152 saturate to NaN.
        let mut huge = sum_of(&[-f64::MAX]);
        for _ in 0..150 {
            huge.merge(&huge.clone());
        }
        assert!(huge.is_finite());
        assert_eq!(huge.to_string().parse::<ExactSum>().unwrap(), huge);
        huge.merge(&huge.clone());
        huge.merge(&huge.clone());
        assert!(huge.to_f64().is_nan());
    }

    #[test]
    fn many_additions_trigger_normalization() {
        let mut s = ExactSum::new();
        let (a, b) = (f64::MAX, -f64::from_bits(0x7fe0_0000_0000_0001));
        for _ in 0..1_500_000 {
            s.add(a);
            s.add(b);
        }
        let unit = f64::MAX - 2f64.powi(1023) - 2f64.powi(971); // MAX - |b|
        assert_eq!(s.to_f64_div(1_500_000), unit);
        // Force both normalization paths of `merge` (a looser bound is valid).
        let mut m = s.clone();
        m.dirt = MAX_DIRT;
        m.merge(&s);
        assert_eq!(m.to_f64_div(3_000_000), unit);
        let mut dirty = s.clone();
        dirty.dirt = MAX_DIRT;
        m.merge(&dirty);
        assert_eq!(m.to_f64_div(4_500_000), unit);
    }

    #[test]
    fn pair_carries_the_remainder() {
        let (hi, lo) = sum_of(&[1.0, 1e-30, 1e-300]).to_f64_pair();
        assert_eq!((hi, lo), (1.0, 1e-30));
        assert_eq!(ExactSum::new().to_f64_pair(), (0.0, 0.0));
    }

    #[test]
    fn non_finite_values_follow_ieee() {
        let mut s = sum_of(&[1.0, f64::INFINITY]);
        assert_eq!(s.to_f64(), f64::INFINITY);
        assert_eq!(s.to_string(), "inf");
        assert!(!s.is_finite() && !s.is_zero());
        s.merge(&sum_of(&[f64::NEG_INFINITY]));
        assert!(s.to_f64().is_nan());
        assert_eq!(serde_json::to_string(&s).unwrap(), "\"nan\"");
        assert_eq!(sum_of(&[f64::NEG_INFINITY, 3.0]).to_string(), "-inf");
        for text in ["nan", "inf", "-inf"] {
            assert_eq!(text.parse::<ExactSum>().unwrap().to_string(), text);
        }
    }

    #[test]
    fn serde_round_trip_then_merge_matches_in_memory_merge() {
        let mut rng = Rng(11);
        let parts: Vec<ExactSum> = (0..5)
            .map(|_| sum_of(&(0..500).map(|_| rng.float(-1074, 1023)).collect::<Vec<_>>()))
            .collect();
        let mut direct = ExactSum::new();
        let mut via_json = ExactSum::new();
        for p in &parts {
            direct.merge(p);
            let json = serde_json::to_string(p).unwrap();
            let back: ExactSum = serde_json::from_str(&json).unwrap();
            assert_eq!(&back, p);
            assert_eq!(serde_json::to_string(&back).unwrap(), json);
            via_json.merge(&back);
        }
        assert_eq!(direct.to_string(), via_json.to_string());
        assert_eq!(serde_json::to_string(&ExactSum::new()).unwrap(), "\"0\"");
        assert_eq!(
            sum_of(&[-f64::MIN_POSITIVE]).to_string(),
            "-0x10000000000000"
        );
        assert_eq!(
            sum_of(&[1.0]).to_string(),
            format!("0x4{}", "0".repeat(268))
        );
        assert_eq!("-0x0".parse::<ExactSum>().unwrap(), ExactSum::new());
        assert_eq!("0x000ABC".parse::<ExactSum>().unwrap().to_string(), "0xabc");
    }

    #[test]
    fn malformed_strings_are_rejected() {
        let too_long = format!("0x2{}", "0".repeat(TOP * 8 + 10)); // top limb 2^41
        let longest = format!("-0x1{}", "f".repeat(TOP * 8 + 10));
        assert!(longest.parse::<ExactSum>().is_ok());
        for bad in [
            "",
            "-",
            "0x",
            "-0x",
            "x1",
            "1234",
            "+0x1",
            " 0x1",
            "0x1 ",
            "0x1g",
            "--0x1",
            "0X1",
            "-0",
            "nan1",
            "-nan",
            "Inf",
            "0x-1",
            "0x1.5",
            "0x\u{e9}",
            too_long.as_str(),
        ] {
            assert!(bad.parse::<ExactSum>().is_err(), "accepted {bad:?}");
            let json = serde_json::to_string(bad).unwrap();
            assert!(serde_json::from_str::<ExactSum>(&json).is_err());
        }
        for bad_json in ["5", "null", "[]", "{}", "\"0x1\" x"] {
            assert!(serde_json::from_str::<ExactSum>(bad_json).is_err());
        }
    }
}
