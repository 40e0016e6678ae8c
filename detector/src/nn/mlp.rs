//! A multilayer-perceptron predictor for the ablations: the same window, flattened.
//!
//! Input: `concat(xs, us, uf)` of one window (L·SX + L·SU + H·SU values); two hidden ReLU layers;
//! output `x_anchor + Δ` for each of the H steps, like the transformer.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::batch::{BatchView, WindowBatch, WindowDims};
use super::kernels::add_assign;
use super::linear::Linear;
use super::params::{Grads, ParamStore, Weights};
use super::safetensors_io::{load_safetensors_into, save_safetensors};
use super::window_model::{
    ShardModel, SinglePath, WindowModel, WorkPool, default_threads, forward_batch,
    loss_and_grad_batch,
};
use crate::{Error, Result};

/// The MLP predictor's sizes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpConfig {
    /// Width of both hidden layers.
    pub hidden: usize,
    /// L, the history length (samples).
    pub history_steps: usize,
    /// H, the prediction horizon (samples).
    pub horizon_steps: usize,
    /// The width of a state vector.
    pub state_dim: usize,
    /// The width of a command vector.
    pub command_dim: usize,
}

impl MlpConfig {
    /// An MLP over the paper's windows (L = 20, H = 3) for `joints` joints, 256 hidden units.
    pub fn paper(joints: usize) -> Self {
        Self {
            hidden: 256,
            history_steps: 20,
            horizon_steps: 3,
            state_dim: 3 * joints,
            command_dim: 2 * joints,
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
        for (field, v) in [
            ("hidden", self.hidden),
            ("history_steps", self.history_steps),
            ("horizon_steps", self.horizon_steps),
            ("state_dim", self.state_dim),
            ("command_dim", self.command_dim),
        ] {
            if v == 0 {
                return Err(Error::InvalidConfig {
                    field,
                    message: "must be at least 1".to_owned(),
                });
            }
        }
        Ok(())
    }

    fn input_width(&self) -> usize {
        let d = self.dims();
        d.xs_len() + d.us_len() + d.uf_len()
    }
}

/// One shard's activations and backward buffers.
#[derive(Debug, Default)]
pub(crate) struct MlpWork {
    x: Vec<f32>,
    h1: Vec<f32>,
    h2: Vec<f32>,
    pred: Vec<f32>,
    d_h1: Vec<f32>,
    d_h2: Vec<f32>,
    d_x: Vec<f32>,
}

/// The MLP predictor, tensors `fc1`, `fc2`, `head`.
pub struct Mlp {
    cfg: MlpConfig,
    params: ParamStore,
    fc1: Linear,
    fc2: Linear,
    head: Linear,
    threads: usize,
    pool: WorkPool<MlpWork>,
    single: SinglePath<MlpWork>,
}

impl std::fmt::Debug for Mlp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Mlp")
            .field("cfg", &self.cfg)
            .field("parameters", &self.params.len())
            .finish_non_exhaustive()
    }
}

impl Clone for Mlp {
    fn clone(&self) -> Self {
        let mut copy = Self::build(&self.cfg, 0);
        copy.params = self.params.clone();
        copy.threads = self.threads;
        copy
    }
}

fn relu(v: &mut [f32]) {
    for x in v {
        *x = x.max(0.0);
    }
}

fn relu_backward(d: &mut [f32], activated: &[f32]) {
    for (g, &a) in d.iter_mut().zip(activated) {
        *g = if a > 0.0 { *g } else { 0.0 };
    }
}

impl Mlp {
    /// A freshly initialised MLP (`nn.Linear` defaults, ChaCha8 seeded with `seed`).
    pub fn new(cfg: &MlpConfig, seed: u64) -> Result<Self> {
        cfg.validate()?;
        Ok(Self::build(cfg, seed))
    }

    fn build(cfg: &MlpConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let out = cfg.horizon_steps * cfg.state_dim;
        let fc1 =
            Linear::pytorch_default(&mut store, &mut rng, "fc1", (cfg.input_width(), cfg.hidden));
        let fc2 = Linear::pytorch_default(&mut store, &mut rng, "fc2", (cfg.hidden, cfg.hidden));
        let head = Linear::pytorch_default(&mut store, &mut rng, "head", (cfg.hidden, out));
        Self {
            cfg: cfg.clone(),
            params: store,
            fc1,
            fc2,
            head,
            threads: default_threads(),
            pool: WorkPool::default(),
            single: SinglePath::default(),
        }
    }

    /// The sizes.
    pub fn config(&self) -> &MlpConfig {
        &self.cfg
    }

    /// The parameters.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The parameters, for the optimiser or for editing.
    pub fn params_mut(&mut self) -> &mut ParamStore {
        &mut self.params
    }

    /// The number of threads batch calls use.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Sets the number of threads batch calls use (at least 1). Results do not depend on it.
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// Predicted states `(B, H, SX)` for every window of `batch`.
    pub fn forward(&self, batch: &WindowBatch) -> Result<Vec<f32>> {
        forward_batch(self, &self.pool, self.threads, batch)
    }

    /// The weighted MSE against `targets` and its gradient into `grads` (see [`WindowModel`]).
    pub fn loss_and_grad(
        &self,
        batch: &WindowBatch,
        targets: &[f32],
        weights: &[f32],
        grads: &mut Grads,
    ) -> Result<f32> {
        let (loss, _) = loss_and_grad_batch(
            self,
            &self.pool,
            self.threads,
            batch,
            targets,
            weights,
            grads,
            false,
        )?;
        Ok(loss)
    }

    /// Saves the weights to `path` as safetensors, atomically.
    pub fn save_safetensors(&self, path: &Path) -> Result<()> {
        save_safetensors(&self.params, path)
    }

    /// An MLP of sizes `cfg` with the weights in `path`; refuses mismatches naming the tensor.
    pub fn load_safetensors(path: &Path, cfg: &MlpConfig) -> Result<Self> {
        let mut model = Self::new(cfg, 0)?;
        load_safetensors_into(&mut model.params, path)?;
        Ok(model)
    }

    /// Predicts one window on the calling thread into `out` (`H × SX`).
    pub fn predict_one(&self, xs: &[f32], us: &[f32], uf: &[f32], out: &mut [f32]) -> Result<()> {
        self.single.predict_one(self, (xs, us, &[], uf), out)
    }

    /// Every window of `batch` through [`Self::predict_one`]'s path: bitwise equal to streaming.
    pub fn predict_windows(&self, batch: &WindowBatch) -> Result<Vec<f32>> {
        self.single.predict_windows(self, self.threads, batch)
    }
}

impl ShardModel for Mlp {
    type Work = MlpWork;

    fn dims(&self) -> WindowDims {
        self.cfg.dims()
    }

    fn params(&self) -> &ParamStore {
        &self.params
    }

    fn forward_shard(&self, p: Weights<'_>, view: BatchView<'_>, w: &mut MlpWork) {
        let dims = self.cfg.dims();
        let (nb, hid, width) = (view.nb, self.cfg.hidden, self.cfg.input_width());
        w.x.resize(nb * width, 0.0);
        for (b, row) in w.x.chunks_exact_mut(width).enumerate() {
            let (a, rest) = row.split_at_mut(dims.xs_len());
            let (u, f) = rest.split_at_mut(dims.us_len());
            a.copy_from_slice(&view.xs[b * dims.xs_len()..][..dims.xs_len()]);
            u.copy_from_slice(&view.us[b * dims.us_len()..][..dims.us_len()]);
            f.copy_from_slice(&view.uf[b * dims.uf_len()..][..dims.uf_len()]);
        }
        w.h1.resize(nb * hid, 0.0);
        w.h2.resize(nb * hid, 0.0);
        w.pred.resize(nb * dims.out_len(), 0.0);
        self.fc1.forward(p, &w.x, nb, &mut w.h1);
        relu(&mut w.h1);
        self.fc2.forward(p, &w.h1, nb, &mut w.h2);
        relu(&mut w.h2);
        self.head.forward(p, &w.h2, nb, &mut w.pred);
        let sx = dims.state_dim;
        for (r, row) in w.pred.chunks_exact_mut(sx).enumerate() {
            let b = r / dims.horizon_steps;
            let anchor = (b * dims.history_steps + dims.history_steps - 1) * sx;
            add_assign(row, &view.xs[anchor..][..sx]);
        }
    }

    fn prediction<'w>(&self, w: &'w MlpWork) -> &'w [f32] {
        &w.pred
    }

    fn backward_shard(
        &self,
        view: BatchView<'_>,
        w: &mut MlpWork,
        d_pred: &[f32],
        g: &mut [f32],
        inputs: Option<&mut WindowBatch>,
    ) {
        let p = self.params.as_slice();
        let dims = self.cfg.dims();
        let (nb, hid, width) = (view.nb, self.cfg.hidden, self.cfg.input_width());
        w.d_h1.resize(nb * hid, 0.0);
        w.d_h2.resize(nb * hid, 0.0);
        self.head
            .backward(p, &w.h2, d_pred, nb, g, Some((&mut w.d_h2, false)));
        relu_backward(&mut w.d_h2, &w.h2);
        self.fc2
            .backward(p, &w.h1, &w.d_h2, nb, g, Some((&mut w.d_h1, false)));
        relu_backward(&mut w.d_h1, &w.h1);
        let Some(inputs) = inputs else {
            self.fc1.backward(p, &w.x, &w.d_h1, nb, g, None);
            return;
        };
        w.d_x.resize(nb * width, 0.0);
        self.fc1
            .backward(p, &w.x, &w.d_h1, nb, g, Some((&mut w.d_x, false)));
        let sx = dims.state_dim;
        for (b, row) in w.d_x.chunks_exact(width).enumerate() {
            let (a, rest) = row.split_at(dims.xs_len());
            let (u, f) = rest.split_at(dims.us_len());
            inputs.xs[b * dims.xs_len()..][..dims.xs_len()].copy_from_slice(a);
            inputs.us[b * dims.us_len()..][..dims.us_len()].copy_from_slice(u);
            inputs.uf[b * dims.uf_len()..][..dims.uf_len()].copy_from_slice(f);
        }
        for (r, row) in d_pred.chunks_exact(sx).enumerate() {
            let b = r / dims.horizon_steps;
            let anchor = (b * dims.history_steps + dims.history_steps - 1) * sx;
            add_assign(&mut inputs.xs[anchor..][..sx], row);
        }
    }
}

impl WindowModel for Mlp {
    fn dims(&self) -> WindowDims {
        self.cfg.dims()
    }

    fn params(&self) -> &ParamStore {
        &self.params
    }

    fn params_mut(&mut self) -> &mut ParamStore {
        &mut self.params
    }

    fn threads(&self) -> usize {
        self.threads
    }

    fn set_threads(&mut self, threads: usize) {
        Mlp::set_threads(self, threads);
    }

    fn forward(&self, batch: &WindowBatch) -> Result<Vec<f32>> {
        Mlp::forward(self, batch)
    }

    fn loss_and_grad(
        &self,
        batch: &WindowBatch,
        targets: &[f32],
        weights: &[f32],
        grads: &mut Grads,
    ) -> Result<f32> {
        Mlp::loss_and_grad(self, batch, targets, weights, grads)
    }
}

impl Mlp {
    /// The loss and its gradient with respect to the inputs, like
    /// [`super::CopreTransformer::loss_and_input_grad`].
    pub fn loss_and_input_grad(
        &self,
        batch: &WindowBatch,
        targets: &[f32],
        weights: &[f32],
    ) -> Result<(f32, WindowBatch)> {
        let mut grads = Grads::new(&self.params);
        let (loss, inputs) = loss_and_grad_batch(
            self,
            &self.pool,
            self.threads,
            batch,
            targets,
            weights,
            &mut grads,
            true,
        )?;
        Ok((loss, inputs.unwrap_or_default()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};

    #[test]
    fn gradients_match_finite_differences() {
        let cfg = MlpConfig {
            hidden: 7,
            history_steps: 3,
            horizon_steps: 2,
            state_dim: 3,
            command_dim: 2,
        };
        let model = Mlp::new(&cfg, 5).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        let dims = cfg.dims();
        let b = 2;
        let batch = WindowBatch {
            b,
            xs: random_vec(&mut rng, b * dims.xs_len(), 1.0),
            us: random_vec(&mut rng, b * dims.us_len(), 1.0),
            uf: random_vec(&mut rng, b * dims.uf_len(), 1.0),
            xq: Vec::new(),
        };
        let targets = random_vec(&mut rng, b * dims.out_len(), 1.0);
        let weights = [0.2, 0.5, 1.0];
        let mut grads = Grads::new(model.params());
        model
            .loss_and_grad(&batch, &targets, &weights, &mut grads)
            .unwrap();
        let loss_at = |p: &[f32]| {
            let mut m = model.clone();
            m.params_mut().as_mut_slice().copy_from_slice(p);
            f64::from(m.loss(&batch, &targets, &weights).unwrap())
        };
        check_param_grad(model.params(), grads.as_slice(), loss_at, None);
        let (_, inputs) = model
            .loss_and_input_grad(&batch, &targets, &weights)
            .unwrap();
        let with = |f: &dyn Fn(&mut WindowBatch)| {
            let mut b = batch.clone();
            f(&mut b);
            f64::from(model.loss(&b, &targets, &weights).unwrap())
        };
        check_input_grad(&batch.xs, &inputs.xs, |x| {
            with(&|b| b.xs.copy_from_slice(x))
        });
        check_input_grad(&batch.us, &inputs.us, |x| {
            with(&|b| b.us.copy_from_slice(x))
        });
        check_input_grad(&batch.uf, &inputs.uf, |x| {
            with(&|b| b.uf.copy_from_slice(x))
        });
    }
}
