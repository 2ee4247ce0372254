//! Training-mode BatchNorm over the rows of (rows, channels) as one custom op. Written with
//! candle's ops it is a dozen passes, reductions over the row axis (strided, slow in candle)
//! and as many temporaries, in both directions; here it is two parallel passes forward (moments,
//! normalize) and two backward (sums, gradient), with PyTorch's semantics: biased variance to
//! normalize, the gradient through the batch statistics.

use super::f32_op3::F32Op3;
use super::simd::wide;
use crate::{Error, Result};
use candle_core::{Shape, Tensor};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

const ROWS: usize = 256;

/// Batch mean and biased variance of the last forward pass (for the running update).
pub type Moments = Arc<Mutex<Option<(Vec<f32>, Vec<f32>)>>>;

/// BatchNorm on batch statistics (epsilon `eps` under the variance), followed by `activation`.
pub struct BnTrainOp {
    pub moments: Moments,
    pub activation: Activation,
    pub eps: f64,
}

/// What follows the normalization in the same op. Fusing it saves candle's passes in both
/// directions: its ReLU is a comparison, a mask and a product, and its LeakyReLU (a maximum plus
/// a scaled minimum) takes a dozen, two comparisons, casts and divisions among them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Activation {
    Identity,
    /// max(v, 0) (the authors' units).
    Relu,
    /// v where v >= 0, else slope v (the discriminator's).
    Leaky(f32),
}

impl Activation {
    pub fn relu_if(relu: bool) -> Activation {
        if relu {
            Activation::Relu
        } else {
            Activation::Identity
        }
    }

    /// The activation in candle's ops (eval mode, and outside the fused op).
    pub fn on(self, y: &Tensor) -> Result<Tensor> {
        Ok(match self {
            Activation::Identity => y.clone(),
            Activation::Relu => y.relu()?,
            Activation::Leaky(slope) => candle_nn::ops::leaky_relu(y, slope as f64)?,
        })
    }
}

/// Per channel sums of f(row values) over all rows, in f64: in parallel over fixed chunks of
/// rows, whose partial sums are then added in order, so the result does not depend on how
/// rayon split the work.
pub(crate) fn column_sums(x: &[f32], c: usize, f: impl Fn(usize, &[f32], &mut [f64]) + Sync) -> Vec<f64> {
    let partials: Vec<Vec<f64>> = x
        .par_chunks(ROWS * c)
        .enumerate()
        .map(|(i, chunk)| {
            wide(|| {
                let mut acc = vec![0.0f64; 2 * c];
                for (r, row) in chunk.chunks_exact(c).enumerate() {
                    f(i * ROWS + r, row, &mut acc);
                }
                acc
            })
        })
        .collect();
    in_order(partials, 2 * c)
}

/// The sum of equally long partial sums, added in their order.
fn in_order(partials: Vec<Vec<f64>>, len: usize) -> Vec<f64> {
    partials.into_iter().fold(vec![0.0f64; len], |mut a, b| {
        a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
        a
    })
}

pub(crate) fn inv_std(var: &[f32], eps: f64) -> Vec<f32> {
    var.iter().map(|&v| (1.0 / (v as f64 + eps).sqrt()) as f32).collect()
}

/// The normalization as a per channel affine map, y = x * scale + shift.
pub(crate) fn fold(gamma: &[f32], beta: &[f32], mean: &[f32], var: &[f32], eps: f64) -> (Vec<f32>, Vec<f32>) {
    let inv = inv_std(var, eps);
    let scale: Vec<f32> = (0..gamma.len()).map(|j| gamma[j] * inv[j]).collect();
    let shift = (0..gamma.len()).map(|j| beta[j] - mean[j] * scale[j]).collect();
    (scale, shift)
}

/// Batch mean and biased variance per column of x (rows x c), from f64 sums.
pub(crate) fn moments(x: &[f32], c: usize) -> (Vec<f32>, Vec<f32>) {
    let sums = column_sums(x, c, |_, row, acc| {
        let (s, s2) = acc.split_at_mut(c);
        for ((s, s2), &v) in s.iter_mut().zip(s2).zip(row) {
            let v = v as f64;
            *s += v;
            *s2 += v * v;
        }
    });
    let n = (x.len() / c) as f64;
    let mean = (0..c).map(|j| (sums[j] / n) as f32).collect();
    let var = (0..c).map(|j| (sums[c + j] / n - (sums[j] / n).powi(2)).max(0.0) as f32).collect();
    (mean, var)
}

/// Training BatchNorm of x (rows x c), then the activation: (y, batch mean, biased variance).
pub(crate) fn normalize(
    x: &[f32],
    c: usize,
    gamma: &[f32],
    beta: &[f32],
    activation: Activation,
    eps: f64,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let bn = (x, c, gamma, beta, eps);
    // one monomorphic loop per activation, so that each vectorizes
    match activation {
        Activation::Identity => normalize_then(bn, |v| v),
        Activation::Relu => normalize_then(bn, |v| v.max(0.0)),
        Activation::Leaky(slope) => normalize_then(bn, |v| if v >= 0.0 { v } else { slope * v }),
    }
}

fn normalize_then(
    (x, c, gamma, beta, eps): (&[f32], usize, &[f32], &[f32], f64),
    act: impl Fn(f32) -> f32 + Sync,
) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let rows = x.len() / c;
    let (mean, var) = moments(x, c);
    let (scale, shift) = fold(gamma, beta, &mean, &var, eps);
    let mut y = vec![0.0f32; rows * c];
    y.par_chunks_mut(ROWS * c).zip(x.par_chunks(ROWS * c)).for_each(|(yc, xc)| {
        wide(|| {
            for (yr, xr) in yc.chunks_exact_mut(c).zip(xc.chunks_exact(c)) {
                for (((y, &x), &scale), &shift) in yr.iter_mut().zip(xr).zip(&scale).zip(&shift) {
                    *y = act(x * scale + shift);
                }
            }
        })
    });
    (y, mean, var)
}

/// Gradients of `normalize` through the batch statistics, given its input x, the gradient g of
/// its output and the statistics it used. The activation's gradient is taken at the
/// normalized value, recomputed with the forward pass's arithmetic; ReLU and LeakyReLU pass
/// the gradient where it is at least 0 (candle's rule for ReLU).
#[allow(clippy::too_many_arguments)] // the forward pass's inputs and statistics
pub(crate) fn normalize_backward(
    x: &[f32],
    g: &[f32],
    c: usize,
    gamma: &[f32],
    beta: &[f32],
    mean: &[f32],
    var: &[f32],
    activation: Activation,
    eps: f64,
) -> BatchNormGrads {
    let bn = (x, g, c, gamma, beta, mean, var, eps);
    match activation {
        Activation::Identity => backward_through(bn, |_, g| g),
        Activation::Relu => backward_through(bn, |v, g| if v >= 0.0 { g } else { 0.0 }),
        Activation::Leaky(slope) => backward_through(bn, |v, g| if v >= 0.0 { g } else { slope * g }),
    }
}

type BackwardInputs<'a> = (&'a [f32], &'a [f32], usize, &'a [f32], &'a [f32], &'a [f32], &'a [f32], f64);

/// `normalize_backward` for the activation whose gradient, at pre-activation v for the
/// output's gradient g, is `grad(v, g)`.
fn backward_through(
    (x, g, c, gamma, beta, mean, var, eps): BackwardInputs,
    grad: impl Fn(f32, f32) -> f32 + Sync,
) -> BatchNormGrads {
    let rows = x.len() / c;
    let inv = inv_std(var, eps);
    let (scale, shift) = fold(gamma, beta, mean, var, eps);
    // Every per-channel slice is exactly c long, so the loops below index without bounds
    // checks and vectorize.
    let (mean, inv, gamma, scale, shift) = (&mean[..c], &inv[..c], &gamma[..c], &scale[..c], &shift[..c]);
    // sum g and sum g * xhat per channel, g taken through the activation
    let sums = column_sums(g, c, |r, g, acc| {
        let (xr, g) = (&x[r * c..(r + 1) * c], &g[..c]);
        let (sg, sgx) = acc.split_at_mut(c);
        let (sg, sgx) = (&mut sg[..c], &mut sgx[..c]);
        for j in 0..c {
            let gj = grad(xr[j] * scale[j] + shift[j], g[j]);
            let xh = (xr[j] - mean[j]) * inv[j];
            sg[j] += gj as f64;
            sgx[j] += (gj * xh) as f64;
        }
    });
    let n = rows as f64;
    let (mg, mgx): (Vec<f32>, Vec<f32>) =
        ((0..c).map(|j| (sums[j] / n) as f32).collect(), (0..c).map(|j| (sums[c + j] / n) as f32).collect());
    let mut dx = vec![0.0f32; rows * c];
    // the column sums of dx (a conv bias's gradient) in the same pass
    let partials: Vec<Vec<f64>> = dx
        .par_chunks_mut(ROWS * c)
        .zip(g.par_chunks(ROWS * c))
        .zip(x.par_chunks(ROWS * c))
        .map(|((dc, gc), xc)| {
            wide(|| {
                let mut acc = vec![0.0f64; c];
                let (mg, mgx, sum) = (&mg[..c], &mgx[..c], &mut acc[..c]);
                for ((dr, gr), xr) in dc.chunks_exact_mut(c).zip(gc.chunks_exact(c)).zip(xc.chunks_exact(c)) {
                    for j in 0..c {
                        let xh = (xr[j] - mean[j]) * inv[j];
                        let gj = grad(xr[j] * scale[j] + shift[j], gr[j]);
                        dr[j] = gamma[j] * inv[j] * (gj - mg[j] - xh * mgx[j]);
                        sum[j] += dr[j] as f64;
                    }
                }
                acc
            })
        })
        .collect();
    let dx_sums = in_order(partials, c).iter().map(|&s| s as f32).collect();
    let dgamma = (0..c).map(|j| sums[c + j] as f32).collect();
    let dbeta = (0..c).map(|j| sums[j] as f32).collect();
    BatchNormGrads { dx, dx_sums, dgamma, dbeta }
}

/// What `normalize_backward` gives: the input's gradient, its column sums, and the scale's
/// and shift's gradients.
pub(crate) struct BatchNormGrads {
    pub dx: Vec<f32>,
    pub dx_sums: Vec<f32>,
    pub dgamma: Vec<f32>,
    pub dbeta: Vec<f32>,
}

/// The batch statistics a forward pass kept, for its backward pass.
pub(crate) fn kept(moments: &Moments) -> Result<(Vec<f32>, Vec<f32>)> {
    let g = moments.lock().map_err(|_| Error::Network("batch norm state poisoned".into()))?;
    g.clone().ok_or_else(|| Error::Network("batch norm: backward before forward".into()))
}

/// Stores the batch statistics of a forward pass for the running update.
pub(crate) fn keep(moments: &Moments, mean: Vec<f32>, var: Vec<f32>) -> Result<()> {
    *moments.lock().map_err(|_| Error::Network("batch norm state poisoned".into()))? = Some((mean, var));
    Ok(())
}

impl F32Op3 for BnTrainOp {
    const NAME: &'static str = "metahandles-batch-norm-train";
    const INPUTS: [&'static str; 3] = ["input", "weight", "bias"];

    fn forward(&self, [x, gamma, beta]: [&[f32]; 3], [shape, _, _]: [&Shape; 3]) -> Result<(Vec<f32>, Shape)> {
        let (rows, c) = shape.dims2()?;
        if gamma.len() != c || beta.len() != c || rows == 0 {
            return Err(Error::Network(format!(
                "batch norm: {rows} x {c} input with {} weights and {} biases",
                gamma.len(),
                beta.len()
            )));
        }
        let (y, mean, var) = normalize(x, c, gamma, beta, self.activation, self.eps);
        keep(&self.moments, mean, var)?;
        Ok((y, shape.clone()))
    }

    fn backward(&self, [x, gamma, beta]: [&[f32]; 3], [shape, _, _]: [&Shape; 3], g: &[f32]) -> Result<[Vec<f32>; 3]> {
        let (mean, var) = kept(&self.moments)?;
        let grads = normalize_backward(x, g, shape.dims2()?.1, gamma, beta, &mean, &var, self.activation, self.eps);
        Ok([grads.dx, grads.dgamma, grads.dbeta])
    }
}
