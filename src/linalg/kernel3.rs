//! The fixed-size 3x3 kernel: faer 0.24's partial-pivoting LU and its triangular solves for
//! n = 3, written out operation by operation so that the factors and the solutions have faer's
//! bits (`tests/linalg.rs` checks them against faer itself on 10^5 matrices).
//!
//! What faer does for a 3x3 `lu_in_place` (`linalg/lu/partial_pivoting/factor.rs`, the unblocked
//! kernel, used up to 16 columns), column `k` = 0, 1 in turn:
//! 1. pivot: the first row `i >= k` with the largest `|a_ik|` (a strict `>` against a running
//!    maximum that starts at 0, so ties keep the upper row, NaN is never picked and an all-zero
//!    column keeps row `k`);
//! 2. swap rows `k` and the pivot's across all three columns (L's columns included);
//! 3. `l_ik = a_ik * (1 / a_kk)` below the pivot (a multiplication by the reciprocal, not a
//!    division);
//! 4. the rank-1 update `a_ij += l_ik * (-u_kj)` through `matmul` with alpha = -1, which lands in
//!    faer's `rank_update` (k = 0) and `matvec_colmajor` (k = 1): one `mul_add_e` per entry,
//!    a fused multiply-add on every SIMD level pulp dispatches to (x86-64-v3/v4, NEON) and a
//!    separate multiply and add on its scalar fallback.
//!
//! Column 2 has no row below its pivot, so it changes nothing. The kernel makes the same
//! run-time choice as faer: it asks pulp (through `faer::traits::pulp`, the copy faer uses) for
//! the instruction set once, and runs the fused variant inside pulp's dispatch, so `f64::mul_add`
//! is one FMA instruction there.
//!
//! faer's `solve_in_place_with_conj` for n = 3 permutes the rows of B, then runs its n <= 4 base
//! cases (`linalg/triangular_solve.rs`) with plain multiplies and adds (Rust never contracts them):
//! the unit-lower solve `y1 = x1 + (-l10) y0`, `y2 = x2 + (-l20) y0 + (-l21) y1`, and the upper
//! solve as the lower solve of the reversed matrix, with reciprocals of the pivots:
//! `z2 = y2 (1/u22)`, `z1 = y1 (1/u11) + ((-u12)(1/u11)) z2`,
//! `z0 = y0 (1/u00) + ((-u02)(1/u00)) z2 + ((-u01)(1/u00)) z1`.
//! [`solve_in_place`] repeats that order; [`super::Lu3::solve`] keeps its own substitution
//! (divisions by the pivots), as before the kernel.

use std::sync::OnceLock;

use faer::traits::pulp::Arch;

use super::{check_pivots, finite_or_overflow, scale_of, SingularPivot};

/// The instruction set faer's kernels run on, detected once (pulp's `Arch::new`, as faer's
/// `dispatch!` does on every call).
pub(super) fn arch() -> Arch {
    static ARCH: OnceLock<Arch> = OnceLock::new();
    *ARCH.get_or_init(Arch::new)
}

/// Whether faer fuses the multiply-adds of its LU update on this CPU (every SIMD level of pulp
/// does; its scalar fallback does not).
pub(super) fn faer_fuses() -> bool {
    !matches!(arch(), Arch::Scalar)
}

/// `a * b + c`, rounded once (`FUSED`) or twice, as pulp's `mul_add_e` on the dispatched level.
#[inline(always)]
pub(super) fn mul_add<const FUSED: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FUSED {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// faer's unblocked partial-pivoting LU of the column-major `a` (`a[r + 3 c]`), in place, without
/// checks; returns the row permutation (`perm[i]`: the original row of row `i`).
#[inline(always)]
fn factor_unchecked<const FUSED: bool>(a: &mut [f64; 9]) -> [usize; 3] {
    let mut perm = [0, 1, 2];
    for k in 0..2 {
        let (mut imax, mut max) = (k, 0.0);
        for i in k..3 {
            let v = a[i + 3 * k].abs();
            if v > max {
                (imax, max) = (i, v);
            }
        }
        if imax != k {
            for c in 0..3 {
                a.swap(k + 3 * c, imax + 3 * c);
            }
            perm.swap(k, imax);
        }
        let inv = 1.0 / a[4 * k];
        for i in k + 1..3 {
            a[i + 3 * k] *= inv;
        }
        for j in k + 1..3 {
            let neg_u = -a[k + 3 * j];
            for i in k + 1..3 {
                a[i + 3 * j] = mul_add::<FUSED>(a[i + 3 * k], neg_u, a[i + 3 * j]);
            }
        }
    }
    perm
}

/// Factors the column-major `a` in place (faer's bits) and checks the pivots of U as
/// `linalg::solve_in_place` does; returns the row permutation.
pub(super) fn factor(a: &mut [f64; 9]) -> Result<[usize; 3], SingularPivot> {
    factor_as(a, faer_fuses())
}

/// [`factor`] with the fusion chosen by the caller (the tests show that the choice matters).
pub(super) fn factor_as(a: &mut [f64; 9], fused: bool) -> Result<[usize; 3], SingularPivot> {
    let scale = scale_of(a)?;
    let perm = match arch() {
        _ if !fused => factor_unchecked::<false>(a),
        Arch::Scalar => factor_unchecked::<true>(a),
        simd => simd.dispatch(
            #[inline(always)]
            || factor_unchecked::<true>(a),
        ),
    };
    check_pivots([a[0], a[4], a[8]], scale)?;
    Ok(perm)
}

/// Solves `A X = B` for the column-major 3x3 `a` and `nrhs` right-hand sides in `b` (column-major
/// `3 x nrhs`) with faer's bits: [`factor`], then faer's row permutation and triangular solves.
/// On success `a` holds the factors and `b` the solution; a solution that is not finite is
/// reported as `linalg::solve_in_place` reports it.
pub(super) fn solve_in_place(a: &mut [f64; 9], b: &mut [f64]) -> Result<(), SingularPivot> {
    let perm = factor(a)?;
    let (l10, l20, l21) = (a[1], a[2], a[5]);
    let (inv00, inv11, inv22) = (1.0 / a[0], 1.0 / a[4], 1.0 / a[8]);
    let (c12, c02, c01) = (-a[7] * inv11, -a[6] * inv00, -a[3] * inv00);
    for x in b.chunks_exact_mut(3) {
        let (x0, x1, x2) = (x[perm[0]], x[perm[1]], x[perm[2]]);
        let y1 = x1 + -l10 * x0;
        let y2 = x2 + -l20 * x0 + -l21 * y1;
        let z2 = y2 * inv22;
        let z1 = y1 * inv11 + c12 * z2;
        let z0 = x0 * inv00 + c02 * z2 + c01 * z1;
        x.copy_from_slice(&[z0, z1, z2]);
    }
    finite_or_overflow(b, 3)
}
