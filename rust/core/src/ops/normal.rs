//! The authors' normal loss (losses.py normal_loss): per face, with n = (B - A) x (C - A) on the
//! source and the deformed mesh, (1 - cos(n_src, n_def)) * omega, where
//! omega = ((a_src + a_def) / mean(a_src + a_def) + 1) / 2, a = |n|, has no gradient and its
//! mean is over all faces of the batch; the mean per mesh, then over meshes. The cosine is
//! PyTorch's of their time: n_src . n_def / sqrt(max(|n_src|^2 |n_def|^2, eps^2)), eps = 1e-18.
//!
//! One custom op computes it over the packed meshes (forward: face normals, omega, cosines; backward:
//! the cosine's gradient scattered through the cross products), where candle's ops took a
//! dozen strided passes each way.

use super::mesh_terms::{check_meshes, MeshTerms, SourceFaces};
use super::storage as cpu;
use crate::geometry::{cross, dot};
use crate::Result;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};
use std::sync::Arc;

const COS_EPS: f64 = 1e-18;

/// One face of the packed batch: its vertices (packed indices), deformed edges from corner 0,
/// deformed normal, source normal, a_src + a_def, and its constant weight omega / (F_i N).
struct Face {
    corners: [usize; 3],
    e1: [f64; 3],
    e2: [f64; 3],
    normal: [f64; 3],
    source: [f64; 3],
    area_sum: f64,
    weight: f64,
}

/// The meshes of a batch, each with the offset of its vertices in the packed vertices.
struct NormalLoss(Vec<(Arc<SourceFaces>, usize)>);

impl NormalLoss {
    fn faces(&self, v: &[f64]) -> Vec<Face> {
        let meshes = self.0.len() as f64;
        let mut faces = Vec::with_capacity(self.0.iter().map(|(f, _)| f.lengths.len()).sum());
        for (src, offset) in &self.0 {
            let per_mesh = 1.0 / (src.lengths.len() as f64 * meshes);
            for (f, c) in src.corners.chunks_exact(3).enumerate() {
                let corners = [c[0] as usize + offset, c[1] as usize + offset, c[2] as usize + offset];
                let p = |k: usize| [v[corners[k] * 3], v[corners[k] * 3 + 1], v[corners[k] * 3 + 2]];
                let (a, b, c) = (p(0), p(1), p(2));
                let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
                let normal = cross(e1, e2);
                let area_sum = src.lengths[f] + dot(normal, normal).sqrt();
                faces.push(Face { corners, e1, e2, normal, source: src.normals[f], area_sum, weight: per_mesh });
            }
        }
        // omega, from the mean over the whole batch
        let mean = faces.iter().map(|f| f.area_sum).sum::<f64>() / faces.len() as f64;
        for f in &mut faces {
            f.weight *= (f.area_sum / mean + 1.0) / 2.0;
        }
        faces
    }
}

/// cos(s, n) as PyTorch's CosineSimilarity, and its clamped denominator.
fn cosine(s: [f64; 3], n: [f64; 3]) -> (f64, f64, bool) {
    let q = dot(s, s) * dot(n, n);
    let clamped = q <= COS_EPS * COS_EPS;
    let denom = if clamped { COS_EPS } else { q.sqrt() };
    (dot(s, n) / denom, denom, clamped)
}

impl CustomOp1 for NormalLoss {
    fn name(&self) -> &'static str {
        "metahandles-normal-loss"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let v = cpu::read(s, l, self.name())?;
        let loss = self.faces(&v).iter().map(|f| (1.0 - cosine(f.source, f.normal).0) * f.weight).sum();
        Ok((cpu::write(vec![loss], cpu::dtype(s)), Shape::from(())))
    }

    fn bwd(&self, x: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let v = x.contiguous()?.to_dtype(candle_core::DType::F64)?.flatten_all()?.to_vec1::<f64>()?;
        let g = grad.to_dtype(candle_core::DType::F64)?.flatten_all()?.to_vec1::<f64>()?[0];
        let mut dv = vec![0.0; v.len()];
        for f in self.faces(&v) {
            let (cos, denom, clamped) = cosine(f.source, f.normal);
            // d cos / d n: s / denom, minus cos n / |n|^2 where the denominator is not clamped
            let n2 = dot(f.normal, f.normal);
            let c = -g * f.weight;
            let gn: [f64; 3] =
                std::array::from_fn(|d| c * (f.source[d] / denom - if clamped { 0.0 } else { cos * f.normal[d] / n2 }));
            let (d1, d2) = (cross(f.e2, gn), cross(gn, f.e1));
            for d in 0..3 {
                dv[f.corners[1] * 3 + d] += d1[d];
                dv[f.corners[2] * 3 + d] += d2[d];
                dv[f.corners[0] * 3 + d] -= d1[d] + d2[d];
            }
        }
        Ok(Some(Tensor::from_vec(dv, x.shape(), x.device())?.to_dtype(x.dtype())?))
    }
}

/// Normal loss of deformed meshes (n_i, 3), one per source mesh.
pub fn normal(deformed: &[Tensor], meshes: &[&MeshTerms]) -> Result<Tensor> {
    check_meshes(deformed, meshes, "normal")?;
    let mut offset = 0;
    let packed = meshes
        .iter()
        .map(|m| {
            offset += m.vertex_count();
            (m.faces.clone(), offset - m.vertex_count())
        })
        .collect();
    Ok(Tensor::cat(deformed, 0)?.contiguous()?.apply_op1(NormalLoss(packed))?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{check_gradient, grid_mesh, noisy_grid, plain_normal_loss, rows};
    use candle_core::{DType, Device};

    fn tensor(v: &[[f64; 3]]) -> Tensor {
        Tensor::from_iter(v.iter().flatten().copied(), &Device::Cpu).unwrap().reshape((v.len(), 3)).unwrap()
    }

    #[test]
    fn flipped_and_tilted_faces_by_hand() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let m = MeshTerms::new(&v, &[[0, 1, 2]], &Device::Cpu).unwrap();
        // undeformed: cos 1, loss 0
        assert_eq!(normal(&[tensor(&v)], &[&m]).unwrap().to_scalar::<f64>().unwrap(), 0.0);
        // mirrored in x: normal flips, cos -1; one face, so omega = (1 + 1) / 2 = 1; loss 2
        let flipped = [[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let l = normal(&[tensor(&flipped)], &[&m]).unwrap().to_scalar::<f64>().unwrap();
        assert!((l - 2.0).abs() < 1e-12, "{l}");
        // lifting vertex 1 to (1, 0, 1) tilts the normal by 45 degrees: 1 - cos 45
        let tilted = [[0.0, 0.0, 0.0], [1.0, 0.0, 1.0], [0.0, 1.0, 0.0]];
        let l = normal(&[tensor(&tilted)], &[&m]).unwrap().to_scalar::<f64>().unwrap();
        assert!((l - (1.0 - 0.5f64.sqrt())).abs() < 1e-12, "{l}");
    }

    #[test]
    fn omega_mean_spans_the_batch() {
        // mesh 1: one unit right triangle (|n| = 1), flipped (1 - cos = 2);
        // mesh 2: the same triangle scaled by 3 (|n| = 9), undeformed (1 - cos = 0).
        // a_src + a_def: 2 and 18, batch mean 10: omega_1 = (0.2 + 1) / 2 = 0.6, so the loss is
        // (2 * 0.6 + 0) / 2 = 0.6 (a per-mesh mean would give omega_1 = 1 and a loss of 1)
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let big = v.map(|p| p.map(|x| 3.0 * x));
        let m1 = MeshTerms::new(&v, &[[0, 1, 2]], &Device::Cpu).unwrap();
        let m2 = MeshTerms::new(&big, &[[0, 1, 2]], &Device::Cpu).unwrap();
        let flipped = [[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let l = normal(&[tensor(&flipped), tensor(&big)], &[&m1, &m2]).unwrap().to_scalar::<f64>().unwrap();
        assert!((l - 0.6).abs() < 1e-12, "{l}");
    }

    #[test]
    fn gradient_matches_finite_differences_with_omega_held_constant() {
        // the gradient treats omega as a constant; finite differences would see it move, so
        // they are taken of the plain reference with omega frozen at the evaluation point
        let (v, f, m, x1) = noisy_grid(4, 3, 0.1, 1);
        let (v2, f2, m2, x2) = noisy_grid(3, 4, 0.1, 2);
        let meshes = [(&v, &f), (&v2, &f2)];
        let at = [rows(&x1), rows(&x2)];
        let frozen = |xs: &[Tensor]| -> Result<Tensor> {
            Ok(Tensor::new(plain_normal_loss(&meshes, &[rows(&xs[0]), rows(&xs[1])], &at), &Device::Cpu)?)
        };
        let ours = normal(&[x1.clone(), x2.clone()], &[&m, &m2]).unwrap().to_scalar::<f64>().unwrap();
        let theirs = frozen(&[x1.clone(), x2.clone()]).unwrap().to_scalar::<f64>().unwrap();
        assert!((ours - theirs).abs() < 1e-12, "{ours} {theirs}");
        check_gradient(&[x1, x2], |xs| normal(xs, &[&m, &m2]), frozen, 1e-6);
    }

    #[test]
    fn degenerate_deformed_face_has_the_clamped_cosine() {
        // the face flattened onto a line: n_def = 0, the clamp makes cos 0 (loss 1, omega 1 for
        // one face) and the gradient that of 1 - s . n / eps, as PyTorch's: with s = (0, 0, 1),
        // e1 = (1, 0, 0), e2 = (2, 0, 0), d n_z / d e1 = (0, -2, 0), d n_z / d e2 = (0, 1, 0)
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let m = MeshTerms::new(&v, &[[0, 1, 2]], &Device::Cpu).unwrap();
        let x = candle_core::Var::from_tensor(&tensor(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])).unwrap();
        let l = normal(&[x.as_tensor().clone()], &[&m]).unwrap();
        assert_eq!(l.to_scalar::<f64>().unwrap(), 1.0);
        let g = l.backward().unwrap().get(x.as_tensor()).unwrap().to_vec2::<f64>().unwrap();
        let e = [[0.0, -1e18, 0.0], [0.0, 2e18, 0.0], [0.0, -1e18, 0.0]];
        for (a, b) in g.iter().flatten().zip(e.iter().flatten()) {
            assert!((a - b).abs() <= 1e-12 * b.abs(), "{g:?}");
        }
    }

    #[test]
    fn f32_runs_and_mismatches_are_errors() {
        let (v, f) = grid_mesh(3, 3);
        let m = MeshTerms::new(&v, &f, &Device::Cpu).unwrap();
        let x = m.vertices.to_dtype(DType::F32).unwrap();
        let l = normal(std::slice::from_ref(&x), &[&m]).unwrap().to_scalar::<f32>().unwrap();
        assert!(l.abs() < 1e-6);
        assert!(normal(&[x.clone(), x], &[&m]).is_err());
    }
}
