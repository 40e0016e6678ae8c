//! Batches of prediction windows: the predictor's inputs as flat f32 buffers.

use std::ops::Range;

use crate::{Error, Result};

/// The sizes that define a prediction window.
///
/// A window is anchored at `t_a`: the predictor sees the states `x` over `(t_a − L, t_a]`, the
/// commands `u` over the same steps, and the commands of the `H` predicted steps `(t_a, t_a + H]`;
/// it predicts the states over `(t_a, t_a + H]`.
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
}

/// A borrowed run of consecutive windows of a batch.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BatchView<'a> {
    pub nb: usize,
    pub xs: &'a [f32],
    pub us: &'a [f32],
    pub uf: &'a [f32],
}

impl WindowBatch {
    /// A batch of `b` all-zero windows.
    pub fn zeros(b: usize, dims: WindowDims) -> Self {
        Self {
            b,
            xs: vec![0.0; b * dims.xs_len()],
            us: vec![0.0; b * dims.us_len()],
            uf: vec![0.0; b * dims.uf_len()],
        }
    }

    /// Checks that the buffers' lengths match `b` windows of `dims`.
    pub fn check(&self, dims: WindowDims) -> Result<()> {
        for (what, got, per) in [
            ("xs", self.xs.len(), dims.xs_len()),
            ("us", self.us.len(), dims.us_len()),
            ("uf", self.uf.len(), dims.uf_len()),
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

    pub(crate) fn view(&self, windows: Range<usize>, dims: WindowDims) -> BatchView<'_> {
        BatchView {
            nb: windows.len(),
            xs: &self.xs[windows.start * dims.xs_len()..windows.end * dims.xs_len()],
            us: &self.us[windows.start * dims.us_len()..windows.end * dims.us_len()],
            uf: &self.uf[windows.start * dims.uf_len()..windows.end * dims.uf_len()],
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
        assert!(batch.check(DIMS).is_ok());
        batch.xs[12] = 1.0;
        assert_eq!(batch.window(1, DIMS).0[0], 1.0);
        let v = batch.view(1..3, DIMS);
        assert_eq!((v.nb, v.xs.len(), v.uf.len()), (2, 24, 8));
        batch.us.pop();
        assert!(matches!(
            batch.check(DIMS),
            Err(Error::DimensionMismatch {
                what: "us",
                expected: 24,
                got: 23
            })
        ));
    }
}
