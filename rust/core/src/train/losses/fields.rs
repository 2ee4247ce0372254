//! Two losses of ours on the handles' displacement fields over the surface samples,
//! F_j = W_pc M_j (B, N, 3) per handle: what a slider does to the shape, which the authors'
//! terms on the basis M alone do not see.
//! - `distinctness`: the mean squared cosine between the fields of two distinct handles. Two
//!   handles doing the same or the opposite thing (|cos| near 1) are one slider too many.
//! - `travel`: how far short each handle's farther end falls of moving some point by `target`
//!   of the shape's bounding-box diagonal: mean over handles of max(0, 1 - t_j / target) with
//!   t_j = max(|L_j|, |R_j|) max_n |F_j(n)| / diagonal. It opens the ranges that the
//!   plausibility terms (adversarial, Laplacian) would otherwise close to a few percent.
//!   With a `cap`, it also costs max(0, t_j / cap - 1): past the cap a handle's variants leave
//!   the shapes they came from faster than they get anywhere plausible, and nothing else in the
//!   loss holds ranges back once the fit has opened them.

use crate::{Error, Result};
use candle_core::{Tensor, D};

/// Fields (B, m, N, 3) of handles (B, m, K, 3) through point weights (B, N, K).
fn fields(handles: &Tensor, point_weights: &Tensor, what: &str) -> Result<Tensor> {
    let (b, m, k, three) = handles
        .dims4()
        .map_err(|_| Error::InvalidArgument(format!("{what}: handles {:?} must be (B, m, K, 3)", handles.dims())))?;
    let (wb, n, wk) = point_weights.dims3().map_err(|_| {
        Error::InvalidArgument(format!("{what}: point weights {:?} must be (B, N, K)", point_weights.dims()))
    })?;
    if three != 3 || wb != b || wk != k || m == 0 || n == 0 {
        return Err(Error::InvalidArgument(format!(
            "{what}: handles {:?} and point weights {:?} do not agree",
            handles.dims(),
            point_weights.dims()
        )));
    }
    let flat = handles.permute((0, 2, 1, 3))?.contiguous()?.reshape((b, k, m * 3))?;
    Ok(point_weights.matmul(&flat)?.reshape((b, n, m, 3))?.permute((0, 2, 1, 3))?)
}

/// Mean over the batch and over ordered pairs of distinct handles of cos^2 between their fields.
pub fn distinctness(handles: &Tensor, point_weights: &Tensor) -> Result<Tensor> {
    let f = fields(handles, point_weights, "distinctness")?;
    let (b, m, n, _) = f.dims4()?;
    if m < 2 {
        return Ok(Tensor::zeros((), f.dtype(), f.device())?);
    }
    let f = f.contiguous()?.reshape((b, m, n * 3))?;
    let gram = f.matmul(&f.transpose(1, 2)?)?;
    let norms = (f.sqr()?.sum_keepdim(D::Minus1)? + 1e-12)?.sqrt()?;
    let cos = gram.broadcast_div(&norms)?.broadcast_div(&norms.transpose(1, 2)?)?;
    let off = (Tensor::ones((m, m), f.dtype(), f.device())? - Tensor::eye(m, f.dtype(), f.device())?)?;
    Ok((cos.sqr()?.broadcast_mul(&off)?.sum_all()? / (b * m * (m - 1)) as f64)?)
}

/// The travel shortfall, and the excess past `cap` when there is one (see the module doc);
/// points (B, N, 3) give each shape's diagonal.
pub fn travel(
    handles: &Tensor,
    ranges: &Tensor,
    point_weights: &Tensor,
    points: &Tensor,
    target: f64,
    cap: Option<f64>,
) -> Result<Tensor> {
    let f = fields(handles, point_weights, "travel")?;
    let (b, m, _, _) = f.dims4()?;
    if ranges.dims() != [b, m, 2] || points.dims3()?.0 != b || !(target > 0.0) || cap.is_some_and(|c| !(c > target)) {
        return Err(Error::InvalidArgument(format!(
            "travel: ranges {:?} for {m} handles, points {:?}, target {target}, cap {cap:?}",
            ranges.dims(),
            points.dims()
        )));
    }
    let reach = (f.sqr()?.sum(D::Minus1)? + 1e-12)?.sqrt()?.max(D::Minus1)?; // (B, m)
    let end = (ranges * ranges.sign()?.detach())?.max(D::Minus1)?; // (B, m)
    let extent = (points.max(1)? - points.min(1)?)?.detach(); // (B, 3)
    let diagonal = extent.sqr()?.sum_keepdim(D::Minus1)?.sqrt()?; // (B, 1)
    let t = (reach * end)?.broadcast_div(&diagonal)?;
    let short = (1.0 - (&t / target)?)?.relu()?;
    // without a cap the graph is the one runs before the cap were trained with: bit for bit
    let cost = match cap {
        None => short,
        Some(cap) => (short + ((t / cap)? - 1.0)?.relu()?)?,
    };
    Ok(cost.mean_all()?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{finite_difference_check, noise, tensor as t};
    use candle_core::Device;

    /// Identity point weights: the fields are the handles themselves (N = K).
    fn identity(b: usize, k: usize) -> Tensor {
        Tensor::eye(k, candle_core::DType::F64, &Device::Cpu).unwrap().unsqueeze(0).unwrap().repeat((b, 1, 1)).unwrap()
    }

    #[test]
    fn twins_and_opposites_cost_one_orthogonal_fields_nothing() {
        // K = 2, three handles: h0 moves point 0 along x, h1 the opposite, h2 moves point 1 along z
        let h = t(
            vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            &[1, 3, 2, 3],
        );
        let l = distinctness(&h, &identity(1, 2)).unwrap().to_scalar::<f64>().unwrap();
        // cos^2 = 1 for (0, 1) and (1, 0), 0 for the four pairs with h2: 2 / 6
        assert!((l - 1.0 / 3.0).abs() < 1e-9, "{l}");
    }

    #[test]
    fn travel_is_zero_past_the_target_and_grows_as_handles_move_less() {
        // one handle moving point 0 by 1 per unit coefficient; the shape's diagonal is sqrt(3)
        let h = t(vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[1, 1, 2, 3]);
        let points = t(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], &[1, 2, 3]);
        let d = 3f64.sqrt();
        let at = |lo: f64, hi: f64| {
            travel(&h, &t(vec![lo, hi], &[1, 1, 2]), &identity(1, 2), &points, 0.1, None)
                .unwrap()
                .to_scalar::<f64>()
                .unwrap()
        };
        assert!(at(-0.2 * d, 0.05).abs() < 1e-6, "the far end reaches 20 % of the diagonal");
        assert!((at(-0.05 * d, 0.01) - 0.5).abs() < 1e-6, "5 % of the diagonal: half the target short");
        assert!(at(-0.01, 0.01 * d) > at(-0.01, 0.05 * d));
    }

    #[test]
    fn a_travel_cap_costs_only_past_itself() {
        let h = t(vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0], &[1, 1, 2, 3]);
        let points = t(vec![0.0, 0.0, 0.0, 1.0, 1.0, 1.0], &[1, 2, 3]);
        let d = 3f64.sqrt();
        let at = |lo: f64, hi: f64, cap| {
            travel(&h, &t(vec![lo, hi], &[1, 1, 2]), &identity(1, 2), &points, 0.1, cap)
                .unwrap()
                .to_scalar::<f64>()
                .unwrap()
        };
        assert!(at(-0.12 * d, 0.05, Some(0.15)).abs() < 1e-6, "12 % lies between target and cap");
        assert!((at(-0.3 * d, 0.05, Some(0.15)) - 1.0).abs() < 1e-6, "30 % is the cap over by itself");
        assert_eq!(at(-0.3 * d, 0.05, None), 0.0, "no cap, no cost past the target");
        assert!((at(-0.05 * d, 0.01, Some(0.15)) - 0.5).abs() < 1e-6, "the shortfall stays as it was");
        assert!(travel(&h, &t(vec![-0.1, 0.1], &[1, 1, 2]), &identity(1, 2), &points, 0.1, Some(0.1)).is_err());
    }

    #[test]
    fn gradients_match_finite_differences() {
        let h = noise(&[2, 3, 4, 3], 1.0, 11);
        let w = noise(&[2, 5, 4], 1.0, 12);
        finite_difference_check(&[h.clone(), w.clone()], |x| distinctness(&x[0], &x[1]), 1e-6);
        let r = noise(&[2, 3, 2], 0.1, 13);
        let p = noise(&[2, 5, 3], 1.0, 14);
        finite_difference_check(
            &[h.clone(), r.clone(), w.clone()],
            |x| travel(&x[0], &x[1], &x[2], &p, 0.5, None),
            1e-6,
        );
        finite_difference_check(&[h, r, w], |x| travel(&x[0], &x[1], &x[2], &p, 0.05, Some(0.2)), 1e-6);
    }
}
