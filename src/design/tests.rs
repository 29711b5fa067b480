//! Unit tests of the designer's pieces; the contracts are in `tests/design.rs`.

use super::search::{finish, for_paper_rays};
use super::*;

fn sorted(mut v: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    v.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    v
}

/// The paper estimator's two triangles of `pts` are not degenerate (as the spec checks them).
fn triangles_ok(pts: &[[f64; 2]]) -> bool {
    let q = Targets::new(pts).unwrap().paper_rays();
    [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
        .iter()
        .all(|&(i, j, k)| {
            let (a, b, c) = (pts[i], pts[j], pts[k]);
            let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
            cross.abs() > 1e-9
        })
}

#[test]
fn repeated_corners_are_arranged_for_the_paper_estimator() {
    let c = [[-9.0, -9.0], [9.0, -9.0], [9.0, 9.0], [-9.0, 9.0]];
    let layouts: Vec<Vec<[f64; 2]>> = vec![
        // Two rays at each corner, and two corners doubled (angle order: repeats side by side).
        vec![c[0], c[0], c[1], c[1], c[2], c[2], c[3], c[3]],
        vec![c[1], c[1], c[2], c[2], c[3], c[0]],
        // Three distinct points, each of them the repeated one.
        vec![c[0], c[0], c[1], c[2]],
        vec![c[0], c[1], c[1], c[2]],
        vec![c[0], c[1], c[2], c[2], c[2]],
    ];
    for pts in layouts {
        let out = for_paper_rays(&pts);
        assert_eq!(
            sorted(out.clone()),
            sorted(pts.clone()),
            "{pts:?}: not the same points"
        );
        assert!(triangles_ok(&out), "{pts:?} -> {out:?}");
    }
    // Four distinct points in angle order stay as they are.
    assert_eq!(for_paper_rays(&c), c.to_vec());
}

#[test]
fn finish_rounds_within_the_square_and_orders_from_225_degrees() {
    let t = Targets::new(&[
        [8.99996, 1.0],
        [-3.00004, -8.99999],
        [-8.9, 8.9],
        [5.0, 5.00006],
    ])
    .unwrap();
    let out = finish(&t, 8.9999);
    assert_eq!(
        out.as_slice(),
        &[[-3.0, -8.9999], [8.9999, 1.0], [5.0, 5.0001], [-8.9, 8.9]]
    );
}

#[test]
fn criteria_names_round_trip_and_unknown_ones_are_refused() {
    for c in Criterion::ALL {
        assert_eq!(Criterion::parse(c.name()), Ok(c));
    }
    assert_eq!(
        Criterion::parse("f"),
        Err(DesignError::Criterion("f".into()))
    );
}
