//! Inference for prepared shapes: geometry in f64 at the boundary, networks in f32, eval mode
//! (running statistics), so results are deterministic. One shape at a time, on the CPU.

mod encoder;

use super::io::model_file::Model;
use super::model::handle_layout::{floor_operator, floor_operator_of_rows};
use super::model::layers::Mode;
use super::model::metahandle_net::MetaHandles;
use super::model::pair_block::PAIR_FEATURES;
use super::model::pointnet::GLOBAL_FEATURES;
use crate::fit::{self, FitOptions, FitSource};
use crate::geometry::{add, Vec3};
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use encoder::FastEncoder;
use ndarray::{Array1, Array2, Array3, ArrayView2};

/// A shape as the networks see it: surface samples P (p x 3), their weights W_pc (p x c) and
/// the control positions C0 (c x 3), in the normalized frame; for a model whose handles keep the
/// floor, optionally the weight rows (f x c) of the shape's floor contacts among its vertices
/// (`floor::floor_rows`), which keep the mesh's own contacts exactly (without them the floor
/// contacts among the samples are kept).
#[derive(Clone, Copy)]
pub struct ShapeInput<'a> {
    pub points: &'a [Vec3],
    pub point_weights: ArrayView2<'a, f64>,
    pub control_positions: &'a [Vec3],
    pub floor_weights: Option<ArrayView2<'a, f64>>,
}

impl<'a> ShapeInput<'a> {
    /// With the floor contacts' weight rows.
    pub fn with_floor(self, floor_weights: ArrayView2<'a, f64>) -> Self {
        ShapeInput { floor_weights: Some(floor_weights), ..self }
    }
}

pub struct HandlesResult {
    /// (m, c, 3), each handle of unit norm.
    pub handles: Array3<f64>,
    /// (m, 2): columns L and R.
    pub ranges: Array2<f64>,
}

pub struct FitResult {
    /// One per learned handle.
    pub coefficients: Array1<f64>,
    /// One per global handle (`fit::GLOBAL_NAMES`): width, depth, height.
    pub global_coefficients: Array1<f64>,
    /// Symmetric Chamfer distance of the undeformed and of the deformed samples to the target
    /// points, in the normalized frame.
    pub distance_before: f64,
    pub distance_after: f64,
    pub handles: Array3<f64>,
    pub ranges: Array2<f64>,
    /// C0 + sum_j a_j M_j (+ the global handles' offsets) (c x 3).
    pub deformed_controls: Vec<Vec3>,
    /// C - C0 (c x 3): what moves the control points; W times these deforms any vertex set.
    pub offsets: Vec<Vec3>,
    /// P + W_pc (C - C0) (p x 3): the deformed surface samples.
    pub deformed_points: Vec<Vec3>,
}

impl Model {
    /// How a shape's control points must be placed for this model: in mirror pairs when its
    /// handles are mirror-symmetric, otherwise by plain farthest point sampling.
    pub fn control_point_placement(&self) -> crate::weights::ControlPoints {
        crate::weights::ControlPoints::sampled(self.metadata.control_points, self.generator.meta.layout().mirror)
    }

    fn tensors(&self, s: &ShapeInput<'_>) -> Result<(Tensor, Tensor, Tensor)> {
        let (p, c) = s.point_weights.dim();
        let expected = self.metadata.control_points;
        if s.control_positions.len() != expected || c != expected {
            return Err(Error::InvalidArgument(format!(
                "this model works with {expected} control points; the shape has {} control positions and \
                 point weights with {c} columns (compute the weights with {expected} control points)",
                s.control_positions.len()
            )));
        }
        if s.points.len() != p || p == 0 {
            return Err(Error::InvalidArgument(format!("{} points but {p} rows of point weights", s.points.len())));
        }
        let finite =
            s.points.iter().chain(s.control_positions).flatten().chain(s.point_weights.iter()).all(|x| x.is_finite());
        if !finite {
            return Err(Error::InvalidArgument(
                "points, point weights or control positions hold NaN or infinite values".into(),
            ));
        }
        let dev = &Device::Cpu;
        let points = Tensor::from_vec(flat(s.points), (1, p, 3), dev)?;
        let w = Tensor::from_vec(s.point_weights.iter().map(|&x| x as f32).collect::<Vec<f32>>(), (1, p, c), dev)?;
        let key = Tensor::from_vec(flat(s.control_positions), (1, c, 3), dev)?;
        Ok((points, w, key))
    }

    /// Eval-mode meta-handles through the fast per-point path (infer/encoder.rs); the same
    /// values as `Generator::meta_handles` in eval mode up to float rounding.
    fn meta_handles(
        &self,
        encoder: &FastEncoder,
        points: &Tensor,
        w: &Tensor,
        key: &Tensor,
        floor_weights: Option<ArrayView2<'_, f64>>,
    ) -> Result<(MetaHandles, Tensor)> {
        let n = points.dim(1)?;
        let (d, global) = encoder.point_features(&points.flatten_all()?.to_vec1::<f32>()?)?;
        let d = Tensor::from_vec(d, (1, n, PAIR_FEATURES), &Device::Cpu)?;
        let features = self.generator.meta.pair.forward_detached(&d, w, key)?;
        let layout = self.generator.meta.layout();
        let floor = match (layout.floor, floor_weights) {
            (false, _) => None,
            (true, Some(rows)) => Some(floor_operator_of_rows(rows, key, layout.mirror)?),
            (true, None) => Some(floor_operator(points, w, key, layout.mirror)?),
        };
        let mh = self.generator.meta.heads(&features, key, floor.as_ref(), Mode::Eval)?;
        Ok((mh, Tensor::from_vec(global, (1, GLOBAL_FEATURES), &Device::Cpu)?))
    }

    fn encoder(&self) -> Result<FastEncoder> {
        FastEncoder::new(&self.generator.encoder, &self.generator.meta)
    }

    /// Meta-handles and ranges of one shape.
    pub fn predict_handles(&self, shape: ShapeInput<'_>) -> Result<HandlesResult> {
        let (points, w, key) = self.tensors(&shape)?;
        let (mh, _) = self.meta_handles(&self.encoder()?, &points, &w, &key, shape.floor_weights)?;
        Ok(HandlesResult { handles: handles_array(&mh.handles)?, ranges: ranges_array(&mh.ranges)? })
    }

    /// DeformNet's coefficients that deform `source` towards `target_points` (p' x 3, any p'),
    /// in one pass: the paper's target-driven deformation, which its evaluation measures.
    pub fn predict_fit(&self, source: ShapeInput<'_>, target_points: &[Vec3]) -> Result<FitResult> {
        let (handles, ranges, coefficients) = self.deform_net(&source, target_points)?;
        let g = crate::fit::GLOBAL_NAMES.len();
        let offsets = control_offsets(&handles, &coefficients)?;
        let deformed_points = deform(source.points, source.point_weights, &offsets)?;
        let tree = crate::fit::chamfer_fit::Nearest::new(target_points);
        let distance_before = crate::fit::chamfer_fit::chamfer(source.points, &tree);
        let distance_after = crate::fit::chamfer_fit::chamfer(&deformed_points, &tree);
        Ok(FitResult {
            coefficients,
            global_coefficients: Array1::zeros(g),
            ranges,
            handles,
            distance_before,
            distance_after,
            deformed_controls: source.control_positions.iter().zip(&offsets).map(|(c, o)| add(*c, *o)).collect(),
            offsets,
            deformed_points,
        })
    }

    /// The coefficients of the learned and global handles that bring `source` closest to
    /// `target_points` (symmetric Chamfer distance, inside the sliders' hard limits), starting
    /// from DeformNet's prediction and from the undeformed shape (`fit/`).
    pub fn fit(&self, source: ShapeInput<'_>, target_points: &[Vec3]) -> Result<FitResult> {
        self.fit_with(source, target_points, FitOptions::default())
    }

    pub fn fit_with(&self, source: ShapeInput<'_>, target_points: &[Vec3], options: FitOptions) -> Result<FitResult> {
        let (handles, ranges, mut predicted) = self.deform_net(&source, target_points)?;
        // A handle without a slider stays at rest (hard limits [0, 0]): the extension shows
        // only sliders, so a fit that moved it would not be the fit the artist gets.
        let mut limits = ranges.clone();
        for (j, _) in self.metadata.sliders().iter().enumerate().filter(|(_, slider)| !**slider) {
            limits.row_mut(j).fill(0.0);
            predicted[j] = 0.0;
        }
        let fit_source = FitSource {
            points: source.points,
            point_weights: source.point_weights,
            control_positions: source.control_positions,
            handles: &handles,
            ranges: &limits,
        };
        let fitted = fit::fit(&fit_source, target_points, predicted.as_slice(), options)?;
        let deformed_points = deform(source.points, source.point_weights, &fitted.offsets)?;
        Ok(FitResult {
            coefficients: Array1::from(fitted.coefficients),
            global_coefficients: Array1::from(fitted.global_coefficients),
            ranges,
            handles,
            distance_before: fitted.distance_before,
            distance_after: fitted.distance_after,
            deformed_controls: source.control_positions.iter().zip(&fitted.offsets).map(|(c, o)| add(*c, *o)).collect(),
            offsets: fitted.offsets,
            deformed_points,
        })
    }

    /// Meta-handles, ranges and DeformNet's coefficients for a (source, target) pair.
    /// The networks see at most the model's `points` samples of each side (the first ones: the
    /// samples are independent draws), as in training; the fit itself uses them all.
    fn deform_net(
        &self,
        source: &ShapeInput<'_>,
        target_points: &[Vec3],
    ) -> Result<(Array3<f64>, Array2<f64>, Array1<f64>)> {
        let p = self.metadata.points.max(1);
        let seen = ShapeInput {
            points: &source.points[..source.points.len().min(p)],
            point_weights: source.point_weights.slice_move(ndarray::s![..source.point_weights.nrows().min(p), ..]),
            ..*source
        };
        let (points, w, key) = self.tensors(&seen)?;
        if target_points.is_empty() || !target_points.iter().flatten().all(|x| x.is_finite()) {
            return Err(Error::InvalidArgument("the target needs at least one point, all finite".into()));
        }
        let target_seen = &target_points[..target_points.len().min(p)];
        let encoder = self.encoder()?;
        let (meta, global_src) = self.meta_handles(&encoder, &points, &w, &key, source.floor_weights)?;
        let global_tar = Tensor::from_vec(encoder.global(&flat(target_seen))?, (1, GLOBAL_FEATURES), &Device::Cpu)?;
        let (_, a) = self.generator.deform.forward(&meta, &global_src, &global_tar, &key, Mode::Eval)?;
        let coefficients =
            Array1::from(a.flatten_all()?.to_vec1::<f32>()?.iter().map(|&x| x as f64).collect::<Vec<_>>());
        Ok((handles_array(&meta.handles)?, ranges_array(&meta.ranges)?, coefficients))
    }
}

/// sum_j a_j M_j (c x 3), in f64.
pub fn control_offsets(handles: &Array3<f64>, coefficients: &Array1<f64>) -> Result<Vec<Vec3>> {
    let (m, c, _) = handles.dim();
    if coefficients.len() != m {
        return Err(Error::InvalidArgument(format!("{} coefficients for {m} handles", coefficients.len())));
    }
    crate::finite::check("the coefficients", coefficients)?;
    let offsets: Vec<Vec3> =
        (0..c).map(|k| std::array::from_fn(|d| (0..m).map(|j| coefficients[j] * handles[[j, k, d]]).sum())).collect();
    crate::finite::check_points("the control point offsets", &offsets)?;
    Ok(offsets)
}

/// V + W (C - C0): vertices (n x 3) moved by control offsets (c x 3) through their weights (n x c).
pub fn deform(vertices: &[Vec3], weights: ArrayView2<'_, f64>, offsets: &[Vec3]) -> Result<Vec<Vec3>> {
    let (n, c) = weights.dim();
    if n != vertices.len() || c != offsets.len() {
        return Err(Error::InvalidArgument(format!(
            "weights are {n} x {c} for {} vertices and {} control points",
            vertices.len(),
            offsets.len()
        )));
    }
    let moved: Vec<Vec3> = vertices
        .iter()
        .zip(weights.rows())
        .map(|(v, w)| std::array::from_fn(|d| v[d] + w.iter().zip(offsets).map(|(w, o)| w * o[d]).sum::<f64>()))
        .collect();
    crate::finite::check_points("the deformed vertices", &moved)?;
    Ok(moved)
}

fn flat(p: &[Vec3]) -> Vec<f32> {
    p.iter().flatten().map(|&x| x as f32).collect()
}

/// (1, m, K, 3) -> (m, K, 3) f64.
fn handles_array(t: &Tensor) -> Result<Array3<f64>> {
    let (_, m, k, _) = t.dims4()?;
    let v: Vec<f64> = t.flatten_all()?.to_vec1::<f32>()?.iter().map(|&x| x as f64).collect();
    crate::finite::check("the meta-handles", &v)?;
    Array3::from_shape_vec((m, k, 3), v).map_err(|e| Error::Network(e.to_string()))
}

fn ranges_array(t: &Tensor) -> Result<Array2<f64>> {
    let (_, m, _) = t.dims3()?;
    let v: Vec<f64> = t.flatten_all()?.to_vec1::<f32>()?.iter().map(|&x| x as f64).collect();
    crate::finite::check("the handles' ranges", &v)?;
    Array2::from_shape_vec((m, 2), v).map_err(|e| Error::Network(e.to_string()))
}
