//! The floor (`benches/support/floor.rs`, the speed reference) is the library's trial:
//! on the noisy Table 1 case, trial for trial on the same streams, the same outcome, the same
//! measurements and the same final offset as `Localizer::trial`.

#[path = "../benches/support/floor.rs"]
mod floor;

use floor::{Floor, FloorOutcome};
use losloc::experiment::streams;
use losloc::localization::{Outcome, TrialInput};
use losloc::mechanism::Kinematics;
use losloc::{Localizer, Pose};

const DESIRED: Pose = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);

/// Trials compared (seed 1, indices 0..TRIALS: the streams of `trial/table1_with_noise`).
const TRIALS: u64 = 10_000;

/// Largest difference allowed between the two final offsets (mm and deg). Both compute the same
/// roots with different rounding (hand elimination against the library's kernel, Newton against
/// chord steps, FK's sines and cosines carried across steps against `sin_cos` at each, the frames
/// built in another order): over these trials they differ by at most 8.1e-12 (the narrow ray
/// bundle amplifies the readings' rounding in the estimate), 124 times below this bound, which is
/// itself 1e5 times below the loop's tolerance (1.2e-4 mm, 3.5e-4 deg).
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
    // The case is not trivial: trials converge at measurement 3 and at 4 (docs/model.md: about 78%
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

/// Beyond the Table 1 case: random trials of the default experiment's boxes (start within
/// home +-(20 mm, 15 deg), desired within home +-(15 mm, 10 deg), margin 0.5 mm). Where the floor
/// does not stop at a condition it leaves to the library (a search, repair or polish of the
/// estimate), it agrees with `Localizer::trial` as on the Table 1 case.
#[test]
fn the_floor_agrees_on_random_trials_where_it_does_not_defer() {
    use losloc::experiment::sampling::{draw_admissible, PoseBox};
    let loc = Localizer::paper();
    let m = loc.mechanism;
    let home = m.home_pose();
    let boxes = [(20.0, 15.0), (15.0, 10.0)].map(|(mm, deg)| PoseBox {
        half_width_mm: mm,
        half_width_deg: deg,
    });
    let fl = Floor::paper();
    let (mut deferred, mut agreed, mut failures) = (0, 0, 0);
    let mut reasons = Vec::new();
    for index in 0..2_000u64 {
        let mut poses = streams::pose_rng(1, index);
        let [s, d] = boxes.map(|bx| draw_admissible(&mut poses, &m, &home, &bx, 0.5, 1000, "p"));
        let (s, d) = (s.unwrap(), d.unwrap());
        let input =
            TrialInput::admitted(&s.pose, &s.admissibility, &d.pose, &d.admissibility).unwrap();
        let lib = loc.trial(
            &input,
            &mut streams::actuation_rng(1, index),
            &mut streams::sensing_rng(1, index),
            &mut (),
        );
        let f = fl.trial(&s.pose.0, &d.pose.0, &mut streams::actuation_rng(1, index));
        if let FloorOutcome::NeedsLibrary { why, .. } = f.outcome {
            deferred += 1;
            reasons.push(why);
            continue;
        }
        assert_eq!(as_floor(&lib.outcome), Some(f.outcome), "trial {index}");
        assert_eq!(lib.iterations, f.iterations, "trial {index}");
        if !matches!(f.outcome, FloorOutcome::Converged { .. }) {
            failures += 1;
        }
        if let (Some(a), Some(b)) = (lib.final_offset, f.final_offset) {
            for k in 0..6 {
                assert!(
                    (a[k] - b[k]).abs() <= OFFSET_TOL,
                    "trial {index}: {a:?} {b:?}"
                );
            }
        }
        agreed += 1;
    }
    let count = |b: floor::Bail| reasons.iter().filter(|r| **r == b).count();
    println!(
        "random trials: {agreed} agree ({failures} not converged), {deferred} deferred \
         (cosine law {}, systems disagree {}, repair {}, polish {}, facing the source {})",
        count(floor::Bail::CosineLaw),
        count(floor::Bail::SystemsDisagree),
        count(floor::Bail::Repair),
        count(floor::Bail::Polish),
        count(floor::Bail::FacesSource)
    );
    // About 8% defer (seed 1: 144 face the source, 13 need the search); most are compared.
    assert!(agreed >= 1_700, "{agreed} agree, {deferred} deferred");
}
