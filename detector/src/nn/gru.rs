//! A multi-layer GRU (PyTorch's `nn.GRU`, batch first, zero initial state), forward and backward
//! through time.
//!
//! Per layer and step, with gates ordered (r, z, n) in the packed weights as PyTorch orders them:
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
//!
//! Laid out time major like [`super::Lstm`]: the input projections of all steps are one matrix
//! product; each step's recurrent projection `W_hh h_{t−1} + b_hh` goes into its own block (kept
//! for the backward pass) and the fused gate kernel ([`super::cells`]) runs over the step; the
//! weight gradients of all steps are one product each after the backward recursion.

use rand_chacha::ChaCha8Rng;

use super::cells::{gru_step_backward, gru_step_forward};
use super::init::Init;
use super::kernels::{add_column_sums, transpose};
use super::linear::split_weight_bias;
use super::matmul::{MatRef, matmul};
use super::params::{ParamId, ParamStore, Weights};
use super::recurrent::{
    OutputGrad, add_recurrent_weight_grad, step_product, to_batch_first, to_time_major,
};

/// One GRU layer's tensors: `weight_ih_l{k}` `[3H, in]`, `weight_hh_l{k}` `[3H, H]`, and the two
/// biases `[3H]`.
#[derive(Clone, Debug)]
struct GruLayer {
    w_ih: ParamId,
    w_hh: ParamId,
    b_ih: ParamId,
    b_hh: ParamId,
    d_in: usize,
}

/// What one layer's backward pass needs, per token, time major.
#[derive(Clone, Debug, Default)]
struct GruLayerCache {
    /// Input projections plus `b_ih`, `(N, 3H)`.
    gi: Vec<f32>,
    /// Recurrent projections `W_hh h_{t−1} + b_hh`, `(N, 3H)`.
    gh: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    n: Vec<f32>,
    /// The layer's output, `(N, H)`.
    h: Vec<f32>,
}

/// Activations of a [`Gru`] forward pass, kept for the backward pass, and the buffers of both
/// passes (reused from call to call).
#[derive(Clone, Debug, Default)]
pub struct GruCache {
    layers: Vec<GruLayerCache>,
    /// The input sequence, time major.
    x: Vec<f32>,
    nb: usize,
    steps: usize,
    /// Zeros, `(nb, H)`: the state before the first step.
    zeros: Vec<f32>,
    /// `W_hhᵀ` `(H, 3H)` of the layer being run.
    w_hh_t: Vec<f32>,
    d_gi: Vec<f32>,
    d_gh: Vec<f32>,
    d_h: Vec<f32>,
    d_in: Vec<f32>,
}

impl GruCache {
    /// The last layer's outputs of the last forward pass, time major: `(steps·nb) × hidden`,
    /// the output of sequence `b` at step `t` in row `t·nb + b`.
    pub fn output(&self) -> &[f32] {
        self.layers.last().map_or(&[], |c| &c.h[..])
    }
}

/// A stack of GRU layers named `<prefix>weight_ih_l0`, … as in PyTorch.
#[derive(Clone, Debug)]
pub struct Gru {
    layers: Vec<GruLayer>,
    hidden: usize,
}

impl Gru {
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
                GruLayer {
                    w_ih: add("weight_ih", &[3 * hidden, d_in]),
                    w_hh: add("weight_hh", &[3 * hidden, hidden]),
                    b_ih: add("bias_ih", &[3 * hidden]),
                    b_hh: add("bias_hh", &[3 * hidden]),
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
    /// every layer; the outputs are [`GruCache::output`].
    pub fn forward(&self, p: Weights<'_>, x: &[f32], nb: usize, steps: usize, c: &mut GruCache) {
        let hd = self.hidden;
        let rows = nb * steps;
        let (block, gate_block) = (nb * hd, nb * 3 * hd);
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
            for v in [&mut lc.r, &mut lc.z, &mut lc.n, &mut lc.h] {
                v.resize(rows * hd, 0.0);
            }
            for v in [&mut lc.gi, &mut lc.gh] {
                v.resize(rows * 3 * hd, 0.0);
            }
            let (b_ih, b_hh) = (&p[layer.b_ih.range()], &p[layer.b_hh.range()]);
            for (gi, gh) in lc
                .gi
                .chunks_exact_mut(3 * hd)
                .zip(lc.gh.chunks_exact_mut(3 * hd))
            {
                gi.copy_from_slice(b_ih);
                gh.copy_from_slice(b_hh);
            }
            let w_ih = MatRef::new(&p[layer.w_ih.range()], 3 * hd, layer.d_in);
            matmul(
                &mut lc.gi,
                MatRef::new(&input[..rows * layer.d_in], rows, layer.d_in),
                w_ih.t(),
                true,
            );
            c.w_hh_t.resize(hd * 3 * hd, 0.0);
            transpose(&mut c.w_hh_t, &p[layer.w_hh.range()], hd, 3 * hd, hd);
            for t in 0..steps {
                let (past, now) = lc.h.split_at_mut(t * block);
                let gh = &mut lc.gh[t * gate_block..][..gate_block];
                let h_prev = if t > 0 {
                    let h_prev = &past[(t - 1) * block..];
                    step_product(gh, h_prev, &c.w_hh_t, (nb, hd, 3 * hd));
                    h_prev
                } else {
                    &c.zeros[..]
                };
                let at = t * block..(t + 1) * block;
                gru_step_forward(
                    &lc.gi[t * gate_block..][..gate_block],
                    gh,
                    h_prev,
                    &mut lc.r[at.clone()],
                    &mut lc.z[at.clone()],
                    &mut lc.n[at],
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
        c: &mut GruCache,
        d_out: OutputGrad<'_>,
        g: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let hd = self.hidden;
        let (nb, steps) = (c.nb, c.steps);
        let rows = nb * steps;
        let (block, gate_block) = (nb * hd, nb * 3 * hd);
        let GruCache {
            layers,
            x,
            zeros,
            d_gi,
            d_gh,
            d_h,
            d_in,
            ..
        } = c;
        d_gi.resize(rows * 3 * hd, 0.0);
        d_gh.resize(rows * 3 * hd, 0.0);
        d_out.expand((nb, steps), hd, d_h);
        let mut dx = dx;
        for (k, layer) in self.layers.iter().enumerate().rev() {
            let lc = &layers[k];
            let w_hh = MatRef::new(&p[layer.w_hh.range()], 3 * hd, hd);
            for t in (0..steps).rev() {
                let (before, from_t) = d_h.split_at_mut(t * block);
                let dh = &mut from_t[..block];
                if t + 1 < steps {
                    // The recurrent path: ∂/∂h_t += ∂/∂(gh_{t+1})·W_hh.
                    let next = &d_gh[(t + 1) * gate_block..][..gate_block];
                    matmul(dh, MatRef::new(next, nb, 3 * hd), w_hh, true);
                }
                let (h_prev, dh_prev) = if t > 0 {
                    (
                        &lc.h[(t - 1) * block..][..block],
                        &mut before[(t - 1) * block..],
                    )
                } else {
                    // Nothing flows into the zero initial state; `d_in` is scratch here.
                    d_in.resize(block, 0.0);
                    (&zeros[..], &mut d_in[..block])
                };
                let at = t * block..(t + 1) * block;
                gru_step_backward(
                    &lc.r[at.clone()],
                    &lc.z[at.clone()],
                    &lc.n[at],
                    &lc.gh[t * gate_block..][..gate_block],
                    h_prev,
                    dh,
                    &mut d_gi[t * gate_block..][..gate_block],
                    &mut d_gh[t * gate_block..][..gate_block],
                    &mut dh_prev[..block],
                    hd,
                );
            }
            let (d_gi_all, d_gh_all) = (&d_gi[..rows * 3 * hd], &d_gh[..rows * 3 * hd]);
            let (dw, db) = split_weight_bias(g, layer.w_hh, Some(layer.b_hh));
            add_recurrent_weight_grad(dw, d_gh_all, &lc.h, (rows, nb, 3 * hd, hd));
            if let Some(db) = db {
                add_column_sums(db, d_gh_all);
            }
            let input = if k == 0 { &x[..] } else { &layers[k - 1].h[..] };
            let input = MatRef::new(&input[..rows * layer.d_in], rows, layer.d_in);
            let (dw, db) = split_weight_bias(g, layer.w_ih, Some(layer.b_ih));
            let d_gi_mat = MatRef::new(d_gi_all, rows, 3 * hd);
            matmul(dw, d_gi_mat.t(), input, true);
            if let Some(db) = db {
                add_column_sums(db, d_gi_all);
            }
            let w_ih = MatRef::new(&p[layer.w_ih.range()], 3 * hd, layer.d_in);
            if k > 0 {
                d_in.resize(rows * hd, 0.0);
                matmul(d_in, d_gi_mat, w_ih, false);
                std::mem::swap(d_h, d_in);
            } else if let Some(dx) = dx.take() {
                d_in.resize(rows * layer.d_in, 0.0);
                matmul(d_in, d_gi_mat, w_ih, false);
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
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        let mut store = ParamStore::new();
        let (d_in, hidden, nb, steps) = (3, 4, 2, 5);
        let gru = Gru::new(&mut store, &mut rng, "gru.", (d_in, hidden, 2));
        let x = random_vec(&mut rng, nb * steps * d_in, 1.0);
        let c = random_vec(&mut rng, nb * steps * hidden, 1.0);
        // Every output weighted (time major, as the cache gives them), then the last two steps'
        // alone, as the GRU family uses the stack.
        for from_step in [0, steps - 2] {
            let c = &c[from_step * nb * hidden..];
            let loss = |p: &[f32], x: &[f32]| {
                let mut cache = GruCache::default();
                gru.forward(p.into(), x, nb, steps, &mut cache);
                weighted_sum(&cache.output()[from_step * nb * hidden..], c)
            };
            let mut cache = GruCache::default();
            gru.forward(store.as_slice().into(), &x, nb, steps, &mut cache);
            let mut g = vec![0.0; store.len()];
            let mut dx = vec![0.0; x.len()];
            let d_out = OutputGrad { from_step, d: c };
            gru.backward(store.as_slice(), &mut cache, d_out, &mut g, Some(&mut dx));
            check_param_grad(&store, &g, |p| loss(p, &x), None);
            check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
        }
        assert_eq!(store.specs()[4].name(), "gru.weight_ih_l1");
    }

    #[test]
    fn one_step_matches_the_gate_equations() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let mut store = ParamStore::new();
        let gru = Gru::new(&mut store, &mut rng, "", (1, 1, 1));
        // W_ih = [a_r, a_z, a_n], W_hh unused at t = 0 (h = 0) apart from its bias.
        let set = |s: &mut ParamStore, name: &str, v: [f32; 3]| {
            s.get_mut(name).unwrap().copy_from_slice(&v);
        };
        set(&mut store, "weight_ih_l0", [0.5, -1.0, 2.0]);
        set(&mut store, "bias_ih_l0", [0.1, 0.2, 0.3]);
        set(&mut store, "bias_hh_l0", [0.0, 0.0, -0.4]);
        let mut cache = GruCache::default();
        gru.forward(store.as_slice().into(), &[0.7], 1, 1, &mut cache);
        let s = |v: f64| 1.0 / (1.0 + (-v).exp());
        let r = s(0.5 * 0.7 + 0.1);
        let z = s(-0.7 + 0.2);
        let n = (2.0 * 0.7 + 0.3 + r * -0.4).tanh();
        let want = (1.0 - z) * n;
        assert!((f64::from(cache.output()[0]) - want).abs() < 1e-6);
    }
}
