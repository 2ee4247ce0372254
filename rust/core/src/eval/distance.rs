//! Distances between shapes for evaluation, in f64: the authors' Chamfer distance (squared
//! nearest-neighbour distances, mean each way, summed) by k-d tree, and the coverage and minimum
//! matching distance of a generated set against a reference set (Achlioptas et al. 2018).

use crate::geometry::Vec3;
use crate::{Error, Result};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rayon::prelude::*;

/// A point cloud indexed for nearest-neighbour queries.
pub struct Cloud {
    points: Vec<Vec3>,
    tree: ImmutableKdTree<f64, 3>,
}

impl Cloud {
    pub fn new(points: &[Vec3]) -> Result<Cloud> {
        if points.is_empty() || !points.iter().flatten().all(|x| x.is_finite()) {
            return Err(Error::InvalidArgument("a point cloud needs at least one point, all finite".into()));
        }
        let tree = ImmutableKdTree::new_from_slice(points)
            .map_err(|e| Error::InvalidArgument(format!("cannot index a point cloud: {e:?}")))?;
        Ok(Cloud { points: points.to_vec(), tree })
    }

    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// mean over `from` of the squared distance to the nearest point of this cloud.
    fn mean_nearest_squared(&self, from: &[Vec3]) -> f64 {
        let sum: f64 =
            from.iter().map(|p| self.tree.query(p).nearest_one::<SquaredEuclidean<f64>>().execute().distance).sum();
        sum / from.len() as f64
    }
}

/// CD(a, b) = mean_i min_j |a_i - b_j|^2 + mean_j min_i |a_i - b_j|^2.
pub fn chamfer(a: &Cloud, b: &Cloud) -> f64 {
    b.mean_nearest_squared(&a.points) + a.mean_nearest_squared(&b.points)
}

pub struct Coverage {
    /// Share of the reference shapes that are the nearest reference of some generated shape.
    pub coverage: f64,
    /// Mean over the reference shapes of the distance to the nearest generated shape.
    pub mmd: f64,
}

/// COV and MMD of `generated` against `reference`, both by Chamfer distance.
pub fn coverage(generated: &[Cloud], reference: &[Cloud]) -> Result<Coverage> {
    if generated.is_empty() || reference.is_empty() {
        return Err(Error::InvalidArgument("coverage needs generated and reference shapes".into()));
    }
    // distances[g][r]
    let distances: Vec<Vec<f64>> =
        generated.par_iter().map(|g| reference.iter().map(|r| chamfer(g, r)).collect()).collect();
    let argmin = |row: &[f64]| row.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).map(|(i, _)| i).unwrap_or(0);
    let mut covered = vec![false; reference.len()];
    for row in &distances {
        covered[argmin(row)] = true;
    }
    let mmd =
        (0..reference.len()).map(|r| distances.iter().map(|row| row[r]).fold(f64::INFINITY, f64::min)).sum::<f64>()
            / reference.len() as f64;
    Ok(Coverage { coverage: covered.iter().filter(|&&c| c).count() as f64 / reference.len() as f64, mmd })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chamfer_of_known_clouds() {
        let a = Cloud::new(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]).unwrap();
        let b = Cloud::new(&[[0.0, 0.5, 0.0]]).unwrap();
        // a -> b: (0.25 + 1.25) / 2 = 0.75; b -> a: 0.25
        assert!((chamfer(&a, &b) - 1.0).abs() < 1e-12);
        assert_eq!(chamfer(&a, &a), 0.0);
    }

    #[test]
    fn coverage_and_mmd_of_known_sets() {
        let at = |x: f64| Cloud::new(&[[x, 0.0, 0.0]]).unwrap();
        // generated near references 0 and 1, none near 10
        let generated = [at(0.1), at(0.9), at(1.1)];
        let reference = [at(0.0), at(1.0), at(10.0)];
        let c = coverage(&generated, &reference).unwrap();
        assert!((c.coverage - 2.0 / 3.0).abs() < 1e-12);
        // per reference, the nearest generated: 2 * 0.01, 2 * 0.01, 2 * 8.9^2
        let expected = (0.02 + 0.02 + 2.0 * 8.9f64.powi(2)) / 3.0;
        assert!((c.mmd - expected).abs() < 1e-9, "{} vs {expected}", c.mmd);
    }

    #[test]
    fn empty_or_non_finite_clouds_are_refused() {
        assert!(Cloud::new(&[]).is_err());
        assert!(Cloud::new(&[[f64::NAN, 0.0, 0.0]]).is_err());
    }
}
