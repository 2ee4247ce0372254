//! MetaHandleNet's pair block as a layer: conv21 -> BN21 -> ReLU -> conv22 -> BN22 over every
//! (control point, surface point) pair, max-pooled over the surface points. Its parameters
//! live here; the computation is one fused op (`ops::pair`), which never builds the pairs.

use super::layers::{BatchNorm, Linear, Mode, BN_EPS};
use super::param_store::ParamStore;
use crate::ops::pair::{pair_block, PairMoments};
use crate::{Error, Result};
use candle_core::Tensor;

/// Channels of the point features D and of both pair layers.
pub const PAIR_FEATURES: usize = 64;

pub struct PairBlock {
    pub conv21: Linear,
    pub bn21: BatchNorm,
    pub conv22: Linear,
    pub bn22: BatchNorm,
}

impl PairBlock {
    pub fn new(store: &mut ParamStore) -> Result<PairBlock> {
        let f = PAIR_FEATURES;
        Ok(PairBlock {
            conv21: Linear::new(store, "conv21", f + 4, f, true)?,
            bn21: BatchNorm::new(store, "bn21", f)?,
            conv22: Linear::new(store, "conv22", f, f, true)?,
            bn22: BatchNorm::new(store, "bn22", f)?,
        })
    }

    pub fn set_momentum(&self, m: f64) {
        self.bn21.set_momentum(m);
        self.bn22.set_momentum(m);
    }

    /// The two factored terms of conv21: U = W_D D (B, N, 64), V = W_c c + b (B, K, 64).
    fn factored(&self, d: &Tensor, key: &Tensor) -> Result<(Tensor, Tensor)> {
        let f = PAIR_FEATURES;
        let (b, n, _) = d.dims3()?;
        let k = key.dim(1)?;
        let u = d.reshape((b * n, f))?.matmul(&self.conv21.columns(0, f)?.t()?)?.reshape((b, n, f))?;
        let mut v = key.reshape((b * k, 3))?.matmul(&self.conv21.columns(f + 1, 3)?.t()?)?;
        if let Some(bias) = &self.conv21.bias {
            v = v.broadcast_add(bias)?;
        }
        Ok((u, v.reshape((b, k, f))?))
    }

    /// D (B, N, 64), w (B, N, K), control points (B, K, 3) -> per control point features (B, K, 64).
    pub fn forward(&self, d: &Tensor, w: &Tensor, key: &Tensor, mode: Mode) -> Result<Tensor> {
        self.run(d, w, key, mode, true)
    }

    /// Eval mode outside the graph (inference): no gradient, so the forward pass need not
    /// record which rows the maxima came from.
    pub fn forward_detached(&self, d: &Tensor, w: &Tensor, key: &Tensor) -> Result<Tensor> {
        self.run(d, w, key, Mode::Eval, false)
    }

    fn run(&self, d: &Tensor, w: &Tensor, key: &Tensor, mode: Mode, graph: bool) -> Result<Tensor> {
        let (b, n, k) = w.dims3()?;
        if d.dims3()? != (b, n, PAIR_FEATURES) || key.dims3()? != (b, k, 3) {
            return Err(Error::Network(format!(
                "pair block: D {:?}, w {:?}, control points {:?} do not agree",
                d.dims(),
                w.dims(),
                key.dims()
            )));
        }
        let (u, v) = self.factored(d, key)?;
        let mut packed = Tensor::cat(
            &[
                &self.conv21.columns(PAIR_FEATURES, 1)?.flatten_all()?,
                self.bn21.weight.as_tensor(),
                self.bn21.bias.as_tensor(),
                &self.conv22.weight.flatten_all()?,
                self.conv22.bias.as_ref().ok_or_else(|| Error::Network("conv22 has no bias".into()))?.as_tensor(),
                self.bn22.weight.as_tensor(),
                self.bn22.bias.as_tensor(),
            ],
            0,
        )?;
        let (u, v) = if graph { (u, v) } else { (u.detach(), v.detach()) };
        if !graph {
            packed = packed.detach();
        }
        let running = match mode {
            Mode::Train => None,
            Mode::Eval => Some(PairMoments {
                mean1: self.bn21.running_mean.as_tensor().to_vec1()?,
                var1: self.bn21.running_var.as_tensor().to_vec1()?,
                mean2: self.bn22.running_mean.as_tensor().to_vec1()?,
                var2: self.bn22.running_var.as_tensor().to_vec1()?,
            }),
        };
        let (out, moments) = pair_block(&u, &v, &packed, w, running, graph, BN_EPS)?;
        if let Some(s) = moments {
            let dev = out.device();
            let count = b * k * n;
            self.bn21.update_running(
                &Tensor::new(s.mean1.as_slice(), dev)?,
                &Tensor::new(s.var1.as_slice(), dev)?,
                count,
            )?;
            self.bn22.update_running(
                &Tensor::new(s.mean2.as_slice(), dev)?,
                &Tensor::new(s.var2.as_slice(), dev)?,
                count,
            )?;
        }
        Ok(out)
    }
}
