//! Deterministic multi-threaded loss and gradient over a batch of windows for the networks built
//! outside the engine's window models (the GRU family, the NEXT baseline).
//!
//! As in [`crate::nn::window_model`]: the batch is cut into shards of
//! [`crate::nn::window_model::SHARD_WINDOWS`] consecutive windows whatever the thread count, each
//! shard writes its own gradient buffer, and the buffers are summed in shard order, so results
//! are bitwise identical for any thread count.

use std::ops::Range;

use crate::nn::window_model::{SHARD_WINDOWS, run_parallel};
use crate::nn::{Grads, ParamStore};

/// One shard's job.
struct Job<W> {
    windows: Range<usize>,
    work: W,
    grad: Vec<f32>,
    loss: f64,
}

/// Runs `shard(windows, work, grad) -> loss sum` over the shards of `n` windows on `threads`
/// threads and writes the summed gradient into `grads` (in shard order). Returns the summed loss.
pub(crate) fn loss_and_grad_sharded<W: Default + Send>(
    threads: usize,
    n: usize,
    grads: &mut Grads,
    shard: impl Fn(Range<usize>, &mut W, &mut [f32]) -> f64 + Sync,
) -> f64 {
    let len = grads.as_slice().len();
    let mut jobs: Vec<Job<W>> = (0..n.div_ceil(SHARD_WINDOWS))
        .map(|s| Job {
            windows: s * SHARD_WINDOWS..((s + 1) * SHARD_WINDOWS).min(n),
            work: W::default(),
            grad: vec![0.0; len],
            loss: 0.0,
        })
        .collect();
    run_parallel(threads, &mut jobs, |_, job| {
        job.loss = shard(job.windows.clone(), &mut job.work, &mut job.grad);
    });
    let total = grads.as_mut_slice();
    total.fill(0.0);
    let mut loss = 0.0;
    for job in &jobs {
        for (t, g) in total.iter_mut().zip(&job.grad) {
            *t += g;
        }
        loss += job.loss;
    }
    loss
}

/// [`loss_and_grad_sharded`] with the gradient optional: `None` computes the loss only (the
/// validation pass).
pub(crate) fn loss_sharded<W: Default + Send>(
    threads: usize,
    n: usize,
    grads: Option<&mut Grads>,
    shard: impl Fn(Range<usize>, &mut W, &mut [f32]) -> f64 + Sync,
) -> f64 {
    match grads {
        Some(grads) => loss_and_grad_sharded(threads, n, grads, shard),
        None => {
            let mut none = Grads::new(&ParamStore::new());
            loss_and_grad_sharded(threads, n, &mut none, shard)
        }
    }
}

/// The mean of `mean_loss(chunk)` over `windows` in chunks of 1024 windows, weighted by each
/// chunk's length (validation without holding every window's activations at once).
pub(crate) fn chunked_mean_loss(
    windows: &[(u32, u32)],
    mean_loss: impl Fn(&[(u32, u32)]) -> f64,
) -> f64 {
    let mut total = 0.0;
    for chunk in windows.chunks(1024) {
        total += mean_loss(chunk) * chunk.len() as f64;
    }
    total / windows.len().max(1) as f64
}

/// Runs `one(i, work) -> value` for every `i < n` on `threads` threads, in contiguous runs, and
/// returns the values in order. Each call is independent, so the values do not depend on the
/// thread count.
pub(crate) fn map_parallel<W: Default, T: Send>(
    threads: usize,
    n: usize,
    one: impl Fn(usize, &mut W) -> T + Sync,
) -> Vec<T> {
    let per = n.div_ceil(threads.max(1)).max(1);
    let mut chunks: Vec<(usize, Vec<T>)> = (0..n.div_ceil(per))
        .map(|c| (c * per, Vec::new()))
        .collect();
    run_parallel(threads, &mut chunks, |_, (first, out)| {
        let mut work = W::default();
        for i in *first..(*first + per).min(n) {
            out.push(one(i, &mut work));
        }
    });
    chunks.into_iter().flat_map(|(_, v)| v).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::ParamStore;

    #[test]
    fn the_sum_does_not_depend_on_the_thread_count() {
        let store = ParamStore::new();
        let mut grads = Grads::new(&store);
        let f = |r: Range<usize>, _: &mut (), _: &mut [f32]| r.map(|i| (i as f64).sqrt()).sum();
        let one = loss_and_grad_sharded(1, 100, &mut grads, f);
        let three = loss_and_grad_sharded(3, 100, &mut grads, f);
        assert_eq!(one.to_bits(), three.to_bits());
        let v: Vec<usize> = map_parallel::<(), _>(3, 10, |i, _| i * i);
        assert_eq!(v, (0..10).map(|i| i * i).collect::<Vec<_>>());
    }
}
