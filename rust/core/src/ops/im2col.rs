//! 2-D convolution as im2col + matmul, channel-last, for the discriminator: candle's CPU
//! conv2d backward computes the kernel gradient as a dilated convolution with the whole output
//! gradient as kernel, which takes seconds per step at 128x128. Here the patches are gathered
//! by a custom op whose backward scatters them back (col2im), and the rest is one matmul.

use super::storage;
use crate::{Error, Result};
use candle_core::{CpuStorage, CustomOp1, Layout, Shape, Tensor};
use rayon::prelude::*;

/// Square kernel, stride and zero padding of a convolution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Window {
    pub kernel: usize,
    pub stride: usize,
    pub padding: usize,
}

impl Window {
    pub fn output(&self, input: usize) -> usize {
        (input + 2 * self.padding - self.kernel) / self.stride + 1
    }
}

/// Where a convolution's patches lie: the window over images of dims (B, H, W, C).
#[derive(Debug, Clone, Copy)]
struct Patches {
    window: Window,
    dims: (usize, usize, usize, usize),
}

impl Patches {
    /// Output rows and columns, and the length k * k * C of a patch.
    fn output(&self) -> (usize, usize, usize) {
        let (_, h, wd, c) = self.dims;
        (self.window.output(h), self.window.output(wd), self.window.kernel * self.window.kernel * c)
    }

    /// Calls `tap(t, pixel)` for each kernel position t = ky * k + kx of output pixel (oy, ox)
    /// that reads an input pixel (y * W + x within its image); positions in the padding are
    /// left out.
    fn taps(&self, oy: usize, ox: usize, mut tap: impl FnMut(usize, usize)) {
        let (w, (_, h, wd, _)) = (self.window, self.dims);
        for ky in 0..w.kernel {
            let Some(y) = (oy * w.stride + ky).checked_sub(w.padding).filter(|&y| y < h) else { continue };
            for kx in 0..w.kernel {
                if let Some(x) = (ox * w.stride + kx).checked_sub(w.padding).filter(|&x| x < wd) {
                    tap(ky * w.kernel + kx, y * wd + x);
                }
            }
        }
    }
}

/// The patches as a custom op. Gather (im2col): (B, H, W, C) -> (B * Ho * Wo, k * k * C), row
/// (b, oy, ox), column (ky, kx, c). Scatter (col2im), its adjoint: back to (B, H, W, C),
/// overlapping patches summed. Each one's backward is the other.
#[derive(Debug, Clone, Copy)]
enum PatchOp {
    Gather(Patches),
    Scatter(Patches),
}

impl PatchOp {
    fn gather(p: &Patches, x: &[f32]) -> (Vec<f32>, Shape) {
        let (b, h, wd, c) = p.dims;
        let (ho, wo, cols) = p.output();
        let mut out = vec![0.0f32; b * ho * wo * cols];
        out.par_chunks_mut(cols).enumerate().for_each(|(row, dst)| {
            let (image, oy, ox) = (row / (ho * wo), (row / wo) % ho, row % wo);
            let x = &x[image * h * wd * c..];
            p.taps(oy, ox, |t, pixel| dst[t * c..][..c].copy_from_slice(&x[pixel * c..][..c]));
        });
        (out, Shape::from((b * ho * wo, cols)))
    }

    fn scatter(p: &Patches, g: &[f32]) -> (Vec<f32>, Shape) {
        let (b, h, wd, c) = p.dims;
        let (ho, wo, cols) = p.output();
        let mut out = vec![0.0f32; b * h * wd * c];
        // one image per task: patches of different images never overlap
        out.par_chunks_mut(h * wd * c).enumerate().for_each(|(image, img)| {
            for oy in 0..ho {
                for ox in 0..wo {
                    let row = &g[((image * ho + oy) * wo + ox) * cols..][..cols];
                    p.taps(oy, ox, |t, pixel| {
                        for (d, s) in img[pixel * c..][..c].iter_mut().zip(&row[t * c..][..c]) {
                            *d += s;
                        }
                    });
                }
            }
        });
        (out, Shape::from((b, h, wd, c)))
    }
}

impl CustomOp1 for PatchOp {
    fn name(&self) -> &'static str {
        match self {
            PatchOp::Gather(_) => "im2col",
            PatchOp::Scatter(_) => "col2im",
        }
    }

    fn cpu_fwd(&self, storage: &CpuStorage, layout: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = storage::f32s(storage, layout, self.name(), "the input")?;
        let (out, shape) = match self {
            PatchOp::Gather(p) => Self::gather(p, x),
            PatchOp::Scatter(p) => Self::scatter(p, x),
        };
        Ok((CpuStorage::F32(out), shape))
    }

    fn bwd(&self, _arg: &Tensor, _res: &Tensor, grad: &Tensor) -> candle_core::Result<Option<Tensor>> {
        let adjoint = match *self {
            PatchOp::Gather(p) => PatchOp::Scatter(p),
            PatchOp::Scatter(p) => PatchOp::Gather(p),
        };
        Ok(Some(grad.contiguous()?.apply_op1_no_bwd(&adjoint)?))
    }
}

/// Convolution of channel-last images x (B, H, W, Cin) by a PyTorch-layout kernel
/// (Cout, Cin, k, k), no bias: (B * Ho * Wo, Cout) rows, with the output size.
pub fn conv2d_rows(x: &Tensor, kernel: &Tensor, window: Window) -> Result<(Tensor, (usize, usize))> {
    let (b, h, wd, c) = x.dims4()?;
    let (cout, cin, kh, kw) = kernel.dims4()?;
    if cin != c
        || kh != window.kernel
        || kw != window.kernel
        || h + 2 * window.padding < kh
        || wd + 2 * window.padding < kw
    {
        return Err(Error::InvalidArgument(format!(
            "conv2d of {:?} by a kernel {:?} with {window:?}",
            x.dims(),
            kernel.dims()
        )));
    }
    let cols = x.contiguous()?.apply_op1(PatchOp::Gather(Patches { window, dims: (b, h, wd, c) }))?;
    // column (ky, kx, c) of the patches meets kernel[o, c, ky, kx]
    let w = kernel.permute((2, 3, 1, 0))?.reshape((kh * kw * cin, cout))?;
    Ok((cols.matmul(&w)?, (window.output(h), window.output(wd))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn pseudo_random(n: usize, seed: u32) -> Vec<f32> {
        (0..n)
            .map(|i| (((i as u32).wrapping_mul(2654435761).wrapping_add(seed) >> 8) % 1000) as f32 / 500.0 - 1.0)
            .collect()
    }

    /// Same values and gradients as candle's own conv2d (NCHW), which is slow but correct for
    /// square images (its backward fails on others).
    #[test]
    fn matches_candle_conv2d_forward_and_backward() {
        let dev = Device::Cpu;
        let (b, h, w, c, cout) = (2, 10, 10, 3, 5);
        let window = Window { kernel: 4, stride: 2, padding: 1 };
        let x = Var::from_vec(pseudo_random(b * h * w * c, 1), (b, h, w, c), &dev).unwrap();
        let k = Var::from_vec(pseudo_random(cout * c * 16, 2), (cout, c, 4, 4), &dev).unwrap();
        let (rows, (ho, wo)) = conv2d_rows(x.as_tensor(), k.as_tensor(), window).unwrap();
        let ours = rows.reshape((b, ho, wo, cout)).unwrap();
        let reference = x
            .as_tensor()
            .permute((0, 3, 1, 2))
            .unwrap()
            .conv2d(k.as_tensor(), 1, 2, 1, 1)
            .unwrap()
            .permute((0, 2, 3, 1))
            .unwrap();
        assert_eq!(reference.dims(), ours.dims());
        let diff = (&ours - &reference).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
        assert!(diff < 1e-5, "forward differs by {diff}");

        // a loss that weighs every output differently, so every gradient entry is tested
        let weights = Tensor::from_vec(pseudo_random(b * ho * wo * cout, 3), (b, ho, wo, cout), &dev).unwrap();
        let g_ours = (&ours * &weights).unwrap().sum_all().unwrap().backward().unwrap();
        let g_ref = (&reference * &weights).unwrap().sum_all().unwrap().backward().unwrap();
        for v in [&x, &k] {
            let (a, r) = (g_ours.get(v.as_tensor()).unwrap(), g_ref.get(v.as_tensor()).unwrap());
            let diff = (a - r).unwrap().abs().unwrap().max_all().unwrap().to_scalar::<f32>().unwrap();
            assert!(diff < 1e-4, "gradient differs by {diff}");
        }
    }

    /// col2im is the adjoint of im2col: <im2col(x), y> = <x, col2im(y)>, on a non-square image.
    #[test]
    fn col2im_is_the_adjoint_of_im2col() {
        let dev = Device::Cpu;
        let dims = (2, 9, 7, 3);
        let window = Window { kernel: 4, stride: 2, padding: 1 };
        let x = Tensor::from_vec(pseudo_random(2 * 9 * 7 * 3, 5), dims, &dev).unwrap();
        let cols = x.apply_op1_no_bwd(&PatchOp::Gather(Patches { window, dims })).unwrap();
        let y = Tensor::from_vec(pseudo_random(cols.elem_count(), 6), cols.dims(), &dev).unwrap();
        let back = y.apply_op1_no_bwd(&PatchOp::Scatter(Patches { window, dims })).unwrap();
        let lhs = (&cols * &y).unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
        let rhs = (&x * &back).unwrap().sum_all().unwrap().to_scalar::<f32>().unwrap();
        assert!((lhs - rhs).abs() < 1e-3 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
        assert_eq!(cols.dims(), &[2 * 4 * 3, 48]);
    }

    #[test]
    fn a_kernel_larger_than_the_padded_input_is_refused() {
        let dev = Device::Cpu;
        let x = Tensor::zeros((1, 1, 1, 1), candle_core::DType::F32, &dev).unwrap();
        let k = Tensor::zeros((1, 1, 4, 4), candle_core::DType::F32, &dev).unwrap();
        assert!(conv2d_rows(&x, &k, Window { kernel: 4, stride: 2, padding: 1 }).is_err());
    }
}
