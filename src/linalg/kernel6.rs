//! The fixed-size 6x6 kernel: faer 0.24's partial-pivoting LU and its triangular solves for
//! n = 6, written out operation by operation so that the factors and the solutions have faer's
//! bits (`tests/linalg.rs` checks them against faer itself). The `ml` fit's normal equations and
//! the hexapod's FK Newton are 6x6; for them faer's dispatch, views and general loops cost more
//! than the arithmetic.
//!
//! What faer does for n = 6:
//! - **LU** (`lu_in_place`, unblocked up to 16 columns): as the 3x3 kernel (`kernel3.rs`), column
//!   `k` = 0..4 in turn: the first row with the largest `|a_ik|` (strict `>`), the row swap across
//!   all columns, `l_ik = a_ik * (1 / a_kk)`, and the rank-1 update `a_ij = mul_add(l_ik, -u_kj,
//!   a_ij)` (`rank_update` for the 5x5 to 2x2 updates, `matvec_colmajor` for the last 1x1: one
//!   `mul_add_e` per entry either way, fused on every SIMD level pulp dispatches to).
//! - **Solve** (`solve_in_place_with_conj`): the row permutation of `b`, then the unit-lower and
//!   the upper triangular solves. Each splits 6 = 3 + 3 (`block_size(6)`): a 3x3 base case (plain
//!   multiplies and adds), the 3x3 block's `matvec_colmajor` (`x_i = mul_add(t_ij, -y_j, x_i)`,
//!   `j` ascending), the other 3x3 base case. The upper solve is the lower solve of the matrix
//!   with rows and columns reversed; its matvec, once faer turns the negative strides around,
//!   runs over the original columns 3, 4, 5 in that order.

use super::kernel3::{arch, faer_fuses, mul_add};
use super::{check_pivots, scale_of_wide, SingularPivot};
use faer::traits::pulp::Arch;

/// The column-major index of row `r`, column `c`.
const fn at(r: usize, c: usize) -> usize {
    r + 6 * c
}

/// faer's unblocked partial-pivoting LU of the column-major `a`, in place, without checks;
/// returns the row permutation (`perm[i]`: the original row of row `i`).
#[inline(always)]
fn factor_unchecked<const FUSED: bool>(a: &mut [f64; 36]) -> [usize; 6] {
    let mut perm = [0, 1, 2, 3, 4, 5];
    // Column by column, each step with its bounds known at compile time (unrolled).
    column_step::<0, FUSED>(a, &mut perm);
    column_step::<1, FUSED>(a, &mut perm);
    column_step::<2, FUSED>(a, &mut perm);
    column_step::<3, FUSED>(a, &mut perm);
    column_step::<4, FUSED>(a, &mut perm);
    perm
}

/// Step `K` of [`factor_unchecked`]: the pivot of column `K`, the row swap, L's column and the
/// rank-1 update of the trailing block.
#[inline(always)]
fn column_step<const K: usize, const FUSED: bool>(a: &mut [f64; 36], perm: &mut [usize; 6]) {
    let (mut imax, mut max) = (K, 0.0);
    for i in K..6 {
        let v = a[at(i, K)].abs();
        if v > max {
            (imax, max) = (i, v);
        }
    }
    if imax != K {
        for c in 0..6 {
            a.swap(at(K, c), at(imax, c));
        }
        perm.swap(K, imax);
    }
    let inv = 1.0 / a[at(K, K)];
    for i in K + 1..6 {
        a[at(i, K)] *= inv;
    }
    for j in K + 1..6 {
        let neg_u = -a[at(K, j)];
        for i in K + 1..6 {
            a[at(i, j)] = mul_add::<FUSED>(a[at(i, K)], neg_u, a[at(i, j)]);
        }
    }
}

/// faer's solve over the factors `lu` (column-major) and the row permutation `perm`, of one
/// right-hand side, without checks.
#[inline(always)]
fn solve_unchecked<const FUSED: bool>(lu: &[f64; 36], perm: &[usize; 6], b: &[f64; 6]) -> [f64; 6] {
    let l = |r, c| lu[at(r, c)];
    let mut x = perm.map(|p| b[p]);
    // Unit lower: the top 3x3 base case, the block's matvec, the bottom base case.
    x[1] += -l(1, 0) * x[0];
    x[2] = x[2] + -l(2, 0) * x[0] + -l(2, 1) * x[1];
    for j in 0..3 {
        let neg = -x[j];
        for i in 3..6 {
            x[i] = mul_add::<FUSED>(l(i, j), neg, x[i]);
        }
    }
    x[4] += -l(4, 3) * x[3];
    x[5] = x[5] + -l(5, 3) * x[3] + -l(5, 4) * x[4];
    // Upper, as the lower solve of the reversed matrix: rows 5, 4, 3 first.
    let (inv5, inv4, inv3) = (1.0 / l(5, 5), 1.0 / l(4, 4), 1.0 / l(3, 3));
    x[5] *= inv5;
    x[4] = x[4] * inv4 + (-l(4, 5) * inv4) * x[5];
    x[3] = x[3] * inv3 + (-l(3, 5) * inv3) * x[5] + (-l(3, 4) * inv3) * x[4];
    for j in 3..6 {
        let neg = -x[j];
        for i in 0..3 {
            x[i] = mul_add::<FUSED>(l(i, j), neg, x[i]);
        }
    }
    let (inv2, inv1, inv0) = (1.0 / l(2, 2), 1.0 / l(1, 1), 1.0 / l(0, 0));
    x[2] *= inv2;
    x[1] = x[1] * inv1 + (-l(1, 2) * inv1) * x[2];
    x[0] = x[0] * inv0 + (-l(0, 2) * inv0) * x[2] + (-l(0, 1) * inv0) * x[1];
    x
}

/// Factors the column-major `a` in place (faer's bits) and checks the pivots as
/// `linalg::solve_in_place` does; returns the row permutation. The scale is taken before the
/// factorization and the error of a zero or infinite matrix leaves `a` as it was, as faer's path.
pub(super) fn factor(a: &mut [f64; 36]) -> Result<[usize; 6], SingularPivot> {
    factor_as(a, faer_fuses())
}

/// [`factor`] with the fusion chosen by the caller (the tests show that the choice matters).
pub(super) fn factor_as(a: &mut [f64; 36], fused: bool) -> Result<[usize; 6], SingularPivot> {
    let scale = scale_of_wide(a)?;
    let perm = match arch() {
        _ if !fused => factor_unchecked::<false>(a),
        Arch::Scalar => factor_unchecked::<true>(a),
        simd => simd.dispatch(
            #[inline(always)]
            || factor_unchecked::<true>(a),
        ),
    };
    check_pivots((0..6).map(|i| a[at(i, i)]), scale)?;
    Ok(perm)
}

/// Solves over the factors of [`factor`] (faer's bits), one right-hand side; the caller checks
/// that the result is finite.
pub(super) fn solve(lu: &[f64; 36], perm: &[usize; 6], b: &[f64; 6]) -> [f64; 6] {
    match arch() {
        _ if !faer_fuses() => solve_unchecked::<false>(lu, perm, b),
        Arch::Scalar => solve_unchecked::<true>(lu, perm, b),
        simd => simd.dispatch(
            #[inline(always)]
            || solve_unchecked::<true>(lu, perm, b),
        ),
    }
}
