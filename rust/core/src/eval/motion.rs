//! What each meta-handle does, in numbers, over several shapes: where the part it moves is, along
//! which axis and how (a shift or a stretch), and how much of the shape moves. Read beside the
//! contact sheets, it lets a person name handles that hold across the shapes of a category. The
//! frame is the datasets' unit frame: x across, y from front (-) to back (+), z up.

use crate::data::Shape;
use crate::geometry::{norm, Vec3};
use crate::nets::infer::{control_offsets, deform};
use crate::nets::Model;
use crate::Result;
use ndarray::Array1;
use serde::Serialize;

/// One handle's motion at the R end of its range, averaged over shapes.
#[derive(Debug, Clone, Serialize)]
pub struct HandleMotion {
    pub handle: usize,
    /// Displacement-weighted centroid of the shape's vertices: where the moved part is.
    pub centroid: Vec3,
    /// RMS distance of each shape's centroid from `centroid`: small when the handle moves the
    /// same part on every shape.
    pub centroid_spread: f64,
    /// Share of the displacement along x, y and z (sums to 1).
    pub axis_share: Vec3,
    /// Along the main axis, sum(d) / sum(|d|): +1 or -1 when the part shifts one way, near 0
    /// for a stretch.
    pub shift: f64,
    /// Along the main axis, the correlation of d with the position: positive when the part
    /// grows (its two ends move apart), negative when it shrinks.
    pub stretch: f64,
    /// Share of vertices moved by more than a quarter of the largest move.
    pub moved_fraction: f64,
    /// The largest vertex move (unit frame).
    pub max_move: f64,
}

impl HandleMotion {
    /// How it moves, the part a name's direction must match: "shifts +z", "stretches along x",
    /// "shrinks along y", "bends along z" or "moves nothing".
    pub fn direction(&self) -> String {
        if self.max_move < 1e-4 {
            return "moves nothing".into();
        }
        let axis = main_axis(self.axis_share);
        let name = ["x", "y", "z"][axis];
        if self.shift.abs() >= 0.5 {
            format!("shifts {}{name}", if self.shift > 0.0 { "+" } else { "-" })
        } else if self.stretch.abs() >= 0.3 {
            format!("{} along {name}", if self.stretch > 0.0 { "stretches" } else { "shrinks" })
        } else {
            format!("bends along {name}")
        }
    }

    /// A few words for the table ("top back, shifts +z").
    pub fn reads_as(&self) -> String {
        if self.max_move < 1e-4 {
            return "moves nothing".into();
        }
        let [x, y, z] = self.centroid;
        let mut place: Vec<&str> = Vec::new();
        place.push(if z > 0.25 {
            "top"
        } else if z < -0.25 {
            "bottom"
        } else {
            "middle"
        });
        if y < -0.2 {
            place.push("front");
        } else if y > 0.2 {
            place.push("back");
        }
        if x > 0.2 {
            place.push("x+ side");
        } else if x < -0.2 {
            place.push("x- side");
        }
        let how = self.direction();
        format!("{}, {how}", place.join(" "))
    }
}

/// How consistently one handle moves across shapes: the direction most shapes show at its R end
/// and on how many of them it shows. A name states that direction, so it is right on `agree`
/// of `of` shapes.
#[derive(Debug, Clone, Serialize)]
pub struct DirectionAgreement {
    pub handle: usize,
    pub direction: String,
    pub agree: usize,
    pub of: usize,
}

/// Per handle, the majority direction over `shapes` and how many shapes agree with it.
pub fn direction_agreement(model: &Model, shapes: &[&Shape]) -> Result<Vec<DirectionAgreement>> {
    let per_shape = per_shape_motions(model, shapes)?;
    Ok(per_shape
        .iter()
        .enumerate()
        .map(|(j, motions)| {
            let mut counts: std::collections::BTreeMap<String, usize> = std::collections::BTreeMap::new();
            for m in motions {
                *counts.entry(m.direction()).or_insert(0) += 1;
            }
            let (direction, agree) =
                counts.into_iter().max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0))).unwrap_or(("".into(), 0));
            DirectionAgreement { handle: j, direction, agree, of: motions.len() }
        })
        .collect())
}

/// The motions of every handle of `model`, each at its R end, averaged over `shapes`.
pub fn handle_motions(model: &Model, shapes: &[&Shape]) -> Result<Vec<HandleMotion>> {
    let per_shape = per_shape_motions(model, shapes)?;
    Ok(per_shape.into_iter().enumerate().map(|(j, motions)| average(j, &motions)).collect())
}

/// motions[j][s]: handle j at its R end on shape s.
fn per_shape_motions(model: &Model, shapes: &[&Shape]) -> Result<Vec<Vec<HandleMotion>>> {
    let m = model.metadata.handles;
    let mut per_shape: Vec<Vec<HandleMotion>> = vec![Vec::with_capacity(shapes.len()); m];
    for shape in shapes {
        let input = super::input(shape);
        let h = model.predict_handles(input)?;
        for (j, motions) in per_shape.iter_mut().enumerate() {
            let mut coefficients = Array1::zeros(m);
            coefficients[j] = h.ranges[[j, 1]];
            let moved = deform(&shape.vertices, shape.weights.view(), &control_offsets(&h.handles, &coefficients)?)?;
            let displacement: Vec<Vec3> =
                moved.iter().zip(&shape.vertices).map(|(a, b)| std::array::from_fn(|d| a[d] - b[d])).collect();
            motions.push(motion(j, &shape.vertices, &displacement));
        }
    }
    Ok(per_shape)
}

fn main_axis(share: Vec3) -> usize {
    (0..3).max_by(|&a, &b| share[a].total_cmp(&share[b])).unwrap_or(2)
}

/// The motion of one displacement field on one shape.
pub fn motion(handle: usize, vertices: &[Vec3], displacement: &[Vec3]) -> HandleMotion {
    let moves: Vec<f64> = displacement.iter().map(|d| norm(*d)).collect();
    let total: f64 = moves.iter().sum();
    let max_move = moves.iter().cloned().fold(0.0, f64::max);
    if total <= 0.0 || vertices.is_empty() {
        return HandleMotion {
            handle,
            centroid: [0.0; 3],
            centroid_spread: 0.0,
            axis_share: [0.0; 3],
            shift: 0.0,
            stretch: 0.0,
            moved_fraction: 0.0,
            max_move,
        };
    }
    let centroid: Vec3 =
        std::array::from_fn(|a| vertices.iter().zip(&moves).map(|(v, w)| v[a] * w).sum::<f64>() / total);
    let abs_along: Vec3 = std::array::from_fn(|a| displacement.iter().map(|d| d[a].abs()).sum());
    let abs_total: f64 = abs_along.iter().sum();
    let axis_share: Vec3 = std::array::from_fn(|a| abs_along[a] / abs_total);
    let a = main_axis(axis_share);
    let shift = displacement.iter().map(|d| d[a]).sum::<f64>() / abs_along[a];
    // positions and moves along the main axis, of the moved vertices only
    let moved: Vec<(f64, f64)> = vertices
        .iter()
        .zip(displacement)
        .zip(&moves)
        .filter(|(_, &w)| w > 0.25 * max_move)
        .map(|((v, d), _)| (v[a], d[a]))
        .collect();
    let positions: Vec<f64> = moved.iter().map(|p| p.0).collect();
    let along: Vec<f64> = moved.iter().map(|p| p.1).collect();
    let stretch = super::disentanglement::pearson(&positions, &along).unwrap_or(0.0);
    let moved_fraction = moved.len() as f64 / vertices.len() as f64;
    HandleMotion { handle, centroid, centroid_spread: 0.0, axis_share, shift, stretch, moved_fraction, max_move }
}

fn average(handle: usize, motions: &[HandleMotion]) -> HandleMotion {
    let n = motions.len().max(1) as f64;
    let mean = |f: &dyn Fn(&HandleMotion) -> f64| motions.iter().map(f).sum::<f64>() / n;
    let centroid: Vec3 = std::array::from_fn(|a| mean(&|m| m.centroid[a]));
    let spread = mean(&|m| (0..3).map(|a| (m.centroid[a] - centroid[a]).powi(2)).sum::<f64>()).sqrt();
    HandleMotion {
        handle,
        centroid,
        centroid_spread: spread,
        axis_share: std::array::from_fn(|a| mean(&|m| m.axis_share[a])),
        shift: mean(&|m| m.shift),
        stretch: mean(&|m| m.stretch),
        moved_fraction: mean(&|m| m.moved_fraction),
        max_move: mean(&|m| m.max_move),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 5 x 5 x 5 grid over [-1, 1]^3.
    fn grid() -> Vec<Vec3> {
        let c = |i: usize| i as f64 / 2.0 - 1.0;
        (0..125).map(|i| [c(i % 5), c(i / 5 % 5), c(i / 25)]).collect()
    }

    #[test]
    fn a_raised_top_reads_as_a_shift_up_at_the_top() {
        let v = grid();
        let d: Vec<Vec3> = v.iter().map(|p| if p[2] > 0.6 { [0.0, 0.0, 0.1] } else { [0.0; 3] }).collect();
        let m = motion(0, &v, &d);
        assert!((m.centroid[2] - 1.0).abs() < 1e-12 && m.centroid[0].abs() < 1e-12, "{m:?}");
        assert_eq!(m.axis_share, [0.0, 0.0, 1.0]);
        assert!((m.shift - 1.0).abs() < 1e-12);
        assert!((m.moved_fraction - 0.2).abs() < 1e-12);
        assert!((m.max_move - 0.1).abs() < 1e-12);
        assert_eq!(m.reads_as(), "top, shifts +z");
    }

    #[test]
    fn a_widening_reads_as_a_stretch_and_a_still_handle_as_nothing() {
        let v = grid();
        let d: Vec<Vec3> = v.iter().map(|p| [0.1 * p[0], 0.0, 0.0]).collect();
        let m = motion(1, &v, &d);
        assert!(m.shift.abs() < 1e-12 && (m.stretch - 1.0).abs() < 1e-12, "{m:?}");
        assert_eq!(m.reads_as(), "middle, stretches along x");
        let narrowing: Vec<Vec3> = d.iter().map(|p| [-p[0], 0.0, 0.0]).collect();
        assert!((motion(1, &v, &narrowing).stretch + 1.0).abs() < 1e-12);
        assert_eq!(motion(2, &v, &vec![[0.0; 3]; v.len()]).reads_as(), "moves nothing");
    }

    #[test]
    fn the_average_reports_how_far_the_shapes_disagree() {
        let v = grid();
        let up = |z0: f64| -> Vec<Vec3> {
            v.iter().map(|p| if (p[2] - z0).abs() < 0.1 { [0.0, 0.0, 0.1] } else { [0.0; 3] }).collect()
        };
        let same = average(0, &[motion(0, &v, &up(1.0)), motion(0, &v, &up(1.0))]);
        assert!(same.centroid_spread < 1e-12);
        let apart = average(0, &[motion(0, &v, &up(1.0)), motion(0, &v, &up(-1.0))]);
        assert!((apart.centroid_spread - 1.0).abs() < 1e-12, "{apart:?}");
        assert!(apart.centroid[2].abs() < 1e-12);
    }
}
