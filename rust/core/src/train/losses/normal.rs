//! The authors' normal loss (losses.py normal_loss): per face, with n = (B - A) x (C - A) on the
//! source and the deformed mesh, (1 - cos(n_src, n_def)) * omega, where
//! omega = ((a_src + a_def) / mean(a_src + a_def) + 1) / 2, a = |n|, has no gradient and its
//! mean is over all faces of the batch; the mean per mesh, then over meshes. The cosine is
//! PyTorch's of their time: n_src . n_def / sqrt(max(|n_src|^2 |n_def|^2, eps^2)), eps = 1e-18.

use super::mesh_terms::MeshTerms;
use crate::Result;
use candle_core::{Tensor, D};

const COS_EPS: f64 = 1e-18;

/// Cross products of the rows of a and b (F, 3).
pub fn cross(a: &Tensor, b: &Tensor) -> Result<Tensor> {
    let c = |t: &Tensor, i: usize| t.narrow(1, i, 1);
    let (a0, a1, a2, b0, b1, b2) = (c(a, 0)?, c(a, 1)?, c(a, 2)?, c(b, 0)?, c(b, 1)?, c(b, 2)?);
    let x = ((&a1 * &b2)? - (&a2 * &b1)?)?;
    let y = ((&a2 * &b0)? - (&a0 * &b2)?)?;
    let z = ((&a0 * &b1)? - (&a1 * &b0)?)?;
    Ok(Tensor::cat(&[x, y, z], 1)?)
}

/// Normal loss of deformed meshes (n_i, 3), one per source mesh.
pub fn normal(deformed: &[Tensor], meshes: &[&MeshTerms]) -> Result<Tensor> {
    super::check_meshes(deformed, meshes, "normal")?;
    let dtype = deformed[0].dtype();
    let device = deformed[0].device();
    // all meshes packed into one set of vertices and faces (omega's mean spans the batch)
    let vertices = Tensor::cat(deformed, 0)?;
    let (mut corners, mut face_weight) = (Vec::new(), Vec::new());
    let mut offset = 0u32;
    for m in meshes {
        corners.extend(m.corners.iter().map(|&i| i + offset));
        face_weight.extend(std::iter::repeat_n(1.0 / (m.face_count() * meshes.len()) as f64, m.face_count()));
        offset += m.vertex_count() as u32;
    }
    let faces = corners.len() / 3;
    let corners = Tensor::from_vec(corners, faces * 3, device)?;
    let p = vertices.index_select(&corners, 0)?.reshape((faces, 3, 3))?;
    let a = p.narrow(1, 0, 1)?.squeeze(1)?;
    let n_def = cross(&(p.narrow(1, 1, 1)?.squeeze(1)? - &a)?, &(p.narrow(1, 2, 1)?.squeeze(1)? - &a)?)?;
    let cat_src = |f: fn(&MeshTerms) -> &Tensor| -> Result<Tensor> {
        Ok(Tensor::cat(&meshes.iter().map(|m| f(m)).collect::<Vec<_>>(), 0)?.to_dtype(dtype)?)
    };
    let n_src = cat_src(|m| &m.normals)?;
    let a_src = cat_src(|m| &m.normal_lengths)?;
    let sq_def = n_def.sqr()?.sum(D::Minus1)?;
    let denom = (a_src.sqr()? * &sq_def)?.maximum(COS_EPS * COS_EPS)?.sqrt()?;
    let cos = ((&n_src * &n_def)?.sum(D::Minus1)? / denom)?;
    let area_sum = (a_src + sq_def.detach().sqrt()?)?;
    let mean = area_sum.mean_all()?.to_dtype(candle_core::DType::F64)?.to_scalar::<f64>()?;
    let omega = ((area_sum / mean)? + 1.0)? * 0.5;
    let face_weight = Tensor::from_vec(face_weight, faces, device)?.to_dtype(dtype)?;
    Ok(((1.0 - cos)? * omega?)?.mul(&face_weight)?.sum_all()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train::losses::test_util::{check_gradient, grid_mesh, noise};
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
        // the analytic gradient treats omega as a constant; finite differences would see it move,
        // so the check compares against the loss with omega frozen at the evaluation point
        let (v, f) = grid_mesh(4, 3);
        let m = MeshTerms::new(&v, &f, &Device::Cpu).unwrap();
        let (v2, f2) = grid_mesh(3, 4);
        let m2 = MeshTerms::new(&v2, &f2, &Device::Cpu).unwrap();
        let x1 = (m.vertices.clone() + noise(m.vertices.dims(), 0.1, 1)).unwrap();
        let x2 = (m2.vertices.clone() + noise(m2.vertices.dims(), 0.1, 2)).unwrap();
        let omega_free = |xs: &[Tensor]| -> Result<Tensor> {
            // the loss with the deformed areas (hence omega) taken from x1, x2
            let (mut w, mut terms) = (Vec::new(), Vec::new());
            for (x, m) in [(&x1, &m), (&x2, &m2)] {
                let corners = Tensor::from_vec(m.corners.clone(), m.corners.len(), x.device())?;
                let p = x.index_select(&corners, 0)?.reshape((m.face_count(), 3, 3))?;
                let a = p.narrow(1, 0, 1)?.squeeze(1)?;
                let n = cross(&(p.narrow(1, 1, 1)?.squeeze(1)? - &a)?, &(p.narrow(1, 2, 1)?.squeeze(1)? - &a)?)?;
                w.push((&m.normal_lengths + n.sqr()?.sum(1)?.sqrt()?)?);
            }
            let mean = Tensor::cat(&w, 0)?.mean_all()?.to_scalar::<f64>()?;
            for ((x, m), w) in xs.iter().zip([&m, &m2]).zip(&w) {
                let corners = Tensor::from_vec(m.corners.clone(), m.corners.len(), x.device())?;
                let p = x.index_select(&corners, 0)?.reshape((m.face_count(), 3, 3))?;
                let a = p.narrow(1, 0, 1)?.squeeze(1)?;
                let n = cross(&(p.narrow(1, 1, 1)?.squeeze(1)? - &a)?, &(p.narrow(1, 2, 1)?.squeeze(1)? - &a)?)?;
                let cos = ((&m.normals * &n)?.sum(1)? / (&m.normal_lengths * n.sqr()?.sum(1)?.sqrt()?)?)?;
                let omega = (((w / mean)? + 1.0)? * 0.5)?;
                terms.push(((1.0 - cos)? * omega)?.mean_all()?);
            }
            Ok((Tensor::stack(&terms, 0)?.mean_all())?)
        };
        let ours = normal(&[x1.clone(), x2.clone()], &[&m, &m2]).unwrap().to_scalar::<f64>().unwrap();
        let theirs = omega_free(&[x1.clone(), x2.clone()]).unwrap().to_scalar::<f64>().unwrap();
        assert!((ours - theirs).abs() < 1e-12, "{ours} {theirs}");
        // gradient of ours (omega detached) against finite differences of the frozen-omega loss
        check_gradient(&[x1.clone(), x2.clone()], |xs| normal(xs, &[&m, &m2]), omega_free, 1e-6);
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
