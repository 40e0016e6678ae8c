//! The CoPRE predictor's architecture as a serialisable configuration.

use serde::{Deserialize, Serialize};

use super::batch::WindowDims;
use crate::{Error, Result};

/// How the decoder produces its H predicted states.
///
/// Serialised as `"direct"` or `"autoregressive"`; a config without the field is
/// [`Decoding::Direct`], the paper's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Decoding {
    /// The paper's: all H queries in one pass, each adding its predicted change to its query
    /// state (the anchor state under state exclusion); no predicted state is fed back.
    #[default]
    Direct,
    /// The ablation "autoregressive rollout" (paper Fig. ablation (g)): query 1 takes the anchor
    /// state, query h + 1 takes the state query h predicted, one step at a time. Training
    /// back-propagates through the rollout (the loss sees the predictions exactly as they are
    /// used), not teacher forcing, which would make training equal to exclusion off. Requires
    /// state exclusion: measured states inside the interval are what the rollout replaces.
    Autoregressive,
}

fn yes() -> bool {
    true
}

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
    /// State exclusion (the paper's default, `true`): every decoder query takes the anchor state.
    /// With `false` (the ablation), query h takes the measured state at `t_a + h − 1`, carried in
    /// [`super::WindowBatch::xq`]. Absent in a config file means `true`.
    #[serde(default = "yes")]
    pub state_exclusion: bool,
    /// Direct (the paper's) or autoregressive decoding. Absent in a config file means direct.
    #[serde(default)]
    pub decoding: Decoding,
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
            state_exclusion: true,
            decoding: Decoding::Direct,
        }
    }

    /// Whether a batch must carry per-query states ([`super::WindowBatch::xq`]): with state
    /// exclusion off.
    pub fn takes_query_states(&self) -> bool {
        !self.state_exclusion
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
        if self.decoding == Decoding::Autoregressive && !self.state_exclusion {
            return Err(Error::InvalidConfig {
                field: "decoding",
                message: "autoregressive decoding feeds back predicted states in place of the \
                          measured ones, so it needs state_exclusion = true"
                    .to_owned(),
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
        let variant = TransformerConfig {
            decoding: Decoding::Autoregressive,
            ..cfg.clone()
        };
        let text = serde_json::to_string(&variant).unwrap();
        assert!(text.contains(r#""decoding":"autoregressive""#), "{text}");
        assert_eq!(
            serde_json::from_str::<TransformerConfig>(&text).unwrap(),
            variant
        );
    }

    /// A config.json written before the exclusion and decoding fields existed still loads, as the
    /// paper's variant.
    #[test]
    fn configs_without_the_variant_fields_load_as_the_paper_variant() {
        let mut value = serde_json::to_value(TransformerConfig::paper(6)).unwrap();
        let map = value.as_object_mut().unwrap();
        map.remove("state_exclusion");
        map.remove("decoding");
        let back: TransformerConfig = serde_json::from_value(value).unwrap();
        assert!(back.state_exclusion);
        assert_eq!(back.decoding, Decoding::Direct);
    }

    #[test]
    fn autoregressive_decoding_without_state_exclusion_is_refused() {
        let cfg = TransformerConfig {
            state_exclusion: false,
            decoding: Decoding::Autoregressive,
            ..TransformerConfig::paper(6)
        };
        assert!(matches!(
            cfg.validate(),
            Err(Error::InvalidConfig {
                field: "decoding",
                ..
            })
        ));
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
