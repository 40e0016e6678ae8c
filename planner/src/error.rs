//! The error type of the planner crate.

/// Everything that can go wrong while planning. Each variant names what a caller must fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The robot model refused an input.
    #[error(transparent)]
    Robot(#[from] copre_robot::Error),
    /// The belief refused an input.
    #[error(transparent)]
    Belief(#[from] copre_belief::Error),
    /// A configuration value is out of its allowed range.
    #[error("planner config `{field}` = {value}: {reason}")]
    InvalidConfig {
        /// The field, as named in the config struct.
        field: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        reason: &'static str,
    },
    /// A vector had the wrong number of entries.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// What the vector is.
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// An input value is NaN or infinite.
    #[error("{what} is not finite")]
    NotFinite {
        /// What the value is.
        what: &'static str,
    },
    /// A primitive or query needs at least one pose and got none.
    #[error("{what} needs at least one pose")]
    EmptyPath {
        /// What needed it.
        what: &'static str,
    },
    /// The retry state machine received an event its state does not accept.
    #[error("event `{event}` is not valid in state `{state}`")]
    InvalidTransition {
        /// The state, in words.
        state: String,
        /// The event, in words.
        event: String,
    },
}

/// The result type of the planner crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
