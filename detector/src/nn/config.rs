//! The CoPRE predictor's architecture as a serialisable configuration.

use serde::{Deserialize, Serialize};

use super::batch::WindowDims;
use crate::{Error, Result};

/// The transformer predictor's architecture and window sizes. [`TransformerConfig::paper`] gives
/// the paper's values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransformerConfig {
    /// Token width.
    pub d_model: usize,
    /// Attention heads (must divide `d_model`).
    pub heads: usize,
    /// Encoder layers.
    pub encoder_layers: usize,
    /// Decoder layers.
    pub decoder_layers: usize,
    /// Feed-forward hidden width.
    pub ff: usize,
    /// L, the history length (samples).
    pub history_steps: usize,
    /// H, the prediction horizon (samples).
    pub horizon_steps: usize,
    /// The width of a state vector (3·joints: q, q̇, τ).
    pub state_dim: usize,
    /// The width of a command vector (2·joints).
    pub command_dim: usize,
    /// The layer norms' ε (PyTorch's default 1e-5).
    pub layer_norm_eps: f32,
}

impl TransformerConfig {
    /// The paper's predictor for an arm with `joints` joints: d_model 96, 4 heads, 2 encoder and 2
    /// decoder layers, feed-forward 192, L = 20, H = 3, states (q, q̇, τ) and commands (q, q̇).
    pub fn paper(joints: usize) -> Self {
        Self {
            d_model: 96,
            heads: 4,
            encoder_layers: 2,
            decoder_layers: 2,
            ff: 192,
            history_steps: 20,
            horizon_steps: 3,
            state_dim: 3 * joints,
            command_dim: 2 * joints,
            layer_norm_eps: 1e-5,
        }
    }

    /// The window sizes.
    pub fn dims(&self) -> WindowDims {
        WindowDims {
            history_steps: self.history_steps,
            horizon_steps: self.horizon_steps,
            state_dim: self.state_dim,
            command_dim: self.command_dim,
        }
    }

    /// Checks that the sizes are usable.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            ("d_model", self.d_model),
            ("heads", self.heads),
            ("ff", self.ff),
            ("history_steps", self.history_steps),
            ("horizon_steps", self.horizon_steps),
            ("state_dim", self.state_dim),
            ("command_dim", self.command_dim),
        ];
        for (field, v) in positive {
            if v == 0 {
                return Err(Error::InvalidConfig {
                    field,
                    message: "must be at least 1".to_owned(),
                });
            }
        }
        if !self.d_model.is_multiple_of(self.heads) {
            return Err(Error::InvalidConfig {
                field: "heads",
                message: format!(
                    "{} heads do not divide d_model {}",
                    self.heads, self.d_model
                ),
            });
        }
        if !(self.layer_norm_eps.is_finite() && self.layer_norm_eps > 0.0) {
            return Err(Error::InvalidConfig {
                field: "layer_norm_eps",
                message: format!("must be positive, got {}", self.layer_norm_eps),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_config_is_valid_and_round_trips_through_json() {
        let cfg = TransformerConfig::paper(6);
        cfg.validate().unwrap();
        assert_eq!((cfg.state_dim, cfg.command_dim), (18, 12));
        let text = serde_json::to_string(&cfg).unwrap();
        let back: TransformerConfig = serde_json::from_str(&text).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn inconsistent_sizes_are_refused_naming_the_field() {
        let mut cfg = TransformerConfig::paper(7);
        cfg.heads = 5;
        assert!(matches!(
            cfg.validate(),
            Err(Error::InvalidConfig { field: "heads", .. })
        ));
        cfg.heads = 4;
        cfg.horizon_steps = 0;
        assert!(matches!(
            cfg.validate(),
            Err(Error::InvalidConfig {
                field: "horizon_steps",
                ..
            })
        ));
    }
}
