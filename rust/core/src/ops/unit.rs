//! The authors' unit in training mode as one op: kernel-1 conv (x W^T + b), BatchNorm on batch
//! statistics, then an optional ReLU. Written with candle's ops the unit is five graph nodes
//! (transpose, matmul, bias broadcast, BatchNorm, ReLU), and candle's backward pass allocates a
//! zero tensor at every node and adds into it, reduces the bias gradient over the strided row
//! axis and builds the ReLU's mask in four passes: a dozen passes over the (rows x out)
//! activations. Here the backward pass is one masked BatchNorm pass, a column sum and two gemms,
//! with the same mathematics.

use super::batch_norm::{self, Activation, Moments};
use super::f32_op3::F32Op3;
use super::gemm::{self, Mat};
use super::simd::wide;
use crate::{Error, Result};
use candle_core::Shape;
use rayon::prelude::*;
use std::sync::Mutex;

/// Inputs: x (rows, in), the conv's weight (out, in), and [bias | gamma | beta] (3 out).
pub struct UnitTrainOp {
    pub moments: Moments,
    pub activation: Activation,
    /// BatchNorm's epsilon.
    pub eps: f64,
    /// The conv's output x W^T + b of the forward pass: the BatchNorm's input, which its
    /// backward pass needs (and the ReLU's mask, where it clips).
    conv_out: Mutex<Option<Vec<f32>>>,
}

impl UnitTrainOp {
    pub fn new(moments: Moments, activation: Activation, eps: f64) -> UnitTrainOp {
        UnitTrainOp { moments, activation, eps, conv_out: Mutex::new(None) }
    }
}

impl F32Op3 for UnitTrainOp {
    const NAME: &'static str = "metahandles-unit-train";
    const INPUTS: [&'static str; 3] = ["input", "weight", "parameters"];

    fn forward(&self, [x, w, p]: [&[f32]; 3], [xs, ws, _]: [&Shape; 3]) -> Result<(Vec<f32>, Shape)> {
        let (rows, cin) = xs.dims2()?;
        let (cout, win) = ws.dims2()?;
        if win != cin || p.len() != 3 * cout || rows == 0 {
            return Err(Error::Network(format!(
                "unit: {rows} x {cin} input, {cout} x {win} weight, {} parameters",
                p.len()
            )));
        }
        let (bias, gamma, beta) = (&p[..cout], &p[cout..2 * cout], &p[2 * cout..]);
        let v = conv(x, w, bias, rows, cin)?;
        let (y, mean, var) = batch_norm::normalize(&v, cout, gamma, beta, self.activation, self.eps);
        batch_norm::keep(&self.moments, mean, var)?;
        *self.conv_out.lock().map_err(|_| poisoned())? = Some(v);
        Ok((y, Shape::from((rows, cout))))
    }

    fn backward(&self, [x, w, p]: [&[f32]; 3], [xs, ws, _]: [&Shape; 3], g: &[f32]) -> Result<[Vec<f32>; 3]> {
        let (rows, cin) = xs.dims2()?;
        let cout = ws.dims2()?.0;
        let saved = self.conv_out.lock().map_err(|_| poisoned())?;
        let v = saved.as_ref().ok_or_else(|| Error::Network("unit: backward before forward".into()))?;
        let (mean, var) = batch_norm::kept(&self.moments)?;
        let (gamma, beta) = (&p[cout..2 * cout], &p[2 * cout..]);
        let bn = batch_norm::normalize_backward(v, g, cout, gamma, beta, &mean, &var, self.activation, self.eps);
        drop(saved);
        let dv = bn.dx;
        // dW = dv^T x (out x in), dx = dv W (rows x in)
        let mut dw = vec![0.0f32; cout * cin];
        gemm::matmul(
            &mut dw,
            cout,
            cin,
            rows,
            Mat::transposed(&dv, cout),
            Mat::rows(x, cin),
            false,
            gemm::all_threads(),
        )?;
        let mut dx = vec![0.0f32; rows * cin];
        gemm::matmul(&mut dx, rows, cin, cout, Mat::rows(&dv, cout), Mat::rows(w, cin), false, gemm::all_threads())?;
        let mut dp = Vec::with_capacity(3 * cout);
        dp.extend(bn.dx_sums);
        dp.extend(bn.dgamma);
        dp.extend(bn.dbeta);
        Ok([dx, dw, dp])
    }
}

/// The kernel-1 conv: x (rows x cin) W^T + bias, W (bias.len() x cin).
pub(crate) fn conv(x: &[f32], w: &[f32], bias: &[f32], rows: usize, cin: usize) -> Result<Vec<f32>> {
    let cout = bias.len();
    let mut v = vec![0.0f32; rows * cout];
    gemm::matmul(&mut v, rows, cout, cin, Mat::rows(x, cin), Mat::transposed(w, cin), false, gemm::all_threads())?;
    v.par_chunks_mut(cout).for_each(|row| wide(|| row.iter_mut().zip(bias).for_each(|(y, b)| *y += b)));
    Ok(v)
}

fn poisoned() -> Error {
    Error::Network("unit state poisoned".into())
}
