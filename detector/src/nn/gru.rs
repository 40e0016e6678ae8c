//! A multi-layer GRU (PyTorch's `nn.GRU`, batch first, zero initial state), forward and backward
//! through time.
//!
//! Per layer and step, with gates ordered (r, z, n) in the packed weights as PyTorch orders them:
//! `r = σ(W_ir x + b_ir + W_hr h + b_hr)`, `z = σ(W_iz x + b_iz + W_hz h + b_hz)`,
//! `n = tanh(W_in x + b_in + r ⊙ (W_hn h + b_hn))`, `h' = (1 − z) ⊙ n + z ⊙ h`.
//! The input projections of all steps are one matrix product; only the recurrent one is per step.

use rand_chacha::ChaCha8Rng;

use super::init::Init;
use super::linear::{WeightRef, affine_backward, affine_forward, split_weight_bias};
use super::matmul::{MatRef, matmul};
use super::params::{ParamId, ParamStore, Weights};
use super::recurrent::{sigmoid, step_affine, step_rows};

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

/// What one layer's backward pass needs: gate values and the outputs, per token.
#[derive(Clone, Debug, Default)]
struct GruLayerCache {
    /// Input projections plus `b_ih`, `(N, 3H)`.
    gi: Vec<f32>,
    r: Vec<f32>,
    z: Vec<f32>,
    n: Vec<f32>,
    /// `W_hn h + b_hn` of the previous state, `(N, H)`.
    gh_n: Vec<f32>,
    /// The previous state of each token (zeros at t = 0), `(N, H)`.
    h_prev: Vec<f32>,
    /// The layer's output, `(N, H)`.
    h: Vec<f32>,
}

/// Activations of a [`Gru`] forward pass, kept for the backward pass.
#[derive(Clone, Debug, Default)]
pub struct GruCache {
    layers: Vec<GruLayerCache>,
    gh: Vec<f32>,
    d_gi: Vec<f32>,
    d_gh: Vec<f32>,
    d_h: Vec<f32>,
    d_carry: Vec<f32>,
    d_in: Vec<f32>,
}

impl GruCache {
    /// The last layer's outputs `(nb·steps) × hidden` of the last forward pass.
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

    /// Runs `nb` sequences of `steps` tokens (rows of `x`, `d_in` wide) through every layer; the
    /// outputs are [`GruCache::output`].
    pub fn forward(&self, p: Weights<'_>, x: &[f32], nb: usize, steps: usize, c: &mut GruCache) {
        let hd = self.hidden;
        let rows = nb * steps;
        c.layers.resize_with(self.layers.len(), Default::default);
        c.gh.resize(nb * 3 * hd, 0.0);
        for (k, layer) in self.layers.iter().enumerate() {
            let (done, rest) = c.layers.split_at_mut(k);
            let input = done.last().map_or(x, |prev| &prev.h[..]);
            let lc = &mut rest[0];
            for v in [&mut lc.r, &mut lc.z, &mut lc.n, &mut lc.gh_n] {
                v.resize(rows * hd, 0.0);
            }
            lc.h_prev.resize(rows * hd, 0.0);
            lc.h.resize(rows * hd, 0.0);
            lc.gi.resize(rows * 3 * hd, 0.0);
            let w_ih = WeightRef {
                w: &p[layer.w_ih.range()],
                wt: None,
            };
            let b_ih = &p[layer.b_ih.range()];
            affine_forward(
                w_ih,
                Some(b_ih),
                layer.d_in,
                3 * hd,
                input,
                rows,
                &mut lc.gi,
            );
            let (w_hh, b_hh) = (&p[layer.w_hh.range()], &p[layer.b_hh.range()]);
            for t in 0..steps {
                let prev = (t > 0).then(|| step_rows(&lc.h, (nb, steps, t - 1), hd));
                step_affine(&mut c.gh, prev, w_hh, b_hh, nb, hd);
                for b in 0..nb {
                    let row = b * steps + t;
                    let gi = &lc.gi[row * 3 * hd..][..3 * hd];
                    let gh = &c.gh[b * 3 * hd..][..3 * hd];
                    for j in 0..hd {
                        let at = row * hd + j;
                        let h_prev = if t > 0 { lc.h[at - hd] } else { 0.0 };
                        let r = sigmoid(gi[j] + gh[j]);
                        let z = sigmoid(gi[hd + j] + gh[hd + j]);
                        let n = (gi[2 * hd + j] + r * gh[2 * hd + j]).tanh();
                        lc.r[at] = r;
                        lc.z[at] = z;
                        lc.n[at] = n;
                        lc.gh_n[at] = gh[2 * hd + j];
                        lc.h_prev[at] = h_prev;
                        lc.h[at] = (1.0 - z) * n + z * h_prev;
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
        c: &mut GruCache,
        d_out: &[f32],
        g: &mut [f32],
        dx: Option<&mut [f32]>,
    ) {
        let hd = self.hidden;
        let rows = nb * steps;
        let GruCache {
            layers,
            d_gi,
            d_gh,
            d_h,
            d_carry,
            d_in,
            ..
        } = c;
        d_gi.resize(rows * 3 * hd, 0.0);
        d_gh.resize(rows * 3 * hd, 0.0);
        d_carry.resize(2 * nb * hd, 0.0);
        d_h.clear();
        d_h.extend_from_slice(&d_out[..rows * hd]);
        let mut dx = dx;
        for (k, layer) in self.layers.iter().enumerate().rev() {
            let lc = &layers[k];
            let w_hh = &p[layer.w_hh.range()];
            let (carry, back) = d_carry.split_at_mut(nb * hd);
            carry.fill(0.0);
            for t in (0..steps).rev() {
                for b in 0..nb {
                    let row = b * steps + t;
                    for j in 0..hd {
                        let at = row * hd + j;
                        let (r, z, n) = (lc.r[at], lc.z[at], lc.n[at]);
                        let dh = d_h[at] + carry[b * hd + j];
                        let da_n = dh * (1.0 - z) * (1.0 - n * n);
                        let da_z = dh * (lc.h_prev[at] - n) * z * (1.0 - z);
                        let da_r = da_n * lc.gh_n[at] * r * (1.0 - r);
                        let base = row * 3 * hd;
                        d_gi[base + j] = da_r;
                        d_gi[base + hd + j] = da_z;
                        d_gi[base + 2 * hd + j] = da_n;
                        d_gh[base + j] = da_r;
                        d_gh[base + hd + j] = da_z;
                        d_gh[base + 2 * hd + j] = da_n * r;
                        carry[b * hd + j] = dh * z;
                    }
                }
                // The recurrent path: ∂/∂h_{t−1} += ∂/∂(gh_t)·W_hh.
                if t > 0 {
                    let a = step_rows(d_gh, (nb, steps, t), 3 * hd);
                    matmul(back, a, MatRef::new(w_hh, 3 * hd, hd), false);
                    for (cv, &bv) in carry.iter_mut().zip(back.iter()) {
                        *cv += bv;
                    }
                }
            }
            let input = if k == 0 { x } else { &layers[k - 1].h[..] };
            let (dw, db) = split_weight_bias(g, layer.w_hh, Some(layer.b_hh));
            affine_backward(w_hh, hd, 3 * hd, &lc.h_prev, d_gh, rows, dw, db, None);
            let (dw, db) = split_weight_bias(g, layer.w_ih, Some(layer.b_ih));
            let w_ih = &p[layer.w_ih.range()];
            if k > 0 {
                d_in.resize(rows * hd, 0.0);
                let dxk = Some((&mut d_in[..], false));
                affine_backward(w_ih, layer.d_in, 3 * hd, input, d_gi, rows, dw, db, dxk);
                std::mem::swap(d_h, d_in);
            } else {
                let dx0 = dx.take().map(|d| (d, false));
                affine_backward(w_ih, layer.d_in, 3 * hd, input, d_gi, rows, dw, db, dx0);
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
        let loss = |p: &[f32], x: &[f32]| {
            let mut cache = GruCache::default();
            gru.forward(p.into(), x, nb, steps, &mut cache);
            weighted_sum(cache.output(), &c)
        };
        let mut cache = GruCache::default();
        gru.forward(store.as_slice().into(), &x, nb, steps, &mut cache);
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; x.len()];
        gru.backward(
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
