//! The maximum over the middle axis of (A, N, C): the networks' pooling over points and over
//! control points. candle's backward pass of `max` broadcasts the result and the gradient back
//! to (A, N, C), compares, converts the mask and multiplies: five passes and four temporaries of
//! the input's size. Here it is one pass, with candle's rule: every entry equal to the maximum
//! gets the whole gradient.

use super::storage;
use crate::Result;
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};
use rayon::prelude::*;

struct MaxPool {
    dims: (usize, usize, usize),
}

/// x (A, N, C) -> (A, C), the maximum over N.
pub fn max_middle(x: &Tensor) -> Result<Tensor> {
    let dims = x.dims3()?;
    Ok(x.contiguous()?.apply_op1(MaxPool { dims })?)
}

impl CustomOp1 for MaxPool {
    fn name(&self) -> &'static str {
        "metahandles-max-pool"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (a, n, c) = self.dims;
        let x = storage::f32s(s, l, self.name(), "the input")?;
        if n == 0 || c == 0 || x.len() != a * n * c {
            candle_core::bail!("max pool: {} values for {a} x {n} x {c}", x.len());
        }
        let mut out = vec![f32::NEG_INFINITY; a * c];
        out.par_chunks_mut(c).zip(x.par_chunks(n * c)).for_each(|(o, block)| {
            for row in block.chunks_exact(c) {
                o.iter_mut().zip(row).for_each(|(m, &v)| *m = m.max(v));
            }
        });
        Ok((CpuStorage::F32(out), Shape::from((a, c))))
    }

    fn bwd(&self, x: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let (a, n, c) = self.dims;
        let xs = x.flatten_all()?.to_vec1::<f32>()?;
        let (ms, gs) = (res.flatten_all()?.to_vec1::<f32>()?, grad.contiguous()?.flatten_all()?.to_vec1::<f32>()?);
        let mut dx = vec![0.0f32; a * n * c];
        dx.par_chunks_mut(n * c).zip(xs.par_chunks(n * c)).enumerate().for_each(|(i, (d, block))| {
            let (m, g) = (&ms[i * c..(i + 1) * c], &gs[i * c..(i + 1) * c]);
            for (dr, xr) in d.chunks_exact_mut(c).zip(block.chunks_exact(c)) {
                for j in 0..c {
                    if xr[j] == m[j] {
                        dr[j] = g[j];
                    }
                }
            }
        });
        Ok(Some(Tensor::from_vec(dx, (a, n, c), x.device())?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    /// Values and gradients equal candle's `max(1)`, ties included (each tied entry gets the
    /// whole gradient).
    #[test]
    fn equals_candles_max_with_ties() {
        let dev = Device::Cpu;
        let mut v: Vec<f32> = (0..3 * 5 * 4).map(|i| ((i * 37 % 11) as f32 * 0.3).sin()).collect();
        v[4] = v[0].max(v[8]).max(v[12]).max(v[16]) + 1.0; // row 1 of column 0 is the maximum
        v[12] = v[4]; // and ties with row 3
        let x = Var::from_vec(v, (3, 5, 4), &dev).unwrap();
        let weights = Tensor::from_vec((0..12).map(|i| i as f32 - 5.5).collect::<Vec<_>>(), (3, 4), &dev).unwrap();
        let run = |ours: bool| {
            let m = if ours { max_middle(x.as_tensor()).unwrap() } else { x.as_tensor().max(1).unwrap() };
            let g = (&m * &weights).unwrap().sum_all().unwrap().backward().unwrap();
            (
                m.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
                g.get(&x).unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            )
        };
        let (ours, candle) = (run(true), run(false));
        assert_eq!(ours, candle);
        assert_eq!(ours.1[4], -5.5);
        assert_eq!(ours.1[12], -5.5);
    }
}
