//! A small CPU neural-network engine for the CoPRE predictor.
//!
//! Hand-written forward and backward passes for the layer types the predictor needs, on the
//! `gemm` crate's matrix kernels, in f32:
//!
//! - layers: [`Linear`], [`LayerNorm`], [`MultiheadAttention`] (self, causal and cross),
//!   [`FeedForward`], the post-norm encoder and decoder layers, and the recurrent [`Gru`] and
//!   [`Lstm`] for the predictor families of the ablations;
//! - predictors: [`CopreTransformer`] (the paper's, equal to the PyTorch reference) and [`Mlp`]
//!   (ablations), both [`WindowModel`]s;
//! - training: the weighted MSE of [`loss`], [`AdamW`], seeded PyTorch-like [`Init`];
//! - files: [`safetensors_io`].
//!
//! Parameters live in one flat [`ParamStore`]; a layer keeps the [`ParamId`]s of its tensors and
//! takes the flat buffer in `forward`/`backward`, with its activations in an explicit cache; a new
//! predictor implements the crate's per-shard trait and gets batching, deterministic threading
//! ([`window_model`]), the loss and the optimiser for free.

mod adamw;
mod attention;
mod attention_core;
mod batch;
pub mod bench;
mod cells;
mod config;
mod decoder_layer;
mod encoder_layer;
mod feed_forward;
#[cfg(test)]
mod gradcheck;
mod gru;
mod init;
mod kernels;
mod layer_norm;
mod linear;
pub mod loss;
mod lstm;
mod matmul;
mod mlp;
mod params;
mod recurrent;
pub mod safetensors_io;
mod transformer;
pub mod window_model;

pub use self::adamw::AdamW;
pub use self::attention::{AttentionCache, AttentionScratch, MultiheadAttention};
pub use self::batch::{WindowBatch, WindowDims};
pub use self::config::{Decoding, TransformerConfig};
pub use self::decoder_layer::{DecoderLayer, DecoderLayerCache};
pub use self::encoder_layer::{EncoderLayer, EncoderLayerCache, LayerScratch};
pub use self::feed_forward::FeedForward;
pub use self::gru::{Gru, GruCache};
pub use self::init::Init;
pub(crate) use self::init::unit_uniform;
pub use self::layer_norm::{LayerNorm, LayerNormCache};
pub use self::linear::Linear;
pub use self::loss::group_mean_weights;
pub use self::lstm::{Lstm, LstmCache};
pub use self::mlp::{Mlp, MlpConfig};
pub use self::params::{Grads, ParamId, ParamSpec, ParamStore, Weights};
pub use self::recurrent::OutputGrad;
pub use self::transformer::CopreTransformer;
pub use self::window_model::{WindowModel, default_threads};
