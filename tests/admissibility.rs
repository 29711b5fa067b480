//! The 3xPPRS's admissibility: `Kinematics::admissibility`, which skips building the cold
//! FK's pose when its root is provably close to the IK's angles and takes its sines and cosines
//! from the crate's kernel, decides every draw as the criterion as first written
//! (`pprs::admissible_cold_fk`: cold FK to a pose with libm's trigonometry, as 0.4.0, then the
//! round trip) does: 10^5 draws in the default start box, and draws in a wider box where the cold FK
//! does reject poses that pass every other check.

use losloc::experiment::sampling::{self, PoseBox};
use losloc::experiment::streams;
use losloc::mechanism::{Extent, Kinematics, RoundTrip};
use losloc::pprs::{admissible_cold_fk, Pprs};

/// Counts of each verdict over `n` draws of `bx` around home (seed `seed`), after checking that
/// both criteria decide every draw alike.
fn compare(bx: PoseBox, margin_mm: f64, seed: u64, n: u64) -> [u64; 7] {
    let m = Pprs::paper();
    let home = m.home_pose();
    let mut rng = streams::pose_rng(seed, 0);
    let mut counts = [0u64; 7];
    for k in 0..n {
        let p = sampling::draw(&mut rng, &home, &bx);
        let verdict = m.admissibility(&p, margin_mm, Extent::UntilRejected);
        let accepted = verdict.is_ok_and(|a| a.admissible());
        assert_eq!(
            accepted,
            admissible_cold_fk(&m, &p, margin_mm),
            "draw {k}: {p:?} ({verdict:?})"
        );
        assert_eq!(m.admissible(&p, margin_mm), accepted);
        let slot = match verdict {
            Err(_) => 0,
            Ok(a) if a.beyond_limits.is_some() => 1,
            Ok(a) => match a.round_trip {
                RoundTrip::WrongMode => 2,
                RoundTrip::FkFailed => 3,
                RoundTrip::NearIk => 4,
                RoundTrip::Compared(true) => 5,
                RoundTrip::Compared(false) => 6,
                RoundTrip::NotTried => panic!("draw {k}: within the limits, round trip not tried"),
            },
        };
        counts[slot] += 1;
    }
    counts
}

#[test]
fn same_decisions_in_the_default_box() {
    // The default experiment's start box and joint margin (experiments/default.toml).
    let bx = PoseBox {
        half_width_mm: 20.0,
        half_width_deg: 15.0,
    };
    let counts = compare(bx, 0.5, 1, 100_000);
    eprintln!("default box, 10^5 draws: {counts:?}");
    // Every kind of decision the box offers is exercised: rejections by the limits, by the cold
    // FK (seed 1: 284 failures and 2 round trips to another pose) and acceptances.
    assert!(counts[1] > 10_000 && counts[4] > 50_000, "{counts:?}");
    // 0.4.0's criterion (libm's trigonometry throughout) rejected exactly these by the cold FK.
    assert_eq!((counts[3], counts[6]), (284, 2), "{counts:?}");
}

#[test]
fn same_decisions_where_the_round_trip_rejects() {
    // Wide enough that some poses pass the IK, the limits and the working-mode test at the IK's
    // angles, yet the cold FK from home does not come back to them.
    let bx = PoseBox {
        half_width_mm: 30.0,
        half_width_deg: 40.0,
    };
    let counts = compare(bx, 0.0, 2, 100_000);
    eprintln!("wide box, 10^5 draws: {counts:?}");
    // Seed 2: 688 cold-FK failures and one round trip to another pose among 18,031 draws that
    // pass the checks before the FK (3.8%, against 0.4% in the default box).
    assert_eq!((counts[3], counts[6]), (688, 1), "{counts:?}");
}
