//! MetaHandleNet: per-point features -> per control point features (the pair block) -> the
//! meta-handle basis (m x c x 3, each handle of unit norm) and each handle's coefficient range.

use super::handle_layout::{self, HandleLayout};
use super::layers::{l2_normalize_last, LastUnit, Mlp, Mode};
use super::pair_block::{PairBlock, PAIR_FEATURES};
use super::param_store::ParamStore;
use super::pointnet::{PointFeatures, GLOBAL_FEATURES, POINT_FEATURES};
use crate::ops::max_pool::max_middle;
use crate::{Error, Result};
use candle_core::Tensor;

/// The authors scale the range head's output by 0.01; a model may record another scale
/// (ModelMetadata::range_scale), which sets how fast ranges move in training.
pub const RANGE_SCALE: f64 = 0.01;

pub struct MetaHandleNet {
    pub handles: usize,
    /// f64 bits of the range scale; atomic so that a network can be shared across threads.
    range_scale: std::sync::atomic::AtomicU64,
    /// handle_layout.rs: mirror-symmetric handles, balanced ranges, floor contacts kept (all off:
    /// the authors').
    mirror: std::sync::atomic::AtomicBool,
    balanced_ranges: std::sync::atomic::AtomicBool,
    floor: std::sync::atomic::AtomicBool,
    pub point_mlp: Mlp,
    pub pair: PairBlock,
    pub basis_mlp: Mlp,
    pub range_mlp: Mlp,
}

pub struct MetaHandles {
    /// Per control point features f_k (B, K, 64).
    pub features: Tensor,
    /// (B, m, K, 3), each handle of unit norm over its K x 3 entries.
    pub handles: Tensor,
    /// (B, m, 2): [L_j, R_j], L_j = -0.01 max o0, R_j = 0.01 max o1 (nothing enforces L <= R).
    pub ranges: Tensor,
}

impl MetaHandleNet {
    pub fn new(store: &mut ParamStore, handles: usize) -> Result<MetaHandleNet> {
        let f = PAIR_FEATURES;
        Ok(MetaHandleNet {
            handles,
            range_scale: std::sync::atomic::AtomicU64::new(RANGE_SCALE.to_bits()),
            mirror: std::sync::atomic::AtomicBool::new(false),
            balanced_ranges: std::sync::atomic::AtomicBool::new(false),
            floor: std::sync::atomic::AtomicBool::new(false),
            point_mlp: Mlp::new(store, 1, &[POINT_FEATURES, 128, 64, f], LastUnit::BatchNormRelu)?,
            pair: PairBlock::new(store)?,
            basis_mlp: Mlp::new(store, 3, &[f + 3, 256, 512, 3 * handles], LastUnit::Linear)?,
            range_mlp: Mlp::new(store, 7, &[f + 6, 32, 16, 2], LastUnit::Linear)?,
        })
    }

    pub fn set_momentum(&self, m: f64) {
        self.point_mlp.set_momentum(m);
        self.pair.set_momentum(m);
        self.basis_mlp.set_momentum(m);
        self.range_mlp.set_momentum(m);
    }

    /// The columns of conv11 that see out5 (128, 1024): the encoder applies them to out5 itself.
    pub fn last_layer_columns(&self) -> Result<Tensor> {
        self.point_mlp.0[0].conv.columns(POINT_FEATURES - GLOBAL_FEATURES, GLOBAL_FEATURES)
    }

    /// Per-point features D (B, N, 64). conv11 sees [xyz, global tiled, out1..out5]: computed as
    /// a sum of one matmul per piece, the global piece once per shape and broadcast, the out5
    /// piece by the encoder (`last_layer_columns`).
    pub fn point_features(&self, feats: &PointFeatures, mode: Mode) -> Result<Tensor> {
        let conv11 = &self.point_mlp.0[0].conv;
        let (b, _) = feats.global.dims2()?;
        let rows = feats.layers[0].dim(0)?;
        let n = rows / b.max(1);
        let mut y = feats.layers[0].matmul(&conv11.columns(0, 3)?.t()?)?;
        let mut start = 3 + GLOBAL_FEATURES;
        for layer in &feats.layers[1..] {
            let width = layer.dim(1)?;
            y = (y + layer.matmul(&conv11.columns(start, width)?.t()?)?)?;
            start += width;
        }
        let y = (y + &feats.last_projected)?;
        let mut g = feats.global.matmul(&conv11.columns(3, GLOBAL_FEATURES)?.t()?)?;
        if let Some(bias) = &conv11.bias {
            g = g.broadcast_add(bias)?;
        }
        let y = y.reshape((b, n, 128))?.broadcast_add(&g.unsqueeze(1)?)?.reshape((b * n, 128))?;
        Ok(self.point_mlp.forward_from_first_conv(&y, mode)?.reshape((b, n, PAIR_FEATURES))?)
    }

    /// w (B, N, K), control points (B, K, 3), the floor projectors when the layout keeps the
    /// floor (`handle_layout::floor_operator`).
    pub fn forward(
        &self,
        feats: &PointFeatures,
        w: &Tensor,
        key: &Tensor,
        floor: Option<&Tensor>,
        mode: Mode,
    ) -> Result<MetaHandles> {
        let d = self.point_features(feats, mode)?;
        let features = self.pair.forward(&d, w, key, mode)?;
        self.heads(&features, key, floor, mode)
    }

    /// The basis and range heads on the per control point features (B, K, 64).
    pub fn range_scale(&self) -> f64 {
        f64::from_bits(self.range_scale.load(std::sync::atomic::Ordering::Relaxed))
    }

    pub fn set_range_scale(&self, scale: f64) {
        self.range_scale.store(scale.to_bits(), std::sync::atomic::Ordering::Relaxed);
    }

    pub fn layout(&self) -> HandleLayout {
        use std::sync::atomic::Ordering::Relaxed;
        HandleLayout {
            mirror: self.mirror.load(Relaxed),
            balanced_ranges: self.balanced_ranges.load(Relaxed),
            floor: self.floor.load(Relaxed),
        }
    }

    pub fn set_layout(&self, layout: HandleLayout) {
        use std::sync::atomic::Ordering::Relaxed;
        self.mirror.store(layout.mirror, Relaxed);
        self.balanced_ranges.store(layout.balanced_ranges, Relaxed);
        self.floor.store(layout.floor, Relaxed);
    }

    /// `floor`: Q^T per shape, applied when the layout keeps the floor (required then).
    pub fn heads(&self, features: &Tensor, key: &Tensor, floor: Option<&Tensor>, mode: Mode) -> Result<MetaHandles> {
        let (b, k, f) = features.dims3()?;
        let m = self.handles;
        let x = Tensor::cat(&[features, key], 2)?.reshape((b * k, f + 3))?;
        // conv33's channel d * m + j of point k is coordinate d of handle j (the authors'
        // view(B, 3K, m)).
        let raw = self.basis_mlp.forward(&x, mode)?.reshape((b, k, 3, m))?.permute((0, 3, 1, 2))?;
        let layout = self.layout();
        let raw = if layout.mirror { handle_layout::symmetrize(&raw, key)? } else { raw };
        let raw = match (layout.floor, floor) {
            (false, _) => raw,
            (true, Some(q_t)) => handle_layout::keep_floor(&raw, q_t)?,
            (true, None) => return Err(Error::Network("the handles keep the floor: give the floor projectors".into())),
        };
        let handles = l2_normalize_last(&raw.reshape((b, m, k * 3))?)?.reshape((b, m, k, 3))?;
        let r_in = Tensor::cat(&[&over_handles(features, m)?, &over_handles(key, m)?, &handles], 3)?
            .reshape((b * m * k, f + 6))?;
        let r = max_middle(&self.range_mlp.forward(&r_in, mode)?.reshape((b * m, k, 2))?)?.reshape((b, m, 2))?;
        let r = (r * self.range_scale())?;
        let ranges = if layout.balanced_ranges {
            handle_layout::balanced_ranges(&r)?
        } else {
            Tensor::cat(&[&r.narrow(2, 0, 1)?.neg()?, &r.narrow(2, 1, 1)?], 2)?
        };
        Ok(MetaHandles { features: features.clone(), handles, ranges })
    }
}

/// Broadcast per control point channels (B, K, w) over the m handles: (B, m, K, w).
pub fn over_handles(t: &Tensor, m: usize) -> Result<Tensor> {
    let (b, k, w) = t.dims3()?;
    Ok(t.unsqueeze(1)?.broadcast_as((b, m, k, w))?)
}

/// Sum of a over the handles: (B, m) x (B, m, K, 3) -> (B, K, 3).
pub fn combine(a: &Tensor, handles: &Tensor) -> Result<Tensor> {
    let (b, m, k, _) = handles.dims4()?;
    Ok(a.reshape((b, 1, m))?.matmul(&handles.reshape((b, m, k * 3))?.contiguous()?)?.reshape((b, k, 3))?)
}
