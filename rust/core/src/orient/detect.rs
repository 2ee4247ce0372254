//! Which of the 24 axis-aligned frames a mesh is in. With a model's shape prior, the frame whose
//! turned shape lies nearest an upright training shape (descriptor.rs); the same distance says
//! whether the mesh looks like the model's category at all. Without one (older model files),
//! heuristics: the mirror plane, then a base that stands on the ground under a heavier top,
//! then the front away from the tall back.
//!
//! Shapes with more symmetry than a mirror (a rectangular table turned half-way round, a round
//! stool turned at all) look the same in several frames: any of them is as good.

use super::descriptor::describe;
use super::frame::{Frame, FrameRequest};
use super::prior::ShapePrior;
use crate::data::symmetry::asymmetry;
use crate::geometry::bounding_box;
use crate::geometry::Vec3;
use crate::sampling::sample_surface;
use crate::{Error, Result};

/// Surface samples the detector looks at (fixed seed: the same mesh gives the same frame).
pub const SAMPLES: usize = 2048;
const SEED: u64 = 0;
/// A mirror axis stays a candidate while its asymmetry is within this factor of the best one's.
const MIRROR_SLACK: f64 = 1.3;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Method {
    /// Both axes were given.
    Given,
    /// The model's shape prior chose.
    Prior,
    /// No prior in the model file: symmetry, ground and back.
    Heuristics,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    pub frame: Frame,
    pub method: Method,
    /// With a prior: the distance of the shape, in `frame`, to the nearest training shape.
    pub distance: Option<f64>,
    /// With a prior: the category score (prior.rs; small for the model's category).
    pub category_score: Option<f64>,
    /// With a calibrated prior: whether the score is within the category's threshold.
    pub looks_like_category: Option<bool>,
}

impl Detection {
    /// For logs: "up y, front z (auto, model's prior, distance 0.21)".
    pub fn describe(&self) -> String {
        let how = match self.method {
            Method::Given => "given",
            Method::Prior => "auto, by the model's shape prior",
            Method::Heuristics => "auto, by symmetry and ground contact (the model file has no shape prior)",
        };
        match (self.distance, self.category_score) {
            (Some(d), Some(s)) => {
                format!("{} ({how}; distance to the nearest training shape {d:.3}, category score {s:.3})", self.frame)
            }
            _ => format!("{} ({how})", self.frame),
        }
    }
}

/// Surface samples of a mesh, centred on their bounding box (any scale).
pub fn samples(vertices: &[Vec3], faces: &[[usize; 3]]) -> Result<Vec<Vec3>> {
    if faces.is_empty() {
        return Err(Error::InvalidMesh("the mesh has no faces: its frame cannot be told".into()));
    }
    if vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err(Error::InvalidMesh("the mesh has a non-finite coordinate".into()));
    }
    let points = sample_surface(vertices, faces, SAMPLES, SEED)?.points;
    let (lo, hi) = bounding_box(&points).ok_or_else(|| Error::InvalidMesh("no surface samples".into()))?;
    let center: Vec3 = std::array::from_fn(|k| lo[k] / 2.0 + hi[k] / 2.0);
    Ok(points.iter().map(|p| std::array::from_fn(|k| p[k] - center[k])).collect())
}

pub fn detect(
    vertices: &[Vec3],
    faces: &[[usize; 3]],
    request: FrameRequest,
    prior: Option<&ShapePrior>,
) -> Result<Detection> {
    let points = samples(vertices, faces)?;
    Ok(detect_from_samples(&points, request, prior))
}

/// `detect` on surface samples already taken (centred).
pub fn detect_from_samples(points: &[Vec3], request: FrameRequest, prior: Option<&ShapePrior>) -> Detection {
    let candidates = request.candidates();
    let Some(p) = prior else {
        let (frame, method) = match request.fixed() {
            Some(f) => (f, Method::Given),
            None => (heuristic(points, &candidates), Method::Heuristics),
        };
        return Detection { frame, method, distance: None, category_score: None, looks_like_category: None };
    };
    let method = if request.fixed().is_some() { Method::Given } else { Method::Prior };
    // Own and counter-example distances in each candidate frame; each at its best.
    let scored: Vec<(Frame, f64, f64)> = mirror_candidates(points, &candidates)
        .into_iter()
        .map(|f| {
            let d = describe(&turned(points, f));
            (f, p.distance(&d), p.other_distance(&d))
        })
        .collect();
    let (frame, own, _) =
        scored.iter().copied().fold((Frame::MODEL, f64::INFINITY, 0.0), |best, c| if c.1 < best.1 { c } else { best });
    let other = scored.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
    let score = p.score(own, other);
    let looks_like_category = p.info.threshold.map(|t| score <= t);
    Detection { frame, method, distance: Some(own), category_score: Some(score), looks_like_category }
}

pub fn turned(points: &[Vec3], frame: Frame) -> Vec<Vec3> {
    points.iter().map(|&p| frame.to_model(p)).collect()
}

/// How far a shape is from its mirror image across the plane normal to each file axis.
fn asymmetries(points: &[Vec3]) -> [f64; 3] {
    std::array::from_fn(|k| {
        let swapped: Vec<Vec3> = points.iter().map(|p| [p[k], p[(k + 1) % 3], p[(k + 2) % 3]]).collect();
        asymmetry(&swapped)
    })
}

/// The candidates whose mirror axis is about as symmetric as the most symmetric one's: a
/// symmetric shape keeps its mirror plane as model X whatever the prior says.
fn mirror_candidates(points: &[Vec3], candidates: &[Frame]) -> Vec<Frame> {
    let a = asymmetries(points);
    let best = candidates.iter().map(|f| a[f.mirror_axis().index]).fold(f64::INFINITY, f64::min);
    let kept: Vec<Frame> =
        candidates.iter().copied().filter(|f| a[f.mirror_axis().index] <= best * MIRROR_SLACK).collect();
    if kept.is_empty() {
        candidates.to_vec()
    } else {
        kept
    }
}

/// Lexicographic: the most mirror-symmetric axis becomes X; then the up axis with the most
/// surface high and the least on the ground plane; then the front opposite the upper part's
/// centroid (a chair's back is behind its seat).
pub fn heuristic(points: &[Vec3], candidates: &[Frame]) -> Frame {
    let mut axes: Vec<usize> = candidates.iter().map(|f| f.mirror_axis().index).collect();
    axes.sort_unstable();
    axes.dedup();
    let mirror_of = |k: usize| {
        let swapped: Vec<Vec3> = points.iter().map(|p| [p[k], p[(k + 1) % 3], p[(k + 2) % 3]]).collect();
        asymmetry(&swapped)
    };
    let mirror = axes
        .iter()
        .map(|&k| (k, mirror_of(k)))
        .fold((axes[0], f64::INFINITY), |best, c| if c.1 < best.1 { c } else { best })
        .0;
    let best_by = |frames: Vec<Frame>, score: &dyn Fn(&[Vec3]) -> f64| -> Vec<Frame> {
        let scores: Vec<f64> = frames.iter().map(|&f| score(&turned(points, f))).collect();
        let top = scores.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        frames.into_iter().zip(scores).filter(|(_, s)| *s >= top - 1e-12).map(|(f, _)| f).collect()
    };
    let same_mirror: Vec<Frame> = candidates.iter().copied().filter(|f| f.mirror_axis().index == mirror).collect();
    let upright = best_by(same_mirror, &standing);
    let faced = best_by(upright, &back_behind);
    faced.first().copied().unwrap_or(Frame::MODEL)
}

/// Heights in [0, 1] over the bounding box along model Z.
fn heights(q: &[Vec3]) -> Vec<f64> {
    let (lo, hi) = bounding_box(q).unwrap_or(([0.0; 3], [1.0; 3]));
    let span = (hi[2] - lo[2]).max(1e-12);
    q.iter().map(|p| (p[2] - lo[2]) / span).collect()
}

/// Mean height of the surface minus its share near the floor: furniture stands on thin legs
/// or a small base and carries its seat or top high.
fn standing(q: &[Vec3]) -> f64 {
    let h = heights(q);
    let n = h.len().max(1) as f64;
    let mean = h.iter().sum::<f64>() / n;
    let ground = h.iter().filter(|&&x| x < 0.05).count() as f64 / n;
    mean - ground
}

/// How far behind (+Y) the upper half of the surface sits, in box half-widths.
fn back_behind(q: &[Vec3]) -> f64 {
    let h = heights(q);
    let upper: Vec<f64> = q.iter().zip(&h).filter(|(_, &x)| x > 0.5).map(|(p, _)| p[1]).collect();
    let (lo, hi) = bounding_box(q).unwrap_or(([0.0; 3], [1.0; 3]));
    let half = ((hi[1] - lo[1]) / 2.0).max(1e-12);
    upper.iter().sum::<f64>() / upper.len().max(1) as f64 / half
}
