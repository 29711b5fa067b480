//! Small dense linear solves without heap allocation: faer for the general ones, fixed-size
//! kernels for the 3x3 and 6x6 systems of a trial.
//!
//! **faer** (`faer::linalg::lu::partial_pivoting`, `Par::Seq`, column-major buffers and a
//! `MemStack` on the caller's stack) solves every other system: the 4x4 Levenberg-Marquardt step,
//! the Fisher-information inverse (6x6 with six right-hand sides), IPPE's 8x8. faer's LU reports
//! no singular pivot, so this module checks the pivots of U itself (below [`PIVOT_RTOL`] times the
//! largest entry, or not a number).
//!
//! **The 3x3 kernel** (`linalg/kernel3.rs`) serves [`Lu3`] (so [`newton3`]: the 3xPPRS FK and the
//! cosine-law Newton), [`solve3`] and [`solve_in_place`] with n = 3 (Eq. 9's system with three
//! right-hand sides, IPPE's translation). For n = 3 faer's dispatch, checks and general loops cost
//! more than the arithmetic (BENCHMARKS.md: `solve3/faer_lu` 147 ns against 40 ns by hand). The
//! kernel is faer's algorithm written out: the same pivots (first largest `|a|`, strict `>`), the
//! same row swaps, multiplication by the pivot's reciprocal, the rank-1 update with one fused
//! multiply-add per entry where faer fuses (pulp's run-time dispatch, which the kernel asks the
//! same way: fused on x86-64-v3/v4 and NEON, unfused on the scalar fallback), and faer's
//! triangular-solve order for [`solve_in_place`]. So it gives faer's bits, and the same
//! `SingularPivot` decisions: the golden summaries do not move.
//!
//! **The 6x6 kernel** (`linalg/kernel6.rs`) serves [`LuFactors<6>`](LuFactors) (the `ml` fit's
//! normal equations, the hexapod's FK Newton) and [`solve_in_place`] with n = 6 and one
//! right-hand side, the same way: faer's unblocked LU written out, and faer's triangular solves as
//! they run for n = 6 (two 3x3 base cases around a 3x3 block's multiply-add, for the lower and the
//! reversed upper triangle). With several right-hand sides faer's block product sums in another
//! order, so those systems stay with faer.
//!
//! **Tests.** `tests/linalg.rs` compares both kernels with faer live (faer's paths stay in
//! [`faer_reference`], hidden from the docs) on pseudo-random matrices of twelve families (2.4 *
//! 10^5 of 3x3, 6 * 10^4 of 6x6: several scales, huge-small mixes, subnormals, ties,
//! near-singular, rank-deficient, zero, NaN and infinite entries): factors, permutations,
//! solutions and errors equal bit for bit (NaN as NaN), and each kernel with the other fusion
//! choice differs from faer, so agreement is not an accident of the data. The benches time the
//! 3x3 kernel, faer and a hand-written 3x3 elimination (`benches/support/solve3_hand.rs`, also a
//! reference of this module's unit tests).

use core::mem::MaybeUninit;

use faer::dyn_stack::MemStack;
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::perm::PermRef;
use faer::{Conj, MatMut, MatRef, Par};

mod kernel3;
mod kernel6;
pub mod lm;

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
/// n = 3, and n = 6 with one right-hand side, run the fixed-size kernels, everything else faer;
/// all give faer's bits.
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
    match <&mut [f64; 9]>::try_from(&mut *a) {
        Ok(a3) if n == 3 => kernel3::solve_in_place(a3, b),
        _ if n == 6 && nrhs == 1 => solve_in_place6(a, b),
        _ => faer_solve_in_place(a, n, b, nrhs),
    }
}

/// [`solve_in_place`] for n = 6 and one right-hand side by the 6x6 kernel (faer's bits): the
/// factors into `a`, the solution into `b`. (With several right-hand sides faer's triangular
/// solves take its matrix product, which sums in another order: those stay with faer.)
fn solve_in_place6(a: &mut [f64], b: &mut [f64]) -> Result<(), SingularPivot> {
    let a6 = <&mut [f64; 36]>::try_from(a).expect("a 6x6 matrix");
    let perm = kernel6::factor(a6)?;
    for x in b.chunks_exact_mut(6) {
        let x6 = <&mut [f64; 6]>::try_from(x).expect("a column of 6");
        *x6 = kernel6::solve(a6, &perm, x6);
    }
    finite_or_overflow(b, 6)
}

/// [`solve_in_place`] through faer for every order (the kernels' reference for n = 3 and 6).
fn faer_solve_in_place(
    a: &mut [f64],
    n: usize,
    b: &mut [f64],
    nrhs: usize,
) -> Result<(), SingularPivot> {
    let mut perm = [0usize; MAX_ORDER];
    let mut perm_inv = [0usize; MAX_ORDER];
    factor_checked(a, n, &mut perm, &mut perm_inv)?;
    let p = PermRef::new_checked(&perm[..n], &perm_inv[..n], n);
    // Scratch for the row permutation of B: n * nrhs values at most 8 x 8.
    let mut buf = [MaybeUninit::<u8>::uninit(); 1024];
    let stack = MemStack::new(&mut buf);
    let lu = MatRef::from_column_major_slice(a, n, n);
    let rhs = MatMut::from_column_major_slice_mut(b, n, nrhs);
    solve::solve_in_place_with_conj(lu, lu, p, Conj::No, rhs, Par::Seq, stack);
    finite_or_overflow(b, n)
}

/// `Ok` when every value of a solution of order `n` is finite, else the error that reports an
/// overflow (the last pivot, its value and the scale unknown).
fn finite_or_overflow(values: &[f64], n: usize) -> Result<(), SingularPivot> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SingularPivot {
            index: n - 1,
            pivot: f64::NAN,
            scale: f64::NAN,
        })
    }
}

/// The largest absolute entry of `a` (NaN entries are skipped, as `f64::max` does), or the error
/// for a matrix that is zero or holds an infinity.
fn scale_of(a: &[f64]) -> Result<f64, SingularPivot> {
    checked_scale(a.iter().fold(0.0f64, |m, v| m.max(v.abs())))
}

/// [`scale_of`] with four running maxima instead of one (the general solves' matrices: 16 to 64
/// entries, where one chain of dependent maxima is most of the check's time). The same value: the
/// entries' absolute values are `+0.0` or above (or NaN, which `f64::max` skips on both sides), so
/// their largest is the same in any grouping.
fn scale_of_wide(a: &[f64]) -> Result<f64, SingularPivot> {
    let mut lanes = [0.0f64; 4];
    let chunks = a.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for (m, v) in lanes.iter_mut().zip(c) {
            *m = m.max(v.abs());
        }
    }
    for (m, v) in lanes.iter_mut().zip(rest) {
        *m = m.max(v.abs());
    }
    checked_scale(lanes[0].max(lanes[1]).max(lanes[2].max(lanes[3])))
}

/// `scale` when it is finite and positive, else the error of a matrix that is zero or holds an
/// infinity.
fn checked_scale(scale: f64) -> Result<f64, SingularPivot> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(SingularPivot {
            index: 0,
            pivot: 0.0,
            scale,
        })
    }
}

/// Checks the pivots of U (the diagonal, in order) against [`PIVOT_RTOL`] times `scale`: the first
/// that is below it or not a number is the error.
fn check_pivots(diagonal: impl IntoIterator<Item = f64>, scale: f64) -> Result<(), SingularPivot> {
    for (index, d) in diagonal.into_iter().enumerate() {
        let pivot = d.abs();
        if !(pivot > PIVOT_RTOL * scale) {
            return Err(SingularPivot {
                index,
                pivot,
                scale,
            });
        }
    }
    Ok(())
}

/// Factors `a` (column-major `n x n`) in place with faer's partial-pivoting LU and checks the
/// pivots; writes the row permutation (`perm[i]` = original row of row i) and its inverse into
/// the first `n` entries of `perm` and `perm_inv` (faer writes them in full before the pivots are
/// checked, so they hold a valid permutation on an error after the scale check too).
fn factor_checked(
    a: &mut [f64],
    n: usize,
    perm: &mut [usize],
    perm_inv: &mut [usize],
) -> Result<(), SingularPivot> {
    let scale = scale_of_wide(a)?;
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
    check_pivots((0..n).map(|i| lu[(i, i)]), scale)
}

/// An `N x N` LU factorization with faer's bits (partial pivoting: the 6x6 kernel for N = 6, faer
/// with `Par::Seq` for every other order), factored once and kept to
/// solve many right-hand sides: a chord (simplified) Newton method reuses the factors of an earlier
/// Jacobian for several steps. `N` is at most [`MAX_ORDER`]; nothing is allocated (the factors live
/// in the value, which is `Copy`). [`LuFactors::factor`] then [`LuFactors::solve`] is
/// [`solve_in_place`] in two parts: the same pivot checks, the same operations, the same bits.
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
        let mut f = LuFactors::default();
        f.refactor(a)?;
        Ok(f)
    }

    /// [`LuFactors::factor`] of `a` into `self`, whose buffers it reuses (the same operations,
    /// the same checks, the same bits; nothing is moved). On an error `self` holds no usable
    /// factors (a valid permutation, so solving over them is wrong but cannot fail otherwise).
    pub fn refactor(&mut self, a: &[[f64; N]; N]) -> Result<(), SingularPivot> {
        const { assert!(N > 0 && N <= MAX_ORDER) };
        self.lu = *a;
        if let Ok(a6) = <&mut [f64; 36]>::try_from(self.lu.as_flattened_mut()) {
            let perm = kernel6::factor(a6)?;
            for (i, &p) in perm.iter().enumerate() {
                self.perm[i] = p;
                self.perm_inv[p] = i;
            }
            return Ok(());
        }
        self.faer_refactor()
    }

    /// [`LuFactors::refactor`] through faer at every order (the 6x6 kernel's reference), of the
    /// matrix already in `self.lu`.
    fn faer_refactor(&mut self) -> Result<(), SingularPivot> {
        factor_checked(
            self.lu.as_flattened_mut(),
            N,
            &mut self.perm,
            &mut self.perm_inv,
        )
    }

    /// Solves `A x = b` over the factors with faer's triangular solves. A result that is not
    /// finite (an overflow) is reported as [`solve_in_place`] reports it.
    pub fn solve(&self, b: &[f64; N]) -> Result<[f64; N], SingularPivot> {
        let six = (
            <&[f64; 36]>::try_from(self.lu.as_flattened()),
            <&[usize; 6]>::try_from(&self.perm[..]),
            <&[f64; 6]>::try_from(&b[..]),
        );
        let mut x = *b;
        match six {
            (Ok(lu), Ok(perm), Ok(b6)) => x.copy_from_slice(&kernel6::solve(lu, perm, b6)),
            _ => self.faer_solve(&mut x),
        }
        finite_solution(x)
    }

    /// [`LuFactors::solve`]'s faer path, in place (the 6x6 kernel's reference).
    fn faer_solve(&self, x: &mut [f64; N]) {
        let p = PermRef::new_checked(&self.perm, &self.perm_inv, N);
        let mut buf = [MaybeUninit::<u8>::uninit(); 1024];
        let stack = MemStack::new(&mut buf);
        let lu = MatRef::from_column_major_slice(self.lu.as_flattened(), N, N);
        let rhs = MatMut::from_column_major_slice_mut(x, N, 1);
        solve::solve_in_place_with_conj(lu, lu, p, Conj::No, rhs, Par::Seq, stack);
    }
}

/// A solution of [`LuFactors::solve`], or its error when an entry is not finite (an overflow),
/// as [`solve_in_place`] reports it.
fn finite_solution<const N: usize>(x: [f64; N]) -> Result<[f64; N], SingularPivot> {
    finite_or_overflow(&x, N).map(|()| x)
}

impl<const N: usize> Default for LuFactors<N> {
    /// The factors of the identity (`L = U = I`, no row exchange).
    fn default() -> Self {
        LuFactors {
            lu: std::array::from_fn(|j| std::array::from_fn(|i| if i == j { 1.0 } else { 0.0 })),
            perm: std::array::from_fn(|i| i),
            perm_inv: std::array::from_fn(|i| i),
        }
    }
}

/// A 3x3 LU factorization by the fixed-size kernel (faer's operations, faer's bits), kept to
/// solve several right-hand sides.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lu3 {
    /// L (unit lower, below the diagonal) and U, column-major, as faer leaves them.
    lu: [f64; 9],
    /// `perm[i]`: the original row of row `i`.
    perm: [usize; 3],
}

impl Lu3 {
    /// Factors the row-major `a` (partial pivoting, faer's operations) and checks the pivots.
    pub fn factor(a: &[[f64; 3]; 3]) -> Result<Lu3, SingularPivot> {
        let mut lu = column_major3(a);
        let perm = kernel3::factor(&mut lu)?;
        Ok(Lu3 { lu, perm })
    }

    /// The factors (column-major L and U) and the row permutation, for the tests against faer.
    #[doc(hidden)]
    pub fn factors(&self) -> ([f64; 9], [usize; 3]) {
        (self.lu, self.perm)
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
    /// LU factorizations ([`Lu3::factor`]) used.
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
/// residual evaluation; from a warm start a solve costs one 3x3 factorization and a few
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
        residual = max_abs(&f);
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
            let residual = max_abs(&f);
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

/// The largest `|v_i|`, NaN when any `v_i` is NaN (`f64::max` alone would skip it, and a residual
/// with a NaN component would pass for converged).
fn max_abs(v: &[f64; 3]) -> f64 {
    if v.iter().any(|x| x.is_nan()) {
        return f64::NAN;
    }
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Solves the 3x3 system `A x = b` (row-major `a`): [`Lu3::factor`] (the kernel, faer's bits),
/// then [`Lu3::solve`]'s substitution over the factors; returns `x`.
pub fn solve3(a: &[[f64; 3]; 3], b: [f64; 3]) -> Result<[f64; 3], SingularPivot> {
    finite3(Lu3::factor(a)?.solve(b))
}

/// `x`, or the error [`solve3`] reports for a solution that is not finite (an overflow).
fn finite3(x: [f64; 3]) -> Result<[f64; 3], SingularPivot> {
    finite_or_overflow(&x, 3).map(|()| x)
}

/// Column-major copy of the row-major 3x3 `a`.
fn column_major3(a: &[[f64; 3]; 3]) -> [f64; 9] {
    [
        a[0][0], a[1][0], a[2][0], a[0][1], a[1][1], a[2][1], a[0][2], a[1][2], a[2][2],
    ]
}

/// faer's own paths for the 3x3 systems that the kernel now solves, kept so that the tests
/// compare the kernel with faer live (never with stored numbers) and the benches time both. Not
/// part of the interface.
#[doc(hidden)]
pub mod faer_reference {
    use super::{
        column_major3, factor_checked, faer_solve_in_place, finite3, finite_solution, kernel3,
        kernel6, Lu3, LuFactors, SingularPivot,
    };

    /// [`LuFactors::factor`] through faer's `lu_in_place` at every order (the 6x6 kernel's
    /// reference): the same scale and pivot checks.
    pub fn lu_factors<const N: usize>(a: &[[f64; N]; N]) -> Result<LuFactors<N>, SingularPivot> {
        let mut f = LuFactors {
            lu: *a,
            ..LuFactors::default()
        };
        f.faer_refactor()?;
        Ok(f)
    }

    /// [`LuFactors::solve`] through faer's triangular solves at every order.
    pub fn lu_factors_solve<const N: usize>(
        f: &LuFactors<N>,
        b: &[f64; N],
    ) -> Result<[f64; N], SingularPivot> {
        let mut x = *b;
        f.faer_solve(&mut x);
        finite_solution(x)
    }

    /// The factors (column by column), the row permutation and its inverse, to compare bit for
    /// bit.
    pub fn lu_factors_parts<const N: usize>(
        f: &LuFactors<N>,
    ) -> (&[[f64; N]; N], &[usize; N], &[usize; N]) {
        (&f.lu, &f.perm, &f.perm_inv)
    }

    /// The 6x6 kernel's factorization of the column-major `a` with the other fusion of the
    /// update than faer's on this CPU: not faer's bits (the tests show it), so that agreement
    /// with faer is evidence of the same operations.
    pub fn lu6_factor_other_fusion(
        a: &[[f64; 6]; 6],
    ) -> Result<([f64; 36], [usize; 6]), SingularPivot> {
        let mut lu: [f64; 36] = std::array::from_fn(|k| a[k / 6][k % 6]);
        let perm = kernel6::factor_as(&mut lu, !kernel3::faer_fuses())?;
        Ok((lu, perm))
    }

    /// [`Lu3::factor`] through faer's `lu_in_place`: the factors (column-major) and the row
    /// permutation, after the same pivot checks.
    pub fn lu3_factor(a: &[[f64; 3]; 3]) -> Result<([f64; 9], [usize; 3]), SingularPivot> {
        let mut lu = column_major3(a);
        let (mut perm, mut perm_inv) = ([0usize; 3], [0usize; 3]);
        factor_checked(&mut lu, 3, &mut perm, &mut perm_inv)?;
        Ok((lu, perm))
    }

    /// The kernel's [`Lu3::factor`] with the other fusion of the update than faer's on this CPU
    /// (unfused where faer fuses): the tests show that it is not faer's bits, so that agreement
    /// with faer is evidence of the same operations.
    pub fn lu3_factor_other_fusion(
        a: &[[f64; 3]; 3],
    ) -> Result<([f64; 9], [usize; 3]), SingularPivot> {
        let mut lu = column_major3(a);
        let perm = kernel3::factor_as(&mut lu, !kernel3::faer_fuses())?;
        Ok((lu, perm))
    }

    /// Whether faer's LU update fuses its multiply-adds on this CPU (pulp's dispatch).
    pub fn fuses() -> bool {
        kernel3::faer_fuses()
    }

    /// [`super::solve3`] with faer's factors and [`Lu3::solve`]'s substitution (the path before
    /// the kernel).
    pub fn solve3(a: &[[f64; 3]; 3], b: [f64; 3]) -> Result<[f64; 3], SingularPivot> {
        let (lu, perm) = lu3_factor(a)?;
        finite3(Lu3 { lu, perm }.solve(b))
    }

    /// [`super::solve_in_place`] through faer at every order, n = 3 included.
    pub fn solve_in_place(
        a: &mut [f64],
        n: usize,
        b: &mut [f64],
        nrhs: usize,
    ) -> Result<(), SingularPivot> {
        assert!(n > 0 && n <= super::MAX_ORDER && a.len() == n * n && b.len() == n * nrhs);
        faer_solve_in_place(a, n, b, nrhs)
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
#[path = "../../benches/support/solve3_hand.rs"]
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
        // A residual with a NaN component is not a root (f64::max would skip the NaN).
        let h = |_: &[f64; 3]| {
            (
                [0.0, f64::NAN, 0.0],
                [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
            )
        };
        assert!(matches!(
            newton3([0.0; 3], h, 1e-15, 1e-15, 10, &mut None),
            Err(NewtonFailure::NotConverged { .. })
        ));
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
    fn the_wide_scale_is_the_scale() {
        // Every length of a general solve's matrix, entries of every kind: signed zeros,
        // subnormals, NaN, infinities, ties and ordinary values, bit for bit and error for error.
        let kinds = [
            0.0,
            -0.0,
            f64::MIN_POSITIVE / 8.0,
            -3.5,
            3.5,
            1e300,
            -1e-300,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.25,
        ];
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut errors = 0;
        for trial in 0..20_000 {
            let len = 1 + trial % 64;
            let a: Vec<f64> = (0..len)
                .map(|_| {
                    let r = next();
                    if r % 3 == 0 {
                        kinds[(r >> 8) as usize % kinds.len()]
                    } else {
                        ((r >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10f64.powi((r % 7) as i32)
                    }
                })
                .collect();
            let (one, wide) = (scale_of(&a), scale_of_wide(&a));
            match (one, wide) {
                (Ok(x), Ok(y)) => assert_eq!(x.to_bits(), y.to_bits(), "{a:?}"),
                (Err(x), Err(y)) => {
                    assert_eq!(x.scale.to_bits(), y.scale.to_bits(), "{a:?}");
                    errors += 1;
                }
                _ => panic!("{a:?}: {one:?} against {wide:?}"),
            }
        }
        assert!(
            errors > 100,
            "only {errors} matrices rejected: the errors went untested"
        );
    }

    #[test]
    fn refactoring_over_earlier_factors_is_factoring_afresh() {
        let mut lu = LuFactors::<6>::default();
        assert_eq!(
            lu.solve(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
            Ok([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
        );
        let mut singular = pseudo_random::<6>(4);
        singular[2] = singular[1].map(|v| 2.0 * v);
        for seed in 0..50 {
            let a = pseudo_random::<6>(seed);
            lu.refactor(&a).unwrap();
            assert_eq!(lu, LuFactors::factor(&a).unwrap(), "seed {seed}");
            // An error leaves no factors to use, and the next factorization is whole again.
            assert_eq!(
                lu.refactor(&singular),
                LuFactors::factor(&singular).map(|_| ())
            );
            assert!(lu.refactor(&[[0.0; 6]; 6]).is_err());
        }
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
