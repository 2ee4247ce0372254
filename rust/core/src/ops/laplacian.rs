//! The authors' Laplacian loss (laplacian.py, method "cot"): with the source mesh's cotangent
//! Laplacian L and the offsets d = V' - V, delta_i = (sum_j L_ij d_j) / (sum_j L_ij) - d_i, and
//! the loss is mean_i |delta_i| per mesh, then the mean over meshes.
//!
//! delta = A d with the constant A = diag(row_scale) L - I, so one custom op computes it in a
//! single sparse pass and its backward is A^T g = L (row_scale * g) - g (L is symmetric).

use super::mesh_terms::{check_meshes, CotLaplacian, MeshTerms};
use super::row_norm::row_norm;
use super::storage as cpu;
use crate::Result;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};
use std::sync::Arc;

struct LaplacianOffsets(Arc<CotLaplacian>);

impl CustomOp1 for LaplacianOffsets {
    fn name(&self) -> &'static str {
        "metahandles-cot-laplacian-offsets"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (n, three) = l.shape().dims2()?;
        if three != 3 || n != self.0.rows() {
            candle_core::bail!("{}: offsets {:?} for a mesh of {} vertices", self.name(), l.shape(), self.0.rows());
        }
        let d = cpu::read(s, l, self.name())?;
        let mut y = self.0.apply(&d);
        for (i, (yi, di)) in y.chunks_exact_mut(3).zip(d.chunks_exact(3)).enumerate() {
            for c in 0..3 {
                yi[c] = yi[c] * self.0.row_scale[i] - di[c];
            }
        }
        Ok((cpu::write(y, cpu::dtype(s)), l.shape().clone()))
    }

    fn bwd(&self, d: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let g = grad.contiguous()?.to_dtype(candle_core::DType::F64)?.flatten_all()?.to_vec1::<f64>()?;
        let scaled: Vec<f64> = g.iter().enumerate().map(|(k, x)| x * self.0.row_scale[k / 3]).collect();
        let mut dx = self.0.apply(&scaled);
        dx.iter_mut().zip(&g).for_each(|(a, b)| *a -= b);
        Ok(Some(Tensor::from_vec(dx, d.shape(), d.device())?.to_dtype(d.dtype())?))
    }
}

/// delta = diag(row_scale) L d - d for the offsets d (n, 3) of one mesh.
pub fn laplacian_offsets(d: &Tensor, mesh: &MeshTerms) -> Result<Tensor> {
    Ok(d.contiguous()?.apply_op1(LaplacianOffsets(mesh.laplacian.clone()))?)
}

/// Mean over meshes of mean_i |delta_i|: deformed vertices (n_i, 3) per mesh, same order as meshes.
pub fn laplacian(deformed: &[Tensor], meshes: &[&MeshTerms]) -> Result<Tensor> {
    check_meshes(deformed, meshes, "laplacian")?;
    let per_mesh = deformed
        .iter()
        .zip(meshes)
        .map(|(v, m)| {
            let d = (v - m.vertices.to_dtype(v.dtype())?)?;
            Ok(row_norm(&laplacian_offsets(&d, m)?)?.mean_all()?)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Tensor::stack(&per_mesh, 0)?.mean_all()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{finite_difference_check, grid_mesh, noisy_grid};
    use crate::Error;
    use candle_core::{DType, Device, Var};

    #[test]
    fn square_by_hand() {
        // unit square split along 1-2; L (no 1/2): L01 = L02 = L13 = L23 = 1, L12 = 0, so every
        // row sums to 2 and delta_i is the mean of its neighbours' offsets minus its own
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]];
        let m = MeshTerms::new(&v, &[[0, 1, 2], [1, 3, 2]], &Device::Cpu).unwrap();
        // move vertex 0 by (0, 0, 2): delta_0 = -(0,0,2), delta_1 = delta_2 = (0,0,1), delta_3 = 0
        let mut moved = v;
        moved[0][2] = 2.0;
        let t = Tensor::from_iter(moved.iter().flatten().copied(), &Device::Cpu).unwrap().reshape((4, 3)).unwrap();
        let loss = laplacian(std::slice::from_ref(&t), &[&m]).unwrap().to_scalar::<f64>().unwrap();
        assert!((loss - (2.0 + 1.0 + 1.0 + 0.0) / 4.0).abs() < 1e-12, "{loss}");
        // a translation is no deformation; the mean over meshes of (1.0, 0.0) is 0.5
        let shifted = (m.vertices.clone() + 0.3).unwrap();
        let both = laplacian(&[t, shifted], &[&m, &m]).unwrap().to_scalar::<f64>().unwrap();
        assert!((both - 0.5).abs() < 1e-12, "{both}");
    }

    #[test]
    fn loose_vertex_enters_with_its_raw_offset() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [3.0, 3.0, 3.0]];
        let m = MeshTerms::new(&v, &[[0, 1, 2]], &Device::Cpu).unwrap();
        let mut moved = v;
        moved[3] = [3.0, 3.0, 5.0];
        let t = Tensor::from_iter(moved.iter().flatten().copied(), &Device::Cpu).unwrap().reshape((4, 3)).unwrap();
        // the triangle is still; the loose vertex has scale 0, so delta_3 = -d_3, |delta_3| = 2
        let loss = laplacian(&[t], &[&m]).unwrap().to_scalar::<f64>().unwrap();
        assert!((loss - 2.0 / 4.0).abs() < 1e-12, "{loss}");
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let (_, _, m, x1) = noisy_grid(4, 3, 0.05, 7);
        let (_, _, m2, x2) = noisy_grid(3, 3, 0.05, 8);
        finite_difference_check(&[x1, x2], |xs| laplacian(xs, &[&m, &m2]), 1e-6);
    }

    #[test]
    fn undeformed_vertices_have_zero_gradient_not_nan() {
        let (v, f) = grid_mesh(3, 3);
        let m = MeshTerms::new(&v, &f, &Device::Cpu).unwrap();
        let x = Var::from_tensor(&m.vertices.to_dtype(DType::F32).unwrap()).unwrap();
        let loss = laplacian(&[x.as_tensor().clone()], &[&m]).unwrap();
        assert_eq!(loss.to_scalar::<f32>().unwrap(), 0.0);
        let g = loss.backward().unwrap();
        let g = g.get(x.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert!(g.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn wrong_vertex_count_is_an_error() {
        let (v, f) = grid_mesh(3, 3);
        let m = MeshTerms::new(&v, &f, &Device::Cpu).unwrap();
        let x = Tensor::zeros((5, 3), DType::F32, &Device::Cpu).unwrap();
        assert!(matches!(laplacian(&[x], &[&m]), Err(Error::InvalidArgument(_))));
        assert!(laplacian(&[], &[]).is_err());
    }
}
