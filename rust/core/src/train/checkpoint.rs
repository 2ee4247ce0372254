//! Training checkpoints: everything a run needs to continue bit for bit — both networks'
//! parameters and BatchNorm statistics, both optimizers' moments and step counts, the
//! iteration reached and the config — in one safetensors file, written atomically (temp file,
//! then rename) so a run killed mid-write keeps its previous checkpoint.

use super::config::TrainConfig;
use super::optimizer::Adam;
use crate::nets::model::param_store::ParamStore;
use crate::{Error, Result};
use candle_core::safetensors::Load;
use candle_core::{Device, Tensor};
use safetensors::SafeTensors;
use std::collections::HashMap;
use std::path::Path;

const FORMAT: &str = "metahandles-checkpoint";

/// The networks and optimizers of a run, borrowed for saving or filled when loading.
pub struct TrainState<'a> {
    pub generator: &'a ParamStore,
    pub discriminator: &'a ParamStore,
    pub g_adam: &'a mut Adam,
    pub d_adam: &'a mut Adam,
}

/// Writes `state` after `iteration` iterations.
pub fn save(path: &Path, state: &TrainState<'_>, iteration: usize, config: &TrainConfig) -> Result<()> {
    let mut tensors: Vec<(String, Tensor)> = Vec::new();
    for (prefix, store) in [("g", state.generator), ("d", state.discriminator)] {
        for e in store.entries() {
            tensors.push((format!("{prefix}/{}", e.name), e.var.as_tensor().clone()));
        }
    }
    for (prefix, adam) in [("g_adam", &*state.g_adam), ("d_adam", &*state.d_adam)] {
        for (i, (m, v)) in adam.moments().iter().enumerate() {
            tensors.push((format!("{prefix}/m/{i}"), m.clone()));
            tensors.push((format!("{prefix}/v/{i}"), v.clone()));
        }
    }
    let meta: HashMap<String, String> = [
        ("format", FORMAT.to_string()),
        ("iteration", iteration.to_string()),
        ("g_adam_steps", state.g_adam.steps.to_string()),
        ("d_adam_steps", state.d_adam.steps.to_string()),
        ("config", serde_json::to_string(config).map_err(|e| Error::Network(e.to_string()))?),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    let bytes = crate::nets::io::canonical::encode(tensors, meta)
        .map_err(|e| Error::Network(format!("cannot encode the checkpoint {}: {e}", path.display())))?;
    crate::files::write(path, &bytes)
}

/// The config saved in a checkpoint, without loading the tensors.
pub fn read_config(path: &Path) -> Result<TrainConfig> {
    let bytes = crate::files::read(path)?;
    let (meta, _) = header(&bytes, path)?;
    config_of(&meta, path)
}

/// Restores `state` from `path`; returns the iteration to continue from.
pub fn load(path: &Path, state: &mut TrainState<'_>, device: &Device) -> Result<usize> {
    let bad = |message: String| Error::Model { path: path.display().to_string(), message };
    let bytes = crate::files::read(path)?;
    let (meta, st) = header(&bytes, path)?;
    let number = |key: &str| -> Result<u64> {
        meta.get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| bad(format!("checkpoint metadata has no valid {key:?}")))
    };
    let tensor = |name: &str| -> Result<Tensor> {
        let view = st.tensor(name).map_err(|_| bad(format!("tensor {name} is missing")))?;
        view.load(device).map_err(|e| bad(format!("tensor {name}: {e}")))
    };
    for (prefix, store) in [("g", state.generator), ("d", state.discriminator)] {
        for e in store.entries() {
            let t = tensor(&format!("{prefix}/{}", e.name))?;
            crate::nets::io::model_file::check_tensor(&e.name, &t, e.var.dims()).map_err(bad)?;
            e.var.set(&t)?;
        }
    }
    for (prefix, adam, steps) in [
        ("g_adam", &mut *state.g_adam, number("g_adam_steps")?),
        ("d_adam", &mut *state.d_adam, number("d_adam_steps")?),
    ] {
        let moments = (0..adam.moments().len())
            .map(|i| Ok((tensor(&format!("{prefix}/m/{i}"))?, tensor(&format!("{prefix}/v/{i}"))?)))
            .collect::<Result<Vec<_>>>()?;
        adam.restore(moments, steps)?;
    }
    // The run stops at its planned iterations, so a checkpoint past them is not one it wrote
    // (a resumed run would be recorded as trained that long).
    let iteration = number("iteration")?;
    let planned = config_of(&meta, path)?.iterations;
    match usize::try_from(iteration) {
        Ok(i) if i <= planned => Ok(i),
        _ => Err(bad(format!(
            "checkpoint metadata says iteration {iteration}, past the {planned} iterations of its run"
        ))),
    }
}

fn header<'b>(bytes: &'b [u8], path: &Path) -> Result<(HashMap<String, String>, SafeTensors<'b>)> {
    let bad = |message: String| Error::Model { path: path.display().to_string(), message };
    let (_, h) = SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
    let meta = h.metadata().clone().unwrap_or_default();
    if meta.get("format").map(String::as_str) != Some(FORMAT) {
        return Err(bad("not a metahandles training checkpoint".into()));
    }
    let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("damaged or truncated ({e})")))?;
    Ok((meta, st))
}

fn config_of(meta: &HashMap<String, String>, path: &Path) -> Result<TrainConfig> {
    let text = meta
        .get("config")
        .ok_or_else(|| Error::Model { path: path.display().to_string(), message: "no config".into() })?;
    serde_json::from_str(text)
        .map_err(|e| Error::Model { path: path.display().to_string(), message: format!("bad config: {e}") })
}
