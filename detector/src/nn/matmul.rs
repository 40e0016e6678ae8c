//! Matrix products: a safe, bounds-checked front for the `gemm` crate's f32 kernels.
//!
//! Every layer's heavy arithmetic goes through [`matmul`]. `gemm` picks AVX2 or AVX-512 kernels at
//! run time; we always call it single-threaded (`Parallelism::None`) and thread by splitting the
//! batch ourselves, so a product's result never depends on the thread count. Measured on this
//! machine's model shapes (5120×96×288 and the backward shapes), `gemm` 0.19 ran at 95–114 GFLOP/s
//! on one core against 60–105 for `matrixmultiply` 0.3.

/// A read-only view of a matrix stored in a slice with arbitrary row and column strides.
#[derive(Clone, Copy, Debug)]
pub(crate) struct MatRef<'a> {
    data: &'a [f32],
    rows: usize,
    cols: usize,
    row_stride: usize,
    col_stride: usize,
}

impl<'a> MatRef<'a> {
    /// A row-major `rows × cols` matrix whose rows are `row_stride` apart (≥ `cols`).
    pub(crate) fn strided(data: &'a [f32], rows: usize, cols: usize, row_stride: usize) -> Self {
        Self {
            data,
            rows,
            cols,
            row_stride,
            col_stride: 1,
        }
    }

    /// A contiguous row-major `rows × cols` matrix.
    pub(crate) fn new(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Self::strided(data, rows, cols, cols)
    }

    /// The transpose (a view; nothing is copied).
    pub(crate) fn t(self) -> Self {
        Self {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            row_stride: self.col_stride,
            col_stride: self.row_stride,
        }
    }

    /// Panics unless every element the view addresses lies inside `data`.
    fn check(&self, what: &str) {
        if self.rows == 0 || self.cols == 0 {
            return;
        }
        let last = (self.rows - 1) * self.row_stride + (self.cols - 1) * self.col_stride;
        assert!(
            last < self.data.len(),
            "matmul: {what} view {}×{} (strides {}, {}) overruns its {} values",
            self.rows,
            self.cols,
            self.row_stride,
            self.col_stride,
            self.data.len()
        );
    }
}

/// `c ← a·b` (or `c ← c + a·b` when `accumulate`), with `c` row-major `a.rows × b.cols`, rows
/// `c_row_stride` apart.
///
/// Panics if the shapes disagree or a view overruns its slice: both are programming errors inside
/// this crate, never the user's input (the public entry points check buffer lengths first).
pub(crate) fn matmul_strided(
    c: &mut [f32],
    c_row_stride: usize,
    a: MatRef<'_>,
    b: MatRef<'_>,
    accumulate: bool,
) {
    let (m, k, n) = (a.rows, a.cols, b.cols);
    assert_eq!(b.rows, k, "matmul: inner dimensions differ");
    a.check("left");
    b.check("right");
    let c_view = MatRef::strided(c, m, n, c_row_stride);
    c_view.check("output");
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            for row in c.chunks_mut(c_row_stride).take(m) {
                row[..n].fill(0.0);
            }
        }
        return;
    }
    // SAFETY: `check` proved that every element addressed by the three views (rows × cols with
    // the given strides, all non-negative) lies inside its slice; `c` is borrowed mutably and `a`,
    // `b` immutably, so the output cannot alias an input; the strides fit `isize` because they
    // index slices of at most `isize::MAX` bytes; f32 is one of gemm's supported types.
    #[allow(unsafe_code)]
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            c_row_stride as isize,
            accumulate,
            a.data.as_ptr(),
            a.col_stride as isize,
            a.row_stride as isize,
            b.data.as_ptr(),
            b.col_stride as isize,
            b.row_stride as isize,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// `c ← a·b` (or `c ← c + a·b` when `accumulate`), with `c` contiguous row-major.
pub(crate) fn matmul(c: &mut [f32], a: MatRef<'_>, b: MatRef<'_>, accumulate: bool) {
    let n = b.cols;
    matmul_strided(c, n, a, b, accumulate);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn naive(a: &[f32], m: usize, k: usize, b: &[f32], n: usize) -> Vec<f32> {
        let mut c = vec![0.0; m * n];
        for i in 0..m {
            for j in 0..n {
                c[i * n + j] = (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum();
            }
        }
        c
    }

    #[test]
    fn products_match_a_naive_loop_in_every_orientation() {
        let (m, k, n) = (7, 5, 9);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i as f32 * 0.11).cos()).collect();
        let want = naive(&a, m, k, &b, n);
        let mut c = vec![0.0; m * n];
        matmul(&mut c, MatRef::new(&a, m, k), MatRef::new(&b, k, n), false);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() < 1e-5);
        }
        // a given transposed (stored k × m), b given transposed (stored n × k).
        let at: Vec<f32> = (0..k * m).map(|i| a[(i % m) * k + i / m]).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| b[(i % k) * n + i / k]).collect();
        matmul(
            &mut c,
            MatRef::new(&at, k, m).t(),
            MatRef::new(&bt, n, k).t(),
            false,
        );
        for (x, y) in c.iter().zip(&want) {
            assert!((x - y).abs() < 1e-5);
        }
        // Accumulation adds onto what is there.
        matmul(&mut c, MatRef::new(&a, m, k), MatRef::new(&b, k, n), true);
        for (x, y) in c.iter().zip(&want) {
            assert!((x - 2.0 * y).abs() < 1e-5);
        }
    }

    #[test]
    fn strided_output_leaves_the_gaps_alone() {
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [1.0, 0.0, 0.0, 1.0];
        let mut c = [9.0; 6];
        matmul_strided(
            &mut c,
            3,
            MatRef::new(&a, 2, 2),
            MatRef::new(&b, 2, 2),
            false,
        );
        assert_eq!(c, [1.0, 2.0, 9.0, 3.0, 4.0, 9.0]);
    }

    #[test]
    #[should_panic(expected = "overruns")]
    fn an_overrunning_view_is_refused() {
        let a = [1.0; 3];
        let b = [1.0; 4];
        let mut c = [0.0; 4];
        matmul(&mut c, MatRef::new(&a, 2, 2), MatRef::new(&b, 2, 2), false);
    }
}
