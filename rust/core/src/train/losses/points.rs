//! The point cloud losses: fitting and symmetry, on the per-sample Chamfer distance of
//! chamfer.rs (squared distances, mean over points, both ways), then the batch mean.

use super::chamfer::chamfer;
use crate::{Error, Result};
use candle_core::Tensor;

fn check_points(x: &Tensor, what: &str) -> Result<(usize, usize)> {
    match x.dims3() {
        Ok((b, n, 3)) if b > 0 && n > 0 => Ok((b, n)),
        _ => Err(Error::InvalidArgument(format!("{what}: points {:?} must be (B, N, 3) with B, N > 0", x.dims()))),
    }
}

/// Batch mean of CD(deformed, target): deformed (B, N, 3), target (B, M, 3).
pub fn fitting(deformed_points: &Tensor, target: &Tensor) -> Result<Tensor> {
    let (b, _) = check_points(deformed_points, "fitting")?;
    if check_points(target, "fitting target")?.0 != b {
        return Err(Error::InvalidArgument(format!(
            "fitting: {:?} points against a target {:?}",
            deformed_points.dims(),
            target.dims()
        )));
    }
    Ok(chamfer(deformed_points, target)?.mean(0)?)
}

/// Batch mean of CD(X', X' diag(-1, 1, 1)): the shapes' distance to their mirror image in X
/// (the networks' frame is symmetric in X). Both copies carry the gradient, as the authors'.
pub fn symmetry(sampled_points: &Tensor) -> Result<Tensor> {
    check_points(sampled_points, "symmetry")?;
    let mirror = Tensor::new(&[-1.0f32, 1.0, 1.0], sampled_points.device())?.to_dtype(sampled_points.dtype())?;
    let mirrored = sampled_points.broadcast_mul(&mirror.reshape((1, 1, 3))?)?;
    Ok(chamfer(sampled_points, &mirrored)?.mean(0)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn t(v: Vec<f32>, dims: &[usize]) -> Tensor {
        Tensor::from_vec(v, dims, &Device::Cpu).unwrap()
    }

    #[test]
    fn fitting_is_the_batch_mean_chamfer() {
        // sample 0: x = {0, e_x}, y = {0.5 e_y}: (0.25 + 1.25) / 2 + 0.25 = 1;
        // sample 1: identical clouds, 0
        let x = t(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, 2.0, 2.0, 2.0], &[2, 2, 3]);
        let y = t(vec![0.0, 0.5, 0.0, 0.0, 0.5, 0.0, 2.0, 2.0, 2.0, 1.0, 1.0, 1.0], &[2, 2, 3]);
        let l = fitting(&x, &y).unwrap().to_scalar::<f32>().unwrap();
        assert!((l - 0.5).abs() < 1e-6, "{l}");
        assert!(fitting(&x, &t(vec![0.0; 3], &[1, 1, 3])).is_err());
        assert!(fitting(&t(vec![0.0; 4], &[1, 2, 2]), &y).is_err());
    }

    #[test]
    fn symmetry_by_hand_and_gradient() {
        // a symmetric pair {(-1, 0, 0), (1, 0, 0)} costs 0; a lone point at (1, 2, 3) has its
        // mirror at (-1, 2, 3): CD = 2 |2 x_0|^2 = 8 x_0^2 = 8, gradient (16 x_0, 0, 0)
        let s = t(vec![-1.0, 0.0, 0.0, 1.0, 0.0, 0.0], &[1, 2, 3]);
        assert_eq!(symmetry(&s).unwrap().to_scalar::<f32>().unwrap(), 0.0);
        let p = Var::from_tensor(&t(vec![1.0, 2.0, 3.0], &[1, 1, 3])).unwrap();
        let l = symmetry(p.as_tensor()).unwrap();
        assert!((l.to_scalar::<f32>().unwrap() - 8.0).abs() < 1e-6);
        let g = l.backward().unwrap().get(p.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(g, vec![16.0, 0.0, 0.0]);
    }
}
