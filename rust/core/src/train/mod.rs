//! Training (docs/training.md): the authors' losses, Adam with coupled L2, their learning-rate and
//! BatchNorm-momentum schedule and GAN step order, with checkpoints that resume bit for bit,
//! a JSON-lines log and a loss plot.

pub mod batch;
pub mod checkpoint;
pub mod config;
pub mod log;
pub mod losses;
pub mod optimizer;
pub mod trainer;

pub use config::TrainConfig;
pub use trainer::Trainer;
