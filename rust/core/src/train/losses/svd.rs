//! The authors' SVD loss: for each meta-handle M (K x 3, the uncentred control point offsets),
//! the smallest eigenvalue of the Gram matrix M^T M (their torch_batch_svd of it, s[:, 2]), i.e.
//! the squared distance of the offsets to their best plane through 0; mean over B * m.
//!
//! Here the 3 x 3 eigenproblem is solved in closed form in f64, outside the graph, and the loss
//! is |M stopgrad(u_min)|^2: the same value, and the exact gradient 2 M u u^T (an eigenvector is
//! a stationary point of the Rayleigh quotient, so u's own derivative contributes nothing).
//! Where lambda_min is repeated the loss is not differentiable; any unit u of the eigenspace
//! gives the value and a valid subgradient.

use crate::geometry::{cross, dot};
use crate::{Error, Result};
use candle_core::{DType, Tensor};

/// Smallest eigenvalue of a symmetric 3 x 3 matrix and a unit eigenvector of it, by the
/// trigonometric formula for the eigenvalues and cross products of the rows of A - lambda I.
pub fn smallest_eigen(a: &[[f64; 3]; 3]) -> (f64, [f64; 3]) {
    let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
    let q = (a[0][0] + a[1][1] + a[2][2]) / 3.0;
    let p = (((a[0][0] - q).powi(2) + (a[1][1] - q).powi(2) + (a[2][2] - q).powi(2) + 2.0 * off) / 6.0).sqrt();
    if p == 0.0 {
        return (q, [1.0, 0.0, 0.0]);
    }
    let b: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| (a[i][j] - if i == j { q } else { 0.0 }) / p));
    let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1]) - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
        + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let lambda = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    let rows: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| a[i][j] - if i == j { lambda } else { 0.0 }));
    let u = null_vector(&rows);
    // acos loses half the digits of lambda near a repeated eigenvalue; the Rayleigh quotient of
    // u is exact to rounding there (u's error only moves it by gap * angle^2), and it is the
    // value the loss computes
    let au: [f64; 3] = std::array::from_fn(|i| a[i][0] * u[0] + a[i][1] * u[1] + a[i][2] * u[2]);
    (u[0] * au[0] + u[1] * au[1] + u[2] * au[2], u)
}

fn norm2(a: &[f64; 3]) -> f64 {
    dot(*a, *a)
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = norm2(&a).sqrt();
    a.map(|x| x / n)
}

/// A unit vector (nearly) orthogonal to the rows of a rank <= 2 matrix.
fn null_vector(r: &[[f64; 3]; 3]) -> [f64; 3] {
    let crosses = [cross(r[0], r[1]), cross(r[0], r[2]), cross(r[1], r[2])];
    let best = crosses.iter().copied().max_by(|a, b| norm2(a).total_cmp(&norm2(b))).expect("three crosses");
    let row = r.iter().copied().max_by(|a, b| norm2(a).total_cmp(&norm2(b))).expect("three rows");
    let big = norm2(&row);
    if big == 0.0 {
        return [1.0, 0.0, 0.0];
    }
    if norm2(&best) > 1e-20 * big * big {
        return unit(best);
    }
    // rank 1 (lambda_min repeated): any vector orthogonal to the one row direction
    let axis = if row[0].abs() <= row[1].abs() && row[0].abs() <= row[2].abs() {
        [1.0, 0.0, 0.0]
    } else if row[1].abs() <= row[2].abs() {
        [0.0, 1.0, 0.0]
    } else {
        [0.0, 0.0, 1.0]
    };
    unit(cross(row, axis))
}

/// Mean over the B * m handles (B, m, K, 3) of lambda_min(M^T M).
pub fn svd(handles: &Tensor) -> Result<Tensor> {
    let (b, m, k, three) = handles
        .dims4()
        .map_err(|_| Error::InvalidArgument(format!("svd: handles {:?} must be (B, m, K, 3)", handles.dims())))?;
    if three != 3 || b * m * k == 0 {
        return Err(Error::InvalidArgument(format!("svd: handles {:?} must be (B, m, K, 3)", handles.dims())));
    }
    let n = b * m;
    let mats = handles.reshape((n, k, 3))?;
    let values = mats.detach().to_dtype(DType::F64)?.flatten_all()?.to_vec1::<f64>()?;
    let mut u = Vec::with_capacity(n * 3);
    for h in values.chunks_exact(k * 3) {
        let mut g = [[0.0f64; 3]; 3];
        for row in h.chunks_exact(3) {
            for i in 0..3 {
                for j in 0..3 {
                    g[i][j] += row[i] * row[j];
                }
            }
        }
        u.extend(smallest_eigen(&g).1);
    }
    let u = Tensor::from_vec(u, (n, 3, 1), handles.device())?.to_dtype(handles.dtype())?;
    Ok((mats.matmul(&u)?.sqr()?.sum_all()? / n as f64)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{finite_difference_check, noise};
    use candle_core::{Device, Var};
    use faer::{Mat, Side};

    fn faer_min(a: &[[f64; 3]; 3]) -> f64 {
        Mat::<f64>::from_fn(3, 3, |i, j| a[i][j]).self_adjoint_eigenvalues(Side::Lower).unwrap()[0]
    }

    fn check(a: &[[f64; 3]; 3]) {
        let (l, u) = smallest_eigen(a);
        let scale = a.iter().flatten().map(|x| x.abs()).fold(0.0, f64::max).max(1e-300);
        assert!((l - faer_min(a)).abs() <= 1e-12 * scale, "{a:?}: {l} vs {}", faer_min(a));
        assert!((norm2(&u) - 1.0).abs() < 1e-12);
        // A u = lambda u
        for i in 0..3 {
            let au = a[i][0] * u[0] + a[i][1] * u[1] + a[i][2] * u[2];
            assert!((au - l * u[i]).abs() <= 1e-9 * scale, "{a:?}: row {i} {au} vs {}", l * u[i]);
        }
    }

    #[test]
    fn eigen_against_faer_including_degenerate_spectra() {
        check(&[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]);
        check(&[[0.0; 3]; 3]);
        check(&[[3.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        check(&[[1.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, 3.0]]);
        check(&[[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]]);
        check(&[[4.0, 1.0, 0.5], [1.0, 3.0, 0.25], [0.5, 0.25, 1e-9]]);
        // a rotated diag(1, 1 + 1e-7, 3): nearly repeated smallest eigenvalue
        let (c, s) = (0.6f64, 0.8f64);
        let r = [[c, -s, 0.0], [s * c, c * c, -s], [s * s, s * c, c]];
        let d = [1.0, 1.0 + 1e-7, 3.0];
        let a: [[f64; 3]; 3] =
            std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| r[i][k] * d[k] * r[j][k]).sum()));
        check(&a);
        let r = noise(&[200, 7, 3], 1.0, 9).to_vec3::<f64>().unwrap();
        for m in r {
            let g: [[f64; 3]; 3] =
                std::array::from_fn(|i| std::array::from_fn(|j| m.iter().map(|row| row[i] * row[j]).sum()));
            check(&g);
        }
    }

    #[test]
    fn planar_handle_gives_zero_and_a_line_of_offsets_too() {
        // K = 4 offsets in the plane z = 0 (through 0): lambda_min = 0
        let h = Tensor::from_vec(
            vec![1.0f64, 2.0, 0.0, -1.0, 0.5, 0.0, 0.3, -0.7, 0.0, 2.0, 1.0, 0.0],
            (1, 1, 4, 3),
            &Device::Cpu,
        )
        .unwrap();
        assert!(svd(&h).unwrap().to_scalar::<f64>().unwrap().abs() < 1e-28);
        // a tilted plane through 0, in f32: zero up to rounding
        let n = [1.0f64, -2.0, 0.5];
        let pts: Vec<f32> = (0..6)
            .flat_map(|i| {
                let a = [i as f64 * 0.3 - 0.7, 1.0, (i as f64).cos()];
                let t = cross(a, n);
                t.map(|x| x as f32)
            })
            .collect();
        let h = Tensor::from_vec(pts, (1, 1, 6, 3), &Device::Cpu).unwrap();
        assert!(svd(&h).unwrap().to_scalar::<f32>().unwrap().abs() < 1e-6);
        // uncentred: offsets in the plane z = 1 do not count as planar; M^T M = diag(2, 2, 4)
        let h = Tensor::from_vec(
            vec![1.0f64, 0.0, 1.0, -1.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, -1.0, 1.0],
            (1, 1, 4, 3),
            &Device::Cpu,
        )
        .unwrap();
        assert!((svd(&h).unwrap().to_scalar::<f64>().unwrap() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn value_is_the_mean_smallest_eigenvalue_and_gradient_is_2_m_u_ut() {
        let h = noise(&[2, 3, 5, 3], 1.0, 11);
        let mats = h.reshape((6, 5, 3)).unwrap().to_vec3::<f64>().unwrap();
        let mut expected = 0.0;
        let mut grad = Vec::new();
        for m in &mats {
            let g: [[f64; 3]; 3] =
                std::array::from_fn(|i| std::array::from_fn(|j| m.iter().map(|row| row[i] * row[j]).sum()));
            expected += faer_min(&g) / 6.0;
            let (_, u) = smallest_eigen(&g);
            for row in m {
                let mu = row[0] * u[0] + row[1] * u[1] + row[2] * u[2];
                grad.extend((0..3).map(|d| 2.0 * mu * u[d] / 6.0));
            }
        }
        let v = Var::from_tensor(&h).unwrap();
        let l = svd(v.as_tensor()).unwrap();
        assert!((l.to_scalar::<f64>().unwrap() - expected).abs() < 1e-12);
        let g = l.backward().unwrap().get(v.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
        for (a, b) in g.iter().zip(&grad) {
            assert!((a - b).abs() < 1e-12);
        }
        finite_difference_check(&[h], |x| svd(&x[0]), 1e-6);
    }

    #[test]
    fn bad_shapes_are_errors() {
        assert!(svd(&Tensor::zeros((2, 3, 4), DType::F32, &Device::Cpu).unwrap()).is_err());
        assert!(svd(&Tensor::zeros((2, 3, 4, 2), DType::F32, &Device::Cpu).unwrap()).is_err());
    }
}
