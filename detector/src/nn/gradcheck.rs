//! Finite-difference gradient checks for the hand-written backward passes (tests only).
//!
//! The layers compute in f32; the checks take central differences of an f32 forward pass whose
//! final reduction is done in f64, with step `h` = 1e-2·max(1, |θ|). The tolerance is relative with
//! a floor for f32 round-off: |analytic − numeric| ≤ 2e-2·max(|analytic|, |numeric|) +
//! 40·ε_f32·(1 + |L|)/h. A wrong or missing gradient term gives relative errors of order one, far
//! above it; the checks also insist that the sample holds non-negligible gradients.
//!
//! A ReLU unit whose input crosses zero within ±h makes the central difference a poor estimate
//! of the derivative (errors of several per cent were seen on the transformer's variants, which
//! shrink to agreement as h shrinks). An entry that fails at h is therefore checked again at
//! h/10, with the tolerance's round-off floor scaled accordingly; a wrong gradient fails both.

use rand::RngCore;
use rand_chacha::ChaCha8Rng;

use super::init::unit_uniform;
use super::params::ParamStore;

/// `n` values uniform on ±`scale`.
pub(crate) fn random_vec(rng: &mut ChaCha8Rng, n: usize, scale: f32) -> Vec<f32> {
    (0..n)
        .map(|_| scale * (2.0 * unit_uniform(rng) - 1.0))
        .collect()
}

fn step(theta: f32, scale: f32) -> f32 {
    scale * 1e-2 * theta.abs().max(1.0)
}

fn central_difference(
    x: &[f32],
    i: usize,
    scale: f32,
    loss: &impl Fn(&[f32]) -> f64,
) -> (f64, f64) {
    let h = step(x[i], scale);
    let mut xp = x.to_vec();
    xp[i] = x[i] + h;
    let lp = loss(&xp);
    xp[i] = x[i] - h;
    let lm = loss(&xp);
    // The step actually taken, as represented in f32.
    let taken = f64::from(x[i] + h) - f64::from(x[i] - h);
    ((lp - lm) / taken, lp.abs().max(lm.abs()))
}

fn tolerance(analytic: f64, numeric: f64, loss_abs: f64, h: f32) -> f64 {
    2e-2 * analytic.abs().max(numeric.abs())
        + 40.0 * f64::from(f32::EPSILON) * (1.0 + loss_abs) / f64::from(h)
}

/// Checks entry `i` of `x` at step h, and again at h/10 if that fails; returns the estimate.
fn check_entry(
    what: &str,
    analytic: f32,
    x: &[f32],
    i: usize,
    loss: &impl Fn(&[f32]) -> f64,
) -> f64 {
    let a = f64::from(analytic);
    let (numeric, loss_abs) = central_difference(x, i, 1.0, loss);
    if (a - numeric).abs() <= tolerance(a, numeric, loss_abs, step(x[i], 1.0)) {
        return numeric;
    }
    let (fine, loss_abs) = central_difference(x, i, 0.1, loss);
    let tol = tolerance(a, fine, loss_abs, step(x[i], 0.1));
    assert!(
        (a - fine).abs() <= tol,
        "{what}: analytic {a:.6e}, finite difference {numeric:.6e} at step h and {fine:.6e} at \
         h/10 (tolerance {tol:.2e})"
    );
    fine
}

/// The indices of `len` values to check: all when `per_tensor` is `None`, else up to that many
/// spread over the tensor.
fn sample(len: usize, per_tensor: Option<usize>, rng: &mut ChaCha8Rng) -> Vec<usize> {
    match per_tensor {
        Some(k) if k < len => (0..k).map(|_| rng.next_u32() as usize % len).collect(),
        _ => (0..len).collect(),
    }
}

/// Checks the analytic gradient `g` (flat, the store's layout) of `loss` against central
/// differences, for every parameter or `per_tensor` sampled entries of each tensor.
pub(crate) fn check_param_grad(
    store: &ParamStore,
    g: &[f32],
    loss: impl Fn(&[f32]) -> f64,
    per_tensor: Option<usize>,
) {
    let mut rng = rand::SeedableRng::seed_from_u64(99);
    let p = store.as_slice();
    let mut largest = 0.0f64;
    for (spec, _) in store.iter() {
        for i in sample(spec.id().range().len(), per_tensor, &mut rng) {
            let at = spec.id().range().start + i;
            let what = format!("d/d {}[{i}]", spec.name());
            let numeric = check_entry(&what, g[at], p, at, &loss);
            largest = largest.max(numeric.abs());
        }
    }
    assert!(largest > 1e-3, "the checked gradients are all negligible");
}

/// Checks the analytic gradient `dx` of `loss` with respect to every entry of `x`.
pub(crate) fn check_input_grad(x: &[f32], dx: &[f32], loss: impl Fn(&[f32]) -> f64) {
    assert_eq!(x.len(), dx.len(), "one gradient per input");
    let mut largest = 0.0f64;
    for (i, &analytic) in dx.iter().enumerate() {
        let numeric = check_entry(&format!("d/dx[{i}]"), analytic, x, i, &loss);
        largest = largest.max(numeric.abs());
    }
    assert!(largest > 1e-3, "the checked gradients are all negligible");
}
