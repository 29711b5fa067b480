//! What a mechanism built otherwise than modelled is made of: its geometry values, and why a
//! machine cannot be built (`crate::as_built`).

/// The most geometry values a mechanism may have (the hexapod's 12 joints, 36 coordinates).
pub const MAX_GEOMETRY: usize = 36;

/// A mechanism's geometry as numbers, in its own order and units (the values its as-built keys
/// hold; [`Kinematics::geometry`](super::Kinematics::geometry)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GeometryValues {
    values: [f64; MAX_GEOMETRY],
    len: usize,
}

impl GeometryValues {
    /// No values: a mechanism that knows nothing of its geometry as built.
    pub const NONE: GeometryValues = GeometryValues {
        values: [0.0; MAX_GEOMETRY],
        len: 0,
    };

    /// The values of `v` (at most [`MAX_GEOMETRY`]; the rest are dropped).
    pub fn new(v: &[f64]) -> GeometryValues {
        let mut g = GeometryValues::NONE;
        g.len = v.len().min(MAX_GEOMETRY);
        g.values[..g.len].copy_from_slice(&v[..g.len]);
        g
    }

    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }

    /// The values, to change.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.values[..self.len]
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// True when every value has the same bits as `other`'s (the transform is then skipped).
    pub fn same_bits(&self, other: &GeometryValues) -> bool {
        self.len == other.len
            && self
                .as_slice()
                .iter()
                .zip(other.as_slice())
                .all(|(a, b)| a.to_bits() == b.to_bits())
    }
}

/// Why a machine as built cannot be built (a counted outcome of its trial, with its own detail).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The mechanism knows no geometry as built, yet one was asked for.
    #[error("this mechanism cannot be built to other dimensions")]
    Unsupported,
    /// A dimension is NaN or infinite.
    #[error("a dimension of the machine as built is not finite")]
    NotFinite,
    /// Two joints of the machine as built coincide.
    #[error("two joints of the machine as built coincide")]
    CoincidentJoints,
    /// A leg of the machine as built is too short at home or at the end of its stroke.
    #[error("a leg of the machine as built is too short")]
    ShortLeg,
    /// The machine as built is singular at home.
    #[error("the machine as built is singular at home")]
    SingularHome,
    /// Another check failed; `reason` names it.
    #[error("the machine as built is not a valid mechanism: {reason}")]
    Invalid {
        /// The check, in words.
        reason: &'static str,
    },
}
