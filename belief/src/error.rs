//! The error type of the belief crate.

/// Everything that can go wrong when building or updating a belief. Each variant names what a
/// caller must fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A configuration value is out of its allowed range.
    #[error("belief config `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// The field, as named in the config struct.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// The workspace box and resolution give more cells than the grid accepts.
    #[error(
        "the belief grid would have {cells} cells, more than the {max} allowed; use a coarser resolution or a smaller workspace"
    )]
    GridTooLarge {
        /// Cells the config asks for.
        cells: u128,
        /// The largest grid accepted.
        max: usize,
    },
    /// A shape has a negative or non-finite size, or a hull spans no volume.
    #[error("invalid shape: {reason}")]
    InvalidShape {
        /// What is wrong.
        reason: &'static str,
    },
    /// A geometry with no shapes was given to an update or query.
    #[error("the geometry has no shapes (mesh-only collision elements are skipped)")]
    EmptyGeometry,
    /// An input value (a pose, direction or sigma) is NaN or infinite.
    #[error("{what} is not finite")]
    NotFinite {
        /// What the value is.
        what: &'static str,
    },
    /// A contact observation has neither a motion direction nor a force direction.
    #[error(
        "the contact has no direction: motion direction and force estimate are both zero or absent"
    )]
    NoDirection,
    /// parry has no intersection test for this shape (for example a half-space or a non-convex
    /// shape pair it does not dispatch).
    #[error("parry cannot test this shape against a cell: {detail}")]
    UnsupportedShape {
        /// What parry reported.
        detail: String,
    },
}

/// The result type of the belief crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
