//! The disentanglement losses of the authors' train.py on the meta-handles M (B, m, K, 3), read
//! as their (B, m, 3K) basis (entry [j, 3k + d], the same order) and the target-driven
//! coefficients a (B, m); and one of ours on where the coefficients sit in their ranges.

use crate::ops::row_norm::row_norm;
use crate::{Error, Result};
use candle_core::{Tensor, D};

/// |x| with PyTorch's gradient sign(x) (0 at 0; candle's abs gives 1 there).
fn abs(x: &Tensor) -> Result<Tensor> {
    Ok((x * x.sign()?.detach())?)
}

fn basis(handles: &Tensor, what: &str) -> Result<(usize, usize, Tensor)> {
    let (b, m, k, three) = handles
        .dims4()
        .map_err(|_| Error::InvalidArgument(format!("{what}: handles {:?} must be (B, m, K, 3)", handles.dims())))?;
    if three != 3 || b == 0 || m == 0 || k == 0 {
        return Err(Error::InvalidArgument(format!("{what}: handles {:?} must be (B, m, K, 3)", handles.dims())));
    }
    Ok((b, m, handles.reshape((b, m, k * 3))?))
}

/// 1 off the diagonal, 0 on it (m, m), in `like`'s dtype and device.
fn off_diagonal(m: usize, like: &Tensor) -> Result<Tensor> {
    Ok((Tensor::ones((m, m), like.dtype(), like.device())? - Tensor::eye(m, like.dtype(), like.device())?)?)
}

fn coefficients_of(a: &Tensor, what: &str) -> Result<(usize, usize)> {
    a.dims2().map_err(|_| Error::InvalidArgument(format!("{what}: coefficients {:?} must be (B, m)", a.dims())))
}

/// mean_{b,j} |M_bj|_1 + mean_b |a_b|_1.
pub fn sparsity(handles: &Tensor, coefficients: &Tensor) -> Result<Tensor> {
    let (b, m, basis) = basis(handles, "sparsity")?;
    if coefficients_of(coefficients, "sparsity")? != (b, m) {
        return Err(Error::InvalidArgument(format!(
            "sparsity: coefficients {:?} for handles {:?}",
            coefficients.dims(),
            handles.dims()
        )));
    }
    Ok((abs(&basis)?.sum(D::Minus1)?.mean_all()? + abs(coefficients)?.sum(D::Minus1)?.mean_all()?)?)
}

/// Sum of |Sigma_ij| over all entries (diagonal included) of the batch covariance of a (B, m),
/// Sigma = sum_b (a_b - mean a)(a_b - mean a)^T / (B - 1).
pub fn covariance(coefficients: &Tensor) -> Result<Tensor> {
    let (b, _) = coefficients_of(coefficients, "covariance")?;
    if b < 2 {
        return Err(Error::InvalidArgument(format!("covariance needs a batch of at least 2, not {b}")));
    }
    let centred = coefficients.broadcast_sub(&coefficients.mean_keepdim(0)?)?;
    let sigma = (centred.t()?.matmul(&centred)? / (b - 1) as f64)?;
    Ok(abs(&sigma)?.sum_all()?)
}

/// Variance floor of the decorrelation loss, only against 0 / 0: a floor near real variances
/// (1e-4) lets training dodge the loss by holding r still, and the ranges then close (measured:
/// mean width 0.007 after 250 iterations).
const DECORRELATION_VARIANCE_FLOOR: f64 = 1e-8;

/// Mean squared Pearson correlation, over the batch, between the ratios r (B, m) of distinct
/// handles: 0 when DeformNet sets each handle on its own, 1 when it moves them all as one.
/// Not in the paper: its covariance term acts on raw coefficients, tiny at small ranges.
pub fn decorrelation(ratios: &Tensor) -> Result<Tensor> {
    let (b, m) = coefficients_of(ratios, "decorrelation")?;
    if b < 2 {
        return Err(Error::InvalidArgument(format!("decorrelation needs a batch of at least 2, not {b}")));
    }
    if m < 2 {
        return Ok(Tensor::zeros((), ratios.dtype(), ratios.device())?);
    }
    let centred = ratios.broadcast_sub(&ratios.mean_keepdim(0)?)?;
    let variance = (centred.sqr()?.sum_keepdim(0)? / (b - 1) as f64)?;
    let scaled = centred.broadcast_div(&(variance + DECORRELATION_VARIANCE_FLOOR)?.sqrt()?)?;
    let correlation = (scaled.t()?.matmul(&scaled)? / (b - 1) as f64)?;
    Ok((correlation.sqr()?.mul(&off_diagonal(m, ratios)?)?.sum_all()? / (m * (m - 1)) as f64)?)
}

/// Batch mean of the Frobenius norm of |M| |M|^T (B, m, m) with its diagonal zeroed.
pub fn orthogonality(handles: &Tensor) -> Result<Tensor> {
    let (b, m, basis) = basis(handles, "orthogonality")?;
    let a = abs(&basis)?;
    let gram = a.matmul(&a.transpose(1, 2)?)?;
    Ok(row_norm(&gram.broadcast_mul(&off_diagonal(m, &gram)?)?.reshape((b, m * m))?)?.mean_all()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{finite_difference_check, noise, tensor as t};
    use candle_core::Var;

    #[test]
    fn sparsity_by_hand() {
        // B = 1, m = 2, K = 1: |(1, -2, 0)|_1 = 3, |(0, 0, 0.5)|_1 = 0.5: mean 1.75; |a|_1 = 3
        let h = t(vec![1.0, -2.0, 0.0, 0.0, 0.0, 0.5], &[1, 2, 1, 3]);
        let a = t(vec![-1.0, 2.0], &[1, 2]);
        let l = sparsity(&h, &a).unwrap().to_scalar::<f64>().unwrap();
        assert!((l - 4.75).abs() < 1e-12, "{l}");
        assert!(sparsity(&h, &t(vec![1.0; 3], &[1, 3])).is_err());
    }

    #[test]
    fn covariance_by_hand_with_diagonal() {
        // a = [[1, 2], [3, 0], [2, 1]]: centred [[-1, 1], [1, -1], [0, 0]]
        // Sigma = [[2, -2], [-2, 2]] / 2 = [[1, -1], [-1, 1]]: sum of |.| = 4 (2 without the diagonal)
        let a = t(vec![1.0, 2.0, 3.0, 0.0, 2.0, 1.0], &[3, 2]);
        let l = covariance(&a).unwrap().to_scalar::<f64>().unwrap();
        assert!((l - 4.0).abs() < 1e-12, "{l}");
        assert!(covariance(&t(vec![1.0, 2.0], &[1, 2])).is_err());
    }

    #[test]
    fn decorrelation_by_hand() {
        // r = [[0, 1], [1, 0], [0.5, 0.5]]: centred columns opposite, variance 0.25 each, so
        // the correlation is -0.25 / (0.25 + floor) and the loss its square
        let r = t(vec![0.0, 1.0, 1.0, 0.0, 0.5, 0.5], &[3, 2]);
        let l = decorrelation(&r).unwrap().to_scalar::<f64>().unwrap();
        let c = 0.25 / (0.25 + DECORRELATION_VARIANCE_FLOOR);
        assert!((l - c * c).abs() < 1e-12, "{l}");
        // columns (1, -1, 1, -1) and (1, 1, -1, -1): uncorrelated, loss 0
        let r = t(vec![1.0, 1.0, -1.0, 1.0, 1.0, -1.0, -1.0, -1.0], &[4, 2]);
        assert!(decorrelation(&r).unwrap().to_scalar::<f64>().unwrap().abs() < 1e-15);
        // one handle has no pairs; one shape has no correlation
        assert_eq!(decorrelation(&t(vec![0.1, 0.7], &[2, 1])).unwrap().to_scalar::<f64>().unwrap(), 0.0);
        assert!(decorrelation(&t(vec![1.0, 2.0], &[1, 2])).is_err());
    }

    #[test]
    fn decorrelation_is_blind_to_each_handles_scale_and_offset() {
        let r = noise(&[6, 3], 1.0, 7);
        let stretched = (r.broadcast_mul(&t(vec![10.0, 1.0, 0.5], &[1, 3])).unwrap() + 3.0).unwrap();
        let floorless = |x: &Tensor| decorrelation(&(x * 1e3).unwrap()).unwrap().to_scalar::<f64>().unwrap();
        assert!((floorless(&r) - floorless(&stretched)).abs() < 1e-9);
    }

    #[test]
    fn holding_the_ratios_still_does_not_dodge_decorrelation() {
        // two handles moving as one, with a spread of 0.01 and of 0.002: the loss stays near 1
        for spread in [1e-2, 2e-3] {
            let r = t(vec![0.5 - spread, 0.5 - spread, 0.5, 0.5, 0.5 + spread, 0.5 + spread], &[3, 2]);
            let l = decorrelation(&r).unwrap().to_scalar::<f64>().unwrap();
            assert!(l > 0.99, "spread {spread}: {l}");
        }
    }

    #[test]
    fn orthogonality_disjoint_against_overlapping() {
        // disjoint supports: |M_1| . |M_2| = 0, loss 0
        let h = t(vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0], &[1, 2, 2, 3]);
        assert_eq!(orthogonality(&h).unwrap().to_scalar::<f64>().unwrap(), 0.0);
        // orthogonal but overlapping (1, 1) and (1, -1) / sqrt 2: |.| makes them parallel, dot 1,
        // off-diagonal entries 1 and 1, Frobenius sqrt 2
        let s = 0.5f64.sqrt();
        let h = t(vec![s, 0.0, 0.0, s, 0.0, 0.0, s, 0.0, 0.0, -s, 0.0, 0.0], &[1, 2, 2, 3]);
        let l = orthogonality(&h).unwrap().to_scalar::<f64>().unwrap();
        assert!((l - 2f64.sqrt()).abs() < 1e-12, "{l}");
    }

    #[test]
    fn zero_entries_get_zero_gradient() {
        // one handle: the zeroed diagonal leaves nothing, so every gradient is 0 (not NaN);
        // zero entries of M get 0 from the L1 term, as in PyTorch
        let h = Var::from_tensor(&t(vec![0.0, 1.0, 0.0], &[1, 1, 1, 3])).unwrap();
        let a = Var::from_tensor(&t(vec![0.0], &[1, 1])).unwrap();
        let l = (orthogonality(h.as_tensor()).unwrap() + sparsity(h.as_tensor(), a.as_tensor()).unwrap()).unwrap();
        let g = l.backward().unwrap();
        assert_eq!(g.get(h.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap(), vec![0.0, 1.0, 0.0]);
        assert_eq!(g.get(a.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap(), vec![0.0]);
    }

    #[test]
    fn gradients_match_finite_differences() {
        let a = noise(&[5, 4], 1.0, 3);
        finite_difference_check(&[a], |x| covariance(&x[0]), 1e-6);
        let r = noise(&[6, 4], 0.3, 6);
        finite_difference_check(&[r], |x| decorrelation(&x[0]), 1e-6);
        let h = noise(&[2, 3, 4, 3], 1.0, 4);
        finite_difference_check(std::slice::from_ref(&h), |x| orthogonality(&x[0]), 1e-6);
        let a = noise(&[2, 3], 1.0, 5);
        finite_difference_check(&[h, a], |x| sparsity(&x[0], &x[1]), 1e-6);
    }
}
