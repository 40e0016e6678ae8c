//! Errors of the recorder.

use std::path::PathBuf;

/// What can go wrong while recording.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The Rerun SDK refused to log or to open a sink.
    #[error("rerun: {0}")]
    Rerun(#[from] crate::rr::RecordingStreamError),
    /// The recording file could not be created.
    #[error("cannot write the Rerun recording {path}: {message}")]
    File {
        /// The file.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A value that must be finite was not.
    #[error("{what} is not finite")]
    NotFinite {
        /// Which value.
        what: &'static str,
    },
    /// The joint positions do not match the chain.
    #[error("{what}: expected {expected} joint values, got {got}")]
    DimensionMismatch {
        /// Which vector.
        what: &'static str,
        /// The chain's joint count.
        expected: usize,
        /// The length given.
        got: usize,
    },
}

/// Results of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
