//! What every window predictor offers, and the deterministic multi-threaded driver behind it.
//!
//! A batch is cut into shards of [`SHARD_WINDOWS`] consecutive windows, whatever the thread count.
//! Each shard runs its forward and backward pass into its own gradient buffer; the buffers are then
//! summed element by element in shard order. Threads only decide which core computes which shard,
//! so results are bitwise identical for any thread count, and no float sum depends on timing.

use std::ops::Range;
use std::sync::Mutex;

use super::batch::{BatchView, WindowBatch, WindowDims, check_len};
use super::loss::{weighted_se, weighted_se_and_grad};
use super::params::{Grads, ParamStore, Weights};
use crate::Result;

/// Windows per shard. Fixed, so that the order of every sum is independent of the thread count;
/// 32 windows (640 encoder tokens) keeps the matrix products large enough for full speed.
pub const SHARD_WINDOWS: usize = 32;

/// The default thread count: the machine's available parallelism (1 if unknown).
pub fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A network that maps windows of states and commands to predicted states.
pub trait WindowModel: Send + Sync {
    /// The window sizes the model was built for.
    fn dims(&self) -> WindowDims;

    /// The parameters.
    fn params(&self) -> &ParamStore;

    /// The parameters, for the optimiser.
    fn params_mut(&mut self) -> &mut ParamStore;

    /// Whether batches must carry per-query states ([`WindowBatch::xq`], state exclusion off);
    /// most models take none.
    fn takes_query_states(&self) -> bool {
        false
    }

    /// The number of threads batch calls use.
    fn threads(&self) -> usize;

    /// Sets the number of threads batch calls use (at least 1). Results do not depend on it.
    fn set_threads(&mut self, threads: usize);

    /// Predicted states for every window, `(B, H, SX)` flat.
    fn forward(&self, batch: &WindowBatch) -> Result<Vec<f32>>;

    /// The weighted mean-squared error of the predictions against `targets` (`(B, H, SX)`), with
    /// one weight per state feature (see [`super::loss`]); its gradient is written into `grads`.
    fn loss_and_grad(
        &self,
        batch: &WindowBatch,
        targets: &[f32],
        weights: &[f32],
        grads: &mut Grads,
    ) -> Result<f32>;

    /// The same loss without gradients (validation).
    fn loss(&self, batch: &WindowBatch, targets: &[f32], weights: &[f32]) -> Result<f32> {
        let dims = self.dims();
        check_len("targets", targets.len(), batch.b * dims.out_len())?;
        check_len("loss weights", weights.len(), dims.state_dim)?;
        let pred = self.forward(batch)?;
        let rows = batch.b * dims.horizon_steps;
        Ok((weighted_se(&pred, targets, weights) / rows.max(1) as f64) as f32)
    }
}

/// The per-shard side of a model: what the driver calls.
pub(crate) trait ShardModel: Sync {
    /// Buffers one shard needs (activations kept for the backward pass, scratch).
    type Work: Default + Send;

    fn dims(&self) -> WindowDims;

    fn params(&self) -> &ParamStore;

    /// Whether batches carry per-query states ([`WindowBatch::xq`]); most models take none.
    fn takes_query_states(&self) -> bool {
        false
    }

    /// Runs the forward pass of `view`'s windows with weights `p` (the model's parameters,
    /// possibly with their transposed copy); the prediction is left in `work`.
    fn forward_shard(&self, p: Weights<'_>, view: BatchView<'_>, work: &mut Self::Work);

    /// The prediction of the last [`Self::forward_shard`], `(nb, H, SX)`.
    fn prediction<'w>(&self, work: &'w Self::Work) -> &'w [f32];

    /// Backward from `d_pred` (the loss gradient of the prediction): accumulates parameter
    /// gradients into `g` and, when asked, writes the input gradients into `inputs` (whose `xq`
    /// is sized when the model takes query states).
    fn backward_shard(
        &self,
        view: BatchView<'_>,
        work: &mut Self::Work,
        d_pred: &[f32],
        g: &mut [f32],
        inputs: Option<&mut WindowBatch>,
    );
}

/// Reusable per-shard buffers, shared behind a lock so `&self` calls can reuse them. A concurrent
/// second caller finds the pool empty and allocates its own.
#[derive(Debug, Default)]
pub(crate) struct WorkPool<W>(Mutex<Vec<W>>);

impl<W: Default> WorkPool<W> {
    fn take(&self, count: usize) -> Vec<W> {
        let mut pool = std::mem::take(&mut *self.0.lock().unwrap_or_else(|e| e.into_inner()));
        pool.resize_with(count.max(pool.len()), W::default);
        pool
    }

    fn give(&self, work: Vec<W>) {
        *self.0.lock().unwrap_or_else(|e| e.into_inner()) = work;
    }
}

/// The single-window inference path's state: the weights with transposed matrices (rebuilt when
/// the parameters change) and one window's buffers.
#[derive(Debug, Default)]
pub(crate) struct SingleWindow<W> {
    generation: Option<u64>,
    transposed: Vec<f32>,
    work: W,
}

/// The single-window path behind a lock, so that `&self` calls can reuse its buffers.
#[derive(Debug, Default)]
pub(crate) struct SinglePath<W>(Mutex<SingleWindow<W>>);

impl<W: Default + Send> SinglePath<W> {
    fn lock_fresh(&self, params: &ParamStore) -> std::sync::MutexGuard<'_, SingleWindow<W>> {
        let mut guard = self.0.lock().unwrap_or_else(|e| e.into_inner());
        if guard.generation != Some(params.generation()) {
            guard.transposed = params.transposed_matrices();
            guard.generation = Some(params.generation());
        }
        guard
    }

    /// Predicts one window (`xs`, `us`, `xq`, `uf`) into `out` on the calling thread; `xq` is
    /// empty unless the model takes query states.
    pub(crate) fn predict_one<M: ShardModel<Work = W>>(
        &self,
        model: &M,
        (xs, us, xq, uf): (&[f32], &[f32], &[f32], &[f32]),
        out: &mut [f32],
    ) -> Result<()> {
        let dims = model.dims();
        check_len("xs", xs.len(), dims.xs_len())?;
        check_len("us", us.len(), dims.us_len())?;
        check_len("uf", uf.len(), dims.uf_len())?;
        let xq_len = if model.takes_query_states() {
            dims.xq_len()
        } else {
            0
        };
        check_len("xq", xq.len(), xq_len)?;
        check_len("prediction", out.len(), dims.out_len())?;
        let params = model.params();
        let mut guard = self.lock_fresh(params);
        let SingleWindow {
            transposed, work, ..
        } = &mut *guard;
        let p = Weights::with_transposed(params.as_slice(), transposed);
        model.forward_shard(
            p,
            BatchView {
                nb: 1,
                xs,
                us,
                uf,
                xq,
            },
            work,
        );
        out.copy_from_slice(model.prediction(work));
        Ok(())
    }

    /// Every window of `batch` through the single-window path, on `threads` threads: bitwise
    /// equal to calling `predict_one` on each window.
    pub(crate) fn predict_windows<M: ShardModel<Work = W>>(
        &self,
        model: &M,
        threads: usize,
        batch: &WindowBatch,
    ) -> Result<Vec<f32>> {
        let dims = model.dims();
        batch.check(dims, model.takes_query_states())?;
        let params = model.params();
        let guard = self.lock_fresh(params);
        let p = Weights::with_transposed(params.as_slice(), &guard.transposed);
        let out_len = dims.out_len();
        let mut out = vec![0.0; batch.b * out_len];
        let per = batch.b.div_ceil(threads.max(1)).max(1);
        let mut jobs: Vec<(usize, &mut [f32])> = out
            .chunks_mut(per * out_len)
            .enumerate()
            .map(|(c, o)| (c * per, o))
            .collect();
        run_parallel(threads, &mut jobs, |_, (first, o)| {
            let mut work = W::default();
            for (k, dst) in o.chunks_exact_mut(out_len).enumerate() {
                let view = batch.view(*first + k..*first + k + 1, dims);
                model.forward_shard(p, view, &mut work);
                dst.copy_from_slice(model.prediction(&work));
            }
        });
        Ok(out)
    }
}

/// The shards of a `b`-window batch.
pub(crate) fn shard_ranges(b: usize) -> Vec<Range<usize>> {
    (0..b.div_ceil(SHARD_WINDOWS))
        .map(|s| s * SHARD_WINDOWS..((s + 1) * SHARD_WINDOWS).min(b))
        .collect()
}

/// Calls `f(i, &mut items[i])` for every item, spread over `threads` threads in contiguous runs.
pub(crate) fn run_parallel<T: Send>(
    threads: usize,
    items: &mut [T],
    f: impl Fn(usize, &mut T) + Sync,
) {
    let threads = threads.clamp(1, items.len().max(1));
    if threads == 1 {
        for (i, item) in items.iter_mut().enumerate() {
            f(i, item);
        }
        return;
    }
    let per = items.len().div_ceil(threads);
    let f = &f;
    std::thread::scope(|scope| {
        let mut chunks = items.chunks_mut(per).enumerate();
        let first = chunks.next();
        for (c, chunk) in chunks {
            scope.spawn(move || {
                for (k, item) in chunk.iter_mut().enumerate() {
                    f(c * per + k, item);
                }
            });
        }
        if let Some((_, chunk)) = first {
            for (k, item) in chunk.iter_mut().enumerate() {
                f(k, item);
            }
        }
    });
}

/// `out[i] = Σ_s shards[s][i]`, summed in shard order, the index range split over threads.
fn reduce_shards(threads: usize, out: &mut [f32], shards: &[Vec<f32>]) {
    const CHUNK: usize = 16 * 1024;
    let mut pieces: Vec<(usize, &mut [f32])> = out
        .chunks_mut(CHUNK)
        .enumerate()
        .map(|(i, c)| (i * CHUNK, c))
        .collect();
    run_parallel(threads, &mut pieces, |_, (start, piece)| {
        let range = *start..*start + piece.len();
        piece.copy_from_slice(&shards[0][range.clone()]);
        for s in &shards[1..] {
            for (o, &v) in piece.iter_mut().zip(&s[range.clone()]) {
                *o += v;
            }
        }
    });
}

/// The forward pass over a whole batch.
pub(crate) fn forward_batch<M: ShardModel>(
    model: &M,
    pool: &WorkPool<M::Work>,
    threads: usize,
    batch: &WindowBatch,
) -> Result<Vec<f32>> {
    let dims = model.dims();
    batch.check(dims, model.takes_query_states())?;
    let ranges = shard_ranges(batch.b);
    let mut work = pool.take(ranges.len());
    let mut jobs: Vec<(&mut M::Work, Range<usize>)> = work.iter_mut().zip(ranges).collect();
    run_parallel(threads, &mut jobs, |_, (w, range)| {
        let p = Weights::new(model.params().as_slice());
        model.forward_shard(p, batch.view(range.clone(), dims), w);
    });
    let mut out = Vec::with_capacity(batch.b * dims.out_len());
    for (w, _) in &jobs {
        out.extend_from_slice(model.prediction(w));
    }
    drop(jobs);
    pool.give(work);
    Ok(out)
}

/// One shard's part of a training step.
struct Job<'a, W> {
    work: &'a mut W,
    grad: &'a mut Vec<f32>,
    windows: Range<usize>,
    d_pred: Vec<f32>,
    se: f64,
    inputs: Option<WindowBatch>,
}

/// Loss and parameter gradients over a whole batch (and the inputs' gradients when asked).
#[allow(clippy::too_many_arguments)]
pub(crate) fn loss_and_grad_batch<M: ShardModel>(
    model: &M,
    pool: &WorkPool<M::Work>,
    threads: usize,
    batch: &WindowBatch,
    targets: &[f32],
    weights: &[f32],
    grads: &mut Grads,
    want_inputs: bool,
) -> Result<(f32, Option<WindowBatch>)> {
    let dims = model.dims();
    batch.check(dims, model.takes_query_states())?;
    check_len("targets", targets.len(), batch.b * dims.out_len())?;
    check_len("loss weights", weights.len(), dims.state_dim)?;
    grads.check_layout(model.params())?;
    let ranges = shard_ranges(batch.b);
    let rows_total = batch.b * dims.horizon_steps;
    let mut work = pool.take(ranges.len());
    let (total, shard_grads) = grads.prepare_shards(ranges.len());
    let mut jobs: Vec<Job<'_, M::Work>> = work
        .iter_mut()
        .zip(shard_grads.iter_mut())
        .zip(ranges)
        .map(|((work, grad), windows)| Job {
            work,
            grad,
            windows,
            d_pred: Vec::new(),
            se: 0.0,
            inputs: None,
        })
        .collect();
    run_parallel(threads, &mut jobs, |_, job| {
        let view = batch.view(job.windows.clone(), dims);
        model.forward_shard(Weights::new(model.params().as_slice()), view, job.work);
        let out = dims.out_len();
        let target = &targets[job.windows.start * out..job.windows.end * out];
        let pred = model.prediction(job.work);
        job.d_pred.resize(pred.len(), 0.0);
        job.se = weighted_se_and_grad(pred, target, weights, rows_total, &mut job.d_pred);
        let mut inputs = want_inputs.then(|| {
            let mut z = WindowBatch::zeros(view.nb, dims);
            if model.takes_query_states() {
                z.xq = vec![0.0; view.nb * dims.xq_len()];
            }
            z
        });
        model.backward_shard(view, job.work, &job.d_pred, job.grad, inputs.as_mut());
        job.inputs = inputs;
    });
    let se: f64 = jobs.iter().map(|j| j.se).sum();
    let inputs = want_inputs.then(|| {
        let mut all = WindowBatch {
            b: batch.b,
            ..WindowBatch::default()
        };
        for j in &jobs {
            if let Some(part) = &j.inputs {
                all.xs.extend_from_slice(&part.xs);
                all.us.extend_from_slice(&part.us);
                all.uf.extend_from_slice(&part.uf);
                all.xq.extend_from_slice(&part.xq);
            }
        }
        all
    });
    drop(jobs);
    if shard_grads.is_empty() {
        total.fill(0.0);
    } else {
        reduce_shards(threads, total, shard_grads);
    }
    pool.give(work);
    Ok(((se / rows_total.max(1) as f64) as f32, inputs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_batch_in_order() {
        assert_eq!(shard_ranges(0), Vec::<Range<usize>>::new());
        assert_eq!(shard_ranges(70), vec![0..32, 32..64, 64..70]);
    }

    #[test]
    fn every_item_is_visited_once_with_its_index() {
        for threads in [1, 2, 3, 8] {
            let mut items = vec![0usize; 7];
            run_parallel(threads, &mut items, |i, v| *v += i + 1);
            assert_eq!(items, [1, 2, 3, 4, 5, 6, 7]);
        }
    }

    #[test]
    fn reduction_sums_in_shard_order_for_any_thread_count() {
        let shards: Vec<Vec<f32>> = (0..3)
            .map(|s| {
                (0..40_000)
                    .map(|i| ((i * (s + 1)) as f32 * 0.1).sin())
                    .collect()
            })
            .collect();
        let mut one = vec![0.0; 40_000];
        let mut two = vec![0.0; 40_000];
        reduce_shards(1, &mut one, &shards);
        reduce_shards(2, &mut two, &shards);
        assert_eq!(one, two);
        assert_eq!(one[7], (shards[0][7] + shards[1][7]) + shards[2][7]);
    }
}
