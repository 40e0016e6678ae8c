//! The training loop the learned families and the NEXT baseline share with CoPRE's
//! ([`crate::train`]): AdamW, shuffled batches of 256 windows from a seeded ChaCha8 stream, at
//! most `max_epochs` epochs, stopping after `patience` without validation improvement, keeping the
//! best checkpoint; and the window assembly of the families (CoPRE's layout: states and commands
//! over `(t_a − L, t_a]`, the commands of `(t_a, t]`, targets the states of `(t_a, t]`).

use std::time::Instant;

use copre_robot::Sample;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use crate::Result;
use crate::data::{Normalizer, WindowSpec, command_features, state_features};
use crate::dataset::RunData;
use crate::families::common::check_window;
use crate::nn::{AdamW, Grads, ParamStore, WindowBatch};
use crate::train::{EpochReport, TrainConfig};

/// A model with a loss over windows `(run, end)` of its training or validation data.
pub(crate) trait Objective {
    /// The parameters.
    fn params(&self) -> &ParamStore;
    /// The parameters, for the optimiser.
    fn params_mut(&mut self) -> &mut ParamStore;
    /// The mean loss of training windows `windows` and its gradient into `grads`.
    fn loss_and_grad(&self, windows: &[(u32, u32)], grads: &mut Grads) -> Result<f64>;
    /// The mean loss over validation windows `windows`.
    fn val_loss(&self, windows: &[(u32, u32)]) -> Result<f64>;
}

/// Trains `model` on `train_windows`, selecting the checkpoint on `val_windows`; returns
/// `(epochs run, best epoch, best validation loss)` with the best weights in the model.
pub(crate) fn fit(
    model: &mut dyn Objective,
    train_windows: &[(u32, u32)],
    val_windows: &[(u32, u32)],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&EpochReport),
) -> Result<(usize, usize, f64)> {
    crate::train::check_epochs(cfg)?;
    let mut opt = AdamW::new(cfg.lr, cfg.weight_decay);
    let mut grads = Grads::new(model.params());
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut order = train_windows.to_vec();
    let mut best = (f64::INFINITY, 0usize, model.params().clone());
    let mut epochs = 0;
    for epoch in 1..=cfg.max_epochs {
        epochs = epoch;
        order.shuffle(&mut rng);
        let start = Instant::now();
        let (mut sum, mut steps) = (0.0, 0usize);
        for chunk in order.chunks(cfg.batch_size.max(1)) {
            let loss = model.loss_and_grad(chunk, &mut grads)?;
            crate::train::check_loss(epoch, "training", loss)?;
            sum += loss;
            opt.step(model.params_mut(), &grads)?;
            steps += 1;
        }
        let secs = start.elapsed().as_secs_f64();
        let val_loss = model.val_loss(val_windows)?;
        crate::train::check_loss(epoch, "validation", val_loss)?;
        if val_loss < best.0 {
            best = (val_loss, epoch, model.params().clone());
        }
        progress(&EpochReport {
            epoch,
            max_epochs: cfg.max_epochs,
            train_loss: sum / steps.max(1) as f64,
            val_loss,
            best_val_loss: best.0,
            windows_per_sec: order.len() as f64 / secs.max(1e-9),
        });
        if epoch - best.1 >= cfg.patience.max(1) {
            break;
        }
    }
    let (best_val_loss, best_epoch, params) = best;
    *model.params_mut() = params;
    Ok((epochs, best_epoch, best_val_loss))
}

/// A run's samples as normalised state and command rows.
pub(crate) struct NormRun {
    /// States `[q, q̇, τ]`, one row of 3d per sample.
    pub x: Vec<f32>,
    /// Commands `[q_cmd, q̇_cmd]`, one row of 2d per sample.
    pub u: Vec<f32>,
}

/// Normalises every sample of every run.
pub(crate) fn normalize_runs(runs: &[RunData], norm: &Normalizer) -> Vec<NormRun> {
    runs.iter()
        .map(|r| {
            let (mut x, mut u) = (Vec::new(), Vec::new());
            for s in &r.samples {
                let start = x.len();
                state_features(s, &mut x);
                norm.norm_x(&mut x[start..]);
                let start = u.len();
                command_features(s, &mut u);
                norm.norm_u(&mut u[start..]);
            }
            NormRun { x, u }
        })
        .collect()
}

/// The batch and the targets `(B, H, 3d)` of `windows`.
pub(crate) fn assemble(
    runs: &[NormRun],
    windows: &[(u32, u32)],
    spec: WindowSpec,
    d: usize,
    batch: &mut WindowBatch,
    y: &mut Vec<f32>,
) {
    let (l, h) = (spec.history, spec.horizon);
    let (sx, su) = (3 * d, 2 * d);
    batch.b = windows.len();
    batch.xs.clear();
    batch.us.clear();
    batch.uf.clear();
    y.clear();
    for &(k, t) in windows {
        let r = &runs[k as usize];
        let t = t as usize;
        let a = t - h;
        let first = a + 1 - l;
        batch.xs.extend_from_slice(&r.x[first * sx..(a + 1) * sx]);
        batch.us.extend_from_slice(&r.u[first * su..(a + 1) * su]);
        batch.uf.extend_from_slice(&r.u[(a + 1) * su..(t + 1) * su]);
        y.extend_from_slice(&r.x[(a + 1) * sx..(t + 1) * sx]);
    }
}

/// Appends the normalised window ending at `t` of `run` to `batch` (the streaming and batch
/// prediction path; the same values as [`assemble`] gives for training).
///
/// # Errors
/// [`crate::Error::Data`] for a window outside the run or samples with another joint count.
pub(crate) fn push_window(
    run: &[Sample],
    t: usize,
    spec: WindowSpec,
    norm: &Normalizer,
    d: usize,
    batch: &mut WindowBatch,
) -> Result<()> {
    let (l, h) = (spec.history, spec.horizon);
    check_window(run, t, spec.span(), d)?;
    let a = t - h;
    for (i, s) in run.iter().enumerate().take(t + 1).skip(a + 1 - l) {
        let dst = if i <= a { &mut batch.us } else { &mut batch.uf };
        let start = dst.len();
        command_features(s, dst);
        norm.norm_u(&mut dst[start..]);
        if i <= a {
            let start = batch.xs.len();
            state_features(s, &mut batch.xs);
            norm.norm_x(&mut batch.xs[start..]);
        }
    }
    batch.b += 1;
    Ok(())
}

/// The final-step torque of a prediction `(H, 3d)`, denormalised to N·m.
pub(crate) fn final_torque(norm: &Normalizer, pred: &[f32], h: usize, d: usize) -> Vec<f64> {
    let sx = 3 * d;
    let last = &pred[(h - 1) * sx..h * sx];
    (0..d)
        .map(|j| norm.denorm_x(2 * d + j, last[2 * d + j]))
        .collect()
}
