//! Forward kinematics of the hexapod: Newton on the pose's six numbers (see the module above for
//! the Euler-angle Jacobian), as a chord (Shamanskii) method that reuses LU factors.
//!
//! A step solves `J dx = f` with `f_i = IK(pose)_i - q_i` (IK's own arithmetic, so the residual is
//! the one [`Hexapod::inverse`] gives at the returned pose). `J` is factored (faer,
//! [`LuFactors`]) only when the factors at hand do not work: they are kept while each residual is
//! at most [`CHORD_CONTRACTION`] times the one before, else the current Jacobian is factored (a
//! Newton step). A warm state ([`HexWarm`]) carries the pose and the last factors from one solve
//! to the next, so a correction step's FK usually factors nothing. A cold start from home
//! ([`Hexapod::forward_cold`]) takes Newton steps, the first on the factors at home computed once
//! by [`Hexapod::new`]. The stop test is unchanged by the factors' age:
//! every leg within [`FK_TOL_MM`]. If a solve that started on carried factors fails, it is redone
//! as a plain Newton solve from the same pose, so stale factors never change a failure into
//! another one or a success into a failure. Reference: Kelley, *Solving Nonlinear Equations with
//! Newton's Method* (SIAM, 2003), sec. 2.3 (the chord and Shamanskii methods).

use super::{check_legs, HexIkError, Hexapod, Leg, MIN_LEG_MM};
use crate::geometry::{Isometry, Pose, Vec3};
use crate::linalg::{LuFactors, SingularPivot, CHORD_CONTRACTION};

/// FK converges when every leg length matches within this (mm).
pub const FK_TOL_MM: f64 = 1e-12;

/// Steps (Newton or chord) at most in [`Hexapod::forward`].
pub const FK_MAX_ITERATIONS: usize = 30;

/// Why forward kinematics found no pose, with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HexFkError {
    /// Newton did not match every leg within [`FK_TOL_MM`] in [`FK_MAX_ITERATIONS`] steps.
    #[error(
        "FK did not converge in {iterations} Newton steps (largest leg error {residual_mm:e} mm)"
    )]
    NotConverged {
        /// Newton steps done.
        iterations: usize,
        /// Largest leg-length error at the end (mm).
        residual_mm: f64,
    },
    /// The Jacobian was singular at a Newton iterate.
    #[error("FK met a singular Jacobian at Newton step {iteration}")]
    Singular {
        /// 0-based Newton step.
        iteration: usize,
    },
    /// The joints or the start pose are not finite (`iteration` 0), or an iterate stopped being.
    #[error("FK met a non-finite value at Newton step {iteration}")]
    NonFinite {
        /// 0-based Newton step.
        iteration: usize,
    },
    /// The joints command a leg shorter than [`MIN_LEG_MM`] (`iteration` `None`), or a Newton
    /// iterate passed through a pose where one is.
    #[error("FK: leg {leg} (0-based) is {length_mm} mm long (at Newton step {iteration:?}); legs must be at least 1 mm")]
    ShortLeg {
        /// `None` for the commanded length, else the 0-based Newton step.
        iteration: Option<usize>,
        /// 0-based leg index.
        leg: usize,
        /// The leg's length (mm).
        length_mm: f64,
    },
}

/// A forward-kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HexFkSolution {
    /// The platform pose.
    pub pose: Pose,
    /// Steps taken, Newton or chord (0 when the start pose already matches).
    pub iterations: usize,
    /// Jacobians factored (faer LU) on the way: at most `iterations`, 0 when every step reused
    /// the factors it started with.
    pub factorizations: usize,
    /// Largest `|IK(pose)_i - q_i|` (mm), at most [`FK_TOL_MM`].
    pub residual_mm: f64,
}

/// What a forward solve carries to the next (a warm start): the pose to start from and the LU
/// factors of the last Jacobian factored. The correction loop keeps one per trial; the factors
/// change only the cost of the iterates, the pose picks the root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HexWarm {
    /// The pose the next solve starts from.
    pub pose: Pose,
    factors: Option<LuFactors<6>>,
}

impl HexWarm {
    /// A start from `pose` without factors (the first step factors the Jacobian there).
    pub fn at(pose: Pose) -> HexWarm {
        HexWarm {
            pose,
            factors: None,
        }
    }

    /// True when the state carries factors for the next solve's first step.
    pub fn has_factors(&self) -> bool {
        self.factors.is_some()
    }
}

impl Hexapod {
    /// Forward kinematics from `start` (warm start; cold start: [`Hexapod::forward_cold`]) until
    /// every leg matches `q` within [`FK_TOL_MM`]; the first step factors the Jacobian at
    /// `start`. Allocates nothing.
    pub fn forward(&self, q: &[f64; 6], start: &Pose) -> Result<HexFkSolution, HexFkError> {
        self.forward_warm(q, &mut HexWarm::at(*start))
    }

    /// Forward kinematics from `warm.pose`, starting on `warm`'s factors when it has them. On
    /// success `warm` holds the solution and the last factors; on failure it is left as it was.
    pub fn forward_warm(
        &self,
        q: &[f64; 6],
        warm: &mut HexWarm,
    ) -> Result<HexFkSolution, HexFkError> {
        let solved = match self.chord_newton(q, warm.pose, warm.factors, true) {
            Err(_) if warm.factors.is_some() => self.chord_newton(q, warm.pose, None, true),
            r => r,
        };
        let (sol, factors) = solved?;
        *warm = HexWarm {
            pose: sol.pose,
            factors,
        };
        Ok(sol)
    }

    /// The warm state of a cold start: home, with the factors of the Jacobian at home.
    pub fn cold_start(&self) -> HexWarm {
        HexWarm {
            pose: self.home,
            factors: self.home_factors,
        }
    }

    /// Forward kinematics cold-started from home: Newton steps, the first on the factors at home
    /// ([`Hexapod::cold_start`]), each later one on the Jacobian of its own iterate (from afar,
    /// chord steps would cost more steps than they save; the sampler's admissibility runs this).
    pub fn forward_cold(&self, q: &[f64; 6]) -> Result<HexFkSolution, HexFkError> {
        let solved = match self.chord_newton(q, self.home, self.home_factors, false) {
            Err(_) if self.home_factors.is_some() => self.chord_newton(q, self.home, None, false),
            r => r,
        };
        solved.map(|(sol, _)| sol)
    }

    /// The joints and the start must be finite and every commanded leg at least [`MIN_LEG_MM`].
    fn check_command(&self, q: &[f64; 6], start: &Pose) -> Result<(), HexFkError> {
        if !(q.iter().all(|v| v.is_finite()) && start.is_finite()) {
            return Err(HexFkError::NonFinite { iteration: 0 });
        }
        for i in 0..6 {
            let length_mm = self.home_lengths_mm[i] + q[i];
            if !(length_mm >= MIN_LEG_MM) {
                return Err(HexFkError::ShortLeg {
                    iteration: None,
                    leg: i,
                    length_mm,
                });
            }
        }
        Ok(())
    }

    /// The iteration from `start`, its first step on `factors` if given; later steps keep the
    /// factors while they contract the residual fast when `chord`, else each factors its own
    /// Jacobian (Newton). Returns the solution and the last factors used.
    fn chord_newton(
        &self,
        q: &[f64; 6],
        start: Pose,
        mut factors: Option<LuFactors<6>>,
        chord: bool,
    ) -> Result<(HexFkSolution, Option<LuFactors<6>>), HexFkError> {
        self.check_command(q, &start)?;
        let mut pose = start;
        let (mut residual_mm, mut last_residual) = (f64::INFINITY, f64::INFINITY);
        let mut factorizations = 0;
        for it in 0..=FK_MAX_ITERATIONS {
            let iso = pose.to_isometry();
            let legs = self.legs(&iso);
            // f_i = IK(pose)_i - q_i, with IK's own arithmetic.
            let f: [f64; 6] =
                std::array::from_fn(|i| (legs[i].length_mm - self.home_lengths_mm[i]) - q[i]);
            residual_mm = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !residual_mm.is_finite() {
                return Err(HexFkError::NonFinite { iteration: it });
            }
            if residual_mm <= FK_TOL_MM {
                let sol = HexFkSolution {
                    pose,
                    iterations: it,
                    factorizations,
                    residual_mm,
                };
                return Ok((sol, factors));
            }
            if it == FK_MAX_ITERATIONS {
                break;
            }
            if let Err(HexIkError::ShortLeg { leg, length_mm }) = check_legs(&legs) {
                let iteration = Some(it);
                return Err(HexFkError::ShortLeg {
                    iteration,
                    leg,
                    length_mm,
                });
            }
            // Keep the factors while they shrink the residual fast, else factor here (Newton).
            let lu = match factors {
                Some(lu)
                    if it == 0 || (chord && residual_mm <= CHORD_CONTRACTION * last_residual) =>
                {
                    lu
                }
                _ => {
                    factorizations += 1;
                    factor_at(&legs, &iso, pose.0[5].to_radians())
                        .map_err(|_| HexFkError::Singular { iteration: it })?
                }
            };
            factors = Some(lu);
            let step = lu
                .solve(&f)
                .map_err(|_| HexFkError::Singular { iteration: it })?;
            for k in 0..3 {
                pose.0[k] -= step[k];
                pose.0[3 + k] -= step[3 + k].to_degrees();
            }
            last_residual = residual_mm;
        }
        Err(HexFkError::NotConverged {
            iterations: FK_MAX_ITERATIONS,
            residual_mm,
        })
    }
}

/// Factors the Jacobian with respect to `[x, y, z]` (mm) and `[gamma, beta, alpha]` (rad): the
/// twist Jacobian's moment part times `E = [R e_x, (-sin alpha, cos alpha, 0), e_z]`, column by
/// column (legs at least [`MIN_LEG_MM`] long). `alpha_rad` is the iterate's own: `E` is singular
/// at the gimbal lock `|beta| = 90 deg`, where the pivot check fails.
pub(super) fn factor_at(
    legs: &[Leg; 6],
    iso: &Isometry,
    alpha_rad: f64,
) -> Result<LuFactors<6>, SingularPivot> {
    let (sa, ca) = alpha_rad.sin_cos();
    let axes = [
        iso.rot.column(0),
        Vec3::new(-sa, ca, 0.0),
        Vec3::new(0.0, 0.0, 1.0),
    ];
    let mut a = [[0.0; 6]; 6];
    for (i, l) in legs.iter().enumerate() {
        let n = l.d * (1.0 / l.length_mm);
        let m = l.arm.cross(n);
        for k in 0..3 {
            a[k][i] = n.0[k];
            a[3 + k][i] = m.dot(axes[k]);
        }
    }
    LuFactors::factor(&a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanism::{Extent, Kinematics};

    #[test]
    fn fk_failures() {
        let h = Hexapod::default_geometry();
        let home = h.home_pose();
        assert_eq!(
            h.forward(&[f64::NAN; 6], &home),
            Err(HexFkError::NonFinite { iteration: 0 })
        );
        assert_eq!(
            h.forward(
                &[0.0; 6],
                &Pose::new(0.0, f64::INFINITY, 0.0, 0.0, 0.0, 0.0)
            ),
            Err(HexFkError::NonFinite { iteration: 0 })
        );
        let e = h.forward(&[0.0, 0.0, -207.5, 0.0, 0.0, 0.0], &home);
        assert!(
            matches!(e, Err(HexFkError::ShortLeg { iteration: None, leg: 2, length_mm })
                if (length_mm - 0.56).abs() < 0.01),
            "{e:?}"
        );
        // Euler rates are degenerate at beta = 90 deg: the first step is singular.
        let gimbal = Pose::new(0.0, 300.0, 0.0, 0.0, 90.0, 0.0);
        assert_eq!(
            h.forward(&[1.0; 6], &gimbal),
            Err(HexFkError::Singular { iteration: 0 })
        );
        // Leg 0 400 mm long and leg 1 108 mm: farther apart than the platform and base allow.
        let e = h.forward(&[192.0, -100.0, 0.0, 0.0, 0.0, 0.0], &home);
        assert!(
            matches!(
                e,
                Err(HexFkError::NotConverged { .. } | HexFkError::Singular { .. })
            ),
            "{e:?}"
        );
    }

    #[test]
    fn fk_of_home_and_of_a_motion() {
        let h = Hexapod::default_geometry();
        let sol = h.forward_cold(&[0.0; 6]).unwrap();
        assert_eq!(
            (sol.pose, sol.iterations, sol.residual_mm),
            (h.home_pose(), 0, 0.0)
        );
        let desired = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);
        let q = h.inverse(&desired).unwrap();
        let sol = h.forward_cold(&q).unwrap();
        assert!(
            sol.iterations <= 5 && sol.residual_mm <= FK_TOL_MM,
            "{sol:?}"
        );
        let d = sol.pose.offset_from(&desired);
        assert!(d.iter().all(|v| v.abs() < 1e-10), "{d:?}");
        let a = Kinematics::admissibility(&h, &desired, 0.5, Extent::Complete).unwrap();
        assert!(a.admissible(), "{a:?}");
    }
}
