//! Speed figures of the engine, measured like `shared/bench/torch_reference.py` measures PyTorch.
//!
//! Training: the paper's predictor, batch 256 of random windows, plain MSE, AdamW (lr 5e-4, weight
//! decay 1e-4); 3 warm-up steps, then the mean of 20 timed steps (forward, backward, update).
//! Inference: [`CopreTransformer::predict_one`] on one window, 50 warm-up calls, then 2000 timed
//! calls; percentiles of the individual call times.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::init::unit_uniform;
use super::{AdamW, CopreTransformer, Grads, TransformerConfig, WindowBatch, group_mean_weights};
use crate::Result;

/// Training throughput of one configuration.
#[derive(Clone, Debug, PartialEq)]
pub struct BenchFigures {
    /// Threads used.
    pub threads: usize,
    /// Arm joints (the state is 3·joints wide).
    pub joints: usize,
    /// Windows per step.
    pub batch: usize,
    /// Trainable scalars.
    pub params: usize,
    /// Mean wall time of a training step, milliseconds.
    pub ms_per_step: f64,
    /// Fastest step, milliseconds.
    pub best_ms_per_step: f64,
    /// Training windows per second (batch / mean step time).
    pub windows_per_s: f64,
}

impl std::fmt::Display for BenchFigures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "train batch {} (joints {}, threads {}, {} params): {:.1} ms/step (best {:.1}), {:.0} windows/s",
            self.batch,
            self.joints,
            self.threads,
            self.params,
            self.ms_per_step,
            self.best_ms_per_step,
            self.windows_per_s
        )
    }
}

/// Single-window prediction latency on one thread.
#[derive(Clone, Debug, PartialEq)]
pub struct InferenceFigures {
    /// Arm joints.
    pub joints: usize,
    /// Timed calls.
    pub calls: usize,
    /// Median call time, microseconds.
    pub p50_us: f64,
    /// 90th-percentile call time, microseconds.
    pub p90_us: f64,
    /// Mean call time, microseconds.
    pub mean_us: f64,
}

impl std::fmt::Display for InferenceFigures {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "one-window inference (joints {}): p50 {:.1} µs, p90 {:.1} µs, mean {:.1} µs over {} calls",
            self.joints, self.p50_us, self.p90_us, self.mean_us, self.calls
        )
    }
}

fn random(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    // Uniform with unit variance.
    (0..n)
        .map(|_| 3.0f32.sqrt() * (2.0 * unit_uniform(rng) - 1.0))
        .collect()
}

fn random_batch(cfg: &TransformerConfig, b: usize, rng: &mut ChaCha8Rng) -> WindowBatch {
    let dims = cfg.dims();
    let mut batch = WindowBatch {
        b,
        xs: random(rng, b * dims.xs_len()),
        us: random(rng, b * dims.us_len()),
        uf: random(rng, b * dims.uf_len()),
        xq: Vec::new(),
    };
    if cfg.takes_query_states() {
        batch.xq = random(rng, b * dims.xq_len());
    }
    batch
}

/// Measures training throughput of the paper's predictor for an arm of `joints` joints on
/// `threads` threads (batch 256).
pub fn run_train_bench(threads: usize, joints: usize) -> Result<BenchFigures> {
    run_train_bench_for(threads, &TransformerConfig::paper(joints))
}

/// [`run_train_bench`] for any architecture (an ablation variant, say); `joints` in the
/// figures is `cfg.state_dim / 3`.
pub fn run_train_bench_for(threads: usize, cfg: &TransformerConfig) -> Result<BenchFigures> {
    const BATCH: usize = 256;
    const WARMUP: usize = 3;
    const STEPS: usize = 20;
    let joints = cfg.state_dim / 3;
    let mut model = CopreTransformer::new(cfg, 7)?;
    model.set_threads(threads);
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let batch = random_batch(cfg, BATCH, &mut rng);
    let targets = random(&mut rng, BATCH * cfg.dims().out_len());
    let weights = group_mean_weights(&[(cfg.state_dim, 1.0)]);
    let mut grads = Grads::new(model.params());
    let mut opt = AdamW::new(5e-4, 1e-4);
    let mut times = Vec::with_capacity(STEPS);
    for i in 0..WARMUP + STEPS {
        let t0 = Instant::now();
        model.loss_and_grad(&batch, &targets, &weights, &mut grads)?;
        opt.step(model.params_mut(), &grads)?;
        if i >= WARMUP {
            times.push(t0.elapsed().as_secs_f64());
        }
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(BenchFigures {
        threads: model.threads(),
        joints,
        batch: BATCH,
        params: model.params().len(),
        ms_per_step: mean * 1e3,
        best_ms_per_step: best * 1e3,
        windows_per_s: BATCH as f64 / mean,
    })
}

/// Measures single-window prediction latency of the paper's predictor for `joints` joints.
pub fn run_inference_bench(joints: usize) -> Result<InferenceFigures> {
    const WARMUP: usize = 50;
    const CALLS: usize = 2000;
    let cfg = TransformerConfig::paper(joints);
    let model = CopreTransformer::new(&cfg, 7)?;
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let one = random_batch(&cfg, 1, &mut rng);
    let mut out = vec![0.0; cfg.dims().out_len()];
    let mut times = Vec::with_capacity(CALLS);
    for i in 0..WARMUP + CALLS {
        let t0 = Instant::now();
        model.predict_one(&one.xs, &one.us, &one.uf, &mut out)?;
        if i >= WARMUP {
            times.push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    Ok(InferenceFigures {
        joints,
        calls: CALLS,
        p50_us: at(0.5),
        p90_us: at(0.9),
        mean_us: mean,
    })
}
