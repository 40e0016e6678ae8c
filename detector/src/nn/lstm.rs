//! A multi-layer LSTM (PyTorch's `nn.LSTM`, batch first, zero initial state), forward and
//! backward through time.
//!
//! Per layer and step, with gates ordered (i, f, g, o) in the packed weights as PyTorch orders
//! them: `a = W_ih x + b_ih + W_hh h + b_hh`; `i, f, o = σ(a_i, a_f, a_o)`, `g = tanh(a_g)`;
//! `c' = f ⊙ c + i ⊙ g`; `h' = o ⊙ tanh(c')`. The input projections of all steps are one matrix
//! product; only the recurrent one is per step.

use rand_chacha::ChaCha8Rng;

use super::init::Init;
use super::linear::{WeightRef, affine_backward, affine_forward, split_weight_bias};
use super::matmul::{MatRef, matmul};
use super::params::{ParamId, ParamStore, Weights};
use super::recurrent::{sigmoid, step_affine, step_rows};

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

/// What one layer's backward pass needs, per token.
#[derive(Clone, Debug, Default)]
struct LstmLayerCache {
    /// Input projections plus `b_ih`, then (in place) the gate activations i, f, g, o, `(N, 4H)`.
    gates: Vec<f32>,
    /// Cell state after the step, `(N, H)`.
    c: Vec<f32>,
    /// The previous cell and hidden states of each token (zeros at t = 0), `(N, H)`.
    c_prev: Vec<f32>,
    h_prev: Vec<f32>,
    /// The layer's output, `(N, H)`.
    h: Vec<f32>,
}

/// Activations of an [`Lstm`] forward pass, kept for the backward pass.
#[derive(Clone, Debug, Default)]
pub struct LstmCache {
    layers: Vec<LstmLayerCache>,
    gh: Vec<f32>,
    d_pre: Vec<f32>,
    d_h: Vec<f32>,
    d_carry: Vec<f32>,
    d_in: Vec<f32>,
}

impl LstmCache {
    /// The last layer's outputs `(nb·steps) × hidden` of the last forward pass.
    pub fn output(&self) -> &[f32] {
        self.layers.last().map_or(&[], |c| &c.h[..])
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

    /// Runs `nb` sequences of `steps` tokens (rows of `x`, `d_in` wide) through every layer; the
    /// outputs are [`LstmCache::output`].
    pub fn forward(&self, p: Weights<'_>, x: &[f32], nb: usize, steps: usize, c: &mut LstmCache) {
        let hd = self.hidden;
        let rows = nb * steps;
        c.layers.resize_with(self.layers.len(), Default::default);
        c.gh.resize(nb * 4 * hd, 0.0);
        for (k, layer) in self.layers.iter().enumerate() {
            let (done, rest) = c.layers.split_at_mut(k);
            let input = done.last().map_or(x, |prev| &prev.h[..]);
            let lc = &mut rest[0];
            for v in [&mut lc.c, &mut lc.c_prev, &mut lc.h_prev, &mut lc.h] {
                v.resize(rows * hd, 0.0);
            }
            lc.gates.resize(rows * 4 * hd, 0.0);
            let w_ih = WeightRef {
                w: &p[layer.w_ih.range()],
                wt: None,
            };
            let b_ih = &p[layer.b_ih.range()];
            affine_forward(
                w_ih,
                Some(b_ih),
                layer.d_in,
                4 * hd,
                input,
                rows,
                &mut lc.gates,
            );
            let (w_hh, b_hh) = (&p[layer.w_hh.range()], &p[layer.b_hh.range()]);
            for t in 0..steps {
                let prev = (t > 0).then(|| step_rows(&lc.h, (nb, steps, t - 1), hd));
                step_affine(&mut c.gh, prev, w_hh, b_hh, nb, hd);
                for b in 0..nb {
                    let row = b * steps + t;
                    let gh = &c.gh[b * 4 * hd..][..4 * hd];
                    let gates = &mut lc.gates[row * 4 * hd..][..4 * hd];
                    for j in 0..hd {
                        let at = row * hd + j;
                        let (c_prev, h_prev) = if t > 0 {
                            (lc.c[at - hd], lc.h[at - hd])
                        } else {
                            (0.0, 0.0)
                        };
                        let i = sigmoid(gates[j] + gh[j]);
                        let f = sigmoid(gates[hd + j] + gh[hd + j]);
                        let g = (gates[2 * hd + j] + gh[2 * hd + j]).tanh();
                        let o = sigmoid(gates[3 * hd + j] + gh[3 * hd + j]);
                        let cell = f * c_prev + i * g;
                        gates[j] = i;
                        gates[hd + j] = f;
                        gates[2 * hd + j] = g;
                        gates[3 * hd + j] = o;
                        lc.c_prev[at] = c_prev;
                        lc.h_prev[at] = h_prev;
                        lc.c[at] = cell;
                        lc.h[at] = o * cell.tanh();
                    }
                }
            }
        }
    }

    /// Backward through time from `d_out` (gradient of every output, `(nb·steps) × hidden`):
    /// accumulates parameter gradients into `g` and writes the input gradient into `dx` when
    /// given.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        p: &[f32],
        x: &[f32],
        nb: usize,
        steps: usize,
        c: &mut LstmCache,
        d_out: &[f32],
        g: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let hd = self.hidden;
        let rows = nb * steps;
        let LstmCache {
            layers,
            d_pre,
            d_h,
            d_carry,
            d_in,
            ..
        } = c;
        d_pre.resize(rows * 4 * hd, 0.0);
        d_carry.resize(3 * nb * hd, 0.0);
        d_h.clear();
        d_h.extend_from_slice(&d_out[..rows * hd]);
        let mut dx = dx;
        for (k, layer) in self.layers.iter().enumerate().rev() {
            let lc = &layers[k];
            let w_hh = &p[layer.w_hh.range()];
            let (dh_carry, rest) = d_carry.split_at_mut(nb * hd);
            let (dc_carry, back) = rest.split_at_mut(nb * hd);
            dh_carry.fill(0.0);
            dc_carry.fill(0.0);
            for t in (0..steps).rev() {
                for b in 0..nb {
                    let row = b * steps + t;
                    let gates = &lc.gates[row * 4 * hd..][..4 * hd];
                    let d = &mut d_pre[row * 4 * hd..][..4 * hd];
                    for j in 0..hd {
                        let at = row * hd + j;
                        let (i, f, gg, o) = (
                            gates[j],
                            gates[hd + j],
                            gates[2 * hd + j],
                            gates[3 * hd + j],
                        );
                        let tc = lc.c[at].tanh();
                        let dh = d_h[at] + dh_carry[b * hd + j];
                        let dc = dc_carry[b * hd + j] + dh * o * (1.0 - tc * tc);
                        d[j] = dc * gg * i * (1.0 - i);
                        d[hd + j] = dc * lc.c_prev[at] * f * (1.0 - f);
                        d[2 * hd + j] = dc * i * (1.0 - gg * gg);
                        d[3 * hd + j] = dh * tc * o * (1.0 - o);
                        dc_carry[b * hd + j] = dc * f;
                    }
                }
                // The recurrent path: ∂/∂h_{t−1} = ∂/∂a_t·W_hh.
                if t > 0 {
                    let a = step_rows(d_pre, (nb, steps, t), 4 * hd);
                    matmul(back, a, MatRef::new(w_hh, 4 * hd, hd), false);
                    dh_carry.copy_from_slice(back);
                }
            }
            let input = if k == 0 { x } else { &layers[k - 1].h[..] };
            let (dw, db) = split_weight_bias(g, layer.w_hh, Some(layer.b_hh));
            affine_backward(w_hh, hd, 4 * hd, &lc.h_prev, d_pre, rows, dw, db, None);
            let (dw, db) = split_weight_bias(g, layer.w_ih, Some(layer.b_ih));
            let w_ih = &p[layer.w_ih.range()];
            if k > 0 {
                d_in.resize(rows * hd, 0.0);
                let dxk = Some((&mut d_in[..], false));
                affine_backward(w_ih, layer.d_in, 4 * hd, input, d_pre, rows, dw, db, dxk);
                std::mem::swap(d_h, d_in);
            } else {
                let dx0 = dx.take().map(|d| (d, false));
                affine_backward(w_ih, layer.d_in, 4 * hd, input, d_pre, rows, dw, db, dx0);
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
        let loss = |p: &[f32], x: &[f32]| {
            let mut cache = LstmCache::default();
            lstm.forward(p.into(), x, nb, steps, &mut cache);
            weighted_sum(cache.output(), &c)
        };
        let mut cache = LstmCache::default();
        lstm.forward(store.as_slice().into(), &x, nb, steps, &mut cache);
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; x.len()];
        lstm.backward(
            store.as_slice(),
            &x,
            nb,
            steps,
            &mut cache,
            &c,
            &mut g,
            Some(&mut dx),
        );
        check_param_grad(&store, &g, |p| loss(p, &x), None);
        check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
        assert_eq!(store.specs()[4].name(), "lstm.weight_ih_l1");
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
