//! Chamfer distance as the authors use it (pytorch3d knn, K = 1, squared distances, mean over
//! points, per sample): the nearest neighbours are found outside the graph (they carry no
//! gradient, as argmin), then the chosen pairs' squared distances are recomputed with autograd,
//! which gives the same value and gradient.

use crate::{Error, Result};
use candle_core::{Tensor, D};
use rayon::prelude::*;

/// Per sample CD(x, y) = mean_i min_j |x_i - y_j|^2 + mean_j min_i |x_i - y_j|^2: x (B, N, 3),
/// y (B, M, 3) -> (B,).
pub fn chamfer(x: &Tensor, y: &Tensor) -> Result<Tensor> {
    Ok((one_way(x, y)? + one_way(y, x)?)?)
}

/// mean_i min_j |x_i - y_j|^2 (B,).
fn one_way(x: &Tensor, y: &Tensor) -> Result<Tensor> {
    let (b, n, three) = x.dims3()?;
    let (by, m, three_y) = y.dims3()?;
    if three != 3 || three_y != 3 || by != b || m == 0 {
        return Err(Error::InvalidArgument(format!("chamfer of {:?} and {:?}", x.dims(), y.dims())));
    }
    let xs = x.detach().flatten_all()?.to_vec1::<f32>()?;
    let ys = y.detach().flatten_all()?.to_vec1::<f32>()?;
    // y by coordinate, so the distance loop below vectorizes
    let soa: Vec<[Vec<f32>; 3]> =
        (0..b).map(|bb| std::array::from_fn(|d| (0..m).map(|j| ys[(bb * m + j) * 3 + d]).collect())).collect();
    let nearest: Vec<u32> = (0..b * n)
        .into_par_iter()
        .map_init(
            || vec![0.0f32; m],
            |dist, i| {
                let bb = i / n;
                let (p, [qx, qy, qz]) = (&xs[i * 3..i * 3 + 3], &soa[bb]);
                for (j, d) in dist.iter_mut().enumerate() {
                    *d = (p[0] - qx[j]).powi(2) + (p[1] - qy[j]).powi(2) + (p[2] - qz[j]).powi(2);
                }
                let best = dist.iter().fold(f32::INFINITY, |a, &b| a.min(b));
                // first index on ties; NaN distances (NaN input) fall back to the first point
                let j = dist.iter().position(|&d| d == best).unwrap_or(0);
                (bb * m + j) as u32
            },
        )
        .collect();
    let idx = Tensor::from_vec(nearest, b * n, x.device())?;
    let ny = y.reshape((b * m, 3))?.index_select(&idx, 0)?.reshape((b, n, 3))?;
    Ok((x - ny)?.sqr()?.sum(D::Minus1)?.mean(1)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    #[test]
    fn chamfer_value_and_gradient() {
        let x = Var::from_vec(vec![0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0], (1, 2, 3), &Device::Cpu).unwrap();
        let y = Tensor::from_vec(vec![0.0f32, 0.5, 0.0], (1, 1, 3), &Device::Cpu).unwrap();
        let c = chamfer(x.as_tensor(), &y).unwrap();
        // x->y: (0.25 + 1.25) / 2; y->x: 0.25
        let v = c.to_vec1::<f32>().unwrap()[0];
        assert!((v - 1.0).abs() < 1e-6, "{v}");
        let g = c.sum_all().unwrap().backward().unwrap();
        let gx = g.get(x.as_tensor()).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        // d/dx0 = 2 (x0 - y) / 2 + 2 (x0 - y); d/dx1 = 2 (x1 - y) / 2
        let e = [0.0, -1.5, 0.0, 1.0, -0.5, 0.0];
        for (a, b) in gx.iter().zip(e) {
            assert!((a - b).abs() < 1e-6, "{gx:?}");
        }
    }
}
