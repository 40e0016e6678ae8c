//! The error type of the simulator crate.

/// Everything that can go wrong in the simulator. Each variant names what a caller must fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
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
    /// A per-joint vector has the wrong length.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// What the vector is.
        what: &'static str,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// An object handle does not belong to this scene.
    #[error("object #{index} is not in the scene (it holds {count} objects)")]
    UnknownObject {
        /// The index of the handle.
        index: usize,
        /// How many objects the scene holds.
        count: usize,
    },
    /// A probe handle does not belong to this scene.
    #[error("probe #{index} is not in the scene (it holds {count} probes)")]
    UnknownProbe {
        /// The index of the handle.
        index: usize,
        /// How many probes the scene holds.
        count: usize,
    },
    /// The scene has no end effector; call `Scene::set_end_effector` first.
    #[error("the scene has no end effector; set one before driving or reading it")]
    NoEndEffector,
    /// The gauge pushed for its whole travel and the stack never started to slide.
    #[error(
        "the stack did not slide within {travel_m} m of probe travel (peak force {peak_force_n} N)"
    )]
    NoSliding {
        /// The probe travel, m.
        travel_m: f64,
        /// The largest force seen, N.
        peak_force_n: f64,
    },
    /// The robot layer failed (a model, a command outside the limits, a recording).
    #[error(transparent)]
    Robot(#[from] copre_robot::Error),
    /// A file or folder could not be read or written (the cause is the error's source).
    #[error("{}", path.display())]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A motion the motion stack cannot turn into joint commands (an unreachable pose, a path
    /// too fast for the joints).
    #[error(transparent)]
    Motion(#[from] copre_motion::Error),
    /// A protocol folder or manifest is not what `copre sim record` writes.
    #[error("{}: {message}", path.display())]
    Protocol {
        /// The folder or manifest.
        path: std::path::PathBuf,
        /// What is wrong.
        message: String,
    },
}

/// The result type of the simulator crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
