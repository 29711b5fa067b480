//! Small dense linear solves on faer, without heap allocation.
//!
//! Every solve in a trial is tiny (3x3 Newton steps, Eq. 9's 3x3 system with three right-hand
//! sides, a 3x3 normal-equation system for the least-squares variant). They go through faer's
//! partial-pivoting LU (`faer::linalg::lu::partial_pivoting`) with `Par::Seq`, over column-major
//! buffers and a `MemStack` that live on the caller's stack, so a solve allocates nothing.
//! faer's LU reports no singular pivot, so [`solve_in_place`] checks the pivots of U itself.
//!
//! The benches compare faer against a hand-written 3x3 Gaussian elimination
//! (`benches/support/solve3_hand.rs`, also the reference of this module's tests).

use core::mem::MaybeUninit;

use faer::dyn_stack::MemStack;
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{Conj, MatMut, MatRef, Par};

/// Largest system order [`solve_in_place`] accepts.
pub const MAX_ORDER: usize = 8;

/// Relative pivot threshold: a pivot below `PIVOT_RTOL * max|A|` marks the matrix singular.
pub const PIVOT_RTOL: f64 = 1e-13;

/// A linear system that cannot be solved reliably.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error(
    "singular linear system: pivot {index} of U is {pivot:.3e}, below {PIVOT_RTOL:e} times the \
     largest entry {scale:.3e}"
)]
pub struct SingularPivot {
    /// Index of the first pivot of U that fell below the threshold (or was not finite).
    pub index: usize,
    /// Its absolute value.
    pub pivot: f64,
    /// The largest absolute entry of the matrix before factorization.
    pub scale: f64,
}

/// Solves `A X = B` in place for square `A` (`n x n`, column-major in `a`) and `nrhs` right-hand
/// sides (`n x nrhs`, column-major in `b`). On success `b` holds `X`; `a` holds the LU factors.
///
/// # Panics
/// Only on caller bugs: `n` of 0 or above [`MAX_ORDER`], or buffers of the wrong length.
pub fn solve_in_place(
    a: &mut [f64],
    n: usize,
    b: &mut [f64],
    nrhs: usize,
) -> Result<(), SingularPivot> {
    assert!(n > 0 && n <= MAX_ORDER && a.len() == n * n && b.len() == n * nrhs);
    let (perm, perm_inv) = factor_checked(a, n)?;
    let p = PermRef::new_checked(&perm[..n], &perm_inv[..n], n);
    // Scratch for the row permutation of B: n * nrhs values at most 8 x 8.
    let mut buf = [MaybeUninit::<u8>::uninit(); 1024];
    let stack = MemStack::new(&mut buf);
    let lu = MatRef::from_column_major_slice(a, n, n);
    let rhs = MatMut::from_column_major_slice_mut(b, n, nrhs);
    solve::solve_in_place_with_conj(lu, lu, p, Conj::No, rhs, Par::Seq, stack);
    if b.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SingularPivot {
            index: n - 1,
            pivot: f64::NAN,
            scale: f64::NAN,
        })
    }
}

/// Factors `a` (column-major `n x n`) in place with faer's partial-pivoting LU and checks the
/// pivots; returns the row permutation (`perm[i]` = original row of row i) and its inverse.
fn factor_checked(
    a: &mut [f64],
    n: usize,
) -> Result<([usize; MAX_ORDER], [usize; MAX_ORDER]), SingularPivot> {
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return Err(SingularPivot {
            index: 0,
            pivot: 0.0,
            scale,
        });
    }
    let mut perm = [0usize; MAX_ORDER];
    let mut perm_inv = [0usize; MAX_ORDER];
    let mut buf = [MaybeUninit::<u8>::uninit(); 256];
    let stack = MemStack::new(&mut buf);
    let mut lu = MatMut::from_column_major_slice_mut(a, n, n);
    factor::lu_in_place(
        lu.as_mut(),
        &mut perm[..n],
        &mut perm_inv[..n],
        Par::Seq,
        stack,
        Default::default(),
    );
    for i in 0..n {
        let pivot = lu[(i, i)].abs();
        if !(pivot > PIVOT_RTOL * scale) {
            return Err(SingularPivot {
                index: i,
                pivot,
                scale,
            });
        }
    }
    Ok((perm, perm_inv))
}

/// An `N x N` LU factorization by faer (partial pivoting, `Par::Seq`), factored once and kept to
/// solve many right-hand sides: a chord (simplified) Newton method reuses the factors of an earlier
/// Jacobian for several steps. `N` is at most [`MAX_ORDER`]; nothing is allocated (the factors live
/// in the value, which is `Copy`). [`LuFactors::factor`] then [`LuFactors::solve`] is
/// [`solve_in_place`] in two parts: the same pivot checks, the same faer calls, the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LuFactors<const N: usize> {
    /// L (unit lower, below the diagonal) and U (on and above it), column by column.
    lu: [[f64; N]; N],
    /// `perm[i]`: the original row of row `i`; `perm_inv` its inverse.
    perm: [usize; N],
    perm_inv: [usize; N],
}

impl<const N: usize> LuFactors<N> {
    /// Factors the column-major `a` (`a[j]` is column `j`) and checks every pivot of U against
    /// [`PIVOT_RTOL`] times the largest entry of `a`, as [`solve_in_place`] does.
    pub fn factor(a: &[[f64; N]; N]) -> Result<LuFactors<N>, SingularPivot> {
        const { assert!(N > 0 && N <= MAX_ORDER) };
        let mut lu = *a;
        let (perm, perm_inv) = factor_checked(lu.as_flattened_mut(), N)?;
        Ok(LuFactors {
            lu,
            perm: std::array::from_fn(|i| perm[i]),
            perm_inv: std::array::from_fn(|i| perm_inv[i]),
        })
    }

    /// Solves `A x = b` over the factors with faer's triangular solves. A result that is not
    /// finite (an overflow) is reported as [`solve_in_place`] reports it.
    pub fn solve(&self, b: &[f64; N]) -> Result<[f64; N], SingularPivot> {
        let mut x = *b;
        let p = PermRef::new_checked(&self.perm, &self.perm_inv, N);
        let mut buf = [MaybeUninit::<u8>::uninit(); 1024];
        let stack = MemStack::new(&mut buf);
        let lu = MatRef::from_column_major_slice(self.lu.as_flattened(), N, N);
        let rhs = MatMut::from_column_major_slice_mut(&mut x, N, 1);
        solve::solve_in_place_with_conj(lu, lu, p, Conj::No, rhs, Par::Seq, stack);
        if x.iter().all(|v| v.is_finite()) {
            Ok(x)
        } else {
            Err(SingularPivot {
                index: N - 1,
                pivot: f64::NAN,
                scale: f64::NAN,
            })
        }
    }
}

/// A 3x3 LU factorization by faer, kept to solve several right-hand sides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lu3 {
    lu: [f64; 9],
    perm: [usize; MAX_ORDER],
}

impl Lu3 {
    /// Factors the row-major `a` with faer (partial pivoting) and checks the pivots.
    pub fn factor(a: &[[f64; 3]; 3]) -> Result<Lu3, SingularPivot> {
        let mut lu = [
            a[0][0], a[1][0], a[2][0], a[0][1], a[1][1], a[2][1], a[0][2], a[1][2], a[2][2],
        ];
        let (perm, _) = factor_checked(&mut lu, 3)?;
        Ok(Lu3 { lu, perm })
    }

    /// Solves `A x = b` by substitution over the factors.
    pub fn solve(&self, b: [f64; 3]) -> [f64; 3] {
        let l = &self.lu;
        let y0 = b[self.perm[0]];
        let y1 = b[self.perm[1]] - l[1] * y0;
        let y2 = b[self.perm[2]] - l[2] * y0 - l[5] * y1;
        let x2 = y2 / l[8];
        let x1 = (y1 - l[7] * x2) / l[4];
        let x0 = (y0 - l[3] * x1 - l[6] * x2) / l[0];
        [x0, x1, x2]
    }
}

/// [`newton3`] keeps the LU factors of an earlier Jacobian while each step shrinks the residual by
/// at least this factor; otherwise it factors the current Jacobian (a Newton step).
pub const CHORD_CONTRACTION: f64 = 1e-2;

/// Why [`newton3`] stopped without a root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NewtonFailure {
    /// The Jacobian was singular at iteration `iteration`.
    Singular {
        /// 0-based iteration.
        iteration: usize,
    },
    /// No convergence within the iteration limit (or the iterate stopped being finite).
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Largest residual component at the end.
        residual: f64,
    },
}

/// A root found by [`newton3`], with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NewtonRoot {
    /// The root.
    pub x: [f64; 3],
    /// Iterations (residual evaluations).
    pub iterations: usize,
    /// LU factorizations (faer) used.
    pub factorizations: usize,
    /// Largest residual component at the root.
    pub residual: f64,
    /// The Jacobian at the root (row-major).
    pub jacobian: [[f64; 3]; 3],
}

/// Newton's method for three equations in three unknowns, starting from the LU factors of the
/// Jacobian in `lu` (those of a nearby earlier solve, e.g. the previous iteration of the
/// correction loop; `None` for a cold start) and leaving the last factors there. The factors are
/// reused while they work (a residual that shrank by less than [`CHORD_CONTRACTION`] since the
/// last step triggers a fresh factorization), so a stale factorization costs at most one extra
/// residual evaluation; from a warm start a solve costs one faer factorization and a few
/// substitutions. Stops when the residual is at most `residual_floor` (its rounding level) or a
/// step is at most `step_tol`.
pub fn newton3(
    x0: [f64; 3],
    mut eval: impl FnMut(&[f64; 3]) -> ([f64; 3], [[f64; 3]; 3]),
    residual_floor: f64,
    step_tol: f64,
    max_iterations: usize,
    lu: &mut Option<Lu3>,
) -> Result<NewtonRoot, NewtonFailure> {
    let mut x = x0;
    let mut factorizations = 0;
    let mut last_residual = f64::INFINITY;
    let mut residual = f64::INFINITY;
    for it in 0..max_iterations {
        let (f, jac) = eval(&x);
        residual = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if !residual.is_finite() {
            break;
        }
        if residual <= residual_floor {
            return Ok(NewtonRoot {
                x,
                iterations: it,
                factorizations,
                residual,
                jacobian: jac,
            });
        }
        // Keep the old factors only while they shrink the residual fast (else Newton is better).
        let current = match *lu {
            Some(l) if residual <= CHORD_CONTRACTION * last_residual => l,
            _ => {
                factorizations += 1;
                Lu3::factor(&jac).map_err(|_| NewtonFailure::Singular { iteration: it })?
            }
        };
        *lu = Some(current);
        let step = current.solve(f);
        let size = step.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..3 {
            x[k] -= step[k];
        }
        if !size.is_finite() {
            break;
        }
        if size <= step_tol {
            let (f, jacobian) = eval(&x);
            let residual = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            return Ok(NewtonRoot {
                x,
                iterations: it + 1,
                factorizations,
                residual,
                jacobian,
            });
        }
        last_residual = residual;
    }
    Err(NewtonFailure::NotConverged {
        iterations: max_iterations,
        residual,
    })
}

/// Solves the 3x3 system `A x = b` (row-major `a`): faer's LU, then substitution over the
/// factors (for n = 3 a plain substitution beats faer's general triangular solves); returns `x`.
pub fn solve3(a: &[[f64; 3]; 3], b: [f64; 3]) -> Result<[f64; 3], SingularPivot> {
    let x = Lu3::factor(a)?.solve(b);
    if x.iter().all(|v| v.is_finite()) {
        Ok(x)
    } else {
        Err(SingularPivot {
            index: 2,
            pivot: f64::NAN,
            scale: f64::NAN,
        })
    }
}

/// `A^T A` and `A^T B` for a tall `m x 3` matrix given by rows, for least squares by normal
/// equations (the matrices here are well conditioned: rows `[x, z, 1]` of PSD hits).
pub fn normal_equations3(rows: &[[f64; 3]], rhs: &[[f64; 3]]) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    let mut ata = [[0.0; 3]; 3];
    let mut atb = [[0.0; 3]; 3];
    for (r, b) in rows.iter().zip(rhs) {
        for i in 0..3 {
            for j in 0..3 {
                ata[i][j] += r[i] * r[j];
                atb[i][j] += r[i] * b[j];
            }
        }
    }
    (ata, atb)
}

/// A read-only view used in tests to check a solution: `A x` for row-major 3x3 `A`.
pub fn mul3(a: &[[f64; 3]; 3], x: [f64; 3]) -> [f64; 3] {
    let v = MatRef::from_row_major_slice(a.as_flattened(), 3, 3);
    let mut out = [0.0; 3];
    for (i, o) in out.iter_mut().enumerate() {
        *o = (0..3).map(|j| v[(i, j)] * x[j]).sum();
    }
    out
}

#[cfg(test)]
#[path = "../benches/support/solve3_hand.rs"]
mod solve3_hand;

#[cfg(test)]
mod tests {
    use super::solve3_hand::solve3_hand;
    use super::*;

    #[test]
    fn faer_and_hand_agree() {
        let a = [[2.0, 1.0, -1.0], [-3.0, -1.0, 2.0], [-2.0, 1.0, 2.0]];
        let b = [8.0, -11.0, -3.0];
        let x = solve3(&a, b).unwrap();
        let y = solve3_hand(&a, b).unwrap();
        let expect = [2.0, 3.0, -1.0];
        for i in 0..3 {
            assert!((x[i] - expect[i]).abs() < 1e-14, "{x:?}");
            assert!((y[i] - expect[i]).abs() < 1e-14, "{y:?}");
        }
        let r = mul3(&a, x);
        for i in 0..3 {
            assert!((r[i] - b[i]).abs() < 1e-13);
        }
    }

    #[test]
    fn lu3_matches_and_newton_converges() {
        let a = [[2.0, 1.0, -1.0], [-3.0, -1.0, 2.0], [-2.0, 1.0, 2.0]];
        let x = Lu3::factor(&a).unwrap().solve([8.0, -11.0, -3.0]);
        for (v, e) in x.iter().zip([2.0, 3.0, -1.0]) {
            assert!((v - e).abs() < 1e-14);
        }
        // x^2 = 2, y^3 = 3, x + y + z = 1.
        let f = |v: &[f64; 3]| {
            (
                [
                    v[0] * v[0] - 2.0,
                    v[1].powi(3) - 3.0,
                    v[0] + v[1] + v[2] - 1.0,
                ],
                [
                    [2.0 * v[0], 0.0, 0.0],
                    [0.0, 3.0 * v[1] * v[1], 0.0],
                    [1.0, 1.0, 1.0],
                ],
            )
        };
        let r = newton3([1.0, 1.0, 0.0], f, 1e-15, 1e-15, 50, &mut None).unwrap();
        assert!((r.x[0] - 2f64.sqrt()).abs() < 1e-14 && (r.x[1] - 3f64.cbrt()).abs() < 1e-14);
        assert!((r.x[2] - (1.0 - 2f64.sqrt() - 3f64.cbrt())).abs() < 1e-14);
        // From a warm start one factorization suffices.
        let warm = newton3([1.4143, 1.4423, -1.8566], f, 1e-15, 1e-15, 50, &mut None).unwrap();
        assert_eq!(warm.factorizations, 1, "{warm:?}");
        // A singular Jacobian is reported.
        let g = |v: &[f64; 3]| {
            (
                [v[0] - 1.0, 0.0 * v[1] + 1.0, v[2]],
                [[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]],
            )
        };
        assert_eq!(
            newton3([0.0; 3], g, 1e-15, 1e-15, 10, &mut None),
            Err(NewtonFailure::Singular { iteration: 0 })
        );
    }

    #[test]
    fn singular_is_reported() {
        let a = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [1.0, 0.0, 1.0]];
        let e = solve3(&a, [1.0, 2.0, 3.0]).unwrap_err();
        assert_eq!(e.index, 2);
        assert!(solve3_hand(&a, [1.0, 2.0, 3.0]).is_err());
        assert!(solve3(&[[0.0; 3]; 3], [1.0; 3]).is_err());
        assert!(solve3(
            &[[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            [1.0; 3]
        )
        .is_err());
    }

    /// A deterministic "random" matrix: entries in [-1, 1) from a linear congruential sequence.
    fn pseudo_random<const N: usize>(seed: u64) -> [[f64; N]; N] {
        let mut s = seed;
        std::array::from_fn(|_| {
            std::array::from_fn(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
            })
        })
    }

    #[test]
    fn lu_factors_match_solve_in_place() {
        for seed in 0..200 {
            let a = pseudo_random::<6>(seed);
            let b: [f64; 6] = std::array::from_fn(|i| (i as f64) - 2.5 + seed as f64 * 0.01);
            let lu = LuFactors::factor(&a).unwrap();
            let x = lu.solve(&b).unwrap();
            let (mut flat, mut x2) = (a.as_flattened().to_vec(), b);
            solve_in_place(&mut flat, 6, &mut x2, 1).unwrap();
            assert_eq!(x, x2, "seed {seed}: not solve_in_place's bits");
            for i in 0..6 {
                // A x = b
                let r: f64 = (0..6).map(|j| a[j][i] * x[j]).sum();
                assert!(
                    (r - b[i]).abs() < 1e-9,
                    "seed {seed} row {i}: {r} vs {}",
                    b[i]
                );
            }
            // Many right-hand sides from one factorization.
            let y = lu.solve(&[1.0; 6]).unwrap();
            assert_ne!(x, y);
        }
        // Other orders, including the largest.
        let a = pseudo_random::<8>(7);
        let x = LuFactors::factor(&a).unwrap().solve(&[1.0; 8]).unwrap();
        for i in 0..8 {
            let r: f64 = (0..8).map(|j| a[j][i] * x[j]).sum();
            assert!((r - 1.0).abs() < 1e-10);
        }
        let one = LuFactors::factor(&[[4.0]]).unwrap();
        assert_eq!(one.solve(&[2.0]), Ok([0.5]));
    }

    #[test]
    fn lu_factors_pivot_checks_agree_with_solve_in_place() {
        // Exactly singular, nearly singular (a pivot of 1e-15 relative), zero, non-finite.
        let mut near = pseudo_random::<6>(3);
        near[5] = near[4];
        near[5][0] += 1e-15;
        let mut singular = pseudo_random::<6>(4);
        singular[2] = singular[1].map(|v| 2.0 * v);
        let mut nan = pseudo_random::<6>(5);
        nan[3][3] = f64::NAN;
        let ok = pseudo_random::<6>(6);
        for (name, a) in [
            ("near", near),
            ("singular", singular),
            ("zero", [[0.0; 6]; 6]),
            ("nan", nan),
            ("ok", ok),
        ] {
            let ours = LuFactors::factor(&a).map(|_| ());
            let mut flat = a.as_flattened().to_vec();
            let theirs = solve_in_place(&mut flat, 6, &mut [1.0; 6], 1);
            match (ours, theirs) {
                (Ok(()), Ok(())) => assert_eq!(name, "ok"),
                (Err(e), Err(f)) => {
                    assert_ne!(name, "ok");
                    assert_eq!(e.index, f.index, "{name}");
                }
                (o, t) => panic!("{name}: LuFactors {o:?}, solve_in_place {t:?}"),
            }
        }
        // An overflowing solution is reported, not returned.
        let mut tiny = [[0.0; 2]; 2];
        tiny[0][0] = 1e-300;
        tiny[1][1] = 1e-300;
        let lu = LuFactors::factor(&tiny).unwrap();
        assert_eq!(lu.solve(&[1e300, 1.0]).unwrap_err().index, 1);
    }

    #[test]
    fn multiple_rhs() {
        let mut a = [4.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 2.0]; // symmetric, column-major
        let mut b = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        let a0 = a;
        solve_in_place(&mut a, 3, &mut b, 3).unwrap();
        // A * inv(A) = I
        for c in 0..3 {
            for r in 0..3 {
                let v: f64 = (0..3).map(|k| a0[r + 3 * k] * b[k + 3 * c]).sum();
                assert!((v - if r == c { 1.0 } else { 0.0 }).abs() < 1e-14);
            }
        }
    }
}
