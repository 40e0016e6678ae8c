//! The error type of the detector crate.

use std::path::PathBuf;

/// Everything that can go wrong in the detector crate. Each variant names what a user must fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A model configuration is inconsistent (for example `d_model` not divisible by `heads`).
    #[error("invalid model configuration: {field}: {message}")]
    InvalidConfig {
        /// The offending field.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// A buffer handed to the network has the wrong length for the model's configuration.
    #[error("{what}: expected {expected} values, got {got}")]
    DimensionMismatch {
        /// What the buffer is (for example `xs`).
        what: &'static str,
        /// The length the configuration implies.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// Two parameter sets (a model and its gradients or optimiser state) do not have the same layout.
    #[error("parameter layout mismatch: {message}")]
    LayoutMismatch {
        /// What differs.
        message: String,
    },
    /// No parameter of that name exists in the model.
    #[error("no parameter named `{name}`")]
    UnknownParameter {
        /// The name asked for.
        name: String,
    },
    /// A weights file lacks a tensor the model needs.
    #[error("{}: tensor `{name}` is missing", path.display())]
    MissingTensor {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name.
        name: String,
    },
    /// A weights file holds a tensor with a shape the model's configuration does not imply.
    #[error(
        "{}: tensor `{name}` has shape {}, the model needs {}",
        path.display(),
        shape_text(got),
        shape_text(expected)
    )]
    MisshapedTensor {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name.
        name: String,
        /// The shape the configuration implies.
        expected: Vec<usize>,
        /// The shape in the file.
        got: Vec<usize>,
    },
    /// A weights file holds a tensor that is not 32-bit float.
    #[error("{}: tensor `{name}` is {dtype}, the model needs F32", path.display())]
    WrongDtype {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name.
        name: String,
        /// The dtype in the file.
        dtype: String,
    },
    /// A weights file holds a tensor the model does not have (a different architecture).
    #[error("{}: tensor `{name}` is not a parameter of this model", path.display())]
    UnexpectedTensor {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name.
        name: String,
    },
    /// A weights file is not valid safetensors.
    #[error("{}: not a valid safetensors file: {message}", path.display())]
    Safetensors {
        /// The weights file.
        path: PathBuf,
        /// What the parser reported.
        message: String,
    },
    /// A recording cannot be used (the robot crate's error, naming the file).
    #[error(transparent)]
    Robot(#[from] copre_robot::Error),
    /// Training, calibration or detection data are unusable (too short, no windows, wrong joints).
    #[error("{}: {message}", path.display())]
    Data {
        /// The recording, manifest or folder.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// A model folder is incomplete, damaged or does not match what it is used with.
    #[error("{}: {field}: {message}", path.display())]
    Artifact {
        /// The model folder or file.
        path: PathBuf,
        /// The field (of config.json) or tensor that is wrong.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A value of a model folder lies outside the range copre accepts (an absurd size, a
    /// non-finite or non-positive scale); refused before anything is allocated from it.
    #[error("{}: {field} = {value} is out of range: expected {expected}", path.display())]
    OutOfRange {
        /// The model file (`config.json`).
        path: PathBuf,
        /// The field, as a JSON path (for example `architecture.d_model`).
        field: String,
        /// The offending value, as written.
        value: String,
        /// What would be accepted (a range or a condition).
        expected: String,
    },
    /// The weights file does not hash to the SHA-256 that `config.json` records for it (the
    /// file was damaged or replaced after the model was written).
    #[error(
        "{}: SHA-256 is {got}, config.json records {expected}; the weights file was damaged or \
         replaced (retrain, or restore the folder)",
        path.display()
    )]
    WeightsChecksum {
        /// The weights file.
        path: PathBuf,
        /// The digest recorded in `config.json`, lower-case hex.
        expected: String,
        /// The digest of the file, lower-case hex.
        got: String,
    },
    /// A weight is NaN, infinite or absurdly large: the model would be a blind detector.
    #[error(
        "{}: tensor `{tensor}` value {index} is {value}: expected a finite weight with \
         |w| <= {max_abs}",
        path.display()
    )]
    BadWeight {
        /// The weights file.
        path: PathBuf,
        /// The tensor's name.
        tensor: String,
        /// The flat index of the first offending value in the tensor.
        index: usize,
        /// The value.
        value: f32,
        /// The largest magnitude accepted.
        max_abs: f32,
    },
    /// Training diverged: a loss is NaN or infinite. Nothing is written.
    #[error(
        "training diverged: the {which} loss of epoch {epoch} is {loss}; check the data for \
         extreme values or lower the learning rate"
    )]
    Diverged {
        /// The epoch, from 1.
        epoch: usize,
        /// `training` or `validation`.
        which: &'static str,
        /// The loss.
        loss: f64,
    },
    /// A requested variant is not implemented (yet).
    #[error("unsupported: {what}")]
    Unsupported {
        /// What was asked for and why it is refused.
        what: String,
    },
}

/// The result type of the detector crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A bounded read's error ([`copre_robot::input`]) as this crate's: an I/O error stays
    /// [`Error::Io`] (naming the file), a file too large is [`Error::Robot`].
    pub(crate) fn from_read(e: copre_robot::Error) -> Self {
        match e {
            copre_robot::Error::Io { path, source } => Self::Io { path, source },
            other => Self::Robot(other),
        }
    }
}

/// A tensor shape as `3 × 4` (`scalar` for no dimensions).
fn shape_text(shape: &[usize]) -> String {
    if shape.is_empty() {
        return "scalar".to_owned();
    }
    shape
        .iter()
        .map(usize::to_string)
        .collect::<Vec<_>>()
        .join(" × ")
}
