//! Models on disk: our safetensors model files (`Model`: networks, metadata, shape prior), the
//! shipped ones by name, and the authors' PyTorch checkpoints imported into them.

pub mod canonical;
pub mod keep_handles;
pub mod model_file;
pub mod prior_tensors;
pub mod self_test;
pub mod shipped;
pub mod torch_import;
