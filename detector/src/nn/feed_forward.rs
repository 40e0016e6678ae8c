//! The transformer's position-wise feed-forward block: `linear2(relu(linear1(x)))`.

use rand_chacha::ChaCha8Rng;

use super::init::Init;
use super::linear::Linear;
use super::params::{ParamStore, Weights};

/// `y = W₂·relu(W₁·x + b₁) + b₂`, with PyTorch's names `<prefix>linear1` and `<prefix>linear2`.
#[derive(Clone, Debug)]
pub struct FeedForward {
    linear1: Linear,
    linear2: Linear,
}

impl FeedForward {
    /// Registers the two layers with `nn.Transformer`'s initialisation (Xavier-uniform weights,
    /// `nn.Linear`'s default biases). `prefix` ends with a dot or is empty.
    pub(crate) fn new(
        store: &mut ParamStore,
        rng: &mut ChaCha8Rng,
        prefix: &str,
        d: usize,
        ff: usize,
    ) -> Self {
        let linear1 = Linear::new(
            store,
            rng,
            &format!("{prefix}linear1"),
            (d, ff),
            Init::xavier_uniform(d, ff),
            Some(Init::linear_default(d)),
        );
        let linear2 = Linear::new(
            store,
            rng,
            &format!("{prefix}linear2"),
            (ff, d),
            Init::xavier_uniform(ff, d),
            Some(Init::linear_default(ff)),
        );
        Self { linear1, linear2 }
    }

    /// The hidden width.
    pub fn ff(&self) -> usize {
        self.linear1.d_out()
    }

    /// `y ← FF(x)` for `n` rows; `hidden` keeps relu(W₁·x + b₁) (`n × ff`) for the backward pass.
    pub fn forward(
        &self,
        p: Weights<'_>,
        x: &[f32],
        n: usize,
        hidden: &mut Vec<f32>,
        y: &mut [f32],
    ) {
        hidden.resize(n * self.ff(), 0.0);
        self.linear1.forward(p, x, n, hidden);
        for v in hidden.iter_mut() {
            *v = v.max(0.0);
        }
        self.linear2.forward(p, hidden, n, y);
    }

    /// Backward: accumulates parameter gradients into `g`, writes the input gradient into `dx`.
    /// `d_hidden` is scratch.
    #[allow(clippy::too_many_arguments)]
    pub fn backward(
        &self,
        p: &[f32],
        x: &[f32],
        hidden: &[f32],
        dy: &[f32],
        n: usize,
        g: &mut [f32],
        d_hidden: &mut Vec<f32>,
        dx: &mut [f32],
    ) {
        d_hidden.resize(n * self.ff(), 0.0);
        self.linear2
            .backward(p, hidden, dy, n, g, Some((d_hidden, false)));
        // A select, not a conditional store, so the loop vectorises.
        for (dh, &h) in d_hidden.iter_mut().zip(hidden) {
            *dh = if h > 0.0 { *dh } else { 0.0 };
        }
        self.linear1
            .backward(p, x, d_hidden, n, g, Some((dx, false)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::gradcheck::{check_input_grad, check_param_grad, random_vec};
    use rand::SeedableRng;

    #[test]
    fn gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(8);
        let mut store = ParamStore::new();
        let (d, ff, n) = (4, 6, 3);
        let block = FeedForward::new(&mut store, &mut rng, "", d, ff);
        let x = random_vec(&mut rng, n * d, 1.0);
        let c = random_vec(&mut rng, n * d, 1.0);
        let loss = |p: &[f32], x: &[f32]| {
            let mut y = vec![0.0; n * d];
            block.forward(p.into(), x, n, &mut Vec::new(), &mut y);
            y.iter()
                .zip(&c)
                .map(|(&a, &b)| f64::from(a) * f64::from(b))
                .sum::<f64>()
        };
        let mut hidden = Vec::new();
        let mut y = vec![0.0; n * d];
        block.forward(store.as_slice().into(), &x, n, &mut hidden, &mut y);
        assert!(hidden.contains(&0.0) && hidden.iter().any(|&h| h > 0.0));
        let mut g = vec![0.0; store.len()];
        let mut dx = vec![0.0; n * d];
        let mut scratch = Vec::new();
        block.backward(
            store.as_slice(),
            &x,
            &hidden,
            &c,
            n,
            &mut g,
            &mut scratch,
            &mut dx,
        );
        check_param_grad(&store, &g, |p| loss(p, &x), None);
        check_input_grad(&x, &dx, |x| loss(store.as_slice(), x));
        assert_eq!(store.specs()[0].name(), "linear1.weight");
    }
}
