//! PyTorch's `nn.TransformerEncoderLayer` with `norm_first = False` (post-norm), ReLU, no
//! dropout: `x₁ = LN₁(x + SelfAttn(x))`, `y = LN₂(x₁ + FF(x₁))`.

use rand_chacha::ChaCha8Rng;

use super::attention::{AttentionCache, AttentionScratch, AttnShape, MultiheadAttention};
use super::feed_forward::FeedForward;
use super::kernels::add_assign;
use super::layer_norm::{LayerNorm, LayerNormCache};
use super::params::{ParamStore, Weights};

/// Temporaries shared by the transformer layers' forward and backward passes.
#[derive(Clone, Debug, Default)]
pub struct LayerScratch {
    pub(crate) attn: AttentionScratch,
    /// A residual sum (forward) or its gradient (backward).
    pub(crate) sum: Vec<f32>,
    /// The gradient of an intermediate layer output (backward).
    pub(crate) mid: Vec<f32>,
    /// The gradient of the feed-forward hidden layer (backward).
    pub(crate) hidden: Vec<f32>,
}

impl LayerScratch {
    pub(crate) fn reserve(&mut self, rows: usize, d: usize) {
        self.sum.resize(rows * d, 0.0);
        self.mid.resize(rows * d, 0.0);
    }
}

/// What an encoder layer's backward pass needs from its forward pass; `out` is its output.
#[derive(Clone, Debug, Default)]
pub struct EncoderLayerCache {
    attn: AttentionCache,
    norm1: LayerNormCache,
    x1: Vec<f32>,
    hidden: Vec<f32>,
    norm2: LayerNormCache,
    /// The layer's output.
    pub(crate) out: Vec<f32>,
}

/// One post-norm encoder layer, tensors named `<prefix>self_attn.*`, `linear1/2`, `norm1/2`.
#[derive(Clone, Debug)]
pub struct EncoderLayer {
    self_attn: MultiheadAttention,
    ff: FeedForward,
    norm1: LayerNorm,
    norm2: LayerNorm,
    d: usize,
}

impl EncoderLayer {
    /// Registers the layer's tensors in PyTorch's `state_dict` order.
    pub(crate) fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        prefix: &str,
        (d, heads, ff, eps): (usize, usize, usize, f32),
    ) -> Self {
        let self_attn =
            MultiheadAttention::new(store, rng, &format!("{prefix}self_attn"), d, heads);
        let ff = FeedForward::new(store, rng, prefix, d, ff);
        let norm1 = LayerNorm::new(store, rng, &format!("{prefix}norm1"), d, eps);
        let norm2 = LayerNorm::new(store, rng, &format!("{prefix}norm2"), d, eps);
        Self {
            self_attn,
            ff,
            norm1,
            norm2,
            d,
        }
    }

    /// Runs the layer on `nb` windows of `len` tokens (rows of `x`); the output is `cache.out`.
    pub(crate) fn forward(
        &self,
        p: Weights<'_>,
        x: &[f32],
        nb: usize,
        len: usize,
        cache: &mut EncoderLayerCache,
        s: &mut LayerScratch,
    ) {
        let n = nb * len;
        let d = self.d;
        s.reserve(n, d);
        cache.x1.resize(n * d, 0.0);
        cache.out.resize(n * d, 0.0);
        let shape = AttnShape {
            nb,
            lq: len,
            lk: len,
            causal: false,
        };
        let sum = &mut s.sum[..n * d];
        self.self_attn
            .forward_self(p, x, shape, &mut cache.attn, &mut s.attn, sum);
        add_assign(sum, &x[..n * d]);
        self.norm1
            .forward(p, sum, n, &mut cache.x1, &mut cache.norm1);
        self.ff.forward(p, &cache.x1, n, &mut cache.hidden, sum);
        add_assign(sum, &cache.x1);
        self.norm2
            .forward(p, sum, n, &mut cache.out, &mut cache.norm2);
    }

    /// Backward: from `d_out` (gradient of `cache.out`) to `dx` (written), accumulating parameter
    /// gradients into `g`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn backward(
        &self,
        p: &[f32],
        x: &[f32],
        nb: usize,
        len: usize,
        cache: &EncoderLayerCache,
        d_out: &[f32],
        g: &mut [f32],
        s: &mut LayerScratch,
        dx: &mut [f32],
    ) {
        let n = nb * len;
        let d = self.d;
        s.reserve(n, d);
        let shape = AttnShape {
            nb,
            lq: len,
            lk: len,
            causal: false,
        };
        let LayerScratch {
            attn,
            sum,
            mid,
            hidden,
        } = s;
        let (d_sum, d_x1) = (&mut sum[..n * d], &mut mid[..n * d]);
        self.norm2.backward(p, d_out, n, &cache.norm2, g, d_sum);
        self.ff
            .backward(p, &cache.x1, &cache.hidden, d_sum, n, g, hidden, d_x1);
        add_assign(d_x1, d_sum);
        self.norm1.backward(p, d_x1, n, &cache.norm1, g, d_sum);
        self.self_attn
            .backward_self(p, x, shape, &cache.attn, d_sum, g, attn, dx);
        add_assign(&mut dx[..n * d], d_sum);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    const D: usize = 8;
    const DIMS: (usize, usize, usize, f32) = (D, 2, 12, 1e-5);

    fn weighted_sum(y: &[f32], c: &[f32]) -> f64 {
        y.iter()
            .zip(c)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum()
    }

    #[test]
    fn encoder_layer_gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut store = ParamStore::new();
        let layer = EncoderLayer::new(&mut store, &mut rng, "", DIMS);
        let noise = random_vec(&mut rng, store.len(), 0.2);
        for (v, e) in store.as_mut_slice().iter_mut().zip(noise) {
            *v += e;
        }
        let (nb, len) = (2, 3);
        let n = nb * len;
        let x = random_vec(&mut rng, n * D, 1.0);
        let c = random_vec(&mut rng, n * D, 1.0);
        let loss = |p: &[f32], x: &[f32]| {
            let mut cache = EncoderLayerCache::default();
            layer.forward(
                p.into(),
                x,
                nb,
                len,
                &mut cache,
                &mut LayerScratch::default(),
            );
            weighted_sum(&cache.out, &c)
        };
        let p = store.as_slice();
        let mut cache = EncoderLayerCache::default();
        let mut s = LayerScratch::default();
        layer.forward(p.into(), &x, nb, len, &mut cache, &mut s);
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; n * D];
        layer.backward(p, &x, nb, len, &cache, &c, &mut g, &mut s, &mut dx);
        check_param_grad(&store, &g, |p| loss(p, &x), None);
        check_input_grad(&x, &dx, |x| loss(p, x));
    }
}
