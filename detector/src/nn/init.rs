//! Seeded parameter initialisation with PyTorch's default schemes.
//!
//! Draws come from one [`ChaCha8Rng`] per model, seeded with the model's seed and consumed in the
//! order the parameters are registered, so a seed fixes every weight on every platform. Uniform
//! samples are built from the generator's raw 32-bit words (24 bits of mantissa), not through
//! `rand`'s distributions, so they cannot change with a `rand` release.

use rand::RngCore;
use rand_chacha::ChaCha8Rng;

/// How a parameter is initialised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Init {
    /// All zeros (biases of attention, learned position embeddings in the reference).
    Zeros,
    /// All ones (layer-norm gains).
    Ones,
    /// Uniform on `[-bound, bound)`.
    Uniform {
        /// Half-width of the interval.
        bound: f32,
    },
}

impl Init {
    /// PyTorch's `nn.Linear` default for weights and biases: `kaiming_uniform_(a = √5)` on the weight
    /// equals U(±1/√fan_in), and the bias uses the same bound.
    pub fn linear_default(fan_in: usize) -> Self {
        Self::Uniform {
            bound: 1.0 / (fan_in.max(1) as f32).sqrt(),
        }
    }

    /// Xavier (Glorot) uniform with gain 1: U(±√(6 / (fan_in + fan_out))). PyTorch uses it for the
    /// attention in-projection and, in `nn.Transformer`, for every matrix inside the transformer.
    pub fn xavier_uniform(fan_in: usize, fan_out: usize) -> Self {
        Self::Uniform {
            bound: (6.0 / (fan_in + fan_out).max(1) as f32).sqrt(),
        }
    }

    /// Fills `values` according to this scheme, drawing from `rng` when random.
    pub fn fill(self, values: &mut [f32], rng: &mut ChaCha8Rng) {
        match self {
            Self::Zeros => values.fill(0.0),
            Self::Ones => values.fill(1.0),
            Self::Uniform { bound } => {
                for v in values {
                    *v = bound * (2.0 * unit_uniform(rng) - 1.0);
                }
            }
        }
    }
}

/// A uniform sample on [0, 1) with 24 random bits (every value exactly representable in f32).
pub(crate) fn unit_uniform(rng: &mut ChaCha8Rng) -> f32 {
    (rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn uniform_draws_stay_in_bounds_and_fill_the_interval() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut v = vec![0.0; 10_000];
        Init::Uniform { bound: 0.5 }.fill(&mut v, &mut rng);
        assert!(v.iter().all(|x| (-0.5..0.5).contains(x)));
        let mean = v.iter().sum::<f32>() / v.len() as f32;
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f32>() / v.len() as f32;
        assert!(mean.abs() < 0.02, "mean {mean}");
        // The variance of U(-0.5, 0.5) is 1/12.
        assert!((var - 1.0 / 12.0).abs() < 0.005, "variance {var}");
    }

    #[test]
    fn the_same_seed_draws_the_same_values() {
        let draw = |seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let mut v = vec![0.0; 16];
            Init::xavier_uniform(96, 288).fill(&mut v, &mut rng);
            v
        };
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(17));
    }

    #[test]
    fn bounds_follow_pytorch() {
        assert_eq!(Init::linear_default(100), Init::Uniform { bound: 0.1 });
        let Init::Uniform { bound } = Init::xavier_uniform(96, 288) else {
            panic!("uniform expected")
        };
        assert!((bound - (6.0f32 / 384.0).sqrt()).abs() < 1e-7);
    }
}
