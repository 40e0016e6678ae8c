//! Scoring: from a bias-corrected torque residual to a contact score (paper Eq. 5).
//!
//! Pure functions; the stateful wrapper is [`crate::StreamingDetector`].

use nalgebra::{Matrix3, Matrix3xX, Vector3};
use serde::{Deserialize, Serialize};

/// The floor on robust residual scales, N·m (paper: σ_j = max(1.4826·MAD_j, 1e-4)).
pub const SIGMA_FLOOR_NM: f64 = 1e-4;
/// Consistency constant turning a MAD into a Gaussian standard deviation.
pub const MAD_TO_SIGMA: f64 = 1.4826;

/// How joint residuals are aggregated into one score.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Hash)]
#[serde(rename_all = "kebab-case")]
pub enum Aggregation {
    /// ‖f̂‖ of the noise-weighted damped least-squares fit through Jᵀ (CoPRE's default).
    WeightedJacobian,
    /// The same fit with every σ set to one.
    UnweightedJacobian,
    /// The standardised residual norm ‖D_σ⁻¹ r‖.
    StandardizedNorm,
    /// The L1 norm of the unweighted residual (the NEXT-based baseline's score).
    L1,
}

impl Aggregation {
    /// Its name in words.
    pub fn name(self) -> &'static str {
        match self {
            Self::WeightedJacobian => "weighted Jacobian fit",
            Self::UnweightedJacobian => "unweighted Jacobian fit",
            Self::StandardizedNorm => "standardised residual norm",
            Self::L1 => "L1 residual norm",
        }
    }

    /// Whether the aggregation produces an equivalent end-effector force.
    pub fn has_force(self) -> bool {
        matches!(self, Self::WeightedJacobian | Self::UnweightedJacobian)
    }
}

/// Damping of the least-squares fit (paper: λ = 1e-3 relative, ε = 1e-12).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Damping {
    /// Relative damping λ.
    pub lambda_rel: f64,
    /// Numerical floor ε.
    pub eps: f64,
}

impl Default for Damping {
    fn default() -> Self {
        Self {
            lambda_rel: 1e-3,
            eps: 1e-12,
        }
    }
}

/// Bias and robust scale of contact-free residuals, per joint (N·m).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResidualStats {
    /// b: mean training residual at the final predicted step, N·m.
    pub bias_nm: Vec<f64>,
    /// σ: max(1.4826·MAD, 1e-4) of the training residuals, N·m.
    pub sigma_nm: Vec<f64>,
}

impl ResidualStats {
    /// Estimates bias and scale from residual rows (one row per window, one column per joint).
    ///
    /// Returns `None` when there are no rows or rows disagree in length.
    pub fn from_residuals(rows: &[Vec<f64>]) -> Option<Self> {
        let d = rows.first()?.len();
        if d == 0 || rows.iter().any(|r| r.len() != d) {
            return None;
        }
        let n = rows.len() as f64;
        let mut bias_nm = vec![0.0; d];
        let mut sigma_nm = vec![0.0; d];
        let mut col = Vec::with_capacity(rows.len());
        for j in 0..d {
            col.clear();
            col.extend(rows.iter().map(|r| r[j]));
            bias_nm[j] = col.iter().sum::<f64>() / n;
            let med = median(&mut col);
            for v in col.iter_mut() {
                *v = (*v - med).abs();
            }
            let mad = median(&mut col);
            sigma_nm[j] = (MAD_TO_SIGMA * mad).max(SIGMA_FLOOR_NM);
        }
        Some(Self { bias_nm, sigma_nm })
    }

    /// Unit scales (the unweighted variants), zero bias kept as given.
    pub fn with_unit_sigma(&self) -> Self {
        Self {
            bias_nm: self.bias_nm.clone(),
            sigma_nm: vec![1.0; self.sigma_nm.len()],
        }
    }
}

/// Median of the values (sorted in place; NaN sorts last). Empty input gives NaN.
pub fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// The noise-weighted damped least-squares force of paper Eq. 5:
/// `argmin_f ‖D_σ⁻¹(Jᵀf − r)‖² + λ_t‖f‖²`, with
/// `λ_t = max(ε, λ·max(tr(J D_σ⁻² Jᵀ)/3, ε))`.
///
/// `j_world` is the 3×d translational Jacobian at the current q (world frame), `r_nm` the
/// bias-corrected residual, `sigma_nm` the robust scales. Returns f̂ in newtons, world frame.
pub fn weighted_force(
    j_world: &Matrix3xX<f64>,
    r_nm: &[f64],
    sigma_nm: &[f64],
    damping: Damping,
) -> Vector3<f64> {
    let d = r_nm.len();
    debug_assert_eq!(j_world.ncols(), d);
    debug_assert_eq!(sigma_nm.len(), d);
    // A = J D⁻² Jᵀ, rhs = J D⁻² r.
    let mut a = Matrix3::<f64>::zeros();
    let mut rhs = Vector3::<f64>::zeros();
    for k in 0..d {
        let w = 1.0 / (sigma_nm[k] * sigma_nm[k]);
        let c = j_world.column(k);
        a += (c * c.transpose()) * w;
        rhs += c * (w * r_nm[k]);
    }
    let lambda_t = damping
        .eps
        .max(damping.lambda_rel * (a.trace() / 3.0).max(damping.eps));
    let m = a + Matrix3::identity() * lambda_t;
    match m.cholesky() {
        Some(ch) => ch.solve(&rhs),
        // λ_t ≥ ε > 0 keeps m positive definite unless the inputs are not finite.
        None => Vector3::from_element(f64::NAN),
    }
}

/// The standardised residual norm ‖D_σ⁻¹ r‖.
pub fn standardized_norm(r_nm: &[f64], sigma_nm: &[f64]) -> f64 {
    r_nm.iter()
        .zip(sigma_nm)
        .map(|(r, s)| (r / s) * (r / s))
        .sum::<f64>()
        .sqrt()
}

/// The L1 norm of the residual.
pub fn l1_norm(r_nm: &[f64]) -> f64 {
    r_nm.iter().map(|r| r.abs()).sum()
}

/// One score by the chosen aggregation; returns the score and f̂ where the aggregation has one.
pub fn score(
    aggregation: Aggregation,
    j_world: &Matrix3xX<f64>,
    r_nm: &[f64],
    sigma_nm: &[f64],
    damping: Damping,
) -> (f64, Option<Vector3<f64>>) {
    match aggregation {
        Aggregation::WeightedJacobian => {
            let f = weighted_force(j_world, r_nm, sigma_nm, damping);
            (f.norm(), Some(f))
        }
        Aggregation::UnweightedJacobian => {
            let ones = vec![1.0; r_nm.len()];
            let f = weighted_force(j_world, r_nm, &ones, damping);
            (f.norm(), Some(f))
        }
        Aggregation::StandardizedNorm => (standardized_norm(r_nm, sigma_nm), None),
        Aggregation::L1 => (l1_norm(r_nm), None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn jacobian() -> Matrix3xX<f64> {
        // A 3×6 Jacobian of an arm-like shape (m per rad), well conditioned also without joint 2
        // (singular values 0.30, 0.25, 0.14 over the other five columns), so that down-weighting
        // joint 2 leaves the force determined.
        Matrix3xX::from_row_slice(&[
            0.0, -0.25, -0.10, 0.12, 0.00, 0.01, //
            0.30, 0.00, 0.00, 0.00, 0.04, 0.00, //
            0.00, 0.28, 0.22, 0.09, 0.00, -0.02,
        ])
    }

    #[test]
    fn recovers_a_known_force_from_jt_f_plus_noise() {
        let j = jacobian();
        let f_true = Vector3::new(2.0, -1.0, 1.5);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let sigma = vec![0.01; 6];
        let r: Vec<f64> = (j.transpose() * f_true)
            .iter()
            .map(|v| v + rng.random_range(-0.005..0.005))
            .collect();
        let f = weighted_force(&j, &r, &sigma, Damping::default());
        assert!((f - f_true).norm() < 0.1, "f = {f:?}");
    }

    #[test]
    fn down_weights_a_noisy_joint() {
        // Joint 2 carries a large spurious residual; with a large σ on it the fit stays near the
        // true force, with unit weights it does not.
        let j = jacobian();
        let f_true = Vector3::new(0.0, 0.0, 2.0);
        let mut r: Vec<f64> = (j.transpose() * f_true).iter().copied().collect();
        r[1] += 0.8;
        let mut sigma = vec![0.01; 6];
        sigma[1] = 1.0;
        let weighted = weighted_force(&j, &r, &sigma, Damping::default());
        let unweighted = weighted_force(&j, &r, &[1.0; 6], Damping::default());
        assert!((weighted - f_true).norm() < 0.05, "weighted {weighted:?}");
        assert!(
            (unweighted - f_true).norm() > 0.5,
            "unweighted {unweighted:?}"
        );
    }

    #[test]
    fn damping_follows_the_papers_formula() {
        // With J = I (3 joints) and σ = 1, A = I, λ_t = λ·1, so f = r / (1 + λ).
        let j = Matrix3xX::from_column_slice(&[1., 0., 0., 0., 1., 0., 0., 0., 1.]);
        let f = weighted_force(&j, &[1.0, 2.0, 3.0], &[1.0; 3], Damping::default());
        let expect = Vector3::new(1.0, 2.0, 3.0) / (1.0 + 1e-3);
        assert!((f - expect).norm() < 1e-12);
        // A zero Jacobian hits the floor ε and gives a zero force, not NaN.
        let z = Matrix3xX::zeros(3);
        assert_eq!(
            weighted_force(&z, &[1.0; 3], &[1.0; 3], Damping::default()).norm(),
            0.0
        );
    }

    #[test]
    fn residual_stats_are_mean_and_scaled_mad() {
        let rows: Vec<Vec<f64>> = [1.0, 2.0, 3.0, 4.0, 100.0]
            .iter()
            .map(|v| vec![*v, 0.0])
            .collect();
        let s = ResidualStats::from_residuals(&rows).unwrap();
        assert!((s.bias_nm[0] - 22.0).abs() < 1e-12);
        // median 3, |dev| = 2,1,0,1,97 → MAD 1.
        assert!((s.sigma_nm[0] - 1.4826).abs() < 1e-12);
        assert_eq!(s.sigma_nm[1], SIGMA_FLOOR_NM);
        assert!(ResidualStats::from_residuals(&[]).is_none());
        assert!(ResidualStats::from_residuals(&[vec![1.0], vec![1.0, 2.0]]).is_none());
    }

    #[test]
    fn the_other_aggregations() {
        let j = jacobian();
        let r = [0.3, -0.4, 0.0, 0.0, 0.0, 0.0];
        let sigma = [0.1, 0.2, 1.0, 1.0, 1.0, 1.0];
        let (s, f) = score(
            Aggregation::StandardizedNorm,
            &j,
            &r,
            &sigma,
            Damping::default(),
        );
        assert!((s - (9.0f64 + 4.0).sqrt()).abs() < 1e-12 && f.is_none());
        let (s, _) = score(Aggregation::L1, &j, &r, &sigma, Damping::default());
        assert!((s - 0.7).abs() < 1e-12);
        let (s, f) = score(
            Aggregation::UnweightedJacobian,
            &j,
            &r,
            &sigma,
            Damping::default(),
        );
        assert!((s - f.unwrap().norm()).abs() < 1e-15);
    }
}
