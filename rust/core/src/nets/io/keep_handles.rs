//! A model reduced to some of its handles. Every head but the basis head's last layer treats
//! each handle alone (the ranges, DeformNet's ratios, the normalization), so keeping the rows of
//! that layer which belong to the kept handles gives a smaller network whose handles, ranges and
//! coefficients are those of the kept handles in the full one. What is dropped is then gone
//! from the file, not only hidden: random variants, fits and the extension all see the same
//! handles.

use super::model_file::{Model, ModelMetadata, BASIS_TENSOR, HANDLE_NAMES};
use crate::nets::model::generator::{Generator, GeneratorConfig};
use crate::{Error, Result};
use candle_core::Tensor;

/// Metadata key recording which handles of the original model a reduced one keeps (JSON).
pub const METADATA_KEY: &str = "kept_handles";

/// The basis layer's bias, beside its weight (`BASIS_TENSOR`): both have 3 x handles rows.
const BASIS_BIAS: &str = "conv33.bias";

/// The model with handles `keep` only (distinct, in increasing order, at least one). Its
/// recorded metrics are cleared, since they measured the full model.
pub fn keep_handles(model: &Model, keep: &[usize]) -> Result<Model> {
    let m = model.metadata.handles;
    if keep.is_empty() || keep.windows(2).any(|w| w[0] >= w[1]) || keep.iter().any(|&j| j >= m) {
        return Err(Error::InvalidArgument(format!(
            "handles to keep: {keep:?}; give at least one handle of 0 to {}, each once, in increasing order",
            m.saturating_sub(1)
        )));
    }
    let config = GeneratorConfig { handles: keep.len(), ..model.generator.config };
    let generator = Generator::new(config, 0, model.generator.store.device())?;
    generator.meta.set_range_scale(model.generator.meta.range_scale());
    generator.meta.set_layout(model.generator.meta.layout());
    // Basis channel d * m + j is coordinate d of handle j.
    let rows: Vec<u32> = (0..3).flat_map(|d| keep.iter().map(move |&j| (d * m + j) as u32)).collect();
    let rows = Tensor::new(rows.as_slice(), model.generator.store.device())?;
    for e in generator.store.entries() {
        let source = model
            .generator
            .store
            .get(&e.name)
            .ok_or_else(|| Error::Network(format!("the model has no tensor {}", e.name)))?
            .var
            .as_tensor();
        let value = if e.name == BASIS_TENSOR || e.name == BASIS_BIAS {
            source.index_select(&rows, 0)?
        } else {
            source.clone()
        };
        e.var.set(&value)?;
    }
    Ok(Model { generator, metadata: reduced_metadata(&model.metadata, keep), prior: model.prior.clone() })
}

/// The handles of `model` that get a slider (`ModelMetadata::sliders`).
pub fn slider_indices(meta: &ModelMetadata) -> Vec<usize> {
    meta.sliders().iter().enumerate().filter(|(_, s)| **s).map(|(j, _)| j).collect()
}

fn reduced_metadata(meta: &ModelMetadata, keep: &[usize]) -> ModelMetadata {
    let mut out = ModelMetadata { handles: keep.len(), metrics: "{}".into(), ..meta.clone() };
    match meta.handle_names() {
        Some(names) => {
            let kept: Vec<&String> = keep.iter().map(|&j| &names[j]).collect();
            out.extra.insert(HANDLE_NAMES.into(), serde_json::to_string(&kept).unwrap_or_default());
        }
        None => {
            out.extra.remove(HANDLE_NAMES);
        }
    }
    // A model reduced twice records the handles of the first original.
    let before = meta
        .extra
        .get(METADATA_KEY)
        .and_then(|json| serde_json::from_str::<Kept>(json).ok())
        .filter(|k| k.kept.len() == meta.handles)
        .unwrap_or(Kept { of: meta.handles, kept: (0..meta.handles).collect() });
    let kept = Kept { of: before.of, kept: keep.iter().map(|&j| before.kept[j]).collect() };
    out.extra.insert(METADATA_KEY.into(), serde_json::to_string(&kept).unwrap_or_default());
    out
}

/// Handles `kept` of a model with `of` handles.
#[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
struct Kept {
    of: usize,
    kept: Vec<usize>,
}
