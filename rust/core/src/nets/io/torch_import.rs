//! The authors' released PyTorch checkpoints (e.g. `chair_15.pth`, a zip with a pickled state
//! dict under "model_state_dict", keys prefixed "module." by DataParallel). candle's pickle
//! reader parses the pickle opcodes into tensor descriptions; it never executes pickled code.
//! Conv1d weights (out, in, 1) become our (out, in); the unused T-nets (pointnet.stn, .fstn)
//! and BatchNorm's num_batches_tracked are skipped.

use super::model_file::{check_tensor, Model, ModelMetadata};
use crate::nets::model::generator::{Generator, GeneratorConfig};
use crate::{Error, Result};
use candle_core::pickle::PthTensors;
use candle_core::Device;
use std::path::Path;

/// Reads a checkpoint into a model with `metadata` (its handle count is taken from the file).
pub fn import_checkpoint(path: &Path, metadata: ModelMetadata) -> Result<Model> {
    let bad = |message: String| Error::Model { path: path.display().to_string(), message };
    crate::files::open(path)?;
    let pth = ["model_state_dict", "state_dict"]
        .iter()
        .find_map(|k| PthTensors::new(path, Some(k)).ok().filter(|p| !p.tensor_infos().is_empty()))
        .or_else(|| PthTensors::new(path, None).ok().filter(|p| !p.tensor_infos().is_empty()))
        .ok_or_else(|| bad("not a PyTorch checkpoint with a state dict".into()))?;
    let prefix = if pth.tensor_infos().keys().any(|k| k.starts_with("module.")) { "module." } else { "" };
    let get = |name: &str| -> Result<candle_core::Tensor> {
        pth.get(&format!("{prefix}{name}"))
            .map_err(|e| bad(format!("tensor {name}: {e}")))?
            .ok_or_else(|| bad(format!("tensor {name} is missing (not a DeepMetaHandles checkpoint?)")))
    };
    let basis = get("conv33.weight")?;
    let handles = basis.dim(0)? / 3;
    let config = GeneratorConfig { handles, control_points: metadata.control_points };
    let generator = Generator::new(config, 0, &Device::Cpu)?;
    for e in generator.store.entries() {
        let t = get(&e.name)?.to_dtype(candle_core::DType::F32)?;
        // Conv1d kernels carry a trailing kernel-size axis of 1.
        let t = if t.rank() == 3 && t.dim(2)? == 1 { t.squeeze(2)? } else { t };
        check_tensor(&e.name, &t, e.var.dims()).map_err(bad)?;
        e.var.set(&t)?;
    }
    let metadata = ModelMetadata {
        handles,
        training_data: if metadata.training_data.is_empty() {
            format!("imported from {}", path.display())
        } else {
            metadata.training_data
        },
        ..metadata
    };
    super::self_test::check(&generator).map_err(bad)?;
    Ok(Model { generator, metadata, prior: None })
}
