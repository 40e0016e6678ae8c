//! Shared helpers: the bundled models and a small deterministic random generator.

use copre_robot::Chain;
use std::path::PathBuf;

/// Path of a model in `robot/models/`.
pub fn model_path(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(file)
}

/// Loads a bundled model with its default base and tip.
pub fn model(file: &str) -> Chain {
    Chain::from_urdf_file(&model_path(file), None, None).unwrap()
}

/// The three bundled models.
pub fn all_models() -> Vec<(&'static str, Chain)> {
    ["arx_l5.urdf", "arx_l5_official.urdf", "g1_right_arm.urdf"]
        .into_iter()
        .map(|f| (f, model(f)))
        .collect()
}

/// xorshift64*: deterministic, dependency-free samples for tests.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }

    /// `n` values uniform in [lo, hi).
    pub fn vec(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(lo, hi)).collect()
    }
}

/// How many times its bounded case count a fuzz test runs: `COPRE_FUZZ_SCALE` (default 1), so
/// that a developer can run the CI harness for hours (`COPRE_FUZZ_SCALE=1000`).
pub fn fuzz_scale() -> usize {
    std::env::var("COPRE_FUZZ_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}
