//! The authors' unit in training mode as one op: kernel-1 conv (x W^T + b), BatchNorm on batch
//! statistics, then an optional ReLU. Written with candle's ops the unit is five graph nodes
//! (transpose, matmul, bias broadcast, BatchNorm, ReLU), and candle's backward pass allocates a
//! zero tensor at every node and adds into it, reduces the bias gradient over the strided row
//! axis and builds the ReLU's mask in four passes: a dozen passes over the (rows x out)
//! activations. Here the backward pass is one masked BatchNorm pass, a column sum and two gemms,
//! with the same mathematics.

use super::batch_norm::{self, Moments};
use super::gemm::{self, Mat};
use super::storage;
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use std::sync::Mutex;

/// Inputs: x (rows, in), the conv's weight (out, in), and [bias | gamma | beta] (3 out).
pub struct UnitTrainOp {
    pub moments: Moments,
    pub relu: bool,
    /// The conv's output x W^T + b of the forward pass: the BatchNorm's input, which its
    /// backward pass needs (and the ReLU's mask, where it clips).
    conv_out: Mutex<Option<Vec<f32>>>,
}

impl UnitTrainOp {
    pub fn new(moments: Moments, relu: bool) -> UnitTrainOp {
        UnitTrainOp { moments, relu, conv_out: Mutex::new(None) }
    }
}

fn slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    storage::f32s(s, l, "unit", what)
}

fn msg(e: impl std::fmt::Display) -> candle_core::Error {
    candle_core::Error::Msg(e.to_string())
}

fn threads() -> usize {
    rayon::current_num_threads()
}

impl CustomOp3 for UnitTrainOp {
    fn name(&self) -> &'static str {
        "metahandles-unit-train"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let (rows, cin) = l1.shape().dims2()?;
        let (cout, win) = l2.shape().dims2()?;
        let (x, w, p) = (slice(s1, l1, "input")?, slice(s2, l2, "weight")?, slice(s3, l3, "parameters")?);
        if win != cin || p.len() != 3 * cout || rows == 0 {
            candle_core::bail!("unit: {rows} x {cin} input, {cout} x {win} weight, {} parameters", p.len());
        }
        let (bias, gamma, beta) = (&p[..cout], &p[cout..2 * cout], &p[2 * cout..]);
        let mut v = vec![0.0f32; rows * cout];
        gemm::matmul(&mut v, rows, cout, cin, Mat::rows(x, cin), Mat::transposed(w, cin), false, threads())
            .map_err(msg)?;
        for row in v.chunks_exact_mut(cout) {
            row.iter_mut().zip(bias).for_each(|(y, b)| *y += b);
        }
        let (y, mean, var) = batch_norm::normalize(&v, cout, gamma, beta, self.relu);
        batch_norm::keep(&self.moments, mean, var)?;
        *self.conv_out.lock().map_err(msg)? = Some(v);
        Ok((CpuStorage::F32(y), Shape::from((rows, cout))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        p: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (rows, cin) = x.dims2()?;
        let cout = w.dim(0)?;
        let saved = self.conv_out.lock().map_err(msg)?;
        let v = saved.as_ref().ok_or_else(|| msg("unit: backward before forward"))?;
        let (mean, var) = self.moments.lock().map_err(msg)?.clone().ok_or_else(|| msg("unit: no batch statistics"))?;
        let ps = p.to_vec1::<f32>()?;
        let (gamma, beta) = (&ps[cout..2 * cout], &ps[2 * cout..]);
        let gs = grad.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let (dv, dgamma, dbeta) = batch_norm::normalize_backward(v, &gs, cout, gamma, beta, &mean, &var, self.relu);
        drop(saved);
        let sums = batch_norm::column_sums(&dv, cout, |_, row, acc| {
            for j in 0..cout {
                acc[j] += row[j] as f64;
            }
        });
        let xs = x.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        let ws = w.contiguous()?.flatten_all()?.to_vec1::<f32>()?;
        // dW = dv^T x (out x in), dx = dv W (rows x in)
        let mut dw = vec![0.0f32; cout * cin];
        gemm::matmul(&mut dw, cout, cin, rows, Mat::transposed(&dv, cout), Mat::rows(&xs, cin), false, threads())
            .map_err(msg)?;
        let mut dx = vec![0.0f32; rows * cin];
        gemm::matmul(&mut dx, rows, cin, cout, Mat::rows(&dv, cout), Mat::rows(&ws, cin), false, threads())
            .map_err(msg)?;
        let mut dp = Vec::with_capacity(3 * cout);
        dp.extend(sums[..cout].iter().map(|&s| s as f32));
        dp.extend(dgamma);
        dp.extend(dbeta);
        let dev = x.device();
        Ok((
            Some(Tensor::from_vec(dx, (rows, cin), dev)?),
            Some(Tensor::from_vec(dw, (cout, cin), dev)?),
            Some(Tensor::from_vec(dp, 3 * cout, dev)?),
        ))
    }
}
