//! Models on disk: our safetensors model files, and the authors' PyTorch checkpoints imported
//! into them.

pub mod model_file;
pub mod torch_import;
