//! Safe wrappers over the `gemm` crate for row-major `f32` matrices.
//!
//! The `gemm` crate allocates its packing buffer inside every product (two small allocations);
//! everything else of an update is preallocated. [`inside_gemm`] lets a test tell the two apart.

use std::cell::Cell;

thread_local! {
    static IN_GEMM: Cell<bool> = const { Cell::new(false) };
}

/// Whether the current thread is inside a GEMM call (for allocation-counting tests).
#[doc(hidden)]
pub fn inside_gemm() -> bool {
    IN_GEMM.with(|f| f.get())
}

/// A read-only matrix view: element `(i, j)` is `data[i * rs + j * cs]`.
#[derive(Clone, Copy)]
pub(crate) struct Mat<'a> {
    pub data: &'a [f32],
    pub rows: usize,
    pub cols: usize,
    pub rs: usize,
    pub cs: usize,
}

impl<'a> Mat<'a> {
    /// A dense row-major `rows x cols` matrix.
    pub fn rows(data: &'a [f32], rows: usize, cols: usize) -> Self {
        Mat {
            data,
            rows,
            cols,
            rs: cols,
            cs: 1,
        }
    }

    /// The transpose of this view (no copy).
    pub fn t(self) -> Self {
        Mat {
            data: self.data,
            rows: self.cols,
            cols: self.rows,
            rs: self.cs,
            cs: self.rs,
        }
    }

    fn check(&self) {
        if self.rows > 0 && self.cols > 0 {
            let last = (self.rows - 1) * self.rs + (self.cols - 1) * self.cs;
            assert!(last < self.data.len(), "matrix view out of bounds");
        }
    }
}

/// `c = a * b` (or `c += a * b` with `accumulate`), `c` dense row-major `a.rows x b.cols`.
pub(crate) fn matmul(c: &mut [f32], a: Mat, b: Mat, accumulate: bool) {
    assert_eq!(a.cols, b.rows, "inner dimensions differ");
    let (m, n, k) = (a.rows, b.cols, a.cols);
    assert!(c.len() >= m * n, "output too small");
    a.check();
    b.check();
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    // SAFETY: every index the kernel touches was bounds-checked above through the views' extents;
    // `c` does not alias `a` or `b` (it is a distinct `&mut`).
    IN_GEMM.with(|f| f.set(true));
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.data.as_ptr(),
            a.cs as isize,
            a.rs as isize,
            b.data.as_ptr(),
            b.cs as isize,
            b.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
    IN_GEMM.with(|f| f.set(false));
}

/// Measured single-thread GEMM throughput on `n x n x n` products (GFLOP/s, best of `repeats`
/// timings of enough products to take about 50 ms each).
pub fn gemm_gflops(n: usize, repeats: usize) -> f64 {
    let a: Vec<f32> = (0..n * n).map(|i| ((i % 7) as f32) * 0.1).collect();
    let b: Vec<f32> = (0..n * n).map(|i| ((i % 5) as f32) * 0.1).collect();
    let mut c = vec![0.0f32; n * n];
    let flops = 2.0 * (n * n * n) as f64;
    let mut best: f64 = 0.0;
    let mut reps = 1;
    loop {
        let t = std::time::Instant::now();
        for _ in 0..reps {
            matmul(&mut c, Mat::rows(&a, n, n), Mat::rows(&b, n, n), false);
        }
        if t.elapsed().as_secs_f64() > 0.05 {
            break;
        }
        reps *= 2;
    }
    for _ in 0..repeats.max(1) {
        let t = std::time::Instant::now();
        for _ in 0..reps {
            matmul(&mut c, Mat::rows(&a, n, n), Mat::rows(&b, n, n), false);
        }
        best = best.max(flops * reps as f64 / t.elapsed().as_secs_f64() / 1e9);
    }
    std::hint::black_box(&c);
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_naive_product_with_transposes() {
        let (m, k, n) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.11).cos()).collect();
        let mut c = vec![1.0; m * n];
        matmul(&mut c, Mat::rows(&a, m, k), Mat::rows(&bt, n, k).t(), false);
        for i in 0..m {
            for j in 0..n {
                let want: f32 = (0..k).map(|p| a[i * k + p] * bt[j * k + p]).sum();
                assert!((c[i * n + j] - want).abs() < 1e-5);
            }
        }
        let before = c.clone();
        matmul(&mut c, Mat::rows(&a, m, k), Mat::rows(&bt, n, k).t(), true);
        for (x, y) in c.iter().zip(&before) {
            assert!((x - 2.0 * y).abs() < 1e-5);
        }
    }
}
