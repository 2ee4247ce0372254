//! How well detection works: an upright shape written into each of the 24 frames, detected
//! back, and the pick compared with the truth, both exactly and up to the shape's own
//! symmetries (a pick counts when it turns the shape into the same shape as the true frame
//! does, to within the sampling's spacing); and the category threshold chosen from distances of
//! shapes that are and are not of the model's category.

use super::detect::{detect, samples, Detection};
use super::frame::{Frame, FrameRequest};
use super::prior::{Calibration, ShapePrior};
use crate::geometry::Vec3;
use crate::Result;
use kiddo::{ImmutableKdTree, SquaredEuclidean};

/// A pick "gives the same shape" when its mean distance to the true shape is at most this many
/// times the samples' own spacing (the datasets' bar for mirror symmetry, 1.5).
pub const SAME_SHAPE: f64 = 1.5;

#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub truth: Frame,
    pub detection: Detection,
    pub exact: bool,
    /// Exact, or the same shape up to the shape's symmetry.
    pub equivalent: bool,
}

/// Mean distance from each of `a` to the nearest of `b`, over `b`'s own nearest-neighbour spacing.
pub fn mismatch(a: &[Vec3], b: &[Vec3]) -> f64 {
    let Ok(tree) = ImmutableKdTree::<f64, 3>::new_from_slice(b) else { return f64::INFINITY };
    if a.is_empty() || b.len() < 2 {
        return f64::INFINITY;
    }
    let across: f64 =
        a.iter().map(|p| tree.query(p).nearest_one::<SquaredEuclidean<f64>>().execute().distance.sqrt()).sum::<f64>()
            / a.len() as f64;
    let two = std::num::NonZeroUsize::MIN.saturating_add(1);
    let spacing: f64 = b
        .iter()
        .map(|p| {
            tree.query(p)
                .nearest_n::<SquaredEuclidean<f64>>(two)
                .execute()
                .iter()
                .map(|n| n.distance)
                .fold(0.0, f64::max)
                .sqrt()
        })
        .sum::<f64>()
        / b.len() as f64;
    across / spacing
}

/// An upright mesh (models' frame) written in each of the 24 frames, each detected back.
pub fn trials(vertices: &[Vec3], faces: &[[usize; 3]], prior: Option<&ShapePrior>) -> Result<Vec<Trial>> {
    let upright = samples(vertices, faces)?;
    Frame::all()
        .into_iter()
        .map(|truth| {
            let file: Vec<Vec3> = vertices.iter().map(|&v| truth.to_file(v)).collect();
            let detection = detect(&file, faces, FrameRequest::AUTO, prior)?;
            let exact = detection.frame == truth;
            // What the pick makes of the upright shape's samples, against the shape itself.
            let picked: Vec<Vec3> = upright.iter().map(|&p| detection.frame.to_model(truth.to_file(p))).collect();
            let equivalent = exact || mismatch(&picked, &upright) <= SAME_SHAPE;
            Ok(Trial { truth, detection, exact, equivalent })
        })
        .collect()
}

impl Trial {
    /// Where the pick puts the upright shape's up and front ("up +z, front -y" when right).
    pub fn outcome(&self) -> String {
        let end = |v| {
            let w = self.detection.frame.to_model(self.truth.to_file(v));
            let k = (0..3).find(|&k| w[k] != 0.0).unwrap_or(0);
            format!("{}{}", if w[k] < 0.0 { "-" } else { "+" }, ["x", "y", "z"][k])
        };
        format!("up {}, front {}", end([0.0, 0.0, 1.0]), end([0.0, -1.0, 0.0]))
    }
}

/// The category score of a mesh in any frame, as `detect` with `auto` gives it.
pub fn category_score(vertices: &[Vec3], faces: &[[usize; 3]], prior: &ShapePrior) -> Result<f64> {
    let detection = detect(vertices, faces, FrameRequest::AUTO, Some(prior))?;
    Ok(detection.category_score.unwrap_or(f64::INFINITY))
}

/// The threshold with the lowest false alarm rate plus miss rate (balanced: the two sets differ
/// in size), midway in the widest gap among the best; and how it does on the same distances.
pub fn calibrate(in_category: &[f64], other: &[f64]) -> (f64, Calibration) {
    let mut all: Vec<f64> = in_category.iter().chain(other).copied().filter(|d| d.is_finite()).collect();
    all.sort_by(f64::total_cmp);
    all.dedup();
    let count = |t: f64| {
        let false_alarms = in_category.iter().filter(|&&d| d > t).count();
        let misses = other.iter().filter(|&&d| d <= t).count();
        (false_alarms, misses)
    };
    let rate = |k: usize, n: usize| k as f64 / n.max(1) as f64;
    let mut best: Option<(f64, f64, f64)> = None; // (error rates, gap, threshold)
    let mut consider = |t: f64, gap: f64| {
        let (fa, miss) = count(t);
        let errors = rate(fa, in_category.len()) + rate(miss, other.len());
        if best.is_none_or(|(e, g, _)| errors < e - 1e-12 || (errors <= e + 1e-12 && gap > g)) {
            best = Some((errors, gap, t));
        }
    };
    for w in all.windows(2) {
        consider((w[0] + w[1]) / 2.0, w[1] - w[0]);
    }
    if let (Some(&lo), Some(&hi)) = (all.first(), all.last()) {
        consider(hi * 1.05, 0.0);
        consider(lo * 0.95, 0.0);
    }
    let threshold = best.map_or(f64::INFINITY, |b| b.2);
    let (false_alarms, misses) = count(threshold);
    let calibration = Calibration { in_category: in_category.len(), false_alarms, other: other.len(), misses };
    (threshold, calibration)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn calibration_splits_separable_distances_midway_in_the_gap() {
        let (t, c) = calibrate(&[0.1, 0.2, 0.3], &[0.5, 0.6]);
        assert!((t - 0.4).abs() < 1e-12, "{t}");
        assert_eq!(c, Calibration { in_category: 3, false_alarms: 0, other: 2, misses: 0 });
        // Overlapping: one error is the best to be had, and a false alarm among 3 costs less
        // than a miss among 2.
        let (_, c) = calibrate(&[0.1, 0.2, 0.55], &[0.5, 0.6]);
        assert_eq!((c.false_alarms, c.misses), (1, 0));
    }

    #[test]
    fn mismatch_is_small_for_the_same_points_and_large_for_moved_ones() {
        let grid: Vec<Vec3> = (0..100).map(|i| [(i % 10) as f64 * 0.1, (i / 10) as f64 * 0.1, 0.0]).collect();
        assert_eq!(mismatch(&grid, &grid), 0.0);
        let moved: Vec<Vec3> = grid.iter().map(|p| [p[0] + 1.0, p[1], p[2]]).collect();
        assert!(mismatch(&moved, &grid) > 5.0);
    }
}
