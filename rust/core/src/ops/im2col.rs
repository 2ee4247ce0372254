//! 2-D convolution as im2col + matmul, channel-last, for the discriminator: candle's CPU
//! conv2d backward computes the kernel gradient as a dilated convolution with the whole output
//! gradient as kernel, which takes seconds per step at 128x128. Here one custom op gathers the
//! patches and multiplies them by the kernel; its backward scatters the patches' gradient back
//! (col2im) and computes only the gradients the graph asks for. candle's matmul would compute
//! both of its operands' and hold a zeroed gradient for the patches, where the discriminator's
//! step sees detached renders (no image gradient) and the generator is judged by a frozen
//! discriminator (no kernel gradient).

use super::gemm::{self, Mat};
use super::storage;
use crate::{Error, Result};
use candle_core::{CpuStorage, CustomOp2, Layout, Shape, Tensor};
use rayon::prelude::*;
use std::sync::Mutex;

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

impl Patches {
    /// Gather (im2col): (B, H, W, C) -> (B * Ho * Wo, k * k * C), row (b, oy, ox), column
    /// (ky, kx, c).
    fn gather(&self, x: &[f32]) -> (Vec<f32>, Shape) {
        let (b, h, wd, c) = self.dims;
        let (ho, wo, cols) = self.output();
        let mut out = vec![0.0f32; b * ho * wo * cols];
        out.par_chunks_mut(cols).enumerate().for_each(|(row, dst)| {
            let (image, oy, ox) = (row / (ho * wo), (row / wo) % ho, row % wo);
            let x = &x[image * h * wd * c..];
            self.taps(oy, ox, |t, pixel| dst[t * c..][..c].copy_from_slice(&x[pixel * c..][..c]));
        });
        (out, Shape::from((b * ho * wo, cols)))
    }

    /// Scatter (col2im), the adjoint of gather: back to (B, H, W, C), overlapping patches summed.
    fn scatter(&self, g: &[f32]) -> (Vec<f32>, Shape) {
        let (b, h, wd, c) = self.dims;
        let (ho, wo, cols) = self.output();
        let mut out = vec![0.0f32; b * h * wd * c];
        // one image per task: patches of different images never overlap
        out.par_chunks_mut(h * wd * c).enumerate().for_each(|(image, img)| {
            for oy in 0..ho {
                for ox in 0..wo {
                    let row = &g[((image * ho + oy) * wo + ox) * cols..][..cols];
                    self.taps(oy, ox, |t, pixel| {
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

/// The patches times the kernel matrix (k * k * Cin, Cout): (B * Ho * Wo, Cout). Both
/// matmuls of the backward pass are the gemm calls candle's matmul makes (same kernel, strides
/// and threads), so the gradients are candle's to the bit.
struct ConvRowsOp {
    patches: Patches,
    /// The forward pass's patches, for the kernel's gradient.
    cols: Mutex<Option<Vec<f32>>>,
}

fn product(m: usize, n: usize, k: usize, a: Mat<'_>, b: Mat<'_>) -> candle_core::Result<Vec<f32>> {
    gemm::product(m, n, k, a, b).map_err(|e| failure(&e.to_string()))
}

/// A CPU tensor's contiguous f32 values, borrowed, handed to `f`.
fn with_values<T>(t: &Tensor, what: &str, f: impl FnOnce(&[f32]) -> candle_core::Result<T>) -> candle_core::Result<T> {
    let t = t.contiguous()?;
    let (values, layout) = t.storage_and_layout();
    f(storage::cpu_f32s(&values, layout, "conv rows", what)?)
}

impl CustomOp2 for ConvRowsOp {
    fn name(&self) -> &'static str {
        "conv-rows"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
    ) -> candle_core::Result<(CpuStorage, Shape)> {
        let x = storage::f32s(s1, l1, self.name(), "the images")?;
        let w = storage::f32s(s2, l2, self.name(), "the kernel")?;
        let (cols, shape) = self.patches.gather(x);
        let (rows, k) = shape.dims2()?;
        let cout = l2.shape().dims2()?.1;
        let out = product(rows, cout, k, Mat::rows(&cols, k), Mat::rows(w, cout))?;
        *self.cols.lock().map_err(|_| failure("a poisoned lock"))? = Some(cols);
        Ok((CpuStorage::F32(out), Shape::from((rows, cout))))
    }

    fn bwd(
        &self,
        x: &Tensor,
        w: &Tensor,
        _res: &Tensor,
        grad: &Tensor,
    ) -> candle_core::Result<(Option<Tensor>, Option<Tensor>)> {
        let (k, cout) = w.dims2()?;
        let rows = grad.dim(0)?;
        let dev = x.device();
        with_values(grad, "the gradient", |g| {
            let dw = if w.track_op() {
                let saved = self.cols.lock().map_err(|_| failure("a poisoned lock"))?;
                let cols = saved.as_ref().ok_or_else(|| failure("backward before forward"))?;
                let dw = product(k, cout, rows, Mat::transposed(cols, k), Mat::rows(g, cout))?;
                Some(Tensor::from_vec(dw, (k, cout), dev)?)
            } else {
                None
            };
            let dx = if x.track_op() {
                let dcols = with_values(w, "the kernel", |w| {
                    product(rows, k, cout, Mat::rows(g, cout), Mat::transposed(w, cout))
                })?;
                let (dx, shape) = self.patches.scatter(&dcols);
                Some(Tensor::from_vec(dx, shape, dev)?)
            } else {
                None
            };
            Ok((dx, dw))
        })
    }
}

fn failure(what: &str) -> candle_core::Error {
    candle_core::Error::Msg(format!("conv rows: {what}"))
}

/// Convolution of channel-last images x (B, H, W, Cin) by a PyTorch-layout kernel
/// (Cout, Cin, k, k), no bias: (B * Ho * Wo, Cout) rows, with the output size. A detached
/// input or kernel gets no gradient computed.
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
    // column (ky, kx, c) of the patches meets kernel[o, c, ky, kx]
    let w = kernel.permute((2, 3, 1, 0))?.reshape((kh * kw * cin, cout))?.contiguous()?;
    let op = ConvRowsOp { patches: Patches { window, dims: (b, h, wd, c) }, cols: Mutex::new(None) };
    Ok((x.contiguous()?.apply_op2(&w, op)?, (window.output(h), window.output(wd))))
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
        let dims = (2, 9, 7, 3);
        let window = Window { kernel: 4, stride: 2, padding: 1 };
        let x = pseudo_random(2 * 9 * 7 * 3, 5);
        let p = Patches { window, dims };
        let (cols, shape) = p.gather(&x);
        let y = pseudo_random(cols.len(), 6);
        let (back, back_shape) = p.scatter(&y);
        let dot = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(a, b)| (a * b) as f64).sum::<f64>();
        let (lhs, rhs) = (dot(&cols, &y), dot(&x, &back));
        assert!((lhs - rhs).abs() < 1e-4 * lhs.abs().max(1.0), "{lhs} vs {rhs}");
        assert_eq!((shape.dims(), back_shape.dims()), (&[2 * 4 * 3, 48][..], &[2, 9, 7, 3][..]));
    }

    /// The backward pass computes a gradient only for an input that tracks one: the
    /// discriminator's step (detached renders) and the generator's (a frozen kernel).
    #[test]
    fn a_detached_input_gets_no_gradient_computed() {
        let dev = Device::Cpu;
        let window = Window { kernel: 4, stride: 2, padding: 1 };
        let (b, h, w, c, cout) = (2, 8, 8, 3, 4);
        let x = Var::from_vec(pseudo_random(b * h * w * c, 7), (b, h, w, c), &dev).unwrap();
        let k = Var::from_vec(pseudo_random(48 * cout, 8), (48, cout), &dev).unwrap();
        let op = || ConvRowsOp { patches: Patches { window, dims: (b, h, w, c) }, cols: Mutex::new(None) };
        let grads = |x: &Tensor, k: &Tensor| {
            let o = op();
            let out = x.apply_op2_no_bwd(k, &o).unwrap();
            let g = Tensor::from_vec(pseudo_random(out.elem_count(), 9), out.dims(), &dev).unwrap();
            o.bwd(x, k, &out, &g).unwrap()
        };
        let (dx, dk) = grads(x.as_tensor(), k.as_tensor());
        let (none, dk_alone) = grads(&x.as_tensor().detach(), k.as_tensor());
        let (dx_alone, none_too) = grads(x.as_tensor(), &k.as_tensor().detach());
        assert!(none.is_none() && none_too.is_none());
        let same =
            |a: Option<Tensor>, b: Option<Tensor>| a.unwrap().to_vec2::<f32>().ok() == b.unwrap().to_vec2::<f32>().ok();
        assert!(same(dk, dk_alone));
        let flat = |t: Option<Tensor>| t.unwrap().flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(flat(dx), flat(dx_alone));
    }

    #[test]
    fn a_kernel_larger_than_the_padded_input_is_refused() {
        let dev = Device::Cpu;
        let x = Tensor::zeros((1, 1, 1, 1), candle_core::DType::F32, &dev).unwrap();
        let k = Tensor::zeros((1, 1, 4, 4), candle_core::DType::F32, &dev).unwrap();
        assert!(conv2d_rows(&x, &k, Window { kernel: 4, stride: 2, padding: 1 }).is_err());
    }
}
