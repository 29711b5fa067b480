//! What the library's Levenberg-Marquardt fits share: Marquardt's damping schedule and the reasons
//! a fit stops (Marquardt 1963). The `ml` pose fit (`crate::estimation::ml`, fixed-size and
//! allocation-free, six unknowns) and the calibration's fit (`crate::calibration::fit`, any number
//! of unknowns) both solve `(J^T J + lambda diag(J^T J)) delta = -J^T r` with this `lambda`:
//! 1e-3 at the start, divided by 3 after a step that lowers the cost (down to 1e-12), multiplied
//! by 4 after one that does not and by 10 when the damped system is singular, and given up past
//! 1e12.

/// Why a Levenberg-Marquardt fit stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Termination {
    /// The cost reached the readings' rounding level.
    CostFloor,
    /// A step within the step tolerance (accepted, or not lowering the cost: the minimum to
    /// rounding).
    SmallStep,
    /// An accepted step lowered the cost by at most the fit's decrease tolerance.
    Stalled,
    /// The damping grew past its limit without a step that lowers the cost.
    DampingLimit,
    /// The iteration limit.
    MaxIterations,
}

impl Termination {
    /// The name a report writes (`cost_floor`, `small_step`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Termination::CostFloor => "cost_floor",
            Termination::SmallStep => "small_step",
            Termination::Stalled => "stalled",
            Termination::DampingLimit => "damping_limit",
            Termination::MaxIterations => "max_iterations",
        }
    }
}

/// Marquardt's damping `lambda` of a fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Damping {
    lambda: f64,
}

impl Default for Damping {
    fn default() -> Self {
        Damping::START
    }
}

impl Damping {
    /// The damping at a fit's start.
    pub const START: Damping = Damping { lambda: 1e-3 };

    /// `lambda`.
    pub fn lambda(&self) -> f64 {
        self.lambda
    }

    /// After a step that lowered the cost: `lambda / 3`, at least 1e-12.
    pub fn accepted(&mut self) {
        self.lambda = (self.lambda / 3.0).max(1e-12);
    }

    /// After a step that did not lower the cost: `lambda * 4`; `false` past the limit.
    pub fn rejected(&mut self) -> bool {
        self.raise(4.0)
    }

    /// After a singular damped system: `lambda * 10`; `false` past the limit.
    pub fn singular(&mut self) -> bool {
        self.raise(10.0)
    }

    fn raise(&mut self, factor: f64) -> bool {
        self.lambda *= factor;
        self.lambda <= 1e12
    }
}
