//! The paper's training losses (docs/training.md; the authors' losses.py,
//! laplacian.py and train.py), on candle tensors, batch first, differentiable: fitting and
//! symmetry on point clouds, normal and cotangent Laplacian on the deformed source meshes,
//! the disentanglement terms on the meta-handles and coefficients, BCE for the adversarial
//! term. Their weights default to the authors' code.
//!
//! Where autograd would be slow or give NaN, a custom op with a hand-written backward does the
//! work (in `crate::ops`, re-exported here): the sparse Laplacian, the normal loss, row norms
//! (zero rows), BCE on logits. The ops compute in f64 for f32 and f64 tensors alike, so the
//! tests check gradients in f64.
//!
//! A new term: its function in a module here, a variant of `Term` with a weight field in
//! `LossWeights` (term.rs: the compiler lists every match to extend), and its line in
//! `Trainer::generator_terms`.

pub mod chamfer;
mod fields;
mod handles;
mod points;
#[cfg(test)]
mod real_meshes;
mod svd;
mod term;

pub use crate::ops::bce::bce_with_logits;
pub use crate::ops::laplacian::{laplacian, laplacian_offsets};
pub use crate::ops::mesh_terms::{face_cotangents, CotLaplacian, MeshTerms};
pub use crate::ops::normal::normal;
pub use crate::ops::row_norm::row_norm;
pub use chamfer::chamfer;
pub use fields::{distinctness, travel};
pub use handles::{covariance, decorrelation, orthogonality, sparsity};
pub use points::{fitting, symmetry};
pub use svd::{smallest_eigen, svd};
pub use term::{LossWeights, Term};

use crate::{Error, Result};
use candle_core::Tensor;

/// Deformed vertices V'_i = W_i C'_i of each mesh: weights (n_i, K) per mesh, controls (B, K, 3).
pub fn deform_meshes(weights: &[Tensor], controls: &Tensor) -> Result<Vec<Tensor>> {
    let (b, k, three) = controls
        .dims3()
        .map_err(|_| Error::InvalidArgument(format!("controls {:?} must be (B, K, 3)", controls.dims())))?;
    if three != 3 || b != weights.len() {
        return Err(Error::InvalidArgument(format!(
            "{} meshes' weights for controls {:?}",
            weights.len(),
            controls.dims()
        )));
    }
    weights
        .iter()
        .enumerate()
        .map(|(i, w)| {
            if w.dims().len() != 2 || w.dim(1)? != k {
                return Err(Error::InvalidArgument(format!("mesh {i}: weights {:?} for {k} control points", w.dims())));
            }
            Ok(w.matmul(&controls.get(i)?)?)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{DType, Device};

    #[test]
    fn deform_meshes_multiplies_each_mesh_by_its_controls() {
        let d = Device::Cpu;
        let controls = Tensor::arange(0f32, 12.0, &d).unwrap().reshape((2, 2, 3)).unwrap();
        let w0 = Tensor::new(&[[1.0f32, 0.0], [0.5, 0.5], [0.0, 1.0]], &d).unwrap();
        let w1 = Tensor::new(&[[0.0f32, 1.0]], &d).unwrap();
        let v = deform_meshes(&[w0, w1.clone()], &controls).unwrap();
        assert_eq!(v[0].to_vec2::<f32>().unwrap(), vec![vec![0.0, 1.0, 2.0], vec![1.5, 2.5, 3.5], vec![3.0, 4.0, 5.0]]);
        assert_eq!(v[1].to_vec2::<f32>().unwrap(), vec![vec![9.0, 10.0, 11.0]]);
        assert!(deform_meshes(std::slice::from_ref(&w1), &controls).is_err());
        assert!(deform_meshes(&[w1.clone(), Tensor::zeros((1, 3), DType::F32, &d).unwrap()], &controls).is_err());
    }

    #[test]
    fn every_loss_on_the_generator_outputs_backpropagates_to_its_parameters() {
        use crate::nets::model::metahandle_net::combine;
        use crate::nets::{Generator, GeneratorConfig, Mode};
        use crate::test_util::{grid_mesh, noise};
        let d = Device::Cpu;
        let (b, n, k, m) = (2, 64, 8, 3);
        let g = Generator::new(GeneratorConfig { control_points: k, handles: m }, 0, &d).unwrap();
        let f32s = |t: Tensor| t.to_dtype(DType::F32).unwrap();
        let (src, tar) = (f32s(noise(&[b, n, 3], 0.5, 51)), f32s(noise(&[b, n, 3], 0.5, 52)));
        let key = src.narrow(1, 0, k).unwrap().contiguous().unwrap();
        let w = candle_nn::ops::softmax_last_dim(&f32s(noise(&[b, n, k], 3.0, 53))).unwrap();
        let out = g.forward(&src, &tar, &key, &w, Mode::Train).unwrap();
        let (v1, f1) = grid_mesh(4, 4);
        let (v2, f2) = grid_mesh(3, 5);
        let terms = [MeshTerms::new(&v1, &f1, &d).unwrap(), MeshTerms::new(&v2, &f2, &d).unwrap()];
        let mesh_w: Vec<Tensor> = terms
            .iter()
            .enumerate()
            .map(|(i, t)| {
                candle_nn::ops::softmax_last_dim(&f32s(noise(&[t.vertex_count(), k], 3.0, 60 + i as u64))).unwrap()
            })
            .collect();
        let controls = (&key + combine(&out.coefficients, &out.meta.handles).unwrap()).unwrap();
        let deformed = deform_meshes(&mesh_w, &controls).unwrap();
        let refs: Vec<&MeshTerms> = terms.iter().collect();
        let h = &out.meta.handles;
        let all = [
            fitting(&out.deformed_points, &tar).unwrap(),
            symmetry(&out.deformed_points).unwrap(),
            laplacian(&deformed, &refs).unwrap(),
            normal(&deformed, &refs).unwrap(),
            sparsity(h, &out.coefficients).unwrap(),
            covariance(&out.coefficients).unwrap(),
            decorrelation(&out.ratios).unwrap(),
            orthogonality(h).unwrap(),
            svd(h).unwrap(),
        ];
        let mut total = bce_with_logits(&out.coefficients, &Tensor::ones((b, m), DType::F32, &d).unwrap()).unwrap();
        for l in &all {
            assert_eq!(l.dims(), &[] as &[usize]);
            assert!(l.to_scalar::<f32>().unwrap().is_finite());
            total = (total + l).unwrap();
        }
        let grads = total.backward().unwrap();
        let params = g.store.parameters();
        let with_grad = params.iter().filter(|p| grads.get(p.as_tensor()).is_some()).count();
        assert!(with_grad > params.len() / 2, "{with_grad} of {} parameters get a gradient", params.len());
        for p in &params {
            if let Some(gr) = grads.get(p.as_tensor()) {
                assert!(gr.flatten_all().unwrap().to_vec1::<f32>().unwrap().iter().all(|x| x.is_finite()));
            }
        }
    }
}
