//! What the recurrent layers ([`super::Gru`], [`super::Lstm`]) share: the sequence layouts and
//! the gradient of a layer stack's outputs.
//!
//! The layers take and give sequences batch first — `nb` sequences of `steps` tokens, token
//! `(b, t)` in row `b·steps + t` — but work time major inside: token `(b, t)` in row `t·nb + b`,
//! so that a time step's rows are one contiguous block. Each step's recurrent product then reads
//! and accumulates into whole blocks, and the weight gradients of all steps are one matrix product
//! each over the stacked blocks.

use super::cells::row_times_matrix;
use super::matmul::{MatRef, matmul};

/// Windows up to which a step's recurrent product goes row by row through
/// [`row_times_matrix`] rather than `gemm`, whose packing of the weights at every call dominated
/// there: NEXT's one-window forward took 1.1 ms through `gemm` (`copre bench detector --method
/// next`).
const ROW_BY_ROW: usize = 4;

/// `out += a·b` for a step's recurrent product: `a` is `m × k`, `b` is `k × n` (both
/// contiguous, row major), `out` is `m × n`.
pub(crate) fn step_product(
    out: &mut [f32],
    a: &[f32],
    b: &[f32],
    (m, k, n): (usize, usize, usize),
) {
    if m <= ROW_BY_ROW {
        for (o, a) in out[..m * n].chunks_exact_mut(n).zip(a.chunks_exact(k)) {
            row_times_matrix(o, a, b, n);
        }
    } else {
        matmul(
            &mut out[..m * n],
            MatRef::new(&a[..m * k], m, k),
            MatRef::new(&b[..k * n], k, n),
            true,
        );
    }
}

/// `out ← x` re-laid from batch first to time major (`nb·steps` rows of `width`).
pub(crate) fn to_time_major(
    x: &[f32],
    (nb, steps): (usize, usize),
    width: usize,
    out: &mut Vec<f32>,
) {
    out.resize(nb * steps * width, 0.0);
    for b in 0..nb {
        for t in 0..steps {
            out[(t * nb + b) * width..][..width]
                .copy_from_slice(&x[(b * steps + t) * width..][..width]);
        }
    }
}

/// `out ← x` re-laid from time major to batch first (`nb·steps` rows of `width`).
pub(crate) fn to_batch_first(
    x: &[f32],
    (nb, steps): (usize, usize),
    width: usize,
    out: &mut [f32],
) {
    for b in 0..nb {
        for t in 0..steps {
            out[(b * steps + t) * width..][..width]
                .copy_from_slice(&x[(t * nb + b) * width..][..width]);
        }
    }
}

/// The gradient of a recurrent stack's outputs: those of steps `from_step..steps`, time major
/// (`(steps − from_step)·nb` rows of `hidden`, the block of step `from_step` first); the outputs of
/// earlier steps get none. `from_step = 0` is every output; `steps − 1` the last state only.
#[derive(Clone, Copy, Debug)]
pub struct OutputGrad<'a> {
    /// The first step with a gradient.
    pub from_step: usize,
    /// The gradients, time major.
    pub d: &'a [f32],
}

impl OutputGrad<'_> {
    /// Writes the gradient of every output, time major, into `out` (`nb·steps` rows of `hd`).
    pub(crate) fn expand(&self, (nb, steps): (usize, usize), hd: usize, out: &mut Vec<f32>) {
        let from = self.from_step.min(steps);
        out.clear();
        out.resize(nb * steps * hd, 0.0);
        let tail = &mut out[from * nb * hd..];
        tail.copy_from_slice(&self.d[..tail.len()]);
    }
}

/// `dW_hh += Σ_t ∂a_tᵀ·h_{t−1}`: the gate gradients of steps 1.. (`d_gates`, time major, `nb`
/// rows a step, `width` gates a row) against the layer's outputs of steps ..steps − 1 (`h`,
/// `hd` wide), for `rows = nb·steps` rows. Nothing when there is one step.
pub(crate) fn add_recurrent_weight_grad(
    dw: &mut [f32],
    d_gates: &[f32],
    h: &[f32],
    (rows, nb, width, hd): (usize, usize, usize, usize),
) {
    if rows > nb {
        let late = MatRef::new(&d_gates[nb * width..rows * width], rows - nb, width);
        matmul(
            dw,
            late.t(),
            MatRef::new(&h[..(rows - nb) * hd], rows - nb, hd),
            true,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both paths of the step product (row by row up to ROW_BY_ROW rows, gemm beyond) add the
    /// product to what `out` holds.
    #[test]
    fn step_products_accumulate_on_both_paths() {
        let (k, n) = (5, 19);
        for m in [1, ROW_BY_ROW + 1] {
            let a: Vec<f32> = (0..m * k).map(|i| (0.3 * i as f32).sin()).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (0.7 * i as f32).cos()).collect();
            let mut out = vec![1.0; m * n];
            step_product(&mut out, &a, &b, (m, k, n));
            for i in 0..m {
                for j in 0..n {
                    let want: f32 = 1.0 + (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum::<f32>();
                    assert!((out[i * n + j] - want).abs() < 1e-5, "{m} {i} {j}");
                }
            }
        }
    }

    #[test]
    fn layouts_round_trip_and_put_a_step_in_one_block() {
        // nb = 2 sequences of 3 steps, width 2: batch-first rows (b, t) = [10b + t, −(10b + t)].
        let x: Vec<f32> = (0..2)
            .flat_map(|b| (0..3).flat_map(move |t| [(10 * b + t) as f32, -((10 * b + t) as f32)]))
            .collect();
        let mut tm = Vec::new();
        to_time_major(&x, (2, 3), 2, &mut tm);
        // Step 1 is rows 2 and 3: tokens (0, 1) and (1, 1).
        assert_eq!(&tm[4..8], &[1.0, -1.0, 11.0, -11.0]);
        let mut back = vec![0.0; x.len()];
        to_batch_first(&tm, (2, 3), 2, &mut back);
        assert_eq!(back, x);
        let mut full = Vec::new();
        OutputGrad {
            from_step: 2,
            d: &[1.0, 2.0, 3.0, 4.0],
        }
        .expand((2, 3), 2, &mut full);
        assert_eq!(
            full,
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0]
        );
    }
}
