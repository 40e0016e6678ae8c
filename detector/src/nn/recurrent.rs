//! What the recurrent layers ([`super::Gru`], [`super::Lstm`]) share: the sequence layout, gate
//! nonlinearities, and the step-wise views of a batch of sequences.
//!
//! Sequences are batch first: `nb` sequences of `steps` tokens, token `(b, t)` in row
//! `b·steps + t`. The rows of one time step are therefore `steps` rows apart, which the matrix
//! products read through a row stride without copying.

use super::kernels::exp;
use super::matmul::{MatRef, matmul};

/// The logistic function 1 / (1 + e⁻ˣ).
#[inline]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// The rows of time step `t` of a `(nb·steps) × width` matrix, as an `nb × width` view.
pub(crate) fn step_rows(
    data: &[f32],
    (nb, steps, t): (usize, usize, usize),
    width: usize,
) -> MatRef<'_> {
    MatRef::strided(&data[t * width..], nb, width, steps * width)
}

/// `out ← step_rows(src, t)·Wᵀ + b` into a contiguous `nb × n` buffer (`w` is `n × k`).
pub(crate) fn step_affine(
    out: &mut [f32],
    src: Option<MatRef<'_>>,
    w: &[f32],
    bias: &[f32],
    nb: usize,
    k: usize,
) {
    let n = bias.len();
    for row in out[..nb * n].chunks_exact_mut(n) {
        row.copy_from_slice(bias);
    }
    if let Some(src) = src {
        matmul(&mut out[..nb * n], src, MatRef::new(w, n, k).t(), true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigmoid_matches_its_definition() {
        for x in [-20.0f32, -3.0, -0.5, 0.0, 0.25, 4.0, 30.0] {
            let want = 1.0 / (1.0 + f64::from(-x).exp());
            assert!((f64::from(sigmoid(x)) - want).abs() < 1e-7, "{x}");
        }
    }

    #[test]
    fn step_products_read_only_their_rows() {
        // nb = 2 sequences of 3 steps, k = 2 inputs, n = 1 output; W = [1, 10], b = 0.5.
        let src: Vec<f32> = (0..12).map(|i| i as f32).collect();
        let mut out = vec![-1.0; 2];
        let rows = step_rows(&src, (2, 3, 1), 2);
        step_affine(&mut out, Some(rows), &[1.0, 10.0], &[0.5], 2, 2);
        // Step 1 rows are tokens (0, 1) and (1, 1): rows 1 and 4, [2, 3] and [8, 9].
        assert_eq!(out, [32.5, 98.5]);
        step_affine(&mut out, None, &[1.0, 10.0], &[0.5], 2, 2);
        assert_eq!(out, [0.5, 0.5]);
    }
}
