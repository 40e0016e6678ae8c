//! The CoPRE contact detector: the nominal-state predictor and the CPU engine that trains it.
//!
//! [`nn`] is a small neural-network engine written for the paper's predictor: hand-written forward
//! and backward passes for the few layer types it needs (linear, layer norm, multi-head attention,
//! feed-forward, the post-norm transformer), AdamW, seeded initialisation and safetensors I/O, on
//! top of the `gemm` crate's matrix products. Training is deterministic: the same seed gives the
//! same weights bit for bit, for any thread count.
//!
//! This crate runs on real robots: it must never depend on the simulator, the viewer or the
//! command-line stack (rapier, rerun, clap, anyhow); `.ci/dependency-direction` enforces it.

mod error;
pub mod nn;

pub mod artifact;
pub mod baselines;
pub mod bench;
pub mod calibrate;
pub mod data;
pub mod dataset;
pub mod drift;
pub mod fa_prediction;
pub mod families;
pub mod isolate;
pub mod limits;
pub mod method;
pub mod method_predictor;
pub mod metrics;
pub mod operating;
pub mod predictor;
pub mod rate;
pub mod score;
pub mod stream;
pub mod temporal;
pub mod train;

pub use self::artifact::{ArtifactConfig, CalibrationRecord, ModelArtifact};
pub use self::error::{Error, Result};
pub use self::method::{Method, MethodConfig, RobotKind, train_method, windows_for};
pub use self::method_predictor::{Architecture, MethodPredictor};
pub use self::predictor::{TorquePredictor, TransformerPredictor};
pub use self::stream::{
    Decision, DetectorOutput, FROZEN_SIGNAL_SECS, FaultKind, FrozenSignal, StreamingDetector,
    evaluate_run, evaluate_session, score_run,
};
pub use self::train::{EpochReport, TrainConfig, TrainOutcome, TrainingSummary, train};
