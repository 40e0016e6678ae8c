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
    /// The whitened joint-space norm `‖L⁻¹ r‖` (Σ = L Lᵀ the covariance of the contact-free
    /// training residuals): a Mahalanobis distance, χ-distributed with d degrees of freedom for
    /// Gaussian residuals. It keeps residuals the end-effector fit cannot explain (contact on a
    /// link other than the tool).
    WhitenedNorm,
    /// The larger of the weighted Jacobian fit's ‖f̂‖ and the whitened norm, each divided by
    /// its 99th percentile on the contact-free runs it was fitted on ([`JointSpace`]): contact at
    /// the tool or anywhere else on the arm, under one threshold.
    Combined,
}

impl Aggregation {
    /// Its name in words.
    pub fn name(self) -> &'static str {
        match self {
            Self::WeightedJacobian => "weighted Jacobian fit",
            Self::UnweightedJacobian => "unweighted Jacobian fit",
            Self::StandardizedNorm => "standardised residual norm",
            Self::L1 => "L1 residual norm",
            Self::WhitenedNorm => "whitened joint-space norm",
            Self::Combined => "combined end-effector force and joint-space score",
        }
    }

    /// Whether the aggregation produces an equivalent end-effector force.
    pub fn has_force(self) -> bool {
        matches!(
            self,
            Self::WeightedJacobian | Self::UnweightedJacobian | Self::Combined
        )
    }

    /// Whether the aggregation needs the residual covariance ([`ResidualStats::joint_space`]).
    pub fn needs_joint_space(self) -> bool {
        matches!(self, Self::WhitenedNorm | Self::Combined)
    }

    /// The unit of the score and of its threshold γ: `N` for ‖f̂‖, `N·m` for the L1 norm, `1`
    /// for the standardised and whitened norms and the combined score.
    pub fn unit(self) -> &'static str {
        match self {
            Self::WeightedJacobian | Self::UnweightedJacobian => "N",
            Self::L1 => "N·m",
            Self::StandardizedNorm | Self::WhitenedNorm | Self::Combined => "1",
        }
    }
}

/// The percentile (0–100) of the contact-free scores that [`Aggregation::Combined`] divides each
/// score by.
pub const COMBINED_PERCENTILE: f64 = 99.0;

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
    /// The residual covariance and the combined score's scales, for the whitened and the
    /// combined score; absent until [`crate::ModelArtifact::set_aggregation`] fits them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_space: Option<JointSpace>,
}

/// The contact-free residual's covariance and the scales of the combined score.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointSpace {
    /// L, lower triangular with a positive diagonal, Σ = L Lᵀ: Σ the covariance of the
    /// bias-corrected residuals (plus σ_floor² on the diagonal), row-major d × d, N·m.
    pub covariance_cholesky_nm: Vec<f64>,
    /// The weighted Jacobian fit's ‖f̂‖ at [`COMBINED_PERCENTILE`] on the fitted runs, N.
    pub force_scale_n: f64,
    /// The whitened norm at [`COMBINED_PERCENTILE`] on the fitted runs.
    pub whitened_scale: f64,
}

impl JointSpace {
    /// The covariance factor of bias-corrected residual rows, with unit scales (set them with
    /// [`JointSpace::with_scales`]). `None` without rows, with rows of unequal length or
    /// non-finite values.
    pub fn from_residuals(rows: &[Vec<f64>]) -> Option<Self> {
        let d = rows.first()?.len();
        if d == 0
            || rows
                .iter()
                .any(|r| r.len() != d || r.iter().any(|v| !v.is_finite()))
        {
            return None;
        }
        let n = rows.len() as f64;
        let mut mean = vec![0.0; d];
        for r in rows {
            for (m, v) in mean.iter_mut().zip(r) {
                *m += v / n;
            }
        }
        let mut cov = nalgebra::DMatrix::<f64>::zeros(d, d);
        for r in rows {
            let c = nalgebra::DVector::from_iterator(d, r.iter().zip(&mean).map(|(v, m)| v - m));
            cov += &c * c.transpose() / n;
        }
        for j in 0..d {
            cov[(j, j)] += SIGMA_FLOOR_NM * SIGMA_FLOOR_NM;
        }
        let l = cov.cholesky()?.l();
        let mut covariance_cholesky_nm = Vec::with_capacity(d * d);
        for i in 0..d {
            for j in 0..d {
                covariance_cholesky_nm.push(l[(i, j)]);
            }
        }
        Some(Self {
            covariance_cholesky_nm,
            force_scale_n: 1.0,
            whitened_scale: 1.0,
        })
    }

    /// The same covariance with the combined score's scales.
    pub fn with_scales(self, force_scale_n: f64, whitened_scale: f64) -> Self {
        Self {
            force_scale_n,
            whitened_scale,
            ..self
        }
    }

    /// The joint count.
    pub fn joints(&self) -> usize {
        (self.covariance_cholesky_nm.len() as f64).sqrt().round() as usize
    }

    /// `‖L⁻¹ r‖`, by forward substitution. NaN if `r` has another length than the joint count.
    pub fn whitened_norm(&self, r_nm: &[f64]) -> f64 {
        let d = r_nm.len();
        if d * d != self.covariance_cholesky_nm.len() {
            return f64::NAN;
        }
        if d > MAX_JOINTS {
            return f64::NAN;
        }
        let l = &self.covariance_cholesky_nm;
        let mut z = [0.0; MAX_JOINTS];
        let mut sum_sq = 0.0;
        for i in 0..d {
            let mut v = r_nm[i];
            for k in 0..i {
                v -= l[i * d + k] * z[k];
            }
            z[i] = v / l[i * d + i];
            sum_sq += z[i] * z[i];
        }
        sum_sq.sqrt()
    }

    /// Whether L is a d × d lower-triangular factor with a positive, finite diagonal and
    /// finite positive scales (the check of a model read from disk).
    pub fn is_valid(&self, d: usize) -> bool {
        let l = &self.covariance_cholesky_nm;
        l.len() == d * d
            && l.iter().all(|v| v.is_finite())
            && (0..d).all(|i| l[i * d + i] > 0.0 && (i + 1..d).all(|j| l[i * d + j] == 0.0))
            && self.force_scale_n.is_finite()
            && self.force_scale_n > 0.0
            && self.whitened_scale.is_finite()
            && self.whitened_scale > 0.0
    }
}

/// The most joints a whitened norm is computed for: a model's most (stack storage).
pub const MAX_JOINTS: usize = *crate::limits::JOINTS.end();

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
        Some(Self {
            bias_nm,
            sigma_nm,
            joint_space: None,
        })
    }

    /// Unit scales (the unweighted variants), zero bias kept as given.
    pub fn with_unit_sigma(&self) -> Self {
        Self {
            bias_nm: self.bias_nm.clone(),
            sigma_nm: vec![1.0; self.sigma_nm.len()],
            joint_space: self.joint_space.clone(),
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
///
/// The whitened and the combined score read `stats.joint_space`; without it they are NaN (a
/// model's configuration is checked for it when read, and
/// [`crate::ModelArtifact::set_aggregation`] fits it).
pub fn score(
    aggregation: Aggregation,
    j_world: &Matrix3xX<f64>,
    r_nm: &[f64],
    stats: &ResidualStats,
    damping: Damping,
) -> (f64, Option<Vector3<f64>>) {
    let sigma_nm = &stats.sigma_nm;
    let whitened = |r: &[f64]| {
        stats
            .joint_space
            .as_ref()
            .map_or(f64::NAN, |js| js.whitened_norm(r))
    };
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
        Aggregation::WhitenedNorm => (whitened(r_nm), None),
        Aggregation::Combined => {
            let f = weighted_force(j_world, r_nm, sigma_nm, damping);
            let Some(js) = &stats.joint_space else {
                return (f64::NAN, Some(f));
            };
            let s = (f.norm() / js.force_scale_n).max(js.whitened_norm(r_nm) / js.whitened_scale);
            (s, Some(f))
        }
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
        let stats = ResidualStats {
            bias_nm: vec![0.0; 6],
            sigma_nm: vec![0.1, 0.2, 1.0, 1.0, 1.0, 1.0],
            joint_space: None,
        };
        let d = Damping::default();
        let (s, f) = score(Aggregation::StandardizedNorm, &j, &r, &stats, d);
        assert!((s - (9.0f64 + 4.0).sqrt()).abs() < 1e-12 && f.is_none());
        let (s, _) = score(Aggregation::L1, &j, &r, &stats, d);
        assert!((s - 0.7).abs() < 1e-12);
        let (s, f) = score(Aggregation::UnweightedJacobian, &j, &r, &stats, d);
        assert!((s - f.unwrap().norm()).abs() < 1e-15);
        // Without a fitted covariance the joint-space scores are NaN, never a silent zero.
        assert!(
            score(Aggregation::WhitenedNorm, &j, &r, &stats, d)
                .0
                .is_nan()
        );
        assert!(score(Aggregation::Combined, &j, &r, &stats, d).0.is_nan());
    }

    /// Correlated contact-free residuals: r = A e with e ~ N(0, I), so Σ = A Aᵀ.
    fn correlated_rows(n: usize, seed: u64) -> (Vec<Vec<f64>>, nalgebra::DMatrix<f64>) {
        let a = nalgebra::DMatrix::from_row_slice(
            3,
            3,
            &[0.2, 0.0, 0.0, 0.15, 0.05, 0.0, -0.1, 0.02, 0.01],
        );
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let normal = rand_distr::StandardNormal;
        let rows = (0..n)
            .map(|_| {
                let e = nalgebra::DVector::from_fn(3, |_, _| rng.sample::<f64, _>(normal));
                (&a * e).iter().copied().collect()
            })
            .collect();
        (rows, a)
    }

    #[test]
    fn the_whitened_norm_is_the_mahalanobis_distance_of_the_fitted_covariance() {
        let (rows, a) = correlated_rows(20_000, 5);
        let js = JointSpace::from_residuals(&rows).unwrap();
        assert_eq!(js.joints(), 3);
        assert!(js.is_valid(3));
        // ‖L⁻¹ r‖² against rᵀ Σ⁻¹ r of the true Σ, on a few probe vectors.
        let sigma_inv = (&a * a.transpose()).try_inverse().unwrap();
        for r in [[0.1, 0.0, 0.0], [0.0, 0.05, -0.02], [0.3, 0.2, -0.1]] {
            let v = nalgebra::DVector::from_row_slice(&r);
            let truth = (v.transpose() * &sigma_inv * &v)[(0, 0)].sqrt();
            let got = js.whitened_norm(&r);
            assert!((got - truth).abs() < 0.03 * truth, "{got} vs {truth}");
        }
        // On the rows themselves, the mean squared norm is the joint count (χ² with 3 dof).
        let mean_sq: f64 = rows
            .iter()
            .map(|r| js.whitened_norm(r).powi(2))
            .sum::<f64>()
            / rows.len() as f64;
        assert!((mean_sq - 3.0).abs() < 0.01, "{mean_sq}");
        assert!(js.whitened_norm(&[1.0, 2.0]).is_nan());
        assert!(JointSpace::from_residuals(&[vec![f64::NAN, 1.0, 0.0]]).is_none());
    }

    #[test]
    fn a_residual_outside_the_tool_jacobian_moves_the_whitened_norm_not_the_force() {
        // A torque on joint 1 alone, as a push on the first link gives: J's first column is
        // along y only, so the tool-force fit explains it with a y force; with J's first column
        // zeroed (a link the tool's Jacobian does not reach) the fit has nothing to explain it
        // with, while the joint-space norm sees it just the same.
        let mut j = jacobian();
        j.column_mut(0).fill(0.0);
        let sigma = vec![0.01; 6];
        let mut l = vec![0.0; 36];
        for i in 0..6 {
            l[i * 6 + i] = 0.01;
        }
        let stats = ResidualStats {
            bias_nm: vec![0.0; 6],
            sigma_nm: sigma,
            joint_space: Some(JointSpace {
                covariance_cholesky_nm: l,
                force_scale_n: 0.5,
                whitened_scale: 5.0,
            }),
        };
        let r = [0.2, 0.0, 0.0, 0.0, 0.0, 0.0];
        let d = Damping::default();
        let (force, _) = score(Aggregation::WeightedJacobian, &j, &r, &stats, d);
        let (white, f) = score(Aggregation::WhitenedNorm, &j, &r, &stats, d);
        assert!(force < 1e-9 && f.is_none(), "force {force}");
        assert!((white - 20.0).abs() < 1e-9, "whitened {white}");
        let (combined, f) = score(Aggregation::Combined, &j, &r, &stats, d);
        assert!((combined - 4.0).abs() < 1e-9 && f.is_some(), "{combined}");
    }
}
