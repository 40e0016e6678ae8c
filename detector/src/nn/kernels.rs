//! Small vector kernels shared by the layers: sums in a fixed order, a fast `exp`, and small
//! matrix products for the attention blocks.
//!
//! Reductions use eight partial sums combined in a fixed tree, so they vectorise and always add in
//! the same order (bitwise-reproducible results). Hot kernels are written once, generic over
//! [`MulAdd`], and compiled twice: for the baseline x86-64 target and, behind a run-time check
//! ([`has_avx2_fma`]), with AVX2 and fused multiply-add. The choice depends only on the CPU, so
//! results are reproducible on a given machine.

/// How a kernel computes `a·b + c` and small matrix products.
pub(crate) trait MulAdd {
    /// `a·b + c`.
    fn mul_add(a: f32, b: f32, c: f32) -> f32;

    /// `c ← a·b` for small matrices; see [`small_matmul_portable`] for the layout.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn small_matmul(
        c: &mut [f32],
        c_rs: usize,
        a: SmallMat<'_>,
        b: &[f32],
        b_rs: usize,
        mkn: (usize, usize, usize),
    ) {
        small_matmul_portable::<Self>(c, c_rs, a, b, b_rs, mkn);
    }
}

/// Two roundings: a multiply, then an add (any CPU).
pub(crate) struct Plain;

impl MulAdd for Plain {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

/// One rounding (`vfmadd`); used inside functions compiled with the `fma` target feature, where
/// the small products take the AVX-512 kernel, or the AVX2 one on CPUs without AVX-512. Both
/// compute every output as the same chain of fused multiply-adds, so they agree bit for bit.
pub(crate) struct Fused;

impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }

    #[inline(always)]
    fn small_matmul(
        c: &mut [f32],
        c_rs: usize,
        a: SmallMat<'_>,
        b: &[f32],
        b_rs: usize,
        mkn: (usize, usize, usize),
    ) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above); the kernel checks the
            // slices' extents itself.
            #[allow(unsafe_code)]
            unsafe {
                avx512::small_matmul(c, c_rs, a, b, b_rs, mkn);
            }
            return;
        }
        #[cfg(target_arch = "x86_64")]
        if has_avx2_fma() {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above); the kernel checks the
            // slices' extents itself.
            #[allow(unsafe_code)]
            unsafe {
                avx2::small_matmul(c, c_rs, a, b, b_rs, mkn);
            }
            return;
        }
        small_matmul_portable::<Self>(c, c_rs, a, b, b_rs, mkn);
    }
}

/// True when the CPU has AVX2 and FMA (std caches the answer).
pub(crate) fn has_avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The left operand of a small product: element `(i, p)` is `data[i·rs + p·cs]` (so a transposed
/// view costs nothing).
#[derive(Clone, Copy)]
pub(crate) struct SmallMat<'a> {
    pub data: &'a [f32],
    pub rs: usize,
    pub cs: usize,
}

impl<'a> SmallMat<'a> {
    /// Row-major with rows `rs` apart.
    pub(crate) fn rows(data: &'a [f32], rs: usize) -> Self {
        Self { data, rs, cs: 1 }
    }

    /// The transpose of a row-major matrix with rows `rs` apart.
    pub(crate) fn transposed(data: &'a [f32], rs: usize) -> Self {
        Self {
            data,
            rs: 1,
            cs: rs,
        }
    }

    #[inline(always)]
    fn at(&self, i: usize, p: usize) -> f32 {
        self.data[i * self.rs + p * self.cs]
    }
}

/// Panics unless a `rows × cols` view with strides (`rs`, `cs`) fits in `len` values.
#[inline(always)]
fn check_extent(len: usize, rows: usize, cols: usize, rs: usize, cs: usize) {
    if rows > 0 && cols > 0 {
        assert!(
            (rows - 1) * rs + (cols - 1) * cs < len,
            "small_matmul: operand overruns its slice"
        );
    }
}

/// `c ← a·b`: `a` is `m × k` (see [`SmallMat`]), `b` is `k × n` with rows `b_rs` apart, `c` is
/// `m × n` with rows `c_rs` apart. Each output is `Σ_p a_ip·b_pj` accumulated over `p` ascending.
#[inline(always)]
pub(crate) fn small_matmul_portable<A: MulAdd + ?Sized>(
    c: &mut [f32],
    c_rs: usize,
    a: SmallMat<'_>,
    b: &[f32],
    b_rs: usize,
    (m, k, n): (usize, usize, usize),
) {
    for i in 0..m {
        let ci = &mut c[i * c_rs..][..n];
        ci.fill(0.0);
        for p in 0..k {
            let aip = a.at(i, p);
            for (cv, &bv) in ci.iter_mut().zip(&b[p * b_rs..][..n]) {
                *cv = A::mul_add(aip, bv, *cv);
            }
        }
    }
}

/// The AVX2 + FMA small-product kernel: blocks of 4 rows × 16 columns of `c` in registers, masked
/// loads and stores for the last columns. Measured on the attention blocks (20 × 24 × 20 and
/// 20 × 20 × 24) it ran 2–3 times faster than the auto-vectorised portable loop.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx2 {
    use std::arch::x86_64::{
        __m256, __m256i, _mm256_fmadd_ps, _mm256_loadu_ps, _mm256_maskload_ps, _mm256_maskstore_ps,
        _mm256_set1_ps, _mm256_setr_epi32, _mm256_setzero_ps, _mm256_storeu_ps,
    };

    use super::{SmallMat, check_extent};

    /// A lane mask with the first `w` (1..=8) lanes set.
    #[target_feature(enable = "avx2")]
    fn mask(w: usize) -> __m256i {
        let w = w as i32;
        let on = |l: i32| if l < w { -1 } else { 0 };
        _mm256_setr_epi32(on(0), on(1), on(2), on(3), on(4), on(5), on(6), on(7))
    }

    /// `c ← a·b`, as [`super::small_matmul_portable`] (fused multiply-adds, same order over `p`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) fn small_matmul(
        c: &mut [f32],
        c_rs: usize,
        a: SmallMat<'_>,
        b: &[f32],
        b_rs: usize,
        (m, k, n): (usize, usize, usize),
    ) {
        if m == 0 || n == 0 {
            return;
        }
        check_extent(c.len(), m, n, c_rs, 1);
        if k == 0 {
            for i in 0..m {
                c[i * c_rs..][..n].fill(0.0);
            }
            return;
        }
        check_extent(a.data.len(), m, k, a.rs, a.cs);
        check_extent(b.len(), k, n, b_rs, 1);
        let mut i = 0;
        while i < m {
            let rows = (m - i).min(4);
            let mut j = 0;
            while j < n {
                // Two vectors per row when more than one is left (8 independent accumulators keep
                // both FMA pipes busy), else one, masked if partial.
                let left = n - j;
                let (w, cols) = if left > 8 {
                    ((left - 8).min(8), 8 + (left - 8).min(8))
                } else {
                    (left, left)
                };
                match (rows, cols > 8) {
                    (4, true) => block::<4, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (3, true) => block::<3, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (2, true) => block::<2, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (_, true) => block::<1, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (4, false) => block::<4, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (3, false) => block::<3, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (2, false) => block::<2, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (_, false) => block::<1, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                }
                j += cols;
            }
            i += rows;
        }
    }

    /// Rows `i..i + R` and `V` vectors of columns from `j` (all full but the last, which has `w`
    /// lanes, 1..=8) of `c`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    fn block<const R: usize, const V: usize>(
        c: &mut [f32],
        c_rs: usize,
        a: SmallMat<'_>,
        b: &[f32],
        b_rs: usize,
        k: usize,
        i: usize,
        j: usize,
        w: usize,
    ) {
        let mut acc: [[__m256; V]; R] = [[_mm256_setzero_ps(); V]; R];
        let lanes = mask(w);
        let (ap, bp, cp) = (a.data.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        for p in 0..k {
            let mut bv = [_mm256_setzero_ps(); V];
            for (v, slot) in bv.iter_mut().enumerate() {
                // SAFETY: `small_matmul` checked that rows `..m` × columns `..k` of `a`, rows
                // `..k` × columns `..n` of `b` and rows `..m` × columns `..n` of `c` lie inside
                // their slices; this reads `b` at row p < k, columns j + 8v.. j + 8v + 8 ≤ n for
                // full vectors, and only the first w lanes (≤ n) of the last, masked one.
                *slot = unsafe {
                    let row = bp.add(p * b_rs + j + 8 * v);
                    if v + 1 < V || w == 8 {
                        _mm256_loadu_ps(row)
                    } else {
                        _mm256_maskload_ps(row, lanes)
                    }
                };
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                // SAFETY: as above, (i + r, p) is inside `a`'s checked extent (i + r < m).
                let av = _mm256_set1_ps(unsafe { *ap.add((i + r) * a.rs + p * a.cs) });
                for (acc_rv, &bvv) in acc_r.iter_mut().zip(&bv) {
                    *acc_rv = _mm256_fmadd_ps(av, bvv, *acc_rv);
                }
            }
        }
        for (r, acc_r) in acc.iter().enumerate() {
            for (v, &value) in acc_r.iter().enumerate() {
                // SAFETY: row i + r < m and the columns written (all 8 lanes of full vectors, the
                // first w of the last) are < n: inside `c`'s checked extent.
                unsafe {
                    let row = cp.add((i + r) * c_rs + j + 8 * v);
                    if v + 1 < V || w == 8 {
                        _mm256_storeu_ps(row, value);
                    } else {
                        _mm256_maskstore_ps(row, lanes, value);
                    }
                }
            }
        }
    }
}

/// The AVX-512 small-product kernel: [`avx2`]'s with 16-lane vectors, blocks of 4 rows × 32
/// columns. Measured in interleaved runs on this (busy, 2-core) machine, the paper-sized
/// single-window prediction took p50 117–126 µs with it against 131–136 µs with the AVX2 kernel.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod avx512 {
    use std::arch::x86_64::{
        __m512, __mmask16, _mm512_fmadd_ps, _mm512_loadu_ps, _mm512_mask_storeu_ps,
        _mm512_maskz_loadu_ps, _mm512_set1_ps, _mm512_setzero_ps, _mm512_storeu_ps,
    };

    use super::{SmallMat, check_extent};

    /// A lane mask with the first `w` (1..=16) lanes set.
    fn mask(w: usize) -> __mmask16 {
        ((1u32 << w) - 1) as __mmask16
    }

    /// `c ← a·b`, as [`super::small_matmul_portable`] (fused multiply-adds, same order over `p`).
    #[target_feature(enable = "avx512f")]
    pub(super) fn small_matmul(
        c: &mut [f32],
        c_rs: usize,
        a: SmallMat<'_>,
        b: &[f32],
        b_rs: usize,
        (m, k, n): (usize, usize, usize),
    ) {
        if m == 0 || n == 0 {
            return;
        }
        check_extent(c.len(), m, n, c_rs, 1);
        if k == 0 {
            for i in 0..m {
                c[i * c_rs..][..n].fill(0.0);
            }
            return;
        }
        check_extent(a.data.len(), m, k, a.rs, a.cs);
        check_extent(b.len(), k, n, b_rs, 1);
        let mut i = 0;
        while i < m {
            let rows = (m - i).min(4);
            let mut j = 0;
            while j < n {
                // Two vectors per row when more than one is left, else one, masked if partial.
                let left = n - j;
                let (w, cols) = if left > 16 {
                    ((left - 16).min(16), 16 + (left - 16).min(16))
                } else {
                    (left, left)
                };
                match (rows, cols > 16) {
                    (4, true) => block::<4, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (3, true) => block::<3, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (2, true) => block::<2, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (_, true) => block::<1, 2>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (4, false) => block::<4, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (3, false) => block::<3, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (2, false) => block::<2, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                    (_, false) => block::<1, 1>(c, c_rs, a, b, b_rs, k, i, j, w),
                }
                j += cols;
            }
            i += rows;
        }
    }

    /// Rows `i..i + R` and `V` vectors of columns from `j` (all full but the last, which has `w`
    /// lanes, 1..=16) of `c`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn block<const R: usize, const V: usize>(
        c: &mut [f32],
        c_rs: usize,
        a: SmallMat<'_>,
        b: &[f32],
        b_rs: usize,
        k: usize,
        i: usize,
        j: usize,
        w: usize,
    ) {
        let mut acc: [[__m512; V]; R] = [[_mm512_setzero_ps(); V]; R];
        let lanes = mask(w);
        let (ap, bp, cp) = (a.data.as_ptr(), b.as_ptr(), c.as_mut_ptr());
        for p in 0..k {
            let mut bv = [_mm512_setzero_ps(); V];
            for (v, slot) in bv.iter_mut().enumerate() {
                // SAFETY: `small_matmul` checked that rows `..m` × columns `..k` of `a`, rows
                // `..k` × columns `..n` of `b` and rows `..m` × columns `..n` of `c` lie inside
                // their slices; this reads `b` at row p < k, columns j + 16v.. j + 16v + 16 ≤ n for
                // full vectors, and only the first w lanes (≤ n) of the last, masked one.
                *slot = unsafe {
                    let row = bp.add(p * b_rs + j + 16 * v);
                    if v + 1 < V || w == 16 {
                        _mm512_loadu_ps(row)
                    } else {
                        _mm512_maskz_loadu_ps(lanes, row)
                    }
                };
            }
            for (r, acc_r) in acc.iter_mut().enumerate() {
                // SAFETY: as above, (i + r, p) is inside `a`'s checked extent (i + r < m).
                let av = _mm512_set1_ps(unsafe { *ap.add((i + r) * a.rs + p * a.cs) });
                for (acc_rv, &bvv) in acc_r.iter_mut().zip(&bv) {
                    *acc_rv = _mm512_fmadd_ps(av, bvv, *acc_rv);
                }
            }
        }
        for (r, acc_r) in acc.iter().enumerate() {
            for (v, &value) in acc_r.iter().enumerate() {
                // SAFETY: row i + r < m and the columns written (all 16 lanes of full vectors, the
                // first w of the last) are < n: inside `c`'s checked extent.
                unsafe {
                    let row = cp.add((i + r) * c_rs + j + 16 * v);
                    if v + 1 < V || w == 16 {
                        _mm512_storeu_ps(row, value);
                    } else {
                        _mm512_mask_storeu_ps(row, lanes, value);
                    }
                }
            }
        }
    }
}

/// `t ← aᵀ`: `a` is `rows × cols` with rows `a_rs` apart, `t` is `cols × rows`, contiguous.
#[inline(always)]
pub(crate) fn transpose(t: &mut [f32], a: &[f32], a_rs: usize, rows: usize, cols: usize) {
    for r in 0..rows {
        for (c, &v) in a[r * a_rs..][..cols].iter().enumerate() {
            t[c * rows + r] = v;
        }
    }
}

/// `y ← y + x`.
#[inline]
pub(crate) fn add_assign(y: &mut [f32], x: &[f32]) {
    for (yi, &xi) in y.iter_mut().zip(x) {
        *yi += xi;
    }
}

/// `y ← y + x`, row by row: `x` is one row repeated over every row of `y` (rows of `x.len()`).
#[inline]
pub(crate) fn add_row_to_rows(y: &mut [f32], x: &[f32]) {
    for row in y.chunks_exact_mut(x.len()) {
        add_assign(row, x);
    }
}

/// `acc ← acc + Σ_rows x`: the column sums of a row-major matrix with rows of `acc.len()`.
#[inline]
pub(crate) fn add_column_sums(acc: &mut [f32], x: &[f32]) {
    for row in x.chunks_exact(acc.len()) {
        add_assign(acc, row);
    }
}

/// Σ x in a fixed order (eight lanes, then a tree).
#[inline]
pub(crate) fn sum(x: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let chunks = x.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            acc[k] += c[k];
        }
    }
    let mut tail = 0.0;
    for &v in rest {
        tail += v;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// Σ a·b in a fixed order (eight lanes, then a tree).
#[inline]
pub(crate) fn dot(a: &[f32], b: &[f32]) -> f32 {
    debug_assert_eq!(a.len(), b.len());
    let mut acc = [0.0f32; 8];
    let ca = a.chunks_exact(8);
    let cb = b.chunks_exact(8);
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            acc[k] += x[k] * y[k];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    ((acc[0] + acc[4]) + (acc[1] + acc[5])) + ((acc[2] + acc[6]) + (acc[3] + acc[7])) + tail
}

/// eˣ to about 2 ulp for x in [-87, 88] (clamped outside), branch-free so loops over it
/// vectorise. Cody–Waite reduction x = n·ln2 + r, |r| ≤ ln2/2, then a degree-7 Taylor polynomial
/// (truncation error below 6e-9 relative) and 2ⁿ assembled in the exponent bits.
#[inline(always)]
pub(crate) fn exp(x: f32) -> f32 {
    const LN2_HI: f32 = 0.693_145_75;
    const LN2_LO: f32 = 1.428_606_8e-6;
    // 1.5·2²³: adding and subtracting it rounds to the nearest integer without a call.
    const ROUND: f32 = 12_582_912.0;
    let x = x.clamp(-87.0, 88.0);
    let k = x * std::f32::consts::LOG2_E + ROUND;
    let n = k - ROUND;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    let mut p = 1.0 / 5040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // n = k − ROUND is an integer in [−126, 127] and k lies in ROUND's binade, where the ulp is
    // 1: its bits are ROUND's plus n (integer arithmetic, which vectorises where the float to
    // integer conversion does not).
    let n_int = k.to_bits().wrapping_sub(ROUND.to_bits()).wrapping_add(127);
    let scale = f32::from_bits(n_int << 23);
    p * scale
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_is_within_a_few_ulp_of_std() {
        let mut worst = 0.0f64;
        let mut x = -87.0f32;
        while x < 88.0 {
            let got = f64::from(exp(x));
            let want = f64::from(x).exp();
            worst = worst.max(((got - want) / want).abs());
            x += 0.0137;
        }
        assert!(worst < 3.0e-7, "worst relative error {worst}");
        assert_eq!(exp(0.0), 1.0);
        // Clamped, not infinite or NaN, outside the range.
        assert!(exp(-1000.0) > 0.0 && exp(-1000.0) < 1e-37);
        assert!(exp(1000.0).is_finite());
    }

    #[test]
    fn sums_and_dots_match_f64() {
        let x: Vec<f32> = (0..37).map(|i| (i as f32 * 0.7).sin()).collect();
        let y: Vec<f32> = (0..37).map(|i| (i as f32 * 0.3).cos()).collect();
        let s: f64 = x.iter().map(|&v| f64::from(v)).sum();
        let d: f64 = x
            .iter()
            .zip(&y)
            .map(|(&a, &b)| f64::from(a) * f64::from(b))
            .sum();
        assert!((f64::from(sum(&x)) - s).abs() < 1e-5);
        assert!((f64::from(dot(&x, &y)) - d).abs() < 1e-5);
    }

    #[test]
    fn the_simd_kernels_match_the_portable_one_bit_for_bit() {
        for (m, k, n) in [
            (20, 24, 20),
            (20, 20, 24),
            (3, 24, 3),
            (7, 5, 17),
            (1, 1, 1),
        ] {
            let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
            let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
            let mut want = vec![0.0; m * n];
            small_matmul_portable::<Fused>(&mut want, n, SmallMat::rows(&a, k), &b, n, (m, k, n));
            let mut got = vec![1.0; m * n];
            Fused::small_matmul(&mut got, n, SmallMat::rows(&a, k), &b, n, (m, k, n));
            // Same fused operations in the same order: identical bits.
            assert_eq!(got, want, "{m}×{k}×{n}");
            // Each SIMD kernel on its own (the dispatcher above picks only the widest).
            let a = SmallMat::rows(&a, k);
            #[cfg(target_arch = "x86_64")]
            if has_avx2_fma() {
                let mut got = vec![1.0; m * n];
                // SAFETY: the CPU has AVX2 and FMA (checked just above).
                #[allow(unsafe_code)]
                unsafe {
                    avx2::small_matmul(&mut got, n, a, &b, n, (m, k, n));
                }
                assert_eq!(got, want, "AVX2 {m}×{k}×{n}");
            }
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx512f") {
                let mut got = vec![1.0; m * n];
                // SAFETY: the CPU has AVX-512F (checked just above).
                #[allow(unsafe_code)]
                unsafe {
                    avx512::small_matmul(&mut got, n, a, &b, n, (m, k, n));
                }
                assert_eq!(got, want, "AVX-512 {m}×{k}×{n}");
            }
        }
    }

    #[test]
    fn small_products_match_a_naive_loop_with_strides() {
        let (m, k, n) = (3, 4, 5);
        // a: 3 × 4 in rows of 6; b: 4 × 5 in rows of 7; c: 3 × 5 in rows of 8.
        let a: Vec<f32> = (0..18).map(|i| (i as f32 * 0.3).sin()).collect();
        let b: Vec<f32> = (0..28).map(|i| (i as f32 * 0.2).cos()).collect();
        let mut c = vec![7.0; 24];
        let check = |c: &[f32]| {
            for i in 0..m {
                for j in 0..n {
                    let want: f32 = (0..k).map(|p| a[i * 6 + p] * b[p * 7 + j]).sum();
                    assert!((c[i * 8 + j] - want).abs() < 1e-5);
                }
                assert_eq!(c[i * 8 + 5..i * 8 + 8], [7.0; 3]);
            }
        };
        Plain::small_matmul(&mut c, 8, SmallMat::rows(&a, 6), &b, 7, (m, k, n));
        check(&c);
        // The fused flavour (the AVX2 kernel where the CPU has it) agrees.
        let mut c2 = vec![7.0; 24];
        Fused::small_matmul(&mut c2, 8, SmallMat::rows(&a, 6), &b, 7, (m, k, n));
        check(&c2);
        // A transposed left operand: aᵀ stored as 4 × 3 in rows of 3.
        let at: Vec<f32> = (0..12).map(|x| a[(x % 3) * 6 + x / 3]).collect();
        let mut c3 = vec![7.0; 24];
        Fused::small_matmul(&mut c3, 8, SmallMat::transposed(&at, 3), &b, 7, (m, k, n));
        check(&c3);
        let mut t = vec![0.0; 12];
        transpose(&mut t, &a, 6, 3, 4);
        assert_eq!(t[3 + 2], a[2 * 6 + 1]); // t[c·rows + r] for c = 1, r = 2
    }

    #[test]
    fn row_and_column_helpers() {
        let mut y = [1.0, 2.0, 3.0, 4.0];
        add_row_to_rows(&mut y, &[10.0, 20.0]);
        assert_eq!(y, [11.0, 22.0, 13.0, 24.0]);
        let mut acc = [0.0, 0.0];
        add_column_sums(&mut acc, &y);
        assert_eq!(acc, [24.0, 46.0]);
    }
}
