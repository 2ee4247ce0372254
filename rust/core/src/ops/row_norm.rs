//! Euclidean norm of each row, with PyTorch's gradient at a zero row (0, where candle's
//! sqrt(sum x^2) gives NaN): Laplacian offsets of undeformed vertices and handles without
//! overlap are exactly zero in practice.

use super::storage as cpu;
use crate::Result;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};

struct RowNorm;

impl CustomOp1 for RowNorm {
    fn name(&self) -> &'static str {
        "metahandles-row-norm"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (rows, cols) = l.shape().dims2()?;
        let x = cpu::read(s, l, self.name())?;
        let norms = (0..rows).map(|r| x[r * cols..(r + 1) * cols].iter().map(|v| v * v).sum::<f64>().sqrt()).collect();
        Ok((cpu::write(norms, cpu::dtype(s)), Shape::from(rows)))
    }

    fn bwd(&self, x: &Tensor, norms: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let (rows, cols) = x.dims2()?;
        let xs = x.contiguous()?.to_dtype(candle_core::DType::F64)?.flatten_all()?.to_vec1::<f64>()?;
        let ns = norms.to_dtype(candle_core::DType::F64)?.to_vec1::<f64>()?;
        let gs = grad.to_dtype(candle_core::DType::F64)?.to_vec1::<f64>()?;
        let mut dx = vec![0.0; rows * cols];
        for r in 0..rows {
            if ns[r] > 0.0 {
                let s = gs[r] / ns[r];
                for c in 0..cols {
                    dx[r * cols + c] = xs[r * cols + c] * s;
                }
            }
        }
        Ok(Some(Tensor::from_vec(dx, (rows, cols), x.device())?.to_dtype(x.dtype())?))
    }
}

/// |x_r| for each row of x (R, C) -> (R,).
pub fn row_norm(x: &Tensor) -> Result<Tensor> {
    Ok(x.contiguous()?.apply_op1(RowNorm)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn value_and_gradient_including_a_zero_row() {
        let x = Var::from_vec(vec![3.0f64, 4.0, 0.0, 0.0], (2, 2), &Device::Cpu).unwrap();
        let n = row_norm(x.as_tensor()).unwrap();
        assert_eq!(n.to_vec1::<f64>().unwrap(), vec![5.0, 0.0]);
        let g = n.sum_all().unwrap().backward().unwrap();
        let gx = g.get(x.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
        for (a, b) in gx.iter().zip([0.6, 0.8, 0.0, 0.0]) {
            assert!((a - b).abs() < 1e-15, "{gx:?}");
        }
        assert_eq!(&gx[2..], &[0.0, 0.0]);
    }
}
