//! The chi-square survival function `P(X > x)`, `X ~ chi^2(k)`: the regularized upper incomplete
//! gamma function `Q(k / 2, x / 2)`, by its power series below `a + 1` and by Lentz's continued
//! fraction above (Numerical Recipes, 3rd ed., section 6.2; 200 terms reach 1e-15 for the
//! degrees of freedom of a calibration, up to about 10^5). Written here rather than taken from a
//! crate: forty lines against a dependency, and checked below against closed forms.

/// `ln Gamma(a)`, `a > 0` (Lanczos, g = 7, n = 9: about 1e-15 relative).
fn ln_gamma(a: f64) -> f64 {
    const G: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if a < 0.5 {
        let pi = std::f64::consts::PI;
        return (pi / (pi * a).sin()).ln() - ln_gamma(1.0 - a);
    }
    let x = a - 1.0;
    let t = x + 7.5;
    let sum = G[1..]
        .iter()
        .enumerate()
        .fold(G[0], |s, (i, g)| s + g / (x + i as f64 + 1.0));
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + sum.ln()
}

/// `Q(a, x)` for `x < a + 1`: `1 - P(a, x)` from P's series.
fn q_series(a: f64, x: f64) -> f64 {
    let (mut term, mut sum, mut n) = (1.0 / a, 1.0 / a, a);
    for _ in 0..10_000 {
        n += 1.0;
        term *= x / n;
        sum += term;
        if term.abs() < sum.abs() * 1e-16 {
            break;
        }
    }
    1.0 - sum * (-x + a * x.ln() - ln_gamma(a)).exp()
}

/// `Q(a, x)` for `x >= a + 1`: the continued fraction (modified Lentz).
fn q_fraction(a: f64, x: f64) -> f64 {
    let tiny = 1e-300;
    let mut b = x + 1.0 - a;
    let mut c = 1.0 / tiny;
    let mut d = 1.0 / b;
    let mut h = d;
    for i in 1..10_000 {
        let an = -(i as f64) * (i as f64 - a);
        b += 2.0;
        d = an * d + b;
        d = if d.abs() < tiny { tiny } else { d };
        c = b + an / c;
        c = if c.abs() < tiny { tiny } else { c };
        d = 1.0 / d;
        let delta = d * c;
        h *= delta;
        if (delta - 1.0).abs() < 1e-16 {
            break;
        }
    }
    (-x + a * x.ln() - ln_gamma(a)).exp() * h
}

/// `P(X > x)` for `X ~ chi^2(dof)`; 1 for `x <= 0`, NaN for `dof == 0`.
pub fn survival(dof: usize, x: f64) -> f64 {
    if dof == 0 {
        return f64::NAN;
    }
    if !(x > 0.0) {
        return 1.0;
    }
    let (a, h) = (dof as f64 / 2.0, x / 2.0);
    let q = if h < a + 1.0 {
        q_series(a, h)
    } else {
        q_fraction(a, h)
    };
    q.clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_forms() {
        // dof 2: exp(-x/2); dof 4: (1 + x/2) exp(-x/2); dof 1: erfc(sqrt(x/2)).
        for x in [0.01, 0.5, 1.0, 2.0, 3.0, 7.5, 20.0, 60.0] {
            let e = (-x / 2.0f64).exp();
            assert!(
                (survival(2, x) - e).abs() <= 1e-14 * e.max(1e-300) + 1e-15,
                "{x}"
            );
            let e4 = (1.0 + x / 2.0) * e;
            assert!((survival(4, x) - e4).abs() <= 1e-13 * e4 + 1e-15, "{x}");
        }
        // chi^2(1) at 3.841458820694124: 0.05; chi^2(10) at 18.307038053275146: 0.05.
        assert!((survival(1, 3.841_458_820_694_124) - 0.05).abs() < 1e-12);
        assert!((survival(10, 18.307_038_053_275_146) - 0.05).abs() < 1e-12);
        // A large dof: the median of chi^2(1000) is about 999.333.
        assert!((survival(1000, 999.333_4) - 0.5).abs() < 1e-4);
        assert_eq!(survival(3, 0.0), 1.0);
        assert!(survival(0, 1.0).is_nan());
        assert!((ln_gamma(5.0) - 24f64.ln()).abs() < 1e-13);
        assert!((ln_gamma(0.5) - std::f64::consts::PI.sqrt().ln()).abs() < 1e-13);
    }
}
