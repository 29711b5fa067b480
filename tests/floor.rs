//! The floor (`benches/support/floor.rs`, issue 13's speed reference) is the library's trial:
//! on the noisy Table 1 case, trial for trial on the same streams, the same outcome, the same
//! measurements and the same final offset as `Localizer::trial`.

#[path = "../benches/support/floor.rs"]
mod floor;

use floor::{Floor, FloorOutcome};
use losloc::experiment::streams;
use losloc::localization::{Outcome, TrialInput};
use losloc::{Localizer, Pose};

const DESIRED: Pose = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);

/// Trials compared (seed 1, indices 0..TRIALS: the streams of `trial/table1_with_noise`).
const TRIALS: u64 = 10_000;

/// Largest difference allowed between the two final offsets (mm and deg). Both compute the same
/// roots with different rounding (hand elimination against faer's LU, Newton against chord steps,
/// the frames built in another order): over these trials they differ by at most 7.4e-12 (the
/// narrow ray bundle amplifies the readings' rounding in the estimate), 135 times below this
/// bound, which is itself 1e5 times below the loop's tolerance (1.2e-4 mm, 3.5e-4 deg).
const OFFSET_TOL: f64 = 1e-9;

/// The library's outcome in the floor's terms.
fn as_floor(o: &Outcome) -> Option<FloorOutcome> {
    Some(match *o {
        Outcome::Converged { at } => FloorOutcome::Converged { at },
        Outcome::IterationLimit => FloorOutcome::IterationLimit,
        Outcome::JointLimitExceeded { iteration, .. } => {
            FloorOutcome::JointLimitExceeded { iteration }
        }
        Outcome::FkFailed { iteration, .. } => FloorOutcome::FkFailed { iteration },
        Outcome::PsdMiss { iteration, .. } => FloorOutcome::PsdMiss { iteration },
        Outcome::CorrectionUnreachable { iteration } => {
            FloorOutcome::CorrectionUnreachable { iteration }
        }
        _ => return None,
    })
}

#[test]
fn the_floor_is_the_librarys_table1_trial() {
    let loc = Localizer::paper();
    let home = loc.mechanism.home_pose();
    let input = TrialInput::new(&loc.mechanism, &home, &DESIRED).unwrap();
    let fl = Floor::paper();
    let mut worst = 0.0f64;
    let mut converged_at = [0usize; 11];
    let mut mismatches = Vec::new();
    for index in 0..TRIALS {
        let lib = loc.trial(
            &input,
            &mut streams::actuation_rng(1, index),
            &mut streams::sensing_rng(1, index),
            &mut (),
        );
        let f = fl.trial(&home.0, &DESIRED.0, &mut streams::actuation_rng(1, index));
        if as_floor(&lib.outcome) != Some(f.outcome) || lib.iterations != f.iterations {
            mismatches.push((index, lib.outcome, f.outcome));
            continue;
        }
        if let Outcome::Converged { at } = lib.outcome {
            converged_at[at] += 1;
        }
        let (a, b) = (lib.final_offset.unwrap(), f.final_offset.unwrap());
        for k in 0..6 {
            let d = (a[k] - b[k]).abs();
            assert!(
                d <= OFFSET_TOL,
                "trial {index}: offset {k} {} (library) against {} (floor)",
                a[k],
                b[k]
            );
            worst = worst.max(d);
        }
    }
    assert!(
        mismatches.is_empty(),
        "{} trials differ: {mismatches:?}",
        mismatches.len()
    );
    // The case is not trivial: trials converge at measurement 3 and at 4 (MODEL.md: about 78%
    // and 22%), so the comparison covers the loop's corrections, not one measurement.
    let (at3, at4) = (converged_at[3], converged_at[4]);
    assert_eq!(at3 + at4, TRIALS as usize, "{converged_at:?}");
    assert!(at3 > 7_000 && at4 > 1_500, "{converged_at:?}");
    println!("largest final-offset difference {worst:e}; converged at 3: {at3}, at 4: {at4}");
}

/// The comparison can fail: another actuation error (eta 0.021) changes the library's offsets
/// by far more than the tolerance, so the floor is not agreeing by accident.
#[test]
fn a_different_trial_is_told_apart() {
    let mut loc = Localizer::paper();
    loc.actuation.eta = 0.021;
    let home = loc.mechanism.home_pose();
    let input = TrialInput::new(&loc.mechanism, &home, &DESIRED).unwrap();
    let lib = loc.trial(
        &input,
        &mut streams::actuation_rng(1, 0),
        &mut streams::sensing_rng(1, 0),
        &mut (),
    );
    let f = Floor::paper().trial(&home.0, &DESIRED.0, &mut streams::actuation_rng(1, 0));
    let (a, b) = (lib.final_offset.unwrap(), f.final_offset.unwrap());
    let largest = (0..6).map(|k| (a[k] - b[k]).abs()).fold(0.0, f64::max);
    assert!(largest > 1e3 * OFFSET_TOL, "{a:?} against {b:?}");
}
