//! The PointNet encoder as the authors use it: no input or feature transform (their STN3d and
//! STNkd are built but never called, so they are not built here), 3 -> 64 -> 128 -> 128 -> 512
//! -> 1024, the last with BN and no ReLU, max over the points. The per-point feature is
//! [xyz, global, out1..out5] = 2883 channels; MetaHandleNet consumes it factored (it never
//! tiles the 1024 global channels over the points), so the encoder returns the pieces.

use super::layers::{Mode, Unit};
use super::param_store::ParamStore;
use crate::Result;
use candle_core::Tensor;

pub const GLOBAL_FEATURES: usize = 1024;
const WIDTHS: [usize; 6] = [3, 64, 128, 128, 512, 1024];
/// Channels of the per-point feature: xyz, global, out1..out5.
pub const POINT_FEATURES: usize = 3 + GLOBAL_FEATURES + 64 + 128 + 128 + 512 + 1024;

pub struct PointNet {
    pub units: Vec<Unit>,
}

pub struct PointFeatures {
    /// Per point, rows b * N + n: xyz (3), then out1..out4.
    pub layers: Vec<Tensor>,
    /// out5 (rows, 1024) times the projection `forward` was given: the one per-point use of
    /// out5 (MetaHandleNet's conv11 columns that see it), so out5 itself is never kept.
    pub last_projected: Tensor,
    /// (B, 1024).
    pub global: Tensor,
}

impl PointNet {
    pub fn new(store: &mut ParamStore) -> Result<PointNet> {
        let units = (0..5)
            .map(|i| {
                let (conv, bn) = (format!("pointnet.conv{}", i + 1), format!("pointnet.bn{}", i + 1));
                Unit::new(store, &conv, Some(&bn), WIDTHS[i], WIDTHS[i + 1], i < 4)
            })
            .collect::<Result<_>>()?;
        Ok(PointNet { units })
    }

    /// points (B, N, 3); `projection` (q, 1024) is applied to out5.
    pub fn forward(&self, points: &Tensor, projection: &Tensor, mode: Mode) -> Result<PointFeatures> {
        let (b, n, _) = points.dims3()?;
        let mut layers = vec![points.reshape((b * n, 3))?];
        for u in &self.units[..4] {
            let h = u.forward(&layers[layers.len() - 1], mode)?;
            layers.push(h);
        }
        let (global, projected) = self.units[4].forward_max(&layers[4], b, Some(projection), mode)?;
        let last_projected = projected.ok_or_else(|| crate::Error::Network("out5 was not projected".into()))?;
        Ok(PointFeatures { layers, last_projected, global })
    }

    /// The global feature alone (B, 1024), for the target.
    pub fn global(&self, points: &Tensor, mode: Mode) -> Result<Tensor> {
        let (b, n, _) = points.dims3()?;
        let mut h = points.reshape((b * n, 3))?;
        for u in &self.units[..4] {
            h = u.forward(&h, mode)?;
        }
        Ok(self.units[4].forward_max(&h, b, None, mode)?.0)
    }

    pub fn set_momentum(&self, m: f64) {
        self.units.iter().for_each(|u| u.set_momentum(m));
    }
}
