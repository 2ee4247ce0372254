//! torch.optim.Adam with coupled L2 weight decay, as the authors train (not AdamW): the decay
//! is added to the gradient before the moments, so it is scaled by Adam's normalisation too.
//! The moments are plain tensors so that checkpoints can save and restore them exactly.

use crate::{Error, Result};
use candle_core::backprop::GradStore;
use candle_core::{Tensor, Var};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AdamConfig {
    pub lr: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    pub weight_decay: f64,
}

impl AdamConfig {
    /// The authors' generator settings (train.py): lr 1e-4, betas (0.9, 0.999), eps 1e-8, L2 1e-4.
    pub fn generator() -> AdamConfig {
        AdamConfig { lr: 1e-4, beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 1e-4 }
    }

    /// The discriminator: the same with L2 1e-3.
    pub fn discriminator() -> AdamConfig {
        AdamConfig { weight_decay: 1e-3, ..AdamConfig::generator() }
    }
}

pub struct Adam {
    pub config: AdamConfig,
    params: Vec<Var>,
    /// First and second moments, one pair per parameter.
    moments: Vec<(Tensor, Tensor)>,
    /// Steps taken (PyTorch's per-parameter `step`, the same for all here).
    pub steps: u64,
}

impl Adam {
    pub fn new(params: Vec<Var>, config: AdamConfig) -> Result<Adam> {
        let moments = params
            .iter()
            .map(|p| Ok((p.as_tensor().zeros_like()?, p.as_tensor().zeros_like()?)))
            .collect::<Result<Vec<_>>>()?;
        Ok(Adam { config, params, moments, steps: 0 })
    }

    pub fn set_learning_rate(&mut self, lr: f64) {
        self.config.lr = lr;
    }

    /// One step on the gradients in `grads`; parameters without a gradient are left alone
    /// (PyTorch skips them too, moments and all).
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.steps += 1;
        let c = self.config;
        let t = self.steps as i32;
        let (bias1, bias2) = (1.0 - c.beta1.powi(t), 1.0 - c.beta2.powi(t));
        for (p, (m, v)) in self.params.iter().zip(self.moments.iter_mut()) {
            let Some(g) = grads.get(p.as_tensor()) else { continue };
            // Gradients carry the graph of the step that made them; moments built on them would
            // keep every step's graph alive through the chain m_t -> m_{t-1}: detach all of it.
            let (g, theta) = (g.detach(), p.as_tensor().detach());
            let g = if c.weight_decay != 0.0 { (g + (&theta * c.weight_decay)?)? } else { g };
            *m = ((&*m * c.beta1)? + (&g * (1.0 - c.beta1))?)?.detach();
            *v = ((&*v * c.beta2)? + (g.sqr()? * (1.0 - c.beta2))?)?.detach();
            // PyTorch: denom = sqrt(v) / sqrt(bias2) + eps; step = lr / bias1
            let denom = ((v.sqrt()? / bias2.sqrt())? + c.eps)?;
            let update = ((&*m / denom)? * (c.lr / bias1))?;
            p.set(&(theta - update)?)?;
        }
        Ok(())
    }

    /// Moments in parameter order (for checkpoints).
    pub fn moments(&self) -> &[(Tensor, Tensor)] {
        &self.moments
    }

    /// Restores moments saved by `moments` (same parameters, same order, same shapes).
    pub fn restore(&mut self, moments: Vec<(Tensor, Tensor)>, steps: u64) -> Result<()> {
        if moments.len() != self.params.len() {
            return Err(Error::Network(format!(
                "the checkpoint has {} optimizer moments, the network {} parameters",
                moments.len(),
                self.params.len()
            )));
        }
        for (p, (m, v)) in self.params.iter().zip(&moments) {
            if m.dims() != p.as_tensor().dims() || v.dims() != p.as_tensor().dims() {
                return Err(Error::Network(format!(
                    "optimizer moments {:?} do not match a parameter {:?}",
                    m.dims(),
                    p.as_tensor().dims()
                )));
            }
        }
        self.moments = moments;
        self.steps = steps;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    /// Two steps of torch.optim.Adam(lr=0.1, weight_decay=0.5) on f(x) = sum(x^2) from x = [1, -2],
    /// worked by hand: g = 2x + 0.5x; m, v as PyTorch; x -= lr m_hat / (sqrt(v_hat) + eps).
    #[test]
    fn matches_pytorch_adam_with_l2_by_hand() {
        let x = Var::new(&[1.0f32, -2.0], &Device::Cpu).unwrap();
        let config = AdamConfig { lr: 0.1, beta1: 0.9, beta2: 0.999, eps: 1e-8, weight_decay: 0.5 };
        let mut adam = Adam::new(vec![x.clone()], config).unwrap();
        let mut expected = [1.0f64, -2.0];
        let (mut m, mut v) = ([0.0f64; 2], [0.0f64; 2]);
        for t in 1..=2 {
            let loss = x.as_tensor().sqr().unwrap().sum_all().unwrap();
            adam.step(&loss.backward().unwrap()).unwrap();
            for i in 0..2 {
                let g = 2.0 * expected[i] + 0.5 * expected[i];
                m[i] = 0.9 * m[i] + 0.1 * g;
                v[i] = 0.999 * v[i] + 0.001 * g * g;
                let mh = m[i] / (1.0 - 0.9f64.powi(t));
                let vh = v[i] / (1.0 - 0.999f64.powi(t));
                expected[i] -= 0.1 * mh / (vh.sqrt() + 1e-8);
            }
        }
        let got = x.as_tensor().to_vec1::<f32>().unwrap();
        for (g, e) in got.iter().zip(expected) {
            assert!((*g as f64 - e).abs() < 1e-6, "{got:?} vs {expected:?}");
        }
    }

    #[test]
    fn parameters_without_gradient_are_untouched() {
        let x = Var::new(&[1.0f32], &Device::Cpu).unwrap();
        let y = Var::new(&[3.0f32], &Device::Cpu).unwrap();
        let mut adam = Adam::new(vec![x.clone(), y.clone()], AdamConfig::generator()).unwrap();
        let loss = x.as_tensor().sqr().unwrap().sum_all().unwrap();
        adam.step(&loss.backward().unwrap()).unwrap();
        assert_eq!(y.as_tensor().to_vec1::<f32>().unwrap(), vec![3.0]);
        assert_ne!(x.as_tensor().to_vec1::<f32>().unwrap(), vec![1.0]);
    }
}
