//! The named tensors of a network: trainable parameters and BatchNorm running statistics, in
//! creation order, under the authors' PyTorch names (so model files and imported checkpoints
//! share one naming).

use crate::{Error, Result};
use candle_core::{DType, Device, Tensor, Var};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Receives gradients and optimizer steps.
    Parameter,
    /// BatchNorm running statistics: saved, never trained.
    Buffer,
}

pub struct Entry {
    pub name: String,
    pub var: Var,
    pub kind: Kind,
}

/// Builds and owns a network's tensors. Initialisation is seeded: the same seed and the same
/// construction order give the same weights.
pub struct ParamStore {
    entries: Vec<Entry>,
    rng: ChaCha8Rng,
    device: Device,
}

impl ParamStore {
    pub fn new(seed: u64, device: &Device) -> ParamStore {
        ParamStore { entries: Vec::new(), rng: ChaCha8Rng::seed_from_u64(seed), device: device.clone() }
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    pub fn get(&self, name: &str) -> Option<&Entry> {
        self.entries.iter().find(|e| e.name == name)
    }

    /// The tensors an optimizer updates.
    pub fn parameters(&self) -> Vec<Var> {
        self.entries.iter().filter(|e| e.kind == Kind::Parameter).map(|e| e.var.clone()).collect()
    }

    /// PyTorch's default for Conv1d/Conv2d/Linear weights and biases: U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
    pub fn uniform(&mut self, name: &str, shape: &[usize], fan_in: usize) -> Result<Var> {
        let bound = 1.0 / (fan_in as f32).sqrt();
        let n = shape.iter().product();
        let v: Vec<f32> = (0..n).map(|_| (self.rng.random::<f32>() * 2.0 - 1.0) * bound).collect();
        self.add(name, Tensor::from_vec(v, shape, &self.device)?, Kind::Parameter)
    }

    /// N(mean, std), by Box-Muller on the store's stream.
    pub fn normal(&mut self, name: &str, shape: &[usize], mean: f32, std: f32) -> Result<Var> {
        let t = self.normal_tensor(shape, mean, std)?;
        self.add(name, t, Kind::Parameter)
    }

    /// Values from N(mean, std), registered nowhere (to re-initialise an existing tensor).
    pub fn normal_tensor(&mut self, shape: &[usize], mean: f32, std: f32) -> Result<Tensor> {
        let n: usize = shape.iter().product();
        let mut v = Vec::with_capacity(n);
        while v.len() < n {
            let (u1, u2): (f64, f64) = (self.rng.random(), self.rng.random());
            let r = (-2.0 * (1.0 - u1).ln()).sqrt();
            let t = std::f64::consts::TAU * u2;
            v.push(mean + std * (r * t.cos()) as f32);
            if v.len() < n {
                v.push(mean + std * (r * t.sin()) as f32);
            }
        }
        Ok(Tensor::from_vec(v, shape, &self.device)?)
    }

    pub fn constant(&mut self, name: &str, len: usize, value: f32, kind: Kind) -> Result<Var> {
        self.add(name, (Tensor::ones(len, DType::F32, &self.device)? * value as f64)?, kind)
    }

    fn add(&mut self, name: &str, t: Tensor, kind: Kind) -> Result<Var> {
        if self.get(name).is_some() {
            return Err(Error::Network(format!("parameter {name} is defined twice")));
        }
        let var = Var::from_tensor(&t)?;
        self.entries.push(Entry { name: name.to_string(), var: var.clone(), kind });
        Ok(var)
    }
}
