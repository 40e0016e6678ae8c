//! Speed figures of each learned method's engine, measured as the PyTorch references in
//! `shared/bench/` measure theirs (`torch_reference.py` for CoPRE's transformer, `torch_next.py`
//! for NEXT's LSTM): training windows/s at batch 256 with AdamW (lr 5e-4, weight decay 1e-4) on
//! random data, and one-window forward latency.
//!
//! Training runs the method's own training objective (window assembly, forward, loss, backward,
//! the deterministic shard reduction) and the optimiser step: 3 warm-up steps, then the mean of 20
//! timed steps. Inference: the network's forward pass on one window, 50 warm-up calls, then 2000
//! timed calls.
//!
//! Shapes: CoPRE the paper's predictor; NEXT the default settings (a 2-layer, 128-unit LSTM over
//! 50 samples of `[q, q̇, q_cmd − q]`, head 128→256→d), the history of `torch_next.py` (the ARX
//! default) whatever the joint count; GRU the family's defaults (one 128-unit layer over L + H =
//! 20 + 3 tokens of `[x, u]`, a linear head on the last H).

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::Result;
use crate::baselines::next::{
    NextArchitecture, NextObjective, NextPredictor, NextRun, NextSettings,
};
use crate::data::Normalizer;
use crate::families::fit::{NormRun, Objective};
use crate::families::gru::{GruArchitecture, GruObjective, GruPredictor, GruWork};
use crate::families::mlp::family_spec;
use crate::families::shards::ShardPool;
use crate::method::{MethodConfig, RobotKind};
use crate::nn::bench::{BenchFigures, InferenceFigures, run_inference_bench, run_train_bench};
use crate::nn::{AdamW, Grads, WindowBatch, group_mean_weights};

/// Windows per training step.
const BATCH: usize = 256;

/// The methods with a trained network to time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchMethod {
    /// CoPRE's transformer.
    Copre,
    /// The NEXT baseline's LSTM.
    Next,
    /// The GRU family.
    Gru,
}

impl BenchMethod {
    /// A one-line description of the timed network for `joints` joints.
    pub fn describe(self, joints: usize) -> String {
        match self {
            Self::Copre => format!("copre: the paper's transformer, {joints} joints"),
            Self::Next => {
                let s = NextSettings::default();
                let (l, _) = s.resolve(RobotKind::Arx);
                format!(
                    "next: LSTM {}×{} over {l} samples of {} inputs, head {}→{}→{joints}",
                    s.layers,
                    s.hidden,
                    3 * joints,
                    s.hidden,
                    s.head
                )
            }
            Self::Gru => {
                let cfg = MethodConfig::default();
                let spec = family_spec(&cfg);
                format!(
                    "gru: GRU {}×{} over {} + {} tokens of {} inputs, head {}→{}",
                    cfg.gru.layers,
                    cfg.gru.hidden,
                    spec.history,
                    spec.horizon,
                    5 * joints,
                    cfg.gru.hidden,
                    3 * joints
                )
            }
        }
    }
}

/// Training throughput of `method` for an arm of `joints` joints on `threads` threads (batch
/// 256).
///
/// # Errors
/// [`crate::Error::InvalidConfig`] for zero joints.
pub fn train_bench(method: BenchMethod, threads: usize, joints: usize) -> Result<BenchFigures> {
    match method {
        BenchMethod::Copre => run_train_bench(threads, joints),
        BenchMethod::Next => next_train_bench(threads, joints),
        BenchMethod::Gru => gru_train_bench(threads, joints),
    }
}

/// Single-window forward latency of `method` for `joints` joints, on one thread.
///
/// # Errors
/// [`crate::Error::InvalidConfig`] for zero joints.
pub fn inference_bench(method: BenchMethod, joints: usize) -> Result<InferenceFigures> {
    match method {
        BenchMethod::Copre => run_inference_bench(joints),
        BenchMethod::Next => {
            let net = next_net(joints)?;
            let mut rng = ChaCha8Rng::seed_from_u64(8);
            let x = random(&mut rng, net.architecture().history * 3 * joints);
            let mut work = Default::default();
            Ok(time_calls(joints, || {
                std::hint::black_box(net.forward_one(&x, &mut work));
            }))
        }
        BenchMethod::Gru => {
            let net = gru_net(joints)?;
            let a = net.architecture().clone();
            let mut rng = ChaCha8Rng::seed_from_u64(8);
            let batch = WindowBatch {
                b: 1,
                xs: random(&mut rng, a.history_steps * a.state_dim),
                us: random(&mut rng, a.history_steps * a.command_dim),
                uf: random(&mut rng, a.horizon_steps * a.command_dim),
                xq: Vec::new(),
            };
            let mut work = GruWork::default();
            Ok(time_calls(joints, || {
                std::hint::black_box(net.forward_one(&batch, 0, &mut work));
            }))
        }
    }
}

/// Uniform values with unit variance.
fn random(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..n)
        .map(|_| 3.0f32.sqrt() * (2.0 * crate::nn::unit_uniform(rng) - 1.0))
        .collect()
}

/// Times `BATCH`-window training steps of `obj` on the windows `windows`.
fn time_steps(
    obj: &mut dyn Objective,
    windows: &[(u32, u32)],
    threads: usize,
    joints: usize,
) -> Result<BenchFigures> {
    const WARMUP: usize = 3;
    const STEPS: usize = 20;
    let mut grads = Grads::new(obj.params());
    let mut opt = AdamW::new(5e-4, 1e-4);
    let mut times = Vec::with_capacity(STEPS);
    for i in 0..WARMUP + STEPS {
        let t0 = Instant::now();
        obj.loss_and_grad(windows, &mut grads)?;
        opt.step(obj.params_mut(), &grads)?;
        if i >= WARMUP {
            times.push(t0.elapsed().as_secs_f64());
        }
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let best = times.iter().copied().fold(f64::INFINITY, f64::min);
    Ok(BenchFigures {
        threads,
        joints,
        batch: windows.len(),
        params: obj.params().len(),
        ms_per_step: mean * 1e3,
        best_ms_per_step: best * 1e3,
        windows_per_s: windows.len() as f64 / mean,
    })
}

/// Percentiles of 2000 timed calls of `call` after 50 warm-up calls.
fn time_calls(joints: usize, mut call: impl FnMut()) -> InferenceFigures {
    const WARMUP: usize = 50;
    const CALLS: usize = 2000;
    let mut times = Vec::with_capacity(CALLS);
    for i in 0..WARMUP + CALLS {
        let t0 = Instant::now();
        call();
        if i >= WARMUP {
            times.push(t0.elapsed().as_secs_f64() * 1e6);
        }
    }
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((times.len() - 1) as f64 * q).round() as usize];
    InferenceFigures {
        joints,
        calls: CALLS,
        p50_us: at(0.5),
        p90_us: at(0.9),
        mean_us: mean,
    }
}

fn next_net(joints: usize) -> Result<NextPredictor> {
    let s = NextSettings::default();
    let (history, loss) = s.resolve(RobotKind::Arx);
    NextPredictor::new(
        NextArchitecture {
            joints,
            history,
            hidden: s.hidden,
            layers: s.layers,
            head: s.head,
            loss,
            input_mean: vec![0.0; 3 * joints],
            input_std: vec![1.0; 3 * joints],
            tau_mean: vec![0.0; joints],
            tau_std: vec![1.0; joints],
        },
        7,
    )
}

/// One run of `batch` disjoint random windows of `history` samples with widths `widths`
/// (values per sample of each of the run's matrices), like the references' independent random
/// windows, and the windows `(run, end)`.
fn disjoint_windows(
    batch: usize,
    history: usize,
    widths: [usize; 2],
) -> ([Vec<f32>; 2], Vec<(u32, u32)>) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let data = widths.map(|w| random(&mut rng, batch * history * w));
    let windows = (0..batch)
        .map(|k| (0, ((k + 1) * history - 1) as u32))
        .collect();
    (data, windows)
}

fn next_runs(joints: usize, batch: usize, history: usize) -> (Vec<NextRun>, Vec<(u32, u32)>) {
    let ([x, tau], windows) = disjoint_windows(batch, history, [3 * joints, joints]);
    (vec![NextRun { x, tau }], windows)
}

fn next_train_bench(threads: usize, joints: usize) -> Result<BenchFigures> {
    let mut net = next_net(joints)?;
    net.set_threads(threads);
    let (runs, windows) = next_runs(joints, BATCH, net.architecture().history);
    let mut obj = NextObjective {
        net,
        train: &runs,
        val: &runs,
        pool: ShardPool::default(),
    };
    time_steps(&mut obj, &windows, threads, joints)
}

fn gru_net(joints: usize) -> Result<GruPredictor> {
    let cfg = MethodConfig::default();
    let spec = family_spec(&cfg);
    let (sx, su) = (3 * joints, 2 * joints);
    let arch = GruArchitecture {
        hidden: cfg.gru.hidden,
        layers: cfg.gru.layers,
        history_steps: spec.history,
        horizon_steps: spec.horizon,
        state_dim: sx,
        command_dim: su,
    };
    let norm = Normalizer {
        x_mean: vec![0.0; sx],
        x_std: vec![1.0; sx],
        u_mean: vec![0.0; su],
        u_std: vec![1.0; su],
    };
    GruPredictor::new(arch, norm, 7)
}

fn gru_runs(joints: usize, batch: usize, span: usize) -> (Vec<NormRun>, Vec<(u32, u32)>) {
    let ([x, u], windows) = disjoint_windows(batch, span, [3 * joints, 2 * joints]);
    (vec![NormRun { x, u }], windows)
}

fn gru_objective<'a>(net: GruPredictor, runs: &'a [NormRun]) -> GruObjective<'a> {
    let spec = net.architecture().window_spec();
    let d = net.architecture().state_dim / 3;
    GruObjective {
        net,
        train: runs,
        val: runs,
        spec,
        weights: group_mean_weights(&[(d, 0.1), (d, 0.1), (d, 1.0)]),
        pool: ShardPool::default(),
    }
}

fn gru_train_bench(threads: usize, joints: usize) -> Result<BenchFigures> {
    let mut net = gru_net(joints)?;
    net.set_threads(threads);
    let span = net.architecture().window_spec().span();
    let (runs, windows) = gru_runs(joints, BATCH, span);
    time_steps(&mut gru_objective(net, &runs), &windows, threads, joints)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The loss and gradient of `obj` on `windows`.
    fn step(obj: &dyn Objective, windows: &[(u32, u32)]) -> (f64, Vec<f32>) {
        let mut g = Grads::new(obj.params());
        let loss = obj.loss_and_grad(windows, &mut g).unwrap();
        (loss, g.as_slice().to_vec())
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The bench's NEXT objective is the training one: its gradient is bitwise identical on 1, 2
    /// and 3 threads (over a batch of several shards with a ragged last one), and some steps on
    /// the same windows lower the loss.
    #[test]
    fn next_training_is_thread_count_independent_and_learns() {
        let (runs, windows) = next_runs(2, 70, 6);
        let arch = NextArchitecture {
            history: 6,
            ..next_net(2).unwrap().architecture().clone()
        };
        let mut obj = NextObjective {
            net: NextPredictor::new(arch, 3).unwrap(),
            train: &runs,
            val: &runs,
            pool: ShardPool::default(),
        };
        let (loss, g1) = step(&obj, &windows);
        for threads in [2, 3] {
            obj.net.set_threads(threads);
            let (l, g) = step(&obj, &windows);
            assert_eq!(l.to_bits(), loss.to_bits());
            assert_eq!(bits(&g), bits(&g1), "{threads} threads");
        }
        let f = time_steps(&mut obj, &windows, 2, 2).unwrap();
        assert_eq!(f.batch, 70);
        assert!(step(&obj, &windows).0 < loss);
    }

    /// The same for the GRU family's objective.
    #[test]
    fn gru_training_is_thread_count_independent_and_learns() {
        let net = gru_net(2).unwrap();
        let span = net.architecture().window_spec().span();
        let (runs, windows) = gru_runs(2, 70, span);
        let mut obj = gru_objective(net, &runs);
        obj.net.set_threads(1);
        let (loss, g1) = step(&obj, &windows);
        for threads in [2, 3] {
            obj.net.set_threads(threads);
            let (l, g) = step(&obj, &windows);
            assert_eq!(l.to_bits(), loss.to_bits());
            assert_eq!(bits(&g), bits(&g1), "{threads} threads");
        }
        time_steps(&mut obj, &windows, 2, 2).unwrap();
        assert!(step(&obj, &windows).0 < loss);
    }

    /// The timed one-window forward gives the training path's prediction of that window.
    #[test]
    fn the_timed_one_window_forward_is_the_batch_forward() {
        let net = next_net(2).unwrap();
        let l = net.architecture().history;
        let (runs, _) = next_runs(2, 3, l);
        let mut w = Default::default();
        let batch = net.forward_batch(&runs[0].x, 3, &mut w).to_vec();
        for b in 0..3 {
            let x = &runs[0].x[b * l * 6..(b + 1) * l * 6];
            let one = net.forward_one(x, &mut w);
            for (a, c) in one.iter().zip(&batch[b * 2..(b + 1) * 2]) {
                assert!((a - c).abs() < 1e-5, "{a} {c}");
            }
        }
        assert!(BenchMethod::Next.describe(7).contains("21 inputs"));
        assert!(BenchMethod::Gru.describe(7).contains("35 inputs"));
    }
}
