//! Models on disk: our safetensors model files, and the authors' PyTorch checkpoints imported
//! into them.

pub mod canonical;
pub mod keep_handles;
pub mod model_file;
pub mod self_test;
pub mod shipped;
pub mod torch_import;
