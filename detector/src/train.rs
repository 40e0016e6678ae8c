//! Training the predictor on contact-free recordings (paper §Implementation details).
//!
//! Windows are cut from each run without crossing a timing fault; inputs and targets are
//! normalised with training statistics; the loss is `ℓ_τ + 0.1 ℓ_q + 0.1 ℓ_q̇` in normalised
//! coordinates over all H predicted steps; AdamW (lr 5e-4, weight decay 1e-4), batch 256, at most
//! 60 epochs, stopping after 10 without validation improvement, keeping the best checkpoint.
//! The model initialisation and the shuffling are seeded ChaCha8 streams, so a seed reproduces
//! the weights bit for bit (the engine is bitwise deterministic for any thread count).
//! Afterwards the residual statistics (b, σ) are taken on the training windows.

use std::time::Instant;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::data::{Normalizer, WindowSpec, command_features, state_features, valid_window_ends};
use crate::dataset::RunData;
use crate::nn::{
    AdamW, CopreTransformer, Decoding, Grads, TransformerConfig, WindowBatch, WindowModel,
    group_mean_weights,
};
use crate::predictor::{TorquePredictor, TransformerPredictor};
use crate::score::ResidualStats;
use crate::{Error, Result};

/// Training settings; [`Default`] gives the paper's.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Seed of the initialisation and of the shuffling (paper: 7, 17, 27).
    pub seed: u64,
    /// L, history samples.
    pub history: usize,
    /// H, predicted samples.
    pub horizon: usize,
    /// State exclusion (the paper's `true`; `false` is the ablation's "exclusion off").
    pub state_exclusion: bool,
    /// Direct multi-step decoding (the paper's) or the ablation's autoregressive rollout.
    pub decoding: Decoding,
    /// Most epochs (60).
    pub max_epochs: usize,
    /// Epochs without validation improvement before stopping (10).
    pub patience: usize,
    /// Windows per step (256).
    pub batch_size: usize,
    /// AdamW learning rate (5e-4).
    pub lr: f32,
    /// AdamW weight decay (1e-4).
    pub weight_decay: f32,
    /// Loss weight of q (0.1).
    pub alpha_q: f32,
    /// Loss weight of q̇ (0.1).
    pub alpha_qd: f32,
    /// Token width (96).
    pub d_model: usize,
    /// Attention heads (4).
    pub heads: usize,
    /// Feed-forward width (192).
    pub ff: usize,
    /// Encoder and decoder layers each (2).
    pub layers: usize,
    /// Threads of the engine; `None` uses the machine's parallelism. Results do not depend on it.
    pub threads: Option<usize>,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            seed: 7,
            history: 20,
            horizon: 3,
            state_exclusion: true,
            decoding: Decoding::Direct,
            max_epochs: 60,
            patience: 10,
            batch_size: 256,
            lr: 5e-4,
            weight_decay: 1e-4,
            alpha_q: 0.1,
            alpha_qd: 0.1,
            d_model: 96,
            heads: 4,
            ff: 192,
            layers: 2,
            threads: None,
        }
    }
}

/// Refuses an epoch loop that would write an untrained model (`max_epochs` = 0).
///
/// # Errors
/// [`Error::InvalidConfig`] naming `max_epochs`.
pub(crate) fn check_epochs(cfg: &TrainConfig) -> Result<()> {
    if cfg.max_epochs == 0 {
        return Err(Error::InvalidConfig {
            field: "max_epochs",
            message: "0 epochs would write an untrained model; give at least 1".to_owned(),
        });
    }
    Ok(())
}

/// Refuses a NaN or infinite `which` (`training` or `validation`) loss of `epoch`: the weights
/// have diverged and no checkpoint after it is usable.
///
/// # Errors
/// [`Error::Diverged`] naming the epoch.
pub(crate) fn check_loss(epoch: usize, which: &'static str, loss: f64) -> Result<()> {
    if loss.is_finite() {
        Ok(())
    } else {
        Err(Error::Diverged { epoch, which, loss })
    }
}

impl TrainConfig {
    /// The window spec.
    pub fn window_spec(&self) -> WindowSpec {
        WindowSpec {
            history: self.history,
            horizon: self.horizon,
            state_exclusion: self.state_exclusion,
        }
    }

    /// The architecture for an arm of `joints` joints.
    pub fn architecture(&self, joints: usize) -> TransformerConfig {
        TransformerConfig {
            d_model: self.d_model,
            heads: self.heads,
            encoder_layers: self.layers,
            decoder_layers: self.layers,
            ff: self.ff,
            history_steps: self.history,
            horizon_steps: self.horizon,
            state_exclusion: self.state_exclusion,
            decoding: self.decoding,
            ..TransformerConfig::paper(joints)
        }
    }
}

/// What one epoch did, for a progress display.
#[derive(Clone, Debug, PartialEq)]
pub struct EpochReport {
    /// The epoch, from 1.
    pub epoch: usize,
    /// The most epochs that may run.
    pub max_epochs: usize,
    /// Mean training loss over the epoch's steps.
    pub train_loss: f64,
    /// Validation loss after the epoch.
    pub val_loss: f64,
    /// Best validation loss so far.
    pub best_val_loss: f64,
    /// Training throughput, windows per second.
    pub windows_per_sec: f64,
}

/// What training used and reached, stored in the model's config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainingSummary {
    /// Training recordings.
    pub train_files: Vec<String>,
    /// Validation recordings.
    pub validation_files: Vec<String>,
    /// Training windows.
    pub train_windows: usize,
    /// Validation windows.
    pub validation_windows: usize,
    /// Intervals skipped because of timing faults (gaps, duplicates, reversals).
    pub timing_faults: usize,
    /// Epochs run.
    pub epochs: usize,
    /// The epoch whose weights were kept (from 1).
    pub best_epoch: usize,
    /// Its validation loss (normalised units).
    pub best_val_loss: f64,
    /// The seed.
    pub seed: u64,
}

/// A trained predictor with its residual statistics.
#[derive(Clone, Debug)]
pub struct TrainOutcome {
    /// The predictor with the best checkpoint's weights.
    pub predictor: TransformerPredictor,
    /// b and σ on the training windows.
    pub residual: ResidualStats,
    /// What was used and reached.
    pub summary: TrainingSummary,
}

/// A run's samples as normalised feature rows.
struct NormRun {
    x: Vec<f32>,
    u: Vec<f32>,
}

fn normalize_run(run: &RunData, norm: &Normalizer) -> NormRun {
    let (mut x, mut u) = (Vec::new(), Vec::new());
    for s in &run.samples {
        let start = x.len();
        state_features(s, &mut x);
        norm.norm_x(&mut x[start..]);
        let start = u.len();
        command_features(s, &mut u);
        norm.norm_u(&mut u[start..]);
    }
    NormRun { x, u }
}

/// Checks that every run has the first run's joints, in every sample.
pub(crate) fn check_runs(runs: &[&RunData]) -> Result<Vec<String>> {
    let first = runs.first().ok_or_else(|| Error::Data {
        path: Default::default(),
        message: "no training recordings".to_owned(),
    })?;
    let names = first.meta.joint_names.clone();
    let d = names.len();
    for r in runs {
        if r.meta.joint_names != names {
            return Err(Error::Data {
                path: r.path.clone(),
                message: format!(
                    "joints {} differ from {} of {}",
                    r.meta.joint_names.join(", "),
                    names.join(", "),
                    first.path.display()
                ),
            });
        }
        for (i, s) in r.samples.iter().enumerate() {
            let lens = [
                s.state.q_rad.len(),
                s.state.qd_rad_s.len(),
                s.state.tau_nm.len(),
                s.command.q_rad.len(),
                s.command.qd_rad_s.len(),
            ];
            if lens.iter().any(|&n| n != d) {
                return Err(Error::Data {
                    path: r.path.clone(),
                    message: format!("sample {i} does not have {d} joints in every field"),
                });
            }
            let finite = [&s.state.q_rad, &s.state.qd_rad_s, &s.state.tau_nm]
                .into_iter()
                .chain([&s.command.q_rad, &s.command.qd_rad_s])
                .all(|v| v.iter().all(|x| x.is_finite()));
            if !finite {
                return Err(Error::Data {
                    path: r.path.clone(),
                    message: format!("sample {i} has a NaN or infinite value"),
                });
            }
        }
    }
    Ok(names)
}

/// The `(run, end)` windows of a set of runs.
pub(crate) fn windows_of(runs: &[&RunData], spec: WindowSpec) -> Vec<(u32, u32)> {
    let mut out = Vec::new();
    for (k, r) in runs.iter().enumerate() {
        for t in valid_window_ends(r.samples.len(), spec, &r.bad_intervals) {
            out.push((k as u32, t as u32));
        }
    }
    out
}

/// Assembles the batch and targets of `windows`.
fn assemble(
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
    batch.xq.clear();
    y.clear();
    for &(k, t) in windows {
        let r = &runs[k as usize];
        let t = t as usize;
        let a = t - h;
        let first = a + 1 - l;
        batch.xs.extend_from_slice(&r.x[first * sx..(a + 1) * sx]);
        batch.us.extend_from_slice(&r.u[first * su..(a + 1) * su]);
        batch.uf.extend_from_slice(&r.u[(a + 1) * su..(t + 1) * su]);
        if !spec.state_exclusion {
            // Query h takes the measured state at a + h − 1.
            batch.xq.extend_from_slice(&r.x[a * sx..t * sx]);
        }
        y.extend_from_slice(&r.x[(a + 1) * sx..(t + 1) * sx]);
    }
}

/// Windows per validation chunk.
const EVAL_CHUNK: usize = 1024;

/// Mean loss over all windows.
fn mean_loss(
    model: &CopreTransformer,
    runs: &[NormRun],
    windows: &[(u32, u32)],
    spec: WindowSpec,
    d: usize,
    weights: &[f32],
) -> Result<f64> {
    let (mut batch, mut y) = (WindowBatch::default(), Vec::new());
    let mut total = 0.0;
    for chunk in windows.chunks(EVAL_CHUNK) {
        assemble(runs, chunk, spec, d, &mut batch, &mut y);
        total += f64::from(model.loss(&batch, &y, weights)?) * chunk.len() as f64;
    }
    Ok(total / windows.len().max(1) as f64)
}

/// Trains the predictor on `train_runs`, selecting the checkpoint on `validation_runs` (split
/// by file), and computes the residual statistics on the training windows. `progress` is called
/// after every epoch.
///
/// # Errors
/// [`Error::Data`] when there are no runs or windows, joints differ between runs, or a sample
/// is malformed; [`Error::InvalidConfig`] for `max_epochs` = 0; [`Error::Diverged`] naming the
/// epoch when a training or validation loss is not finite (nothing is returned to save);
/// engine errors otherwise.
pub fn train(
    train_runs: &[RunData],
    validation_runs: &[RunData],
    cfg: &TrainConfig,
    progress: &mut dyn FnMut(&EpochReport),
) -> Result<TrainOutcome> {
    check_epochs(cfg)?;
    let spec = cfg.window_spec();
    TransformerPredictor::check_spec(spec)?;
    let tr: Vec<&RunData> = train_runs.iter().collect();
    let va: Vec<&RunData> = validation_runs.iter().collect();
    let names = check_runs(&tr.iter().chain(&va).copied().collect::<Vec<_>>())?;
    let d = names.len();
    let train_windows = windows_of(&tr, spec);
    let val_windows = windows_of(&va, spec);
    for (what, w, runs) in [
        ("training", &train_windows, &tr),
        ("validation", &val_windows, &va),
    ] {
        if w.is_empty() {
            return Err(Error::Data {
                path: runs.first().map(|r| r.path.clone()).unwrap_or_default(),
                message: format!(
                    "no {what} windows: every {what} run is shorter than L + H = {} samples \
                     between timing faults",
                    spec.span()
                ),
            });
        }
    }
    let samples: Vec<&[copre_robot::Sample]> = tr.iter().map(|r| &r.samples[..]).collect();
    let norm = Normalizer::fit(&samples).ok_or_else(|| Error::Data {
        path: tr[0].path.clone(),
        message: "cannot compute normalisation statistics".to_owned(),
    })?;
    let train_norm: Vec<NormRun> = tr.iter().map(|r| normalize_run(r, &norm)).collect();
    let val_norm: Vec<NormRun> = va.iter().map(|r| normalize_run(r, &norm)).collect();

    let arch = cfg.architecture(d);
    let mut model = CopreTransformer::new(&arch, cfg.seed)?;
    if let Some(t) = cfg.threads {
        model.set_threads(t);
    }
    let weights = group_mean_weights(&[(d, cfg.alpha_q), (d, cfg.alpha_qd), (d, 1.0)]);
    let mut opt = AdamW::new(cfg.lr, cfg.weight_decay);
    let mut grads = Grads::new(model.params());
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut order = train_windows.clone();
    let (mut batch, mut y) = (WindowBatch::default(), Vec::new());
    let mut best = (f64::INFINITY, 0usize, model.params().clone());
    let mut epochs = 0;
    for epoch in 1..=cfg.max_epochs {
        epochs = epoch;
        order.shuffle(&mut rng);
        let start = Instant::now();
        let (mut sum, mut steps) = (0.0, 0usize);
        for chunk in order.chunks(cfg.batch_size.max(1)) {
            assemble(&train_norm, chunk, spec, d, &mut batch, &mut y);
            let loss = model.loss_and_grad(&batch, &y, &weights, &mut grads)?;
            check_loss(epoch, "training", f64::from(loss))?;
            opt.step(model.params_mut(), &grads)?;
            sum += f64::from(loss);
            steps += 1;
        }
        let secs = start.elapsed().as_secs_f64();
        let val_loss = mean_loss(&model, &val_norm, &val_windows, spec, d, &weights)?;
        check_loss(epoch, "validation", val_loss)?;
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
    let predictor = TransformerPredictor::new(model, norm)?;

    let mut rows = Vec::with_capacity(train_windows.len());
    for r in &tr {
        let ends = valid_window_ends(r.samples.len(), spec, &r.bad_intervals);
        let pred = predictor.predict_torque_batch(&r.samples, &ends)?;
        for (t, p) in ends.iter().zip(pred) {
            let tau = &r.samples[*t].state.tau_nm;
            rows.push(tau.iter().zip(&p).map(|(m, e)| m - e).collect::<Vec<f64>>());
        }
    }
    let residual = ResidualStats::from_residuals(&rows).ok_or_else(|| Error::Data {
        path: tr[0].path.clone(),
        message: "no training residuals".to_owned(),
    })?;
    let file_names =
        |runs: &[&RunData]| runs.iter().map(|r| r.path.display().to_string()).collect();
    Ok(TrainOutcome {
        predictor,
        residual,
        summary: TrainingSummary {
            train_files: file_names(&tr),
            validation_files: file_names(&va),
            train_windows: train_windows.len(),
            validation_windows: val_windows.len(),
            timing_faults: tr.iter().chain(&va).map(|r| r.bad_intervals.len()).sum(),
            epochs,
            best_epoch,
            best_val_loss,
            seed: cfg.seed,
        },
    })
}
