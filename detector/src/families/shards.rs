//! Deterministic multi-threaded loss and gradient over a batch of windows for the networks built
//! outside the engine's window models (the GRU family, the NEXT baseline).
//!
//! As in [`crate::nn::window_model`]: the batch is cut into shards of
//! [`crate::nn::window_model::SHARD_WINDOWS`] consecutive windows whatever the thread count, each
//! shard writes its own gradient buffer, and the buffers are summed in shard order, so results
//! are bitwise identical for any thread count.
//!
//! A [`ShardPool`] keeps the shards' buffers from one call to the next: allocating and faulting
//! in the activations afresh every step took a quarter of NEXT's training step (measured with
//! `perf`, batch 256). Every shard overwrites what it reads, so a reused buffer never changes a
//! result.

use std::ops::Range;
use std::sync::Mutex;

use crate::nn::window_model::{SHARD_WINDOWS, run_parallel};
use crate::nn::{Grads, ParamStore};

/// One shard's job.
struct Job<W> {
    windows: Range<usize>,
    work: W,
    grad: Vec<f32>,
    loss: f64,
}

/// The shards' buffers (a work area and a gradient) kept between calls.
#[derive(Debug)]
pub(crate) struct ShardPool<W> {
    free: Mutex<Vec<(W, Vec<f32>)>>,
}

impl<W> Default for ShardPool<W> {
    fn default() -> Self {
        Self {
            free: Mutex::new(Vec::new()),
        }
    }
}

impl<W> ShardPool<W> {
    fn take(&self) -> Vec<(W, Vec<f32>)> {
        // A panic in another call cannot leave a buffer half-valid for the next one: every
        // shard overwrites what it reads.
        std::mem::take(&mut *self.free.lock().unwrap_or_else(|e| e.into_inner()))
    }

    fn give(&self, mut buffers: Vec<(W, Vec<f32>)>) {
        let mut free = self.free.lock().unwrap_or_else(|e| e.into_inner());
        buffers.append(&mut free);
        *free = buffers;
    }
}

/// Runs `shard(windows, work, grad) -> loss sum` over the shards of `n` windows on `threads`
/// threads and writes the summed gradient into `grads` (in shard order), with the shards'
/// buffers from `pool`. Returns the summed loss.
pub(crate) fn loss_and_grad_sharded<W: Default + Send>(
    pool: &ShardPool<W>,
    threads: usize,
    n: usize,
    grads: &mut Grads,
    shard: impl Fn(Range<usize>, &mut W, &mut [f32]) -> f64 + Sync,
) -> f64 {
    let len = grads.as_slice().len();
    let mut free = pool.take();
    let mut jobs: Vec<Job<W>> = (0..n.div_ceil(SHARD_WINDOWS))
        .map(|s| {
            let (work, mut grad) = free.pop().unwrap_or_default();
            grad.clear();
            grad.resize(len, 0.0);
            Job {
                windows: s * SHARD_WINDOWS..((s + 1) * SHARD_WINDOWS).min(n),
                work,
                grad,
                loss: 0.0,
            }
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
    free.extend(jobs.into_iter().map(|j| (j.work, j.grad)));
    pool.give(free);
    loss
}

/// [`loss_and_grad_sharded`] with the gradient optional: `None` computes the loss only (the
/// validation pass).
pub(crate) fn loss_sharded<W: Default + Send>(
    pool: &ShardPool<W>,
    threads: usize,
    n: usize,
    grads: Option<&mut Grads>,
    shard: impl Fn(Range<usize>, &mut W, &mut [f32]) -> f64 + Sync,
) -> f64 {
    match grads {
        Some(grads) => loss_and_grad_sharded(pool, threads, n, grads, shard),
        None => {
            let mut none = Grads::new(&ParamStore::new());
            loss_and_grad_sharded(pool, threads, n, &mut none, shard)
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

    /// Buffers come back to the pool and are handed out again, with the gradient zeroed and
    /// resized whatever the previous call left in it.
    #[test]
    fn the_pool_reuses_buffers_and_zeroes_their_gradients() {
        let mut store = ParamStore::new();
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        store.add("w".to_owned(), &[3], crate::nn::Init::Zeros, &mut rng);
        let mut grads = Grads::new(&store);
        let pool = ShardPool::<Vec<u8>>::default();
        let f = |r: Range<usize>, w: &mut Vec<u8>, g: &mut [f32]| {
            assert!(g.iter().all(|v| *v == 0.0));
            w.push(1);
            g[0] += r.len() as f32;
            0.0
        };
        loss_and_grad_sharded(&pool, 2, 2 * SHARD_WINDOWS + 1, &mut grads, f);
        assert_eq!(grads.as_slice()[0], (2 * SHARD_WINDOWS + 1) as f32);
        loss_and_grad_sharded(&pool, 1, 2 * SHARD_WINDOWS + 1, &mut grads, f);
        let free = pool.take();
        assert_eq!(free.len(), 3);
        assert!(free.iter().all(|(w, g)| w.len() == 2 && g.len() == 3));
    }

    #[test]
    fn the_sum_does_not_depend_on_the_thread_count() {
        let store = ParamStore::new();
        let mut grads = Grads::new(&store);
        let f = |r: Range<usize>, _: &mut (), _: &mut [f32]| r.map(|i| (i as f64).sqrt()).sum();
        let pool = ShardPool::default();
        let one = loss_and_grad_sharded(&pool, 1, 100, &mut grads, f);
        let three = loss_and_grad_sharded(&pool, 3, 100, &mut grads, f);
        assert_eq!(one.to_bits(), three.to_bits());
        let v: Vec<usize> = map_parallel::<(), _>(3, 10, |i, _| i * i);
        assert_eq!(v, (0..10).map(|i| i * i).collect::<Vec<_>>());
    }
}
