//! The recurrent layers' per-step gate arithmetic, fused and vectorised: one pass over a time
//! step's block of `nb` rows computes every gate nonlinearity, the new states and what the
//! backward pass keeps, and one pass computes the step's gate gradients.
//!
//! Each kernel is written once as plain, branch-free element loops (the sigmoid through
//! [`exp`], tanh through a rational approximation, no calls into libm) and compiled three times:
//! for the baseline x86-64 target and, behind run-time checks, with AVX2 and with AVX-512, where
//! the loops vectorise 8 or 16 wide. The loops use only IEEE additions, multiplications,
//! divisions and comparisons (no fused multiply-adds), so the three builds give bitwise identical
//! results and the choice depends on nothing but the CPU.
//!
//! Layout: a step's gate block is `nb` rows of `G·H` values, gate by gate (PyTorch's order); the
//! states are `nb` rows of `H`.
//!
//! Measured with `perf` (NEXT's LSTM, 2×128, history 50, batch 256, one thread): the scalar gate
//! loops with libm's `tanhf` and `expm1f` took about half of a training step before this module,
//! 7 % after it.

use super::kernels::exp;

/// Clamp of [`tanh`]'s argument: beyond it the approximation is 1 to f32 precision.
const TANH_CLAMP: f32 = 7.905_311;

/// tanh to within 4·10⁻⁷ absolute (and 4·10⁻⁷ relative for |x| > 10⁻³): Eigen's rational
/// approximation (`generic_fast_tanh_float`, a degree-13/6 odd/even pair on [−7.905, 7.905]),
/// branch-free so loops over it vectorise.
#[inline(always)]
pub(crate) fn tanh(x: f32) -> f32 {
    const A: [f32; 7] = [
        4.893_524_6e-3,
        6.372_619_3e-4,
        1.485_722_4e-5,
        5.122_297e-8,
        -8.604_672e-11,
        2.000_188e-13,
        -2.760_768_5e-16,
    ];
    const B: [f32; 4] = [4.893_525e-3, 2.268_434_6e-3, 1.185_347_1e-4, 1.198_258_4e-6];
    let x = x.clamp(-TANH_CLAMP, TANH_CLAMP);
    let x2 = x * x;
    let mut p = A[6];
    p = p * x2 + A[5];
    p = p * x2 + A[4];
    p = p * x2 + A[3];
    p = p * x2 + A[2];
    p = p * x2 + A[1];
    p = p * x2 + A[0];
    let mut q = B[3];
    q = q * x2 + B[2];
    q = q * x2 + B[1];
    q = q * x2 + B[0];
    x * p / q
}

/// The logistic function 1 / (1 + e⁻ˣ), branch-free.
#[inline(always)]
pub(crate) fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + exp(-x))
}

/// Defines `$name` (dispatching on the CPU) and `$portable` (the baseline build) from one body.
macro_rules! multiversion {
    ($(#[$meta:meta])* fn $name:ident / $portable:ident ($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn $portable($($arg: $ty),*) $body

        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                #[allow(clippy::too_many_arguments)]
                fn v4($($arg: $ty),*) {
                    $portable($($arg),*)
                }
                #[target_feature(enable = "avx2")]
                #[allow(clippy::too_many_arguments)]
                fn v3($($arg: $ty),*) {
                    $portable($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU supports AVX-512F (checked just above); the body is safe
                    // code, so its slices are bounds-checked as anywhere else.
                    #[allow(unsafe_code)]
                    unsafe {
                        v4($($arg),*)
                    }
                    return;
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU supports AVX2 (checked just above); the body is safe code.
                    #[allow(unsafe_code)]
                    unsafe {
                        v3($($arg),*)
                    }
                    return;
                }
            }
            $portable($($arg),*)
        }
    };
}

/// Lanes of one vector block: the kernels run their element formula on arrays of this many
/// values, copied in and out, which LLVM turns into straight-line vector code (the same formula on
/// single elements handles a width that is not a multiple of it).
const LANES: usize = 16;

/// Runs `$f::<N>` over the first `$n` elements of the slices: the `inout` and `in` slices are
/// read into arrays of `N` (in that order, as the function's arguments), and the arrays it
/// returns are written back to the `inout` slices, then the `out` ones, in blocks of [`LANES`]
/// and then one element at a time.
macro_rules! by_lanes {
    ($n:expr, $f:ident, inout: [$($io:ident),*], in: [$($i:ident),*], out: [$($o:ident),*]) => {{
        let n = $n;
        $(let $io = &mut $io[..n];)*
        $(let $i = &$i[..n];)*
        $(let $o = &mut $o[..n];)*
        let blocks = n / LANES;
        for k in 0..blocks {
            let at = k * LANES;
            let outs = $f::<LANES>($(block::<LANES>($io, at),)* $(block::<LANES>($i, at)),*);
            let mut _next = 0;
            $( $io[at..at + LANES].copy_from_slice(&outs[_next]); _next += 1; )*
            $( $o[at..at + LANES].copy_from_slice(&outs[_next]); _next += 1; )*
        }
        for at in blocks * LANES..n {
            let outs = $f::<1>($([$io[at]],)* $([$i[at]]),*);
            let mut _next = 0;
            $( $io[at] = outs[_next][0]; _next += 1; )*
            $( $o[at] = outs[_next][0]; _next += 1; )*
        }
    }};
}

/// `N` values of `x` from `at`, by value.
#[inline(always)]
fn block<const N: usize>(x: &[f32], at: usize) -> [f32; N] {
    let mut v = [0.0; N];
    v.copy_from_slice(&x[at..at + N]);
    v
}

/// The LSTM cell on `N` lanes: pre-activations `a_i, a_f, a_g, a_o` and `c_prev` to
/// `[i, f, g, o, c, tanh c, h]`.
#[inline(always)]
fn lstm_cell<const N: usize>(
    ai: [f32; N],
    af: [f32; N],
    ag: [f32; N],
    ao: [f32; N],
    cp: [f32; N],
) -> [[f32; N]; 7] {
    let mut out = [[0.0; N]; 7];
    for j in 0..N {
        let i = sigmoid(ai[j]);
        let f = sigmoid(af[j]);
        let g = tanh(ag[j]);
        let o = sigmoid(ao[j]);
        let cell = f * cp[j] + i * g;
        let t = tanh(cell);
        out[0][j] = i;
        out[1][j] = f;
        out[2][j] = g;
        out[3][j] = o;
        out[4][j] = cell;
        out[5][j] = t;
        out[6][j] = o * t;
    }
    out
}

/// The LSTM cell's backward on `N` lanes: the cell gradient `dc` carried from step t + 1, the
/// activations, `tanh c`, `c_prev` and `dh` to `[dc carried to t − 1, d a_i, d a_f, d a_g,
/// d a_o]`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn lstm_cell_backward<const N: usize>(
    dc: [f32; N],
    i: [f32; N],
    f: [f32; N],
    g: [f32; N],
    o: [f32; N],
    tc: [f32; N],
    cp: [f32; N],
    dh: [f32; N],
) -> [[f32; N]; 5] {
    let mut out = [[0.0; N]; 5];
    for j in 0..N {
        let t = tc[j];
        let dcell = dc[j] + dh[j] * o[j] * (1.0 - t * t);
        out[0][j] = dcell * f[j];
        out[1][j] = dcell * g[j] * i[j] * (1.0 - i[j]);
        out[2][j] = dcell * cp[j] * f[j] * (1.0 - f[j]);
        out[3][j] = dcell * i[j] * (1.0 - g[j] * g[j]);
        out[4][j] = dh[j] * t * o[j] * (1.0 - o[j]);
    }
    out
}

/// The GRU cell on `N` lanes: input and recurrent projections of r, z, n and `h_prev` to
/// `[r, z, n, h]`.
#[inline(always)]
fn gru_cell<const N: usize>(
    ir: [f32; N],
    iz: [f32; N],
    i_n: [f32; N],
    hr: [f32; N],
    hz: [f32; N],
    h_n: [f32; N],
    hp: [f32; N],
) -> [[f32; N]; 4] {
    let mut out = [[0.0; N]; 4];
    for j in 0..N {
        let r = sigmoid(ir[j] + hr[j]);
        let z = sigmoid(iz[j] + hz[j]);
        let n = tanh(i_n[j] + r * h_n[j]);
        out[0][j] = r;
        out[1][j] = z;
        out[2][j] = n;
        out[3][j] = (1.0 - z) * n + z * hp[j];
    }
    out
}

/// The GRU cell's backward on `N` lanes: the gradient already held for `h_prev`, then `r, z,
/// n`, the recurrent n projection, `h_prev` and `dh` to `[dh_prev + dh·z, d a_r, d a_z, d a_n,
/// d a_r, d a_z, d (gh_n)]` (the input projections' three gradients, then the recurrent ones').
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gru_cell_backward<const N: usize>(
    dhp: [f32; N],
    r: [f32; N],
    z: [f32; N],
    n: [f32; N],
    h_n: [f32; N],
    hp: [f32; N],
    dh: [f32; N],
) -> [[f32; N]; 7] {
    let mut out = [[0.0; N]; 7];
    for j in 0..N {
        let d = dh[j];
        let da_n = d * (1.0 - z[j]) * (1.0 - n[j] * n[j]);
        let da_z = d * (hp[j] - n[j]) * z[j] * (1.0 - z[j]);
        let da_r = da_n * h_n[j] * r[j] * (1.0 - r[j]);
        out[0][j] = dhp[j] + d * z[j];
        out[1][j] = da_r;
        out[2][j] = da_z;
        out[3][j] = da_n;
        out[4][j] = da_r;
        out[5][j] = da_z;
        out[6][j] = da_n * r[j];
    }
    out
}

multiversion! {
    /// One LSTM step over `nb = c.len() / hd` rows. `gates` holds the pre-activations
    /// `a = W_ih x + W_hh h + b` `(nb, 4H)` and is overwritten by the activations i, f, g, o;
    /// `c_prev` is the previous cell state (zeros at t = 0). Writes the cell state `c`, its tanh
    /// `tc` and the output `h = o ⊙ tanh(c)`.
    fn lstm_step_forward / lstm_step_forward_portable(
        gates: &mut [f32],
        c_prev: &[f32],
        c: &mut [f32],
        tc: &mut [f32],
        h: &mut [f32],
        hd: usize,
    ) {
        let rows = gates
            .chunks_exact_mut(4 * hd)
            .zip(c_prev.chunks_exact(hd))
            .zip(c.chunks_exact_mut(hd))
            .zip(tc.chunks_exact_mut(hd))
            .zip(h.chunks_exact_mut(hd));
        for ((((a, cp), c), tc), h) in rows {
            let (ai, rest) = a.split_at_mut(hd);
            let (af, rest) = rest.split_at_mut(hd);
            let (ag, ao) = rest.split_at_mut(hd);
            by_lanes!(hd, lstm_cell, inout: [ai, af, ag, ao], in: [cp], out: [c, tc, h]);
        }
    }
}

multiversion! {
    /// The backward of [`lstm_step_forward`] for one step: from the activations `gates`
    /// `(nb, 4H)`, `tc = tanh(c_t)`, `c_prev = c_{t−1}`, the gradient `dh` of the step's output
    /// (from above and from step t + 1) and `dc`, the cell gradient carried from step t + 1,
    /// writes the pre-activation gradients `d_pre` `(nb, 4H)` and replaces `dc` by the gradient
    /// carried to step t − 1.
    fn lstm_step_backward / lstm_step_backward_portable(
        gates: &[f32],
        tc: &[f32],
        c_prev: &[f32],
        dh: &[f32],
        dc: &mut [f32],
        d_pre: &mut [f32],
        hd: usize,
    ) {
        let rows = gates
            .chunks_exact(4 * hd)
            .zip(tc.chunks_exact(hd))
            .zip(c_prev.chunks_exact(hd))
            .zip(dh.chunks_exact(hd))
            .zip(dc.chunks_exact_mut(hd))
            .zip(d_pre.chunks_exact_mut(4 * hd));
        for (((((a, tc), cp), dh), dc), d) in rows {
            let (ai, rest) = a.split_at(hd);
            let (af, rest) = rest.split_at(hd);
            let (ag, ao) = rest.split_at(hd);
            let (di, rest) = d.split_at_mut(hd);
            let (df, rest) = rest.split_at_mut(hd);
            let (dg, d_o) = rest.split_at_mut(hd);
            by_lanes!(
                hd,
                lstm_cell_backward,
                inout: [dc],
                in: [ai, af, ag, ao, tc, cp, dh],
                out: [di, df, dg, d_o]
            );
        }
    }
}

multiversion! {
    /// One GRU step over `nb = h.len() / hd` rows: from the input projections `gi = W_i x + b_i`
    /// and the recurrent ones `gh = W_h h_{t−1} + b_h` (both `(nb, 3H)`, gates r, z, n) and the
    /// previous state `h_prev` (zeros at t = 0), writes the gates `r`, `z`, `n` and the output
    /// `h = (1 − z) ⊙ n + z ⊙ h_prev`.
    fn gru_step_forward / gru_step_forward_portable(
        gi: &[f32],
        gh: &[f32],
        h_prev: &[f32],
        r: &mut [f32],
        z: &mut [f32],
        n: &mut [f32],
        h: &mut [f32],
        hd: usize,
    ) {
        let rows = gi
            .chunks_exact(3 * hd)
            .zip(gh.chunks_exact(3 * hd))
            .zip(h_prev.chunks_exact(hd))
            .zip(r.chunks_exact_mut(hd))
            .zip(z.chunks_exact_mut(hd))
            .zip(n.chunks_exact_mut(hd))
            .zip(h.chunks_exact_mut(hd));
        for ((((((gi, gh), hp), r), z), n), h) in rows {
            let (ir, rest) = gi.split_at(hd);
            let (iz, i_n) = rest.split_at(hd);
            let (hr, rest) = gh.split_at(hd);
            let (hz, h_n) = rest.split_at(hd);
            by_lanes!(hd, gru_cell, inout: [], in: [ir, iz, i_n, hr, hz, h_n, hp], out: [r, z, n, h]);
        }
    }
}

multiversion! {
    /// The backward of [`gru_step_forward`] for one step: from the gates, `gh` (for its n part
    /// `W_hn h + b_hn`), `h_prev` and `dh` (the gradient of the step's output, from above and
    /// from step t + 1), writes the gradients of the input projections `d_gi` and of the
    /// recurrent ones `d_gh` (`(nb, 3H)`), and adds the direct part `dh·z` of the gradient of
    /// `h_prev` to `dh_prev`.
    fn gru_step_backward / gru_step_backward_portable(
        r: &[f32],
        z: &[f32],
        n: &[f32],
        gh: &[f32],
        h_prev: &[f32],
        dh: &[f32],
        d_gi: &mut [f32],
        d_gh: &mut [f32],
        dh_prev: &mut [f32],
        hd: usize,
    ) {
        let rows = r
            .chunks_exact(hd)
            .zip(z.chunks_exact(hd))
            .zip(n.chunks_exact(hd))
            .zip(gh.chunks_exact(3 * hd))
            .zip(h_prev.chunks_exact(hd))
            .zip(dh.chunks_exact(hd))
            .zip(d_gi.chunks_exact_mut(3 * hd))
            .zip(d_gh.chunks_exact_mut(3 * hd))
            .zip(dh_prev.chunks_exact_mut(hd));
        for ((((((((r, z), n), gh), hp), dh), dgi), dgh), dhp) in rows {
            let h_n = &gh[2 * hd..];
            let (ir, rest) = dgi.split_at_mut(hd);
            let (iz, i_n) = rest.split_at_mut(hd);
            let (hr, rest) = dgh.split_at_mut(hd);
            let (hz, hn) = rest.split_at_mut(hd);
            by_lanes!(
                hd,
                gru_cell_backward,
                inout: [dhp],
                in: [r, z, n, h_n, hp, dh],
                out: [ir, iz, i_n, hr, hz, hn]
            );
        }
    }
}

/// Columns of one block of [`row_times_matrix`]: 8 AVX-512 registers of accumulators.
const GEMV_COLUMNS: usize = 128;

/// `acc[j] += a_p·b[p][c0 + j]` over `p` for one block of `N` columns (plain multiply and add,
/// `p` ascending).
#[inline(always)]
fn gemv_block<const N: usize>(a: &[f32], b: &[f32], n: usize, c0: usize, out: &mut [f32]) {
    let mut acc = [0.0f32; N];
    acc.copy_from_slice(&out[c0..c0 + N]);
    for (p, &av) in a.iter().enumerate() {
        let row = &b[p * n + c0..p * n + c0 + N];
        for j in 0..N {
            acc[j] += av * row[j];
        }
    }
    out[c0..c0 + N].copy_from_slice(&acc);
}

multiversion! {
    /// `out += a·b` for one row `a` (`k` values) and a row-major `k × n` matrix `b`: the
    /// recurrent product of a one-window step, where `gemm`'s packing of `b` at every call
    /// dominated. Columns go in blocks of 128 held in registers, the rest one by one.
    fn row_times_matrix / row_times_matrix_portable(out: &mut [f32], a: &[f32], b: &[f32], n: usize) {
        let k = a.len();
        let b = &b[..k * n];
        let blocks = n / GEMV_COLUMNS;
        for blk in 0..blocks {
            gemv_block::<GEMV_COLUMNS>(a, b, n, blk * GEMV_COLUMNS, out);
        }
        for c0 in blocks * GEMV_COLUMNS..n {
            gemv_block::<1>(a, b, n, c0, out);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tanh_is_within_4e_7_of_std() {
        let mut worst = 0.0f64;
        let mut x = -12.0f32;
        while x < 12.0 {
            let err = (f64::from(tanh(x)) - f64::from(x).tanh()).abs();
            worst = worst.max(err);
            if x.abs() > 1e-3 {
                assert!(
                    err <= 4e-7 * f64::from(x).tanh().abs() + 1e-12,
                    "{x}: {err}"
                );
            }
            x += 0.000_937;
        }
        assert!(worst < 4e-7, "worst absolute error {worst}");
        assert_eq!(tanh(0.0), 0.0);
        assert_eq!(tanh(1e4), -tanh(-1e4));
        assert!(tanh(f32::INFINITY) <= 1.0 && tanh(f32::NEG_INFINITY) >= -1.0);
    }

    #[test]
    fn sigmoid_matches_its_definition() {
        for x in [-20.0f32, -3.0, -0.5, 0.0, 0.25, 4.0, 30.0] {
            let want = 1.0 / (1.0 + f64::from(-x).exp());
            assert!((f64::from(sigmoid(x)) - want).abs() < 1e-7, "{x}");
        }
    }

    fn values(n: usize, k: f32) -> Vec<f32> {
        (0..n).map(|i| 3.0 * (k * i as f32).sin()).collect()
    }

    fn bits(v: &[f32]) -> Vec<u32> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The LSTM step against its equations in f64, and the dispatched (vectorised) build
    /// against the portable one bit for bit, over a width that leaves a vector remainder.
    #[test]
    fn lstm_steps_match_the_equations_and_every_build_agrees() {
        let (nb, hd) = (3, 21);
        let pre = values(nb * 4 * hd, 0.37);
        let cp = values(nb * hd, 0.11);
        type Fwd = fn(&mut [f32], &[f32], &mut [f32], &mut [f32], &mut [f32], usize);
        let run = |f: Fwd| {
            let (mut a, mut c, mut tc, mut h) = (
                pre.clone(),
                vec![0.0; nb * hd],
                vec![0.0; nb * hd],
                vec![0.0; nb * hd],
            );
            f(&mut a, &cp, &mut c, &mut tc, &mut h, hd);
            (a, c, tc, h)
        };
        let fast = run(lstm_step_forward);
        let plain = run(lstm_step_forward_portable);
        assert_eq!(bits(&fast.0), bits(&plain.0));
        assert_eq!(bits(&fast.3), bits(&plain.3));
        let s = |v: f32| 1.0 / (1.0 + (-f64::from(v)).exp());
        for b in 0..nb {
            for j in 0..hd {
                let a = &pre[b * 4 * hd..];
                let cell = s(a[hd + j]) * f64::from(cp[b * hd + j])
                    + s(a[j]) * f64::from(a[2 * hd + j]).tanh();
                let h = s(a[3 * hd + j]) * cell.tanh();
                assert!((f64::from(fast.1[b * hd + j]) - cell).abs() < 1e-6);
                assert!((f64::from(fast.3[b * hd + j]) - h).abs() < 1e-6);
            }
        }
        let dh = values(nb * hd, 0.53);
        type Bwd = fn(&[f32], &[f32], &[f32], &[f32], &mut [f32], &mut [f32], usize);
        let back = |f: Bwd| {
            let (mut dc, mut d) = (values(nb * hd, 0.29), vec![0.0; nb * 4 * hd]);
            f(&fast.0, &fast.2, &cp, &dh, &mut dc, &mut d, hd);
            (dc, d)
        };
        let (x, y) = (back(lstm_step_backward), back(lstm_step_backward_portable));
        assert_eq!(bits(&x.0), bits(&y.0));
        assert_eq!(bits(&x.1), bits(&y.1));
    }

    #[test]
    fn row_times_matrix_adds_the_product_in_every_build() {
        let (k, n) = (7, 2 * GEMV_COLUMNS + 5);
        let (a, b) = (values(k, 0.3), values(k * n, 0.7));
        let mut fast = values(n, 0.1);
        let mut plain = fast.clone();
        let start = fast.clone();
        row_times_matrix(&mut fast, &a, &b, n);
        row_times_matrix_portable(&mut plain, &a, &b, n);
        assert_eq!(bits(&fast), bits(&plain));
        for j in 0..n {
            let want: f64 = f64::from(start[j])
                + (0..k)
                    .map(|p| f64::from(a[p]) * f64::from(b[p * n + j]))
                    .sum::<f64>();
            assert!((f64::from(fast[j]) - want).abs() < 1e-4, "{j}");
        }
    }

    #[test]
    fn gru_steps_agree_in_every_build() {
        let (nb, hd) = (2, 19);
        let (gi, gh, hp) = (
            values(nb * 3 * hd, 0.41),
            values(nb * 3 * hd, 0.23),
            values(nb * hd, 0.7),
        );
        type Fwd =
            fn(&[f32], &[f32], &[f32], &mut [f32], &mut [f32], &mut [f32], &mut [f32], usize);
        let run = |f: Fwd| {
            let mut out = vec![vec![0.0; nb * hd]; 4];
            let [r, z, n, h] = &mut out[..] else {
                unreachable!()
            };
            f(&gi, &gh, &hp, r, z, n, h, hd);
            out
        };
        let (fast, plain) = (run(gru_step_forward), run(gru_step_forward_portable));
        for (a, b) in fast.iter().zip(&plain) {
            assert_eq!(bits(a), bits(b));
        }
        let s = |v: f32| 1.0 / (1.0 + (-f64::from(v)).exp());
        let (j, b) = (5, 1);
        let (i3, i1) = (b * 3 * hd, b * hd);
        let r = s(gi[i3 + j] + gh[i3 + j]);
        let z = s(gi[i3 + hd + j] + gh[i3 + hd + j]);
        let n = (f64::from(gi[i3 + 2 * hd + j]) + r * f64::from(gh[i3 + 2 * hd + j])).tanh();
        let want = (1.0 - z) * n + z * f64::from(hp[i1 + j]);
        assert!((f64::from(fast[3][i1 + j]) - want).abs() < 1e-6);
        let dh = values(nb * hd, 0.31);
        type Bwd = fn(
            &[f32],
            &[f32],
            &[f32],
            &[f32],
            &[f32],
            &[f32],
            &mut [f32],
            &mut [f32],
            &mut [f32],
            usize,
        );
        let back = |f: Bwd| {
            let (mut a, mut c, mut d) = (
                vec![0.0; nb * 3 * hd],
                vec![0.0; nb * 3 * hd],
                vec![0.0; nb * hd],
            );
            f(
                &fast[0], &fast[1], &fast[2], &gh, &hp, &dh, &mut a, &mut c, &mut d, hd,
            );
            [a, c, d]
        };
        for (a, b) in back(gru_step_backward)
            .iter()
            .zip(&back(gru_step_backward_portable))
        {
            assert_eq!(bits(a), bits(b));
        }
    }
}
