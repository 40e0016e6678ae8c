//! PyTorch's `nn.TransformerDecoderLayer` with `norm_first = False` (post-norm), ReLU, no dropout:
//! `t₁ = LN₁(t + CausalSelfAttn(t))`, `t₂ = LN₂(t₁ + CrossAttn(t₁, mem))`, `y = LN₃(t₂ + FF(t₂))`.

use rand_chacha::ChaCha8Rng;

use super::attention::{AttentionCache, AttnShape, MultiheadAttention};
use super::encoder_layer::LayerScratch;
use super::feed_forward::FeedForward;
use super::kernels::add_assign;
use super::layer_norm::{LayerNorm, LayerNormCache};
use super::params::{ParamStore, Weights};

/// What a decoder layer's backward pass needs from its forward pass; `out` is its output.
#[derive(Clone, Debug, Default)]
pub struct DecoderLayerCache {
    self_attn: AttentionCache,
    norm1: LayerNormCache,
    t1: Vec<f32>,
    cross_attn: AttentionCache,
    norm2: LayerNormCache,
    t2: Vec<f32>,
    hidden: Vec<f32>,
    norm3: LayerNormCache,
    /// The layer's output.
    pub(crate) out: Vec<f32>,
}

/// Token counts of one decoder call: `nb` windows of `lq` queries attending to `lk` memory tokens.
#[derive(Clone, Copy, Debug)]
pub(crate) struct DecoderShape {
    pub nb: usize,
    pub lq: usize,
    pub lk: usize,
}

impl DecoderShape {
    fn self_attn(self) -> AttnShape {
        AttnShape {
            nb: self.nb,
            lq: self.lq,
            lk: self.lq,
            causal: true,
        }
    }

    fn cross_attn(self) -> AttnShape {
        AttnShape {
            nb: self.nb,
            lq: self.lq,
            lk: self.lk,
            causal: false,
        }
    }
}

/// One post-norm decoder layer, tensors named `<prefix>self_attn.*`, `multihead_attn.*`,
/// `linear1/2`, `norm1/2/3`.
#[derive(Clone, Debug)]
pub struct DecoderLayer {
    self_attn: MultiheadAttention,
    cross_attn: MultiheadAttention,
    ff: FeedForward,
    norm1: LayerNorm,
    norm2: LayerNorm,
    norm3: LayerNorm,
    d: usize,
}

impl DecoderLayer {
    /// Registers the layer's tensors in PyTorch's `state_dict` order.
    pub(crate) fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        prefix: &str,
        (d, heads, ff, eps): (usize, usize, usize, f32),
    ) -> Self {
        let self_attn =
            MultiheadAttention::new(store, rng, &format!("{prefix}self_attn"), d, heads);
        let cross_attn =
            MultiheadAttention::new(store, rng, &format!("{prefix}multihead_attn"), d, heads);
        let ff = FeedForward::new(store, rng, prefix, d, ff);
        let norm1 = LayerNorm::new(store, rng, &format!("{prefix}norm1"), d, eps);
        let norm2 = LayerNorm::new(store, rng, &format!("{prefix}norm2"), d, eps);
        let norm3 = LayerNorm::new(store, rng, &format!("{prefix}norm3"), d, eps);
        Self {
            self_attn,
            cross_attn,
            ff,
            norm1,
            norm2,
            norm3,
            d,
        }
    }

    /// Runs the layer on the queries `t` (`nb·lq` rows) against the memory `mem` (`nb·lk` rows);
    /// the output is `cache.out`.
    pub(crate) fn forward(
        &self,
        p: Weights<'_>,
        t: &[f32],
        mem: &[f32],
        shape: DecoderShape,
        cache: &mut DecoderLayerCache,
        s: &mut LayerScratch,
    ) {
        let n = shape.nb * shape.lq;
        let d = self.d;
        s.reserve(n, d);
        cache.t1.resize(n * d, 0.0);
        cache.t2.resize(n * d, 0.0);
        cache.out.resize(n * d, 0.0);
        let sum = &mut s.sum[..n * d];
        self.self_attn.forward_self(
            p,
            t,
            shape.self_attn(),
            &mut cache.self_attn,
            &mut s.attn,
            sum,
        );
        add_assign(sum, &t[..n * d]);
        self.norm1
            .forward(p, sum, n, &mut cache.t1, &mut cache.norm1);
        self.cross_attn.forward_cross(
            p,
            &cache.t1,
            mem,
            shape.cross_attn(),
            &mut cache.cross_attn,
            &mut s.attn,
            sum,
        );
        add_assign(sum, &cache.t1);
        self.norm2
            .forward(p, sum, n, &mut cache.t2, &mut cache.norm2);
        self.ff.forward(p, &cache.t2, n, &mut cache.hidden, sum);
        add_assign(sum, &cache.t2);
        self.norm3
            .forward(p, sum, n, &mut cache.out, &mut cache.norm3);
    }

    /// Backward: from `d_out` to `dt` (written) and `d_mem` (added onto), accumulating parameter
    /// gradients into `g`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn backward(
        &self,
        p: &[f32],
        t: &[f32],
        mem: &[f32],
        shape: DecoderShape,
        cache: &DecoderLayerCache,
        d_out: &[f32],
        g: &mut [f32],
        s: &mut LayerScratch,
        dt: &mut [f32],
        d_mem: &mut [f32],
    ) {
        let n = shape.nb * shape.lq;
        let d = self.d;
        s.reserve(n, d);
        let LayerScratch {
            attn,
            sum,
            mid,
            hidden,
        } = s;
        let (d_sum, d_mid) = (&mut sum[..n * d], &mut mid[..n * d]);
        // LN₃ and the feed-forward block: d_mid = ∂/∂t₂.
        self.norm3.backward(p, d_out, n, &cache.norm3, g, d_sum);
        self.ff
            .backward(p, &cache.t2, &cache.hidden, d_sum, n, g, hidden, d_mid);
        add_assign(d_mid, d_sum);
        // LN₂ and cross-attention: d_mid = ∂/∂t₁.
        self.norm2.backward(p, d_mid, n, &cache.norm2, g, d_sum);
        self.cross_attn.backward_cross(
            p,
            &cache.t1,
            mem,
            shape.cross_attn(),
            &cache.cross_attn,
            d_sum,
            g,
            attn,
            d_mid,
            d_mem,
        );
        add_assign(d_mid, d_sum);
        // LN₁ and causal self-attention: dt = ∂/∂t.
        self.norm1.backward(p, d_mid, n, &cache.norm1, g, d_sum);
        self.self_attn.backward_self(
            p,
            t,
            shape.self_attn(),
            &cache.self_attn,
            d_sum,
            g,
            attn,
            dt,
        );
        add_assign(&mut dt[..n * d], d_sum);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    const D: usize = 8;
    const DIMS: (usize, usize, usize, f32) = (D, 2, 12, 1e-5);

    fn perturbed(store: &mut ParamStore, rng: &mut ChaCha8Rng) {
        let noise = random_vec(rng, store.len(), 0.2);
        for (v, e) in store.as_mut_slice().iter_mut().zip(noise) {
            *v += e;
        }
    }

    fn weighted_sum(y: &[f32], c: &[f32]) -> f64 {
        y.iter()
            .zip(c)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum()
    }

    #[test]
    fn decoder_layer_gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        let mut store = ParamStore::new();
        let layer = DecoderLayer::new(&mut store, &mut rng, "", DIMS);
        perturbed(&mut store, &mut rng);
        let shape = DecoderShape {
            nb: 2,
            lq: 3,
            lk: 4,
        };
        let (nq, nk) = (shape.nb * shape.lq, shape.nb * shape.lk);
        let t = random_vec(&mut rng, nq * D, 1.0);
        let mem = random_vec(&mut rng, nk * D, 1.0);
        let c = random_vec(&mut rng, nq * D, 1.0);
        let loss = |p: &[f32], t: &[f32], mem: &[f32]| {
            let mut cache = DecoderLayerCache::default();
            layer.forward(
                p.into(),
                t,
                mem,
                shape,
                &mut cache,
                &mut LayerScratch::default(),
            );
            weighted_sum(&cache.out, &c)
        };
        let p = store.as_slice();
        let mut cache = DecoderLayerCache::default();
        let mut s = LayerScratch::default();
        layer.forward(p.into(), &t, &mem, shape, &mut cache, &mut s);
        let mut g = vec![0.0; store.len()];
        let mut dt = vec![0.0; nq * D];
        let mut d_mem = vec![0.0; nk * D];
        layer.backward(
            p, &t, &mem, shape, &cache, &c, &mut g, &mut s, &mut dt, &mut d_mem,
        );
        check_param_grad(&store, &g, |p| loss(p, &t, &mem), None);
        check_input_grad(&t, &dt, |t| loss(p, t, &mem));
        check_input_grad(&mem, &d_mem, |mem| loss(p, &t, mem));
    }
}
