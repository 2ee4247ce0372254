//! Global handles: overall width, depth and height. They are affine maps of the
//! control points, and biharmonic coordinates with linear precision (W C0 = V) reproduce affine
//! maps exactly, so W times these offsets stretches the whole mesh without bending it.

use crate::geometry::Vec3;
use ndarray::{Array2, Array3};

/// Names of the global handles, in order; each says what the slider's positive end does. Each
/// keeps the floor contacts on the floor (there is no translation among them: a shape that
/// floats or sinks is not an edit).
pub const GLOBAL_NAMES: [&str; 3] = ["wider", "deeper", "taller"];

/// Plausible (soft) range of a global handle: stretches by 25 % either way.
const STRETCH_RANGE: f64 = 0.25;

/// The global handles of a shape, in the same layout as the learned ones.
pub struct GlobalHandles {
    /// (3, c, 3): control-point offsets per unit coefficient (not unit norm: a coefficient of
    /// 0.1 on "wider" makes the shape 10 % wider).
    pub handles: Array3<f64>,
    /// (3, 2): soft range [L, R] per handle.
    pub ranges: Array2<f64>,
}

/// Width (X) and depth (Y) stretch about the middle of the shape; height (Z) stretches about
/// `floor`, so whatever stands on the floor stays on it.
pub fn global_handles(control_positions: &[Vec3], center: Vec3, floor: f64) -> GlobalHandles {
    let c = control_positions.len();
    let mut handles = Array3::zeros((GLOBAL_NAMES.len(), c, 3));
    for (k, p) in control_positions.iter().enumerate() {
        handles[[0, k, 0]] = p[0] - center[0];
        handles[[1, k, 1]] = p[1] - center[1];
        handles[[2, k, 2]] = p[2] - floor;
    }
    let mut ranges = Array2::zeros((GLOBAL_NAMES.len(), 2));
    for j in 0..GLOBAL_NAMES.len() {
        ranges[[j, 0]] = -STRETCH_RANGE;
        ranges[[j, 1]] = STRETCH_RANGE;
    }
    GlobalHandles { handles, ranges }
}

/// The middle of the bounding box of `points` in X and Y, and their lowest Z: the centre and
/// floor the global handles stretch about.
pub fn center_and_floor(points: &[Vec3]) -> (Vec3, f64) {
    let (lo, hi) = crate::geometry::bounding_box(points).unwrap_or_default();
    (std::array::from_fn(|d| 0.5 * (lo[d] + hi[d])), lo[2])
}

/// How far past its plausible range a slider may go: the range widened by its own width on
/// both sides, always including 0 (the undeformed shape). The fit stays inside these limits;
/// the extension's sliders use the same rule.
pub fn hard_limits(low: f64, high: f64) -> (f64, f64) {
    let width = (high - low).max(0.0);
    ((low - width).min(0.0), (high + width).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_are_affine_maps_of_the_control_points() {
        let cps = [[1.0, 2.0, 3.0], [-1.0, 0.5, 0.0]];
        let g = global_handles(&cps, [0.0, 1.0, 0.0], -1.0);
        assert_eq!(g.handles.dim(), (3, 2, 3));
        // wider: x - cx along X only
        assert_eq!([g.handles[[0, 0, 0]], g.handles[[0, 1, 0]]], [1.0, -1.0]);
        assert_eq!(g.handles[[0, 0, 1]], 0.0);
        // deeper: y - cy; taller: z - floor, so a point on the floor does not move
        assert_eq!([g.handles[[1, 0, 1]], g.handles[[1, 1, 1]]], [1.0, -0.5]);
        assert_eq!([g.handles[[2, 0, 2]], g.handles[[2, 1, 2]]], [4.0, 1.0]);
        let on_floor = global_handles(&[[0.3, 0.2, -1.0]], [0.0; 3], -1.0);
        assert!(on_floor.handles.iter().skip(2).step_by(3).all(|&dz| dz == 0.0));
        assert!(g.ranges.rows().into_iter().all(|r| r[0] < 0.0 && r[1] > 0.0 && r[0] == -r[1]));
    }

    #[test]
    fn center_and_floor_of_a_box() {
        let (c, floor) = center_and_floor(&[[0.0, -2.0, 1.0], [2.0, 4.0, 5.0], [1.0, 0.0, 3.0]]);
        assert_eq!(c[..2], [1.0, 1.0]);
        assert_eq!(floor, 1.0);
    }

    #[test]
    fn hard_limits_widen_by_the_width() {
        assert_eq!(hard_limits(-0.2, 0.1), (-0.5, 0.4));
        assert_eq!(hard_limits(0.0, 0.0), (0.0, 0.0));
        // 0 is always reachable; an inverted range is treated as empty, never as negative width
        assert_eq!(hard_limits(0.1, 0.2), (0.0, 0.30000000000000004));
        assert_eq!(hard_limits(0.3, 0.1), (0.0, 0.1));
    }
}
