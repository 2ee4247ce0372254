//! The building blocks: a kernel-1 convolution as a matmul, BatchNorm with train and eval modes
//! and a settable momentum, and the authors' conv -> BN -> ReLU unit.

use super::param_store::{Kind, ParamStore};
pub use crate::ops::batch_norm::Activation;
use crate::ops::batch_norm::{BnTrainOp, Moments};
use crate::ops::f32_op3;
use crate::ops::max_pool::max_middle;
use crate::ops::unit::UnitTrainOp;
use crate::ops::unit_max::UnitMaxOp;
use crate::Result;
use candle_core::{Tensor, Var, D};
use std::sync::atomic::{AtomicU64, Ordering};

/// Training mode normalizes by batch statistics and updates the running ones; eval mode uses
/// the running statistics (an affine map, deterministic).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Train,
    Eval,
}

pub const BN_EPS: f64 = 1e-5;
pub const BN_MOMENTUM: f64 = 0.1;

/// A kernel-1 Conv1d (or a Linear): weight (out, in), bias (out).
pub struct Linear {
    pub weight: Var,
    pub bias: Option<Var>,
}

impl Linear {
    pub fn new(store: &mut ParamStore, name: &str, cin: usize, cout: usize, bias: bool) -> Result<Linear> {
        let weight = store.uniform(&format!("{name}.weight"), &[cout, cin], cin)?;
        let bias = if bias { Some(store.uniform(&format!("{name}.bias"), &[cout], cin)?) } else { None };
        Ok(Linear { weight, bias })
    }

    pub fn out_dim(&self) -> usize {
        self.weight.dims()[0]
    }

    /// x (rows, in) -> (rows, out).
    pub fn forward(&self, x: &Tensor) -> Result<Tensor> {
        let y = x.matmul(&self.weight.t()?)?;
        Ok(match &self.bias {
            Some(b) => y.broadcast_add(b)?,
            None => y,
        })
    }

    /// Columns [start, start + len) of the weight: the part of the layer that sees those input
    /// channels (for factoring a layer over a concatenation).
    pub fn columns(&self, start: usize, len: usize) -> Result<Tensor> {
        Ok(self.weight.narrow(1, start, len)?)
    }
}

/// BatchNorm over the rows of (rows, channels), PyTorch semantics: biased variance to normalize,
/// unbiased variance into the running average.
pub struct BatchNorm {
    pub weight: Var,
    pub bias: Var,
    pub running_mean: Var,
    pub running_var: Var,
    /// f64 bits; atomic so that a network can be shared across threads (Python releases the GIL).
    momentum: AtomicU64,
}

impl BatchNorm {
    pub fn new(store: &mut ParamStore, name: &str, channels: usize) -> Result<BatchNorm> {
        Ok(BatchNorm {
            weight: store.constant(&format!("{name}.weight"), channels, 1.0, Kind::Parameter)?,
            bias: store.constant(&format!("{name}.bias"), channels, 0.0, Kind::Parameter)?,
            running_mean: store.constant(&format!("{name}.running_mean"), channels, 0.0, Kind::Buffer)?,
            running_var: store.constant(&format!("{name}.running_var"), channels, 1.0, Kind::Buffer)?,
            momentum: AtomicU64::new(BN_MOMENTUM.to_bits()),
        })
    }

    /// The authors halve the momentum every 5 epochs (floor 0.01).
    pub fn set_momentum(&self, m: f64) {
        self.momentum.store(m.to_bits(), Ordering::Relaxed);
    }

    pub fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        self.forward_then(x, mode, Activation::Identity)
    }

    /// BatchNorm, then `activation` (in training mode both in one op).
    pub fn forward_then(&self, x: &Tensor, mode: Mode, activation: Activation) -> Result<Tensor> {
        match mode {
            Mode::Eval => {
                activation.on(&self.forward_with(x, self.running_mean.as_tensor(), self.running_var.as_tensor())?)
            }
            Mode::Train => {
                let moments: Moments = Default::default();
                let op = BnTrainOp { moments: moments.clone(), activation, eps: BN_EPS };
                let y = f32_op3::apply(op, x, self.weight.as_tensor(), self.bias.as_tensor())?;
                self.update_from(&moments, x.dim(0)?, x.device())?;
                Ok(y)
            }
        }
    }

    /// The running update from the batch statistics a training op kept.
    fn update_from(&self, moments: &Moments, count: usize, dev: &candle_core::Device) -> Result<()> {
        let guard = moments.lock().map_err(|_| crate::Error::Network("batch norm state poisoned".into()))?;
        if let Some((mean, var)) = guard.as_ref() {
            self.update_running(&Tensor::new(mean.as_slice(), dev)?, &Tensor::new(var.as_slice(), dev)?, count)?;
        }
        Ok(())
    }

    /// Normalization by given statistics, written with candle's ops (eval mode; and the
    /// reference the fused training op is tested against).
    pub fn forward_with(&self, x: &Tensor, mean: &Tensor, var: &Tensor) -> Result<Tensor> {
        let scale = (var + BN_EPS)?.sqrt()?.recip()?.mul(self.weight.as_tensor())?;
        Ok(x.broadcast_sub(mean)?.broadcast_mul(&scale)?.broadcast_add(&self.bias)?)
    }

    /// Running update from batch statistics over `count` elements (biased variance given).
    pub fn update_running(&self, mean: &Tensor, var: &Tensor, count: usize) -> Result<()> {
        let m = f64::from_bits(self.momentum.load(Ordering::Relaxed));
        let unbiased = (var * (count as f64 / (count.max(2) - 1) as f64))?;
        self.running_mean.set(&((self.running_mean.as_tensor() * (1.0 - m))? + (mean * m)?)?)?;
        self.running_var.set(&((self.running_var.as_tensor() * (1.0 - m))? + (unbiased * m)?)?)?;
        Ok(())
    }

    /// Eval mode as y = x * scale + shift, per channel.
    pub fn eval_affine(&self) -> Result<(Vec<f32>, Vec<f32>)> {
        let g = self.weight.as_tensor().to_vec1::<f32>()?;
        let b = self.bias.as_tensor().to_vec1::<f32>()?;
        let rm = self.running_mean.as_tensor().to_vec1::<f32>()?;
        let rv = self.running_var.as_tensor().to_vec1::<f32>()?;
        let scale: Vec<f32> = g.iter().zip(&rv).map(|(g, v)| g / (v + BN_EPS as f32).sqrt()).collect();
        let shift = b.iter().zip(&rm).zip(&scale).map(|((b, m), s)| b - m * s).collect();
        Ok((scale, shift))
    }
}

/// The authors' unit: kernel-1 conv, then optionally BatchNorm, then optionally ReLU.
pub struct Unit {
    pub conv: Linear,
    pub bn: Option<BatchNorm>,
    pub relu: bool,
}

impl Unit {
    /// conv `name`, BatchNorm `bn_name` when given.
    pub fn new(
        store: &mut ParamStore,
        name: &str,
        bn_name: Option<&str>,
        cin: usize,
        cout: usize,
        relu: bool,
    ) -> Result<Unit> {
        let conv = Linear::new(store, name, cin, cout, true)?;
        let bn = bn_name.map(|b| BatchNorm::new(store, b, cout)).transpose()?;
        Ok(Unit { conv, bn, relu })
    }

    pub fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        match (&self.bn, &self.conv.bias, mode) {
            // the whole unit as one op (ops/unit.rs)
            (Some(bn), Some(bias), Mode::Train) => {
                let moments: Moments = Default::default();
                let op = UnitTrainOp::new(moments.clone(), Activation::relu_if(self.relu), BN_EPS);
                let packed = Tensor::cat(&[bias.as_tensor(), bn.weight.as_tensor(), bn.bias.as_tensor()], 0)?;
                let y = f32_op3::apply(op, x, self.conv.weight.as_tensor(), &packed)?;
                bn.update_from(&moments, x.dim(0)?, x.device())?;
                Ok(y)
            }
            _ => self.after_conv(&self.conv.forward(x)?, mode),
        }
    }

    /// The unit's output y on `shapes` shapes' rows (x: shapes * n rows), reduced to what the
    /// encoder uses: the max over each shape's rows (shapes, out), and with a projection P
    /// (q, out) also y P^T (rows, q). In training, a unit without ReLU runs as one op that never
    /// keeps y (ops/unit_max.rs).
    pub fn forward_max(
        &self,
        x: &Tensor,
        shapes: usize,
        projection: Option<&Tensor>,
        mode: Mode,
    ) -> Result<(Tensor, Option<Tensor>)> {
        match (&self.bn, &self.conv.bias, mode, self.relu) {
            (Some(bn), Some(bias), Mode::Train, false) => {
                let moments: Moments = Default::default();
                let op = UnitMaxOp::new(moments.clone(), shapes, BN_EPS);
                let mut parts =
                    vec![bias.as_tensor().clone(), bn.weight.as_tensor().clone(), bn.bias.as_tensor().clone()];
                parts.extend(projection.map(|p| p.flatten_all()).transpose()?);
                let out = f32_op3::apply(op, x, self.conv.weight.as_tensor(), &Tensor::cat(&parts, 0)?)?;
                bn.update_from(&moments, x.dim(0)?, x.device())?;
                let cout = self.conv.weight.dim(0)?;
                match projection {
                    None => Ok((out, None)),
                    Some(p) => {
                        let global = out.narrow(0, 0, shapes * cout)?.reshape((shapes, cout))?;
                        let rows = x.dim(0)?;
                        let q = p.dim(0)?;
                        Ok((global, Some(out.narrow(0, shapes * cout, rows * q)?.reshape((rows, q))?)))
                    }
                }
            }
            _ => {
                let y = self.forward(x, mode)?;
                let (rows, out) = y.dims2()?;
                let global = max_middle(&y.reshape((shapes, rows / shapes.max(1), out))?)?;
                Ok((global, projection.map(|p| y.matmul(&p.t()?)).transpose()?))
            }
        }
    }

    /// BN and ReLU on an already computed conv output (for factored first layers).
    pub fn after_conv(&self, y: &Tensor, mode: Mode) -> Result<Tensor> {
        match &self.bn {
            Some(bn) => bn.forward_then(y, mode, Activation::relu_if(self.relu)),
            None => Activation::relu_if(self.relu).on(y),
        }
    }

    pub fn set_momentum(&self, m: f64) {
        if let Some(bn) = &self.bn {
            bn.set_momentum(m);
        }
    }
}

/// How the last unit of an MLP ends (the others are all conv, BatchNorm, ReLU).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LastUnit {
    BatchNormRelu,
    BatchNorm,
    /// The conv alone: an output layer.
    Linear,
}

/// A chain of units.
pub struct Mlp(pub Vec<Unit>);

impl Mlp {
    /// Units from `widths[i]` to `widths[i + 1]`, named as the authors name them: block 4 has
    /// conv41, conv42, ... with BatchNorms bn41, bn42, ...
    pub fn new(store: &mut ParamStore, block: usize, widths: &[usize], last: LastUnit) -> Result<Mlp> {
        let count = widths.len().saturating_sub(1);
        let units = (0..count)
            .map(|i| {
                let end = if i + 1 == count { last } else { LastUnit::BatchNormRelu };
                let bn = format!("bn{block}{}", i + 1);
                let bn = (end != LastUnit::Linear).then_some(bn.as_str());
                let relu = end == LastUnit::BatchNormRelu;
                Unit::new(store, &format!("conv{block}{}", i + 1), bn, widths[i], widths[i + 1], relu)
            })
            .collect::<Result<_>>()?;
        Ok(Mlp(units))
    }

    pub fn forward(&self, x: &Tensor, mode: Mode) -> Result<Tensor> {
        self.0.iter().try_fold(x.clone(), |h, u| u.forward(&h, mode))
    }

    /// All units but the first, after the first's conv output `y` was computed by the caller.
    pub fn forward_from_first_conv(&self, y: &Tensor, mode: Mode) -> Result<Tensor> {
        let (first, rest) = self.0.split_first().ok_or_else(|| crate::Error::Network("empty MLP".into()))?;
        let h = first.after_conv(y, mode)?;
        rest.iter().try_fold(h, |h, u| u.forward(&h, mode))
    }

    pub fn set_momentum(&self, m: f64) {
        self.0.iter().for_each(|u| u.set_momentum(m));
    }
}

/// Row-wise L2 normalisation of the last dimension, no epsilon (as the authors).
pub fn l2_normalize_last(x: &Tensor) -> Result<Tensor> {
    let norm = x.sqr()?.sum_keepdim(D::Minus1)?.sqrt()?;
    Ok(x.broadcast_div(&norm)?)
}
