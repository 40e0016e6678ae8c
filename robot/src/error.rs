//! The error type of the robot crate.

use std::path::PathBuf;

/// Everything that can go wrong in the robot crate. Each variant names what a user must fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file is larger than copre reads (files are read whole into memory).
    #[error(
        "{}: the {what} is larger than {limit} bytes, the most copre reads; is this the right \
         file?{}",
        path.display(),
        if *what == "recording" { " (a recording can be split by time)" } else { "" }
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What the file is (`URDF`, `recording`, ...).
        what: &'static str,
        /// The largest size accepted, in bytes.
        limit: u64,
    },
    /// The URDF text could not be parsed or is inconsistent.
    #[error("URDF {origin}: {message}")]
    Urdf {
        /// Where the URDF came from (a path, or `<string>`).
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A URDF nests elements deeper than [`crate::MAX_URDF_DEPTH`]: a hostile file (a robot
    /// description nests a handful of levels), refused before the XML parser recurses into it.
    #[error(
        "URDF {origin}: line {line}: elements nest deeper than {limit} levels; this is not a \
         robot description"
    )]
    UrdfTooDeep {
        /// Where the URDF came from.
        origin: String,
        /// The line (from 1) of the element that went past the limit.
        line: usize,
        /// The deepest nesting accepted.
        limit: usize,
    },
    /// A URDF's inertial or joint limit is physically impossible (a negative or
    /// non-positive-definite inertia, a massless robot, an infinite or reversed limit).
    /// [`crate::ChainOptions::allow_nonphysical`] accepts such a model on purpose.
    #[error("URDF {origin}: {element}: {field} = {value} is not physical: expected {expected}")]
    Nonphysical {
        /// Where the URDF came from.
        origin: String,
        /// The element, for example ``link `forearm` inertial`` or ``joint `j2` limit``.
        element: String,
        /// The field, for example `mass`, `inertia` or `velocity`.
        field: &'static str,
        /// The offending value, as written.
        value: String,
        /// What would be physical.
        expected: String,
    },
    /// A joint kind copre does not model (prismatic, floating, planar, spherical).
    #[error(
        "joint `{joint}` is {kind}; only revolute, continuous and fixed joints (without mimic) \
         are supported"
    )]
    UnsupportedJoint {
        /// The joint's name.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A link named on the command line or in a config is not in the model.
    #[error("link `{link}` is not in the model (links: {available})")]
    LinkNotFound {
        /// The missing link.
        link: String,
        /// The links that exist, comma separated.
        available: String,
    },
    /// The tip link does not descend from the base link.
    #[error("link `{tip}` is not below `{base}` in the kinematic tree")]
    NoChain {
        /// The base link.
        base: String,
        /// The tip link.
        tip: String,
    },
    /// A vector had the wrong number of entries.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// What the vector is.
        what: String,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("joint `{joint}`: {field} is not finite ({value})")]
    NotFinite {
        /// The joint.
        joint: String,
        /// The field (for example `q_rad`).
        field: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A command exceeds a joint limit; nothing was sent.
    #[error("joint `{joint}`: {field} = {value} is outside the limit {limit}")]
    OutOfLimit {
        /// The joint.
        joint: String,
        /// The field (for example `q_rad`).
        field: &'static str,
        /// The offending value.
        value: f64,
        /// The limit, written as the range or bound that was violated.
        limit: String,
    },
    /// A recording file is malformed, truncated or missing something copre needs.
    #[error("{}: {message}", path.display())]
    Recording {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// The arm (driver, simulator or replay) reported a failure.
    #[error("arm: {message}")]
    Arm {
        /// What failed.
        message: String,
    },
    /// A configuration value is out of its valid range.
    #[error("{name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        /// The parameter, with its unit (for example `dt_secs`).
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What would be valid.
        expected: &'static str,
    },
    /// A CAN interface is missing, down, or failed (the ARX driver's transport).
    #[error("CAN interface `{interface}`: {message}")]
    Can {
        /// The interface name (for example `can0`, or `virtual`).
        interface: String,
        /// What is wrong and what to do about it.
        message: String,
    },
    /// The mass matrix is not positive definite (a model with a massless moving subtree).
    #[error("the mass matrix is not positive definite; does every moving link carry mass?")]
    SingularMassMatrix,
}

/// The result type of the robot crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
