//! Random start and desired poses, drawn uniformly in boxes around home and redrawn until
//! admissible (bounded rejection sampling).
//!
//! A pose is admissible when its inverse kinematics is on the working branch, every joint is
//! within the limits minus a margin, it is on the working assembly mode connected to home (not
//! beyond a direct-kinematic singularity), and cold-start forward kinematics returns it. Each
//! draw takes six uniforms from the trial's pose stream, in the order x, y, z, gamma, beta, alpha;
//! the start pose is drawn (and redrawn) first, then the desired pose.
//!
//! # The round trip without the pose (why [`admissible`] decides as the cold-FK criterion)
//!
//! The criterion as first written ([`admissible_cold_fk`], kept for the tests) runs the cold FK
//! to a world pose and compares it with the drawn pose `P` within [`ROUND_TRIP_TOL`] (1e-6 mm and
//! deg). [`admissible`] runs the same Newton (the same iterates, failures and working-mode check,
//! [`Mechanism::forward_angles_cached`]) and skips the frame, the two frame products, the Euler
//! angles and the comparison when the root `phi` is within `DELTA = 1e-11` rad of the IK's
//! angles `phi*` (max norm) and `|beta| <= 60 deg`. Those imply a round trip within 1e-6:
//!
//! - The joints are `q = IK(P)`, so at `phi*` Eq. A7 gives `P`'s spherical joints `p_i` and Eq.
//!   A11-A15 give `P` back (to rounding, below 1e-11 mm / deg here). Each `p_i` depends on
//!   `phi_i` alone with `|dp_i/dphi_i| = L`, so at the root each moves by at most `L DELTA`.
//! - Centroid (A11): by `L DELTA`. `r1 = (p1 - c) sqrt3 / l` (A12): by `2 sqrt3 L DELTA / l`;
//!   `r2 = (p2 - p3) / l` (A13): by `2 L DELTA / l`; `r3 = r1 x r2` (A14): by the sum,
//!   `(2 sqrt3 + 2) L DELTA / l = 14.9 DELTA` (to first order; `l = 60.43`, `L = 164` mm).
//! - World position `c + R (-Rp/2, 0, 0)`: by `L DELTA + (Rp/2) 2 sqrt3 L DELTA / l = 2 L DELTA`
//!   (`l = sqrt3 Rp`), i.e. 3.3e-9 mm for the paper's `L`; the constant frames are rotations.
//! - Euler angles (`Rot3::to_euler_xyz`): `beta = atan2(-R20, cb)`, `alpha = atan2(R10, R00)`,
//!   `gamma = atan2(R21, R22)`, and `|d atan2(y, x)| <= |d(y, x)| / |(y, x)|` with
//!   `|(R10, R00)| = |(R21, R22)| = cos beta >= 1/2`. Each pair of entries (two columns) moves by
//!   at most `sqrt2 * 14.9 DELTA`, so each angle by `2 sqrt2 14.9 DELTA` rad = 2.4e-8 deg.
//!
//! Both figures are over 40 times below the tolerance, with rounding of both computations
//! (1e-11) added; the terms left out are of order `DELTA^2`. For other dimensions (a spec's
//! `[mechanism]`) both bounds are evaluated with its `L` and `l` and the shortcut is taken only
//! when each is within a tenth of the tolerance. When
//! the root is farther than `DELTA` from `phi*` (another root of Eq. A10, or a badly conditioned
//! one), or `|beta| > 60 deg`, [`admissible`] builds the pose and compares exactly as
//! [`admissible_cold_fk`] does. The decisions are therefore the same draw for draw;
//! `tests/admissibility.rs` checks it on 10^5 draws in the default box and in a wider box where the
//! round trip does reject.

use rand::{Rng, RngExt};

use crate::geometry::Pose;
use crate::kinematics::Mechanism;

/// A box around a centre pose: half-widths in mm (position) and degrees (angles).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseBox {
    /// Half-width of each position component (mm).
    pub half_width_mm: f64,
    /// Half-width of each angle (deg).
    pub half_width_deg: f64,
}

/// The box yielded no admissible pose within the allowed number of draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("no admissible {which} pose in {draws} draws")]
pub struct SamplingExhausted {
    /// "start" or "desired".
    pub which: &'static str,
    /// Draws made.
    pub draws: u64,
}

/// Tolerance of the cold-start FK round trip (mm and deg).
pub const ROUND_TRIP_TOL: f64 = 1e-6;

/// Largest distance (rad, max norm) between the cold FK's root and the IK's angles at which the
/// round trip is decided without building the pose (see the module docs).
const DELTA_RAD: f64 = 1e-11;

/// Largest `|beta|` (deg) of the drawn pose at which the shortcut is taken (`cos beta >= 1/2`).
const SHORTCUT_BETA_DEG: f64 = 60.0;

/// How [`admissibility`] decided a draw.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// IK off the working branch (or a non-finite pose).
    OffBranch,
    /// A joint beyond its limit minus the margin.
    BeyondLimits,
    /// The IK's angles are not on the working assembly mode.
    WrongMode,
    /// The cold FK failed (not converged, singular, or another assembly mode).
    FkFailed,
    /// The cold FK's root is within `DELTA` of the IK's angles: admissible without the pose.
    AcceptedNearIk,
    /// The pose was built and compared; `true` when it round-trips.
    RoundTrip(bool),
}

impl Verdict {
    /// True when the draw is admissible.
    pub fn accepted(self) -> bool {
        matches!(self, Verdict::AcceptedNearIk | Verdict::RoundTrip(true))
    }
}

/// True when `pose` is admissible with the given joint margin (mm).
pub fn admissible(m: &Mechanism, pose: &Pose, margin_mm: f64) -> bool {
    admissibility(m, pose, margin_mm).accepted()
}

/// [`admissible`] with the reason of its decision (for the tests and the benches).
#[doc(hidden)]
pub fn admissibility(m: &Mechanism, pose: &Pose, margin_mm: f64) -> Verdict {
    let Ok(ik) = m.inverse(pose) else {
        return Verdict::OffBranch;
    };
    if m.check_limits_with_margin(&ik.joints, margin_mm).is_err() {
        return Verdict::BeyondLimits;
    }
    if !m.in_working_mode(&ik.joints, &ik.phi) {
        return Verdict::WrongMode;
    }
    let Ok(root) = m.forward_angles_cached(&ik.joints, &m.home_phi(), &mut None) else {
        return Verdict::FkFailed;
    };
    let near = root
        .x
        .iter()
        .zip(ik.phi)
        .all(|(a, b)| (a - b).abs() <= DELTA_RAD);
    if near && pose.0[4].abs() <= SHORTCUT_BETA_DEG && shortcut_bounds_hold(m) {
        return Verdict::AcceptedNearIk;
    }
    let back = Pose::from_isometry(&m.world_from_platform(&m.centroid_frame(&ik.joints, &root.x)));
    Verdict::RoundTrip(round_trips(&back, pose))
}

/// True when the module docs' bounds on the round-trip error at a root within `DELTA` of the
/// IK's angles, `2 L DELTA` mm and `2 sqrt2 (2 + 2 sqrt3) (L / l) DELTA` rad, are both within a
/// tenth of the tolerance for this mechanism's dimensions.
fn shortcut_bounds_hold(m: &Mechanism) -> bool {
    let link = m.geometry.link_mm;
    let position_mm = 2.0 * link * DELTA_RAD;
    let rotation = (2.0 + 2.0 * 3f64.sqrt()) * link / m.geometry.edge_mm() * DELTA_RAD;
    let angle_deg = (2.0 * 2f64.sqrt() * rotation).to_degrees();
    position_mm <= 0.1 * ROUND_TRIP_TOL && angle_deg <= 0.1 * ROUND_TRIP_TOL
}

fn round_trips(back: &Pose, pose: &Pose) -> bool {
    back.offset_from(pose)
        .iter()
        .all(|d| d.abs() <= ROUND_TRIP_TOL)
}

/// The admissibility criterion as first written: the cold-start FK to a world pose and its
/// comparison with `pose`. [`admissible`] decides the same way at less cost (module docs); this
/// one is kept for the test of that claim and for the bench.
#[doc(hidden)]
pub fn admissible_cold_fk(m: &Mechanism, pose: &Pose, margin_mm: f64) -> bool {
    let Ok(ik) = m.inverse(pose) else {
        return false;
    };
    if m.check_limits_with_margin(&ik.joints, margin_mm).is_err()
        || !m.in_working_mode(&ik.joints, &ik.phi)
    {
        return false;
    }
    match m.forward_pose(&ik.joints, &m.home_phi()) {
        Ok((back, _)) => round_trips(&back, pose),
        Err(_) => false,
    }
}

/// One uniform draw in `bx` around `centre`.
pub fn draw<R: Rng + ?Sized>(rng: &mut R, centre: &Pose, bx: &PoseBox) -> Pose {
    Pose(std::array::from_fn(|i| {
        let h = if i < 3 {
            bx.half_width_mm
        } else {
            bx.half_width_deg
        };
        let u: f64 = if h > 0.0 {
            rng.random_range(-h..=h)
        } else {
            0.0
        };
        centre.0[i] + u
    }))
}

/// Draws until admissible, at most `max_draws` times; returns the pose and the rejected draws.
pub fn draw_admissible<R: Rng + ?Sized>(
    rng: &mut R,
    m: &Mechanism,
    centre: &Pose,
    bx: &PoseBox,
    margin_mm: f64,
    max_draws: u64,
    which: &'static str,
) -> Result<(Pose, u64), SamplingExhausted> {
    for rejected in 0..max_draws {
        let p = draw(rng, centre, bx);
        if admissible(m, &p, margin_mm) {
            return Ok((p, rejected));
        }
    }
    Err(SamplingExhausted {
        which,
        draws: max_draws,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::streams;

    /// Which parts of admissibility `pose` passes, each checked on its own: IK on the working
    /// branch, every joint within `limit - margin`, the working assembly mode, and the cold-start
    /// FK round trip.
    fn parts(m: &Mechanism, pose: &Pose, margin_mm: f64) -> [bool; 4] {
        let Ok(ik) = m.inverse(pose) else {
            return [false; 4];
        };
        let within = ik
            .joints
            .iter()
            .all(|q| q.abs() <= m.joint_limit_mm - margin_mm);
        let mode = m.in_working_mode(&ik.joints, &ik.phi);
        let round_trip = m
            .forward_pose(&ik.joints, &m.home_phi())
            .is_ok_and(|(back, _)| back.offset_from(pose).iter().all(|d| d.abs() <= 1e-6));
        [true, within, mode, round_trip]
    }

    #[test]
    fn draws_are_admissible_and_reproducible() {
        let m = Mechanism::paper();
        let home = m.home_pose();
        let bx = PoseBox {
            half_width_mm: 20.0,
            half_width_deg: 15.0,
        };
        let margin = 0.5;
        let mut rejected_total = 0;
        let mut failed_parts = [0u64; 4];
        for index in 0..20 {
            let sample = || {
                draw_admissible(
                    &mut streams::pose_rng(3, index),
                    &m,
                    &home,
                    &bx,
                    margin,
                    1000,
                    "start",
                )
                .unwrap()
            };
            let (pose, rejected) = sample();
            assert_eq!(
                (pose, rejected),
                sample(),
                "index {index}: not reproducible"
            );
            assert_eq!(
                parts(&m, &pose, margin),
                [true; 4],
                "index {index}: {pose:?}"
            );
            for i in 0..3 {
                assert!((pose.0[i] - home.0[i]).abs() <= 20.0);
                assert!(pose.0[3 + i].abs() <= 15.0);
            }
            // Replay the stream: exactly `rejected` inadmissible draws, then the pose.
            let mut rng = streams::pose_rng(3, index);
            for k in 0..rejected {
                let p = draw(&mut rng, &home, &bx);
                let ok = parts(&m, &p, margin);
                assert!(
                    ok.contains(&false),
                    "index {index}: draw {k} was admissible: {p:?}"
                );
                for (n, part) in failed_parts.iter_mut().zip(ok) {
                    *n += u64::from(!part);
                }
            }
            assert_eq!(draw(&mut rng, &home, &bx), pose, "index {index}");
            rejected_total += rejected;
        }
        // The replay saw rejections, for the joint limits among them.
        assert!(
            rejected_total >= 5,
            "{rejected_total} rejections in 20 draws"
        );
        assert!(failed_parts[1] > 0, "rejections by part: {failed_parts:?}");
    }

    #[test]
    fn impossible_box_is_an_error_not_a_hang() {
        let m = Mechanism::paper();
        // Every pose 200 mm away from home is out of reach.
        let far = Pose::new(200.0, 300.0, 0.0, 0.0, 0.0, 0.0);
        let bx = PoseBox {
            half_width_mm: 1.0,
            half_width_deg: 1.0,
        };
        let e = draw_admissible(
            &mut streams::pose_rng(1, 0),
            &m,
            &far,
            &bx,
            0.0,
            50,
            "desired",
        )
        .unwrap_err();
        assert_eq!(
            e,
            SamplingExhausted {
                which: "desired",
                draws: 50
            }
        );
    }

    #[test]
    fn acceptance_is_substantial_in_the_default_box() {
        let m = Mechanism::paper();
        let home = m.home_pose();
        let bx = PoseBox {
            half_width_mm: 20.0,
            half_width_deg: 15.0,
        };
        let mut rng = streams::pose_rng(9, 0);
        let n = 4000;
        let ok = (0..n)
            .filter(|_| admissible(&m, &draw(&mut rng, &home, &bx), 0.5))
            .count();
        // Seed 9 accepts 2836 of 4000 (70.9%); a binomial standard error there is 29 draws. A
        // change of the admissibility rules or of the box moves the rate by more than the band
        // of 3 standard errors.
        let (rate, se) = (2836.0, (4000.0f64 * 0.709 * 0.291).sqrt());
        assert!(
            (ok as f64 - rate).abs() <= 3.0 * se,
            "accepted {ok} of {n}, expected {rate} +- {:.0}",
            3.0 * se
        );
    }
}
