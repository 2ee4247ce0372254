//! `manifest.json`: what a dataset folder holds. Written by the importers (shapes `pending`),
//! completed by preprocessing (settings, counts, weight ranges, status), read by `Dataset`.

use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

pub const MANIFEST_FILE: &str = "manifest.json";
pub const FORMAT: &str = "metahandles-dataset";
pub const VERSION: u32 = 1;
/// The frame of every mesh under meshes/ (see data/frame.rs).
pub const FRAME: &str = "Z up, symmetric in X, front towards -Y";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub version: u32,
    /// "chair", "table", ... (a merged dataset joins distinct categories with '+').
    pub category: String,
    pub frame: String,
    /// Where the shapes came from (one per dataset folder; several once merged).
    pub sources: Vec<Source>,
    /// Set by preprocessing.
    pub settings: Option<Settings>,
    pub shapes: Vec<ShapeEntry>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Source {
    /// "sweethome3d", "folder" or "synth".
    pub kind: String,
    /// What was read (the .sh3f folder, the mesh folder) or generated (kind, count, seed).
    pub description: String,
    /// The command line that made the folder.
    pub command: String,
}

/// Everything that decides a shape's cached arrays, plus the selection rules.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Settings {
    pub control_points: usize,
    /// Lattice cells along the longest side (the lattice method is always used).
    pub resolution: usize,
    pub points: usize,
    /// Seed of the surface samples.
    pub sample_seed: u64,
    /// The authors' pruning: drop shapes whose W_mesh leaves [-limit, limit] (they use 1.5).
    pub prune_weight_limit: Option<f64>,
    /// Shapes with more triangles are skipped (losses and the rasterizer touch every face).
    pub max_faces: Option<usize>,
    /// Shapes whose `asymmetry` is above this are left out (a symmetric one scores about 1;
    /// desks with drawers on one side 2.5-4.5).
    #[serde(default)]
    pub max_asymmetry: Option<f64>,
    /// Control points in mirror pairs about X = 0 (`mirror_pair_sampling`) rather than plain
    /// farthest point sampling; folders written before it read as false.
    #[serde(default)]
    pub mirror_pairs: bool,
    pub split_seed: u64,
    pub train_fraction: f64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            control_points: crate::weights::DEFAULT_CONTROL_POINTS,
            resolution: crate::embed::lattice::DEFAULT_RESOLUTION,
            points: crate::weights::DEFAULT_SAMPLE_POINTS,
            sample_seed: 0,
            prune_weight_limit: None,
            max_faces: None,
            max_asymmetry: None,
            mirror_pairs: false,
            split_seed: 0,
            train_fraction: 0.8,
        }
    }
}

impl Settings {
    /// The part of the settings a cached file depends on.
    pub fn cache_key(&self) -> String {
        // plain sampling keeps the key it had before mirror pairs, so old caches stay valid
        format!(
            "lattice resolution={} control_points={}{} points={} sample_seed={}",
            self.resolution,
            self.control_points,
            if self.mirror_pairs { " mirror_pairs" } else { "" },
            self.points,
            self.sample_seed
        )
    }

    pub fn check(&self) -> Result<()> {
        let bad = |m: String| Err(Error::InvalidArgument(m));
        if !(0.0..=1.0).contains(&self.train_fraction) {
            return bad(format!("the train fraction must be in [0, 1], not {}", self.train_fraction));
        }
        if self.control_points < 4 || self.points == 0 || self.resolution < 2 {
            return bad(format!(
                "need at least 4 control points, 1 surface sample and resolution 2 (got {}, {}, {})",
                self.control_points, self.points, self.resolution
            ));
        }
        let not_positive = |x: f64| x.is_nan() || x <= 0.0;
        if self.prune_weight_limit.is_some_and(not_positive) || self.max_asymmetry.is_some_and(not_positive) {
            return bad("the pruning limit and the asymmetry bound must be positive".into());
        }
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Imported, not preprocessed yet.
    Pending,
    /// Preprocessed and selected: listed by `Dataset::names`.
    Ready,
    /// Preprocessed, but its weights leave the pruning range.
    Pruned,
    /// More triangles than `max_faces`: not preprocessed.
    TooLarge,
    /// Preprocessed, but further from X symmetry than `max_asymmetry`.
    Asymmetric,
    /// Could not be read or preprocessed (see `error`).
    Failed,
}

/// Fields left unset are left out of the JSON (and read back as unset).
#[serde_with::skip_serializing_none]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShapeEntry {
    /// Unique in the folder (and across folders that are opened together).
    pub name: String,
    /// The imported mesh, relative to the folder (Z up, source units).
    pub mesh: String,
    /// Where it came from: "<catalog>.sh3f:<model path>", a file path, or the generator's seed.
    pub origin: String,
    pub catalog_name: Option<String>,
    pub creator: Option<String>,
    pub license: Option<String>,
    /// Width (X), depth (Y), height (Z) in the source's units (cm for sweethome3d and synth).
    pub size: Option<[f64; 3]>,
    /// Generative parameters (procedural shapes), in the mesh's units and degrees.
    #[serde(default)]
    pub params: BTreeMap<String, f64>,
    pub status: Status,
    pub error: Option<String>,
    /// Vertices and polygons of the imported file.
    pub file_vertices: usize,
    pub file_polygons: usize,
    /// After welding, triangulation and any refinement (set by preprocessing).
    pub vertices: Option<usize>,
    pub faces: Option<usize>,
    /// normalized = (mesh - center) / scale (set by preprocessing).
    pub normalization_center: Option<[f64; 3]>,
    pub normalization_scale: Option<f64>,
    /// Range of W_mesh (set by preprocessing).
    pub weight_min: Option<f64>,
    pub weight_max: Option<f64>,
    /// Mean distance of the mirrored surface samples to the samples (unit sphere; see
    /// data/symmetry.rs): about 0.01 for a symmetric shape at p = 4096.
    pub asymmetry: Option<f64>,
    /// Times a low-poly mesh was split flat to carry the control points (data/refine.rs).
    pub subdivisions: Option<usize>,
    /// Seconds preprocessing took when it was computed (not on a cache hit).
    pub seconds: Option<f64>,
    /// The cached arrays, relative to the folder.
    pub cache: Option<String>,
}

impl ShapeEntry {
    pub fn new(name: String, mesh: String, origin: String, file_vertices: usize, file_polygons: usize) -> Self {
        ShapeEntry {
            name,
            mesh,
            origin,
            catalog_name: None,
            creator: None,
            license: None,
            size: None,
            params: BTreeMap::new(),
            status: Status::Pending,
            error: None,
            file_vertices,
            file_polygons,
            vertices: None,
            faces: None,
            normalization_center: None,
            normalization_scale: None,
            weight_min: None,
            weight_max: None,
            asymmetry: None,
            subdivisions: None,
            seconds: None,
            cache: None,
        }
    }
}

impl Manifest {
    pub fn new(category: &str, source: Source) -> Self {
        Manifest {
            format: FORMAT.into(),
            version: VERSION,
            category: category.into(),
            frame: FRAME.into(),
            sources: vec![source],
            settings: None,
            shapes: Vec::new(),
        }
    }

    pub fn read(dir: &Path) -> Result<Manifest> {
        let path = dir.join(MANIFEST_FILE);
        let bytes = crate::files::read(&path)?;
        let manifest: Manifest =
            serde_json::from_slice(&bytes).map_err(|e| Error::parse(&path, format!("not a dataset manifest ({e})")))?;
        if manifest.format != FORMAT || manifest.version != VERSION {
            return Err(Error::parse(
                &path,
                format!(
                    "format {:?} version {}, expected {FORMAT:?} version {VERSION}",
                    manifest.format, manifest.version
                ),
            ));
        }
        let mut seen = std::collections::HashSet::new();
        if let Some(dup) = manifest.shapes.iter().find(|s| !seen.insert(s.name.as_str())) {
            return Err(Error::parse(&path, format!("shape {:?} is listed twice", dup.name)));
        }
        for shape in &manifest.shapes {
            check_inside(shape).map_err(|message| Error::parse(&path, message))?;
        }
        Ok(manifest)
    }

    /// Written to a temporary file, then renamed: a crash never leaves half a manifest.
    pub fn write(&self, dir: &Path) -> Result<()> {
        let path = dir.join(MANIFEST_FILE);
        let text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::InvalidArgument(format!("cannot encode the manifest: {e}")))?;
        crate::files::write(&path, text.as_bytes())
    }

    pub fn shape(&self, name: &str) -> Option<&ShapeEntry> {
        self.shapes.iter().find(|s| s.name == name)
    }
}

/// A shape's name is a name (its cache file is `cache/<name>.safetensors`), and its mesh and
/// cache are paths inside the folder: a manifest naming `../../escape/pwn` would have
/// preprocessing read and write anywhere (over a model file, say).
fn check_inside(shape: &ShapeEntry) -> std::result::Result<(), String> {
    let name = &shape.name;
    if name.is_empty() || name == "." || name == ".." || name.contains(['/', '\\', '\0']) {
        return Err(format!("shape name {name:?} is not a plain name (no slashes, not . or ..)"));
    }
    for (what, rel) in [("mesh", Some(&shape.mesh)), ("cache", shape.cache.as_ref())] {
        let Some(rel) = rel else { continue };
        let inside = !rel.is_empty()
            && Path::new(rel).components().all(|c| matches!(c, std::path::Component::Normal(_)))
            && !rel.contains('\0');
        if !inside {
            return Err(format!("shape {name:?} has {what} {rel:?}, not a path inside the dataset folder"));
        }
    }
    Ok(())
}
