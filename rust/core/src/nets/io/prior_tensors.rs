//! Where a model file keeps its shape prior (`orient::ShapePrior`): the tensors
//! `shape_prior.descriptors` (n x LENGTH, f32) and `shape_prior.others` (k x LENGTH, f32, left
//! out when there are none), and the metadata key `shape_prior` (JSON: descriptor layout,
//! threshold, its calibration, where the descriptors came from).

use crate::orient::descriptor::{LENGTH, VERSION};
use crate::orient::prior::{PriorInfo, ShapePrior};
use crate::{Error, Result};
use candle_core::{Device, Tensor};
use safetensors::{Dtype, SafeTensors};
use std::collections::HashMap;

pub const TENSOR: &str = "shape_prior.descriptors";
pub const OTHERS: &str = "shape_prior.others";
pub const METADATA_KEY: &str = "shape_prior";

/// Whether a tensor of a model file belongs to its prior.
pub fn is_prior_tensor(name: &str) -> bool {
    name == TENSOR || name == OTHERS
}

/// The prior a file carries: None when it has none, or one of another descriptor layout (an
/// older metahandles wrote it); an error, through `bad`, when it is there but damaged.
pub fn read(
    st: &SafeTensors<'_>,
    metadata: &HashMap<String, String>,
    bad: impl Fn(String) -> Error,
) -> Result<Option<ShapePrior>> {
    let Some(text) = metadata.get(METADATA_KEY) else { return Ok(None) };
    let info: PriorInfo =
        serde_json::from_str(text).map_err(|e| bad(format!("metadata {METADATA_KEY:?} is not readable ({e})")))?;
    if info.descriptor != VERSION {
        return Ok(None);
    }
    let rows = |name: &str| -> Result<Vec<Vec<f32>>> {
        let view = st.tensor(name).map_err(|_| bad(format!("metadata names a shape prior but {name} is missing")))?;
        let shape = view.shape();
        if view.dtype() != Dtype::F32 || shape.len() != 2 || shape[1] != LENGTH {
            return Err(bad(format!("{name} is {:?} {shape:?}, expected F32 (n, {LENGTH})", view.dtype())));
        }
        let values: Vec<f32> =
            view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
        Ok(values.chunks_exact(LENGTH).map(<[f32]>::to_vec).collect())
    };
    let descriptors = rows(TENSOR)?;
    let others = if st.names().contains(&OTHERS) { rows(OTHERS)? } else { Vec::new() };
    ShapePrior::with_info(descriptors, others, info).map(Some).map_err(|e| bad(e.to_string()))
}

/// A prior as a file holds it: named tensors, and one metadata entry (key, JSON).
pub type PriorEntries = (Vec<(String, Tensor)>, (String, String));

/// The prior's tensors and its metadata entry, to be written beside the network's.
pub fn write(prior: &ShapePrior) -> Result<PriorEntries> {
    let tensor = |rows: &[Vec<f32>]| {
        let flat: Vec<f32> = rows.iter().flatten().copied().collect();
        Tensor::from_vec(flat, (rows.len(), LENGTH), &Device::Cpu)
    };
    let mut tensors = vec![(TENSOR.to_string(), tensor(&prior.descriptors)?)];
    if !prior.others.is_empty() {
        tensors.push((OTHERS.to_string(), tensor(&prior.others)?));
    }
    let info = serde_json::to_string(&prior.info).map_err(|e| Error::InvalidArgument(e.to_string()))?;
    Ok((tensors, (METADATA_KEY.to_string(), info)))
}
