//! Chamfer distance as the authors use it (pytorch3d knn, K = 1, squared distances, mean over
//! points, per sample): the nearest neighbours are found outside the graph (they carry no
//! gradient, as argmin), then the chosen pairs' squared distances are recomputed with autograd,
//! which gives the same value and gradient.

use crate::{Error, Result};
use candle_core::{Tensor, D};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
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
    let xs = as_points(x)?;
    let ys = as_points(y)?;
    let nearest: Vec<u32> = (0..b)
        .into_par_iter()
        .flat_map_iter(|bb| {
            let (from, to) = (&xs[bb * n..(bb + 1) * n], &ys[bb * m..(bb + 1) * m]);
            nearest_indices(from, to).into_iter().map(move |j| (bb * m) as u32 + j)
        })
        .collect();
    let idx = Tensor::from_vec(nearest, b * n, x.device())?;
    let ny = y.reshape((b * m, 3))?.index_select(&idx, 0)?.reshape((b, n, 3))?;
    Ok((x - ny)?.sqr()?.sum(D::Minus1)?.mean(1)?)
}

fn as_points(t: &Tensor) -> Result<Vec<[f32; 3]>> {
    let flat = t.detach().flatten_all()?.to_vec1::<f32>()?;
    Ok(flat.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
}

/// Below this many candidate pairs a linear scan beats building a tree.
const TREE_MIN_PAIRS: usize = 64 * 1024;

/// For each point of `from`, the index of its nearest point in `to` (not empty).
fn nearest_indices(from: &[[f32; 3]], to: &[[f32; 3]]) -> Vec<u32> {
    let finite = |ps: &[[f32; 3]]| ps.iter().flatten().all(|v| v.is_finite());
    // the tree needs finite coordinates; a scan gives NaN input a defined (first) neighbour
    if from.len() * to.len() >= TREE_MIN_PAIRS && finite(from) && finite(to) {
        if let Ok(tree) = ImmutableKdTree::<f32, 3>::new_from_slice(to) {
            return from.iter().map(|p| tree.query(p).nearest_one::<SquaredEuclidean<f32>>().execute().item).collect();
        }
    }
    nearest_by_scan(from, to)
}

fn nearest_by_scan(from: &[[f32; 3]], to: &[[f32; 3]]) -> Vec<u32> {
    // `to` by coordinate, so the distance loop vectorizes
    let [qx, qy, qz]: [Vec<f32>; 3] = std::array::from_fn(|d| to.iter().map(|q| q[d]).collect());
    let mut dist = vec![0.0f32; to.len()];
    from.iter()
        .map(|p| {
            for (j, d) in dist.iter_mut().enumerate() {
                *d = (p[0] - qx[j]).powi(2) + (p[1] - qy[j]).powi(2) + (p[2] - qz[j]).powi(2);
            }
            let best = dist.iter().fold(f32::INFINITY, |a, &b| a.min(b));
            // first index on ties; NaN distances fall back to the first point
            dist.iter().position(|&d| d == best).unwrap_or(0) as u32
        })
        .collect()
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

    #[test]
    fn tree_and_scan_find_the_same_neighbours() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut cloud = |n: usize| -> Vec<[f32; 3]> {
            (0..n).map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0))).collect()
        };
        let (from, to) = (cloud(700), cloud(300));
        assert!(from.len() * to.len() >= TREE_MIN_PAIRS, "the tree path must be the one exercised");
        let d2 = |p: &[f32; 3], j: u32| (0..3).map(|d| (p[d] - to[j as usize][d]).powi(2)).sum::<f32>();
        let (tree, scan) = (nearest_indices(&from, &to), nearest_by_scan(&from, &to));
        for ((p, a), b) in from.iter().zip(tree).zip(scan) {
            assert_eq!(d2(p, a), d2(p, b));
        }
    }

    #[test]
    fn non_finite_points_still_get_a_neighbour() {
        let mut from = vec![[0.5f32, 0.0, 0.0]; 400];
        from[7] = [f32::NAN, 0.0, 0.0];
        let to = vec![[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0]].repeat(100);
        let idx = nearest_indices(&from, &to);
        assert_eq!(idx.len(), 400);
        assert_eq!(idx[7], 0);
        assert!(idx.iter().all(|&j| (j as usize) < to.len()));
    }
}
