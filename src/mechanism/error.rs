//! The failures of inverse and forward kinematics, in words that fit any mechanism.

/// Why inverse kinematics has no solution (on the working branch, where the mechanism has
/// branches).
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum IkError {
    /// The pose is not finite.
    #[error("the pose is not finite")]
    NonFinite,
    /// Part `index` (0-based) of the mechanism (`part`: a chain, a leg) would need `quantity`
    /// to be `value`, outside what `allowed` says.
    #[error("{part} {} would need {quantity} = {value:.6}, outside {allowed}", .index + 1)]
    Unreachable {
        /// What the part is: `"chain"`, `"leg"`.
        part: &'static str,
        /// 0-based index of the part.
        index: usize,
        /// The quantity out of range: `"sin(phi)"`, `"a length of (mm)"`.
        quantity: &'static str,
        /// Its required value.
        value: f64,
        /// Its admissible range, in words: `"the working branch (0, 1)"`.
        allowed: &'static str,
    },
}

/// Why forward kinematics failed, with its diagnostics.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FkError {
    /// Newton did not reach the tolerance within the iteration limit.
    #[error(
        "forward kinematics did not converge after {iterations} Newton steps \
         (residual {residual:.1e} {unit})"
    )]
    NotConverged {
        /// Newton iterations done.
        iterations: usize,
        /// Largest constraint residual at the end, in `unit`: for the 3xPPRS
        /// `| |p_i - p_j|^2 - l^2 |` (mm^2), for the hexapod a leg-length error (mm).
        residual: f64,
        /// The unit of `residual`: `"mm^2"` or `"mm"`.
        unit: &'static str,
    },
    /// The constraint Jacobian became singular (a direct-kinematic singularity).
    #[error(
        "forward kinematics met a direct-kinematic singularity \
         (singular constraint Jacobian at Newton step {iteration})"
    )]
    Singular {
        /// Newton iteration at which it happened.
        iteration: usize,
    },
    /// Newton converged to an assembly mode not connected to home: the FK Jacobian's
    /// determinant there has the other sign than at home.
    #[error(
        "forward kinematics converged to an assembly mode not connected to home \
         (det {jacobian} = {det:.3e}, {} at home)",
        if *.home_positive { "positive" } else { "negative" }
    )]
    WrongAssembly {
        /// The FK Jacobian's determinant at the root.
        det: f64,
        /// Which Jacobian: `"d(A10)/dh"` for the 3xPPRS (in its joints' heights; `"d(A10)/d(phi)"`
        /// from a cold start, in its angles), `"J"` (the twist Jacobian of the leg lengths) for
        /// the hexapod.
        jacobian: &'static str,
        /// Its sign at home.
        home_positive: bool,
    },
}
