//! Layer normalisation over the last dimension (PyTorch's `nn.LayerNorm`, biased variance).

use rand_chacha::ChaCha8Rng;

use super::init::Init;
use super::kernels::{dot, sum};
use super::linear::split_weight_bias;
use super::params::{ParamId, ParamStore, Weights};

/// What the backward pass needs from the forward pass: the normalised input and 1/σ per row.
#[derive(Clone, Debug, Default)]
pub struct LayerNormCache {
    xhat: Vec<f32>,
    rstd: Vec<f32>,
}

/// `y = (x − mean) / √(var + eps) · γ + β` per row, with `<name>.weight` = γ (ones) and
/// `<name>.bias` = β (zeros).
#[derive(Clone, Debug)]
pub struct LayerNorm {
    gamma: ParamId,
    beta: ParamId,
    d: usize,
    eps: f32,
}

impl LayerNorm {
    /// Registers γ and β (width `d`) in `store`.
    pub(crate) fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        name: &str,
        d: usize,
        eps: f32,
    ) -> Self {
        let gamma = store.add(format!("{name}.weight"), &[d], Init::Ones, rng);
        let beta = store.add(format!("{name}.bias"), &[d], Init::Zeros, rng);
        Self {
            gamma,
            beta,
            d,
            eps,
        }
    }

    /// Normalises `n` rows of `x` into `y`, keeping what the backward pass needs in `cache`.
    pub fn forward(
        &self,
        p: Weights<'_>,
        x: &[f32],
        n: usize,
        y: &mut [f32],
        cache: &mut LayerNormCache,
    ) {
        let d = self.d;
        let (gamma, beta) = (&p[self.gamma.range()], &p[self.beta.range()]);
        cache.xhat.resize(n * d, 0.0);
        cache.rstd.resize(n, 0.0);
        let inv_d = 1.0 / d as f32;
        let rows = x[..n * d]
            .chunks_exact(d)
            .zip(y[..n * d].chunks_exact_mut(d))
            .zip(cache.xhat.chunks_exact_mut(d))
            .zip(cache.rstd.iter_mut());
        for (((xr, yr), hr), rstd) in rows {
            let mean = sum(xr) * inv_d;
            for (h, &v) in hr.iter_mut().zip(xr) {
                *h = v - mean;
            }
            let var = dot(hr, hr) * inv_d;
            let r = 1.0 / (var + self.eps).sqrt();
            *rstd = r;
            for (((yv, h), &gv), &bv) in yr.iter_mut().zip(hr.iter_mut()).zip(gamma).zip(beta) {
                *h *= r;
                *yv = *h * gv + bv;
            }
        }
    }

    /// Backward: accumulates dγ, dβ into `g` and writes the input gradient into `dx`.
    pub fn backward(
        &self,
        p: &[f32],
        dy: &[f32],
        n: usize,
        cache: &LayerNormCache,
        g: &mut [f32],
        dx: &mut [f32],
    ) {
        let d = self.d;
        let gamma = &p[self.gamma.range()];
        let (dgamma, dbeta) = split_weight_bias(g, self.gamma, Some(self.beta));
        let Some(dbeta) = dbeta else { return };
        let inv_d = 1.0 / d as f32;
        let rows = dy[..n * d]
            .chunks_exact(d)
            .zip(dx[..n * d].chunks_exact_mut(d))
            .zip(cache.xhat.chunks_exact(d))
            .zip(&cache.rstd);
        for (((dyr, dxr), hr), &r) in rows {
            // dx̂ = dy·γ, kept in dx until the final formula overwrites it.
            for ((o, &v), &gv) in dxr.iter_mut().zip(dyr).zip(gamma) {
                *o = v * gv;
            }
            let mean_dxhat = sum(dxr) * inv_d;
            let mean_dxhat_xhat = dot(dxr, hr) * inv_d;
            for (o, &h) in dxr.iter_mut().zip(hr) {
                *o = r * (*o - mean_dxhat - h * mean_dxhat_xhat);
            }
            for (((dg, db), &v), &h) in dgamma.iter_mut().zip(dbeta.iter_mut()).zip(dyr).zip(hr) {
                *dg += v * h;
                *db += v;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    fn setup() -> (ParamStore, LayerNorm, ChaCha8Rng) {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut store = ParamStore::new();
        let ln = LayerNorm::new(&mut store, &mut rng, "norm", 6, 1e-5);
        // Non-trivial γ, β so their gradients and their effect on dx are exercised.
        let gb = random_vec(&mut rng, 12, 1.0);
        let flat = store.as_mut_slice();
        for (i, v) in flat.iter_mut().enumerate() {
            *v += gb[i];
        }
        (store, ln, rng)
    }

    #[test]
    fn output_rows_have_zero_mean_and_unit_variance_before_the_affine_part() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let ln = LayerNorm::new(&mut store, &mut rng, "norm", 8, 1e-5);
        let x = random_vec(&mut rng, 16, 3.0);
        let mut y = vec![0.0; 16];
        let mut cache = LayerNormCache::default();
        ln.forward(store.as_slice().into(), &x, 2, &mut y, &mut cache);
        for row in y.chunks(8) {
            let mean: f32 = row.iter().sum::<f32>() / 8.0;
            let var: f32 = row.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / 8.0;
            assert!(
                mean.abs() < 1e-6 && (var - 1.0).abs() < 1e-4,
                "{mean} {var}"
            );
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let (store, ln, mut rng) = setup();
        let n = 3;
        let x = random_vec(&mut rng, n * 6, 2.0);
        let c = random_vec(&mut rng, n * 6, 1.0);
        let loss = |p: &[f32], x: &[f32]| {
            let mut y = vec![0.0; n * 6];
            ln.forward(p.into(), x, n, &mut y, &mut LayerNormCache::default());
            y.iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a) * f64::from(b))
                .sum::<f64>()
        };
        let mut cache = LayerNormCache::default();
        let mut y = vec![0.0; n * 6];
        ln.forward(store.as_slice().into(), &x, n, &mut y, &mut cache);
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; n * 6];
        ln.backward(store.as_slice(), &c, n, &cache, &mut g, &mut dx);
        check_param_grad(&store, &g, |p| loss(p, &x), None);
        check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
    }
}
