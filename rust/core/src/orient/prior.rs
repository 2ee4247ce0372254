//! A model's own notion of upright: the descriptors of its training shapes, each in the models'
//! frame; and of shapes of other categories (counter-examples), so that "does this look like a
//! chair" is asked against "or like a table": the category score is the distance to the nearest
//! own shape over the distance to the nearest counter-example, each in its best frame, and a
//! score above the calibrated threshold gets a warning. It lives in the model file: the tensors
//! `shape_prior.descriptors` (n x LENGTH, f32) and `shape_prior.others` (k x LENGTH, optional)
//! and the metadata key `shape_prior` (JSON: descriptor layout, threshold, its calibration).
//! Model files without it still load; detection then falls back to heuristics.

use super::descriptor::{self, LENGTH, VERSION};
use crate::{Error, Result};
use safetensors::tensor::TensorView;
use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

pub const TENSOR: &str = "shape_prior.descriptors";
pub const OTHERS: &str = "shape_prior.others";
pub const METADATA_KEY: &str = "shape_prior";

/// How the category threshold was set, kept for `metahandles model` and reports.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Held-out shapes of the model's category, and how many of them the threshold flags.
    pub in_category: usize,
    pub false_alarms: usize,
    /// Held-out shapes of other categories, and how many of them it lets pass.
    pub other: usize,
    pub misses: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PriorInfo {
    pub descriptor: String,
    /// Category score above which a shape is not taken for the model's category.
    pub threshold: Option<f64>,
    pub calibration: Option<Calibration>,
    /// Where the descriptors came from (dataset folders, shape counts).
    pub source: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct ShapePrior {
    pub descriptors: Vec<Vec<f32>>,
    /// Counter-examples: shapes of other categories (may be empty).
    pub others: Vec<Vec<f32>>,
    pub info: PriorInfo,
}

fn nearest(set: &[Vec<f32>], d: &[f32]) -> f64 {
    set.iter().map(|r| descriptor::distance(d, r)).fold(f64::INFINITY, f64::min)
}

fn check(descriptors: &[Vec<f32>]) -> bool {
    descriptors.iter().all(|d| d.len() == LENGTH && d.iter().all(|x| x.is_finite()))
}

impl ShapePrior {
    pub fn new(descriptors: Vec<Vec<f32>>, others: Vec<Vec<f32>>, source: String) -> Result<ShapePrior> {
        if descriptors.is_empty() || !check(&descriptors) || !check(&others) {
            return Err(Error::InvalidArgument(format!(
                "a shape prior needs at least one finite descriptor of length {LENGTH}"
            )));
        }
        let info = PriorInfo { descriptor: VERSION.into(), threshold: None, calibration: None, source };
        Ok(ShapePrior { descriptors, others, info })
    }

    /// The distance of a descriptor to the nearest one of the prior.
    pub fn distance(&self, d: &[f32]) -> f64 {
        nearest(&self.descriptors, d)
    }

    /// The distance to the nearest counter-example (infinite without any).
    pub fn other_distance(&self, d: &[f32]) -> f64 {
        nearest(&self.others, d)
    }

    /// Category score from the two best distances: own over other's, or own alone without
    /// counter-examples. Small for the model's category.
    pub fn score(&self, own: f64, other: f64) -> f64 {
        if self.others.is_empty() {
            own
        } else {
            own / other.max(1e-12)
        }
    }

    /// The prior of a shipped model by name (`chair`, `table`) or of a model file by path, as
    /// `Model::load_named` finds the model.
    pub fn from_named(name_or_path: &str) -> Result<Option<ShapePrior>> {
        match crate::nets::io::shipped::bytes(name_or_path) {
            Some(b) => Self::from_model_bytes(b, Path::new(&format!("<shipped {name_or_path} model>"))),
            None => Self::from_model_file(Path::new(name_or_path)),
        }
    }

    /// The prior a model file carries: None when it has none, or one of another descriptor
    /// layout (an older metahandles wrote it); an error when it is there but damaged.
    pub fn from_model_file(path: &Path) -> Result<Option<ShapePrior>> {
        let bytes = crate::files::read(path)?;
        Self::from_model_bytes(&bytes, path)
    }

    pub fn from_model_bytes(bytes: &[u8], path: &Path) -> Result<Option<ShapePrior>> {
        let bad = |message: String| Error::Model { path: path.display().to_string(), message };
        let (_, header) =
            SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
        let Some(text) = header.metadata().as_ref().and_then(|m| m.get(METADATA_KEY)) else { return Ok(None) };
        let info: PriorInfo =
            serde_json::from_str(text).map_err(|e| bad(format!("metadata {METADATA_KEY:?} is not readable ({e})")))?;
        if info.descriptor != VERSION {
            return Ok(None);
        }
        let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("damaged or truncated ({e})")))?;
        let read = |name: &str| -> Result<Vec<Vec<f32>>> {
            let view =
                st.tensor(name).map_err(|_| bad(format!("metadata names a shape prior but {name} is missing")))?;
            let shape = view.shape();
            if view.dtype() != Dtype::F32 || shape.len() != 2 || shape[1] != LENGTH {
                return Err(bad(format!("{name} is {:?} {shape:?}, expected F32 (n, {LENGTH})", view.dtype())));
            }
            let values: Vec<f32> =
                view.data().chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect();
            let rows: Vec<Vec<f32>> = values.chunks_exact(LENGTH).map(<[f32]>::to_vec).collect();
            if !check(&rows) {
                return Err(bad(format!("{name} holds NaN or infinite values")));
            }
            Ok(rows)
        };
        let descriptors = read(TENSOR)?;
        if descriptors.is_empty() {
            return Err(bad(format!("{TENSOR} is empty")));
        }
        let others = if st.names().contains(&OTHERS) { read(OTHERS)? } else { Vec::new() };
        Ok(Some(ShapePrior { descriptors, others, info }))
    }

    /// Writes this prior into a model file (replacing one it had), atomically: every other
    /// tensor and metadata key stays as it was.
    pub fn write_into_model_file(&self, path: &Path) -> Result<()> {
        let bytes = crate::files::read(path)?;
        let out = self.into_model_bytes(&bytes, path)?;
        crate::files::write(path, &out)
    }

    pub fn into_model_bytes(&self, bytes: &[u8], path: &Path) -> Result<Vec<u8>> {
        let bad = |message: String| Error::Model { path: path.display().to_string(), message };
        // Refuse anything that is not a loadable model before rewriting it.
        crate::nets::io::model_file::load_bytes(bytes, path, &candle_core::Device::Cpu)?;
        let (_, header) =
            SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
        let mut metadata: HashMap<String, String> = header.metadata().clone().unwrap_or_default();
        metadata.insert(
            METADATA_KEY.into(),
            serde_json::to_string(&self.info).map_err(|e| Error::InvalidArgument(e.to_string()))?,
        );
        let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("damaged or truncated ({e})")))?;
        let bytes_of = |rows: &[Vec<f32>]| -> Vec<u8> { rows.iter().flatten().flat_map(|x| x.to_le_bytes()).collect() };
        let (own, others) = (bytes_of(&self.descriptors), bytes_of(&self.others));
        let view = |rows: &[Vec<f32>], data| {
            TensorView::new(Dtype::F32, vec![rows.len(), LENGTH], data)
                .map_err(|e| Error::InvalidArgument(format!("shape prior tensor: {e}")))
        };
        let mut tensors: Vec<(String, TensorView<'_>)> =
            st.tensors().into_iter().filter(|(name, _)| name != TENSOR && name != OTHERS).collect();
        tensors.push((TENSOR.into(), view(&self.descriptors, &own)?));
        if !self.others.is_empty() {
            tensors.push((OTHERS.into(), view(&self.others, &others)?));
        }
        crate::nets::io::canonical::encode(tensors, metadata).map_err(|e| bad(format!("cannot write ({e})")))
    }
}

/// Saves a model over its file, keeping the shape prior the file had (naming handles or
/// recording metrics must not lose it).
pub fn save_keeping_prior(model: &crate::nets::Model, path: &Path) -> Result<()> {
    let prior = if path.exists() { ShapePrior::from_model_file(path)? } else { None };
    save_with_prior(model, prior.as_ref(), path)
}

/// Writes `model` to `path` with `prior` in it, in one atomic write: a failure leaves the old
/// file whole (writing the model and then the prior would lose the prior on a second failure).
pub fn save_with_prior(model: &crate::nets::Model, prior: Option<&ShapePrior>, path: &Path) -> Result<()> {
    let bytes = model.to_bytes(path)?;
    let bytes = match prior {
        Some(p) => p.into_model_bytes(&bytes, path)?,
        None => bytes,
    };
    crate::files::write(path, &bytes)
}
