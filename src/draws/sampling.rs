//! Random start and desired poses, drawn uniformly in boxes around home and redrawn until
//! admissible (bounded rejection sampling).
//!
//! A pose is admissible when its inverse kinematics is on the working branch, every joint is
//! within the limits minus a margin, it is on the working assembly mode connected to home (not
//! beyond a direct-kinematic singularity), and cold-start forward kinematics returns it. Each
//! draw takes six uniforms from the trial's pose stream, in the order x, y, z, gamma, beta, alpha;
//! the start pose is drawn (and redrawn) first, then the desired pose.
//!
//! The test is [`Kinematics::admissibility`] (one function, for the sampler and the trial alike);
//! the sampler hands its result, IK included, to the trial.

use rand::{Rng, RngExt};

use crate::geometry::Pose;
use crate::mechanism::{Admissibility, Extent, IkSolution, Kinematics};
use crate::mechanisms::Warm;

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

/// An admitted draw: the pose, its admissibility (IK included) and the draws rejected before it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Admitted<W = Warm> {
    /// The pose.
    pub pose: Pose,
    /// Its admissibility, carried into the trial.
    pub admissibility: Admissibility<IkSolution<W>>,
    /// Draws rejected before it.
    pub rejected: u64,
}

/// Draws until admissible, at most `max_draws` times.
pub fn draw_admissible<R: Rng + ?Sized, M: Kinematics>(
    rng: &mut R,
    m: &M,
    centre: &Pose,
    bx: &PoseBox,
    margin_mm: f64,
    max_draws: u64,
    which: &'static str,
) -> Result<Admitted<M::Warm>, SamplingExhausted> {
    for rejected in 0..max_draws {
        let pose = draw(rng, centre, bx);
        if let Ok(admissibility) = m.admissibility(&pose, margin_mm, Extent::UntilRejected) {
            if admissibility.admissible() {
                return Ok(Admitted {
                    pose,
                    admissibility,
                    rejected,
                });
            }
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
    use crate::draws::streams;
    use crate::mechanisms::Mechanism;

    /// Which parts of admissibility `pose` passes, each checked on its own: IK on the working
    /// branch, every joint within `limit - margin`, the working assembly mode, and the cold-start
    /// FK round trip.
    fn parts(m: &Mechanism, pose: &Pose, margin_mm: f64) -> [bool; 4] {
        let Mechanism::Pprs(m) = m else {
            panic!("the 3xPPRS's parts")
        };
        let Ok(ik) = m.inverse(pose) else {
            return [false; 4];
        };
        let within = ik
            .joints
            .iter()
            .all(|q| q.abs() <= m.joint_limit_mm - margin_mm);
        let mode = m.in_working_mode(&ik.joints, &m.angles_of(&ik.warm.heights_mm));
        let round_trip = m
            .forward_cold_pose(&ik.joints)
            .is_ok_and(|back| back.offset_from(pose).iter().all(|d| d.abs() <= 1e-6));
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
            let admitted = sample();
            let (pose, rejected) = (admitted.pose, admitted.rejected);
            assert_eq!(admitted, sample(), "index {index}: not reproducible");
            assert_eq!(
                admitted.admissibility.ik,
                m.inverse(&pose).unwrap(),
                "index {index}: the carried IK is not the pose's"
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
            .filter(|_| m.admissible(&draw(&mut rng, &home, &bx), 0.5))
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
