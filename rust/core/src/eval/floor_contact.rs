//! Whether the sliders leave a shape standing, as an artist sees it from the side: at a slider's
//! end, or in a random variant (every slider drawn uniformly in its range, as Randomize draws
//! them), the floor contacts (`floor::floor_rows`) stay within `KEEP` of the height of the floor
//! plane and no vertex sinks below the plane by more. Measured on the mesh's own vertices.

use crate::data::Shape;
use crate::nets::{HandlesResult, Model};
use ndarray::Array2;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

/// Share of the height a floor contact may leave the floor plane, and a vertex sink below it.
pub const KEEP: f64 = 0.01;
/// A range end below this moves nothing (no slider).
const EMPTY_RANGE: f64 = 1e-9;

/// One shape's measures.
#[derive(Debug, Clone, Serialize)]
pub struct ShapeFloor {
    /// Slider ends (two per slider) that keep the floor, of `ends`.
    pub ends_kept: usize,
    pub ends: usize,
    /// Random variants that keep the floor, of `variants`.
    pub variants_kept: usize,
    pub variants: usize,
    /// The largest vertical move of a floor contact at a slider end, in % of the height.
    pub drift_max: f64,
}

/// A group's summary: shares in %.
#[derive(Debug, Clone, Serialize)]
pub struct FloorContact {
    pub shapes: usize,
    pub ends_kept: f64,
    pub variants_kept: f64,
    /// Median and largest over the shapes of `ShapeFloor::drift_max`.
    pub drift_median: f64,
    pub drift_max: f64,
}

/// How far a vertical field `dz` (per vertex) takes the floor contacts off the floor plane and
/// sinks the shape below it, in shares of the height: (drift, sink).
fn floor_moves(z: &[f64], rows: &[usize], dz: &[f64], floor: f64, height: f64) -> (f64, f64) {
    let drift = rows.iter().map(|&i| dz[i].abs()).fold(0.0, f64::max);
    let lowest = z.iter().zip(dz).map(|(z, d)| z + d).fold(f64::INFINITY, f64::min);
    (drift / height, ((floor - lowest) / height).max(0.0))
}

/// The measures of `model`'s sliders (handles `h`) on `shape`, with `variants` random variants
/// from `rng`.
pub fn measure(model: &Model, shape: &Shape, h: &HandlesResult, variants: usize, rng: &mut ChaCha8Rng) -> ShapeFloor {
    let (m, c, _) = h.handles.dim();
    let sliders = model.metadata.sliders();
    let z: Vec<f64> = shape.vertices.iter().map(|v| v[2]).collect();
    let (floor, top) = z.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)));
    let height = (top - floor).max(1e-300);
    let rows = crate::floor::floor_rows(&shape.vertices);
    // the vertical field of each slider over the vertices: W M_j,z
    let used: Vec<usize> =
        (0..m).filter(|&j| sliders[j] && h.ranges[[j, 0]].abs().max(h.ranges[[j, 1]].abs()) >= EMPTY_RANGE).collect();
    let mz = Array2::from_shape_fn((c, used.len()), |(k, i)| h.handles[[used[i], k, 2]]);
    let fields = shape.weights.dot(&mz); // (n, sliders)
    let kept = |(drift, sink): (f64, f64)| drift <= KEEP && sink <= KEEP;
    let (mut ends_kept, mut drift_max) = (0, 0.0f64);
    for (i, &j) in used.iter().enumerate() {
        for end in [h.ranges[[j, 0]], h.ranges[[j, 1]]] {
            let dz: Vec<f64> = fields.column(i).iter().map(|d| end * d).collect();
            let moves = floor_moves(&z, &rows, &dz, floor, height);
            drift_max = drift_max.max(moves.0);
            ends_kept += usize::from(kept(moves));
        }
    }
    let mut variants_kept = 0;
    for _ in 0..variants {
        let a: Vec<f64> = used
            .iter()
            .map(|&j| {
                let (lo, hi) = (h.ranges[[j, 0]].min(h.ranges[[j, 1]]), h.ranges[[j, 0]].max(h.ranges[[j, 1]]));
                lo + (hi - lo) * rng.random::<f64>()
            })
            .collect();
        let dz: Vec<f64> = fields.rows().into_iter().map(|r| r.iter().zip(&a).map(|(d, a)| d * a).sum()).collect();
        variants_kept += usize::from(kept(floor_moves(&z, &rows, &dz, floor, height)));
    }
    ShapeFloor { ends_kept, ends: 2 * used.len(), variants_kept, variants, drift_max: 100.0 * drift_max }
}

/// The group's shares.
pub fn summarize(measured: &[ShapeFloor]) -> FloorContact {
    let share = |kept: usize, of: usize| 100.0 * kept as f64 / of.max(1) as f64;
    let mut drifts: Vec<f64> = measured.iter().map(|s| s.drift_max).collect();
    drifts.sort_by(f64::total_cmp);
    FloorContact {
        shapes: measured.len(),
        ends_kept: share(measured.iter().map(|s| s.ends_kept).sum(), measured.iter().map(|s| s.ends).sum()),
        variants_kept: share(measured.iter().map(|s| s.variants_kept).sum(), measured.iter().map(|s| s.variants).sum()),
        drift_median: drifts.get(drifts.len() / 2).copied().unwrap_or(f64::NAN),
        drift_max: drifts.last().copied().unwrap_or(f64::NAN),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Vec3;

    #[test]
    fn a_lifted_foot_and_a_sinking_vertex_are_both_counted() {
        let v: Vec<Vec3> = vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, 0.0, 1.0]];
        let z: Vec<f64> = v.iter().map(|p| p[2]).collect();
        let rows = crate::floor::floor_rows(&v);
        assert_eq!(rows, [0, 1]);
        let floor = 0.0;
        // the top moves: nothing on the floor changes
        assert_eq!(floor_moves(&z, &rows, &[0.0, 0.0, 0.3], floor, 1.0), (0.0, 0.0));
        // a foot lifts by 5 % of the height
        assert_eq!(floor_moves(&z, &rows, &[0.05, 0.0, 0.0], floor, 1.0), (0.05, 0.0));
        // the top sinks through the floor
        let (_, sink) = floor_moves(&z, &rows, &[0.0, 0.0, -1.2], floor, 1.0);
        assert!((sink - 0.2).abs() < 1e-12);
    }
}
