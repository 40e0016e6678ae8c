//! The CoPRE predictor: a post-norm encoder–decoder transformer over one prediction window.
//!
//! It equals `CoPRE` in `shared/bench/torch_reference.py` (PyTorch's `nn.Transformer` defaults:
//! post-norm layers, ReLU, no dropout, layer-norm ε 1e-5, a final layer norm after the encoder and
//! after the decoder), with the same tensor names:
//!
//! - encoder tokens: `enc_in(concat(x_l, u_l)) + enc_pos[l]` for the L history steps;
//! - decoder queries: `dec_in(concat(x_anchor, u_h)) + dec_step[h]` for the H predicted steps,
//!   all sharing the anchor state (the last history state);
//! - causal self-attention among the queries, cross-attention to the encoder output;
//! - output: `x_anchor + out(y_h)` — a change added to the anchor, no autoregression.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::batch::{BatchView, WindowBatch, WindowDims};
use super::config::TransformerConfig;
use super::decoder_layer::{DecoderLayer, DecoderLayerCache, DecoderShape};
use super::encoder_layer::{EncoderLayer, EncoderLayerCache, LayerScratch};
use super::init::Init;
use super::kernels::{add_assign, add_row_to_rows};
use super::layer_norm::{LayerNorm, LayerNormCache};
use super::linear::Linear;
use super::params::{Grads, ParamId, ParamStore, Weights};
use super::safetensors_io::{load_safetensors_into, save_safetensors};
use super::window_model::{
    ShardModel, SinglePath, WindowModel, WorkPool, default_threads, forward_batch,
    loss_and_grad_batch,
};
use crate::Result;

/// Activations of one shard kept for the backward pass, and the backward pass's buffers.
#[derive(Debug, Default)]
pub(crate) struct TransformerWork {
    enc_x: Vec<f32>,
    enc_h0: Vec<f32>,
    enc: Vec<EncoderLayerCache>,
    enc_norm: LayerNormCache,
    mem: Vec<f32>,
    dec_x: Vec<f32>,
    dec_h0: Vec<f32>,
    dec: Vec<DecoderLayerCache>,
    dec_norm: LayerNormCache,
    y: Vec<f32>,
    pred: Vec<f32>,
    scratch: LayerScratch,
    d_a: Vec<f32>,
    d_b: Vec<f32>,
    d_mem: Vec<f32>,
    d_enc_x: Vec<f32>,
    d_dec_x: Vec<f32>,
}

/// The CoPRE transformer predictor with its parameters.
///
/// Batch calls split the batch into fixed shards and run them on [`Self::threads`] threads; the
/// results are bitwise identical for any thread count.
pub struct CopreTransformer {
    cfg: TransformerConfig,
    params: ParamStore,
    enc_in: Linear,
    enc_pos: ParamId,
    dec_in: Linear,
    dec_step: ParamId,
    encoder: Vec<EncoderLayer>,
    enc_norm: LayerNorm,
    decoder: Vec<DecoderLayer>,
    dec_norm: LayerNorm,
    out: Linear,
    threads: usize,
    pool: WorkPool<TransformerWork>,
    single: SinglePath<TransformerWork>,
}

impl std::fmt::Debug for CopreTransformer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CopreTransformer")
            .field("cfg", &self.cfg)
            .field("parameters", &self.params.len())
            .field("threads", &self.threads)
            .finish_non_exhaustive()
    }
}

impl Clone for CopreTransformer {
    fn clone(&self) -> Self {
        let mut copy = Self::build(&self.cfg, 0);
        copy.params = self.params.clone();
        copy.threads = self.threads;
        copy
    }
}

impl CopreTransformer {
    /// A freshly initialised predictor (PyTorch's default initialisation, drawn from a ChaCha8
    /// generator seeded with `seed`), using [`default_threads`] threads.
    pub fn new(cfg: &TransformerConfig, seed: u64) -> Result<Self> {
        cfg.validate()?;
        Ok(Self::build(cfg, seed))
    }

    fn build(cfg: &TransformerConfig, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let (d, e) = (cfg.d_model, cfg.state_dim + cfg.command_dim);
        let layer = (cfg.d_model, cfg.heads, cfg.ff, cfg.layer_norm_eps);
        let s = &mut store;
        let r = &mut rng;
        // PyTorch's `named_parameters` order: the module's own tensors, then its children's.
        let enc_pos = s.add("enc_pos", &[cfg.history_steps, d], Init::Zeros, r);
        let dec_step = s.add("dec_step", &[cfg.horizon_steps, d], Init::Zeros, r);
        let enc_in = Linear::pytorch_default(s, r, "enc_in", (e, d));
        let dec_in = Linear::pytorch_default(s, r, "dec_in", (e, d));
        let encoder = (0..cfg.encoder_layers)
            .map(|i| EncoderLayer::new(s, r, &format!("tf.encoder.layers.{i}."), layer))
            .collect();
        let enc_norm = LayerNorm::new(s, r, "tf.encoder.norm", d, cfg.layer_norm_eps);
        let decoder = (0..cfg.decoder_layers)
            .map(|i| DecoderLayer::new(s, r, &format!("tf.decoder.layers.{i}."), layer))
            .collect();
        let dec_norm = LayerNorm::new(s, r, "tf.decoder.norm", d, cfg.layer_norm_eps);
        let out = Linear::pytorch_default(s, r, "out", (d, cfg.state_dim));
        Self {
            cfg: cfg.clone(),
            params: store,
            enc_in,
            enc_pos,
            dec_in,
            dec_step,
            encoder,
            enc_norm,
            decoder,
            dec_norm,
            out,
            threads: default_threads(),
            pool: WorkPool::default(),
            single: SinglePath::default(),
        }
    }

    /// The architecture.
    pub fn config(&self) -> &TransformerConfig {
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

    /// Predicts one window on the calling thread into `out` (`H × SX`), reusing buffers kept in
    /// the model: the streaming detector's path. `xs` is `L × SX`, `us` is `L × SU`, `uf` is
    /// `H × SU`.
    ///
    /// It uses kernels tuned for a single window, so its result equals [`Self::forward`]'s to
    /// float rounding (about 1e-6 relative), not bit for bit; [`Self::predict_windows`] is the
    /// batch form that is bitwise equal to it.
    pub fn predict_one(&self, xs: &[f32], us: &[f32], uf: &[f32], out: &mut [f32]) -> Result<()> {
        self.single.predict_one(self, (xs, us, uf), out)
    }

    /// Every window of `batch` through [`Self::predict_one`]'s path (on [`Self::threads`]
    /// threads): bitwise equal to streaming the windows one by one, `(B, H, SX)` flat.
    pub fn predict_windows(&self, batch: &WindowBatch) -> Result<Vec<f32>> {
        self.single.predict_windows(self, self.threads, batch)
    }

    /// Saves the weights to `path` as safetensors, atomically, under PyTorch's names.
    pub fn save_safetensors(&self, path: &Path) -> Result<()> {
        save_safetensors(&self.params, path)
    }

    /// A predictor of architecture `cfg` with the weights in `path`. Refuses, naming the tensor, a
    /// missing, misshaped or unexpected tensor.
    pub fn load_safetensors(path: &Path, cfg: &TransformerConfig) -> Result<Self> {
        let mut model = Self::new(cfg, 0)?;
        load_safetensors_into(&mut model.params, path)?;
        Ok(model)
    }

    /// The loss of [`WindowModel::loss_and_grad`] with its gradient into `grads`.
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

    /// The loss and its gradient with respect to the inputs (`xs`, `us`, `uf` in a batch of the
    /// same shape), for sensitivity analysis and gradient checks.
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

impl ShardModel for CopreTransformer {
    type Work = TransformerWork;

    fn dims(&self) -> WindowDims {
        self.cfg.dims()
    }

    fn params(&self) -> &ParamStore {
        &self.params
    }

    fn forward_shard(&self, p: Weights<'_>, view: BatchView<'_>, w: &mut TransformerWork) {
        let cfg = &self.cfg;
        let (nb, l, h) = (view.nb, cfg.history_steps, cfg.horizon_steps);
        let (d, sx, su) = (cfg.d_model, cfg.state_dim, cfg.command_dim);
        let e = sx + su;
        let (n, m) = (nb * l, nb * h);

        // Encoder tokens: enc_in(concat(x, u)) + enc_pos.
        w.enc_x.resize(n * e, 0.0);
        for (t, row) in w.enc_x.chunks_exact_mut(e).enumerate() {
            row[..sx].copy_from_slice(&view.xs[t * sx..][..sx]);
            row[sx..].copy_from_slice(&view.us[t * su..][..su]);
        }
        w.enc_h0.resize(n * d, 0.0);
        self.enc_in.forward(p, &w.enc_x, n, &mut w.enc_h0);
        add_row_to_rows(&mut w.enc_h0, &p[self.enc_pos.range()]);

        w.enc.resize_with(self.encoder.len(), Default::default);
        for (i, layer) in self.encoder.iter().enumerate() {
            let (done, rest) = w.enc.split_at_mut(i);
            let x = done.last().map_or(&w.enc_h0[..], |c| &c.out[..]);
            layer.forward(p, x, nb, l, &mut rest[0], &mut w.scratch);
        }
        w.mem.resize(n * d, 0.0);
        let last = w.enc.last().map_or(&w.enc_h0[..], |c| &c.out[..]);
        self.enc_norm
            .forward(p, last, n, &mut w.mem, &mut w.enc_norm);

        // Decoder queries: dec_in(concat(x_anchor, u_h)) + dec_step.
        w.dec_x.resize(m * e, 0.0);
        for (r, row) in w.dec_x.chunks_exact_mut(e).enumerate() {
            let b = r / h;
            row[..sx].copy_from_slice(&view.xs[(b * l + l - 1) * sx..][..sx]);
            row[sx..].copy_from_slice(&view.uf[r * su..][..su]);
        }
        w.dec_h0.resize(m * d, 0.0);
        self.dec_in.forward(p, &w.dec_x, m, &mut w.dec_h0);
        add_row_to_rows(&mut w.dec_h0, &p[self.dec_step.range()]);

        let shape = DecoderShape { nb, lq: h, lk: l };
        w.dec.resize_with(self.decoder.len(), Default::default);
        for (i, layer) in self.decoder.iter().enumerate() {
            let (done, rest) = w.dec.split_at_mut(i);
            let t = done.last().map_or(&w.dec_h0[..], |c| &c.out[..]);
            layer.forward(p, t, &w.mem, shape, &mut rest[0], &mut w.scratch);
        }
        w.y.resize(m * d, 0.0);
        let last = w.dec.last().map_or(&w.dec_h0[..], |c| &c.out[..]);
        self.dec_norm.forward(p, last, m, &mut w.y, &mut w.dec_norm);

        // Prediction: the anchor state plus a change.
        w.pred.resize(m * sx, 0.0);
        self.out.forward(p, &w.y, m, &mut w.pred);
        for (r, row) in w.pred.chunks_exact_mut(sx).enumerate() {
            let b = r / h;
            add_assign(row, &view.xs[(b * l + l - 1) * sx..][..sx]);
        }
    }

    fn prediction<'w>(&self, w: &'w TransformerWork) -> &'w [f32] {
        &w.pred
    }

    fn backward_shard(
        &self,
        view: BatchView<'_>,
        w: &mut TransformerWork,
        d_pred: &[f32],
        g: &mut [f32],
        inputs: Option<&mut WindowBatch>,
    ) {
        let p = self.params.as_slice();
        let cfg = &self.cfg;
        let (nb, l, h) = (view.nb, cfg.history_steps, cfg.horizon_steps);
        let (d, sx, su) = (cfg.d_model, cfg.state_dim, cfg.command_dim);
        let e = sx + su;
        let (n, m) = (nb * l, nb * h);
        let want_inputs = inputs.is_some();
        let mut d_cur = std::mem::take(&mut w.d_a);
        let mut d_next = std::mem::take(&mut w.d_b);
        d_cur.resize(n.max(m) * d, 0.0);
        d_next.resize(n.max(m) * d, 0.0);

        // Output head and the decoder's final norm.
        self.out
            .backward(p, &w.y, d_pred, m, g, Some((&mut d_next, false)));
        self.dec_norm
            .backward(p, &d_next, m, &w.dec_norm, g, &mut d_cur);

        // Decoder layers, collecting the memory's gradient.
        w.d_mem.clear();
        w.d_mem.resize(n * d, 0.0);
        let shape = DecoderShape { nb, lq: h, lk: l };
        for (i, layer) in self.decoder.iter().enumerate().rev() {
            let t = if i == 0 { &w.dec_h0 } else { &w.dec[i - 1].out };
            layer.backward(
                p,
                t,
                &w.mem,
                shape,
                &w.dec[i],
                &d_cur,
                g,
                &mut w.scratch,
                &mut d_next,
                &mut w.d_mem,
            );
            std::mem::swap(&mut d_cur, &mut d_next);
        }
        // Decoder queries: step embeddings and the input projection.
        let g_step = &mut g[self.dec_step.range()];
        for chunk in d_cur[..m * d].chunks_exact(h * d) {
            add_assign(g_step, chunk);
        }
        w.d_dec_x.resize(m * e, 0.0);
        let dx = want_inputs.then_some((&mut w.d_dec_x[..], false));
        self.dec_in.backward(p, &w.dec_x, &d_cur, m, g, dx);

        // Encoder: final norm, layers, positions, input projection.
        self.enc_norm
            .backward(p, &w.d_mem, n, &w.enc_norm, g, &mut d_cur);
        for (i, layer) in self.encoder.iter().enumerate().rev() {
            let x = if i == 0 { &w.enc_h0 } else { &w.enc[i - 1].out };
            layer.backward(
                p,
                x,
                nb,
                l,
                &w.enc[i],
                &d_cur,
                g,
                &mut w.scratch,
                &mut d_next,
            );
            std::mem::swap(&mut d_cur, &mut d_next);
        }
        let g_pos = &mut g[self.enc_pos.range()];
        for chunk in d_cur[..n * d].chunks_exact(l * d) {
            add_assign(g_pos, chunk);
        }
        w.d_enc_x.resize(n * e, 0.0);
        let dx = want_inputs.then_some((&mut w.d_enc_x[..], false));
        self.enc_in.backward(p, &w.enc_x, &d_cur, n, g, dx);

        if let Some(inputs) = inputs {
            for (t, row) in w.d_enc_x.chunks_exact(e).enumerate() {
                inputs.xs[t * sx..][..sx].copy_from_slice(&row[..sx]);
                inputs.us[t * su..][..su].copy_from_slice(&row[sx..]);
            }
            // The anchor state enters every query and the residual output.
            for r in 0..m {
                let b = r / h;
                let anchor = &mut inputs.xs[(b * l + l - 1) * sx..][..sx];
                add_assign(anchor, &w.d_dec_x[r * e..][..sx]);
                add_assign(anchor, &d_pred[r * sx..][..sx]);
                inputs.uf[r * su..][..su].copy_from_slice(&w.d_dec_x[r * e + sx..][..su]);
            }
        }
        w.d_a = d_cur;
        w.d_b = d_next;
    }
}

impl WindowModel for CopreTransformer {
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
        CopreTransformer::set_threads(self, threads);
    }

    fn forward(&self, batch: &WindowBatch) -> Result<Vec<f32>> {
        CopreTransformer::forward(self, batch)
    }

    fn loss_and_grad(
        &self,
        batch: &WindowBatch,
        targets: &[f32],
        weights: &[f32],
        grads: &mut Grads,
    ) -> Result<f32> {
        CopreTransformer::loss_and_grad(self, batch, targets, weights, grads)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use crate::nn::loss::group_mean_weights;

    fn small() -> TransformerConfig {
        TransformerConfig {
            d_model: 8,
            heads: 2,
            encoder_layers: 2,
            decoder_layers: 2,
            ff: 12,
            history_steps: 4,
            horizon_steps: 3,
            state_dim: 6,
            command_dim: 4,
            layer_norm_eps: 1e-5,
        }
    }

    /// A model with every parameter perturbed (the zero-initialised ones too) and a batch.
    fn setup() -> (CopreTransformer, WindowBatch, Vec<f32>, Vec<f32>) {
        let cfg = small();
        let mut model = CopreTransformer::new(&cfg, 3).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let noise = random_vec(&mut rng, model.params().len(), 0.2);
        for (v, e) in model.params_mut().as_mut_slice().iter_mut().zip(noise) {
            *v += e;
        }
        let dims = cfg.dims();
        let b = 3;
        let batch = WindowBatch {
            b,
            xs: random_vec(&mut rng, b * dims.xs_len(), 1.0),
            us: random_vec(&mut rng, b * dims.us_len(), 1.0),
            uf: random_vec(&mut rng, b * dims.uf_len(), 1.0),
        };
        let targets = random_vec(&mut rng, b * dims.out_len(), 1.0);
        // The paper's loss for 2 joints laid out [q, q̇, τ].
        let weights = group_mean_weights(&[(2, 0.1), (2, 0.1), (2, 1.0)]);
        (model, batch, targets, weights)
    }

    /// The whole predictor and its loss against central differences (see `gradcheck` for the
    /// tolerance): 4 sampled entries of every tensor, and every input.
    #[test]
    fn whole_model_gradients_match_finite_differences() {
        let (model, batch, targets, weights) = setup();
        let mut grads = Grads::new(model.params());
        let loss = model
            .loss_and_grad(&batch, &targets, &weights, &mut grads)
            .unwrap();
        assert!(loss > 0.0);
        let loss_at = |p: &[f32]| {
            let mut m = model.clone();
            m.params_mut().as_mut_slice().copy_from_slice(p);
            f64::from(m.loss(&batch, &targets, &weights).unwrap())
        };
        check_param_grad(model.params(), grads.as_slice(), loss_at, Some(4));

        let (loss2, inputs) = model
            .loss_and_input_grad(&batch, &targets, &weights)
            .unwrap();
        assert_eq!(loss, loss2);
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

    #[test]
    fn the_loss_without_gradients_equals_the_training_loss() {
        let (model, batch, targets, weights) = setup();
        let mut grads = Grads::new(model.params());
        let a = model
            .loss_and_grad(&batch, &targets, &weights, &mut grads)
            .unwrap();
        assert_eq!(a, model.loss(&batch, &targets, &weights).unwrap());
    }

    #[test]
    fn bad_buffers_are_refused_naming_them() {
        let (model, mut batch, targets, weights) = setup();
        let mut grads = Grads::new(model.params());
        assert!(matches!(
            model.loss_and_grad(&batch, &targets[1..], &weights, &mut grads),
            Err(crate::Error::DimensionMismatch {
                what: "targets",
                ..
            })
        ));
        assert!(matches!(
            model.loss_and_grad(&batch, &targets, &weights[1..], &mut grads),
            Err(crate::Error::DimensionMismatch {
                what: "loss weights",
                ..
            })
        ));
        let mut out = vec![0.0; 18];
        assert!(matches!(
            model.predict_one(&batch.xs[..23], &batch.us[..16], &batch.uf[..12], &mut out),
            Err(crate::Error::DimensionMismatch { what: "xs", .. })
        ));
        batch.uf.pop();
        assert!(matches!(
            model.forward(&batch),
            Err(crate::Error::DimensionMismatch { what: "uf", .. })
        ));
        let other = CopreTransformer::new(&TransformerConfig::paper(6), 0).unwrap();
        let mut wrong = Grads::new(other.params());
        batch.uf.push(0.0);
        assert!(matches!(
            model.loss_and_grad(&batch, &targets, &weights, &mut wrong),
            Err(crate::Error::LayoutMismatch { .. })
        ));
    }
}
