//! The actuation error model (the paper's Eq. 14 and its noise model, `docs/model.md`).
//!
//! Every commanded joint move `dq_cmd` is executed as `dq_act = (1 + eta) dq_cmd + n` with
//! `n ~ N(0, sigma)` drawn independently per joint: a systematic overshoot `eta` (0.02 = 20 um/mm
//! in the paper) and Gaussian noise (sigma = 0.0333 um). The noise comes from a caller-given random
//! stream, six standard-normal draws per move in joint order `s1, s2, s3, u1, u2, u3`, and none
//! when `sigma = 0`, so one seed gives one noise sequence.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::mechanism::JointsMm;

/// Systematic error rate and joint noise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// Systematic error per mm of commanded move (dimensionless; 0.02 in the paper).
    pub eta: f64,
    /// Standard deviation of the joint noise per move (mm; 3.33e-5 in the paper).
    pub sigma_mm: f64,
}

/// The paper's joint noise per move (micrometres): 3 sigma = 0.1 um.
pub const PAPER_SIGMA_UM: f64 = 0.0333;

impl Actuation {
    /// The paper's values: eta = 0.02, sigma = 0.0333 um.
    pub const PAPER: Actuation = Actuation {
        eta: 0.02,
        sigma_mm: PAPER_SIGMA_UM / 1000.0,
    };

    /// Executes the move `dq_cmd` from `q` (in place), drawing noise from `rng`.
    pub fn execute<R: Rng + ?Sized>(&self, q: &mut JointsMm, dq_cmd: &JointsMm, rng: &mut R) {
        self.execute_with(&[1.0 + self.eta; 6], q, dq_cmd, rng);
    }

    /// [`Actuation::execute`] with a gain `1 + eta_i` per joint (a machine as built), the same
    /// noise.
    pub fn execute_with<R: Rng + ?Sized>(
        &self,
        gains: &[f64; 6],
        q: &mut JointsMm,
        dq_cmd: &JointsMm,
        rng: &mut R,
    ) {
        for ((qi, dqi), gain) in q.iter_mut().zip(dq_cmd).zip(gains) {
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
    }

    #[test]
    fn noise_has_the_paper_spread_per_joint() {
        // 10,000 moves of 1 mm from a fresh q: per joint the executed move minus the systematic
        // part is the noise; its sample mean is within 4 standard errors of 0 and its sample
        // standard deviation within 4% of sigma (a relative standard error of 0.7%).
        let a = Actuation::PAPER;
        let n = 10_000;
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut sum, mut sq) = ([0.0; 6], [0.0; 6]);
        for _ in 0..n {
            let mut q = [0.0; 6];
            a.execute(&mut q, &[1.0; 6], &mut rng);
            for j in 0..6 {
                let noise = q[j] - (1.0 + a.eta);
                sum[j] += noise;
                sq[j] += noise * noise;
            }
        }
        for j in 0..6 {
            let mean = sum[j] / f64::from(n);
            let sd = (sq[j] / f64::from(n) - mean * mean).sqrt();
            assert!(
                mean.abs() < 4.0 * a.sigma_mm / f64::from(n).sqrt(),
                "joint {j}: mean {mean:e}"
            );
            assert!(
                (sd / a.sigma_mm - 1.0).abs() < 0.04,
                "joint {j}: sd {sd:e} vs sigma {:e}",
                a.sigma_mm
            );
        }
        // No noise at sigma = 0: the move is exact and nothing is drawn.
        let exact = Actuation { sigma_mm: 0.0, ..a };
        let before = rng.clone();
        let mut q = [0.0; 6];
        exact.execute(&mut q, &[1.0; 6], &mut rng);
        assert_eq!(q, [1.0 + a.eta; 6]);
        assert_eq!(rng, before);
    }
}
