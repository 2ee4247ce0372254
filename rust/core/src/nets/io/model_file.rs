//! Model files: safetensors holding the generator's tensors under the authors' names (conv
//! weights as (out, in)), with metadata that says what the model is and how it was made, and
//! the model's shape prior for orientation (`prior_tensors`). `Model` is what a file holds, all
//! of it: a model read and saved again keeps every part. Loading validates everything before a
//! network is built from it: a wrong, truncated or foreign file is an error that says which,
//! never a panic.

use super::prior_tensors;
use crate::nets::model::generator::{Generator, GeneratorConfig};
use crate::nets::model::handle_layout::{self, HandleLayout};
use crate::orient::ShapePrior;
use crate::{limits, Error, Result};
use candle_core::safetensors::Load;
use candle_core::{DType, Device, Tensor};
use safetensors::SafeTensors;
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Marks a metahandles model among safetensors files.
pub const FORMAT: &str = "metahandles-model";
/// Bumped when the layout of the tensors or the meaning of a field changes.
pub const FORMAT_VERSION: u32 = 1;
/// The frame the networks see (docs/frame.md).
pub const FRAME: &str = "z-up, x-mirror-symmetric, unit-sphere";

#[derive(Debug, Clone, PartialEq)]
pub struct ModelMetadata {
    /// What the model was trained on, e.g. "chair".
    pub category: String,
    pub control_points: usize,
    pub handles: usize,
    /// Surface samples per shape in training (p).
    pub points: usize,
    pub frame: String,
    /// Scale of the range head's output (the authors' 0.01 when a file does not say).
    pub range_scale: f64,
    pub training_data: String,
    pub training_command: String,
    /// Evaluation results, JSON.
    pub metrics: String,
    pub created: String,
    /// Any other key, kept as is.
    pub extra: BTreeMap<String, String>,
}

impl Default for ModelMetadata {
    fn default() -> Self {
        ModelMetadata {
            category: "untrained".into(),
            control_points: crate::weights::DEFAULT_CONTROL_POINTS,
            handles: 15,
            points: crate::weights::DEFAULT_SAMPLE_POINTS,
            frame: FRAME.into(),
            range_scale: crate::nets::model::metahandle_net::RANGE_SCALE,
            training_data: String::new(),
            training_command: String::new(),
            metrics: "{}".into(),
            created: String::new(),
            extra: BTreeMap::new(),
        }
    }
}

const KNOWN: [&str; 12] = [
    "format",
    "format_version",
    "category",
    "control_points",
    "handles",
    "points",
    "frame",
    "range_scale",
    "training_data",
    "training_command",
    "metrics",
    "created",
];

/// Metadata key of the handle names (a JSON list, one per handle).
pub const HANDLE_NAMES: &str = "handle_names";
/// The name of a handle that gets no slider.
pub const UNUSED: &str = "unused";

impl ModelMetadata {
    /// The handle names the file records, if it records one per handle.
    pub fn handle_names(&self) -> Option<Vec<String>> {
        let names: Vec<String> = serde_json::from_str(self.extra.get(HANDLE_NAMES)?).ok()?;
        (names.len() == self.handles).then_some(names)
    }

    /// Per handle, whether it gets a slider: every handle not named "unused" (all of them in a
    /// file without names). Fitting moves these only, as the extension shows only these.
    pub fn sliders(&self) -> Vec<bool> {
        let names = self.handle_names();
        (0..self.handles).map(|j| names.as_ref().is_none_or(|n| !n[j].trim().eq_ignore_ascii_case(UNUSED))).collect()
    }

    /// (iterations trained, iterations planned) of a file written by `train`: its final file
    /// or a snapshot of a run still going (the trainer refreshes the file at each checkpoint).
    pub fn training_progress(&self) -> Option<(usize, usize)> {
        let done = self.extra.get("training_iterations")?.parse().ok()?;
        let config: serde_json::Value = serde_json::from_str(self.extra.get("training_config")?).ok()?;
        Some((done, usize::try_from(config["iterations"].as_u64()?).ok()?))
    }

    pub fn config(&self) -> GeneratorConfig {
        GeneratorConfig { control_points: self.control_points, handles: self.handles }
    }

    /// The handle layout the file records; the authors' (both off) when it records none.
    pub fn layout(&self) -> Result<HandleLayout> {
        let json = self.extra.get(handle_layout::METADATA_KEY).map(String::as_str);
        HandleLayout::from_json(json).map_err(|message| Error::Model { path: String::new(), message })
    }

    /// Records `layout` (nothing for the authors' layout, so such files stay as before).
    pub fn set_layout(&mut self, layout: HandleLayout) {
        match layout.to_json() {
            Some(json) => self.extra.insert(handle_layout::METADATA_KEY.into(), json),
            None => self.extra.remove(handle_layout::METADATA_KEY),
        };
    }

    pub fn to_map(&self) -> HashMap<String, String> {
        let mut m: HashMap<String, String> = self.extra.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
        for (k, v) in [
            ("format", FORMAT.to_string()),
            ("format_version", FORMAT_VERSION.to_string()),
            ("category", self.category.clone()),
            ("control_points", self.control_points.to_string()),
            ("handles", self.handles.to_string()),
            ("points", self.points.to_string()),
            ("frame", self.frame.clone()),
            ("range_scale", self.range_scale.to_string()),
            ("training_data", self.training_data.clone()),
            ("training_command", self.training_command.clone()),
            ("metrics", self.metrics.clone()),
            ("created", self.created.clone()),
        ] {
            m.insert(k.into(), v);
        }
        m
    }

    /// From a file's metadata; `path` is for messages.
    pub fn from_map(m: &HashMap<String, String>, path: &Path) -> Result<ModelMetadata> {
        let bad = |message: String| Error::Model { path: path.display().to_string(), message };
        match m.get("format").map(String::as_str) {
            Some(FORMAT) => {}
            Some(other) => return Err(bad(format!("its format is {other:?}, not {FORMAT:?}"))),
            None => return Err(bad("a safetensors file without metahandles metadata (no \"format\" key)".into())),
        }
        let number = |key: &str| -> Result<usize> {
            let v = m.get(key).ok_or_else(|| bad(format!("metadata has no {key:?}")))?;
            v.parse::<usize>().map_err(|_| bad(format!("metadata {key:?} is {v:?}, not a count")))
        };
        let version = number("format_version")?;
        if version as u64 > FORMAT_VERSION as u64 || version == 0 {
            return Err(bad(format!(
                "format version {version}; this metahandles reads version {FORMAT_VERSION} (a newer metahandles wrote it?)"
            )));
        }
        let text = |key: &str| m.get(key).cloned().unwrap_or_default();
        let meta = ModelMetadata {
            category: text("category"),
            control_points: number("control_points")?,
            handles: number("handles")?,
            points: number("points")?,
            frame: text("frame"),
            range_scale: match m.get("range_scale") {
                None => crate::nets::model::metahandle_net::RANGE_SCALE,
                Some(v) => v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite() && *x > 0.0)
                    .ok_or_else(|| bad(format!("metadata \"range_scale\" is {v:?}, not a positive number")))?,
            },
            training_data: text("training_data"),
            training_command: text("training_command"),
            metrics: text("metrics"),
            created: text("created"),
            extra: m
                .iter()
                .filter(|(k, _)| !KNOWN.contains(&k.as_str()))
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect(),
        };
        // Networks and shapes are sized from these counts: bound them before anything is.
        for (key, value, max) in [
            ("handles", meta.handles, limits::MAX_HANDLES),
            ("control_points", meta.control_points, limits::MAX_CONTROL_POINTS),
            ("points", meta.points, limits::MAX_POINTS),
        ] {
            if value == 0 || value > max {
                return Err(bad(format!("metadata {key:?} is {value}, outside 1 to {max}")));
            }
        }
        if meta.frame != FRAME {
            return Err(bad(format!("its frame is {:?}; this metahandles uses {FRAME:?}", meta.frame)));
        }
        Ok(meta)
    }
}

/// A safetensors header is JSON of a few tens of kB (a model's metadata); larger is no model.
const MAX_HEADER: u64 = 16 << 20;

impl ModelMetadata {
    /// A model file's metadata from its header alone, checked as `Model::load` checks it, without
    /// reading the tensors or building the networks: cheap enough for a panel to show a model's
    /// control point count (`shipped::read_metadata` also takes a shipped model's name).
    pub fn read_header(path: &Path) -> Result<ModelMetadata> {
        let bad = |message: String| Error::Model { path: path.display().to_string(), message };
        let (file, size) = crate::files::open(path)?;
        let mut file = std::io::Read::take(file, size);
        let mut start = [0u8; 8];
        std::io::Read::read_exact(&mut file, &mut start)
            .map_err(|_| bad("not a safetensors file (shorter than its header)".into()))?;
        let n = u64::from_le_bytes(start);
        if n > MAX_HEADER.min(size.saturating_sub(8)) {
            return Err(bad(format!("not a safetensors file (a header of {n} bytes)")));
        }
        let mut header = start.to_vec();
        std::io::Read::read_to_end(&mut std::io::Read::take(file, n), &mut header).map_err(|e| Error::io(path, e))?;
        ModelMetadata::from_header(&header, path)
    }

    /// The metadata of a model file's bytes, from their header (the tensors may be left out).
    pub fn from_header(bytes: &[u8], path: &Path) -> Result<ModelMetadata> {
        let bad = |message: String| Error::Model { path: path.display().to_string(), message };
        let n = bytes.get(..8).map_or(0, |b| u64::from_le_bytes(b.try_into().unwrap_or_default()));
        let json = usize::try_from(n)
            .ok()
            .and_then(|n| bytes.get(8..8usize.checked_add(n)?))
            .ok_or_else(|| bad("not a safetensors file (truncated header)".into()))?;
        let value: serde_json::Value =
            serde_json::from_slice(json).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
        let map: HashMap<String, String> = serde_json::from_value(value["__metadata__"].clone())
            .map_err(|_| bad("a safetensors file without metahandles metadata (no \"format\" key)".into()))?;
        ModelMetadata::from_map(&map, path)
    }
}

/// A model as its file holds it: the generator (MetaHandleNet + DeformNet), the metadata, and
/// the shape prior when it has one.
pub struct Model {
    pub generator: Generator,
    pub metadata: ModelMetadata,
    pub prior: Option<ShapePrior>,
}

/// The last layer of the basis head: 3 x handles output channels.
pub(crate) const BASIS_TENSOR: &str = "conv33.weight";

impl Model {
    /// Fresh (untrained) weights, seeded, without a prior: for tests and as the start of
    /// training. The handle layout is the one `metadata` records.
    pub fn init(config: GeneratorConfig, seed: u64, metadata: ModelMetadata) -> Result<Model> {
        let metadata = ModelMetadata { handles: config.handles, control_points: config.control_points, ..metadata };
        limits::check_count("points", metadata.points, limits::MAX_POINTS)?;
        let generator = Generator::new(config, seed, &Device::Cpu)?;
        generator.meta.set_range_scale(metadata.range_scale);
        generator.meta.set_layout(metadata.layout()?);
        Ok(Model { generator, metadata, prior: None })
    }

    /// Reads and validates a model file.
    pub fn load(path: &Path) -> Result<Model> {
        let bytes = crate::files::read(path)?;
        Model::load_bytes(&bytes, path)
    }

    /// A model file's bytes; `path` is for messages.
    pub fn load_bytes(bytes: &[u8], path: &Path) -> Result<Model> {
        let bad = |message: String| Error::Model { path: path.display().to_string(), message };
        let (_, header) =
            SafeTensors::read_metadata(bytes).map_err(|e| bad(format!("not a safetensors file ({e})")))?;
        let map = header.metadata().clone().unwrap_or_default();
        let meta = ModelMetadata::from_map(&map, path)?;
        let st = SafeTensors::deserialize(bytes).map_err(|e| bad(format!("damaged or truncated ({e})")))?;
        // The handle count sizes the network: it must be the one the tensors hold.
        let basis = st.tensor(BASIS_TENSOR).map_err(|_| bad(format!("tensor {BASIS_TENSOR} is missing")))?;
        if basis.shape().first() != Some(&(3 * meta.handles)) {
            return Err(bad(format!(
                "metadata says {} handles, but tensor {BASIS_TENSOR} has shape {:?} (3 x handles rows)",
                meta.handles,
                basis.shape()
            )));
        }
        let device = &Device::Cpu;
        let generator = Generator::new(meta.config(), 0, device)?;
        generator.meta.set_range_scale(meta.range_scale);
        generator.meta.set_layout(meta.layout().map_err(|e| match e {
            Error::Model { message, .. } => bad(message),
            other => other,
        })?);
        let mut expected = std::collections::HashSet::new();
        for e in generator.store.entries() {
            expected.insert(e.name.as_str());
            let view = st.tensor(&e.name).map_err(|_| bad(format!("tensor {} is missing", e.name)))?;
            let t = view.load(device).map_err(|err| bad(format!("tensor {}: {err}", e.name)))?;
            check_tensor(&e.name, &t, e.var.dims()).map_err(bad)?;
            if e.name.ends_with("running_var") && t.flatten_all()?.to_vec1::<f32>()?.iter().any(|&v| v < 0.0) {
                return Err(bad(format!("tensor {} holds a negative variance", e.name)));
            }
            e.var.set(&t)?;
        }
        let ours = |n: &str| expected.contains(n) || prior_tensors::is_prior_tensor(n);
        if let Some(extra) = st.names().into_iter().find(|n| !ours(n)) {
            return Err(bad(format!("unexpected tensor {extra} (a different network?)")));
        }
        super::self_test::check(&generator).map_err(bad)?;
        let prior = prior_tensors::read(&st, &map, bad)?;
        // The prior's own key is the prior's, not free-form metadata kept beside it.
        let meta = ModelMetadata {
            extra: meta.extra.into_iter().filter(|(k, _)| k != prior_tensors::METADATA_KEY).collect(),
            ..meta
        };
        Ok(Model { generator, metadata: meta, prior })
    }

    /// The whole model as a file's bytes (`encode`).
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        encode(&self.generator, &self.metadata, self.prior.as_ref())
    }

    /// Writes the whole model to `path` in one atomic replace.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::files::write(path, &self.to_bytes()?)
    }
}

/// A model file's bytes: the networks, the metadata (whose counts must be the network's) and
/// the prior, the header's keys sorted, so the same model gives the same bytes.
pub fn encode(generator: &Generator, meta: &ModelMetadata, prior: Option<&ShapePrior>) -> Result<Vec<u8>> {
    if meta.handles != generator.config.handles || meta.control_points != generator.config.control_points {
        return Err(Error::InvalidArgument(format!(
            "metadata says {} handles and {} control points, the network has {} and {}",
            meta.handles, meta.control_points, generator.config.handles, generator.config.control_points
        )));
    }
    let mut tensors: Vec<(String, Tensor)> =
        generator.store.entries().iter().map(|e| (e.name.clone(), e.var.as_tensor().clone())).collect();
    let mut map = meta.to_map();
    map.remove(prior_tensors::METADATA_KEY);
    if let Some(prior) = prior {
        let (prior_tensors, (key, info)) = prior_tensors::write(prior)?;
        tensors.extend(prior_tensors);
        map.insert(key, info);
    }
    super::canonical::encode(tensors, map).map_err(|e| Error::Network(format!("cannot encode the model: {e}")))
}

/// dtype f32, the network's shape, finite values.
pub fn check_tensor(name: &str, t: &Tensor, dims: &[usize]) -> std::result::Result<(), String> {
    if t.dtype() != DType::F32 {
        return Err(format!("tensor {name} is {:?}, expected f32", t.dtype()));
    }
    if t.dims() != dims {
        return Err(format!("tensor {name} has shape {:?}, the network needs {dims:?}", t.dims()));
    }
    let finite =
        t.flatten_all().and_then(|f| f.to_vec1::<f32>()).map_err(|e| e.to_string())?.iter().all(|x| x.is_finite());
    if !finite {
        return Err(format!("tensor {name} holds NaN or infinite values"));
    }
    Ok(())
}
