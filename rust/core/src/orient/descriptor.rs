//! A coarse descriptor of a shape's layout in the models' frame, from its surface samples: where
//! its surface lies in its bounding box, and the box's proportions. Turning a shape (a chair on
//! its back, a table upside down, a chair facing sideways) moves its surface to other cells, so
//! the distance to the descriptors of upright training shapes tells frames apart; a shape of
//! another kind lands far from all of them.
//!
//! Three parts, each of about unit norm so none dominates: a GRID^3 occupancy grid over the
//! bounding box scaled to a cube (square roots of the cell shares: their L2 distance is the
//! Hellinger distance, less swayed by a large flat part than shares are), the three axis
//! profiles at PROFILE bins (same square roots, each scaled by 1/sqrt 3), and the box's
//! half-extents over the largest.

use crate::geometry::Vec3;

pub const GRID: usize = 5;
pub const PROFILE: usize = 16;
/// Descriptor length: grid, three profiles, three proportions.
pub const LENGTH: usize = GRID * GRID * GRID + 3 * PROFILE + 3;
/// Names this layout in model files: a prior computed with another layout is not used.
pub const VERSION: &str = "grid5-profile16-extent3-v1";

/// The descriptor of points given in the models' frame (any position and scale).
pub fn describe(points: &[Vec3]) -> Vec<f32> {
    let mut out = vec![0.0f32; LENGTH];
    let Some((lo, hi)) = crate::geometry::bounding_box(points) else { return out };
    let half: [f64; 3] = std::array::from_fn(|k| (hi[k] - lo[k]) / 2.0);
    let largest = half.iter().copied().fold(0.0, f64::max);
    if !(largest > 0.0) {
        return out;
    }
    // Position in [0, 1) along each axis of the box (a flat axis puts everything mid-way).
    let unit = |p: &Vec3, k: usize| -> f64 {
        if half[k] > largest * 1e-9 {
            ((p[k] - lo[k]) / (2.0 * half[k])).clamp(0.0, 1.0 - 1e-12)
        } else {
            0.5
        }
    };
    let (grid, profiles) = out.split_at_mut(GRID * GRID * GRID);
    let share = 1.0 / points.len() as f32;
    for p in points {
        let cell: [usize; 3] = std::array::from_fn(|k| (unit(p, k) * GRID as f64) as usize);
        grid[(cell[2] * GRID + cell[1]) * GRID + cell[0]] += share;
        for k in 0..3 {
            profiles[k * PROFILE + (unit(p, k) * PROFILE as f64) as usize] += share;
        }
    }
    let profile_scale = 1.0 / 3f32.sqrt();
    for v in grid.iter_mut() {
        *v = v.sqrt();
    }
    for v in profiles[..3 * PROFILE].iter_mut() {
        *v = v.sqrt() * profile_scale;
    }
    for k in 0..3 {
        profiles[3 * PROFILE + k] = (half[k] / largest) as f32;
    }
    out
}

/// Euclidean distance between two descriptors.
pub fn distance(a: &[f32], b: &[f32]) -> f64 {
    a.iter().zip(b).map(|(x, y)| ((x - y) as f64).powi(2)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn column(height: f64) -> Vec<Vec3> {
        (0..400).map(|i| [0.1 * (i % 2) as f64, 0.1 * (i % 3) as f64, height * (i as f64 / 399.0)]).collect()
    }

    #[test]
    fn invariant_to_position_and_scale_and_of_unit_parts() {
        let a = column(1.0);
        let moved: Vec<Vec3> = a.iter().map(|p| [p[0] * 3.0 + 5.0, p[1] * 3.0 - 1.0, p[2] * 3.0 + 2.0]).collect();
        assert!(distance(&describe(&a), &describe(&moved)) < 1e-5);
        let d = describe(&a);
        assert_eq!(d.len(), LENGTH);
        let grid: f32 = d[..GRID * GRID * GRID].iter().map(|v| v * v).sum();
        assert!((grid - 1.0).abs() < 1e-5, "{grid}");
        assert_eq!(d[LENGTH - 1], 1.0, "the tall axis is the largest");
    }

    #[test]
    fn a_turned_shape_describes_differently() {
        // An L: a floor plate and a wall at one end. Upside down it differs.
        let mut l: Vec<Vec3> = (0..200).map(|i| [(i % 10) as f64 / 9.0, (i / 10) as f64 / 19.0, 0.0]).collect();
        l.extend((0..200).map(|i| [(i % 10) as f64 / 9.0, 1.0, (i / 10) as f64 / 19.0]));
        let flipped: Vec<Vec3> = l.iter().map(|p| [p[0], -p[1], -p[2]]).collect();
        assert!(distance(&describe(&l), &describe(&flipped)) > 0.5);
        assert!(describe(&[]).iter().all(|&v| v == 0.0));
    }
}
