//! Pull: slider values that bring chosen vertices of a rigged mesh to target positions, inside
//! the sliders' hard limits, for an artist dragging a point of the mesh.
//!
//! A rig deforms linearly, p_v(x) = V_v + sum_j x_j D_j(v), so with x0 the current values the
//! objective is a convex quadratic plus a convex penalty, and its bounded minimum is the same
//! solve as fit's (`box_quadratic.rs`):
//!
//!   sum_i sum_d w_id (p_id(x) - t_id)^2 / L^2                      the targets
//!   + STIFFNESS sum_j ((x_j - x0_j) / s_j)^2                        stay near the current values
//!   + SOFT_WEIGHT sum_j (dist(x_j, [lo_j, hi_j]) / s_j)^2          stay in the plausible ranges
//!
//! (a range widened to include x0_j when the slider is past it already). It is solved first with
//! the plausible ranges as the limits; only when that leaves a target more than REACHED of the
//! diagonal away is it solved again inside the hard limits, with the penalty: values leave
//! their plausible ranges only when the targets cannot be reached otherwise.
//!
//! with L the shape's diagonal and s_j the width of slider j's plausible range, so the weights
//! mean the same for any mesh size and slider scale. Without the stiffness one dragged vertex
//! (3 equations, 11 unknowns) could fling the rest of the shape anywhere that keeps that vertex
//! in place. The floor contacts (`DragStart`) are z-targets at their current height, weighing
//! FLOOR_WEIGHT targets together.
//!
//! Only the rows of the constrained vertices are read per solve: its cost does not grow with
//! the mesh. `DragStart` reads the whole mesh once, when a drag begins.

use super::box_quadratic::{minimize, SoftRanges};
use super::global::hard_limits;
use crate::geometry::Vec3;
use crate::{Error, Result};
use ndarray::{ArrayView2, ArrayView3};

/// Weight of the pull towards the current values, against a target missed by the whole
/// diagonal: small enough that a reachable target is met to a small fraction of its distance
/// (a slider moving a vertex by a tenth of the diagonal over its range misses by 1 %).
pub const STIFFNESS: f64 = 1e-4;
/// Weight of leaving a plausible range, per range width squared: going a tenth of its width
/// past the range costs as much as missing a target by 1 % of the diagonal.
pub const SOFT_WEIGHT: f64 = 1e-2;
/// A target is reached within this share of the diagonal: the sliders go past their plausible
/// ranges only when staying inside leaves a target farther away.
pub const REACHED: f64 = 0.01;
/// Weight of the floor contacts' heights together, against a target's weight of 1.
pub const FLOOR_WEIGHT: f64 = 100.0;

/// Floor contacts (vertex, height) as z-targets that weigh FLOOR_WEIGHT together, so the floor
/// holds as firmly on a dense mesh as on a coarse one (and a size slider that moves the contacts
/// near the top of the floor band by a hair is not held back by a thousand of them).
pub fn floor_targets(contacts: &[(usize, f64)]) -> Vec<Target> {
    let weight = FLOOR_WEIGHT / contacts.len().max(1) as f64;
    contacts.iter().map(|&(vertex, z)| Target { vertex, position: [0.0, 0.0, z], weight: [0.0, 0.0, weight] }).collect()
}

/// A linear rig: the undeformed positions, each slider's offsets and its plausible range.
pub struct Rig<'a> {
    /// V (n x 3).
    pub basis: ArrayView2<'a, f64>,
    /// D (k x n x 3): the offsets of slider j per unit value.
    pub offsets: ArrayView3<'a, f64>,
    /// (k x 2): each slider's plausible (soft) range; the hard limits follow (`hard_limits`).
    pub ranges: ArrayView2<'a, f64>,
}

/// Vertex `vertex` pulled towards `position`, each axis by its weight (0: that axis is free).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    pub vertex: usize,
    pub position: Vec3,
    pub weight: Vec3,
}

/// What a drag needs of the whole mesh, found once when it starts.
#[derive(Debug, Clone)]
pub struct DragStart {
    /// The floor contacts that the sliders can lift, held at their current height.
    pub floor: Vec<Target>,
    /// The diagonal of the shape's bounding box (the length the objective is measured in).
    pub diagonal: f64,
}

#[derive(Debug, Clone)]
pub struct Pulled {
    pub values: Vec<f64>,
    /// Per slider: whether its value lies past its plausible range.
    pub past_soft: Vec<bool>,
    /// Per target given (floor contacts not included): its vertex's distance to its position.
    pub distances: Vec<f64>,
}

impl<'a> Rig<'a> {
    pub fn new(basis: ArrayView2<'a, f64>, offsets: ArrayView3<'a, f64>, ranges: ArrayView2<'a, f64>) -> Result<Self> {
        let (k, n, three) = offsets.dim();
        if basis.dim() != (n, 3) || three != 3 || ranges.dim() != (k, 2) {
            return Err(Error::InvalidArgument(format!(
                "pull: basis {:?}, offsets {:?} and ranges {:?} do not fit (n x 3, k x n x 3, k x 2)",
                basis.dim(),
                offsets.dim(),
                ranges.dim()
            )));
        }
        if !ranges.iter().all(|x| x.is_finite()) {
            return Err(Error::InvalidArgument("pull: the ranges hold NaN or infinite values".into()));
        }
        Ok(Rig { basis, offsets, ranges })
    }

    pub fn sliders(&self) -> usize {
        self.ranges.nrows()
    }

    /// p_v(values).
    pub fn position(&self, values: &[f64], vertex: usize) -> Vec3 {
        std::array::from_fn(|d| {
            self.basis[[vertex, d]]
                + values.iter().enumerate().map(|(j, x)| x * self.offsets[[j, vertex, d]]).sum::<f64>()
        })
    }

    /// The floor contacts and the size of the shape at `values` (reads every vertex once). A
    /// contact that no slider moves up or down needs no target, so it gets none.
    pub fn drag_start(&self, values: &[f64]) -> Result<DragStart> {
        self.check_values(values)?;
        let n = self.basis.nrows();
        let positions: Vec<Vec3> = (0..n).map(|v| self.position(values, v)).collect();
        if !positions.iter().flatten().all(|x| x.is_finite()) {
            return Err(Error::InvalidArgument("pull: the basis or offsets hold NaN or infinite values".into()));
        }
        let Some((lo, hi)) = crate::geometry::bounding_box(&positions) else {
            return Err(Error::InvalidArgument("pull: the rig has no vertices".into()));
        };
        let diagonal = (0..3).map(|d| (hi[d] - lo[d]).powi(2)).sum::<f64>().sqrt();
        // a single point has no size: measure in its own units
        let diagonal = if diagonal > 0.0 { diagonal } else { 1.0 };
        let lifted = |v: usize| (0..self.sliders()).any(|j| self.offsets[[j, v, 2]] != 0.0);
        let contacts: Vec<(usize, f64)> = crate::floor::floor_rows(&positions)
            .into_iter()
            .filter(|&v| lifted(v))
            .map(|v| (v, positions[v][2]))
            .collect();
        Ok(DragStart { floor: floor_targets(&contacts), diagonal })
    }

    /// The values within the hard limits that bring the targets' vertices closest to their
    /// positions, from `values` (the current ones), with the floor contacts of `start` kept.
    pub fn pull(&self, values: &[f64], targets: &[Target], start: &DragStart) -> Result<Pulled> {
        self.check_values(values)?;
        if !(start.diagonal.is_finite() && start.diagonal > 0.0) {
            return Err(Error::InvalidArgument(format!("pull: a drag start of diagonal {}", start.diagonal)));
        }
        let n = self.basis.nrows();
        if targets.is_empty() {
            return Err(Error::InvalidArgument("pull: give at least one vertex and its target".into()));
        }
        for t in targets.iter().chain(&start.floor) {
            if t.vertex >= n {
                return Err(Error::InvalidArgument(format!("pull: vertex {} of a rig of {n} vertices", t.vertex)));
            }
            if !t.position.iter().all(|x| x.is_finite()) || !t.weight.iter().all(|w| w.is_finite() && *w >= 0.0) {
                return Err(Error::InvalidArgument(format!(
                    "pull: the target of vertex {} needs a finite position and weights >= 0",
                    t.vertex
                )));
            }
        }
        let k = self.sliders();
        let scale = 1.0 / start.diagonal.powi(2);
        let (mut g, mut h) = (vec![0.0; k * k], vec![0.0; k]);
        for t in targets.iter().chain(&start.floor) {
            let v = t.vertex;
            for d in 0..3 {
                let w = t.weight[d] * scale;
                if w == 0.0 {
                    continue;
                }
                let row: Vec<f64> = (0..k).map(|j| self.offsets[[j, v, d]]).collect();
                let miss = self.basis[[v, d]] - t.position[d];
                if !miss.is_finite() || !row.iter().all(|x| x.is_finite()) {
                    return Err(Error::InvalidArgument(format!("pull: vertex {v} has NaN or infinite offsets")));
                }
                for (r, &fr) in row.iter().enumerate() {
                    h[r] += w * fr * miss;
                    for (c, &fc) in row.iter().enumerate() {
                        g[r * k + c] += w * fr * fc;
                    }
                }
            }
        }
        let soft: Vec<(f64, f64)> = self.ranges.rows().into_iter().map(|r| (r[0], r[1])).collect();
        let limits: Vec<(f64, f64)> = soft.iter().map(|&(lo, hi)| hard_limits(lo, hi)).collect();
        // a slider without a plausible range has hard limits [0, 0]: it stays where it is
        let widths: Vec<f64> = soft.iter().map(|&(lo, hi)| hi - lo).collect();
        let free: Vec<bool> = widths.iter().map(|&w| w > 0.0).collect();
        let inverse_width2: Vec<f64> = widths.iter().map(|&w| if w > 0.0 { 1.0 / (w * w) } else { 0.0 }).collect();
        for j in 0..k {
            g[j * k + j] += STIFFNESS * inverse_width2[j];
            h[j] -= STIFFNESS * inverse_width2[j] * values[j];
        }
        let soft_weights: Vec<f64> = inverse_width2.iter().map(|s| SOFT_WEIGHT * s).collect();
        // a slider the artist already took past its range is not pushed back by pulling elsewhere
        let allowed: Vec<(f64, f64)> = soft.iter().zip(values).map(|(&(lo, hi), &x)| (lo.min(x), hi.max(x))).collect();
        let penalty = SoftRanges { ranges: &allowed, weights: &soft_weights };
        let distances = |x: &[f64]| -> Vec<f64> {
            targets
                .iter()
                .map(|t| {
                    let p = self.position(x, t.vertex);
                    (0..3).map(|d| (p[d] - t.position[d]).powi(2)).sum::<f64>().sqrt()
                })
                .collect()
        };
        // Inside the plausible ranges first; past them only when that leaves a target unreached.
        let inside: Vec<f64> = values.iter().zip(&allowed).map(|(&x, &(lo, hi))| x.clamp(lo, hi)).collect();
        let mut x = minimize(&g, &h, &inside, &allowed, &free, None);
        let mut missed = distances(&x);
        if missed.iter().any(|&m| m > REACHED * start.diagonal) {
            let start_values: Vec<f64> = values.iter().zip(&limits).map(|(&x, &(lo, hi))| x.clamp(lo, hi)).collect();
            x = minimize(&g, &h, &start_values, &limits, &free, Some(&penalty));
            missed = distances(&x);
        }
        // past the range by more than rounding (the descent stops within 1e-10 of a width)
        let past_soft =
            x.iter().zip(&soft).zip(&widths).map(|((&x, &(lo, hi)), &w)| x < lo - 1e-9 * w || x > hi + 1e-9 * w);
        Ok(Pulled { past_soft: past_soft.collect(), values: x, distances: missed })
    }

    fn check_values(&self, values: &[f64]) -> Result<()> {
        if values.len() != self.sliders() || !values.iter().all(|x| x.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "pull: {} current values given for {} sliders (all must be finite)",
                values.len(),
                self.sliders()
            )));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array2, Array3};

    /// A 5 x 5 x 5 grid on [0, 1]^3 with three sliders: stretch in X about 0.5, a bend that
    /// raises the top in Y by x^2, a lift of everything.
    fn rig() -> (Array2<f64>, Array3<f64>, Array2<f64>) {
        let n = 125;
        let basis = Array2::from_shape_fn((n, 3), |(v, d)| ((v / [1, 5, 25][d]) % 5) as f64 / 4.0);
        let mut offsets = Array3::zeros((3, n, 3));
        for v in 0..n {
            let (x, z) = (basis[[v, 0]], basis[[v, 2]]);
            offsets[[0, v, 0]] = x - 0.5;
            offsets[[1, v, 1]] = x * x * z;
            offsets[[2, v, 2]] = 1.0;
        }
        let ranges = ndarray::array![[-0.2, 0.2], [-0.5, 0.5], [-0.1, 0.1]];
        (basis, offsets, ranges)
    }

    fn target(rig: &Rig<'_>, values: &[f64], vertex: usize) -> Target {
        Target { vertex, position: rig.position(values, vertex), weight: [1.0; 3] }
    }

    #[test]
    fn reaches_reachable_targets_and_keeps_the_floor() {
        let (b, o, r) = rig();
        let rig = Rig::new(b.view(), o.view(), r.view()).unwrap();
        let now = [0.05, -0.1, 0.0];
        let start = rig.drag_start(&now).unwrap();
        // the lift moves the floor: every bottom vertex is a contact
        assert_eq!(start.floor.len(), 25);
        assert!((start.diagonal - (1.05f64 * 1.05 + 1.1 * 1.1 + 1.0).sqrt()).abs() < 1e-12, "{}", start.diagonal);
        // the corner (1, 1, 1) and the edge point (0, 1, 0) where other values put them
        let truth = [0.15, 0.3, 0.0];
        let pulled = rig.pull(&now, &[target(&rig, &truth, 124), target(&rig, &truth, 20)], &start).unwrap();
        assert!(pulled.distances.iter().all(|&d| d < 0.01 * start.diagonal), "{pulled:?}");
        assert!(pulled.values.iter().zip(&truth).all(|(a, b)| (a - b).abs() < 0.01), "{:?}", pulled.values);
        assert_eq!(pulled.past_soft, vec![false; 3]);
        assert!(pulled.values[2].abs() < 1e-9, "the floor stays: {:?}", pulled.values);
    }

    #[test]
    fn an_unreachable_target_goes_past_the_soft_range_but_never_the_hard_limits() {
        let (b, o, r) = rig();
        let rig = Rig::new(b.view(), o.view(), r.view()).unwrap();
        let now = [0.0; 3];
        let start = rig.drag_start(&now).unwrap();
        // the corner (1, 1, 1) asked 5 units to the right: the stretch's hard limit is 0.6
        let far = Target { vertex: 124, position: [6.0, 1.0, 1.0], weight: [1.0; 3] };
        let pulled = rig.pull(&now, &[far], &start).unwrap();
        assert_eq!(pulled.values[0], hard_limits(-0.2, 0.2).1); // 0.6 up to rounding
        assert_eq!(pulled.past_soft, vec![true, false, false]);
    }

    #[test]
    fn stiffness_keeps_sliders_that_do_not_help_where_they_are_and_repeats_exactly() {
        let (b, o, r) = rig();
        let rig = Rig::new(b.view(), o.view(), r.view()).unwrap();
        let now = [0.1, 0.2, 0.05];
        let start = rig.drag_start(&now).unwrap();
        // pulling the corner in X only: the bend (Y) and the lift (held by the floor) stay
        let mut t = target(&rig, &now, 124);
        t.position[0] += 0.05;
        t.weight = [1.0, 0.0, 0.0];
        let pulled = rig.pull(&now, &[t], &start).unwrap();
        assert!((pulled.values[1] - 0.2).abs() < 1e-9 && (pulled.values[2] - 0.05).abs() < 1e-6, "{:?}", pulled);
        assert!(pulled.values[0] > 0.1);
        assert_eq!(rig.pull(&now, &[t], &start).unwrap().values, pulled.values);
    }

    #[test]
    fn a_slider_already_past_its_range_is_not_pushed_back() {
        let (b, o, r) = rig();
        let rig = Rig::new(b.view(), o.view(), r.view()).unwrap();
        let now = [0.0, 0.9, 0.0]; // the bend past its soft range [-0.5, 0.5]
        let start = rig.drag_start(&now).unwrap();
        let mut t = target(&rig, &now, 124);
        t.position[0] += 0.05;
        t.weight = [1.0, 0.0, 0.0];
        let pulled = rig.pull(&now, &[t], &start).unwrap();
        assert!((pulled.values[1] - 0.9).abs() < 1e-9, "{pulled:?}");
        assert_eq!(pulled.past_soft, vec![false, true, false]);
    }

    #[test]
    fn bad_input_is_an_error() {
        let (b, o, r) = rig();
        let rig = Rig::new(b.view(), o.view(), r.view()).unwrap();
        let start = rig.drag_start(&[0.0; 3]).unwrap();
        let ok = target(&rig, &[0.0; 3], 3);
        assert!(rig.pull(&[0.0; 2], &[ok], &start).is_err());
        assert!(rig.pull(&[0.0; 3], &[], &start).is_err());
        assert!(rig.pull(&[0.0; 3], &[Target { vertex: 125, ..ok }], &start).is_err());
        assert!(rig.pull(&[0.0; 3], &[Target { position: [f64::NAN, 0.0, 0.0], ..ok }], &start).is_err());
        assert!(rig.pull(&[0.0; 3], &[Target { weight: [-1.0, 0.0, 0.0], ..ok }], &start).is_err());
        assert!(rig.drag_start(&[f64::INFINITY, 0.0, 0.0]).is_err());
        assert!(Rig::new(b.view(), o.view(), r.slice(ndarray::s![..2, ..])).is_err());
    }
}
