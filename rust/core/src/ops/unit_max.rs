//! PointNet's last unit when only its global feature is used (the target's encoder): kernel-1
//! conv, BatchNorm on batch statistics (no ReLU), max over each shape's rows, as one op that
//! never keeps the (rows x 1024) activations.
//!
//! The BatchNorm is a per-channel affine map, so each shape's max is the affine image of the
//! conv's max (or, for a negative scale, min), and the forward pass keeps only those rows. The
//! backward pass uses that the upstream gradient reaches one row per (shape, channel): through
//! the batch statistics the conv output's gradient is that sparse part plus a dense part affine
//! in the conv's output, dv_nc = alpha_c + beta_c (x_n - mean x) . W_c. So with the centered
//! input Xc and its Gram matrix C = Xc^T Xc (in x in),
//!   dW = diag(beta) W C + rows alpha_c mean(x)^T + the sparse rows,
//!   dX = Xc (W^T diag(beta) W) + alpha^T W + the sparse rows,
//! two gemms over the rows of the input width instead of two of the output width (1024 -> 512).
//! Centering keeps the large mean of the ReLU'd input out of the cancellations. Ties for a max
//! go to the first row (PyTorch's rule).

use super::batch_norm::{self, Moments};
use super::f32_op3::F32Op3;
use super::gemm::{self, Mat};
use crate::nets::model::layers::BN_EPS;
use crate::{Error, Result};
use candle_core::Shape;
use rayon::prelude::*;
use std::sync::Mutex;

/// Inputs: x (shapes * rows, in), the conv's weight (out, in), and [bias | gamma | beta] (3 out).
pub struct UnitMaxOp {
    pub moments: Moments,
    pub shapes: usize,
    saved: Mutex<Option<Picked>>,
}

/// What the forward pass keeps: per (shape, channel) the row of the max and its normalized
/// value.
struct Picked {
    rows: Vec<usize>,
    xhat: Vec<f32>,
}

impl UnitMaxOp {
    pub fn new(moments: Moments, shapes: usize) -> UnitMaxOp {
        UnitMaxOp { moments, shapes, saved: Mutex::new(None) }
    }
}

fn threads() -> usize {
    rayon::current_num_threads()
}

fn inv_std(var: &[f32]) -> Vec<f32> {
    var.iter().map(|&v| (1.0 / (v as f64 + BN_EPS).sqrt()) as f32).collect()
}

/// Per column of x (rows x c): the mean, from f64 sums.
fn column_means(x: &[f32], c: usize) -> Vec<f32> {
    let rows = (x.len() / c) as f64;
    let sums = batch_norm::column_sums(x, c, |_, row, acc| {
        acc.iter_mut().zip(row).for_each(|(s, &v)| *s += v as f64);
    });
    sums[..c].iter().map(|s| (s / rows) as f32).collect()
}

impl F32Op3 for UnitMaxOp {
    const NAME: &'static str = "metahandles-unit-max-train";
    const INPUTS: [&'static str; 3] = ["input", "weight", "parameters"];

    fn forward(&self, [x, w, p]: [&[f32]; 3], [xs, ws, _]: [&Shape; 3]) -> Result<(Vec<f32>, Shape)> {
        let (rows, cin) = xs.dims2()?;
        let (cout, win) = ws.dims2()?;
        let b = self.shapes;
        if win != cin || p.len() != 3 * cout || rows == 0 || b == 0 || rows % b != 0 {
            return Err(Error::Network(format!(
                "unit max: {rows} x {cin} input over {b} shapes, {cout} x {win} weight, {} parameters",
                p.len()
            )));
        }
        let (bias, gamma, beta) = (&p[..cout], &p[cout..2 * cout], &p[2 * cout..]);
        let mut v = vec![0.0f32; rows * cout];
        gemm::matmul(&mut v, rows, cout, cin, Mat::rows(x, cin), Mat::transposed(w, cin), false, threads())?;
        for row in v.chunks_exact_mut(cout) {
            row.iter_mut().zip(bias).for_each(|(y, b)| *y += b);
        }
        let sums = batch_norm::column_sums(&v, cout, |_, row, acc| {
            let (s, s2) = acc.split_at_mut(cout);
            for ((s, s2), &v) in s.iter_mut().zip(s2).zip(row) {
                let v = v as f64;
                *s += v;
                *s2 += v * v;
            }
        });
        let n = rows as f64;
        let mean: Vec<f32> = (0..cout).map(|j| (sums[j] / n) as f32).collect();
        let var: Vec<f32> = (0..cout).map(|j| (sums[cout + j] / n - (sums[j] / n).powi(2)).max(0.0) as f32).collect();
        let inv = inv_std(&var);
        let scale: Vec<f32> = (0..cout).map(|j| gamma[j] * inv[j]).collect();
        let shift: Vec<f32> = (0..cout).map(|j| beta[j] - mean[j] * scale[j]).collect();
        // per shape: the first row of each channel's max (scale >= 0) or min (scale < 0)
        let per_shape = rows / b;
        let picked: Vec<Vec<usize>> = v
            .par_chunks(per_shape * cout)
            .enumerate()
            .map(|(s, block)| {
                let (mut best, mut held) = (vec![0usize; cout], block[..cout].to_vec());
                for (r, row) in block.chunks_exact(cout).enumerate().skip(1) {
                    for (((best, held), &v), &s) in best.iter_mut().zip(held.iter_mut()).zip(row).zip(&scale) {
                        if (s >= 0.0 && v > *held) || (s < 0.0 && v < *held) {
                            (*best, *held) = (r, v);
                        }
                    }
                }
                best.iter().map(|&r| s * per_shape + r).collect()
            })
            .collect();
        let rows_of: Vec<usize> = picked.into_iter().flatten().collect();
        let mut out = vec![0.0f32; b * cout];
        let mut xhat = vec![0.0f32; b * cout];
        for (i, &r) in rows_of.iter().enumerate() {
            let j = i % cout;
            let x = v[r * cout + j];
            out[i] = x * scale[j] + shift[j];
            xhat[i] = (x - mean[j]) * inv[j];
        }
        batch_norm::keep(&self.moments, mean, var)?;
        *self.saved.lock().map_err(|_| poisoned())? = Some(Picked { rows: rows_of, xhat });
        Ok((out, Shape::from((b, cout))))
    }

    fn backward(&self, [x, w, p]: [&[f32]; 3], [xs, ws, _]: [&Shape; 3], g: &[f32]) -> Result<[Vec<f32>; 3]> {
        let (rows, cin) = xs.dims2()?;
        let cout = ws.dims2()?.0;
        let saved = self.saved.lock().map_err(|_| poisoned())?;
        let picked = saved.as_ref().ok_or_else(|| Error::Network("unit max: backward before forward".into()))?;
        let (mean, var) = batch_norm::kept(&self.moments)?;
        let (bias, gamma) = (&p[..cout], &p[cout..2 * cout]);
        let inv = inv_std(&var);
        // BatchNorm's sums of g and g * xhat over the rows: g lives on the picked rows only
        let (mut sg, mut sgx) = (vec![0.0f64; cout], vec![0.0f64; cout]);
        for (i, &gi) in g.iter().enumerate() {
            sg[i % cout] += gi as f64;
            sgx[i % cout] += (gi * picked.xhat[i]) as f64;
        }
        let n = rows as f64;
        let k: Vec<f32> = (0..cout).map(|j| gamma[j] * inv[j]).collect();
        let x_mean = column_means(x, cin);
        let x_mean_w: Vec<f32> =
            w.chunks_exact(cin).map(|wr| wr.iter().zip(&x_mean).map(|(a, b)| a * b).sum()).collect();
        // the dense part of dv: alpha + beta (x - mean x) . W_c
        let beta: Vec<f32> = (0..cout).map(|j| -k[j] * inv[j] * (sgx[j] / n) as f32).collect();
        let alpha: Vec<f32> =
            (0..cout).map(|j| -k[j] * (sg[j] / n) as f32 + beta[j] * (x_mean_w[j] + bias[j] - mean[j])).collect();
        let mut xc = x.to_vec();
        xc.par_chunks_mut(cin).for_each(|row| row.iter_mut().zip(&x_mean).for_each(|(v, m)| *v -= m));
        let mut gram = vec![0.0f32; cin * cin];
        gemm::matmul(&mut gram, cin, cin, rows, Mat::transposed(&xc, cin), Mat::rows(&xc, cin), false, threads())?;
        // dW = diag(beta) W C + n alpha mean(x)^T + sparse
        let mut dw = vec![0.0f32; cout * cin];
        gemm::matmul(&mut dw, cout, cin, cin, Mat::rows(w, cin), Mat::rows(&gram, cin), false, threads())?;
        for (j, row) in dw.chunks_exact_mut(cin).enumerate() {
            let a = n as f32 * alpha[j];
            row.iter_mut().zip(&x_mean).for_each(|(d, m)| *d = *d * beta[j] + a * m);
        }
        // dX = Xc W^T diag(beta) W + alpha^T W + sparse
        let wb: Vec<f32> = w.chunks_exact(cin).zip(&beta).flat_map(|(r, &b)| r.iter().map(move |v| v * b)).collect();
        let mut m = vec![0.0f32; cin * cin];
        gemm::matmul(&mut m, cin, cin, cout, Mat::transposed(w, cin), Mat::rows(&wb, cin), false, threads())?;
        let mut dx = vec![0.0f32; rows * cin];
        gemm::matmul(&mut dx, rows, cin, cin, Mat::rows(&xc, cin), Mat::rows(&m, cin), false, threads())?;
        let mut aw = vec![0.0f32; cin];
        for (wr, &a) in w.chunks_exact(cin).zip(&alpha) {
            aw.iter_mut().zip(wr).for_each(|(s, v)| *s += a * v);
        }
        dx.par_chunks_mut(cin).for_each(|row| row.iter_mut().zip(&aw).for_each(|(d, a)| *d += a));
        // the sparse part: k_c g_bc at each picked row
        let mut dbias: Vec<f64> = (0..cout).map(|j| n * alpha[j] as f64).collect();
        for (i, &r) in picked.rows.iter().enumerate() {
            let j = i % cout;
            let s = k[j] * g[i];
            dbias[j] += s as f64;
            let (xr, wr) = (&x[r * cin..(r + 1) * cin], &w[j * cin..(j + 1) * cin]);
            dw[j * cin..(j + 1) * cin].iter_mut().zip(xr).for_each(|(d, v)| *d += s * v);
            dx[r * cin..(r + 1) * cin].iter_mut().zip(wr).for_each(|(d, v)| *d += s * v);
        }
        let mut dp = Vec::with_capacity(3 * cout);
        dp.extend(dbias.iter().map(|&s| s as f32));
        dp.extend(sgx.iter().map(|&s| s as f32));
        dp.extend(sg.iter().map(|&s| s as f32));
        Ok([dx, dw, dp])
    }
}

fn poisoned() -> Error {
    Error::Network("unit max state poisoned".into())
}
