//! The CoPRE predictor: a post-norm encoder–decoder transformer over one prediction window.
//!
//! It equals `CoPRE` in `shared/bench/torch_reference.py` (PyTorch's `nn.Transformer` defaults:
//! post-norm layers, ReLU, no dropout, layer-norm ε 1e-5, a final layer norm after the encoder and
//! after the decoder), with the same tensor names:
//!
//! - encoder tokens: `enc_in(concat(x_l, u_l)) + enc_pos[l]` for the L history steps;
//! - decoder queries: `dec_in(concat(q_h, u_h)) + dec_step[h]` for the H predicted steps, where
//!   the query state `q_h` is the anchor state (the last history state) for every query;
//! - causal self-attention among the queries, cross-attention to the encoder output;
//! - output: `q_h + out(y_h)` — a change added to the anchor, no autoregression.
//!
//! Two ablation variants change only what the query states are
//! ([`TransformerConfig::state_exclusion`], [`TransformerConfig::decoding`]):
//!
//! - **State exclusion off**: `q_h` is the measured state at `t_a + h − 1` (the batch's `xq`).
//!   The paper says the predictor then "receives the preceding measured state within the
//!   prediction interval". We give it to query h in the same two places the anchor state goes
//!   with exclusion on — the query's input token and the base its predicted change is added to —
//!   so one rule (`x̂_h = q_h + Δ_h`) covers both settings, the only difference being which
//!   measured state is `q_h`. Keeping the anchor as the residual base instead would leave the
//!   measured state only in the token, a half-way variant the paper does not describe. Both
//!   settings coincide at H = 1 (`q_1` is the anchor either way), as the paper notes.
//! - **Autoregressive decoding**: `q_1` is the anchor state and `q_{h+1} = x̂_h`, the model's
//!   own prediction, decoded one step at a time (H decoder passes; the causal mask keeps earlier
//!   queries unchanged). It is trained through the rollout (back-propagation through the fed
//!   back states), so the loss sees the predictions exactly as detection uses them; teacher
//!   forcing would feed the measured states in training, which is exclusion off. At H = 1 it
//!   equals direct decoding bit for bit.

use std::path::Path;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::batch::{BatchView, WindowBatch, WindowDims};
use super::config::{Decoding, TransformerConfig};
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
    /// Query states of the last decoder pass (`m × SX`).
    q: Vec<f32>,
    /// Gradient of the query states, the residual path included (`m × SX`).
    d_q: Vec<f32>,
    /// The rollout's total prediction gradient, and the scratch of its input-only passes.
    g_bar: Vec<f32>,
    g_tmp: Vec<f32>,
    d_mem_tmp: Vec<f32>,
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
        self.single.predict_one(self, (xs, us, &[], uf), out)
    }

    /// [`Self::predict_one`] for a model with state exclusion off: `xq` (`H × SX`) holds the
    /// query states, query h's being the measured state at `t_a + h − 1`.
    pub fn predict_one_with_queries(
        &self,
        xs: &[f32],
        us: &[f32],
        xq: &[f32],
        uf: &[f32],
        out: &mut [f32],
    ) -> Result<()> {
        self.single.predict_one(self, (xs, us, xq, uf), out)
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

impl CopreTransformer {
    /// One decoder pass over the query states `w.q`: `pred = q + out(decoder(dec_in([q, u_h]) +
    /// dec_step[h], mem))`, all H queries of every window, keeping the activations.
    fn decode(&self, p: Weights<'_>, view: BatchView<'_>, w: &mut TransformerWork) {
        let cfg = &self.cfg;
        let (nb, l, h) = (view.nb, cfg.history_steps, cfg.horizon_steps);
        let (d, sx, su) = (cfg.d_model, cfg.state_dim, cfg.command_dim);
        let (e, m) = (sx + su, nb * h);
        w.dec_x.resize(m * e, 0.0);
        for (r, row) in w.dec_x.chunks_exact_mut(e).enumerate() {
            row[..sx].copy_from_slice(&w.q[r * sx..][..sx]);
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

        // Prediction: each query's state plus a change.
        w.pred.resize(m * sx, 0.0);
        self.out.forward(p, &w.y, m, &mut w.pred);
        add_assign(&mut w.pred, &w.q);
    }

    /// Backward through the last [`Self::decode`] from `d_pred` (`m × SX`): output head, final
    /// norm, decoder layers, step embeddings and query projection. Accumulates the parameter
    /// gradients into `g` and the memory's into `d_mem`; with `want_dq`, leaves the query
    /// states' gradient (residual path included) in `w.d_q` and the query inputs' in
    /// `w.d_dec_x`.
    #[allow(clippy::too_many_arguments)]
    fn backward_decoder(
        &self,
        p: &[f32],
        nb: usize,
        w: &mut TransformerWork,
        d_pred: &[f32],
        g: &mut [f32],
        d_mem: &mut [f32],
        want_dq: bool,
    ) {
        let cfg = &self.cfg;
        let (l, h) = (cfg.history_steps, cfg.horizon_steps);
        let (d, sx, su) = (cfg.d_model, cfg.state_dim, cfg.command_dim);
        let (e, m) = (sx + su, nb * h);
        let mut d_cur = std::mem::take(&mut w.d_a);
        let mut d_next = std::mem::take(&mut w.d_b);
        d_cur.resize((nb * l).max(m) * d, 0.0);
        d_next.resize((nb * l).max(m) * d, 0.0);

        // Output head and the decoder's final norm.
        self.out
            .backward(p, &w.y, d_pred, m, g, Some((&mut d_next, false)));
        self.dec_norm
            .backward(p, &d_next, m, &w.dec_norm, g, &mut d_cur);

        // Decoder layers, collecting the memory's gradient.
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
                d_mem,
            );
            std::mem::swap(&mut d_cur, &mut d_next);
        }
        // Decoder queries: step embeddings and the input projection.
        let g_step = &mut g[self.dec_step.range()];
        for chunk in d_cur[..m * d].chunks_exact(h * d) {
            add_assign(g_step, chunk);
        }
        w.d_dec_x.resize(m * e, 0.0);
        let dx = want_dq.then_some((&mut w.d_dec_x[..], false));
        self.dec_in.backward(p, &w.dec_x, &d_cur, m, g, dx);
        if want_dq {
            w.d_q.clear();
            w.d_q.extend_from_slice(d_pred);
            for (dq, dx) in w.d_q.chunks_exact_mut(sx).zip(w.d_dec_x.chunks_exact(e)) {
                add_assign(dq, &dx[..sx]);
            }
        }
        w.d_a = d_cur;
        w.d_b = d_next;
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

    fn takes_query_states(&self) -> bool {
        self.cfg.takes_query_states()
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

        // Query states: the anchor's, or the measured ones with exclusion off.
        w.q.resize(m * sx, 0.0);
        for (r, row) in w.q.chunks_exact_mut(sx).enumerate() {
            let src = if view.xq.is_empty() {
                let b = r / h;
                &view.xs[(b * l + l - 1) * sx..][..sx]
            } else {
                &view.xq[r * sx..][..sx]
            };
            row.copy_from_slice(src);
        }
        let passes = match cfg.decoding {
            Decoding::Direct => 1,
            Decoding::Autoregressive => h,
        };
        for pass in 0..passes {
            self.decode(p, view, w);
            // Autoregressive rollout: query `pass + 1` takes what query `pass` predicted. The
            // causal mask keeps queries up to `pass` unchanged by the states set after them.
            if pass + 1 < passes {
                for b in 0..nb {
                    let (from, to) = ((b * h + pass) * sx, (b * h + pass + 1) * sx);
                    w.q[to..to + sx].copy_from_slice(&w.pred[from..from + sx]);
                }
            }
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
        let mut d_mem = std::mem::take(&mut w.d_mem);
        d_mem.clear();
        d_mem.resize(n * d, 0.0);
        if cfg.decoding == Decoding::Autoregressive && h > 1 {
            // Back-propagation through the rollout. The total gradient ḡ_k of prediction k is
            // its loss gradient plus what flows back through query k + 1's state, which is a
            // function of ḡ_{k+1..H} only (causal mask): H − 1 passes back through the decoder,
            // last row first, then one pass with ḡ that accumulates the parameter gradients.
            let mut g_bar = std::mem::take(&mut w.g_bar);
            let mut g_tmp = std::mem::take(&mut w.g_tmp);
            let mut d_mem_tmp = std::mem::take(&mut w.d_mem_tmp);
            g_bar.clear();
            g_bar.extend_from_slice(d_pred);
            for k in (0..h - 1).rev() {
                g_tmp.clear();
                g_tmp.resize(p.len(), 0.0);
                d_mem_tmp.clear();
                d_mem_tmp.resize(n * d, 0.0);
                self.backward_decoder(p, nb, w, &g_bar, &mut g_tmp, &mut d_mem_tmp, true);
                for b in 0..nb {
                    let (to, from) = ((b * h + k) * sx, (b * h + k + 1) * sx);
                    add_assign(&mut g_bar[to..to + sx], &w.d_q[from..from + sx]);
                }
            }
            self.backward_decoder(p, nb, w, &g_bar, g, &mut d_mem, want_inputs);
            (w.g_bar, w.g_tmp, w.d_mem_tmp) = (g_bar, g_tmp, d_mem_tmp);
        } else {
            self.backward_decoder(p, nb, w, d_pred, g, &mut d_mem, want_inputs);
        }
        let mut d_cur = std::mem::take(&mut w.d_a);
        let mut d_next = std::mem::take(&mut w.d_b);
        d_cur.resize(n.max(m) * d, 0.0);
        d_next.resize(n.max(m) * d, 0.0);

        // Encoder: final norm, layers, positions, input projection.
        self.enc_norm
            .backward(p, &d_mem, n, &w.enc_norm, g, &mut d_cur);
        w.d_mem = d_mem;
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
            // Query states: measured ones are inputs of their own; otherwise the anchor state
            // enters every query (direct) or the first one (the rollout's later queries take
            // predictions, whose gradient is already in ḡ).
            for r in 0..m {
                let (b, k) = (r / h, r % h);
                let dq = &w.d_q[r * sx..][..sx];
                if !view.xq.is_empty() {
                    inputs.xq[r * sx..][..sx].copy_from_slice(dq);
                } else if k == 0 || cfg.decoding == Decoding::Direct {
                    add_assign(&mut inputs.xs[(b * l + l - 1) * sx..][..sx], dq);
                }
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

    fn takes_query_states(&self) -> bool {
        self.cfg.takes_query_states()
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
            state_exclusion: true,
            decoding: Decoding::Direct,
        }
    }

    /// The paper's variant, exclusion off, and the autoregressive rollout.
    fn variants() -> [TransformerConfig; 3] {
        [
            small(),
            TransformerConfig {
                state_exclusion: false,
                ..small()
            },
            TransformerConfig {
                decoding: Decoding::Autoregressive,
                ..small()
            },
        ]
    }

    /// A model of `cfg` with every parameter perturbed (the zero-initialised ones too) and a
    /// batch (with query states when the model takes them).
    fn setup_for(cfg: &TransformerConfig) -> (CopreTransformer, WindowBatch, Vec<f32>, Vec<f32>) {
        let mut model = CopreTransformer::new(cfg, 3).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let noise = random_vec(&mut rng, model.params().len(), 0.2);
        for (v, e) in model.params_mut().as_mut_slice().iter_mut().zip(noise) {
            *v += e;
        }
        let dims = cfg.dims();
        let b = 3;
        let mut batch = WindowBatch {
            b,
            xs: random_vec(&mut rng, b * dims.xs_len(), 1.0),
            us: random_vec(&mut rng, b * dims.us_len(), 1.0),
            uf: random_vec(&mut rng, b * dims.uf_len(), 1.0),
            xq: Vec::new(),
        };
        let targets = random_vec(&mut rng, b * dims.out_len(), 1.0);
        if cfg.takes_query_states() {
            // Measured states inside the interval: near the anchor state, as consecutive
            // samples are (independent unit draws make the loss curved enough at the 1e-2 step
            // that central differences are off by a few per cent; they converge to the
            // analytic gradient as the step shrinks).
            let (l, h, sx) = (dims.history_steps, dims.horizon_steps, dims.state_dim);
            batch.xq = random_vec(&mut rng, b * dims.xq_len(), 0.3);
            for (r, q) in batch.xq.chunks_exact_mut(sx).enumerate() {
                let w = r / h;
                add_assign(q, &batch.xs[(w * l + l - 1) * sx..][..sx]);
            }
        }
        // The paper's loss for 2 joints laid out [q, q̇, τ].
        let weights = group_mean_weights(&[(2, 0.1), (2, 0.1), (2, 1.0)]);
        (model, batch, targets, weights)
    }

    fn setup() -> (CopreTransformer, WindowBatch, Vec<f32>, Vec<f32>) {
        setup_for(&small())
    }

    /// The whole predictor and its loss against central differences (see `gradcheck` for the
    /// tolerance): 4 sampled entries of every tensor, and every input — for the paper's
    /// variant, exclusion off (the query states are inputs too) and the autoregressive rollout
    /// (whose gradient flows back through the fed-back predictions).
    #[test]
    fn whole_model_gradients_match_finite_differences() {
        for cfg in variants() {
            eprintln!(
                "checking {:?} / exclusion {}",
                cfg.decoding, cfg.state_exclusion
            );
            let (model, batch, targets, weights) = setup_for(&cfg);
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
            assert_eq!(inputs.xq.len(), batch.xq.len(), "{cfg:?}");
            if !batch.xq.is_empty() {
                check_input_grad(&batch.xq, &inputs.xq, |x| {
                    with(&|b| b.xq.copy_from_slice(x))
                });
            }
        }
    }

    /// With exclusion off the prediction of step h depends on the query states up to h only
    /// (causal mask), and the paper's variant is exclusion off with every query state set to
    /// the anchor state, bit for bit.
    #[test]
    fn exclusion_off_uses_each_query_state_causally() {
        let [on, off, _] = variants();
        let (model_off, mut batch, ..) = setup_for(&off);
        let dims = off.dims();
        let (l, h, sx) = (dims.history_steps, dims.horizon_steps, dims.state_dim);
        let base = model_off.forward(&batch).unwrap();
        batch.xq[2 * sx] += 0.5; // window 0, query 3 (the last)
        let moved = model_off.forward(&batch).unwrap();
        assert_eq!(base[..2 * sx], moved[..2 * sx]);
        assert_ne!(base[2 * sx..3 * sx], moved[2 * sx..3 * sx]);
        assert_eq!(base[3 * sx..], moved[3 * sx..]);

        let mut model_on = CopreTransformer::new(&on, 0).unwrap();
        *model_on.params_mut() = model_off.params().clone();
        for w in 0..batch.b {
            let anchor = batch.xs[(w * l + l - 1) * sx..][..sx].to_vec();
            for k in 0..h {
                batch.xq[(w * h + k) * sx..][..sx].copy_from_slice(&anchor);
            }
        }
        let shared = WindowBatch {
            xq: Vec::new(),
            ..batch.clone()
        };
        assert_eq!(
            model_off.forward(&batch).unwrap(),
            model_on.forward(&shared).unwrap()
        );
    }

    /// The rollout's step 1 is the direct decoder's step 1; later steps see their predecessor's
    /// prediction as query state, so they differ from the direct decoder's; at H = 1 the two
    /// decodings are the same model, bit for bit, in training and inference.
    #[test]
    fn autoregressive_rollout_feeds_back_its_predictions() {
        let [direct, _, ar] = variants();
        let (model_ar, batch, ..) = setup_for(&ar);
        let mut model_direct = CopreTransformer::new(&direct, 0).unwrap();
        *model_direct.params_mut() = model_ar.params().clone();
        let sx = ar.state_dim;
        let (a, d) = (
            model_ar.forward(&batch).unwrap(),
            model_direct.forward(&batch).unwrap(),
        );
        assert_eq!(a[..sx], d[..sx]);
        assert_ne!(a[sx..3 * sx], d[sx..3 * sx]);
        // Query 2 of the rollout equals exclusion off with the step-1 prediction as its state.
        let off = TransformerConfig {
            state_exclusion: false,
            ..direct.clone()
        };
        let mut model_off = CopreTransformer::new(&off, 0).unwrap();
        *model_off.params_mut() = model_ar.params().clone();
        let (l, h) = (ar.history_steps, ar.horizon_steps);
        let mut fed = WindowBatch {
            xq: vec![0.0; batch.b * h * sx],
            ..batch.clone()
        };
        for w in 0..batch.b {
            fed.xq[w * h * sx..][..sx].copy_from_slice(&batch.xs[(w * l + l - 1) * sx..][..sx]);
            for k in 1..h {
                let prev = a[(w * h + k - 1) * sx..][..sx].to_vec();
                fed.xq[(w * h + k) * sx..][..sx].copy_from_slice(&prev);
            }
        }
        assert_eq!(model_off.forward(&fed).unwrap(), a);

        let one = |decoding| TransformerConfig {
            horizon_steps: 1,
            decoding,
            ..small()
        };
        let (m1, b1, t1, w1) = setup_for(&one(Decoding::Direct));
        let mut m2 = CopreTransformer::new(&one(Decoding::Autoregressive), 0).unwrap();
        *m2.params_mut() = m1.params().clone();
        assert_eq!(m1.forward(&b1).unwrap(), m2.forward(&b1).unwrap());
        assert_eq!(
            m1.predict_windows(&b1).unwrap(),
            m2.predict_windows(&b1).unwrap()
        );
        let (mut g1, mut g2) = (Grads::new(m1.params()), Grads::new(m2.params()));
        let l1 = m1.loss_and_grad(&b1, &t1, &w1, &mut g1).unwrap();
        let l2 = m2.loss_and_grad(&b1, &t1, &w1, &mut g2).unwrap();
        assert_eq!(l1, l2);
        assert_eq!(g1.as_slice(), g2.as_slice());
    }

    /// The single-window path equals its batch form bit for bit for every variant, and query
    /// states are required exactly when the model takes them.
    #[test]
    fn every_variant_streams_like_its_batch_form_and_checks_query_states() {
        for cfg in variants() {
            let (model, batch, ..) = setup_for(&cfg);
            let dims = cfg.dims();
            let all = model.predict_windows(&batch).unwrap();
            let mut one = vec![0.0; dims.out_len()];
            for i in 0..batch.b {
                let (xs, us, uf) = batch.window(i, dims);
                let xq = batch.query_states(i, dims);
                model
                    .predict_one_with_queries(xs, us, xq, uf, &mut one)
                    .unwrap();
                assert_eq!(one, all[i * dims.out_len()..][..dims.out_len()]);
            }
            let forward = model.forward(&batch).unwrap();
            for (a, b) in forward.iter().zip(&all) {
                assert!((a - b).abs() <= 1e-4 * (1.0 + b.abs()), "{a} vs {b}");
            }
            let mut wrong = batch.clone();
            wrong.xq = if cfg.takes_query_states() {
                Vec::new()
            } else {
                vec![0.0; batch.b * dims.xq_len()]
            };
            assert!(matches!(
                model.forward(&wrong),
                Err(crate::Error::DimensionMismatch { what: "xq", .. })
            ));
        }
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
