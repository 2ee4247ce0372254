//! The op of MetaHandleNet's pair block (its layer: `nets::model::pair_block`), the memory and
//! time hot spot of the networks: for every control
//! point k and surface point n, the authors concatenate [D_n (64), w_nk (1), c_k (3)] into a
//! (B*K, 68, N) tensor, apply conv21 -> BN -> ReLU -> conv22 -> BN and max-pool over N.
//!
//! Here the first layer is factored exactly, W_D D_n + w_w w_nk + (W_c c_k + b): a per-point
//! term U (B, N, 64), a per-control-point term V (B, K, 64) and the column v = w_w, broadcast.
//! The rest runs as one custom op that streams over (b, k) and never holds B*K*N*64 values:
//! - BN21's batch statistics have a closed form in U, V, v and w (no pass over the pairs).
//! - BN22 is a per-channel affine map, monotone, so its max over N is the affine image of the
//!   max (or, for a negative scale, the min) of conv22's output: the forward pass keeps max,
//!   min, their rows, and streaming moments for BN22's batch statistics.
//! - The backward pass recomputes each (b, k) block and accumulates every sum the gradient
//!   needs (including those through the batch statistics) in the same single pass.
//!
//! Gradients reach U, V and the block's parameters; w (the weights W_pc, data) gets none.

use super::f32_op3::{self, F32Op3};
use super::gemm::{matmul, Mat};
use super::simd::wide;
use crate::{Error, Result};
use candle_core::{Shape, Tensor};
use rayon::prelude::*;
use std::sync::{Arc, Mutex};

/// Per-channel statistics of the block's two BatchNorms (BN21 after the first layer, BN22
/// after the second): the running ones the op normalizes with in eval mode, or the batch
/// moments it measured in train mode (biased variances).
pub struct PairMoments {
    pub mean1: Vec<f32>,
    pub var1: Vec<f32>,
    pub mean2: Vec<f32>,
    pub var2: Vec<f32>,
}

/// The fused pair block on the factored first layer: U (B, N, C), V (B, K, C), the packed
/// parameters [w_w (C), gamma1, beta1, W2 (C x C, out x in), b2, gamma2, beta2] and the weights
/// w (B, N, K) give per control point features (B, K, C). `running` statistics normalize in eval
/// mode; without them (train mode) the batch's are used and returned. `graph` records the rows
/// of the maxima, which the backward pass needs.
pub fn pair_block(
    u: &Tensor,
    v: &Tensor,
    packed: &Tensor,
    w: &Tensor,
    running: Option<PairMoments>,
    graph: bool,
    eps: f64,
) -> Result<(Tensor, Option<PairMoments>)> {
    let (b, n, k) = w.dims3()?;
    let c = u.dim(2)?;
    // The op walks w per (b, k): transpose it once so each walk is contiguous.
    let wt = w.transpose(1, 2)?.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
    let train = running.is_none();
    let saved = Arc::new(Mutex::new(None));
    let op = PairOp { dims: Dims { b, n, k, c, eps }, wt, running, rows: graph, saved: saved.clone() };
    let out = f32_op3::apply(op, u, v, packed)?;
    if !train {
        return Ok((out, None));
    }
    let guard = saved.lock().map_err(|_| Error::Network("pair block state poisoned".into()))?;
    let s = guard.as_ref().ok_or_else(|| Error::Network("pair block ran no forward pass".into()))?;
    let moments =
        PairMoments { mean1: s.mean1.clone(), var1: s.var1.clone(), mean2: s.mean2.clone(), var2: s.var2.clone() };
    Ok((out, Some(moments)))
}

#[derive(Debug, Clone, Copy)]
struct Dims {
    b: usize,
    n: usize,
    k: usize,
    c: usize,
    /// BatchNorm's epsilon.
    eps: f64,
}

impl Dims {
    fn count(&self) -> f64 {
        (self.b * self.k * self.n) as f64
    }
}

/// What the forward pass leaves for the backward pass and the running-statistics update.
struct Saved {
    train: bool,
    /// Batch (train) or running (eval) statistics; variances biased.
    mean1: Vec<f32>,
    var1: Vec<f32>,
    mean2: Vec<f32>,
    var2: Vec<f32>,
    /// Per (b, k, channel): the row of conv22's output that the max picked, and its normalized value.
    rows: Vec<u32>,
    xhat2: Vec<f32>,
}

struct PairOp {
    dims: Dims,
    /// w transposed, (B, K, N).
    wt: Vec<f32>,
    running: Option<PairMoments>,
    /// Record the rows of the maxima (needed by the backward pass).
    rows: bool,
    saved: Arc<Mutex<Option<Saved>>>,
}

/// The packed parameters: [v, gamma1, beta1, W2 (c x c, out x in), b2, gamma2, beta2].
struct Packed<'a> {
    v: &'a [f32],
    g1: &'a [f32],
    beta1: &'a [f32],
    w2: &'a [f32],
    b2: &'a [f32],
    g2: &'a [f32],
    beta2: &'a [f32],
}

fn packed_len(c: usize) -> usize {
    6 * c + c * c
}

impl<'a> Packed<'a> {
    fn new(p: &'a [f32], c: usize) -> Result<Packed<'a>> {
        if p.len() != packed_len(c) {
            return Err(Error::Network(format!(
                "pair block: {} packed parameters, expected {}",
                p.len(),
                packed_len(c)
            )));
        }
        let (v, r) = p.split_at(c);
        let (g1, r) = r.split_at(c);
        let (beta1, r) = r.split_at(c);
        let (w2, r) = r.split_at(c * c);
        let (b2, r) = r.split_at(c);
        let (g2, beta2) = r.split_at(c);
        Ok(Packed { v, g1, beta1, w2, b2, g2, beta2 })
    }
}

fn check_len(data: &[f32], len: usize, what: &str, shape: &Shape) -> Result<()> {
    if data.len() != len {
        return Err(Error::Network(format!("pair block: {what} must have {len} values, has shape {:?}", shape.dims())));
    }
    Ok(())
}

/// Sums over one shape of the factored first layer, for closed-form statistics.
struct ShapeSums {
    /// Row sums of w over k (N) and over n (K).
    w_n: Vec<f64>,
    w_k: Vec<f64>,
    /// Per channel: sum over n of U, U^2, U * w_n; over k of V, V^2, V * w_k.
    su: Vec<f64>,
    su2: Vec<f64>,
    suw: Vec<f64>,
    sv: Vec<f64>,
    sv2: Vec<f64>,
    svw: Vec<f64>,
    sw: f64,
    sw2: f64,
}

fn shape_sums(u: &[f32], v: &[f32], wt: &[f32], d: Dims) -> ShapeSums {
    let (n, k, c) = (d.n, d.k, d.c);
    let mut w_n = vec![0.0; n];
    let mut w_k = vec![0.0; k];
    let (mut sw, mut sw2) = (0.0, 0.0);
    for kk in 0..k {
        for (nn, &x) in wt[kk * n..(kk + 1) * n].iter().enumerate() {
            let x = x as f64;
            w_n[nn] += x;
            w_k[kk] += x;
            sw += x;
            sw2 += x * x;
        }
    }
    let (su, su2, suw) = column_sums(u, &w_n, c);
    let (sv, sv2, svw) = column_sums(v, &w_k, c);
    ShapeSums { w_n, w_k, su, su2, suw, sv, sv2, svw, sw, sw2 }
}

/// Per column j of the rows x (c wide): sum x_j, sum x_j^2 and sum x_j w_row.
fn column_sums(rows: &[f32], row_weight: &[f64], c: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let (mut s, mut s2, mut sw) = (vec![0.0; c], vec![0.0; c], vec![0.0; c]);
    for (row, &w) in rows.chunks_exact(c).zip(row_weight) {
        for j in 0..c {
            let x = row[j] as f64;
            s[j] += x;
            s2[j] += x * x;
            sw[j] += x * w;
        }
    }
    (s, s2, sw)
}

/// Mean and biased variance of h = U_n + w_nk v + V_k over all (b, k, n), in closed form.
fn first_layer_stats(sums: &[ShapeSums], v: &[f32], d: Dims) -> (Vec<f64>, Vec<f64>) {
    let (n, k) = (d.n as f64, d.k as f64);
    let mut mean = vec![0.0; d.c];
    let mut var = vec![0.0; d.c];
    for j in 0..d.c {
        let vj = v[j] as f64;
        let (mut s, mut s2) = (0.0, 0.0);
        for t in sums {
            s += k * t.su[j] + n * t.sv[j] + vj * t.sw;
            s2 += k * t.su2[j]
                + n * t.sv2[j]
                + vj * vj * t.sw2
                + 2.0 * t.su[j] * t.sv[j]
                + 2.0 * vj * (t.suw[j] + t.svw[j]);
        }
        mean[j] = s / d.count();
        var[j] = (s2 / d.count() - mean[j] * mean[j]).max(0.0);
    }
    (mean, var)
}

/// The per-block buffers of one worker.
struct Scratch {
    /// ReLU of BN21's output (N x c); where it is 0 the ReLU's gradient is 0.
    a: Vec<f32>,
    /// conv22's output (N x c).
    h: Vec<f32>,
}

impl Scratch {
    fn new(d: Dims) -> Scratch {
        Scratch { a: vec![0.0; d.n * d.c], h: vec![0.0; d.n * d.c] }
    }
}

/// BN21 folded into the first layer: z = s1 (U + w v + V) + t1.
struct Folded {
    s1: Vec<f32>,
    t1: Vec<f32>,
}

/// One (b, k) block: a = ReLU(s1 (U + w v + V) + t1), h = a W2^T + b2 into the scratch.
#[allow(clippy::too_many_arguments)]
fn block(u: &[f32], v_row: &[f32], w_col: &[f32], p: &Packed<'_>, f: &Folded, d: Dims, s: &mut Scratch) -> Result<()> {
    let c = d.c;
    let base: Vec<f32> = (0..c).map(|j| f.s1[j] * v_row[j] + f.t1[j]).collect();
    let sv: Vec<f32> = (0..c).map(|j| f.s1[j] * p.v[j]).collect();
    let (s1, sv, base) = (&f.s1[..c], &sv[..c], &base[..c]);
    for (ar, (ur, &w)) in s.a.chunks_exact_mut(c).zip(u.chunks_exact(c).zip(w_col)) {
        for j in 0..c {
            ar[j] = (s1[j] * ur[j] + w * sv[j] + base[j]).max(0.0);
        }
    }
    for hr in s.h.chunks_exact_mut(c) {
        hr.copy_from_slice(p.b2);
    }
    matmul(&mut s.h, d.n, c, c, Mat::rows(&s.a, c), Mat::transposed(p.w2, c), true, 1)
}

/// Forward statistics of one block, per channel: max and min over the rows, optionally their
/// rows (first on ties, as PyTorch), and in training the mean and sum of squared deviations.
struct BlockStats {
    max: Vec<f32>,
    arg_max: Vec<u32>,
    min: Vec<f32>,
    arg_min: Vec<u32>,
    mean: Vec<f64>,
    m2: Vec<f64>,
}

fn block_stats(h: &[f32], d: Dims, rows: bool, train: bool) -> BlockStats {
    let c = d.c;
    let mut max = vec![f32::NEG_INFINITY; c];
    let mut min = vec![f32::INFINITY; c];
    // branch-free, so it vectorizes
    for row in h.chunks_exact(c) {
        for ((hi, lo), &x) in max.iter_mut().zip(min.iter_mut()).zip(row) {
            *hi = hi.max(x);
            *lo = lo.min(x);
        }
    }
    let mut st =
        BlockStats { max, arg_max: vec![0; c], min, arg_min: vec![0; c], mean: vec![0.0; c], m2: vec![0.0; c] };
    if rows {
        let (mut found_max, mut found_min) = (vec![false; c], vec![false; c]);
        for (i, row) in h.chunks_exact(c).enumerate() {
            for j in 0..c {
                if !found_max[j] && row[j] == st.max[j] {
                    found_max[j] = true;
                    st.arg_max[j] = i as u32;
                }
                if !found_min[j] && row[j] == st.min[j] {
                    found_min[j] = true;
                    st.arg_min[j] = i as u32;
                }
            }
        }
    }
    if !train {
        return st;
    }
    for row in h.chunks_exact(c) {
        st.mean.iter_mut().zip(row).for_each(|(m, &x)| *m += x as f64);
    }
    let n = d.n as f64;
    st.mean.iter_mut().for_each(|m| *m /= n);
    for row in h.chunks_exact(c) {
        for ((m2, &m), &x) in st.m2.iter_mut().zip(&st.mean).zip(row) {
            let e = x as f64 - m;
            *m2 += e * e;
        }
    }
    st
}

fn inv_std(var: &[f32], eps: f64) -> Vec<f32> {
    var.iter().map(|&v| 1.0 / (v as f64 + eps).sqrt() as f32).collect()
}

impl PairOp {
    fn inputs<'a>(&self, u: &'a [f32], v: &'a [f32], b: usize) -> (&'a [f32], &'a [f32], &[f32]) {
        let d = self.dims;
        (
            &u[b * d.n * d.c..(b + 1) * d.n * d.c],
            &v[b * d.k * d.c..(b + 1) * d.k * d.c],
            &self.wt[b * d.k * d.n..(b + 1) * d.k * d.n],
        )
    }

    fn compute(&self, u: &[f32], v: &[f32], p: &Packed<'_>) -> Result<Vec<f32>> {
        let d = self.dims;
        let (b, k, c) = (d.b, d.k, d.c);
        let (mean1, var1) = match &self.running {
            Some(r) => (r.mean1.clone(), r.var1.clone()),
            None => {
                let sums: Vec<ShapeSums> = (0..b)
                    .into_par_iter()
                    .map(|bb| {
                        let (u, v, w) = self.inputs(u, v, bb);
                        wide(|| shape_sums(u, v, w, d))
                    })
                    .collect();
                let (m, s) = first_layer_stats(&sums, p.v, d);
                (m.iter().map(|&x| x as f32).collect(), s.iter().map(|&x| x as f32).collect::<Vec<f32>>())
            }
        };
        let folded = fold(&mean1, &var1, p, d.eps);
        let stats: Vec<BlockStats> = (0..b * k)
            .into_par_iter()
            .map_init(
                || Scratch::new(d),
                |s, bk| {
                    let (u, v, w) = self.inputs(u, v, bk / k);
                    let kk = bk % k;
                    wide(|| {
                        block(u, &v[kk * c..(kk + 1) * c], &w[kk * d.n..(kk + 1) * d.n], p, &folded, d, s)?;
                        Ok(block_stats(&s.h, d, self.rows, self.running.is_none()))
                    })
                },
            )
            .collect::<Result<_>>()?;
        let (mean2, var2) = match &self.running {
            Some(r) => (r.mean2.clone(), r.var2.clone()),
            None => {
                // Chan et al.: combine per-block means and squared deviations (equal counts).
                let nb = stats.len() as f64;
                let mut mean = vec![0.0f64; c];
                let mut m2 = vec![0.0f64; c];
                for s in &stats {
                    for j in 0..c {
                        mean[j] += s.mean[j] / nb;
                    }
                }
                for s in &stats {
                    for j in 0..c {
                        let e = s.mean[j] - mean[j];
                        m2[j] += s.m2[j] + d.n as f64 * e * e;
                    }
                }
                (mean.iter().map(|&x| x as f32).collect(), m2.iter().map(|&x| (x / d.count()) as f32).collect())
            }
        };
        let inv2 = inv_std(&var2, d.eps);
        let mut out = vec![0.0f32; b * k * c];
        let mut rows = vec![0u32; b * k * c];
        let mut xhat2 = vec![0.0f32; b * k * c];
        for (bk, s) in stats.iter().enumerate() {
            for j in 0..c {
                let scale = p.g2[j] * inv2[j];
                let (x, row) = if scale >= 0.0 { (s.max[j], s.arg_max[j]) } else { (s.min[j], s.arg_min[j]) };
                let xh = (x - mean2[j]) * inv2[j];
                out[bk * c + j] = p.g2[j] * xh + p.beta2[j];
                rows[bk * c + j] = row;
                xhat2[bk * c + j] = xh;
            }
        }
        let saved = Saved { train: self.running.is_none(), mean1, var1, mean2, var2, rows, xhat2 };
        *self.saved.lock().map_err(|_| Error::Network("pair block state poisoned".into()))? = Some(saved);
        Ok(out)
    }

    fn gradients(&self, u: &[f32], v: &[f32], p: &Packed<'_>, grad: &[f32]) -> Result<(Vec<f32>, Vec<f32>, Vec<f32>)> {
        let d = self.dims;
        let (b, n, k, c) = (d.b, d.n, d.k, d.c);
        let guard = self.saved.lock().map_err(|_| Error::Network("pair block state poisoned".into()))?;
        let s = guard.as_ref().ok_or_else(|| Error::Network("pair block: backward before forward".into()))?;
        if !self.rows {
            return Err(Error::Network("pair block: backward through a detached forward pass".into()));
        }
        let m = d.count() as f32;
        let folded = fold(&s.mean1, &s.var1, p, d.eps);
        let inv1 = inv_std(&s.var1, d.eps);
        let inv2 = inv_std(&s.var2, d.eps);
        // BN22: the output's gradient lands on one row per (b, k, channel).
        let mut dg2 = vec![0.0f32; c];
        let mut db2n = vec![0.0f32; c];
        for (i, &g) in grad.iter().enumerate() {
            dg2[i % c] += g * s.xhat2[i];
            db2n[i % c] += g;
        }
        // Through the batch statistics (train): every row gets -scale (mean g + xhat mean g xhat).
        let (a2, c2): (Vec<f32>, Vec<f32>) = if s.train {
            (db2n.iter().map(|x| x / m).collect(), dg2.iter().map(|x| x / m).collect())
        } else {
            (vec![0.0; c], vec![0.0; c])
        };
        let scale2: Vec<f32> = (0..c).map(|j| p.g2[j] * inv2[j]).collect();

        struct Part {
            gu: Vec<f32>,
            gv: Vec<f32>,
            gw: Vec<f64>,
            dw2: Vec<f32>,
            db2: Vec<f64>,
            dg1: Vec<f64>,
            db1: Vec<f64>,
        }
        let parts: Vec<Part> = (0..b)
            .into_par_iter()
            .map(|bb| -> Result<Part> {
                wide(|| {
                    let (ub, vb, wb) = self.inputs(u, v, bb);
                    let mut sc = Scratch::new(d);
                    let mut dh = vec![0.0f32; n * c];
                    let mut da = vec![0.0f32; n * c];
                    let mut block_gw = vec![0.0f32; c];
                    let mut part = Part {
                        gu: vec![0.0; n * c],
                        gv: vec![0.0; k * c],
                        gw: vec![0.0; c],
                        dw2: vec![0.0; c * c],
                        db2: vec![0.0; c],
                        dg1: vec![0.0; c],
                        db1: vec![0.0; c],
                    };
                    for kk in 0..k {
                        let (v_row, w_col) = (&vb[kk * c..(kk + 1) * c], &wb[kk * n..(kk + 1) * n]);
                        block(ub, v_row, w_col, p, &folded, d, &mut sc)?;
                        let (scale2, a2, c2, mean2, inv2) =
                            (&scale2[..c], &a2[..c], &c2[..c], &s.mean2[..c], &inv2[..c]);
                        for (dr, hr) in dh.chunks_exact_mut(c).zip(sc.h.chunks_exact(c)) {
                            for j in 0..c {
                                dr[j] = -scale2[j] * (a2[j] + (hr[j] - mean2[j]) * inv2[j] * c2[j]);
                            }
                        }
                        let o = (bb * k + kk) * c;
                        for j in 0..c {
                            dh[s.rows[o + j] as usize * c + j] += scale2[j] * grad[o + j];
                        }
                        for dr in dh.chunks_exact(c) {
                            part.db2.iter_mut().zip(dr).for_each(|(s, &x)| *s += x as f64);
                        }
                        // dW2 (out x in) += dh^T a ; da = dh W2
                        matmul(&mut part.dw2, c, c, n, Mat::transposed(&dh, c), Mat::rows(&sc.a, c), true, 1)?;
                        matmul(&mut da, n, c, c, Mat::rows(&dh, c), Mat::rows(p.w2, c), false, 1)?;
                        // The ReLU's gradient g1 summed per point (gu), per control point (gv) and
                        // weighted by w (gw); BN21's sums of g1 and g1 xhat1 follow from those after
                        // the loop. Every slice is exactly c long: no bounds checks, the loop vectorizes.
                        let gv = &mut part.gv[kk * c..(kk + 1) * c];
                        let gw = &mut block_gw[..c];
                        gw.fill(0.0);
                        for nn in 0..n {
                            let w = w_col[nn];
                            let (ar, dar) = (&sc.a[nn * c..(nn + 1) * c], &da[nn * c..(nn + 1) * c]);
                            let gur = &mut part.gu[nn * c..(nn + 1) * c];
                            for j in 0..c {
                                let g1 = if ar[j] > 0.0 { dar[j] } else { 0.0 };
                                gur[j] += g1;
                                gv[j] += g1;
                                gw[j] += w * g1;
                            }
                        }
                        part.gw.iter_mut().zip(gw.iter()).for_each(|(t, &x)| *t += x as f64);
                    }
                    // sum over (k, n) of g1 xhat1 = inv1 (sum_n U_n gu_n + v sum w g1 + sum_k (V_k - mean1) gv_k)
                    let mut sum_ug = vec![0.0f64; c];
                    for (ur, gur) in ub.chunks_exact(c).zip(part.gu.chunks_exact(c)) {
                        sum_ug.iter_mut().zip(ur.iter().zip(gur)).for_each(|(t, (&u, &g))| *t += u as f64 * g as f64);
                    }
                    for j in 0..c {
                        let mut centered = 0.0f64;
                        for kk in 0..k {
                            let gvk = part.gv[kk * c + j] as f64;
                            part.db1[j] += gvk;
                            centered += (vb[kk * c + j] as f64 - s.mean1[j] as f64) * gvk;
                        }
                        part.dg1[j] = inv1[j] as f64 * (sum_ug[j] + p.v[j] as f64 * part.gw[j] + centered);
                    }
                    Ok(part)
                })
            })
            .collect::<Result<_>>()?;

        let mut dg1 = vec![0.0f64; c];
        let mut db1 = vec![0.0f64; c];
        let mut gw = vec![0.0f64; c];
        let mut dw2 = vec![0.0f32; c * c];
        let mut db2 = vec![0.0f64; c];
        for part in &parts {
            for j in 0..c {
                dg1[j] += part.dg1[j];
                db1[j] += part.db1[j];
                gw[j] += part.gw[j];
                db2[j] += part.db2[j];
            }
            dw2.iter_mut().zip(&part.dw2).for_each(|(a, b)| *a += b);
        }
        // BN21's backward: dh1 = s1 (g1 - a1 - xhat1 c1), summed over the broadcast axes with
        // the sums of xhat1 in closed form.
        let s1: Vec<f64> = (0..c).map(|j| (p.g1[j] * inv1[j]) as f64).collect();
        let (a1, c1): (Vec<f64>, Vec<f64>) = if s.train {
            (db1.iter().map(|x| x / d.count()).collect(), dg1.iter().map(|x| x / d.count()).collect())
        } else {
            (vec![0.0; c], vec![0.0; c])
        };
        let mut du = vec![0.0f32; b * n * c];
        let mut dv_out = vec![0.0f32; b * k * c];
        let mut dv_col = vec![0.0f64; c];
        for (bb, part) in parts.iter().enumerate() {
            let (ub, vb, wb) = self.inputs(u, v, bb);
            let sums = shape_sums(ub, vb, wb, d);
            for nn in 0..n {
                for j in 0..c {
                    let i = nn * c + j;
                    let (m1, iv) = (s.mean1[j] as f64, inv1[j] as f64);
                    let sum_xh =
                        iv * (k as f64 * ub[i] as f64 + p.v[j] as f64 * sums.w_n[nn] + sums.sv[j] - k as f64 * m1);
                    du[bb * n * c + i] = (s1[j] * (part.gu[i] as f64 - k as f64 * a1[j] - c1[j] * sum_xh)) as f32;
                }
            }
            for kk in 0..k {
                for j in 0..c {
                    let i = kk * c + j;
                    let (m1, iv) = (s.mean1[j] as f64, inv1[j] as f64);
                    let sum_xh =
                        iv * (sums.su[j] + p.v[j] as f64 * sums.w_k[kk] + n as f64 * vb[i] as f64 - n as f64 * m1);
                    dv_out[bb * k * c + i] = (s1[j] * (part.gv[i] as f64 - n as f64 * a1[j] - c1[j] * sum_xh)) as f32;
                }
            }
            for j in 0..c {
                let (m1, iv) = (s.mean1[j] as f64, inv1[j] as f64);
                let sum_wxh = iv * (sums.suw[j] + p.v[j] as f64 * sums.sw2 + sums.svw[j] - m1 * sums.sw);
                dv_col[j] += s1[j] * (part.gw[j] - a1[j] * sums.sw - c1[j] * sum_wxh);
            }
        }
        let mut dp = Vec::with_capacity(packed_len(c));
        dp.extend(dv_col.iter().map(|&x| x as f32));
        dp.extend(dg1.iter().map(|&x| x as f32));
        dp.extend(db1.iter().map(|&x| x as f32));
        dp.extend_from_slice(&dw2);
        dp.extend(db2.iter().map(|&x| x as f32));
        dp.extend_from_slice(&dg2);
        dp.extend_from_slice(&db2n);
        Ok((du, dv_out, dp))
    }
}

fn fold(mean1: &[f32], var1: &[f32], p: &Packed<'_>, eps: f64) -> Folded {
    let inv = inv_std(var1, eps);
    let s1: Vec<f32> = (0..mean1.len()).map(|j| p.g1[j] * inv[j]).collect();
    let t1 = (0..mean1.len()).map(|j| p.beta1[j] - mean1[j] * s1[j]).collect();
    Folded { s1, t1 }
}

impl F32Op3 for PairOp {
    const NAME: &'static str = "metahandles-pair-block";
    const INPUTS: [&'static str; 3] = ["U", "V", "parameters"];

    fn forward(&self, [u, v, p]: [&[f32]; 3], shapes: [&Shape; 3]) -> Result<(Vec<f32>, Shape)> {
        let d = self.dims;
        check_len(u, d.b * d.n * d.c, "U", shapes[0])?;
        check_len(v, d.b * d.k * d.c, "V", shapes[1])?;
        check_len(p, packed_len(d.c), "parameters", shapes[2])?;
        Ok((self.compute(u, v, &Packed::new(p, d.c)?)?, Shape::from((d.b, d.k, d.c))))
    }

    fn backward(&self, [u, v, p]: [&[f32]; 3], _: [&Shape; 3], grad: &[f32]) -> Result<[Vec<f32>; 3]> {
        let (du, dv, dp) = self.gradients(u, v, &Packed::new(p, self.dims.c)?, grad)?;
        Ok([du, dv, dp])
    }
}
