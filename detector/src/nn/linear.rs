//! The affine layer `y = x·Wᵀ + b` (PyTorch's `nn.Linear`), forward and backward.
//!
//! Rows of `x` are samples (tokens); `W` is stored `[out, in]` as in PyTorch. The free functions
//! work on raw weight slices so that layers holding a packed weight (the attention in-projection)
//! can apply parts of it.

use rand_chacha::ChaCha8Rng;

use super::init::Init;
use super::kernels::{Fused, MulAdd, SmallMat, add_column_sums, add_row_to_rows, has_avx2_fma};
use super::matmul::{MatRef, matmul};
use super::params::{ParamId, ParamStore, Weights};

/// Products with at most this many rows use the register-blocked small kernel on transposed
/// weights when those are given (the single-window inference path); `gemm`'s packing dominates
/// there. Measured: one paper-sized window went from 283 µs to 130 µs (p50).
const SMALL_ROWS: usize = 24;

/// A weight matrix `W` (`d_out × d_in`, row-major) and, optionally, its transpose `Wᵀ` given as
/// (slice, row stride) so that column blocks of a packed transpose can be used.
#[derive(Clone, Copy)]
pub(crate) struct WeightRef<'a> {
    pub w: &'a [f32],
    pub wt: Option<(&'a [f32], usize)>,
}

/// `y ← x·Wᵀ + b` for `n` rows: `x` is `n × d_in`, `W` is `d_out × d_in`, `y` is `n × d_out`.
pub(crate) fn affine_forward(
    w: WeightRef<'_>,
    b: Option<&[f32]>,
    d_in: usize,
    d_out: usize,
    x: &[f32],
    n: usize,
    y: &mut [f32],
) {
    let y = &mut y[..n * d_out];
    if let Some((wt, wt_rs)) = w.wt.filter(|_| n <= SMALL_ROWS && has_avx2_fma()) {
        Fused::small_matmul(
            y,
            d_out,
            SmallMat::rows(x, d_in),
            wt,
            wt_rs,
            (n, d_in, d_out),
        );
        if let Some(b) = b {
            add_row_to_rows(y, b);
        }
        return;
    }
    let accumulate = match b {
        Some(b) => {
            // An element loop: `copy_from_slice` of a short row is a memcpy call per row.
            for row in y.chunks_exact_mut(d_out) {
                for (o, &v) in row.iter_mut().zip(b) {
                    *o = v;
                }
            }
            true
        }
        None => false,
    };
    matmul(
        y,
        MatRef::new(&x[..n * d_in], n, d_in),
        MatRef::new(w.w, d_out, d_in).t(),
        accumulate,
    );
}

/// Backward of [`affine_forward`]: `dw += dyᵀ·x`, `db += Σ_rows dy`, and `dx ← dy·W` (or
/// `dx += dy·W` when `dx_accumulate`).
#[allow(clippy::too_many_arguments)]
pub(crate) fn affine_backward(
    w: &[f32],
    d_in: usize,
    d_out: usize,
    x: &[f32],
    dy: &[f32],
    n: usize,
    dw: &mut [f32],
    db: Option<&mut [f32]>,
    dx: Option<(&mut [f32], bool)>,
) {
    let dy_mat = MatRef::new(&dy[..n * d_out], n, d_out);
    matmul(dw, dy_mat.t(), MatRef::new(&x[..n * d_in], n, d_in), true);
    if let Some(db) = db {
        add_column_sums(db, &dy[..n * d_out]);
    }
    if let Some((dx, accumulate)) = dx {
        matmul(
            &mut dx[..n * d_in],
            dy_mat,
            MatRef::new(w, d_out, d_in),
            accumulate,
        );
    }
}

/// A linear layer: weight `[d_out, d_in]` named `<name>.weight` and bias `[d_out]` named
/// `<name>.bias`.
#[derive(Clone, Debug)]
pub struct Linear {
    weight: ParamId,
    bias: Option<ParamId>,
    d_in: usize,
    d_out: usize,
}

impl Linear {
    /// Registers the layer's tensors in `store`.
    pub(crate) fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        name: &str,
        (d_in, d_out): (usize, usize),
        weight_init: Init,
        bias_init: Option<Init>,
    ) -> Self {
        let weight = store.add(format!("{name}.weight"), &[d_out, d_in], weight_init, rng);
        let bias = bias_init.map(|init| store.add(format!("{name}.bias"), &[d_out], init, rng));
        Self {
            weight,
            bias,
            d_in,
            d_out,
        }
    }

    /// Registers a layer with PyTorch's `nn.Linear` default initialisation.
    pub(crate) fn pytorch_default(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        name: &str,
        dims: (usize, usize),
    ) -> Self {
        let init = Init::linear_default(dims.0);
        Self::new(store, rng, name, dims, init, Some(init))
    }

    /// Input width.
    pub fn d_in(&self) -> usize {
        self.d_in
    }

    /// Output width.
    pub fn d_out(&self) -> usize {
        self.d_out
    }

    /// The weight tensor's place in the flat buffer.
    pub fn weight(&self) -> ParamId {
        self.weight
    }

    /// `y ← x·Wᵀ + b` for `n` rows, with `p` the model's parameters.
    pub fn forward(&self, p: Weights<'_>, x: &[f32], n: usize, y: &mut [f32]) {
        let w = WeightRef {
            w: &p[self.weight.range()],
            wt: p.transposed(self.weight).map(|t| (t, self.d_out)),
        };
        affine_forward(
            w,
            self.bias.map(|b| &p[b.range()]),
            self.d_in,
            self.d_out,
            x,
            n,
            y,
        );
    }

    /// Backward: accumulates the weight and bias gradients into `g` (flat, the parameters'
    /// layout) and writes (`false`) or adds (`true`) the input gradient into `dx` when asked.
    pub fn backward(
        &self,
        p: &[f32],
        x: &[f32],
        dy: &[f32],
        n: usize,
        g: &mut [f32],
        dx: Option<(&mut [f32], bool)>,
    ) {
        let (dw, db) = split_weight_bias(g, self.weight, self.bias);
        affine_backward(
            &p[self.weight.range()],
            self.d_in,
            self.d_out,
            x,
            dy,
            n,
            dw,
            db,
            dx,
        );
    }
}

/// Two disjoint mutable views into the flat gradient buffer: a weight's and (optionally) a bias's.
pub(crate) fn split_weight_bias(
    g: &mut [f32],
    weight: ParamId,
    bias: Option<ParamId>,
) -> (&mut [f32], Option<&mut [f32]>) {
    let w = weight.range();
    match bias {
        None => (&mut g[w], None),
        Some(b) => {
            let b = b.range();
            if b.start >= w.end {
                let (lo, hi) = g.split_at_mut(b.start);
                (&mut lo[w], Some(&mut hi[..b.len()]))
            } else {
                let (lo, hi) = g.split_at_mut(w.start);
                (&mut hi[..w.len()], Some(&mut lo[b]))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    #[test]
    fn forward_matches_a_hand_computation() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let lin = Linear::pytorch_default(&mut store, &mut rng, "l", (2, 3));
        store
            .get_mut("l.weight")
            .unwrap()
            .copy_from_slice(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        store
            .get_mut("l.bias")
            .unwrap()
            .copy_from_slice(&[0.5, -0.5, 1.0]);
        let mut y = [0.0; 3];
        lin.forward(store.as_slice().into(), &[1.0, -1.0], 1, &mut y);
        assert_eq!(y, [1.0 - 2.0 + 0.5, 3.0 - 4.0 - 0.5, 5.0 - 6.0 + 1.0]);
    }

    /// Finite differences in f64 on the f32 layer's loss Σ c·y (see `gradcheck`).
    #[test]
    fn gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let mut store = ParamStore::new();
        let (d_in, d_out, n) = (5, 4, 3);
        let lin = Linear::pytorch_default(&mut store, &mut rng, "l", (d_in, d_out));
        let x = random_vec(&mut rng, n * d_in, 1.0);
        let c = random_vec(&mut rng, n * d_out, 1.0);
        let loss = |p: &[f32], x: &[f32]| {
            let mut y = vec![0.0; n * d_out];
            lin.forward(p.into(), x, n, &mut y);
            y.iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a) * f64::from(b))
                .sum::<f64>()
        };
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; n * d_in];
        lin.backward(store.as_slice(), &x, &c, n, &mut g, Some((&mut dx, false)));
        check_param_grad(&store, &g, |p| loss(p, &x), None);
        check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
    }
}
