//! A multi-layer LSTM (PyTorch's `nn.LSTM`, batch first, zero initial state), forward and
//! backward through time.
//!
//! Per layer and step, with gates ordered (i, f, g, o) in the packed weights as PyTorch orders
//! them: `a = W_ih x + b_ih + W_hh h + b_hh`; `i, f, o = σ(a_i, a_f, a_o)`, `g = tanh(a_g)`;
//! `c' = f ⊙ c + i ⊙ g`; `h' = o ⊙ tanh(c')`.
//!
//! The work is laid out time major ([`super::recurrent`]): the input projections of all steps
//! (with both biases) are one matrix product into the gate blocks; each step adds its recurrent
//! product `h_{t−1}·W_hhᵀ` into its own block and runs the fused gate kernel
//! ([`super::cells`]) over it. Backward, each step's recurrent gradient `∂a_{t+1}·W_hh` is
//! accumulated straight into the step's output gradient, and the weight gradients of all steps
//! are one product each after the recursion.

use rand_chacha::ChaCha8Rng;

use super::cells::{lstm_step_backward, lstm_step_forward};
use super::init::Init;
use super::kernels::{add_assign, add_column_sums, transpose};
use super::linear::split_weight_bias;
use super::matmul::{MatRef, matmul};
use super::params::{ParamId, ParamStore, Weights};
use super::recurrent::{
    OutputGrad, add_recurrent_weight_grad, step_product, to_batch_first, to_time_major,
};

/// One LSTM layer's tensors: `weight_ih_l{k}` `[4H, in]`, `weight_hh_l{k}` `[4H, H]`, and the two
/// biases `[4H]`.
#[derive(Clone, Debug)]
struct LstmLayer {
    w_ih: ParamId,
    w_hh: ParamId,
    b_ih: ParamId,
    b_hh: ParamId,
    d_in: usize,
}

/// What one layer's backward pass needs, per token, time major.
#[derive(Clone, Debug, Default)]
struct LstmLayerCache {
    /// The gate activations i, f, g, o, `(N, 4H)`.
    gates: Vec<f32>,
    /// Cell state after the step and its tanh, `(N, H)`.
    c: Vec<f32>,
    tc: Vec<f32>,
    /// The layer's output, `(N, H)`.
    h: Vec<f32>,
}

/// Activations of an [`Lstm`] forward pass, kept for the backward pass, and the buffers of
/// both passes (reused from call to call).
#[derive(Clone, Debug, Default)]
pub struct LstmCache {
    layers: Vec<LstmLayerCache>,
    /// The input sequence, time major.
    x: Vec<f32>,
    nb: usize,
    steps: usize,
    /// Zeros, `(nb, H)`: the state before the first step.
    zeros: Vec<f32>,
    /// `W_hhᵀ` `(H, 4H)` of the layer being run; `b_ih + b_hh`.
    w_hh_t: Vec<f32>,
    bias: Vec<f32>,
    d_pre: Vec<f32>,
    d_h: Vec<f32>,
    d_c: Vec<f32>,
    d_in: Vec<f32>,
    d_bias: Vec<f32>,
}

impl LstmCache {
    /// The last layer's outputs of the last forward pass, time major: `(steps·nb) × hidden`,
    /// the output of sequence `b` at step `t` in row `t·nb + b`.
    pub fn output(&self) -> &[f32] {
        self.layers.last().map_or(&[], |c| &c.h[..])
    }

    /// The last layer's outputs at the last step, `nb × hidden`.
    pub fn last_output(&self) -> &[f32] {
        let out = self.output();
        &out[out.len().saturating_sub(self.zeros.len())..]
    }
}

/// A stack of LSTM layers named `<prefix>weight_ih_l0`, … as in PyTorch.
#[derive(Clone, Debug)]
pub struct Lstm {
    layers: Vec<LstmLayer>,
    hidden: usize,
}

impl Lstm {
    /// Registers `layers` layers (input width `d_in`, state width `hidden`) with PyTorch's
    /// initialisation U(±1/√hidden) for every tensor, drawn from `rng`. `prefix` ends with a dot
    /// or is empty. Panics if a tensor name is already taken in `store` (a programming error: the
    /// names are chosen by the model's code).
    pub fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        prefix: &str,
        (d_in, hidden, layers): (usize, usize, usize),
    ) -> Self {
        let init = Init::linear_default(hidden);
        let layers = (0..layers)
            .map(|k| {
                let d_in = if k == 0 { d_in } else { hidden };
                let mut add = |name: &str, shape: &[usize]| {
                    store.add(format!("{prefix}{name}_l{k}"), shape, init, rng)
                };
                LstmLayer {
                    w_ih: add("weight_ih", &[4 * hidden, d_in]),
                    w_hh: add("weight_hh", &[4 * hidden, hidden]),
                    b_ih: add("bias_ih", &[4 * hidden]),
                    b_hh: add("bias_hh", &[4 * hidden]),
                    d_in,
                }
            })
            .collect();
        Self { layers, hidden }
    }

    /// The state width.
    pub fn hidden(&self) -> usize {
        self.hidden
    }

    /// Runs `nb` sequences of `steps` tokens (rows of `x`, batch first, `d_in` wide) through
    /// every layer; the outputs are [`LstmCache::output`].
    pub fn forward(&self, p: Weights<'_>, x: &[f32], nb: usize, steps: usize, c: &mut LstmCache) {
        let hd = self.hidden;
        let rows = nb * steps;
        let (block, gate_block) = (nb * hd, nb * 4 * hd);
        c.nb = nb;
        c.steps = steps;
        c.zeros.clear();
        c.zeros.resize(block, 0.0);
        c.layers.resize_with(self.layers.len(), Default::default);
        let d_x = self.layers.first().map_or(0, |l| l.d_in);
        to_time_major(&x[..rows * d_x], (nb, steps), d_x, &mut c.x);
        for (k, layer) in self.layers.iter().enumerate() {
            let (done, rest) = c.layers.split_at_mut(k);
            let input = done.last().map_or(&c.x[..], |prev| &prev.h[..]);
            let lc = &mut rest[0];
            for v in [&mut lc.c, &mut lc.tc, &mut lc.h] {
                v.resize(rows * hd, 0.0);
            }
            lc.gates.resize(rows * 4 * hd, 0.0);
            // Both biases, then the input projections of every step: one product.
            c.bias.clear();
            c.bias.extend_from_slice(&p[layer.b_ih.range()]);
            add_assign(&mut c.bias, &p[layer.b_hh.range()]);
            for row in lc.gates.chunks_exact_mut(4 * hd) {
                row.copy_from_slice(&c.bias);
            }
            let w_ih = MatRef::new(&p[layer.w_ih.range()], 4 * hd, layer.d_in);
            matmul(
                &mut lc.gates,
                MatRef::new(&input[..rows * layer.d_in], rows, layer.d_in),
                w_ih.t(),
                true,
            );
            // A contiguous W_hhᵀ: `gemm` runs the small per-step products faster on it than
            // on the transposed view (measured 55 against 38 GFLOP/s at 32 rows).
            c.w_hh_t.resize(hd * 4 * hd, 0.0);
            transpose(&mut c.w_hh_t, &p[layer.w_hh.range()], hd, 4 * hd, hd);
            for t in 0..steps {
                let (past, now) = lc.h.split_at_mut(t * block);
                let gates = &mut lc.gates[t * gate_block..][..gate_block];
                let (c_past, c_now) = lc.c.split_at_mut(t * block);
                let c_prev = if t > 0 {
                    let h_prev = &past[(t - 1) * block..];
                    step_product(gates, h_prev, &c.w_hh_t, (nb, hd, 4 * hd));
                    &c_past[(t - 1) * block..]
                } else {
                    &c.zeros[..]
                };
                lstm_step_forward(
                    gates,
                    c_prev,
                    &mut c_now[..block],
                    &mut lc.tc[t * block..][..block],
                    &mut now[..block],
                    hd,
                );
            }
        }
    }

    /// Backward through time from `d_out`, the gradient of the last layer's outputs, after
    /// [`Self::forward`] on the same cache: accumulates parameter gradients into `g` and writes
    /// the gradient of the input (batch first, as `x`) into `dx` when given.
    pub fn backward(
        &self,
        p: &[f32],
        c: &mut LstmCache,
        d_out: OutputGrad<'_>,
        g: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let hd = self.hidden;
        let (nb, steps) = (c.nb, c.steps);
        let rows = nb * steps;
        let (block, gate_block) = (nb * hd, nb * 4 * hd);
        let LstmCache {
            layers,
            x,
            zeros,
            d_pre,
            d_h,
            d_c,
            d_in,
            d_bias,
            ..
        } = c;
        d_pre.resize(rows * 4 * hd, 0.0);
        d_out.expand((nb, steps), hd, d_h);
        let mut dx = dx;
        for (k, layer) in self.layers.iter().enumerate().rev() {
            let lc = &layers[k];
            let w_hh = MatRef::new(&p[layer.w_hh.range()], 4 * hd, hd);
            d_c.clear();
            d_c.resize(block, 0.0);
            for t in (0..steps).rev() {
                let dh = &mut d_h[t * block..][..block];
                if t + 1 < steps {
                    // The recurrent path: ∂/∂h_t += ∂/∂a_{t+1}·W_hh.
                    let next =
                        MatRef::new(&d_pre[(t + 1) * gate_block..][..gate_block], nb, 4 * hd);
                    matmul(dh, next, w_hh, true);
                }
                let c_prev = if t > 0 {
                    &lc.c[(t - 1) * block..][..block]
                } else {
                    &zeros[..]
                };
                lstm_step_backward(
                    &lc.gates[t * gate_block..][..gate_block],
                    &lc.tc[t * block..][..block],
                    c_prev,
                    dh,
                    d_c,
                    &mut d_pre[t * gate_block..][..gate_block],
                    hd,
                );
            }
            let d_pre_all = MatRef::new(&d_pre[..rows * 4 * hd], rows, 4 * hd);
            // Both biases get the column sums of the pre-activation gradients.
            d_bias.clear();
            d_bias.resize(4 * hd, 0.0);
            add_column_sums(d_bias, &d_pre[..rows * 4 * hd]);
            // dW_hh += Σ_t ∂a_tᵀ·h_{t−1}: steps 1.. against the outputs of steps ..steps − 1.
            let (dw, db) = split_weight_bias(g, layer.w_hh, Some(layer.b_hh));
            add_recurrent_weight_grad(dw, d_pre, &lc.h, (rows, nb, 4 * hd, hd));
            if let Some(db) = db {
                add_assign(db, d_bias);
            }
            let input = if k == 0 { &x[..] } else { &layers[k - 1].h[..] };
            let (dw, db) = split_weight_bias(g, layer.w_ih, Some(layer.b_ih));
            let input = MatRef::new(&input[..rows * layer.d_in], rows, layer.d_in);
            matmul(dw, d_pre_all.t(), input, true);
            if let Some(db) = db {
                add_assign(db, d_bias);
            }
            let w_ih = MatRef::new(&p[layer.w_ih.range()], 4 * hd, layer.d_in);
            if k > 0 {
                // The gradient of the layer below's outputs.
                d_in.resize(rows * hd, 0.0);
                matmul(d_in, d_pre_all, w_ih, false);
                std::mem::swap(d_h, d_in);
            } else if let Some(dx) = dx.take() {
                d_in.resize(rows * layer.d_in, 0.0);
                matmul(d_in, d_pre_all, w_ih, false);
                to_batch_first(d_in, (nb, steps), layer.d_in, dx);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    fn weighted_sum(y: &[f32], c: &[f32]) -> f64 {
        y.iter()
            .zip(c)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum()
    }

    #[test]
    fn gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(31);
        let mut store = ParamStore::new();
        let (d_in, hidden, nb, steps) = (3, 4, 2, 5);
        let lstm = Lstm::new(&mut store, &mut rng, "lstm.", (d_in, hidden, 2));
        let x = random_vec(&mut rng, nb * steps * d_in, 1.0);
        let c = random_vec(&mut rng, nb * steps * hidden, 1.0);
        // Every output weighted (time major, as the cache gives them), then the last step's
        // alone, as NEXT uses the stack.
        for from_step in [0, steps - 1] {
            let c = &c[from_step * nb * hidden..];
            let loss = |p: &[f32], x: &[f32]| {
                let mut cache = LstmCache::default();
                lstm.forward(p.into(), x, nb, steps, &mut cache);
                weighted_sum(&cache.output()[from_step * nb * hidden..], c)
            };
            let mut cache = LstmCache::default();
            lstm.forward(store.as_slice().into(), &x, nb, steps, &mut cache);
            let mut g = vec![0.0; store.len()];
            let mut dx = vec![0.0; x.len()];
            let d_out = OutputGrad { from_step, d: c };
            lstm.backward(store.as_slice(), &mut cache, d_out, &mut g, Some(&mut dx));
            check_param_grad(&store, &g, |p| loss(p, &x), None);
            check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
        }
        assert_eq!(store.specs()[4].name(), "lstm.weight_ih_l1");
    }

    /// The time-major outputs are the batch-first sequences re-laid: each sequence run alone
    /// gives its rows of the batch's output, and the last step's block is `last_output`.
    #[test]
    fn a_batch_is_its_sequences_run_alone() {
        let mut rng = ChaCha8Rng::seed_from_u64(33);
        let mut store = ParamStore::new();
        let (d_in, hidden, nb, steps) = (3, 5, 3, 4);
        let lstm = Lstm::new(&mut store, &mut rng, "", (d_in, hidden, 2));
        let x = random_vec(&mut rng, nb * steps * d_in, 1.0);
        let mut all = LstmCache::default();
        lstm.forward(store.as_slice().into(), &x, nb, steps, &mut all);
        for b in 0..nb {
            let mut one = LstmCache::default();
            let xb = &x[b * steps * d_in..(b + 1) * steps * d_in];
            lstm.forward(store.as_slice().into(), xb, 1, steps, &mut one);
            for t in 0..steps {
                let got = &all.output()[(t * nb + b) * hidden..][..hidden];
                let want = &one.output()[t * hidden..][..hidden];
                for (a, w) in got.iter().zip(want) {
                    assert!((a - w).abs() < 1e-6, "{b} {t}");
                }
            }
            assert_eq!(
                &all.last_output()[b * hidden..][..hidden],
                &all.output()[((steps - 1) * nb + b) * hidden..][..hidden]
            );
        }
        assert_eq!(all.last_output().len(), nb * hidden);
    }

    #[test]
    fn one_step_matches_the_gate_equations() {
        let mut rng = ChaCha8Rng::seed_from_u64(32);
        let mut store = ParamStore::new();
        let lstm = Lstm::new(&mut store, &mut rng, "", (1, 1, 1));
        store
            .get_mut("weight_ih_l0")
            .unwrap()
            .copy_from_slice(&[0.5, -1.0, 2.0, 0.3]);
        store
            .get_mut("bias_ih_l0")
            .unwrap()
            .copy_from_slice(&[0.1, 0.2, 0.3, -0.2]);
        store.get_mut("bias_hh_l0").unwrap().fill(0.0);
        let mut cache = LstmCache::default();
        lstm.forward(store.as_slice().into(), &[0.7], 1, 1, &mut cache);
        let s = |v: f64| 1.0 / (1.0 + (-v).exp());
        let i = s(0.5 * 0.7 + 0.1);
        let g = (2.0 * 0.7 + 0.3f64).tanh();
        let o = s(0.3 * 0.7 - 0.2);
        // c₀ = 0, so the forget gate does not matter at the first step.
        let want = o * (i * g).tanh();
        assert!((f64::from(cache.output()[0]) - want).abs() < 1e-6);
    }
}
