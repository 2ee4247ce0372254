//! PointNet's last unit (kernel-1 conv, BatchNorm on batch statistics, no ReLU) fused with what
//! the networks do with its (rows x 1024) output: the max over each shape's rows (the global
//! feature), and for the source also its product with the conv11 columns that see it (the only
//! per-point use of it). The op never keeps the per-row output.
//!
//! The BatchNorm is affine per channel, so each shape's max is the affine image of the conv's
//! max (or, for a negative scale, min): the forward pass keeps one row per (shape, channel).
//! The product is x (W^T diag(k) P^T) plus a constant, over the centered input.
//!
//! Backward, the max's gradient sits on those rows and the product's gradient Gp reaches the
//! output as Gp P. Through the batch statistics the rest of the conv output's gradient is
//! affine in the conv output: dv_nc = k_c (Gp_n . P_c) + alpha_c + beta_c (x_n - mean x) . W_c
//! plus the sparse rows. With the centered input Xc, its Gram matrix C = Xc^T Xc and
//! H = Gp^T Xc,
//!   dW = diag(k) P^T H + diag(beta) W C + (column terms) + sparse rows,
//!   dX = Gp (P diag(k) W) + Xc (W^T diag(beta) W) + (row terms) + sparse rows,
//! gemms over the rows of the input width (512) and of P's 128 instead of the output's 1024.
//! Centering keeps the large mean of the ReLU'd input out of the cancellations. Ties for a max
//! go to the first row (PyTorch's rule).

use super::batch_norm::{self, inv_std, Moments};
use super::f32_op3::F32Op3;
use super::gemm::{self, Mat};
use super::simd::wide;
use super::unit;
use crate::{Error, Result};
use candle_core::Shape;
use rayon::prelude::*;
use std::sync::Mutex;

/// Inputs: x (shapes * rows, in), the conv's weight (out, in), and [bias | gamma | beta | P]
/// (3 out, then the projection P, q x out, q possibly 0). Output: the max (shapes, out) when
/// q = 0; else one vector [max (shapes x out) | x's projected output (rows x q)].
pub struct UnitMaxOp {
    pub moments: Moments,
    pub shapes: usize,
    /// BatchNorm's epsilon.
    pub eps: f64,
    saved: Mutex<Option<Saved>>,
}

/// What the forward pass keeps: per (shape, channel) the row of the max and its normalized
/// value; the input's column means and the centered input.
struct Saved {
    rows: Vec<usize>,
    xhat: Vec<f32>,
    x_mean: Vec<f32>,
    xc: Vec<f32>,
}

impl UnitMaxOp {
    pub fn new(moments: Moments, shapes: usize, eps: f64) -> UnitMaxOp {
        UnitMaxOp { moments, shapes, eps, saved: Mutex::new(None) }
    }
}

fn dot(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The parameters, split: bias, gamma, beta (out each) and P (q x out).
struct Params<'a> {
    bias: &'a [f32],
    gamma: &'a [f32],
    beta: &'a [f32],
    proj: &'a [f32],
    q: usize,
}

fn params(p: &[f32], cout: usize) -> Result<Params<'_>> {
    if cout == 0 || p.len() < 3 * cout || !(p.len() - 3 * cout).is_multiple_of(cout) {
        return Err(Error::Network(format!("unit max: {} parameters for {cout} channels", p.len())));
    }
    let (bias, r) = p.split_at(cout);
    let (gamma, r) = r.split_at(cout);
    let (beta, proj) = r.split_at(cout);
    Ok(Params { bias, gamma, beta, proj, q: proj.len() / cout })
}

impl F32Op3 for UnitMaxOp {
    const NAME: &'static str = "metahandles-unit-max-train";
    const INPUTS: [&'static str; 3] = ["input", "weight", "parameters"];

    fn forward(&self, [x, w, p]: [&[f32]; 3], [xs, ws, _]: [&Shape; 3]) -> Result<(Vec<f32>, Shape)> {
        let (rows, cin) = xs.dims2()?;
        let (cout, win) = ws.dims2()?;
        let b = self.shapes;
        if win != cin || rows == 0 || b == 0 || rows % b != 0 {
            return Err(Error::Network(format!(
                "unit max: {rows} x {cin} input over {b} shapes, {cout} x {win} weight"
            )));
        }
        let pr = params(p, cout)?;
        let v = unit::conv(x, w, pr.bias, rows, cin)?;
        let (mean, var) = batch_norm::moments(&v, cout);
        let inv = inv_std(&var, self.eps);
        let (scale, shift) = batch_norm::fold(pr.gamma, pr.beta, &mean, &var, self.eps);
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
        let mut out = vec![0.0f32; b * cout + rows * pr.q];
        let mut xhat = vec![0.0f32; b * cout];
        for (i, &r) in rows_of.iter().enumerate() {
            let j = i % cout;
            let x = v[r * cout + j];
            out[i] = x * scale[j] + shift[j];
            xhat[i] = (x - mean[j]) * inv[j];
        }
        drop(v);
        let x_mean = column_means(x, cin);
        let xc = centered(x, &x_mean);
        if pr.q > 0 {
            // out P^T = Xc (W^T diag(k) P^T) + P (k (mean x . W + bias - mean) + beta)
            let wk: Vec<f32> =
                w.chunks_exact(cin).zip(&scale).flat_map(|(r, &k)| r.iter().map(move |v| v * k)).collect();
            let qm = gemm::product(cin, pr.q, cout, Mat::transposed(&wk, cin), Mat::transposed(pr.proj, cout))?;
            let offset: Vec<f32> = (0..cout)
                .map(|j| scale[j] * (dot(&w[j * cin..(j + 1) * cin], &x_mean) + pr.bias[j] - mean[j]) + pr.beta[j])
                .collect();
            let c0: Vec<f32> = pr.proj.chunks_exact(cout).map(|pq| dot(pq, &offset)).collect();
            let projected = &mut out[b * cout..];
            for row in projected.chunks_exact_mut(pr.q) {
                row.copy_from_slice(&c0);
            }
            gemm::matmul(
                projected,
                rows,
                pr.q,
                cin,
                Mat::rows(&xc, cin),
                Mat::rows(&qm, pr.q),
                true,
                gemm::all_threads(),
            )?;
        }
        batch_norm::keep(&self.moments, mean, var)?;
        *self.saved.lock().map_err(|_| poisoned())? = Some(Saved { rows: rows_of, xhat, x_mean, xc });
        let shape = if pr.q == 0 { Shape::from((b, cout)) } else { Shape::from(out.len()) };
        Ok((out, shape))
    }

    fn backward(&self, [x, w, p]: [&[f32]; 3], [xs, ws, _]: [&Shape; 3], g: &[f32]) -> Result<[Vec<f32>; 3]> {
        let (rows, cin) = xs.dims2()?;
        let cout = ws.dims2()?.0;
        let pr = params(p, cout)?;
        let q = pr.q;
        let saved = self.saved.lock().map_err(|_| poisoned())?;
        let s = saved.as_ref().ok_or_else(|| Error::Network("unit max: backward before forward".into()))?;
        let (mean, var) = batch_norm::kept(&self.moments)?;
        let inv = inv_std(&var, self.eps);
        let n = rows as f64;
        let (gg, gp) = g.split_at(self.shapes * cout);
        let k: Vec<f32> = (0..cout).map(|j| pr.gamma[j] * inv[j]).collect();
        // d_c = mean x . W_c + bias_c - mean_c: xhat_nc = ((x_n - mean x) . W_c + d_c) inv_c
        let d: Vec<f32> =
            (0..cout).map(|j| dot(&w[j * cin..(j + 1) * cin], &s.x_mean) + pr.bias[j] - mean[j]).collect();
        // BatchNorm's sums of dy and dy xhat over the rows: the sparse rows, then Gp P's
        let (mut s1, mut s2) = (vec![0.0f64; cout], vec![0.0f64; cout]);
        for (i, &gi) in gg.iter().enumerate() {
            s1[i % cout] += gi as f64;
            s2[i % cout] += (gi * s.xhat[i]) as f64;
        }
        // gsum = sum_n Gp_n, gp_p_sum_c = gsum . P_c; H = Gp^T Xc (q x in), T = P^T H (out x in)
        let gsum: Vec<f32> = if q > 0 { column_totals(gp, q).iter().map(|&v| v as f32).collect() } else { Vec::new() };
        let mut gp_p_sum = vec![0.0f32; cout];
        let (mut h, mut t) = (Vec::new(), Vec::new());
        if q > 0 {
            for (pq, &gs) in pr.proj.chunks_exact(cout).zip(&gsum) {
                gp_p_sum.iter_mut().zip(pq).for_each(|(a, p)| *a += gs * p);
            }
            h = gemm::product(q, cin, rows, Mat::transposed(gp, q), Mat::rows(&s.xc, cin))?;
            t = gemm::product(cout, cin, q, Mat::transposed(pr.proj, cout), Mat::rows(&h, cin))?;
            for j in 0..cout {
                s1[j] += gp_p_sum[j] as f64;
                s2[j] += (inv[j] * (dot(&t[j * cin..(j + 1) * cin], &w[j * cin..(j + 1) * cin]) + d[j] * gp_p_sum[j]))
                    as f64;
            }
        }
        // the dense part of dv besides k (Gp P): alpha + beta (x - mean x) . W_c
        let beta: Vec<f32> = (0..cout).map(|j| -k[j] * inv[j] * (s2[j] / n) as f32).collect();
        let alpha: Vec<f32> = (0..cout).map(|j| -k[j] * (s1[j] / n) as f32 + beta[j] * d[j]).collect();
        let gram = gemm::product(cin, cin, rows, Mat::transposed(&s.xc, cin), Mat::rows(&s.xc, cin))?;
        // dW = diag(k) T + diag(beta) W C + (n alpha + k gp_p_sum) mean(x)^T + sparse
        let mut dw = gemm::product(cout, cin, cin, Mat::rows(w, cin), Mat::rows(&gram, cin))?;
        for (j, row) in dw.chunks_exact_mut(cin).enumerate() {
            let a = n as f32 * alpha[j] + k[j] * gp_p_sum[j];
            row.iter_mut().zip(&s.x_mean).for_each(|(dv, m)| *dv = *dv * beta[j] + a * m);
            if q > 0 {
                row.iter_mut().zip(&t[j * cin..(j + 1) * cin]).for_each(|(dv, tv)| *dv += k[j] * tv);
            }
        }
        // dX = Xc W^T diag(beta) W + Gp P diag(k) W + alpha^T W + sparse
        let wb: Vec<f32> = w.chunks_exact(cin).zip(&beta).flat_map(|(r, &b)| r.iter().map(move |v| v * b)).collect();
        let m = gemm::product(cin, cin, cout, Mat::transposed(w, cin), Mat::rows(&wb, cin))?;
        let mut dx = gemm::product(rows, cin, cin, Mat::rows(&s.xc, cin), Mat::rows(&m, cin))?;
        if q > 0 {
            let wk: Vec<f32> = w.chunks_exact(cin).zip(&k).flat_map(|(r, &k)| r.iter().map(move |v| v * k)).collect();
            let z = gemm::product(q, cin, cout, Mat::rows(pr.proj, cout), Mat::rows(&wk, cin))?;
            gemm::matmul(&mut dx, rows, cin, q, Mat::rows(gp, q), Mat::rows(&z, cin), true, gemm::all_threads())?;
        }
        let mut aw = vec![0.0f32; cin];
        for (wr, &a) in w.chunks_exact(cin).zip(&alpha) {
            aw.iter_mut().zip(wr).for_each(|(s, v)| *s += a * v);
        }
        dx.par_chunks_mut(cin).for_each(|row| row.iter_mut().zip(&aw).for_each(|(d, a)| *d += a));
        // the conv bias: sum_n dv_nc = -k_c mgx_c sum_n xhat_nc = beta_c n d_c (0 but for
        // rounding: BatchNorm removes the bias), written so, not as a cancelling sum of the parts
        let dbias: Vec<f64> = (0..cout).map(|j| beta[j] as f64 * n * d[j] as f64).collect();
        // the sparse part: k_c g_bc at each picked row
        for (i, &r) in s.rows.iter().enumerate() {
            let j = i % cout;
            let sk = k[j] * gg[i];
            let (xr, wr) = (&x[r * cin..(r + 1) * cin], &w[j * cin..(j + 1) * cin]);
            dw[j * cin..(j + 1) * cin].iter_mut().zip(xr).for_each(|(d, v)| *d += sk * v);
            dx[r * cin..(r + 1) * cin].iter_mut().zip(wr).for_each(|(d, v)| *d += sk * v);
        }
        let mut dp = Vec::with_capacity(p.len());
        dp.extend(dbias.iter().map(|&v| v as f32));
        dp.extend(s2.iter().map(|&v| v as f32));
        dp.extend(s1.iter().map(|&v| v as f32));
        if q > 0 {
            // dP = Gp^T out = k_c (H W^T)_qc + gsum_q (k_c d_c + beta_c), over the centered input
            let hw = gemm::product(q, cout, cin, Mat::rows(&h, cin), Mat::transposed(w, cin))?;
            for (qq, row) in hw.chunks_exact(cout).enumerate() {
                dp.extend((0..cout).map(|j| k[j] * row[j] + gsum[qq] * (k[j] * d[j] + pr.beta[j])));
            }
        }
        Ok([dx, dw, dp])
    }
}

/// Per column of x (rows x c): the sum, in f64.
fn column_totals(x: &[f32], c: usize) -> Vec<f64> {
    let mut sums = batch_norm::column_sums(x, c, |_, row, acc| {
        acc.iter_mut().zip(row).for_each(|(s, &v)| *s += v as f64);
    });
    sums.truncate(c);
    sums
}

fn column_means(x: &[f32], c: usize) -> Vec<f32> {
    let rows = (x.len() / c) as f64;
    column_totals(x, c).iter().map(|s| (s / rows) as f32).collect()
}

fn centered(x: &[f32], mean: &[f32]) -> Vec<f32> {
    let mut xc = x.to_vec();
    xc.par_chunks_mut(mean.len()).for_each(|row| wide(|| row.iter_mut().zip(mean).for_each(|(v, m)| *v -= m)));
    xc
}

fn poisoned() -> Error {
    Error::Network("unit max state poisoned".into())
}
