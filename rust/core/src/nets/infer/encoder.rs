//! Eval-mode fast path for the per-point part of the networks (the PointNet encoder and
//! MetaHandleNet's conv11..13), which is nearly all of the arithmetic of inference. BatchNorm
//! is folded into the convolutions (eval BN is affine), and the points are processed in row
//! chunks in parallel, each chunk running all layers while its activations are in cache:
//! conv11's input [xyz, global, out1..out5] is never built, each piece's matmul is accumulated
//! as it is produced, and the global piece is added once per shape after the max.

use crate::nets::model::layers::Unit;
use crate::nets::model::metahandle_net::MetaHandleNet;
use crate::nets::model::pair_block::PAIR_FEATURES;
use crate::nets::model::pointnet::{PointNet, GLOBAL_FEATURES};
use crate::ops::gemm::{matmul, Mat};
use crate::{Error, Result};
use rayon::prelude::*;

/// Rows per chunk: gemm repacks the weights on every call, so chunks must be large enough to
/// amortize that (at 128 rows packing took a fifth of the time), and there must be enough of
/// them to keep the threads busy.
const CHUNK: usize = 512;

/// conv + eval BN as one affine map: y = x W^T + b, W (out x in) row-major.
struct Folded {
    w: Vec<f32>,
    b: Vec<f32>,
    cin: usize,
    cout: usize,
    relu: bool,
}

fn fold(unit: &Unit) -> Result<Folded> {
    let w = unit.conv.weight.as_tensor();
    let (cout, cin) = w.dims2()?;
    let mut w = w.flatten_all()?.to_vec1::<f32>()?;
    let mut b = match &unit.conv.bias {
        Some(b) => b.as_tensor().to_vec1::<f32>()?,
        None => vec![0.0; cout],
    };
    if let Some(bn) = &unit.bn {
        let (scale, shift) = bn.eval_affine()?;
        for o in 0..cout {
            w[o * cin..(o + 1) * cin].iter_mut().for_each(|x| *x *= scale[o]);
            b[o] = b[o] * scale[o] + shift[o];
        }
    }
    Ok(Folded { w, b, cin, cout, relu: unit.relu })
}

impl Folded {
    /// Columns [start, start + len) of the weight, contiguous.
    fn columns(&self, start: usize, len: usize) -> Vec<f32> {
        (0..self.cout).flat_map(|o| self.w[o * self.cin + start..o * self.cin + start + len].iter().copied()).collect()
    }

    /// dst (rows x cout) = act(x W^T + b).
    fn apply(&self, x: &[f32], rows: usize, dst: &mut [f32]) -> Result<()> {
        for r in dst.chunks_exact_mut(self.cout).take(rows) {
            r.copy_from_slice(&self.b);
        }
        matmul(dst, rows, self.cout, self.cin, Mat::rows(x, self.cin), Mat::transposed(&self.w, self.cin), true, 1)?;
        if self.relu {
            dst[..rows * self.cout].iter_mut().for_each(|v| *v = v.max(0.0));
        }
        Ok(())
    }
}

pub struct FastEncoder {
    layers: Vec<Folded>,
    /// conv11 folded with BN11, split by input piece: xyz, global, out1..out5 (bias with it).
    conv11_pieces: Vec<Vec<f32>>,
    conv11_global: Vec<f32>,
    conv11_bias: Vec<f32>,
    conv12: Folded,
    conv13: Folded,
}

/// One chunk's buffers, reused across chunks by a worker.
struct Scratch {
    acts: Vec<Vec<f32>>,
}

impl FastEncoder {
    pub fn new(encoder: &PointNet, meta: &MetaHandleNet) -> Result<FastEncoder> {
        let layers = encoder.units.iter().map(fold).collect::<Result<Vec<_>>>()?;
        let conv11 = fold(&meta.point_mlp.0[0])?;
        let widths: Vec<usize> = std::iter::once(3).chain(layers.iter().map(|l| l.cout)).collect();
        let mut pieces = vec![conv11.columns(0, 3)];
        let mut start = 3 + GLOBAL_FEATURES;
        for &w in &widths[1..] {
            pieces.push(conv11.columns(start, w));
            start += w;
        }
        if start != conv11.cin {
            return Err(Error::Network(format!("conv11 takes {} channels, the encoder gives {start}", conv11.cin)));
        }
        Ok(FastEncoder {
            conv11_global: conv11.columns(3, GLOBAL_FEATURES),
            conv11_bias: conv11.b.clone(),
            conv11_pieces: pieces,
            layers,
            conv12: fold(&meta.point_mlp.0[1])?,
            conv13: fold(&meta.point_mlp.0[2])?,
        })
    }

    fn scratch(&self) -> Scratch {
        Scratch { acts: self.layers.iter().map(|l| vec![0.0; CHUNK * l.cout]).collect() }
    }

    /// The encoder on one chunk of rows; with `conv11` given, also conv11's pre-activation
    /// (without the global piece and bias) into it.
    fn chunk(
        &self,
        pts: &[f32],
        rows: usize,
        s: &mut Scratch,
        max: &mut [f32],
        conv11: Option<&mut [f32]>,
    ) -> Result<()> {
        for i in 0..self.layers.len() {
            let (done, rest) = s.acts.split_at_mut(i);
            let input: &[f32] = if i == 0 { pts } else { &done[i - 1] };
            self.layers[i].apply(input, rows, &mut rest[0])?;
        }
        let last = &s.acts[self.layers.len() - 1];
        for r in last.chunks_exact(GLOBAL_FEATURES).take(rows) {
            max.iter_mut().zip(r).for_each(|(m, &x)| *m = m.max(x));
        }
        if let Some(y) = conv11 {
            let out = self.conv11_bias.len();
            let mut accumulate = false;
            for (i, piece) in self.conv11_pieces.iter().enumerate() {
                let (input, width): (&[f32], usize) =
                    if i == 0 { (pts, 3) } else { (&s.acts[i - 1], self.layers[i - 1].cout) };
                matmul(y, rows, out, width, Mat::rows(input, width), Mat::transposed(piece, width), accumulate, 1)?;
                accumulate = true;
            }
        }
        Ok(())
    }

    /// The global feature (1024) of a cloud (N x 3 row-major).
    pub fn global(&self, points: &[f32]) -> Result<Vec<f32>> {
        let maxes = points
            .par_chunks(CHUNK * 3)
            .map_init(
                || self.scratch(),
                |s, pts| {
                    let mut max = vec![f32::NEG_INFINITY; GLOBAL_FEATURES];
                    self.chunk(pts, pts.len() / 3, s, &mut max, None)?;
                    Ok(max)
                },
            )
            .collect::<Result<Vec<_>>>()?;
        Ok(column_max(maxes))
    }

    /// Per-point features D (N x 64) and the global feature of a cloud.
    pub fn point_features(&self, points: &[f32]) -> Result<(Vec<f32>, Vec<f32>)> {
        let n = points.len() / 3;
        let width = self.conv11_bias.len();
        let mut y11 = vec![0.0f32; n * width];
        let maxes = points
            .par_chunks(CHUNK * 3)
            .zip(y11.par_chunks_mut(CHUNK * width))
            .map_init(
                || self.scratch(),
                |s, (pts, y)| {
                    let mut max = vec![f32::NEG_INFINITY; GLOBAL_FEATURES];
                    self.chunk(pts, pts.len() / 3, s, &mut max, Some(y))?;
                    Ok(max)
                },
            )
            .collect::<Result<Vec<_>>>()?;
        let global = column_max(maxes);
        // the global piece of conv11, once per shape, with the bias
        let mut g = self.conv11_bias.clone();
        matmul(
            &mut g,
            1,
            width,
            GLOBAL_FEATURES,
            Mat::rows(&global, GLOBAL_FEATURES),
            Mat::transposed(&self.conv11_global, GLOBAL_FEATURES),
            true,
            1,
        )?;
        let mut d = vec![0.0f32; n * PAIR_FEATURES];
        y11.par_chunks_mut(CHUNK * width).zip(d.par_chunks_mut(CHUNK * PAIR_FEATURES)).try_for_each(
            |(y, dd)| -> Result<()> {
                let rows = y.len() / width;
                for r in y.chunks_exact_mut(width) {
                    r.iter_mut().zip(&g).for_each(|(v, b)| *v = (*v + b).max(0.0));
                }
                let mut h = vec![0.0f32; rows * self.conv12.cout];
                self.conv12.apply(y, rows, &mut h)?;
                self.conv13.apply(&h, rows, dd)
            },
        )?;
        Ok((d, global))
    }
}

fn column_max(maxes: Vec<Vec<f32>>) -> Vec<f32> {
    maxes
        .into_iter()
        .reduce(|a, b| a.iter().zip(&b).map(|(x, y)| x.max(*y)).collect())
        .unwrap_or_else(|| vec![0.0; GLOBAL_FEATURES])
}
