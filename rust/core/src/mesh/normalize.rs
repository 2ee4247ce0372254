//! Bounding boxes and the normalization into the unit sphere, as the authors do it: subtract the
//! bounding-box centre, divide by the largest distance of a vertex from it. Written to stay
//! finite for any finite input whose extent fits an f64.

use super::Normalization;

use crate::geometry::bounding_box;

/// The box diagonal's length (infinite if the extent overflows).
pub(crate) fn diagonal((lo, hi): ([f64; 3], [f64; 3])) -> f64 {
    length(std::array::from_fn(|k| hi[k] - lo[k]))
}

/// Euclidean length without overflow in the squares.
pub(crate) fn length(a: [f64; 3]) -> f64 {
    a[0].hypot(a[1]).hypot(a[2])
}

impl Normalization {
    /// The normalization that puts `points` in the unit sphere: centre of their bounding box to
    /// the origin, farthest point at distance 1. Scale 1 when all points coincide (or none).
    pub fn unit_sphere(points: &[[f64; 3]]) -> Normalization {
        let Some((lo, hi)) = bounding_box(points) else {
            return Normalization::IDENTITY;
        };
        // Halves first: (lo + hi) / 2 would overflow for extents near f64::MAX.
        let center: [f64; 3] = std::array::from_fn(|k| lo[k] / 2.0 + hi[k] / 2.0);
        let radius = points.iter().map(|p| length(std::array::from_fn(|k| p[k] - center[k]))).fold(0.0, f64::max);
        Normalization { center, scale: if radius > 0.0 { radius } else { 1.0 } }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unit_sphere() {
        let points = [[1.0, 1.0, 1.0], [3.0, 1.0, 1.0], [1.0, 5.0, 1.0]];
        let n = Normalization::unit_sphere(&points);
        assert_eq!(n.center, [2.0, 3.0, 1.0]);
        assert_eq!(n.scale, 5f64.sqrt());
        assert_eq!(n.invert(n.apply([3.0, 1.0, 1.0])), [3.0, 1.0, 1.0]);
    }

    #[test]
    fn coincident_points_keep_scale_one() {
        let n = Normalization::unit_sphere(&[[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]);
        assert_eq!(n, Normalization { center: [1.0, 2.0, 3.0], scale: 1.0 });
        assert_eq!(Normalization::unit_sphere(&[]), Normalization::IDENTITY);
    }

    #[test]
    fn huge_coordinates_stay_finite() {
        let big = f64::MAX / 2.0;
        let n = Normalization::unit_sphere(&[[-big, 0.0, 0.0], [big, 0.0, 0.0]]);
        assert_eq!(n.center, [0.0; 3]);
        assert_eq!(n.scale, big);
        assert!(diagonal(bounding_box(&[[-f64::MAX, 0.0, 0.0], [f64::MAX, 0.0, 0.0]]).unwrap()).is_infinite());
    }
}
