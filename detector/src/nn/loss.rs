//! The training loss: a per-feature weighted mean-squared error over all predicted steps.
//!
//! With predictions `p` and targets `y` of shape `(B, H, SX)` and a weight `w_f` per state
//! feature, `L = Σ_{b,h,f} w_f (p − y)² / (B·H)`. Choosing `w_f = α_g / n_g` for the `n_g` features
//! of group `g` makes `L = Σ_g α_g ℓ_g` with `ℓ_g` the mean over the group's own elements, which
//! is the paper's `ℓ_τ + 0.1 ℓ_q + 0.1 ℓ_q̇` ([`group_mean_weights`]).

/// Per-feature weights for a state made of consecutive feature groups, so that the loss is
/// `Σ α_g · mean over group g`: each group `(count, α)` contributes `count` weights `α / count`.
///
/// For the paper's loss with the state laid out as `[q (d), q̇ (d), τ (d)]`:
/// `group_mean_weights(&[(d, 0.1), (d, 0.1), (d, 1.0)])`.
pub fn group_mean_weights(groups: &[(usize, f32)]) -> Vec<f32> {
    groups
        .iter()
        .flat_map(|&(count, alpha)| std::iter::repeat_n(alpha / count.max(1) as f32, count))
        .collect()
}

/// Adds the shard's share `Σ w_f (p − y)²` (in f64) and writes `∂L/∂p = 2 w_f (p − y) / (B·H)`
/// into `d_pred`; `rows_total` is B·H over the whole batch.
pub(crate) fn weighted_se_and_grad(
    pred: &[f32],
    target: &[f32],
    weights: &[f32],
    rows_total: usize,
    d_pred: &mut [f32],
) -> f64 {
    let scale = 2.0 / rows_total as f32;
    let mut total = 0.0f64;
    let rows = pred
        .chunks_exact(weights.len())
        .zip(target.chunks_exact(weights.len()))
        .zip(d_pred.chunks_exact_mut(weights.len()));
    for ((p, y), dp) in rows {
        let mut row = 0.0f32;
        for (((&pv, &yv), &w), g) in p.iter().zip(y).zip(weights).zip(dp.iter_mut()) {
            let e = pv - yv;
            row += w * e * e;
            *g = scale * w * e;
        }
        total += f64::from(row);
    }
    total
}

/// `Σ w_f (p − y)²` over the rows of `pred` without gradients, summed exactly as
/// [`weighted_se_and_grad`] sums (f32 within a row, f64 across rows).
pub(crate) fn weighted_se(pred: &[f32], target: &[f32], weights: &[f32]) -> f64 {
    pred.chunks_exact(weights.len())
        .zip(target.chunks_exact(weights.len()))
        .map(|(p, y)| {
            let mut row = 0.0f32;
            for ((&pv, &yv), &w) in p.iter().zip(y).zip(weights) {
                let e = pv - yv;
                row += w * e * e;
            }
            f64::from(row)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn group_weights_make_each_group_a_mean_over_its_own_elements() {
        // Two joints: q (2), q̇ (2), τ (2).
        let w = group_mean_weights(&[(2, 0.1), (2, 0.1), (2, 1.0)]);
        assert_eq!(w, [0.05, 0.05, 0.05, 0.05, 0.5, 0.5]);
        // B = 1, H = 2; errors chosen per group.
        let pred = [
            1.0, 1.0, 0.0, 0.0, 2.0, 0.0, /* step 2 */ 1.0, 1.0, 0.0, 0.0, 0.0, 2.0,
        ];
        let target = [0.0; 12];
        let mut d = [0.0; 12];
        let se = weighted_se_and_grad(&pred, &target, &w, 2, &mut d);
        let loss = se / 2.0;
        // ℓ_q = mean(1,1,1,1) = 1, ℓ_q̇ = 0, ℓ_τ = mean(4,0,0,4) = 2: L = 2 + 0.1·1 + 0.1·0.
        assert!((loss - 2.1).abs() < 1e-6, "{loss}");
        assert_eq!(weighted_se(&pred, &target, &w), se);
        // ∂L/∂p for a τ entry: 2·0.5·2/2 = 1.
        assert!((d[4] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn the_gradient_matches_finite_differences() {
        let w = [0.3, 1.0, 0.7];
        let pred: Vec<f32> = (0..9).map(|i| (i as f32 * 0.9).sin()).collect();
        let target: Vec<f32> = (0..9).map(|i| (i as f32 * 0.4).cos()).collect();
        let mut d = vec![0.0; 9];
        weighted_se_and_grad(&pred, &target, &w, 3, &mut d);
        for i in 0..9 {
            let h = 1e-3;
            let mut p = pred.clone();
            p[i] += h;
            let up = weighted_se(&p, &target, &w) / 3.0;
            p[i] -= 2.0 * h;
            let down = weighted_se(&p, &target, &w) / 3.0;
            let fd = (up - down) / (2.0 * f64::from(h));
            assert!((fd - f64::from(d[i])).abs() < 1e-3, "{i}: {fd} vs {}", d[i]);
        }
    }
}
