//! The predictor families of the ablation (persistence, ridge, MLP, GRU; the transformer is
//! CoPRE's): 20 history samples, H = 3 command input, full-state targets, each a
//! [`crate::TorquePredictor`], scored and calibrated like CoPRE.

pub(crate) mod common;
pub(crate) mod fit;
pub mod gru;
pub mod mlp;
pub mod persistence;
pub mod ridge;
pub(crate) mod shards;
