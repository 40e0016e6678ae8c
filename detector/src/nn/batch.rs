//! Batches of prediction windows: the predictor's inputs as flat f32 buffers.

use std::ops::Range;

use crate::{Error, Result};

/// The sizes that define a prediction window.
///
/// A window is anchored at `t_a`: the predictor sees the states `x` over `(t_a − L, t_a]`, the
/// commands `u` over the same steps, and the commands of the `H` predicted steps `(t_a, t_a + H]`;
/// it predicts the states over `(t_a, t_a + H]`. With state exclusion off it also sees, for each
/// predicted step `t_a + h`, the measured state at `t_a + h − 1` (the query states `xq`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WindowDims {
    /// L, the history length (samples).
    pub history_steps: usize,
    /// H, the prediction horizon (samples).
    pub horizon_steps: usize,
    /// The width of a state vector (3·joints for q, q̇, τ).
    pub state_dim: usize,
    /// The width of a command vector (2·joints for q and q̇ commands).
    pub command_dim: usize,
}

impl WindowDims {
    /// Values per window in `xs` (L × state width).
    pub fn xs_len(&self) -> usize {
        self.history_steps * self.state_dim
    }

    /// Values per window in `us` (L × command width).
    pub fn us_len(&self) -> usize {
        self.history_steps * self.command_dim
    }

    /// Values per window in `uf` (H × command width).
    pub fn uf_len(&self) -> usize {
        self.horizon_steps * self.command_dim
    }

    /// Values per window in a prediction or target (H × state width).
    pub fn out_len(&self) -> usize {
        self.horizon_steps * self.state_dim
    }

    /// Values per window in per-query states `xq` (H × state width).
    pub fn xq_len(&self) -> usize {
        self.horizon_steps * self.state_dim
    }
}

/// `b` windows, each stored contiguously, window after window, step after step (row-major
/// `(B, L, SX)`, `(B, L, SU)` and `(B, H, SU)` as in the PyTorch reference).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WindowBatch {
    /// The number of windows.
    pub b: usize,
    /// States up to and including the anchor, `(B, L, SX)`.
    pub xs: Vec<f32>,
    /// Commands at the same steps, `(B, L, SU)`.
    pub us: Vec<f32>,
    /// Commands of the predicted steps, `(B, H, SU)`.
    pub uf: Vec<f32>,
    /// Per-query states `(B, H, SX)` for a model with state exclusion off (query h's is the
    /// measured state at `t_a + h − 1`); empty for every other model, whose queries take the
    /// anchor state or no state at all.
    pub xq: Vec<f32>,
}

/// A borrowed run of consecutive windows of a batch (`xq` empty when the batch has none).
#[derive(Clone, Copy, Debug)]
pub(crate) struct BatchView<'a> {
    pub nb: usize,
    pub xs: &'a [f32],
    pub us: &'a [f32],
    pub uf: &'a [f32],
    pub xq: &'a [f32],
}

impl WindowBatch {
    /// A batch of `b` all-zero windows, without query states.
    pub fn zeros(b: usize, dims: WindowDims) -> Self {
        Self {
            b,
            xs: vec![0.0; b * dims.xs_len()],
            us: vec![0.0; b * dims.us_len()],
            uf: vec![0.0; b * dims.uf_len()],
            xq: Vec::new(),
        }
    }

    /// Checks that the buffers' lengths match `b` windows of `dims`, with query states exactly
    /// when `query_states` (the model's [`super::TransformerConfig::takes_query_states`]).
    ///
    /// # Errors
    /// [`Error::DimensionMismatch`] naming the buffer (`xq` for query states given to a model
    /// that takes none, or missing for one that needs them).
    pub fn check(&self, dims: WindowDims, query_states: bool) -> Result<()> {
        let xq_per = if query_states { dims.xq_len() } else { 0 };
        for (what, got, per) in [
            ("xs", self.xs.len(), dims.xs_len()),
            ("us", self.us.len(), dims.us_len()),
            ("uf", self.uf.len(), dims.uf_len()),
            ("xq", self.xq.len(), xq_per),
        ] {
            if got != self.b * per {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: self.b * per,
                    got,
                });
            }
        }
        Ok(())
    }

    /// Window `i`'s `(xs, us, uf)`.
    pub fn window(&self, i: usize, dims: WindowDims) -> (&[f32], &[f32], &[f32]) {
        (
            &self.xs[i * dims.xs_len()..][..dims.xs_len()],
            &self.us[i * dims.us_len()..][..dims.us_len()],
            &self.uf[i * dims.uf_len()..][..dims.uf_len()],
        )
    }

    /// Window `i`'s query states (`H × SX`), or an empty slice when the batch has none.
    pub fn query_states(&self, i: usize, dims: WindowDims) -> &[f32] {
        if self.xq.is_empty() {
            &[]
        } else {
            &self.xq[i * dims.xq_len()..][..dims.xq_len()]
        }
    }

    pub(crate) fn view(&self, windows: Range<usize>, dims: WindowDims) -> BatchView<'_> {
        let xq = if self.xq.is_empty() {
            &[][..]
        } else {
            &self.xq[windows.start * dims.xq_len()..windows.end * dims.xq_len()]
        };
        BatchView {
            nb: windows.len(),
            xs: &self.xs[windows.start * dims.xs_len()..windows.end * dims.xs_len()],
            us: &self.us[windows.start * dims.us_len()..windows.end * dims.us_len()],
            uf: &self.uf[windows.start * dims.uf_len()..windows.end * dims.uf_len()],
            xq,
        }
    }
}

/// Checks that a buffer has `expected` values.
pub(crate) fn check_len(what: &'static str, got: usize, expected: usize) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(Error::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DIMS: WindowDims = WindowDims {
        history_steps: 4,
        horizon_steps: 2,
        state_dim: 3,
        command_dim: 2,
    };

    #[test]
    fn lengths_are_checked_and_windows_sliced() {
        let mut batch = WindowBatch::zeros(3, DIMS);
        assert!(batch.check(DIMS, false).is_ok());
        assert!(matches!(
            batch.check(DIMS, true),
            Err(Error::DimensionMismatch {
                what: "xq",
                expected: 18,
                got: 0
            })
        ));
        batch.xq = vec![0.0; 18];
        assert!(batch.check(DIMS, true).is_ok());
        assert_eq!(batch.query_states(2, DIMS).len(), 6);
        assert_eq!(batch.view(1..3, DIMS).xq.len(), 12);
        assert!(batch.check(DIMS, false).is_err());
        batch.xq.clear();
        batch.xs[12] = 1.0;
        assert_eq!(batch.window(1, DIMS).0[0], 1.0);
        let v = batch.view(1..3, DIMS);
        assert_eq!((v.nb, v.xs.len(), v.uf.len()), (2, 24, 8));
        batch.us.pop();
        assert!(matches!(
            batch.check(DIMS, false),
            Err(Error::DimensionMismatch {
                what: "us",
                expected: 24,
                got: 23
            })
        ));
    }
}
