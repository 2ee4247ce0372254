//! Two choices of ours on top of the authors' heads, recorded in each model file (metadata key
//! `handle_layout`, JSON; a file without it is the authors' network, as before):
//! - `mirror`: every handle is mirror-symmetric about X = 0 by construction. The raw basis is
//!   averaged with its own mirror image over the control points' mirror pairing,
//!   M_k <- (M_k + S M_pi(k)) / 2 with S = diag(-1, 1, 1), before it is normalized, in training
//!   and inference alike. The pairing comes from the control positions (`mirror_partners`), so
//!   the symmetry is exact when they come in mirror pairs (`ControlPoints::MirrorPairs`); a point
//!   without a partner keeps its raw value, so an asymmetric mesh still gets handles.
//! - `balanced_ranges`: the range head's two outputs r0, r1 are mixed into
//!   L = -(2|r0| + |r1|) / 3, R = (2|r1| + |r0|) / 3, so every range holds 0 and its shorter end
//!   is at least half its longer one: both ends of every slider move the shape.

use crate::sampling::mirror_partners;
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use ndarray::ArrayView2;
use serde::{Deserialize, Serialize};

/// Metadata key of the layout.
pub const METADATA_KEY: &str = "handle_layout";

/// Mirror partners further apart than this (unit sphere) are not paired.
pub const MIRROR_TOLERANCE: f64 = 0.05;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct HandleLayout {
    #[serde(default)]
    pub mirror: bool,
    #[serde(default)]
    pub balanced_ranges: bool,
    /// Handles keep the floor contacts on the floor (`crate::floor`): each handle's vertical
    /// offsets are projected before it is normalized. Left out of the JSON when off, so files
    /// written before it read and write as they did.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub floor: bool,
}

impl HandleLayout {
    /// Ours: both on.
    pub fn symmetric_balanced() -> HandleLayout {
        HandleLayout { mirror: true, balanced_ranges: true, floor: false }
    }

    /// The layout recorded as `json` (a model file's `handle_layout`); the authors' (both
    /// off) when none is recorded.
    pub fn from_json(json: Option<&str>) -> std::result::Result<HandleLayout, String> {
        match json {
            None => Ok(HandleLayout::default()),
            Some(json) => serde_json::from_str(json)
                .map_err(|e| format!("metadata {METADATA_KEY:?} is {json:?}, not a handle layout ({e})")),
        }
    }

    /// The JSON to record; None for the authors' layout, so such files stay as before.
    pub fn to_json(&self) -> Option<String> {
        (*self != HandleLayout::default()).then(|| serde_json::to_string(self).ok()).flatten()
    }
}

/// The mirror averaging as two tensors: P (B, K, K), row k the indicator of k's partner (zero
/// without one), and u (B, 1, K, 1), 1 where a point has a partner.
pub fn mirror_operator(key: &Tensor) -> Result<(Tensor, Tensor)> {
    let (b, k, _) = key.dims3()?;
    let values = key.to_dtype(candle_core::DType::F64)?.to_vec3::<f64>()?;
    let mut p = vec![0f32; b * k * k];
    let mut u = vec![0f32; b * k];
    for (i, shape) in values.iter().enumerate() {
        let points: Vec<[f64; 3]> = shape.iter().map(|c| [c[0], c[1], c[2]]).collect();
        for (row, partner) in mirror_partners(&points, MIRROR_TOLERANCE).into_iter().enumerate() {
            if let Some(j) = partner {
                p[(i * k + row) * k + j] = 1.0;
                u[i * k + row] = 1.0;
            }
        }
    }
    let dev = key.device();
    Ok((
        Tensor::from_vec(p, (b, k, k), dev)?.to_dtype(key.dtype())?,
        Tensor::from_vec(u, (b, 1, k, 1), dev)?.to_dtype(key.dtype())?,
    ))
}

/// raw (B, m, K, 3) -> its mirror-symmetric part over the pairing of `key` (B, K, 3).
pub fn symmetrize(raw: &Tensor, key: &Tensor) -> Result<Tensor> {
    let (b, m, k, three) = raw.dims4()?;
    if key.dims3()? != (b, k, three) {
        return Err(Error::Network(format!("mirror: handles {:?} for control points {:?}", raw.dims(), key.dims())));
    }
    let (p, u) = mirror_operator(key)?;
    let flat = raw.permute((0, 2, 1, 3))?.contiguous()?.reshape((b, k, m * 3))?;
    let partner = p.matmul(&flat)?.reshape((b, k, m, 3))?.permute((0, 2, 1, 3))?;
    let s = Tensor::new(&[-1f32, 1.0, 1.0], &Device::Cpu)?.to_device(raw.device())?.to_dtype(raw.dtype())?;
    let mirrored = partner.broadcast_mul(&s.reshape((1, 1, 1, 3))?)?;
    let half = (u * 0.5)?;
    Ok((raw.broadcast_mul(&(1.0 - &half)?)? + mirrored.broadcast_mul(&half)?)?)
}

/// Q^T (B, K, K) per shape, Q its `FloorProjector` from the floor contacts among its surface
/// samples `points` (B, N, 3) and their weights `w` (B, N, K), with the mirror pairing of `key`
/// (B, K, 3) when `mirror`. Computed in f64 outside the graph: data, not parameters.
pub fn floor_operator(points: &Tensor, w: &Tensor, key: &Tensor, mirror: bool) -> Result<Tensor> {
    let (b, _, k) = w.dims3()?;
    let pts = points.to_dtype(candle_core::DType::F64)?.to_vec3::<f64>()?;
    let weights = w.to_dtype(candle_core::DType::F64)?.to_vec3::<f64>()?;
    let controls = key.to_dtype(candle_core::DType::F64)?.to_vec3::<f64>()?;
    let mut out = Vec::with_capacity(b * k * k);
    for i in 0..b {
        let rows = crate::floor::floor_rows(&triples(&pts[i]));
        let floor = ndarray::Array2::from_shape_fn((rows.len(), k), |(r, c)| weights[i][rows[r]][c]);
        out.extend(projector_t(floor.view(), &triples(&controls[i]), mirror)?);
    }
    Ok(Tensor::from_vec(out, (b, k, k), w.device())?.to_dtype(w.dtype())?)
}

/// Q^T (1, K, K) of one shape from its floor contacts' weight rows (f x K), e.g. of its vertices
/// rather than of its surface samples, with the mirror pairing of `key` (1, K, 3) when `mirror`.
pub fn floor_operator_of_rows(floor_weights: ArrayView2<'_, f64>, key: &Tensor, mirror: bool) -> Result<Tensor> {
    let (b, k, _) = key.dims3()?;
    if b != 1 || floor_weights.ncols() != k {
        return Err(Error::Network(format!(
            "floor: weights {:?} for control points {:?}",
            floor_weights.dim(),
            key.dims()
        )));
    }
    let controls = key.to_dtype(candle_core::DType::F64)?.to_vec3::<f64>()?;
    let q = projector_t(floor_weights, &triples(&controls[0]), mirror)?;
    Ok(Tensor::from_vec(q, (1, k, k), key.device())?.to_dtype(key.dtype())?)
}

fn triples(rows: &[Vec<f64>]) -> Vec<[f64; 3]> {
    rows.iter().map(|p| [p[0], p[1], p[2]]).collect()
}

/// Q^T flattened, row-major, in f32.
fn projector_t(floor: ArrayView2<'_, f64>, controls: &[[f64; 3]], mirror: bool) -> Result<Vec<f32>> {
    let partners = if mirror { mirror_partners(controls, MIRROR_TOLERANCE) } else { Vec::new() };
    let q = crate::floor::FloorProjector::new(floor, &partners)?.matrix;
    Ok(q.t().iter().map(|&x| x as f32).collect())
}

/// raw (B, m, K, 3) with each handle's vertical offsets z mapped to Q z through `q_t` (Q^T, B x K x K).
pub fn keep_floor(raw: &Tensor, q_t: &Tensor) -> Result<Tensor> {
    let (b, m, k, _) = raw.dims4()?;
    if q_t.dims3()? != (b, k, k) {
        return Err(Error::Network(format!("floor: handles {:?} for projectors {:?}", raw.dims(), q_t.dims())));
    }
    let z = raw.narrow(3, 2, 1)?.contiguous()?.reshape((b, m, k))?.matmul(q_t)?;
    Ok(Tensor::cat(&[&raw.narrow(3, 0, 2)?, &z.unsqueeze(3)?], 3)?)
}

/// The range head's (B, m, 2) outputs -> balanced ranges [L, R] (B, m, 2).
pub fn balanced_ranges(r: &Tensor) -> Result<Tensor> {
    // |x| with gradient sign(x)
    let a = (r * r.sign()?.detach())?;
    let lo = a.narrow(2, 0, 1)?;
    let hi = a.narrow(2, 1, 1)?;
    let left = ((&lo * 2.0)? + &hi)?.affine(-1.0 / 3.0, 0.0)?;
    let right = ((&hi * 2.0)? + &lo)?.affine(1.0 / 3.0, 0.0)?;
    Ok(Tensor::cat(&[&left, &right], 2)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::tensor as t;

    #[test]
    fn symmetrized_handles_are_mirror_images_across_pairs() {
        // K = 3: a pair (0.3, y, z) / (-0.3, y, z) and a point on the plane
        let key = t(vec![0.3, 0.1, 0.2, -0.3, 0.1, 0.2, 0.0, -0.4, 0.5], &[1, 3, 3]);
        let raw = t(vec![1.0, 2.0, 3.0, 0.5, -1.0, 4.0, 7.0, 8.0, 9.0], &[1, 1, 3, 3]);
        let h = symmetrize(&raw, &key).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
        // point 0: ((1, 2, 3) + (-0.5, -1, 4)) / 2; point 1 its mirror image; point 2 loses x
        assert_eq!(h, vec![0.25, 0.5, 3.5, -0.25, 0.5, 3.5, 0.0, 8.0, 9.0]);
        // symmetric already: unchanged
        let again = symmetrize(&t(h.clone(), &[1, 1, 3, 3]), &key).unwrap();
        assert_eq!(again.flatten_all().unwrap().to_vec1::<f64>().unwrap(), h);
    }

    #[test]
    fn a_point_without_a_partner_keeps_its_handle() {
        let key = t(vec![0.3, 0.1, 0.2, -0.3, 0.1, 0.2, 0.5, 0.5, 0.0], &[1, 3, 3]);
        let raw = t(vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 2.0, 3.0, 4.0], &[1, 1, 3, 3]);
        let h = symmetrize(&raw, &key).unwrap().flatten_all().unwrap().to_vec1::<f64>().unwrap();
        // the pair's x motions are opposite mirror images: (1 + -1) / 2 = 0
        assert_eq!(h, vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 3.0, 4.0]);
    }

    #[test]
    fn balanced_ranges_hold_zero_and_are_at_least_half_balanced() {
        let r = t(vec![0.3, 0.0, -0.2, 0.1, 0.1, 0.1], &[1, 3, 2]);
        let b = balanced_ranges(&r).unwrap().to_vec3::<f64>().unwrap();
        for (got, want) in b[0].iter().zip([[-0.2, 0.1], [-0.5 / 3.0, 0.4 / 3.0], [-0.1, 0.1]]) {
            assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12, "{got:?} {want:?}");
            assert!(got[0] <= 0.0 && got[1] >= 0.0 && got[0].abs().min(got[1]) >= 0.5 * got[0].abs().max(got[1]));
        }
    }

    #[test]
    fn the_layout_round_trips_through_json_and_old_files_read_as_the_authors() {
        assert_eq!(HandleLayout::from_json(None).unwrap(), HandleLayout::default());
        let ours = HandleLayout::symmetric_balanced();
        assert_eq!(HandleLayout::from_json(ours.to_json().as_deref()).unwrap(), ours);
        assert_eq!(HandleLayout::default().to_json(), None);
        assert!(HandleLayout::from_json(Some("nonsense")).is_err());
    }

    #[test]
    fn a_mirror_model_predicts_mirror_symmetric_handles_and_balanced_ranges() {
        use crate::nets::{Generator, GeneratorConfig, Mode};
        let d = Device::Cpu;
        let (k, m, n) = (6, 4, 40);
        let g = Generator::new(GeneratorConfig { control_points: k, handles: m }, 3, &d).unwrap();
        g.meta.set_layout(HandleLayout::symmetric_balanced());
        // three mirror pairs: point 2i + 1 is the mirror image of point 2i
        let half = [[0.4f32, 0.1, 0.2], [0.2, -0.3, 0.5], [0.6, 0.4, -0.1]];
        let key: Vec<f32> = half.iter().flat_map(|p| [p[0], p[1], p[2], -p[0], p[1], p[2]]).collect();
        let key = Tensor::from_vec(key, (1, k, 3), &d).unwrap();
        let wavy = |len: usize, scale: f32| -> Vec<f32> { (0..len).map(|i| scale * (i as f32 * 1.37).sin()).collect() };
        let pts = Tensor::from_vec(wavy(n * 3, 0.5), (1, n, 3), &d).unwrap();
        let w = candle_nn::ops::softmax_last_dim(&Tensor::from_vec(wavy(n * k, 2.0), (1, n, k), &d).unwrap()).unwrap();
        let (mh, _) = g.meta_handles(&pts, &w, &key, Mode::Eval).unwrap();
        let h: Vec<f32> = mh.handles.flatten_all().unwrap().to_vec1().unwrap();
        for j in 0..m {
            for pair in 0..3 {
                let a = &h[(j * k + 2 * pair) * 3..][..3];
                let b = &h[(j * k + 2 * pair + 1) * 3..][..3];
                assert!((a[0] + b[0]).abs() < 1e-6 && (a[1] - b[1]).abs() < 1e-6 && (a[2] - b[2]).abs() < 1e-6);
            }
        }
        for r in mh.ranges.to_vec3::<f32>().unwrap()[0].iter() {
            assert!(r[0] <= 0.0 && r[1] >= 0.0 && r[0].abs().min(r[1]) >= 0.5 * r[0].abs().max(r[1]) - 1e-7, "{r:?}");
        }
    }
}
