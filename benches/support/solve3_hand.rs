//! A hand-written 3x3 Gaussian elimination with partial pivoting: the reference that faer's small
//! solves are benchmarked against (`benches/core.rs`) and checked against (`linalg`'s tests, which
//! include this file). It needs `SingularPivot` and `PIVOT_RTOL` of `losloc::linalg` in the
//! including module.

// As in the library: `!(a > b)` also rejects NaN; the loops follow the elimination's indices.
#![allow(clippy::neg_cmp_op_on_partial_ord, clippy::needless_range_loop)]

use super::{SingularPivot, PIVOT_RTOL};

/// Hand-written 3x3 Gaussian elimination with partial pivoting and the same pivot test as
/// `linalg::solve_in_place`: the reference that faer's small solves are benchmarked against.
pub fn solve3_hand(a: &[[f64; 3]; 3], b: [f64; 3]) -> Result<[f64; 3], SingularPivot> {
    let mut m = [
        [a[0][0], a[0][1], a[0][2], b[0]],
        [a[1][0], a[1][1], a[1][2], b[1]],
        [a[2][0], a[2][1], a[2][2], b[2]],
    ];
    let scale = a.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale.is_finite() && scale > 0.0) {
        return Err(SingularPivot {
            index: 0,
            pivot: 0.0,
            scale,
        });
    }
    for k in 0..3 {
        let p = (k..3)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .unwrap_or(k);
        m.swap(k, p);
        let pivot = m[k][k];
        if !(pivot.abs() > PIVOT_RTOL * scale) {
            return Err(SingularPivot {
                index: k,
                pivot: pivot.abs(),
                scale,
            });
        }
        for i in k + 1..3 {
            let f = m[i][k] / pivot;
            for j in k..4 {
                m[i][j] -= f * m[k][j];
            }
        }
    }
    let x2 = m[2][3] / m[2][2];
    let x1 = (m[1][3] - m[1][2] * x2) / m[1][1];
    let x0 = (m[0][3] - m[0][1] * x1 - m[0][2] * x2) / m[0][0];
    Ok([x0, x1, x2])
}
