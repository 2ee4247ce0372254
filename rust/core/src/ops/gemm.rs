//! Raw f32 kernels for the fused paths (pair block, eval inference): a checked wrapper over the
//! gemm crate (the same gemm candle uses on CPU), called on plain slices so that bias, ReLU and
//! max-pooling can be fused around it without materializing intermediate tensors.

use crate::{Error, Result};

/// A strided row-major view: element (i, j) at `i * rs + j * cs`.
#[derive(Clone, Copy)]
pub struct Mat<'a> {
    pub data: &'a [f32],
    pub rs: usize,
    pub cs: usize,
}

impl<'a> Mat<'a> {
    /// Contiguous rows of `cols` values.
    pub fn rows(data: &'a [f32], cols: usize) -> Mat<'a> {
        Mat { data, rs: cols, cs: 1 }
    }

    /// The transpose of a contiguous (rows x cols) matrix, read in place.
    pub fn transposed(data: &'a [f32], cols: usize) -> Mat<'a> {
        Mat { data, rs: 1, cs: cols }
    }

    fn fits(&self, r: usize, c: usize) -> bool {
        r == 0 || c == 0 || (r - 1) * self.rs + (c - 1) * self.cs < self.data.len()
    }
}

/// dst (m x n, contiguous) = [dst +] lhs (m x k) * rhs (k x n). `threads` > 1 splits the work
/// with rayon; 1 runs on the caller's thread (inside an outer parallel loop).
#[allow(clippy::too_many_arguments)] // the shape of gemm's own call, minus the raw pointers
pub fn matmul(
    dst: &mut [f32],
    m: usize,
    n: usize,
    k: usize,
    lhs: Mat<'_>,
    rhs: Mat<'_>,
    accumulate: bool,
    threads: usize,
) -> Result<()> {
    if dst.len() < m * n || !lhs.fits(m, k) || !rhs.fits(k, n) {
        return Err(Error::Network(format!("matmul {m}x{k} * {k}x{n}: operand sizes do not match")));
    }
    if m == 0 || n == 0 {
        return Ok(());
    }
    if k == 0 {
        if !accumulate {
            dst[..m * n].fill(0.0);
        }
        return Ok(());
    }
    let par = if threads > 1 { gemm::Parallelism::Rayon(threads) } else { gemm::Parallelism::None };
    // SAFETY: the bounds of all three operands were checked above for these strides, and dst
    // is an exclusive borrow that does not alias the shared lhs and rhs.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            lhs.data.as_ptr(),
            lhs.cs as isize,
            lhs.rs as isize,
            rhs.data.as_ptr(),
            rhs.cs as isize,
            rhs.rs as isize,
            1.0,
            1.0,
            false,
            false,
            false,
            par,
        );
    }
    Ok(())
}

/// All of rayon's threads: the fused ops' gemms outside any parallel loop, as candle's own
/// matmul (same split, same bits).
pub fn all_threads() -> usize {
    rayon::current_num_threads()
}

/// a (m x k) * b (k x n) as a new contiguous (m x n) matrix, on all of rayon's threads.
pub fn product(m: usize, n: usize, k: usize, a: Mat<'_>, b: Mat<'_>) -> Result<Vec<f32>> {
    let mut dst = vec![0.0f32; m * n];
    matmul(&mut dst, m, n, k, a, b, false, all_threads())?;
    Ok(dst)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matmul_matches_naive_with_transposes_and_accumulation() {
        let (m, n, k) = (5, 7, 3);
        let a: Vec<f32> = (0..m * k).map(|i| (i as f32 * 0.37).sin()).collect();
        let bt: Vec<f32> = (0..n * k).map(|i| (i as f32 * 0.71).cos()).collect(); // (n x k)
        let mut d = vec![1.0f32; m * n];
        matmul(&mut d, m, n, k, Mat::rows(&a, k), Mat::transposed(&bt, k), true, 2).unwrap();
        for i in 0..m {
            for j in 0..n {
                let s: f32 = (0..k).map(|t| a[i * k + t] * bt[j * k + t]).sum();
                assert!((d[i * n + j] - 1.0 - s).abs() < 1e-5);
            }
        }
        assert!(matmul(&mut d, m, n, k + 1, Mat::rows(&a, k + 1), Mat::transposed(&bt, k + 1), false, 1).is_err());
    }
}
