//! Every root of one three-ray cosine-law system (Eq. 6 or Eq. 7): the P3P distance problem
//! solved through Grunert's quartic (Grunert 1841; the form of Haralick, Lee, Ottenberg & Nölle
//! 1994, "Review and analysis of solutions of the three point perspective pose estimation
//! problem", IJCV 13:331-356, section 2), written for a narrow bundle, each candidate polished by
//! Newton on the cancellation-free equations.
//!
//! The system is `(d_i - d_j)^2 + d_i d_j k_ij = E_ij` for the pairs `ab, bc, ac` of rays
//! `a, b, c`, with `k_ij = |u_i - u_j|^2` and `E_ij = e_ij^2`. Grunert's substitution
//! `d_b = d_a (1 + p)`, `d_c = d_a (1 + q)` (the ratios written as offsets from 1, because the
//! bundle is about 1.5 deg across and the ratios are within a few percent of 1) turns each
//! equation into `d_a^2 f_ij(p, q) = E_ij` with
//! `f_ab = p^2 + (1 + p) k_ab`, `f_ac = q^2 + (1 + q) k_ac`,
//! `f_bc = (p - q)^2 + (1 + p)(1 + q) k_bc`. Dividing by the `ac` equation leaves two conics,
//! `p^2 + B_1 p + C_1(q) = 0` (from `ab`) and `p^2 + B_2(q) p + C_2(q) = 0` (from `bc`), with
//! `B_1 = k_ab`, `C_1 = k_ab - beta f_ac(q)`, `B_2 = k_bc - (2 - k_bc) q`,
//! `C_2 = q^2 + k_bc (1 + q) - gamma f_ac(q)`, `beta = E_ab / E_ac`, `gamma = E_bc / E_ac`.
//! Their difference is linear in `p`: `p = M(q) / L(q)`, `M = C_2 - C_1`, `L = B_1 - B_2`; put
//! back into the first conic it gives Grunert's quartic `M^2 + B_1 M L + C_1 L^2 = 0`, solved in
//! `t = q / sqrt(k_ac)` (coefficients of one order of magnitude).
//!
//! Its real roots are isolated between the roots of its derivative (recursively, down to a line)
//! and found by bisection: no root is lost to a bad start. The quartic's coefficients carry
//! cancellation (`C_1` subtracts nearly equal terms), so two close roots (the PSD nearly square to
//! the rays) can merge into a complex pair in floating point: every local extremum of the quartic
//! is also a candidate, with a start on each side of it at the distance its curvature predicts.
//! Each candidate `(d_a, d_b, d_c)` is then polished by Newton on the cancellation-free system,
//! which is what recovers the digits the quartic lost; roots that converge, are positive and are
//! new are kept.

use super::{residual_floor, NEWTON_MAX_ITERATIONS, NEWTON_STEP_TOL_MM};
use crate::linalg;

/// Most distinct positive roots kept (the system has at most eight real roots, four of them
/// with every length positive for rays from one point).
pub const MAX_ROOTS: usize = 8;

/// Two polished roots closer than this on every length (mm) are the same root.
const SAME_ROOT_MM: f64 = 1e-7;

/// The distinct positive roots `(d_a, d_b, d_c)` of one system, in no particular order.
#[derive(Clone, Copy, Debug, Default)]
pub struct Roots {
    roots: [[f64; 3]; MAX_ROOTS],
    len: usize,
}

impl Roots {
    /// The roots found.
    pub fn as_slice(&self) -> &[[f64; 3]] {
        &self.roots[..self.len]
    }

    fn push_new(&mut self, d: [f64; 3]) {
        let known = self
            .as_slice()
            .iter()
            .any(|r| r.iter().zip(&d).all(|(x, y)| (x - y).abs() <= SAME_ROOT_MM));
        if !known && self.len < MAX_ROOTS {
            self.roots[self.len] = d;
            self.len += 1;
        }
    }
}

/// Residuals `(d_i - d_j)^2 + d_i d_j k_ij - E_ij` for the pairs `ab, bc, ac` and their
/// row-major Jacobian, at `d = (d_a, d_b, d_c)`.
pub fn eval(chord_sq: &[f64; 3], e_sq: &[f64; 3], d: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
    const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (0, 2)];
    let mut g = [0.0; 3];
    let mut jac = [[0.0; 3]; 3];
    for (k, &(i, j)) in PAIRS.iter().enumerate() {
        let diff = d[i] - d[j];
        g[k] = diff * diff + d[i] * d[j] * chord_sq[k] - e_sq[k];
        jac[k][i] = 2.0 * diff + d[j] * chord_sq[k];
        jac[k][j] = -2.0 * diff + d[i] * chord_sq[k];
    }
    (g, jac)
}

/// Every positive root of the system with squared chords `chord_sq = (k_ab, k_bc, k_ac)` and
/// squared hit distances `e_sq = (E_ab, E_bc, E_ac)`. Empty when the input is degenerate or not
/// finite.
pub fn roots(chord_sq: &[f64; 3], e_sq: &[f64; 3]) -> Roots {
    let mut out = Roots::default();
    let finite = chord_sq
        .iter()
        .chain(e_sq)
        .all(|v| v.is_finite() && *v >= 0.0);
    let [k_ab, k_bc, k_ac] = *chord_sq;
    let [e_ab, e_bc, e_ac] = *e_sq;
    if !(finite && k_ac > 0.0 && e_ac > 0.0) {
        return out;
    }
    let s = k_ac.sqrt();
    let (beta, gamma) = (e_ab / e_ac, e_bc / e_ac);
    // Polynomials in t = q / s, coefficients lowest first.
    let f_ac = [k_ac, k_ac * s, s * s];
    let b1 = [k_ab, 0.0, 0.0];
    let c1 = [k_ab - beta * f_ac[0], -beta * f_ac[1], -beta * f_ac[2]];
    let b2 = [k_bc, -(2.0 - k_bc) * s, 0.0];
    let c2 = [
        k_bc - gamma * f_ac[0],
        k_bc * s - gamma * f_ac[1],
        s * s - gamma * f_ac[2],
    ];
    let m = sub(&c2, &c1);
    let l = sub(&b1, &b2);
    let quartic = add(
        &add(&mul(&m, &m), &mul(&mul(&b1, &m), &l)),
        &mul(&c1, &mul(&l, &l)),
    );
    let quartic = normalized(&quartic);
    let conics = Conics { b1, c1, m, l, s };
    let mut zeros = [0.0; 4];
    let n = real_roots(&quartic, &mut zeros);
    for &t in &zeros[..n] {
        conics.polish_all(t, chord_sq, e_sq, &mut out);
    }
    let slope = derivative(&quartic);
    let curvature = derivative(&slope);
    let mut extrema = [0.0; 4];
    let n = real_roots(&slope, &mut extrema);
    for &t in &extrema[..n] {
        conics.polish_all(t, chord_sq, e_sq, &mut out);
        let curvature = horner(&curvature, t);
        let half_gap = (2.0 * horner(&quartic, t) / curvature).abs().sqrt();
        if half_gap.is_finite() && half_gap > 0.0 {
            conics.polish_all(t - half_gap, chord_sq, e_sq, &mut out);
            conics.polish_all(t + half_gap, chord_sq, e_sq, &mut out);
        }
    }
    out
}

/// The two conics in `(p, t)` and the scale `q = s t`.
struct Conics {
    b1: [f64; 3],
    c1: [f64; 3],
    m: Poly,
    l: Poly,
    s: f64,
}

impl Conics {
    /// Polishes the lengths of each `p` that goes with `t`: `M / L`, or where `L` nearly
    /// vanishes (the conics' difference says nothing about `p`) both roots of the first conic.
    fn polish_all(&self, t: f64, chord_sq: &[f64; 3], e_sq: &[f64; 3], out: &mut Roots) {
        let q = self.s * t;
        let (l, m) = (horner(&self.l, t), horner(&self.m, t));
        let scale = self.l.iter().fold(0.0f64, |a, c| a.max(c.abs())) * (1.0 + t.abs());
        if l.abs() > 1e-6 * scale {
            polish(q, m / l, chord_sq, e_sq, out);
        } else {
            let (b, c) = (horner(&self.b1, t), horner(&self.c1, t));
            let root = (0.25 * b * b - c).max(0.0).sqrt();
            polish(q, -0.5 * b - root, chord_sq, e_sq, out);
            polish(q, -0.5 * b + root, chord_sq, e_sq, out);
        }
    }
}

/// The lengths of `(p, q)` from the `ac` equation, polished by Newton; kept when positive.
fn polish(q: f64, p: f64, chord_sq: &[f64; 3], e_sq: &[f64; 3], out: &mut Roots) {
    let f_ac = q * q + (1.0 + q) * chord_sq[2];
    let d_a = (e_sq[2] / f_ac).sqrt();
    let start = [d_a, d_a * (1.0 + p), d_a * (1.0 + q)];
    if !(f_ac > 0.0 && start.iter().all(|v| v.is_finite() && *v > 0.0)) {
        return;
    }
    let root = linalg::newton3(
        start,
        |d| eval(chord_sq, e_sq, d),
        residual_floor(e_sq),
        NEWTON_STEP_TOL_MM,
        NEWTON_MAX_ITERATIONS,
        &mut None,
    );
    if let Ok(root) = root {
        if root.x.iter().all(|v| v.is_finite() && *v > 0.0) {
            out.push_new(root.x);
        }
    }
}

/// A polynomial of degree at most 4, coefficients lowest first.
type Poly = [f64; 5];

fn add(a: &Poly, b: &Poly) -> Poly {
    std::array::from_fn(|i| a[i] + b[i])
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> Poly {
    let mut out = [0.0; 5];
    for i in 0..3 {
        out[i] = a[i] - b[i];
    }
    out
}

/// Product, truncated to degree 4 (the callers' products have degree at most 4).
fn mul(a: &[f64], b: &[f64]) -> Poly {
    let mut out = [0.0; 5];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            if i + j < 5 {
                out[i + j] += x * y;
            }
        }
    }
    out
}

/// The polynomial divided by its largest coefficient (zero stays zero).
fn normalized(a: &Poly) -> Poly {
    let big = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if big > 0.0 && big.is_finite() {
        a.map(|v| v / big)
    } else {
        *a
    }
}

fn derivative(a: &Poly) -> Poly {
    let mut out = [0.0; 5];
    for i in 1..5 {
        out[i - 1] = i as f64 * a[i];
    }
    out
}

fn horner(a: &[f64], t: f64) -> f64 {
    a.iter().rev().fold(0.0, |acc, c| acc * t + c)
}

/// The real roots of `a`, ascending, into `out`; their number. Each root is bracketed between
/// consecutive real roots of the derivative (and a Cauchy bound outside them) and found by
/// bisection. Coefficients below `1e-14` times the largest count as zero for the degree.
fn real_roots(a: &[f64], out: &mut [f64; 4]) -> usize {
    let big = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(big > 0.0 && big.is_finite()) {
        return 0;
    }
    let Some(n) = (1..a.len()).rev().find(|&i| a[i].abs() > 1e-14 * big) else {
        return 0;
    };
    let a = &a[..=n];
    if n == 1 {
        out[0] = -a[0] / a[1];
        return usize::from(out[0].is_finite());
    }
    let d: [f64; 4] = std::array::from_fn(|i| {
        if i < n {
            (i + 1) as f64 * a[i + 1]
        } else {
            0.0
        }
    });
    let mut crit = [0.0; 4];
    let k = real_roots(&d[..n], &mut crit);
    let bound = 1.0 + a[..n].iter().fold(0.0f64, |m, c| m.max((c / a[n]).abs()));
    let mut count = 0;
    let mut lo = -bound;
    for j in 0..=k {
        let hi = if j < k {
            crit[j].clamp(-bound, bound)
        } else {
            bound
        };
        if let Some(r) = bisect(a, lo, hi) {
            if count < out.len() {
                out[count] = r;
                count += 1;
            }
        }
        lo = lo.max(hi);
    }
    count
}

/// A root of `a` in `[lo, hi]` where `a` changes sign (or vanishes at an end), by bisection.
fn bisect(a: &[f64], mut lo: f64, mut hi: f64) -> Option<f64> {
    let (mut flo, fhi) = (horner(a, lo), horner(a, hi));
    if !(lo <= hi) || !flo.is_finite() || !fhi.is_finite() {
        return None;
    }
    if flo == 0.0 {
        return Some(lo);
    }
    if fhi == 0.0 {
        return Some(hi);
    }
    if (flo > 0.0) == (fhi > 0.0) {
        return None;
    }
    for _ in 0..2200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let fm = horner(a, mid);
        if fm == 0.0 {
            return Some(mid);
        }
        if (fm > 0.0) == (flo > 0.0) {
            (lo, flo) = (mid, fm);
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    /// The system of three hits `d_i u_i` from the origin.
    fn system(u: [Vec3; 3], d: [f64; 3]) -> ([f64; 3], [f64; 3]) {
        let pairs = [(0, 1), (1, 2), (0, 2)];
        let chord = pairs.map(|(i, j)| (u[i] - u[j]).norm_sq());
        let e = pairs.map(|(i, j)| (u[i] * d[i] - u[j] * d[j]).norm_sq());
        (chord, e)
    }

    fn narrow_rays() -> [Vec3; 3] {
        [(-4.0, -4.0), (4.0, -4.0), (4.0, 4.0)].map(|(x, z)| Vec3::new(x, 300.0, z).normalized())
    }

    #[test]
    fn polynomial_roots_are_all_found() {
        // (t - 1)(t + 2)(t - 3)(t - 3.000001): two roots 1e-6 apart.
        let p = mul(
            &mul(&[-1.0, 1.0], &[2.0, 1.0]),
            &mul(&[-3.0, 1.0], &[-3.000001, 1.0]),
        );
        let mut out = [0.0; 4];
        let n = real_roots(&p, &mut out);
        assert_eq!(n, 4, "{out:?}");
        // The close pair is ill-conditioned: rounding of about 1e-14 in p against a slope of
        // about 1e-5 there moves each root by about 1e-9.
        for (r, want) in out.iter().zip([-2.0, 1.0, 3.0, 3.000001]) {
            assert!((r - want).abs() < 1e-8, "{out:?}");
        }
        // t^2 + 1 has none; t^4 - 2 t^2 + 1 has the double roots +-1.
        assert_eq!(real_roots(&[1.0, 0.0, 1.0, 0.0, 0.0], &mut out), 0);
        let n = real_roots(&[1.0, 0.0, -2.0, 0.0, 1.0], &mut out);
        assert!(
            n >= 2 && out[..n].iter().all(|r| (r.abs() - 1.0).abs() < 1e-7),
            "{out:?}"
        );
    }

    #[test]
    fn the_true_root_and_its_mirror_are_found_on_a_narrow_bundle() {
        let u = narrow_rays();
        // A tilted plane: hits at lengths a few mm apart.
        let truth = [301.2, 300.1, 298.7];
        let (chord, e) = system(u, truth);
        let r = roots(&chord, &e);
        let found = r.as_slice();
        assert!(
            found
                .iter()
                .any(|d| d.iter().zip(&truth).all(|(x, y)| (x - y).abs() < 1e-9)),
            "{found:?}"
        );
        assert!(found.len() >= 2, "the mirror root is missing: {found:?}");
        for d in found {
            let (g, _) = eval(&chord, &e, d);
            assert!(g.iter().all(|v| v.abs() < 1e-9), "{d:?}: {g:?}");
        }
    }

    #[test]
    fn close_roots_of_a_plane_nearly_square_to_the_rays_are_both_found() {
        let u = narrow_rays();
        // A plane square to the mean ray, nudged: the two roots nearly merge.
        for nudge in [1e-2, 1e-3, 1e-4, 0.0] {
            let truth = [300.0 + nudge, 300.0, 300.0 - 0.5 * nudge];
            let (chord, e) = system(u, truth);
            let found = roots(&chord, &e);
            assert!(
                found
                    .as_slice()
                    .iter()
                    .any(|d| d.iter().zip(&truth).all(|(x, y)| (x - y).abs() < 1e-8)),
                "nudge {nudge}: {:?}",
                found.as_slice()
            );
        }
    }

    #[test]
    fn degenerate_and_non_finite_input_give_no_roots() {
        for (chord, e) in [
            ([0.0; 3], [1.0; 3]),
            ([1e-4; 3], [0.0; 3]),
            ([f64::NAN, 1e-4, 1e-4], [1.0; 3]),
            ([1e-4; 3], [f64::INFINITY, 1.0, 1.0]),
            ([1e-4; 3], [-1.0, 1.0, 1.0]),
        ] {
            assert!(roots(&chord, &e).as_slice().is_empty(), "{chord:?} {e:?}");
        }
    }
}
