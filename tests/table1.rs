//! Table 1 of the paper: five noise-free iterations from home to (9, 306, -10, -5, 7, -2) with
//! eta = 0.02. The printed columns headed alpha, beta, gamma hold gamma, beta, alpha
//! (docs/model.md), i.e. exactly the order of losloc's offset vector.
#![allow(clippy::needless_range_loop)]

use losloc::actuation::Actuation;
use losloc::localization::{IterationRecord, LoopConfig, Outcome, TrialInput};
use losloc::mechanism::Kinematics;
use losloc::{Localizer, Pose};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Table 1 as printed (mm, mm, mm, deg, deg, deg).
const TABLE1: [[f64; 6]; 5] = [
    [
        0.186786, 0.123310, -0.227655, -0.116450, 0.149631, -0.048170,
    ],
    [
        -0.003732, -0.002465, 0.004540, 0.002320, -0.002989, 0.000959,
    ],
    [
        0.000075, 0.000049, -0.000091, -0.000047, 0.000060, -0.000019,
    ],
    [
        -0.000001, -0.000001, 0.000002, 0.000001, -0.000001, 0.000000,
    ],
    [0.000000, 0.000000, 0.000000, 0.000000, 0.000000, 0.000000],
];

fn table1_run() -> (Vec<IterationRecord>, losloc::TrialResult) {
    let mut loc = Localizer::paper();
    loc.actuation = Actuation {
        eta: 0.02,
        sigma_mm: 0.0,
    };
    loc.config = LoopConfig {
        max_iterations: 5,
        run_all: true,
        ..LoopConfig::default()
    };
    let home = loc.mechanism.home_pose();
    let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
    let mut rows = Vec::new();
    let input =
        TrialInput::new(&loc.mechanism, &home, &desired).expect("Table 1 poses are admissible");
    let (mut rng, mut sensing) = (ChaCha8Rng::seed_from_u64(0), ChaCha8Rng::seed_from_u64(1));
    let result = loc.trial(&input, &mut rng, &mut sensing, &mut rows);
    (rows, result)
}

#[test]
fn all_thirty_entries_match_the_paper() {
    let (rows, _) = table1_run();
    assert_eq!(rows.len(), 5);
    for (k, (row, printed)) in rows.iter().zip(TABLE1.iter()).enumerate() {
        for c in 0..6 {
            let diff = (row.offset[c] - printed[c]).abs();
            assert!(
                diff < 1e-6,
                "row {} column {}: losloc {:.9} paper {:.6}",
                k + 1,
                c,
                row.offset[c],
                printed[c]
            );
        }
    }
}

#[test]
fn successive_rows_shrink_by_minus_eta() {
    let (rows, _) = table1_run();
    for k in 0..4 {
        for c in 0..6 {
            let ratio = rows[k + 1].offset[c] / rows[k].offset[c];
            assert!(
                (ratio + 0.02).abs() < 0.01 * 0.02,
                "rows {}->{} column {c}: ratio {ratio}",
                k + 1,
                k + 2
            );
        }
    }
}

#[test]
fn converges_at_three_and_runs_all_five() {
    let (rows, result) = table1_run();
    assert_eq!(result.converged_at, Some(3));
    assert_eq!(result.outcome, Outcome::Converged { at: 3 });
    assert_eq!(result.iterations, 5);
    // The estimator is exact without noise: estimated equals true pose.
    for r in &rows {
        assert!(
            r.estimation_error.iter().all(|e| e.abs() < 1e-8),
            "{:?}",
            r.estimation_error
        );
    }
}
