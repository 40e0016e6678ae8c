//! The GRU family: a GRU over L + H tokens — the history tokens `[x_i, u_i]` for
//! `i ∈ (t_a − L, t_a]`, then one token per predicted step `[x_{t_a}, u_{t_a+h}]` (the anchor
//! state with the step's command, as the transformer's decoder queries) — and a linear head on the
//! last H outputs giving `Δ_h`; the prediction is `x_{t_a} + Δ_h`, trained on the full-state loss
//! `ℓ_τ + 0.1 ℓ_q + 0.1 ℓ_q̇` like CoPRE. Tensors `gru.weight_ih_l0`, …, `head.weight`,
//! `head.bias`. Prediction runs one window at a time on both the batch and the streaming path,
//! so the two agree bit for bit.

use std::ops::Range;

use copre_robot::Sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::{Normalizer, WindowSpec};
use crate::dataset::RunData;
use crate::families::common::{check_sets, fit_normalizer, residual_stats, summary, tail};
use crate::families::fit::{
    NormRun, Objective, assemble, final_torque, fit, normalize_runs, push_window,
};
use crate::families::mlp::family_spec;
use crate::families::shards::{ShardPool, chunked_mean_loss, loss_sharded, map_parallel};
use crate::method::{Fitted, MethodConfig};
use crate::method_predictor::MethodPredictor;
use crate::nn::{
    Grads, Gru, GruCache, Linear, OutputGrad, ParamStore, Weights, WindowBatch, default_threads,
    group_mean_weights,
};
use crate::predictor::TorquePredictor;
use crate::train::{EpochReport, windows_of};
use crate::{Error, Result};

/// The GRU family's sizes.
#[derive(Clone, Debug, PartialEq)]
pub struct GruSettings {
    /// State width (128).
    pub hidden: usize,
    /// Layers (1).
    pub layers: usize,
}

impl Default for GruSettings {
    fn default() -> Self {
        Self {
            hidden: 128,
            layers: 1,
        }
    }
}

/// What a GRU model folder stores besides the weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GruArchitecture {
    /// State width.
    pub hidden: usize,
    /// Layers.
    pub layers: usize,
    /// L (samples).
    pub history_steps: usize,
    /// H (samples).
    pub horizon_steps: usize,
    /// 3·joints.
    pub state_dim: usize,
    /// 2·joints.
    pub command_dim: usize,
}

impl GruArchitecture {
    /// The window.
    pub fn window_spec(&self) -> WindowSpec {
        WindowSpec {
            history: self.history_steps,
            horizon: self.horizon_steps,
            state_exclusion: true,
        }
    }

    /// `(field, stored, expected)` sizes for `joints` joints.
    pub fn sizes(&self, joints: usize) -> Vec<(&'static str, usize, usize)> {
        vec![
            ("architecture.state_dim", self.state_dim, 3 * joints),
            ("architecture.command_dim", self.command_dim, 2 * joints),
        ]
    }

    fn steps(&self) -> usize {
        self.history_steps + self.horizon_steps
    }

    fn token(&self) -> usize {
        self.state_dim + self.command_dim
    }
}

/// One shard's activations.
#[derive(Debug, Default)]
pub(crate) struct GruWork {
    tokens: Vec<f32>,
    cache: GruCache,
    last: Vec<f32>,
    pred: Vec<f32>,
    d_pred: Vec<f32>,
    d_last: Vec<f32>,
    d_out: Vec<f32>,
}

/// The GRU network and its normaliser.
#[derive(Clone, Debug)]
pub struct GruPredictor {
    arch: GruArchitecture,
    norm: Normalizer,
    params: ParamStore,
    gru: Gru,
    head: Linear,
    threads: usize,
}

impl GruPredictor {
    /// A freshly initialised network (PyTorch's defaults from ChaCha8 seeded with `seed`).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for zero sizes or a normaliser of other widths.
    pub fn new(arch: GruArchitecture, norm: Normalizer, seed: u64) -> Result<Self> {
        for (field, v) in [
            ("architecture.hidden", arch.hidden),
            ("architecture.layers", arch.layers),
            ("architecture.history_steps", arch.history_steps),
            ("architecture.horizon_steps", arch.horizon_steps),
            ("architecture.state_dim", arch.state_dim),
        ] {
            if v == 0 {
                return Err(Error::InvalidConfig {
                    field,
                    message: "must be at least 1".to_owned(),
                });
            }
        }
        if norm.x_mean.len() != arch.state_dim || norm.u_mean.len() != arch.command_dim {
            return Err(Error::InvalidConfig {
                field: "normalizer",
                message: "widths differ from the architecture's".to_owned(),
            });
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        let gru = Gru::new(
            &mut params,
            &mut rng,
            "gru.",
            (arch.token(), arch.hidden, arch.layers),
        );
        let head =
            Linear::pytorch_default(&mut params, &mut rng, "head", (arch.hidden, arch.state_dim));
        Ok(Self {
            arch,
            norm,
            params,
            gru,
            head,
            threads: default_threads(),
        })
    }

    /// What the model folder stores besides the weights.
    pub fn architecture(&self) -> &GruArchitecture {
        &self.arch
    }

    /// The weights.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The weights, for loading or training.
    pub fn params_mut(&mut self) -> &mut ParamStore {
        &mut self.params
    }

    /// Sets the threads of batch calls (results do not depend on it).
    pub fn set_threads(&mut self, threads: usize) {
        self.threads = threads.max(1);
    }

    /// The forward pass of the `nb` windows of `batch` starting at window `first`; the
    /// predictions `(nb, H, SX)` are left in `w.pred`.
    fn forward(&self, p: &[f32], batch: &WindowBatch, windows: Range<usize>, w: &mut GruWork) {
        let a = &self.arch;
        let (l, h, sx, su) = (a.history_steps, a.horizon_steps, a.state_dim, a.command_dim);
        let (steps, tok, hd) = (a.steps(), a.token(), a.hidden);
        let nb = windows.len();
        w.tokens.clear();
        for b in windows.clone() {
            let xs = &batch.xs[b * l * sx..(b + 1) * l * sx];
            let us = &batch.us[b * l * su..(b + 1) * l * su];
            let uf = &batch.uf[b * h * su..(b + 1) * h * su];
            for i in 0..l {
                w.tokens.extend_from_slice(&xs[i * sx..(i + 1) * sx]);
                w.tokens.extend_from_slice(&us[i * su..(i + 1) * su]);
            }
            let anchor = &xs[(l - 1) * sx..l * sx];
            for k in 0..h {
                w.tokens.extend_from_slice(anchor);
                w.tokens.extend_from_slice(&uf[k * su..(k + 1) * su]);
            }
        }
        debug_assert_eq!(w.tokens.len(), nb * steps * tok);
        self.gru
            .forward(Weights::new(p), &w.tokens, nb, steps, &mut w.cache);
        // The outputs of the H query steps, window by window (the GRU's are time major).
        let out = w.cache.output();
        w.last.clear();
        for b in 0..nb {
            for s in l..steps {
                w.last
                    .extend_from_slice(&out[(s * nb + b) * hd..(s * nb + b + 1) * hd]);
            }
        }
        w.pred.resize(nb * h * sx, 0.0);
        self.head
            .forward(Weights::new(p), &w.last, nb * h, &mut w.pred);
        for (k, b) in windows.enumerate() {
            let anchor = &batch.xs[(b * l + l - 1) * sx..(b * l + l) * sx];
            for s in 0..h {
                for (v, x) in w.pred[(k * h + s) * sx..(k * h + s + 1) * sx]
                    .iter_mut()
                    .zip(anchor)
                {
                    *v += x;
                }
            }
        }
    }

    /// Backward from `w.d_pred` after [`Self::forward`] of `nb` windows: gradients into `g`.
    fn backward(&self, p: &[f32], nb: usize, w: &mut GruWork, g: &mut [f32]) {
        let a = &self.arch;
        let (l, h, hd) = (a.history_steps, a.horizon_steps, a.hidden);
        w.d_last.resize(nb * h * hd, 0.0);
        self.head.backward(
            p,
            &w.last,
            &w.d_pred,
            nb * h,
            g,
            Some((&mut w.d_last, false)),
        );
        // Only the H query steps have a gradient; time major, as the GRU takes it.
        w.d_out.resize(nb * h * hd, 0.0);
        for b in 0..nb {
            for s in 0..h {
                w.d_out[(s * nb + b) * hd..(s * nb + b + 1) * hd]
                    .copy_from_slice(&w.d_last[(b * h + s) * hd..(b * h + s + 1) * hd]);
            }
        }
        let d_out = OutputGrad {
            from_step: l,
            d: &w.d_out,
        };
        self.gru.backward(p, &mut w.cache, d_out, g, None);
    }

    /// The prediction `(H, SX)` of window `b` of `batch`, the network alone (the speed bench's
    /// one-window latency).
    pub(crate) fn forward_one<'w>(
        &self,
        batch: &WindowBatch,
        b: usize,
        w: &'w mut GruWork,
    ) -> &'w [f32] {
        self.forward(self.params.as_slice(), batch, b..b + 1, w);
        &w.pred
    }

    /// One window's final-step torque.
    fn predict(&self, batch: &WindowBatch, b: usize, w: &mut GruWork) -> Vec<f64> {
        self.forward(self.params.as_slice(), batch, b..b + 1, w);
        final_torque(
            &self.norm,
            &w.pred,
            self.arch.horizon_steps,
            self.arch.state_dim / 3,
        )
    }
}

impl TorquePredictor for GruPredictor {
    fn name(&self) -> &str {
        "gru"
    }

    fn window_spec(&self) -> WindowSpec {
        self.arch.window_spec()
    }

    fn joints(&self) -> usize {
        self.arch.state_dim / 3
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        let mut batch = WindowBatch::default();
        for &t in ends {
            push_window(
                run,
                t,
                self.window_spec(),
                &self.norm,
                self.joints(),
                &mut batch,
            )?;
        }
        Ok(map_parallel(
            self.threads,
            ends.len(),
            |b, w: &mut GruWork| self.predict(&batch, b, w),
        ))
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let (win, t) = tail(recent, self.window_spec().span());
        let mut batch = WindowBatch::default();
        push_window(
            win,
            t,
            self.window_spec(),
            &self.norm,
            self.joints(),
            &mut batch,
        )?;
        Ok(self.predict(&batch, 0, &mut GruWork::default()))
    }
}

/// The weighted squared error of `pred` against `y` (rows of `weights.len()`), and
/// `∂/∂pred` scaled by `scale` into `d`.
pub(crate) fn weighted_se(
    pred: &[f32],
    y: &[f32],
    weights: &[f32],
    scale: f32,
    d: &mut Vec<f32>,
) -> f64 {
    d.resize(pred.len(), 0.0);
    let mut total = 0.0f64;
    for ((p, t), g) in pred
        .chunks_exact(weights.len())
        .zip(y.chunks_exact(weights.len()))
        .zip(d.chunks_exact_mut(weights.len()))
    {
        let mut row = 0.0f32;
        for (((&pv, &tv), &wf), gv) in p.iter().zip(t).zip(weights).zip(g.iter_mut()) {
            let e = pv - tv;
            row += wf * e * e;
            *gv = scale * wf * e;
        }
        total += f64::from(row);
    }
    total
}

/// The GRU with its data, for the training loop (and the speed bench).
pub(crate) struct GruObjective<'a> {
    pub(crate) net: GruPredictor,
    pub(crate) train: &'a [NormRun],
    pub(crate) val: &'a [NormRun],
    pub(crate) spec: WindowSpec,
    /// Loss weights of the state's columns.
    pub(crate) weights: Vec<f32>,
    /// The shards' buffers, kept between steps.
    pub(crate) pool: ShardPool<GruWork>,
}

impl GruObjective<'_> {
    fn run(&self, runs: &[NormRun], windows: &[(u32, u32)], grads: Option<&mut Grads>) -> f64 {
        let d = self.net.joints();
        let (mut batch, mut y) = (WindowBatch::default(), Vec::new());
        assemble(runs, windows, self.spec, d, &mut batch, &mut y);
        let rows = windows.len() * self.spec.horizon;
        let out = self.spec.horizon * 3 * d;
        let scale = 2.0 / rows.max(1) as f32;
        let net = &self.net;
        let p = net.params.as_slice();
        let shard = |r: Range<usize>, w: &mut GruWork, g: &mut [f32]| {
            net.forward(p, &batch, r.clone(), w);
            let mut d_pred = std::mem::take(&mut w.d_pred);
            let se = weighted_se(
                &w.pred,
                &y[r.start * out..r.end * out],
                &self.weights,
                scale,
                &mut d_pred,
            );
            w.d_pred = d_pred;
            if !g.is_empty() {
                net.backward(p, r.len(), w, g);
            }
            se
        };
        let se = loss_sharded(&self.pool, net.threads, windows.len(), grads, shard);
        se / rows.max(1) as f64
    }
}

impl Objective for GruObjective<'_> {
    fn params(&self) -> &ParamStore {
        &self.net.params
    }

    fn params_mut(&mut self) -> &mut ParamStore {
        &mut self.net.params
    }

    fn loss_and_grad(&self, windows: &[(u32, u32)], grads: &mut Grads) -> Result<f64> {
        Ok(self.run(self.train, windows, Some(grads)))
    }

    fn val_loss(&self, windows: &[(u32, u32)]) -> Result<f64> {
        Ok(chunked_mean_loss(windows, |chunk| {
            self.run(self.val, chunk, None)
        }))
    }
}

/// Trains the GRU family.
pub(crate) fn train_gru(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
    progress: &mut dyn FnMut(&EpochReport),
) -> Result<Fitted> {
    let spec = family_spec(cfg);
    let d = check_sets(train, val, spec)?;
    let norm = fit_normalizer(train)?;
    let arch = GruArchitecture {
        hidden: cfg.gru.hidden,
        layers: cfg.gru.layers,
        history_steps: spec.history,
        horizon_steps: spec.horizon,
        state_dim: 3 * d,
        command_dim: 2 * d,
    };
    let mut net = GruPredictor::new(arch, norm.clone(), cfg.train.seed)?;
    if let Some(t) = cfg.train.threads {
        net.set_threads(t);
    }
    let (tn, vn) = (normalize_runs(train, &norm), normalize_runs(val, &norm));
    let tr: Vec<&RunData> = train.iter().collect();
    let va: Vec<&RunData> = val.iter().collect();
    let mut obj = GruObjective {
        net,
        train: &tn,
        val: &vn,
        spec,
        weights: group_mean_weights(&[(d, cfg.train.alpha_q), (d, cfg.train.alpha_qd), (d, 1.0)]),
        pool: ShardPool::default(),
    };
    let result = fit(
        &mut obj,
        &windows_of(&tr, spec),
        &windows_of(&va, spec),
        &cfg.train,
        progress,
    )?;
    let p = obj.net;
    let residual = residual_stats(&p, train)?;
    Ok(Fitted {
        summary: summary(train, val, spec, result, cfg.train.seed),
        predictor: MethodPredictor::Gru(p),
        normalizer: norm,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::families::common::gradcheck::check;

    /// The whole model (tokens, GRU, head, anchor skip, weighted loss) against finite differences.
    #[test]
    fn the_whole_models_gradient_matches_finite_differences() {
        let d = 2;
        let arch = GruArchitecture {
            hidden: 3,
            layers: 2,
            history_steps: 3,
            horizon_steps: 2,
            state_dim: 3 * d,
            command_dim: 2 * d,
        };
        let norm = Normalizer {
            x_mean: vec![0.0; 6],
            x_std: vec![1.0; 6],
            u_mean: vec![0.0; 4],
            u_std: vec![1.0; 4],
        };
        let net = GruPredictor::new(arch, norm, 3).unwrap();
        let nb = 2;
        let f = |n: usize, k: f32| (0..n).map(|i| (k * i as f32).sin()).collect::<Vec<f32>>();
        let batch = WindowBatch {
            b: nb,
            xs: f(nb * 3 * 6, 0.41),
            us: f(nb * 3 * 4, 0.77),
            uf: f(nb * 2 * 4, 1.13),
            xq: Vec::new(),
        };
        let y = f(nb * 2 * 6, 0.29);
        let weights = group_mean_weights(&[(d, 0.1), (d, 0.1), (d, 1.0)]);
        let loss = |p: &[f32]| {
            let mut w = GruWork::default();
            net.forward(p, &batch, 0..nb, &mut w);
            let mut dd = Vec::new();
            weighted_se(&w.pred, &y, &weights, 1.0, &mut dd)
        };
        let p = net.params().as_slice();
        let mut w = GruWork::default();
        net.forward(p, &batch, 0..nb, &mut w);
        let mut d_pred = Vec::new();
        weighted_se(&w.pred, &y, &weights, 2.0, &mut d_pred);
        w.d_pred = d_pred;
        let mut g = vec![0.0; p.len()];
        net.backward(p, nb, &mut w, &mut g);
        check(p, &g, loss);
    }
}
