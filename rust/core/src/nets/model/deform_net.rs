//! DeformNet: from the source's per control point features, both shapes' global features and
//! the meta-handles, a ratio r_j in [0, 1] per handle and the coefficient a_j = r_j L_j + (1 - r_j) R_j.

use super::layers::{LastUnit, Mlp, Mode};
use super::metahandle_net::{over_handles, MetaHandles};
use super::pair_block::PAIR_FEATURES;
use super::param_store::ParamStore;
use super::pointnet::GLOBAL_FEATURES;
use crate::ops::max_pool::max_middle;
use crate::Result;
use candle_core::Tensor;

pub struct DeformNet {
    pub key_mlp: Mlp,
    pub handle_mlp: Mlp,
    pub coef_mlp: Mlp,
}

impl DeformNet {
    pub fn new(store: &mut ParamStore) -> Result<DeformNet> {
        let f = PAIR_FEATURES;
        Ok(DeformNet {
            key_mlp: Mlp::new(store, 4, &[f + 2 * GLOBAL_FEATURES + 3, 256, 128, 128], LastUnit::BatchNormRelu)?,
            handle_mlp: Mlp::new(store, 5, &[128 + 6, 256, 128, 128], LastUnit::BatchNorm)?,
            coef_mlp: Mlp::new(store, 6, &[128 + 2, 64, 32, 1], LastUnit::Linear)?,
        })
    }

    pub fn set_momentum(&self, m: f64) {
        self.key_mlp.set_momentum(m);
        self.handle_mlp.set_momentum(m);
        self.coef_mlp.set_momentum(m);
    }

    /// The ratios r and the coefficients a, both (B, m). global_src, global_tar (B, 1024), key (B, K, 3).
    pub fn forward(
        &self,
        mh: &MetaHandles,
        global_src: &Tensor,
        global_tar: &Tensor,
        key: &Tensor,
        mode: Mode,
    ) -> Result<(Tensor, Tensor)> {
        let (b, m, k, _) = mh.handles.dims4()?;
        let f = mh.features.dim(2)?;
        // conv41 sees [f_k, g_src, g_tar, c_k]: the global piece is one matmul per shape, broadcast
        // over the control points, instead of tiling 2048 channels K times.
        let conv41 = &self.key_mlp.0[0].conv;
        let local = (mh.features.reshape((b * k, f))?.matmul(&conv41.columns(0, f)?.t()?)?
            + key.reshape((b * k, 3))?.matmul(&conv41.columns(f + 2 * GLOBAL_FEATURES, 3)?.t()?)?)?;
        let mut global =
            Tensor::cat(&[global_src, global_tar], 1)?.matmul(&conv41.columns(f, 2 * GLOBAL_FEATURES)?.t()?)?;
        if let Some(bias) = &conv41.bias {
            global = global.broadcast_add(bias)?;
        }
        let width = conv41.out_dim();
        let y = local.reshape((b, k, width))?.broadcast_add(&global.unsqueeze(1)?)?.reshape((b * k, width))?;
        let h = self.key_mlp.forward_from_first_conv(&y, mode)?.reshape((b, k, 128))?;
        let y =
            Tensor::cat(&[&over_handles(&h, m)?, &mh.handles, &over_handles(key, m)?], 3)?.reshape((b * m * k, 134))?;
        let g = max_middle(&self.handle_mlp.forward(&y, mode)?.reshape((b * m, k, 128))?)?.reshape((b, m, 128))?;
        let z = Tensor::cat(&[&g, &mh.ranges], 2)?.reshape((b * m, 130))?;
        let r = candle_nn::ops::sigmoid(&self.coef_mlp.forward(&z, mode)?)?.reshape((b, m))?;
        let lo = mh.ranges.narrow(2, 0, 1)?.squeeze(2)?;
        let hi = mh.ranges.narrow(2, 1, 1)?.squeeze(2)?;
        let a = ((&r * &lo)? + ((1.0 - &r)? * &hi)?)?;
        Ok((r, a))
    }
}
