//! Multi-head scaled dot-product attention (PyTorch's `nn.MultiheadAttention`, batch first), as
//! self-attention (optionally causal) and as cross-attention, forward and backward.
//!
//! Tensors are named as PyTorch names them: a packed `in_proj_weight` `[3D, D]` holding the query,
//! key and value projections in that order, `in_proj_bias` `[3D]`, and `out_proj`. Sequences of
//! `nb` windows are stored window after window, one row per token.

use rand_chacha::ChaCha8Rng;

pub(crate) use super::attention_core::AttnShape;
use super::attention_core::{self, CoreScratch, Heads, Qkv, QkvGrad};
use super::init::Init;
use super::linear::{Linear, WeightRef, affine_backward, affine_forward, split_weight_bias};
use super::params::{ParamId, ParamStore, Weights};

/// Per-call temporaries of the attention layers (reused across calls).
#[derive(Clone, Debug, Default)]
pub struct AttentionScratch {
    core: CoreScratch,
    d_ctx: Vec<f32>,
    d_q: Vec<f32>,
    d_kv: Vec<f32>,
}

/// What the backward pass needs from the forward pass.
#[derive(Clone, Debug, Default)]
pub struct AttentionCache {
    /// Packed `[n, 3D]` projections (self) or the queries `[nq, D]` (cross).
    q: Vec<f32>,
    /// Keys and values `[nk, 2D]` (cross only).
    kv: Vec<f32>,
    /// Attention weights, `[nb, heads, lq, lk]`.
    probs: Vec<f32>,
    /// Heads' outputs concatenated, `[nq, D]` (the out-projection's input).
    ctx: Vec<f32>,
}

/// Multi-head attention with `heads` heads over width `d`.
#[derive(Clone, Debug)]
pub struct MultiheadAttention {
    in_weight: ParamId,
    in_bias: ParamId,
    out_proj: Linear,
    d: usize,
    heads: usize,
}

impl MultiheadAttention {
    /// Registers `<name>.in_proj_weight`, `<name>.in_proj_bias`, `<name>.out_proj.{weight,bias}`
    /// with `nn.Transformer`'s initialisation: Xavier-uniform matrices, zero biases.
    pub(crate) fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        name: &str,
        d: usize,
        heads: usize,
    ) -> Self {
        let in_weight = store.add(
            format!("{name}.in_proj_weight"),
            &[3 * d, d],
            Init::xavier_uniform(d, 3 * d),
            rng,
        );
        let in_bias = store.add(format!("{name}.in_proj_bias"), &[3 * d], Init::Zeros, rng);
        let out_proj = Linear::new(
            store,
            rng,
            &format!("{name}.out_proj"),
            (d, d),
            Init::xavier_uniform(d, d),
            Some(Init::Zeros),
        );
        Self {
            in_weight,
            in_bias,
            out_proj,
            d,
            heads,
        }
    }

    fn heads(&self) -> Heads {
        Heads {
            d: self.d,
            heads: self.heads,
        }
    }

    fn core_forward(
        &self,
        qkv: Qkv<'_>,
        shape: AttnShape,
        probs: &mut Vec<f32>,
        ctx: &mut Vec<f32>,
        scratch: &mut CoreScratch,
    ) {
        probs.resize(shape.nb * self.heads * shape.lq * shape.lk, 0.0);
        ctx.resize(shape.nb * shape.lq * self.d, 0.0);
        attention_core::forward(self.heads(), qkv, shape, probs, ctx, scratch);
    }

    fn core_backward(
        &self,
        qkv: Qkv<'_>,
        shape: AttnShape,
        probs: &[f32],
        d_ctx: &[f32],
        grad: QkvGrad<'_>,
        scratch: &mut CoreScratch,
    ) {
        attention_core::backward(self.heads(), qkv, shape, probs, d_ctx, grad, scratch);
    }

    /// Self-attention over `shape.nb` windows of `shape.lq` tokens: `y ← Attn(x, x, x)`.
    pub(crate) fn forward_self(
        &self,
        p: Weights<'_>,
        x: &[f32],
        shape: AttnShape,
        cache: &mut AttentionCache,
        scratch: &mut AttentionScratch,
        y: &mut [f32],
    ) {
        let (d, n) = (self.d, shape.nb * shape.lq);
        cache.q.resize(n * 3 * d, 0.0);
        let w = WeightRef {
            w: &p[self.in_weight.range()],
            wt: p.transposed(self.in_weight).map(|t| (t, 3 * d)),
        };
        affine_forward(
            w,
            Some(&p[self.in_bias.range()]),
            d,
            3 * d,
            x,
            n,
            &mut cache.q,
        );
        let AttentionCache { q, probs, ctx, .. } = cache;
        self.core_forward(Qkv::Packed(q), shape, probs, ctx, &mut scratch.core);
        self.out_proj.forward(p, &cache.ctx, n, y);
    }

    /// Cross-attention of `shape.lq` queries per window (rows of `x`) to `shape.lk` memory tokens
    /// per window (rows of `mem`): `y ← Attn(x, mem, mem)`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn forward_cross(
        &self,
        p: Weights<'_>,
        x: &[f32],
        mem: &[f32],
        shape: AttnShape,
        cache: &mut AttentionCache,
        scratch: &mut AttentionScratch,
        y: &mut [f32],
    ) {
        let d = self.d;
        let (nq, nk) = (shape.nb * shape.lq, shape.nb * shape.lk);
        let (w, b) = (&p[self.in_weight.range()], &p[self.in_bias.range()]);
        // Wᵀ is D × 3D: its first D columns project the queries, the rest the keys and values.
        let wt = p.transposed(self.in_weight);
        let w_q = WeightRef {
            w: &w[..d * d],
            wt: wt.map(|t| (t, 3 * d)),
        };
        let w_kv = WeightRef {
            w: &w[d * d..],
            wt: wt.map(|t| (&t[d..], 3 * d)),
        };
        cache.q.resize(nq * d, 0.0);
        cache.kv.resize(nk * 2 * d, 0.0);
        affine_forward(w_q, Some(&b[..d]), d, d, x, nq, &mut cache.q);
        affine_forward(w_kv, Some(&b[d..]), d, 2 * d, mem, nk, &mut cache.kv);
        let AttentionCache { q, kv, probs, ctx } = cache;
        self.core_forward(Qkv::Split { q, kv }, shape, probs, ctx, &mut scratch.core);
        self.out_proj.forward(p, &cache.ctx, nq, y);
    }

    /// Backward of [`Self::forward_self`]: accumulates parameter gradients into `g` and writes the
    /// input gradient into `dx`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn backward_self(
        &self,
        p: &[f32],
        x: &[f32],
        shape: AttnShape,
        cache: &AttentionCache,
        dy: &[f32],
        g: &mut [f32],
        scratch: &mut AttentionScratch,
        dx: &mut [f32],
    ) {
        let (d, n) = (self.d, shape.nb * shape.lq);
        let mut d_ctx = std::mem::take(&mut scratch.d_ctx);
        let mut d_qkv = std::mem::take(&mut scratch.d_q);
        d_ctx.resize(n * d, 0.0);
        d_qkv.resize(n * 3 * d, 0.0);
        self.out_proj
            .backward(p, &cache.ctx, dy, n, g, Some((&mut d_ctx, false)));
        self.core_backward(
            Qkv::Packed(&cache.q),
            shape,
            &cache.probs,
            &d_ctx,
            QkvGrad::Packed(&mut d_qkv),
            &mut scratch.core,
        );
        let (dw, db) = split_weight_bias(g, self.in_weight, Some(self.in_bias));
        affine_backward(
            &p[self.in_weight.range()],
            d,
            3 * d,
            x,
            &d_qkv,
            n,
            dw,
            db,
            Some((dx, false)),
        );
        scratch.d_ctx = d_ctx;
        scratch.d_q = d_qkv;
    }

    /// Backward of [`Self::forward_cross`]: accumulates parameter gradients into `g`, writes the
    /// query-side input gradient into `dx` and adds the memory gradient onto `d_mem`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn backward_cross(
        &self,
        p: &[f32],
        x: &[f32],
        mem: &[f32],
        shape: AttnShape,
        cache: &AttentionCache,
        dy: &[f32],
        g: &mut [f32],
        scratch: &mut AttentionScratch,
        dx: &mut [f32],
        d_mem: &mut [f32],
    ) {
        let d = self.d;
        let (nq, nk) = (shape.nb * shape.lq, shape.nb * shape.lk);
        let mut d_ctx = std::mem::take(&mut scratch.d_ctx);
        let mut d_q = std::mem::take(&mut scratch.d_q);
        let mut d_kv = std::mem::take(&mut scratch.d_kv);
        d_ctx.resize(nq * d, 0.0);
        d_q.resize(nq * d, 0.0);
        d_kv.resize(nk * 2 * d, 0.0);
        self.out_proj
            .backward(p, &cache.ctx, dy, nq, g, Some((&mut d_ctx, false)));
        self.core_backward(
            Qkv::Split {
                q: &cache.q,
                kv: &cache.kv,
            },
            shape,
            &cache.probs,
            &d_ctx,
            QkvGrad::Split {
                q: &mut d_q,
                kv: &mut d_kv,
            },
            &mut scratch.core,
        );
        let w = &p[self.in_weight.range()];
        let (dw, db) = split_weight_bias(g, self.in_weight, Some(self.in_bias));
        let Some(db) = db else { return };
        let (dw_q, dw_kv) = dw.split_at_mut(d * d);
        let (db_q, db_kv) = db.split_at_mut(d);
        affine_backward(
            &w[..d * d],
            d,
            d,
            x,
            &d_q,
            nq,
            dw_q,
            Some(db_q),
            Some((dx, false)),
        );
        affine_backward(
            &w[d * d..],
            d,
            2 * d,
            mem,
            &d_kv,
            nk,
            dw_kv,
            Some(db_kv),
            Some((d_mem, true)),
        );
        scratch.d_ctx = d_ctx;
        scratch.d_q = d_q;
        scratch.d_kv = d_kv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    const D: usize = 8;
    const HEADS: usize = 2;

    fn setup(seed: u64) -> (ParamStore, MultiheadAttention, ChaCha8Rng) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let attn = MultiheadAttention::new(&mut store, &mut rng, "attn", D, HEADS);
        // Non-zero biases, so that their gradients are exercised.
        let noise = random_vec(&mut rng, store.len(), 0.2);
        for (v, e) in store.as_mut_slice().iter_mut().zip(noise) {
            *v += e;
        }
        (store, attn, rng)
    }

    fn weighted_sum(y: &[f32], c: &[f32]) -> f64 {
        y.iter()
            .zip(c)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum()
    }

    fn check_self(causal: bool) {
        let (store, attn, mut rng) = setup(if causal { 4 } else { 3 });
        let shape = AttnShape {
            nb: 2,
            lq: 4,
            lk: 4,
            causal,
        };
        let n = shape.nb * shape.lq;
        let x = random_vec(&mut rng, n * D, 1.0);
        let c = random_vec(&mut rng, n * D, 1.0);
        let loss = |p: &[f32], x: &[f32]| {
            let mut y = vec![0.0; n * D];
            let (mut cache, mut s) = Default::default();
            attn.forward_self(p.into(), x, shape, &mut cache, &mut s, &mut y);
            weighted_sum(&y, &c)
        };
        let (mut cache, mut s) = (AttentionCache::default(), AttentionScratch::default());
        let mut y = vec![0.0; n * D];
        attn.forward_self(
            store.as_slice().into(),
            &x,
            shape,
            &mut cache,
            &mut s,
            &mut y,
        );
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; n * D];
        attn.backward_self(
            store.as_slice(),
            &x,
            shape,
            &cache,
            &c,
            &mut g,
            &mut s,
            &mut dx,
        );
        check_param_grad(&store, &g, |p| loss(p, &x), None);
        check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
    }

    #[test]
    fn self_attention_gradients_match_finite_differences() {
        check_self(false);
    }

    #[test]
    fn causal_self_attention_gradients_match_finite_differences() {
        check_self(true);
    }

    #[test]
    fn cross_attention_gradients_match_finite_differences() {
        let (store, attn, mut rng) = setup(5);
        let shape = AttnShape {
            nb: 2,
            lq: 3,
            lk: 5,
            causal: false,
        };
        let (nq, nk) = (shape.nb * shape.lq, shape.nb * shape.lk);
        let x = random_vec(&mut rng, nq * D, 1.0);
        let mem = random_vec(&mut rng, nk * D, 1.0);
        let c = random_vec(&mut rng, nq * D, 1.0);
        let loss = |p: &[f32], x: &[f32], mem: &[f32]| {
            let mut y = vec![0.0; nq * D];
            let (mut cache, mut s) = Default::default();
            attn.forward_cross(p.into(), x, mem, shape, &mut cache, &mut s, &mut y);
            weighted_sum(&y, &c)
        };
        let (mut cache, mut s) = (AttentionCache::default(), AttentionScratch::default());
        let mut y = vec![0.0; nq * D];
        let p = store.as_slice();
        attn.forward_cross(p.into(), &x, &mem, shape, &mut cache, &mut s, &mut y);
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; nq * D];
        // The memory gradient is added onto what is there.
        let mut d_mem = vec![0.5; nk * D];
        attn.backward_cross(
            p, &x, &mem, shape, &cache, &c, &mut g, &mut s, &mut dx, &mut d_mem,
        );
        for v in &mut d_mem {
            *v -= 0.5;
        }
        check_param_grad(&store, &g, |p| loss(p, &x, &mem), None);
        check_input_grad(&x, &dx, |x| loss(p, x, &mem));
        check_input_grad(&mem, &d_mem, |mem| loss(p, &x, mem));
    }

    #[test]
    fn causal_weights_are_zero_above_the_diagonal_and_rows_sum_to_one() {
        let (store, attn, mut rng) = setup(6);
        let shape = AttnShape {
            nb: 1,
            lq: 3,
            lk: 3,
            causal: true,
        };
        let x = random_vec(&mut rng, 3 * D, 1.0);
        let (mut cache, mut s) = (AttentionCache::default(), AttentionScratch::default());
        let mut y = vec![0.0; 3 * D];
        attn.forward_self(
            store.as_slice().into(),
            &x,
            shape,
            &mut cache,
            &mut s,
            &mut y,
        );
        for h in 0..HEADS {
            for i in 0..3 {
                let row = &cache.probs[(h * 3 + i) * 3..][..3];
                assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-6);
                assert!(row[i + 1..].iter().all(|&v| v == 0.0));
            }
        }
        // The first query sees only itself, so its context is its own value row.
        let v0 = &cache.q[2 * D..3 * D];
        assert_eq!(&cache.ctx[..D], v0);
    }
}
