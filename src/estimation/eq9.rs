//! Eq. 9: the PSD frame from the hits and the ray lengths, `r_k1 x_Li + r_k3 z_Li + t_k = w_ik`
//! for each world axis `k`, from three hits or by least squares over every hit, then Eq. 10 for
//! the second column.

use super::*;

/// Eq. 9: `r_k1 x_Li + r_k3 z_Li + t_k = w_ik` for each world axis k, from three hits (rays 1-3
/// of the paper's four) or by least squares over every hit; then Eq. 10 for the second column.
/// With more than four rays the hits of the others lie where they meet the plane of the
/// least-squares fit to the four.
pub(super) fn solve_eq9(
    aim: &Aim,
    quad: &Quad,
    lengths_mm: &[f64; RAYS],
    r: &Readings,
    mode: Eq9Mode,
) -> Result<Isometry, EstimationError> {
    let quad_hits = [0, 1, 2, 3].map(|i| quad.directions[i] * lengths_mm[i]); // Eq. 4
    let quad_rows = aim.paper_rays.map(|i| [r[i][0], r[i][1], 1.0]);
    let (a, b) = match mode {
        Eq9Mode::ThreeHits => (
            [quad_rows[0], quad_rows[1], quad_rows[2]],
            [quad_hits[0].0, quad_hits[1].0, quad_hits[2].0],
        ),
        Eq9Mode::LeastSquares if aim.len() == RAYS => {
            linalg::normal_equations3(&quad_rows, &quad_hits.map(|h| h.0))
        }
        Eq9Mode::LeastSquares => {
            let (a4, b4) = linalg::normal_equations3(&quad_rows, &quad_hits.map(|h| h.0));
            let plane = eq9_solve(&a4, &b4)?;
            let n = plane.rot.column(1);
            let along = n.dot(plane.trans);
            let mut rows = [[0.0; 3]; crate::sensing::MAX_RAYS];
            let mut rhs = [[0.0; 3]; crate::sensing::MAX_RAYS];
            for (i, u) in aim.directions().iter().enumerate() {
                rows[i] = [r[i][0], r[i][1], 1.0];
                let q = aim.paper_rays.iter().position(|&k| k == i);
                rhs[i] = match q {
                    Some(q) => quad_hits[q].0,
                    None => (*u * (along / n.dot(*u))).0,
                };
            }
            linalg::normal_equations3(&rows[..aim.len()], &rhs[..aim.len()])
        }
    };
    eq9_solve(&a, &b)
}

/// Solves Eq. 9's 3x3 system `A X = B` (one column of `B` per world axis) and applies Eq. 10.
pub(super) fn eq9_solve(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> Result<Isometry, EstimationError> {
    // Column-major A and B for faer: A[i][j] at j*3+i.
    let mut am = [0.0; 9];
    let mut bm = [0.0; 9];
    for i in 0..3 {
        for j in 0..3 {
            am[j * 3 + i] = a[i][j];
            bm[j * 3 + i] = b[i][j];
        }
    }
    linalg::solve_in_place(&mut am, 3, &mut bm, 3).map_err(|_| EstimationError::SingularEq9)?;
    // Column k of the solution (world axis k) holds (r_k1, r_k3, t_k).
    let c1 = Vec3::new(bm[0], bm[3], bm[6]);
    let c3 = Vec3::new(bm[1], bm[4], bm[7]);
    let t = Vec3::new(bm[2], bm[5], bm[8]);
    let c2 = c3.cross(c1); // Eq. 10
    Ok(Isometry::new(Rot3::from_columns(c1, c2, c3), t))
}
