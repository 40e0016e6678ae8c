//! AdamW (Loshchilov & Hutter) with PyTorch's `torch.optim.AdamW` semantics.
//!
//! Per step t (from 1), for every parameter θ with gradient g:
//! `θ ← θ·(1 − lr·λ)`; `m ← m + (1 − β₁)(g − m)`; `v ← β₂v + (1 − β₂)g²`;
//! `θ ← θ − (lr / (1 − β₁ᵗ)) · m / (√v / √(1 − β₂ᵗ) + ε)`.
//! The bias corrections are computed in f64 and the update in f32, in PyTorch's order of
//! operations. Weight decay applies to every parameter, as `AdamW(model.parameters(), ...)` does.

use super::params::{Grads, ParamStore};
use crate::{Error, Result};

/// The AdamW optimiser: hyper-parameters (public) and per-parameter moments (private).
#[derive(Clone, Debug)]
pub struct AdamW {
    /// Learning rate.
    pub lr: f32,
    /// Decay of the first moment (0.9).
    pub beta1: f32,
    /// Decay of the second moment (0.999).
    pub beta2: f32,
    /// Denominator floor (1e-8).
    pub eps: f32,
    /// Decoupled weight decay λ.
    pub weight_decay: f32,
    step: u64,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl AdamW {
    /// AdamW with PyTorch's defaults for β₁, β₂ and ε.
    pub fn new(lr: f32, weight_decay: f32) -> Self {
        Self {
            lr,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay,
            step: 0,
            m: Vec::new(),
            v: Vec::new(),
        }
    }

    /// The number of steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Applies one update to `params` from `grads`. The moments are created on the first step;
    /// a later call with parameters of a different size is refused.
    pub fn step(&mut self, params: &mut ParamStore, grads: &Grads) -> Result<()> {
        let n = params.len();
        if grads.as_slice().len() != n {
            return Err(Error::LayoutMismatch {
                message: format!("{} gradients for {n} parameters", grads.as_slice().len()),
            });
        }
        if self.step == 0 && self.m.is_empty() {
            self.m = vec![0.0; n];
            self.v = vec![0.0; n];
        } else if self.m.len() != n {
            return Err(Error::LayoutMismatch {
                message: format!(
                    "the optimiser holds moments for {} parameters, the model has {n}",
                    self.m.len()
                ),
            });
        }
        self.step += 1;
        let t = self.step as f64;
        let bias1 = 1.0 - f64::from(self.beta1).powf(t);
        let bias2 = 1.0 - f64::from(self.beta2).powf(t);
        let step_size = (f64::from(self.lr) / bias1) as f32;
        let bias2_sqrt = bias2.sqrt() as f32;
        let decay = 1.0 - self.lr * self.weight_decay;
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let values = params
            .as_mut_slice()
            .iter_mut()
            .zip(grads.as_slice())
            .zip(self.m.iter_mut().zip(self.v.iter_mut()));
        for ((theta, &g), (m, v)) in values {
            *theta *= decay;
            // PyTorch: `exp_avg.lerp_(grad, 1 - beta1)`, `exp_avg_sq.mul_(beta2).addcmul_(..)`.
            *m += (1.0 - b1) * (g - *m);
            *v = b2 * *v + (1.0 - b2) * g * g;
            let denom = v.sqrt() / bias2_sqrt + eps;
            *theta -= step_size * (*m / denom);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::init::Init;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn one_param(value: f32) -> ParamStore {
        let mut store = ParamStore::new();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        store.add("w", &[1], Init::Zeros, &mut rng);
        store.as_mut_slice()[0] = value;
        store
    }

    /// Two steps computed by hand (f64) from the update rule above.
    #[test]
    fn two_steps_match_a_hand_computation() {
        let mut params = one_param(1.0);
        let mut grads = Grads::new(&params);
        let mut opt = AdamW::new(0.1, 0.01);
        grads.as_mut_slice()[0] = 0.5;
        opt.step(&mut params, &grads).unwrap();
        // Step 1: θ = 1·(1 − 0.001) = 0.999; m = 0.05, v = 0.00025; m̂ = 0.5, √v̂ = 0.5;
        // θ −= 0.1·0.5/(0.5 + 1e-8).
        let step1 = 0.999 - 0.1 * 0.5 / (0.5 + 1e-8);
        assert!((f64::from(params.as_slice()[0]) - step1).abs() < 1e-6);
        grads.as_mut_slice()[0] = -1.0;
        opt.step(&mut params, &grads).unwrap();
        let m: f64 = 0.9 * 0.05 - 0.1;
        let v: f64 = 0.999 * 0.00025 + 0.001 * 1.0;
        let (b1, b2) = (1.0 - 0.81, 1.0 - 0.999f64 * 0.999);
        let step2 = step1 * 0.999 - (0.1 / b1) * m / (v.sqrt() / b2.sqrt() + 1e-8);
        assert!(
            (f64::from(params.as_slice()[0]) - step2).abs() < 1e-6,
            "{} vs {step2}",
            params.as_slice()[0]
        );
        assert_eq!(opt.steps(), 2);
    }

    #[test]
    fn a_model_of_another_size_is_refused() {
        let mut params = one_param(1.0);
        let grads = Grads::new(&params);
        let mut opt = AdamW::new(0.1, 0.0);
        opt.step(&mut params, &grads).unwrap();
        let mut other = ParamStore::new();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        other.add("a", &[2], Init::Zeros, &mut rng);
        let other_grads = Grads::new(&other);
        assert!(matches!(
            opt.step(&mut other, &other_grads),
            Err(Error::LayoutMismatch { .. })
        ));
    }
}
