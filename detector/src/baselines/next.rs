//! The NEXT-based neural baseline (FACTR 2's NEXT as the CoPRE paper adapts it; peers.md): a
//! two-layer, 128-unit LSTM over z-scored `[q, q̇, q_cmd − q]` of the last L samples, its last
//! hidden state through `Linear(128→256) → ReLU → Linear(256→d)` (NEXT's head), predicting the
//! z-scored torque at the CURRENT sample (no state exclusion, no future). ARX: L = 50 and the
//! torque MSE; G1: L = 25 and the Smooth L1 loss (β = 1, PyTorch's default); both are
//! per-robot defaults of [`NextSettings`]. Training as CoPRE's (AdamW, batch 256, early stopping,
//! best checkpoint, seeded). The score is the L1 norm of the (bias-corrected) unweighted
//! residual. Prediction runs one window at a time on both paths, so they agree bit for bit.
//! Input and torque statistics come from the training samples and are stored in the
//! architecture.

use std::ops::Range;

use copre_robot::Sample;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::WindowSpec;
use crate::dataset::RunData;
use crate::families::common::{
    check_sets, check_window, fit_normalizer, residual_stats, summary, tail,
};
use crate::families::fit::{Objective, fit};
use crate::families::shards::{ShardPool, chunked_mean_loss, loss_sharded, map_parallel};
use crate::method::{Fitted, MethodConfig, RobotKind};
use crate::method_predictor::MethodPredictor;
use crate::nn::{Grads, Linear, Lstm, LstmCache, OutputGrad, ParamStore, Weights, default_threads};
use crate::predictor::TorquePredictor;
use crate::train::{EpochReport, windows_of};
use crate::{Error, Result};

/// NEXT's training loss on z-scored torques.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum NextLoss {
    /// Mean squared error (ARX).
    Mse,
    /// Smooth L1 with β = 1 (G1).
    SmoothL1,
}

/// The baseline's settings; `None` takes the robot's default.
#[derive(Clone, Debug, PartialEq)]
pub struct NextSettings {
    /// History samples (ARX 50, G1 25).
    pub history: Option<usize>,
    /// The loss (ARX MSE, G1 Smooth L1).
    pub loss: Option<NextLoss>,
    /// LSTM state width (128).
    pub hidden: usize,
    /// LSTM layers (2).
    pub layers: usize,
    /// Width of the head's hidden layer (256).
    pub head: usize,
}

impl Default for NextSettings {
    fn default() -> Self {
        Self {
            history: None,
            loss: None,
            hidden: 128,
            layers: 2,
            head: 256,
        }
    }
}

impl NextSettings {
    /// History and loss for a robot.
    pub fn resolve(&self, kind: RobotKind) -> (usize, NextLoss) {
        let (l, loss) = match kind {
            RobotKind::G1 => (25, NextLoss::SmoothL1),
            RobotKind::Arx | RobotKind::Other => (50, NextLoss::Mse),
        };
        (self.history.unwrap_or(l), self.loss.unwrap_or(loss))
    }
}

/// What a NEXT model folder stores besides the weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NextArchitecture {
    /// The joint count.
    pub joints: usize,
    /// L (samples).
    pub history: usize,
    /// LSTM state width.
    pub hidden: usize,
    /// LSTM layers.
    pub layers: usize,
    /// Head hidden width.
    pub head: usize,
    /// The training loss.
    pub loss: NextLoss,
    /// Means of `[q, q̇, q_cmd − q]` (3d).
    pub input_mean: Vec<f32>,
    /// Standard deviations of the inputs (floored).
    pub input_std: Vec<f32>,
    /// Torque means (d).
    pub tau_mean: Vec<f32>,
    /// Torque standard deviations (d, floored).
    pub tau_std: Vec<f32>,
}

impl NextArchitecture {
    /// The window: L samples ending at the scored one, no horizon, no exclusion.
    pub fn window_spec(&self) -> WindowSpec {
        WindowSpec {
            history: self.history,
            horizon: 0,
            state_exclusion: false,
        }
    }

    /// `(field, stored, expected)` sizes for `joints` joints.
    pub fn sizes(&self, joints: usize) -> Vec<(&'static str, usize, usize)> {
        vec![
            ("architecture.joints", self.joints, joints),
            ("architecture.input_mean", self.input_mean.len(), 3 * joints),
            ("architecture.input_std", self.input_std.len(), 3 * joints),
            ("architecture.tau_mean", self.tau_mean.len(), joints),
            ("architecture.tau_std", self.tau_std.len(), joints),
        ]
    }
}

/// A sample's NEXT input `[q, q̇, q_cmd − q]`, raw.
fn raw_input(s: &Sample, out: &mut Vec<f32>) {
    out.extend(s.state.q_rad.iter().map(|v| *v as f32));
    out.extend(s.state.qd_rad_s.iter().map(|v| *v as f32));
    out.extend(
        s.command
            .q_rad
            .iter()
            .zip(&s.state.q_rad)
            .map(|(c, q)| (c - q) as f32),
    );
}

/// One shard's buffers.
#[derive(Debug, Default)]
pub(crate) struct NextWork {
    x: Vec<f32>,
    cache: LstmCache,
    a1: Vec<f32>,
    out: Vec<f32>,
    d_out: Vec<f32>,
    d_a1: Vec<f32>,
    d_last: Vec<f32>,
}

/// The NEXT network.
#[derive(Clone, Debug)]
pub struct NextPredictor {
    arch: NextArchitecture,
    params: ParamStore,
    lstm: Lstm,
    fc1: Linear,
    fc2: Linear,
    threads: usize,
}

impl NextPredictor {
    /// A freshly initialised network (PyTorch's defaults from ChaCha8 seeded with `seed`).
    ///
    /// # Errors
    /// [`Error::InvalidConfig`] for zero sizes or statistics of the wrong length.
    pub fn new(arch: NextArchitecture, seed: u64) -> Result<Self> {
        for (field, v) in [
            ("architecture.joints", arch.joints),
            ("architecture.history", arch.history),
            ("architecture.hidden", arch.hidden),
            ("architecture.layers", arch.layers),
            ("architecture.head", arch.head),
        ] {
            if v == 0 {
                return Err(Error::InvalidConfig {
                    field,
                    message: "must be at least 1".to_owned(),
                });
            }
        }
        for (field, got, want) in arch.sizes(arch.joints) {
            if got != want {
                return Err(Error::InvalidConfig {
                    field,
                    message: format!("{got} values, need {want}"),
                });
            }
        }
        let d = arch.joints;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut params = ParamStore::new();
        let lstm = Lstm::new(
            &mut params,
            &mut rng,
            "lstm.",
            (3 * d, arch.hidden, arch.layers),
        );
        let fc1 =
            Linear::pytorch_default(&mut params, &mut rng, "head.0", (arch.hidden, arch.head));
        let fc2 = Linear::pytorch_default(&mut params, &mut rng, "head.2", (arch.head, d));
        Ok(Self {
            arch,
            params,
            lstm,
            fc1,
            fc2,
            threads: default_threads(),
        })
    }

    /// What the model folder stores besides the weights.
    pub fn architecture(&self) -> &NextArchitecture {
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

    /// The z-scored inputs of the window ending at `t`, appended to `out`.
    fn push_inputs(&self, run: &[Sample], t: usize, out: &mut Vec<f32>) -> Result<()> {
        let l = self.arch.history;
        check_window(run, t, l, self.arch.joints)?;
        for s in &run[t + 1 - l..=t] {
            let start = out.len();
            raw_input(s, out);
            for ((v, m), sd) in out[start..]
                .iter_mut()
                .zip(&self.arch.input_mean)
                .zip(&self.arch.input_std)
            {
                *v = (*v - m) / sd;
            }
        }
        Ok(())
    }

    /// Forward of `nb` windows whose inputs are in `w.x`; z-scored torques in `w.out`.
    fn forward(&self, p: &[f32], nb: usize, w: &mut NextWork) {
        let (l, hh, d) = (self.arch.history, self.arch.head, self.arch.joints);
        self.lstm
            .forward(Weights::new(p), &w.x, nb, l, &mut w.cache);
        w.a1.resize(nb * hh, 0.0);
        self.fc1
            .forward(Weights::new(p), w.cache.last_output(), nb, &mut w.a1);
        for v in &mut w.a1 {
            *v = v.max(0.0);
        }
        w.out.resize(nb * d, 0.0);
        self.fc2.forward(Weights::new(p), &w.a1, nb, &mut w.out);
    }

    /// Backward from `w.d_out` after [`Self::forward`]: parameter gradients into `g`.
    fn backward(&self, p: &[f32], nb: usize, w: &mut NextWork, g: &mut [f32]) {
        let (l, hd, hh) = (self.arch.history, self.arch.hidden, self.arch.head);
        w.d_a1.resize(nb * hh, 0.0);
        self.fc2
            .backward(p, &w.a1, &w.d_out, nb, g, Some((&mut w.d_a1, false)));
        for (dv, a) in w.d_a1.iter_mut().zip(&w.a1) {
            if *a <= 0.0 {
                *dv = 0.0;
            }
        }
        w.d_last.resize(nb * hd, 0.0);
        self.fc1.backward(
            p,
            w.cache.last_output(),
            &w.d_a1,
            nb,
            g,
            Some((&mut w.d_last, false)),
        );
        let d_out = OutputGrad {
            from_step: l - 1,
            d: &w.d_last,
        };
        self.lstm.backward(p, &mut w.cache, d_out, g, None);
    }

    fn denorm(&self, z: &[f32]) -> Vec<f64> {
        z.iter()
            .zip(&self.arch.tau_mean)
            .zip(&self.arch.tau_std)
            .map(|((z, m), s)| f64::from(*z) * f64::from(*s) + f64::from(*m))
            .collect()
    }

    /// The z-scored prediction of one window of z-scored inputs `x` (`history × 3d`), the
    /// network alone (the speed bench's one-window latency).
    pub(crate) fn forward_one<'w>(&self, x: &[f32], w: &'w mut NextWork) -> &'w [f32] {
        self.forward_batch(x, 1, w)
    }

    /// [`Self::forward_one`] of `nb` consecutive windows in `x`.
    pub(crate) fn forward_batch<'w>(&self, x: &[f32], nb: usize, w: &'w mut NextWork) -> &'w [f32] {
        w.x.clear();
        w.x.extend_from_slice(x);
        self.forward(self.params.as_slice(), nb, w);
        &w.out
    }

    fn predict_one_window(&self, run: &[Sample], t: usize, w: &mut NextWork) -> Result<Vec<f64>> {
        w.x.clear();
        self.push_inputs(run, t, &mut w.x)?;
        self.forward(self.params.as_slice(), 1, w);
        Ok(self.denorm(&w.out))
    }
}

impl TorquePredictor for NextPredictor {
    fn name(&self) -> &str {
        "next-lstm"
    }

    fn window_spec(&self) -> WindowSpec {
        self.arch.window_spec()
    }

    fn joints(&self) -> usize {
        self.arch.joints
    }

    fn predict_torque_batch(&self, run: &[Sample], ends: &[usize]) -> Result<Vec<Vec<f64>>> {
        map_parallel(self.threads, ends.len(), |k, w: &mut NextWork| {
            self.predict_one_window(run, ends[k], w)
        })
        .into_iter()
        .collect()
    }

    fn predict_torque_one(&mut self, recent: &[Sample]) -> Result<Vec<f64>> {
        let (w, t) = tail(recent, self.arch.history);
        self.predict_one_window(w, t, &mut NextWork::default())
    }
}

/// The loss of z-scored predictions against targets (summed), and `scale·∂/∂pred` into `d`.
fn loss_sum(kind: NextLoss, pred: &[f32], y: &[f32], scale: f32, d: &mut Vec<f32>) -> f64 {
    d.resize(pred.len(), 0.0);
    let mut total = 0.0f64;
    for ((p, t), g) in pred.iter().zip(y).zip(d.iter_mut()) {
        let e = p - t;
        let (l, dl) = match kind {
            NextLoss::Mse => (e * e, 2.0 * e),
            NextLoss::SmoothL1 if e.abs() < 1.0 => (0.5 * e * e, e),
            NextLoss::SmoothL1 => (e.abs() - 0.5, e.signum()),
        };
        total += f64::from(l);
        *g = scale * dl;
    }
    total
}

/// A run's z-scored inputs and torques per sample.
pub(crate) struct NextRun {
    /// Inputs `[q, q̇, q_cmd − q]`, one row of 3d per sample.
    pub(crate) x: Vec<f32>,
    /// Torques, one row of d per sample.
    pub(crate) tau: Vec<f32>,
}

/// The network with its data, for the training loop (and the speed bench).
pub(crate) struct NextObjective<'a> {
    pub(crate) net: NextPredictor,
    pub(crate) train: &'a [NextRun],
    pub(crate) val: &'a [NextRun],
    /// The shards' buffers, kept between steps.
    pub(crate) pool: ShardPool<NextWork>,
}

impl NextObjective<'_> {
    fn run(&self, runs: &[NextRun], windows: &[(u32, u32)], grads: Option<&mut Grads>) -> f64 {
        let net = &self.net;
        let (l, d) = (net.arch.history, net.arch.joints);
        let n = windows.len() * d;
        let scale = 1.0 / n.max(1) as f32;
        let p = net.params.as_slice();
        let shard = |r: Range<usize>, w: &mut NextWork, g: &mut [f32]| {
            w.x.clear();
            let mut y = Vec::with_capacity(r.len() * d);
            for &(k, t) in &windows[r.clone()] {
                let run = &runs[k as usize];
                let t = t as usize;
                w.x.extend_from_slice(&run.x[(t + 1 - l) * 3 * d..(t + 1) * 3 * d]);
                y.extend_from_slice(&run.tau[t * d..(t + 1) * d]);
            }
            net.forward(p, r.len(), w);
            let mut d_out = std::mem::take(&mut w.d_out);
            let loss = loss_sum(net.arch.loss, &w.out, &y, scale, &mut d_out);
            w.d_out = d_out;
            if !g.is_empty() {
                net.backward(p, r.len(), w, g);
            }
            loss
        };
        let total = loss_sharded(&self.pool, net.threads, windows.len(), grads, shard);
        total / n.max(1) as f64
    }
}

impl Objective for NextObjective<'_> {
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

/// Mean and floored standard deviation of rows of width `w`.
fn moments(rows: &[f32], w: usize) -> (Vec<f32>, Vec<f32>) {
    let n = (rows.len() / w).max(1) as f64;
    let (mut s, mut s2) = (vec![0.0f64; w], vec![0.0f64; w]);
    for r in rows.chunks_exact(w) {
        for (k, v) in r.iter().enumerate() {
            s[k] += f64::from(*v);
            s2[k] += f64::from(*v) * f64::from(*v);
        }
    }
    let mean: Vec<f64> = s.iter().map(|v| v / n).collect();
    let std = s2
        .iter()
        .zip(&mean)
        .map(|(v, m)| ((v / n - m * m).max(0.0).sqrt() as f32).max(crate::data::STD_FLOOR))
        .collect();
    (mean.iter().map(|m| *m as f32).collect(), std)
}

/// Trains the NEXT baseline.
pub(crate) fn train_next(
    train: &[RunData],
    val: &[RunData],
    cfg: &MethodConfig,
    kind: RobotKind,
    progress: &mut dyn FnMut(&EpochReport),
) -> Result<Fitted> {
    let (history, loss) = cfg.next.resolve(kind);
    let spec = WindowSpec {
        history,
        horizon: 0,
        state_exclusion: false,
    };
    let d = check_sets(train, val, spec)?;
    let raw = |runs: &[RunData]| -> (Vec<f32>, Vec<f32>) {
        let (mut x, mut tau) = (Vec::new(), Vec::new());
        for r in runs {
            for s in &r.samples {
                raw_input(s, &mut x);
                tau.extend(s.state.tau_nm.iter().map(|v| *v as f32));
            }
        }
        (x, tau)
    };
    let (tx, tt) = raw(train);
    let (input_mean, input_std) = moments(&tx, 3 * d);
    let (tau_mean, tau_std) = moments(&tt, d);
    let arch = NextArchitecture {
        joints: d,
        history,
        hidden: cfg.next.hidden,
        layers: cfg.next.layers,
        head: cfg.next.head,
        loss,
        input_mean,
        input_std,
        tau_mean,
        tau_std,
    };
    let zscore = |runs: &[RunData]| -> Vec<NextRun> {
        runs.iter()
            .map(|r| {
                let (mut x, mut tau) = (Vec::new(), Vec::new());
                for s in &r.samples {
                    let start = x.len();
                    raw_input(s, &mut x);
                    for ((v, m), sd) in x[start..]
                        .iter_mut()
                        .zip(&arch.input_mean)
                        .zip(&arch.input_std)
                    {
                        *v = (*v - m) / sd;
                    }
                    for (j, v) in s.state.tau_nm.iter().enumerate() {
                        tau.push((*v as f32 - arch.tau_mean[j]) / arch.tau_std[j]);
                    }
                }
                NextRun { x, tau }
            })
            .collect()
    };
    let (tn, vn) = (zscore(train), zscore(val));
    let mut net = NextPredictor::new(arch.clone(), cfg.train.seed)?;
    if let Some(t) = cfg.train.threads {
        net.set_threads(t);
    }
    let tr: Vec<&RunData> = train.iter().collect();
    let va: Vec<&RunData> = val.iter().collect();
    let mut obj = NextObjective {
        net,
        train: &tn,
        val: &vn,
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
        predictor: MethodPredictor::Next(p),
        normalizer: fit_normalizer(train)?,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::families::common::gradcheck::check;

    fn tiny(loss: NextLoss) -> NextPredictor {
        let d = 2;
        let arch = NextArchitecture {
            joints: d,
            history: 4,
            hidden: 3,
            layers: 2,
            head: 5,
            loss,
            input_mean: vec![0.0; 3 * d],
            input_std: vec![1.0; 3 * d],
            tau_mean: vec![0.0; d],
            tau_std: vec![1.0; d],
        };
        NextPredictor::new(arch, 5).unwrap()
    }

    /// The whole model (LSTM, head with its ReLU, loss) against finite differences, for both
    /// losses. The head's bias is set to ±3 so that no ReLU input lies within a difference step
    /// of the kink: +3 checks the active path, −3 that the inactive one passes no gradient.
    #[test]
    fn the_whole_models_gradient_matches_finite_differences() {
        for (kind, bias) in [
            (NextLoss::Mse, 3.0),
            (NextLoss::SmoothL1, 3.0),
            (NextLoss::Mse, -3.0),
        ] {
            let mut net = tiny(kind);
            net.params_mut().get_mut("head.0.bias").unwrap().fill(bias);
            let nb = 3;
            let x: Vec<f32> = (0..nb * 4 * 6).map(|i| (0.37 * i as f32).sin()).collect();
            // Targets far enough to use both branches of the Smooth L1.
            let y: Vec<f32> = (0..nb * 2).map(|i| 1.5 * (1.3 * i as f32).cos()).collect();
            let loss = |p: &[f32]| {
                let mut w = NextWork {
                    x: x.clone(),
                    ..NextWork::default()
                };
                net.forward(p, nb, &mut w);
                let mut d = Vec::new();
                loss_sum(kind, &w.out, &y, 1.0, &mut d)
            };
            let mut w = NextWork {
                x: x.clone(),
                ..NextWork::default()
            };
            let p = net.params().as_slice();
            net.forward(p, nb, &mut w);
            let mut d_out = Vec::new();
            loss_sum(kind, &w.out, &y, 1.0, &mut d_out);
            w.d_out = d_out;
            let mut g = vec![0.0; p.len()];
            net.backward(p, nb, &mut w, &mut g);
            if bias > 0.0 {
                check(p, &g, loss);
            } else {
                // Every head unit is off: only the output layer's bias learns.
                let lstm_and_fc1 = net
                    .params()
                    .spec("head.2.weight")
                    .unwrap()
                    .id()
                    .range()
                    .start;
                assert!(g[..lstm_and_fc1].iter().all(|v| *v == 0.0));
                let b2 = net.params().spec("head.2.bias").unwrap().id().range();
                assert!(g[b2].iter().any(|v| *v != 0.0));
            }
        }
    }

    #[test]
    fn per_robot_defaults_are_the_papers() {
        let s = NextSettings::default();
        assert_eq!(s.resolve(RobotKind::Arx), (50, NextLoss::Mse));
        assert_eq!(s.resolve(RobotKind::G1), (25, NextLoss::SmoothL1));
        let own = NextSettings {
            history: Some(30),
            ..NextSettings::default()
        };
        assert_eq!(own.resolve(RobotKind::G1), (30, NextLoss::SmoothL1));
    }
}
