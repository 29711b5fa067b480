//! `sin` and `cos` of one angle at once, inlined: the hot loops' trigonometry (the 3xPPRS's FK
//! evaluates three angles per Newton step, every pose conversion three more).
//!
//! The libm call (`f64::sin_cos`, glibc's `sincos`) costs about 110 instructions and a call that
//! the optimizer cannot see through; this is about 40, inlined. The method is fdlibm's (the
//! reference of most libms): within `pi/4` the minimax polynomials of fdlibm's `__kernel_sin` and
//! `__kernel_cos` directly; beyond, the argument reduced by the nearest multiple `k pi/2`, with
//! `pi/2` in two parts (Cody and Waite: the first of 33 bits, so that `k` times it and its
//! subtraction are exact for `|k| < 2^20`) and the reduced argument carried as a head and a tail
//! into the kernels; then the quadrant.
//! Beyond `|x| = 10^5` rad, and for NaN and infinities, it defers to libm. Its values agree with
//! libm's to within one ulp (the test below compares them on 10^6 arguments), which is what the
//! numbers of version 0.5.0 moved by where libm's were used before.

// The constants as fdlibm prints them (each rounds to the double it names), so that they can be
// checked against its sources.
#![allow(clippy::excessive_precision)]

/// `pi / 2`'s first 33 bits.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
/// `pi / 2 - PIO2_1`.
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11;
/// Largest `|x|` reduced here (`k * PIO2_1` is exact for `|k| < 2^20`).
const REDUCED_MAX: f64 = 1e5;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`, within one ulp of libm's (see the module docs).
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() <= std::f64::consts::FRAC_PI_4 {
        return (kernel_sin(x, 0.0), kernel_cos(x, 0.0));
    }
    if !(x.abs() <= REDUCED_MAX) {
        return x.sin_cos();
    }
    // x = k pi/2 + (y0 + y1): `k * PIO2_1` and `r` are exact, `y1` is the tail `y0` lost.
    let k = round_half_away(x * std::f64::consts::FRAC_2_PI);
    let r = x - k * PIO2_1;
    let w = k * PIO2_1T;
    let y0 = r - w;
    let y1 = (r - y0) - w;
    let (s, c) = (kernel_sin(y0, y1), kernel_cos(y0, y1));
    // `k` is an integer below 2^17 in magnitude: its low two bits pick the quadrant.
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `y.round()` (the nearest integer, halves away from zero, the sign of `y`) for `|y| < 2^51`,
/// inlined: `f64::round` is a libm call (x86-64 has no instruction for halves away from zero,
/// and `round` showed as 1% of a default run's instructions in callgrind). Adding and subtracting
/// `1.5 * 2^52` rounds to the nearest integer with halves to even, exactly; the difference `d`
/// from `y` is exact too, and tells the halves that went to even towards zero (`d = 0.5` with
/// `y > 0`, `d = -0.5` with `y < 0`), which move one further out.
#[inline(always)]
fn round_half_away(y: f64) -> f64 {
    const TO_INTEGER: f64 = 6_755_399_441_055_744.0;
    let n = (y + TO_INTEGER) - TO_INTEGER;
    let d = y - n;
    let rounded = if (d == 0.5 && y > 0.0) || (d == -0.5 && y < 0.0) {
        n + 2.0 * d
    } else {
        n
    };
    // A zero result takes `y`'s sign, as `round` gives it (`-0.3` rounds to `-0.0`).
    rounded.copysign(y)
}

/// `sin(x + y)` for `|x| <= pi/4` and a tail `|y|` below half an ulp of `x` (fdlibm's
/// `__kernel_sin`).
#[inline(always)]
fn kernel_sin(x: f64, y: f64) -> f64 {
    let z = x * x;
    let v = z * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    if y == 0.0 {
        x + v * (S1 + z * r)
    } else {
        x - ((z * (0.5 * y - v * r) - y) - v * S1)
    }
}

/// `cos(x + y)` for `|x| <= pi/4` and a tail `y` (fdlibm's `__kernel_cos`).
#[inline(always)]
fn kernel_cos(x: f64, y: f64) -> f64 {
    let z = x * x;
    let w = z * z;
    let r = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    w + (((1.0 - w) - hz) + (z * r - x * y))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in ulps between two finite doubles of the same sign, or of either sign near 0
    /// (by their positions in the ordered doubles).
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |v: f64| {
            let bits = v.to_bits() as i64;
            if bits < 0 {
                i64::MIN - bits
            } else {
                bits
            }
        };
        key(a).abs_diff(key(b))
    }

    /// Within one ulp of libm's values (each within one ulp of the exact value) wherever the
    /// value is not tiny; near a zero of sin or cos, within 1e-16 absolute (both are then the
    /// rounding of a value near 0 by different reductions).
    fn agrees(x: f64) {
        let (s, c) = sin_cos(x);
        let (ls, lc) = x.sin_cos();
        for (name, v, l) in [("sin", s, ls), ("cos", c, lc)] {
            let ok = if l.abs() >= 1e-3 {
                ulps(v, l) <= 1
            } else {
                (v - l).abs() <= 1e-16
            };
            assert!(ok, "{name}({x:e}): {v:e} against libm's {l:e}");
        }
    }

    #[test]
    fn agrees_with_libm_within_one_ulp() {
        // A fixed LCG, so that the arguments are the same on every run.
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..400_000 {
            agrees((next() - 0.5) * 4.0); // the angles of the mechanisms: within +-2 rad
        }
        for _ in 0..400_000 {
            agrees((next() - 0.5) * 200.0);
        }
        for _ in 0..200_000 {
            agrees((next() - 0.5) * 2.0 * REDUCED_MAX);
        }
        for x in [0.0, -0.0, 1e-300, -1e-20, 1e-8, std::f64::consts::FRAC_PI_4] {
            agrees(x);
        }
    }

    #[test]
    fn rounds_as_f64_round() {
        // Halves (ties either way), their neighbours, and 10^6 values of the reduction's range,
        // against `f64::round` bit for bit (|x| <= 1e5 rad makes |y| below 6.4e4).
        let mut cases = Vec::new();
        for k in -70_000i32..=70_000 {
            let half = f64::from(k) + 0.5;
            cases.extend([half, half.next_up(), half.next_down(), f64::from(k)]);
        }
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for _ in 0..1_000_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            cases.push((u * 2.0 - 1.0) * 1e5 * std::f64::consts::FRAC_2_PI);
        }
        cases.extend([
            0.49999999999999994,
            -0.49999999999999994,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
        ]);
        for y in cases {
            assert_eq!(
                round_half_away(y).to_bits(),
                y.round().to_bits(),
                "round of {y:e}"
            );
        }
    }

    #[test]
    fn exact_where_libm_is() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
        assert_eq!(sin_cos(1e300), 1e300f64.sin_cos());
    }
}
