//! Floor contact by construction. A shape's floor contacts are its vertices within `BAND` of
//! its height above the lowest point (feet, a pedestal's disk, a sofa's base). A handle keeps
//! them on the floor when it moves none of them vertically: for its vertical control-point
//! offsets m (K), W_F m = 0, W_F the floor vertices' rows of the weights. Feet may still slide,
//! splay or spread: only the vertical part is constrained.
//!
//! `FloorProjector` maps any vertical offsets m to the nearest ones that keep the floor, allowing
//! a free vertical translation t (which moves the shape without changing it, and is exact since
//! the weights sum to 1): m' = P (m + t 1), P the projector onto the null space of W_F and t the
//! translation that needs the least correction. So a handle that pushed every foot down becomes
//! one that raises the rest of the shape on longer legs, instead of losing its motion.
//!
//! W_F has far more rows than K on most meshes but a low numerical rank (biharmonic weights are
//! smooth, and feet sit near a few control points), so its row space is taken from the
//! eigenvectors of W_F^T W_F above a relative threshold; the drift left is below `RANK_TOLERANCE`
//! relative to the floor's own motion. For shapes whose control points come in mirror pairs the
//! Gram matrix is averaged with its mirror image first, so the projection commutes with the mirror
//! symmetrization and mirror-symmetric handles stay exactly symmetric.

use crate::geometry::Vec3;
use crate::{Error, Result};
use ndarray::{Array2, ArrayView2};

/// Share of the height above the lowest point within which a vertex is a floor contact.
pub const BAND: f64 = 0.01;

/// Eigenvalues of W_F^T W_F below this share of the largest count as zero: the motion they
/// would remove moves the floor by at most sqrt(RANK_TOLERANCE) of the floor's largest motion.
pub const RANK_TOLERANCE: f64 = 1e-10;

/// The floor contacts of `vertices` (Z up): indices within `BAND` of the height above the lowest
/// vertex. Empty for no vertices.
pub fn floor_rows(vertices: &[Vec3]) -> Vec<usize> {
    let Some((lo, hi)) = crate::geometry::bounding_box(vertices) else { return Vec::new() };
    let limit = lo[2] + BAND * (hi[2] - lo[2]);
    (0..vertices.len()).filter(|&i| vertices[i][2] <= limit).collect()
}

/// Q (K x K) with Q m the floor-keeping vertical offsets nearest m (module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct FloorProjector {
    pub matrix: Array2<f64>,
}

impl FloorProjector {
    /// From the floor contacts' weight rows (f x K) and each control point's mirror partner
    /// (`partners[k]`, None without one; empty for no mirror pairing).
    pub fn new(floor_weights: ArrayView2<'_, f64>, partners: &[Option<usize>]) -> Result<FloorProjector> {
        let (f, k) = floor_weights.dim();
        if k == 0 || !(partners.is_empty() || partners.len() == k) || partners.iter().flatten().any(|&p| p >= k) {
            return Err(Error::InvalidArgument(format!(
                "floor projector: {k} control points with {} mirror partners",
                partners.len()
            )));
        }
        if f == 0 {
            // nothing stands on a floor: every offset keeps it
            return Ok(FloorProjector { matrix: Array2::eye(k) });
        }
        if floor_weights.iter().any(|x| !x.is_finite()) {
            return Err(Error::InvalidArgument(
                "floor projector: the floor weights hold NaN or infinite values".into(),
            ));
        }
        let mut gram = floor_weights.t().dot(&floor_weights);
        if !partners.is_empty() {
            let partner = |i: usize| partners[i].unwrap_or(i);
            let mirrored = Array2::from_shape_fn((k, k), |(i, j)| gram[[partner(i), partner(j)]]);
            gram = (gram + mirrored) * 0.5;
        }
        let g = faer::Mat::<f64>::from_fn(k, k, |i, j| gram[[i, j]]);
        let eigen = g
            .self_adjoint_eigen(faer::Side::Lower)
            .map_err(|e| Error::Solve(format!("floor projector: eigendecomposition failed ({e:?})")))?;
        let (values, vectors) = (eigen.S().column_vector(), eigen.U());
        let largest = (0..k).map(|i| values[i]).fold(0.0f64, f64::max);
        // R = U_r U_r^T over the significant eigenvectors: the floor's row space.
        let mut row_space = Array2::<f64>::zeros((k, k));
        for r in (0..k).filter(|&r| values[r] > RANK_TOLERANCE * largest) {
            for i in 0..k {
                for j in 0..k {
                    row_space[[i, j]] += vectors[(i, r)] * vectors[(j, r)];
                }
            }
        }
        let p = Array2::<f64>::eye(k) - &row_space;
        // the best translation t = -(R 1)^T m / (1^T R 1): Q = P - (P 1)(R 1)^T / (1^T R 1)
        let r1 = row_space.sum_axis(ndarray::Axis(1));
        let p1 = p.sum_axis(ndarray::Axis(1));
        let denominator = r1.sum();
        let matrix = if denominator > 0.0 {
            let outer = Array2::from_shape_fn((k, k), |(i, j)| p1[i] * r1[j] / denominator);
            p - outer
        } else {
            p
        };
        Ok(FloorProjector { matrix })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::Array1;

    /// Weights of four feet on the floor over 6 control points: each foot mostly on one of the
    /// first four points, a little on the fifth; the sixth (the seat) touches no foot.
    fn feet() -> Array2<f64> {
        let mut w = Array2::zeros((8, 6));
        for foot in 0..4 {
            for corner in 0..2 {
                let row = 2 * foot + corner;
                w[[row, foot]] = 0.8 - 0.1 * corner as f64;
                w[[row, 4]] = 0.2 + 0.1 * corner as f64;
            }
        }
        w
    }

    #[test]
    fn projected_offsets_keep_every_floor_contact_and_a_drop_becomes_a_lift() {
        let w = feet();
        let q = FloorProjector::new(w.view(), &[]).unwrap().matrix;
        // any offsets: the floor does not move
        let m = Array1::from(vec![0.3, -0.2, 0.5, 0.1, -0.4, 0.7]);
        let moved = w.dot(&q.dot(&m));
        assert!(moved.iter().all(|x| x.abs() < 1e-12), "{moved}");
        // the floor's control points pushed down by 0.1: the seat rises by 0.1 instead
        let drop = Array1::from(vec![-0.1, -0.1, -0.1, -0.1, -0.1, 0.0]);
        let lifted = q.dot(&drop);
        assert!((lifted[5] - 0.1).abs() < 1e-12 && lifted.iter().take(5).all(|x| x.abs() < 1e-12), "{lifted}");
        // offsets that keep the floor already are left alone
        let seat = Array1::from(vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.4]);
        assert!((q.dot(&seat) - &seat).iter().all(|x| x.abs() < 1e-12));
    }

    #[test]
    fn with_mirror_partners_the_projection_commutes_with_the_mirror() {
        // feet 0/1 and 2/3 are mirror pairs, but the floor rows are not symmetric
        let mut w = feet();
        w[[0, 0]] = 0.9;
        w[[0, 4]] = 0.1;
        let partners = [Some(1), Some(0), Some(3), Some(2), None, None];
        let q = FloorProjector::new(w.view(), &partners).unwrap().matrix;
        let swap = |v: &Array1<f64>| Array1::from_shape_fn(6, |i| v[partners[i].unwrap_or(i)]);
        let m = Array1::from(vec![0.3, 0.3, -0.5, -0.5, 0.2, 0.6]);
        let qm = q.dot(&m);
        assert!((swap(&qm) - &qm).iter().all(|x| x.abs() < 1e-12), "{qm}");
    }

    #[test]
    fn floor_rows_are_the_lowest_band_and_no_floor_keeps_everything() {
        let v = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.005], [0.0, 1.0, 0.02], [0.0, 0.0, 1.0]];
        assert_eq!(floor_rows(&v), [0, 1]);
        assert!(floor_rows(&[]).is_empty());
        let none = FloorProjector::new(Array2::zeros((0, 3)).view(), &[]).unwrap();
        assert_eq!(none.matrix, Array2::<f64>::eye(3));
        assert!(FloorProjector::new(Array2::zeros((2, 3)).view(), &[Some(5), None, None]).is_err());
    }
}
