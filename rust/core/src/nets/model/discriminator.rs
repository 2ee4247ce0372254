//! The discriminator of the adversarial loss: rendered silhouettes (B, 128, 128, 4), NHWC as
//! the renderer writes them, through three blocks of Conv2d(4x4, stride 2, pad 1, no bias) ->
//! BatchNorm2d -> LeakyReLU(0.2), then Linear(8192 -> 1). The convolutions run channel-last
//! as im2col + matmul (ops/im2col.rs). Initialised as the authors':
//! convs N(0, 0.02), BN scales N(1, 0.02), shifts 0, the Linear PyTorch's default.

use super::layers::{BatchNorm, Linear, Mode};
use super::param_store::ParamStore;
use crate::ops::batch_norm::Activation;
use crate::ops::im2col::{conv2d_rows, Window};
use crate::{Error, Result};
use candle_core::{DType, Device, Tensor, Var};

/// The renderer's silhouettes, as they come.
pub const IMAGE_SIZE: usize = crate::render::silhouette::SIZE;
pub const IMAGE_CHANNELS: usize = 4;
const WIDTH: usize = 32;
const LEAKY_SLOPE: f32 = 0.2;

pub struct Discriminator {
    pub store: ParamStore,
    pub convs: Vec<Var>,
    pub bns: Vec<BatchNorm>,
    pub fc: Linear,
}

impl Discriminator {
    pub fn new(seed: u64, device: &Device) -> Result<Discriminator> {
        let mut store = ParamStore::new(seed, device);
        let mut convs = Vec::new();
        let mut bns = Vec::new();
        for (i, cin) in [IMAGE_CHANNELS, WIDTH, WIDTH].into_iter().enumerate() {
            convs.push(store.normal(&format!("conv{}.weight", i + 1), &[WIDTH, cin, 4, 4], 0.0, 0.02)?);
            let bn = BatchNorm::new(&mut store, &format!("bn{}", i + 1), WIDTH)?;
            bn.weight.set(&store.normal_tensor(&[WIDTH], 1.0, 0.02)?)?;
            bns.push(bn);
        }
        let fc = Linear::new(&mut store, "fc", WIDTH * 16 * 16, 1, true)?;
        Ok(Discriminator { store, convs, bns, fc })
    }

    pub fn set_momentum(&self, m: f64) {
        self.bns.iter().for_each(|b| b.set_momentum(m));
    }

    /// Logits (B, 1); sigmoid of them is the authors' output (kept apart for a stable BCE).
    pub fn logits(&self, images: &Tensor, mode: Mode) -> Result<Tensor> {
        self.logits_with(images, mode, false)
    }

    /// The logits as the generator's judge, in training mode: the same values, but the
    /// convolution kernels are held fixed, so a backward pass through them computes the images'
    /// gradient alone (the generator's step does not train the discriminator).
    pub fn judge(&self, images: &Tensor) -> Result<Tensor> {
        self.logits_with(images, Mode::Train, true)
    }

    fn logits_with(&self, images: &Tensor, mode: Mode, frozen_kernels: bool) -> Result<Tensor> {
        let (b, h, w, ch) = images.dims4()?;
        if (h, w, ch) != (IMAGE_SIZE, IMAGE_SIZE, IMAGE_CHANNELS) {
            return Err(Error::InvalidArgument(format!(
                "the discriminator takes (B, {IMAGE_SIZE}, {IMAGE_SIZE}, {IMAGE_CHANNELS}) images, got {:?}",
                images.dims()
            )));
        }
        let window = Window { kernel: 4, stride: 2, padding: 1 };
        let mut x = images.clone();
        for (conv, bn) in self.convs.iter().zip(&self.bns) {
            let kernel = if frozen_kernels { conv.as_tensor().detach() } else { conv.as_tensor().clone() };
            let (rows, (hh, ww)) = conv2d_rows(&x, &kernel, window)?;
            let c = rows.dim(1)?;
            x = bn.forward_then(&rows, mode, Activation::Leaky(LEAKY_SLOPE))?.reshape((b, hh, ww, c))?;
        }
        // PyTorch flattens NCHW: feature c * 256 + h * 16 + w.
        self.fc.forward(&x.permute((0, 3, 1, 2))?.contiguous()?.flatten_from(1)?)
    }

    pub fn forward(&self, images: &Tensor, mode: Mode) -> Result<Tensor> {
        Ok(candle_nn::ops::sigmoid(&self.logits(images, mode)?)?)
    }
}

/// The discriminator's input (B, S, S, 4): channels [1, 1, 1, alpha], as the authors' RGBA
/// silhouette renders are (the shader's colour is constant white).
pub fn discriminator_images(silhouettes: &[Tensor]) -> Result<Tensor> {
    let first = silhouettes.first().ok_or_else(|| Error::InvalidArgument("no silhouettes to stack".into()))?;
    if first.dims() != [IMAGE_SIZE, IMAGE_SIZE] || silhouettes.iter().any(|s| s.dims() != first.dims()) {
        return Err(Error::InvalidArgument(format!(
            "the discriminator takes {IMAGE_SIZE}x{IMAGE_SIZE} silhouettes, got {:?}",
            silhouettes.iter().map(|s| s.dims().to_vec()).collect::<Vec<_>>()
        )));
    }
    let alpha = Tensor::stack(silhouettes, 0)?.unsqueeze(3)?;
    let (b, s) = (silhouettes.len(), IMAGE_SIZE);
    let white = Tensor::ones((b, s, s, IMAGE_CHANNELS - 1), DType::F32, first.device())?;
    Ok(Tensor::cat(&[&white, &alpha.to_dtype(DType::F32)?], 3)?)
}
