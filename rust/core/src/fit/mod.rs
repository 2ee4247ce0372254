//! Fitting a source shape to a target: the meta-handle coefficients, and the global handles'
//! (width, depth, height), that minimize the symmetric Chamfer distance between the
//! deformed source and the target, inside each slider's hard limits.
//!
//! DeformNet predicts coefficients in one pass, but on shapes unlike its training data its
//! guess can be worse than not moving at all. So the fit optimizes (`chamfer_fit.rs`) from
//! several starts and keeps the best: the global handles alone from zero (a Chamfer-optimal
//! per-axis stretch), then every handle from there, and every handle from DeformNet's
//! prediction. Since no step raises the distance, the result is never worse than the
//! undeformed source.
//!
//! Pull (`pull.rs`) is the interactive sibling: slider values that bring a few dragged vertices
//! to where the artist drags them. Both solve their bounded least squares with the same solver
//! (`box_quadratic.rs`).

pub mod box_quadratic;
pub mod chamfer_fit;
pub mod global;
pub mod pull;

use crate::geometry::Vec3;
use crate::{Error, Result};
use chamfer_fit::{chamfer, Nearest, Problem};
pub use global::{center_and_floor, global_handles, hard_limits, GlobalHandles, GLOBAL_NAMES};
use ndarray::{Array2, Array3, ArrayView2};

/// Chosen on training shapes (never the held-out ones): the smallest weight at which a shape
/// fitted to a fresh sample of its own surface stays within 1e-3 in every coefficient.
pub const STIFFNESS: f64 = 0.05;

/// Which handles the fit may move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FitOptions {
    pub learned: bool,
    pub global: bool,
    /// Nearest-neighbour rounds per start.
    pub max_steps: usize,
    /// Weight of the mean squared displacement against the Chamfer distance (`chamfer_fit.rs`).
    pub stiffness: f64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions { learned: true, global: true, max_steps: 40, stiffness: STIFFNESS }
    }
}

/// The source as the fit sees it, in the normalized model frame.
pub struct FitSource<'a> {
    /// Surface samples P (p x 3) and their weights W_pc (p x c).
    pub points: &'a [Vec3],
    pub point_weights: ArrayView2<'a, f64>,
    /// C0 (c x 3).
    pub control_positions: &'a [Vec3],
    /// Learned handles (m x c x 3) and their soft ranges (m x 2).
    pub handles: &'a Array3<f64>,
    pub ranges: &'a Array2<f64>,
}

#[derive(Debug, Clone)]
pub struct Fitted {
    /// One per learned handle.
    pub coefficients: Vec<f64>,
    /// One per global handle (`GLOBAL_NAMES`).
    pub global_coefficients: Vec<f64>,
    /// Chamfer distance of the undeformed source to the target, and of the fitted one.
    pub distance_before: f64,
    pub distance_after: f64,
    /// sum_j a_j M_j + sum_g b_g G_g (c x 3): what moves the control points.
    pub offsets: Vec<Vec3>,
}

/// Fits `source` to `target` (any number of points, finite), starting also from `predicted`
/// (DeformNet's coefficients, one per learned handle) when given.
pub fn fit(source: &FitSource<'_>, target: &[Vec3], predicted: Option<&[f64]>, options: FitOptions) -> Result<Fitted> {
    let (m, c, _) = source.handles.dim();
    let (p, wc) = source.point_weights.dim();
    if wc != c || source.control_positions.len() != c || source.points.len() != p || p == 0 {
        return Err(Error::InvalidArgument(format!(
            "fit: {} points, point weights {p} x {wc}, {} control positions and handles over {c} control points",
            source.points.len(),
            source.control_positions.len()
        )));
    }
    if source.ranges.dim() != (m, 2) || predicted.is_some_and(|a| a.len() != m) {
        return Err(Error::InvalidArgument(format!("fit: ranges or predicted coefficients do not match {m} handles")));
    }
    if target.is_empty() || !target.iter().flatten().all(|x| x.is_finite()) {
        return Err(Error::InvalidArgument("the target needs at least one point, all finite".into()));
    }
    let finite = source.points.iter().chain(source.control_positions).flatten().all(|x| x.is_finite())
        && source.point_weights.iter().chain(source.handles.iter()).chain(source.ranges.iter()).all(|x| x.is_finite());
    if !finite {
        return Err(Error::InvalidArgument("fit: the source holds NaN or infinite values".into()));
    }

    let (center, floor) = center_and_floor(source.points);
    let globals = global_handles(source.control_positions, center, floor);
    let g = GLOBAL_NAMES.len();
    let all = ndarray::concatenate(ndarray::Axis(0), &[source.handles.view(), globals.handles.view()])
        .map_err(|e| Error::InvalidArgument(e.to_string()))?;
    let ranges = ndarray::concatenate(ndarray::Axis(0), &[source.ranges.view(), globals.ranges.view()])
        .map_err(|e| Error::InvalidArgument(e.to_string()))?;
    let limits: Vec<(f64, f64)> = ranges.rows().into_iter().map(|r| hard_limits(r[0], r[1])).collect();
    let fields: Vec<Vec<Vec3>> = (0..m + g).map(|j| field(source.point_weights, &all, j)).collect();
    let tree = Nearest::new(target);
    let problem = Problem::new(source.points, &fields, limits, &tree, options.stiffness);

    let zero = vec![0.0; m + g];
    let distance_before = chamfer(source.points, &tree);
    let learned_free: Vec<bool> = (0..m + g).map(|j| if j < m { options.learned } else { options.global }).collect();
    let global_free: Vec<bool> = (0..m + g).map(|j| j >= m && options.global).collect();
    // candidates by objective; the undeformed shape is one (objective = distance_before)
    let mut best = (zero.clone(), distance_before, distance_before);
    let mut consider = |s: &chamfer_fit::Solution| {
        if s.objective < best.2 {
            best = (s.coefficients.clone(), s.distance, s.objective);
        }
    };
    let stretched = problem.solve(&zero, &global_free, options.max_steps);
    consider(&stretched);
    if options.learned {
        consider(&problem.solve(&stretched.coefficients, &learned_free, options.max_steps));
        if let Some(pred) = predicted {
            let start: Vec<f64> = pred.iter().copied().chain(std::iter::repeat_n(0.0, g)).collect();
            consider(&problem.solve(&start, &learned_free, options.max_steps));
        }
    }
    let (a, distance_after, _) = best;
    let offsets = (0..c).map(|k| std::array::from_fn(|d| (0..m + g).map(|j| a[j] * all[[j, k, d]]).sum())).collect();
    Ok(Fitted {
        coefficients: a[..m].to_vec(),
        global_coefficients: a[m..].to_vec(),
        distance_before,
        distance_after,
        offsets,
    })
}

/// D_j = W_pc M_j over the samples (p x 3).
fn field(point_weights: ArrayView2<'_, f64>, handles: &Array3<f64>, j: usize) -> Vec<Vec3> {
    point_weights
        .rows()
        .into_iter()
        .map(|w| std::array::from_fn(|d| w.iter().enumerate().map(|(k, w)| w * handles[[j, k, d]]).sum()))
        .collect()
}
