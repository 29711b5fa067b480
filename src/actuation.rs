//! The actuation error model (the paper's Eq. 14 and its noise model, `MODEL.md`).
//!
//! Every commanded joint move `dq_cmd` is executed as `dq_act = (1 + eta) dq_cmd + n` with
//! `n ~ N(0, sigma)` drawn independently per joint: a systematic overshoot `eta` (0.02 = 20 um/mm
//! in the paper) and Gaussian noise (sigma = 0.0333 um). The noise comes from a caller-given random
//! stream, six standard-normal draws per move in joint order `s1, s2, s3, u1, u2, u3`, and none
//! when `sigma = 0`, so one seed gives one noise sequence.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::kinematics::JointsMm;

/// Systematic error rate and joint noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// Systematic error per mm of commanded move (dimensionless; 0.02 in the paper).
    pub eta: f64,
    /// Standard deviation of the joint noise per move (mm; 3.33e-5 in the paper).
    pub sigma_mm: f64,
}

impl Actuation {
    /// The paper's values: eta = 0.02, sigma = 0.0333 um.
    pub const PAPER: Actuation = Actuation {
        eta: 0.02,
        sigma_mm: 0.0333e-3,
    };

    /// Executes the move `dq_cmd` from `q` (in place), drawing noise from `rng`.
    pub fn execute<R: Rng + ?Sized>(&self, q: &mut JointsMm, dq_cmd: &JointsMm, rng: &mut R) {
        let gain = 1.0 + self.eta;
        for (qi, dqi) in q.iter_mut().zip(dq_cmd) {
            let noise = if self.sigma_mm > 0.0 {
                let z: f64 = StandardNormal.sample(rng);
                self.sigma_mm * z
            } else {
                0.0
            };
            *qi += gain * dqi + noise;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn systematic_only() {
        let a = Actuation {
            eta: 0.02,
            sigma_mm: 0.0,
        };
        let mut q = [1.0; 6];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        a.execute(&mut q, &[1.0, -2.0, 0.0, 0.5, 0.0, 10.0], &mut rng);
        assert_eq!(q, [2.02, 1.0 - 2.04, 1.0, 1.0 + 0.51, 1.0, 1.0 + 10.2]);
    }

    #[test]
    fn same_seed_same_noise() {
        let a = Actuation::PAPER;
        let run = |seed| {
            let mut q = [0.0; 6];
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            a.execute(&mut q, &[0.0; 6], &mut rng);
            q
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
        let q = run(7);
        assert!(q.iter().all(|v| v.abs() < 6.0 * a.sigma_mm && *v != 0.0));
    }
}
