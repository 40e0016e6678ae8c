//! The motion stack's errors.

/// What can go wrong turning a path into joint commands.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The inverse kinematics found no joint configuration for a pose of a motion.
    #[error(
        "no joint configuration reaches {what} (residual {position_error_m} m, {orientation_error_rad} rad)"
    )]
    Unreachable {
        /// Which pose of which motion.
        what: String,
        /// Position residual of the best solution, m.
        position_error_m: f64,
        /// Orientation residual of the best solution, rad.
        orientation_error_rad: f64,
    },
    /// Following the path would move a joint faster than its speed bound.
    #[error(
        "the path moves joint {joint} at {speed_rad_s:.3} rad/s, over its bound of {limit_rad_s:.3} rad/s"
    )]
    TooFast {
        /// The joint's URDF name.
        joint: String,
        /// The speed the step needs, rad/s.
        speed_rad_s: f64,
        /// The joint's bound, rad/s.
        limit_rad_s: f64,
    },
}

/// Results of the motion stack.
pub type Result<T, E = Error> = std::result::Result<T, E>;
