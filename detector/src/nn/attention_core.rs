//! The per-head kernel of scaled dot-product attention, forward and backward:
//! `P = softmax(Q·Kᵀ/√dh)` (optionally causal), `O = P·V`.
//!
//! Works window by window and head by head on small blocks (L ≤ a few tens, dh = 24 for the
//! paper), reading the projections in place through row strides and gathering only the transposes
//! it needs. Compiled twice (baseline and AVX2 + FMA, see [`super::kernels`]). Measured on the
//! paper's model, this layout and the register-blocked products made attention three times faster
//! (from 32 % of a training step to 17 %).

#[cfg(target_arch = "x86_64")]
use super::kernels::{Fused, has_avx2_fma};
use super::kernels::{MulAdd, Plain, SmallMat, dot, exp, sum, transpose};

/// The shape of one attention call.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AttnShape {
    /// Windows (independent sequences).
    pub nb: usize,
    /// Query tokens per window.
    pub lq: usize,
    /// Key/value tokens per window.
    pub lk: usize,
    /// Query `i` sees keys `0..=i` only (requires `lq == lk`).
    pub causal: bool,
}

impl AttnShape {
    fn visible(&self, i: usize) -> usize {
        if self.causal {
            (i + 1).min(self.lk)
        } else {
            self.lk
        }
    }
}

/// Where the query (part 0), key (1) and value (2) rows live: packed in one `[n, 3D]` buffer
/// (self-attention) or split into queries `[nq, D]` and keys/values `[nk, 2D]` (cross-attention).
/// Returns the buffer index, the row stride and the column offset of `part`.
fn layout(packed: bool, part: usize, d: usize) -> (usize, usize, usize) {
    match (packed, part) {
        (true, p) => (0, 3 * d, p * d),
        (false, 0) => (0, d, 0),
        (false, p) => (1, 2 * d, (p - 1) * d),
    }
}

/// Projected queries, keys and values (see [`layout`]).
#[derive(Clone, Copy)]
pub(crate) enum Qkv<'a> {
    Packed(&'a [f32]),
    Split { q: &'a [f32], kv: &'a [f32] },
}

impl<'a> Qkv<'a> {
    /// The block of `part` for window `b` (rows from `first_row`) and head `h`, and its row stride.
    fn block(
        &self,
        part: usize,
        first_row: usize,
        h: usize,
        d: usize,
        dh: usize,
    ) -> (&'a [f32], usize) {
        let (packed, bufs): (bool, [&'a [f32]; 2]) = match *self {
            Qkv::Packed(buf) => (true, [buf, buf]),
            Qkv::Split { q, kv } => (false, [q, kv]),
        };
        let (which, stride, offset) = layout(packed, part, d);
        (&bufs[which][first_row * stride + offset + h * dh..], stride)
    }
}

/// Gradients of the projected queries, keys and values, in the layout of [`Qkv`].
pub(crate) enum QkvGrad<'a> {
    Packed(&'a mut [f32]),
    Split { q: &'a mut [f32], kv: &'a mut [f32] },
}

impl QkvGrad<'_> {
    fn block(
        &mut self,
        part: usize,
        first_row: usize,
        h: usize,
        d: usize,
        dh: usize,
    ) -> (&mut [f32], usize) {
        let (packed, buf) = match self {
            QkvGrad::Packed(buf) => (true, &mut **buf),
            QkvGrad::Split { q, kv } => {
                if part == 0 {
                    (false, &mut **q)
                } else {
                    (false, &mut **kv)
                }
            }
        };
        let (_, stride, offset) = layout(packed, part, d);
        (&mut buf[first_row * stride + offset + h * dh..], stride)
    }
}

/// Per-call temporaries of the kernels (reused across calls).
#[derive(Clone, Debug, Default)]
pub(crate) struct CoreScratch {
    /// Keys or values of one window and head, transposed (`dh × lk`).
    transposed: Vec<f32>,
    /// Score gradients (`lq × lk`).
    ds: Vec<f32>,
}

/// The sizes of one call.
#[derive(Clone, Copy)]
pub(crate) struct Heads {
    pub d: usize,
    pub heads: usize,
}

/// `ctx ← softmax(Q·Kᵀ/√dh)·V` per window and head (`ctx` is `[nq, D]`); keeps the weights in
/// `probs` (`[nb, heads, lq, lk]`).
pub(crate) fn forward(
    hd: Heads,
    qkv: Qkv<'_>,
    shape: AttnShape,
    probs: &mut [f32],
    ctx: &mut [f32],
    scratch: &mut CoreScratch,
) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU supports AVX2 and FMA (checked at run time just above), which is all
        // `forward_avx2` requires beyond the safe function's own contract.
        #[allow(unsafe_code)]
        unsafe {
            forward_avx2(hd, qkv, shape, probs, ctx, scratch);
        }
        return;
    }
    forward_impl::<Plain>(hd, qkv, shape, probs, ctx, scratch);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn forward_avx2(
    hd: Heads,
    qkv: Qkv<'_>,
    shape: AttnShape,
    probs: &mut [f32],
    ctx: &mut [f32],
    scratch: &mut CoreScratch,
) {
    forward_impl::<Fused>(hd, qkv, shape, probs, ctx, scratch);
}

#[inline(always)]
fn forward_impl<A: MulAdd>(
    Heads { d, heads }: Heads,
    qkv: Qkv<'_>,
    shape: AttnShape,
    probs: &mut [f32],
    ctx: &mut [f32],
    scratch: &mut CoreScratch,
) {
    let dh = d / heads;
    let AttnShape { nb, lq, lk, .. } = shape;
    let scale = 1.0 / (dh as f32).sqrt();
    let kt = &mut scratch.transposed;
    kt.resize(dh * lk, 0.0);
    for b in 0..nb {
        for h in 0..heads {
            let (k, k_rs) = qkv.block(1, b * lk, h, d, dh);
            transpose(kt, k, k_rs, lk, dh);
            let (q, q_rs) = qkv.block(0, b * lq, h, d, dh);
            let p = &mut probs[(b * heads + h) * lq * lk..][..lq * lk];
            A::small_matmul(p, lk, SmallMat::rows(q, q_rs), kt, lk, (lq, dh, lk));
            softmax_rows(p, shape, scale);
            let (v, v_rs) = qkv.block(2, b * lk, h, d, dh);
            let out = &mut ctx[b * lq * d + h * dh..];
            A::small_matmul(out, d, SmallMat::rows(p, lk), v, v_rs, (lq, lk, dh));
        }
    }
}

/// Row-wise softmax of `scale·s` over the visible keys of an `lq × lk` block; masked entries
/// become 0. The exponentials run over the whole block in one loop, so they vectorise.
#[inline(always)]
fn softmax_rows(s: &mut [f32], shape: AttnShape, scale: f32) {
    let (lq, lk) = (shape.lq, shape.lk);
    for i in 0..lq {
        let row = &mut s[i * lk..][..lk];
        let seen = shape.visible(i);
        let mut max = f32::NEG_INFINITY;
        for v in row[..seen].iter_mut() {
            *v *= scale;
            max = max.max(*v);
        }
        for v in row[..seen].iter_mut() {
            *v -= max;
        }
    }
    for v in s[..lq * lk].iter_mut() {
        *v = exp(*v);
    }
    for i in 0..lq {
        let row = &mut s[i * lk..][..lk];
        let seen = shape.visible(i);
        row[seen..].fill(0.0);
        let inv = 1.0 / sum(&row[..seen]);
        for v in row[..seen].iter_mut() {
            *v *= inv;
        }
    }
}

/// Backward of [`forward`]: from the gradient of `ctx` to those of the queries, keys and values
/// (written, not added).
pub(crate) fn backward(
    hd: Heads,
    qkv: Qkv<'_>,
    shape: AttnShape,
    probs: &[f32],
    d_ctx: &[f32],
    grad: QkvGrad<'_>,
    scratch: &mut CoreScratch,
) {
    #[cfg(target_arch = "x86_64")]
    if has_avx2_fma() {
        // SAFETY: the CPU supports AVX2 and FMA (checked at run time just above), which is all
        // `backward_avx2` requires beyond the safe function's own contract.
        #[allow(unsafe_code)]
        unsafe {
            backward_avx2(hd, qkv, shape, probs, d_ctx, grad, scratch);
        }
        return;
    }
    backward_impl::<Plain>(hd, qkv, shape, probs, d_ctx, grad, scratch);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn backward_avx2(
    hd: Heads,
    qkv: Qkv<'_>,
    shape: AttnShape,
    probs: &[f32],
    d_ctx: &[f32],
    grad: QkvGrad<'_>,
    scratch: &mut CoreScratch,
) {
    backward_impl::<Fused>(hd, qkv, shape, probs, d_ctx, grad, scratch);
}

#[inline(always)]
fn backward_impl<A: MulAdd>(
    Heads { d, heads }: Heads,
    qkv: Qkv<'_>,
    shape: AttnShape,
    probs: &[f32],
    d_ctx: &[f32],
    mut grad: QkvGrad<'_>,
    scratch: &mut CoreScratch,
) {
    let dh = d / heads;
    let AttnShape { nb, lq, lk, .. } = shape;
    let scale = 1.0 / (dh as f32).sqrt();
    let CoreScratch { transposed: vt, ds } = scratch;
    vt.resize(dh * lk, 0.0);
    ds.resize(lq * lk, 0.0);
    for b in 0..nb {
        for h in 0..heads {
            let p = &probs[(b * heads + h) * lq * lk..][..lq * lk];
            let d_out = &d_ctx[b * lq * d + h * dh..];
            let (q, q_rs) = qkv.block(0, b * lq, h, d, dh);
            let (k, k_rs) = qkv.block(1, b * lk, h, d, dh);
            let (v, v_rs) = qkv.block(2, b * lk, h, d, dh);
            // dV = Pᵀ·dO.
            let (dv, dv_rs) = grad.block(2, b * lk, h, d, dh);
            let pt = SmallMat::transposed(p, lk);
            A::small_matmul(dv, dv_rs, pt, d_out, d, (lk, lq, dh));
            // dP = dO·Vᵀ, then through the softmax and the 1/√dh: dS = P ⊙ (dP − P·dP)/√dh.
            transpose(vt, v, v_rs, lk, dh);
            A::small_matmul(ds, lk, SmallMat::rows(d_out, d), vt, lk, (lq, dh, lk));
            for i in 0..lq {
                let seen = shape.visible(i);
                let (pi, dsi) = (&p[i * lk..][..seen], &mut ds[i * lk..][..lk]);
                let pdp = dot(pi, &dsi[..seen]);
                for (g, &pj) in dsi.iter_mut().zip(pi) {
                    *g = pj * (*g - pdp) * scale;
                }
                dsi[seen..].fill(0.0);
            }
            // dQ = dS·K, dK = dSᵀ·Q.
            let (dq, dq_rs) = grad.block(0, b * lq, h, d, dh);
            A::small_matmul(dq, dq_rs, SmallMat::rows(ds, lk), k, k_rs, (lq, lk, dh));
            let (dk, dk_rs) = grad.block(1, b * lk, h, d, dh);
            let dst = SmallMat::transposed(ds, lk);
            A::small_matmul(dk, dk_rs, dst, q, q_rs, (lk, lq, dh));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softmax_sums_to_one_and_orders_like_its_input() {
        let mut x = [1.0, 3.0, -2.0, 0.5];
        let shape = AttnShape {
            nb: 1,
            lq: 1,
            lk: 4,
            causal: false,
        };
        softmax_rows(&mut x, shape, 1.0);
        assert!((x.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert!(x[1] > x[0] && x[0] > x[3] && x[3] > x[2]);
        let e = [1.0f64, 3.0, -2.0, 0.5].map(|v| (v - 3.0f64).exp());
        let z: f64 = e.iter().sum();
        for (got, want) in x.iter().zip(e) {
            assert!((f64::from(*got) - want / z).abs() < 1e-6);
        }
    }
}
