//! Minimal unsigned big-integer helpers used by the exact statistics.
//!
//! Numbers are little-endian slices of base-2^32 digits. Only the handful of
//! operations needed at *summary* time (conversion to `f64`, the exact
//! variance numerator) are provided; nothing here is on the per-sample path
//! except [`round_to_f64`], which works on a borrowed slice and never
//! allocates.

use std::cmp::Ordering;

/// Number of significant bits of `mag` (0 for zero).
pub(super) fn bit_len(mag: &[u32]) -> u64 {
    match mag.iter().rposition(|&d| d != 0) {
        Some(top) => 32 * top as u64 + u64::from(32 - mag[top].leading_zeros()),
        None => 0,
    }
}

/// Bit `pos` of `mag` (bits past the end are zero).
fn bit(mag: &[u32], pos: u64) -> bool {
    let digit = mag.get((pos / 32) as usize).copied().unwrap_or(0);
    (digit >> (pos % 32)) & 1 == 1
}

/// Whether any bit strictly below `pos` is set.
fn any_below(mag: &[u32], pos: u64) -> bool {
    let j = ((pos / 32) as usize).min(mag.len());
    let partial = match mag.get(j) {
        Some(&d) => d & ((1u32 << (pos % 32)) - 1) != 0,
        None => false,
    };
    partial || mag[..j].iter().any(|&d| d != 0)
}

/// The 64 bits of `mag` starting at bit `pos`.
fn extract_u64(mag: &[u32], pos: u64) -> u64 {
    let j = (pos / 32) as usize;
    let digit = |i: usize| u128::from(mag.get(i).copied().unwrap_or(0));
    let window = digit(j) | (digit(j + 1) << 32) | (digit(j + 2) << 64);
    (window >> (pos % 32)) as u64
}

/// Rounds `mag * 2^exp0 (+ sticky)` to the nearest `f64`, ties to even.
///
/// `sticky` says that the true value exceeds `mag * 2^exp0` by a positive
/// amount smaller than `2^exp0`; when it is set, the last place of the
/// result must lie above `2^exp0` (always true for `exp0 <= -1075`), so that
/// the rounding bit is a real bit of `mag`. Values of `2^1024` or more (after
/// rounding) give `+inf`. The result is never negative.
pub(super) fn round_to_f64(mag: &[u32], exp0: i64, sticky: bool) -> f64 {
    let len = bit_len(mag);
    if len == 0 {
        return 0.0;
    }
    let lead = len as i64 - 1 + exp0; // value lies in [2^lead, 2^(lead+1))
    let ulp = (lead - 52).max(-1074); // exponent of the result's last place
    if ulp > 971 {
        return f64::INFINITY;
    }
    if ulp < exp0 {
        // Fewer than 53 significant bits: exactly representable.
        debug_assert!(!sticky, "rounding bit below the given precision");
        let mantissa = extract_u64(mag, 0) << (exp0 - ulp);
        return f64::from_bits((((ulp + 1074) as u64) << 52) + mantissa);
    }
    let dropped = (ulp - exp0) as u64; // number of low bits rounded away
    debug_assert!(
        !sticky || dropped >= 1,
        "rounding bit below the given precision"
    );
    let mut mantissa = if dropped >= len {
        0
    } else {
        extract_u64(mag, dropped)
    };
    let round = dropped >= 1 && bit(mag, dropped - 1);
    let rest = sticky || (dropped >= 2 && any_below(mag, dropped - 1));
    if round && (rest || mantissa & 1 == 1) {
        mantissa += 1;
    }
    // Biased exponent field = ulp + 1075 for normals; the mantissa's hidden
    // bit (2^52) adds the missing 1, and a carry to 2^53 bumps the exponent.
    let bits = (((ulp + 1074) as u64) << 52) + mantissa;
    f64::from_bits(bits.min(f64::INFINITY.to_bits()))
}

/// Multiplies `x` by `2^e` (exact unless the result is subnormal or overflows).
pub(super) fn scale_pow2(mut x: f64, mut e: i64) -> f64 {
    let pow2 = |k: i64| f64::from_bits(((k + 1023) as u64) << 52);
    while e > 1000 {
        x *= pow2(1000);
        e -= 1000;
    }
    while e < -1000 {
        x *= pow2(-1000);
        e += 1000;
    }
    x * pow2(e)
}

/// Drops leading zero digits.
fn trimmed(mut v: Vec<u32>) -> Vec<u32> {
    while v.last() == Some(&0) {
        v.pop();
    }
    v
}

/// Product of two numbers.
pub(super) fn mul(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = vec![0u32; a.len() + b.len() + 1];
    for (i, &x) in a.iter().enumerate().filter(|&(_, &x)| x != 0) {
        let mut carry = 0u64;
        for (j, &y) in b.iter().enumerate() {
            let t = u64::from(x) * u64::from(y) + u64::from(out[i + j]) + carry;
            out[i + j] = t as u32;
            carry = t >> 32;
        }
        let mut k = i + b.len();
        while carry != 0 {
            let t = u64::from(out[k]) + carry;
            out[k] = t as u32;
            carry = t >> 32;
            k += 1;
        }
    }
    trimmed(out)
}

/// Product of a number and a `u64`.
pub(super) fn mul_small(a: &[u32], m: u64) -> Vec<u32> {
    mul(a, &[m as u32, (m >> 32) as u32])
}

/// `a << bits`.
pub(super) fn shl(a: &[u32], bits: u64) -> Vec<u32> {
    let (digits, rem) = ((bits / 32) as usize, bits % 32);
    let mut out = vec![0u32; digits + a.len() + 1];
    for (i, &d) in a.iter().enumerate() {
        let wide = u64::from(d) << rem;
        out[digits + i] |= wide as u32;
        out[digits + i + 1] |= (wide >> 32) as u32;
    }
    trimmed(out)
}

/// Compares two numbers (leading zero digits allowed).
pub(super) fn cmp(a: &[u32], b: &[u32]) -> Ordering {
    let (la, lb) = (bit_len(a), bit_len(b));
    if la != lb {
        return la.cmp(&lb);
    }
    let n = la.div_ceil(32) as usize;
    a[..n].iter().rev().cmp(b[..n].iter().rev())
}

/// `a - b`; requires `a >= b`.
pub(super) fn sub(a: &[u32], b: &[u32]) -> Vec<u32> {
    let mut out = a.to_vec();
    let mut borrow = 0i64;
    for (i, o) in out.iter_mut().enumerate() {
        let t = i64::from(*o) - i64::from(b.get(i).copied().unwrap_or(0)) - borrow;
        *o = t as u32; // low 32 bits of the two's-complement value
        borrow = i64::from(t < 0);
    }
    debug_assert_eq!(borrow, 0, "bignum::sub requires a >= b");
    trimmed(out)
}

/// Divides `a` in place by `d > 0`, returning the remainder.
pub(super) fn div_small(a: &mut [u32], d: u64) -> u64 {
    let d = u128::from(d);
    let mut rem = 0u128;
    for digit in a.iter_mut().rev() {
        let cur = (rem << 32) | u128::from(*digit);
        *digit = (cur / d) as u32;
        rem = cur % d;
    }
    rem as u64
}

/// Shifts `a` left by one bit in place; the top bit of the last digit must be clear.
pub(super) fn shl1_in_place(a: &mut [u32]) {
    let mut carry = 0u32;
    for digit in a.iter_mut() {
        let next = *digit >> 31;
        *digit = (*digit << 1) | carry;
        carry = next;
    }
    debug_assert_eq!(carry, 0);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn from_u128(v: u128) -> Vec<u32> {
        (0..4).map(|i| (v >> (32 * i)) as u32).collect()
    }

    #[test]
    fn round_matches_int_to_float_conversion() {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..20_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let v = (u128::from(s) << 64 | u128::from(s.rotate_left(17))) >> (s % 127);
            let got = round_to_f64(&from_u128(v), 0, false);
            assert_eq!(got.to_bits(), (v as f64).to_bits(), "v = {v}");
        }
    }

    #[test]
    fn arithmetic_matches_u128() {
        let (a, b) = (0xdead_beef_1234_5678_9abc_u128, 0x1_0000_ffff_0001_u128);
        assert_eq!(mul(&from_u128(a), &from_u128(b)), trimmed(from_u128(a * b)));
        assert_eq!(mul_small(&from_u128(a), 77), trimmed(from_u128(a * 77)));
        assert_eq!(shl(&from_u128(a), 19), trimmed(from_u128(a << 19)));
        assert_eq!(sub(&from_u128(a), &from_u128(b)), trimmed(from_u128(a - b)));
        assert_eq!(cmp(&from_u128(a), &from_u128(b)), Ordering::Greater);
        let mut q = from_u128(a);
        assert_eq!(u128::from(div_small(&mut q, 1_000_003)), a % 1_000_003);
        assert_eq!(trimmed(q), trimmed(from_u128(a / 1_000_003)));
        assert_eq!(scale_pow2(1.0, -1074), f64::from_bits(1));
        assert_eq!(scale_pow2(3.0, -1075), f64::from_bits(2)); // tie to even
        assert_eq!(scale_pow2(1.0, 1023), f64::MAX / (2.0 - f64::EPSILON));
        assert_eq!(round_to_f64(&[3], -1075, false), f64::from_bits(2));
        assert_eq!(round_to_f64(&[5], -1075, false), f64::from_bits(2));
        assert_eq!(round_to_f64(&[5], -1075, true), f64::from_bits(3));
    }
}
