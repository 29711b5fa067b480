//! Random start and desired poses, drawn uniformly in boxes around home and redrawn until
//! admissible (bounded rejection sampling).
//!
//! A pose is admissible when its inverse kinematics is on the working branch, every joint is
//! within the limits minus a margin, it is on the working assembly mode connected to home (not
//! beyond a direct-kinematic singularity), and cold-start forward kinematics returns it. Each
//! draw takes six uniforms from the trial's pose stream, in the order x, y, z, gamma, beta, alpha;
//! the start pose is drawn (and redrawn) first, then the desired pose.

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

/// Why a draw was rejected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Rejections {
    /// Draws rejected for the start pose.
    pub start: u64,
    /// Draws rejected for the desired pose.
    pub desired: u64,
}

/// The box yielded no admissible pose within the allowed number of draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SamplingExhausted {
    /// "start" or "desired".
    pub which: &'static str,
    /// Draws made.
    pub draws: u64,
}

/// Tolerance of the cold-start FK round trip (mm and deg).
const ROUND_TRIP_TOL: f64 = 1e-6;

/// True when `pose` is admissible with the given joint margin (mm).
pub fn admissible(m: &Mechanism, pose: &Pose, margin_mm: f64) -> bool {
    let Ok(ik) = m.inverse(pose) else {
        return false;
    };
    if m.check_limits_with_margin(&ik.joints, margin_mm).is_err()
        || !m.in_working_mode(&ik.joints, &ik.phi)
    {
        return false;
    }
    match m.forward_pose(&ik.joints, &m.home_phi()) {
        Ok((back, _)) => back
            .offset_from(pose)
            .iter()
            .all(|d| d.abs() <= ROUND_TRIP_TOL),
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
    use crate::streams;

    #[test]
    fn draws_are_admissible_and_reproducible() {
        let m = Mechanism::paper();
        let home = m.home_pose();
        let bx = PoseBox {
            half_width_mm: 20.0,
            half_width_deg: 15.0,
        };
        let a = draw_admissible(
            &mut streams::pose_rng(3, 5),
            &m,
            &home,
            &bx,
            0.5,
            1000,
            "start",
        )
        .unwrap();
        let b = draw_admissible(
            &mut streams::pose_rng(3, 5),
            &m,
            &home,
            &bx,
            0.5,
            1000,
            "start",
        )
        .unwrap();
        assert_eq!(a, b);
        assert!(admissible(&m, &a.0, 0.5));
        for i in 0..3 {
            assert!((a.0 .0[i] - home.0[i]).abs() <= 20.0);
            assert!(a.0 .0[3 + i].abs() <= 15.0);
        }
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
        let ok = (0..400)
            .filter(|_| admissible(&m, &draw(&mut rng, &home, &bx), 0.5))
            .count();
        assert!(ok > 40 && ok < 400, "accepted {ok} of 400");
    }
}
