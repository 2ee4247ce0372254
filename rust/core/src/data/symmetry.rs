//! How far a shape is from its mirror image in X, from its surface samples: the mean distance
//! of each mirrored sample to the nearest sample, over the mean distance of each sample to its
//! nearest other sample. The second is the sampling's own spacing, so a symmetric shape scores
//! about 1 whatever p; a shape that breaks the symmetry or is turned scores more. The networks'
//! frame assumes X symmetry (the symmetry loss): this finds the shapes that do not have it.

use kiddo::{ImmutableKdTree, SquaredEuclidean};

pub fn asymmetry(points: &[[f64; 3]]) -> f64 {
    if points.len() < 2 {
        return f64::NAN;
    }
    let tree: ImmutableKdTree<f64, 3> = match ImmutableKdTree::new_from_slice(points) {
        Ok(t) => t,
        Err(_) => return f64::NAN,
    };
    let mirrored: f64 = points
        .iter()
        .map(|p| tree.query(&[-p[0], p[1], p[2]]).nearest_one::<SquaredEuclidean<f64>>().execute().distance.sqrt())
        .sum();
    // The nearest point of a sample is itself: the other of the two nearest is its neighbour.
    let two = std::num::NonZeroUsize::MIN.saturating_add(1);
    let spacing: f64 = points
        .iter()
        .map(|p| {
            let nearest = tree.query(p).nearest_n::<SquaredEuclidean<f64>>(two).execute();
            nearest.iter().map(|n| n.distance).fold(0.0, f64::max).sqrt()
        })
        .sum();
    mirrored / spacing
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_for_mirror_images_and_growing_with_a_shift() {
        // A grid in the plane x = 0 is its own mirror image: spacing 0.1 both ways.
        let grid: Vec<[f64; 3]> = (0..100).map(|i| [0.0, (i % 10) as f64 * 0.1, (i / 10) as f64 * 0.1]).collect();
        assert_eq!(asymmetry(&grid), 0.0, "mirror images are the points themselves");
        // Symmetric pairs 0.1 apart along Y on each side: mirrored points land on samples.
        let pairs: Vec<[f64; 3]> =
            (0..20).flat_map(|i| [[0.5, i as f64 * 0.1, 0.0], [-0.5, i as f64 * 0.1, 0.0]]).collect();
        assert!(asymmetry(&pairs) < 1e-12);
        // Moved by 0.25 in X: each mirror image is 0.5 from the nearest sample, five times the
        // spacing.
        let shifted: Vec<[f64; 3]> = pairs.iter().map(|p| [p[0] + 0.25, p[1], p[2]]).collect();
        assert!((asymmetry(&shifted) - 5.0).abs() < 1e-9, "{}", asymmetry(&shifted));
    }
}
