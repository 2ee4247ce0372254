//! Datasets for training and evaluation: importers (Sweet Home 3D catalogs, folders of meshes;
//! procedural shapes come from crate::synth), preprocessing with the core into a per-shape
//! cache, and `Dataset`, what training reads. Layout of a folder: see README.md beside this file.

pub mod cache;
pub mod folder;
pub mod frame;
pub mod manifest;
pub mod objfile;
pub mod preprocess;
pub mod properties;
pub mod refine;
pub mod split;
pub mod sweethome3d;
pub mod symmetry;
pub mod writer;

pub use manifest::{Manifest, Settings, ShapeEntry, Source, Status};
pub use preprocess::{preprocess, PreprocessReport};

use crate::{Error, Result};
use ndarray::Array2;
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

/// One preprocessed shape, normalized frame (Z up, unit sphere, front towards -Y).
#[derive(Debug, Clone, PartialEq)]
pub struct Shape {
    pub name: String,
    /// n x 3
    pub vertices: Vec<[f64; 3]>,
    /// f x 3
    pub faces: Vec<[usize; 3]>,
    /// c vertex indices
    pub control_points: Vec<usize>,
    /// C0, c x 3
    pub control_positions: Vec<[f64; 3]>,
    /// W_mesh, n x c
    pub weights: Array2<f64>,
    /// p x 3 surface samples
    pub points: Vec<[f64; 3]>,
    /// W_pc, p x c
    pub point_weights: Array2<f64>,
    /// Generative parameters (procedural shapes), else empty.
    pub params: BTreeMap<String, f64>,
    /// The rows of `weights` of the floor contacts (`floor::floor_rows`), which models whose
    /// handles keep the floor keep on it (derived, not cached: `floor_weights_of`).
    pub floor_weights: Array2<f64>,
}

impl Shape {
    /// The weight rows of the floor contacts of `vertices` (Z up).
    pub fn floor_weights_of(vertices: &[[f64; 3]], weights: &Array2<f64>) -> Array2<f64> {
        weights.select(ndarray::Axis(0), &crate::floor::floor_rows(vertices))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Split {
    Train,
    Test,
}

/// One or several preprocessed dataset folders, read through their manifests.
pub struct Dataset {
    dirs: Vec<PathBuf>,
    manifest: Manifest,
    /// Shape name -> (folder index, index in `manifest.shapes`).
    index: HashMap<String, (usize, usize)>,
    /// Each folder's split (seed, train fraction): a folder of training-only shapes (fraction 1)
    /// can join folders that hold some shapes out.
    splits: Vec<(u64, f64)>,
}

impl Dataset {
    /// A preprocessed dataset folder.
    pub fn open(dir: &Path) -> Result<Dataset> {
        Dataset::open_many(&[dir])
    }

    /// Several folders as one dataset (e.g. Sweet Home 3D chairs + procedural chairs). They must
    /// have been preprocessed with the same settings, and shape names must be distinct.
    pub fn open_many<P: AsRef<Path>>(dirs: &[P]) -> Result<Dataset> {
        let first = dirs.first().ok_or_else(|| Error::InvalidArgument("no dataset folder given".into()))?;
        let mut merged: Option<Manifest> = None;
        let mut index = HashMap::new();
        let mut owned = Vec::new();
        let mut splits = Vec::new();
        for (d, dir) in dirs.iter().enumerate() {
            let dir = dir.as_ref();
            let m = Manifest::read(dir)?;
            let settings = m.settings.clone().ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "{} is not preprocessed yet: run `metahandles dataset preprocess {}`",
                    dir.display(),
                    dir.display()
                ))
            })?;
            for (i, s) in m.shapes.iter().enumerate() {
                if index.insert(s.name.clone(), (d, i + merged.as_ref().map_or(0, |m| m.shapes.len()))).is_some() {
                    return Err(Error::InvalidArgument(format!("shape {:?} is in two of the dataset folders", s.name)));
                }
            }
            splits.push((settings.split_seed, settings.train_fraction));
            match &mut merged {
                None => merged = Some(m),
                Some(all) => {
                    if all.settings.as_ref().map(Settings::cache_key) != Some(settings.cache_key()) {
                        return Err(Error::InvalidArgument(format!(
                            "{} was preprocessed with other settings than {} ({} vs {}): preprocess both alike",
                            dir.display(),
                            first.as_ref().display(),
                            settings.cache_key(),
                            all.settings.as_ref().map(Settings::cache_key).unwrap_or_default()
                        )));
                    }
                    if !all.category.split('+').any(|c| c == m.category) {
                        all.category = format!("{}+{}", all.category, m.category);
                    }
                    all.sources.extend(m.sources);
                    all.shapes.extend(m.shapes);
                }
            }
            owned.push(dir.to_path_buf());
        }
        let manifest = merged.ok_or_else(|| Error::InvalidArgument("no dataset folder given".into()))?;
        Ok(Dataset { dirs: owned, manifest, index, splits })
    }

    /// The ready shapes of a split, sorted by name; each folder splits by its own seed and
    /// train fraction.
    pub fn names(&self, split: Split) -> Vec<String> {
        let mut names: Vec<String> = self
            .manifest
            .shapes
            .iter()
            .filter(|s| s.status == Status::Ready)
            .filter(|s| {
                let (seed, fraction) = self.splits[self.index[&s.name].0];
                split::is_train(&s.name, seed, fraction) == (split == Split::Train)
            })
            .map(|s| s.name.clone())
            .collect();
        names.sort();
        names
    }

    /// A shape from the cache.
    pub fn load(&self, name: &str) -> Result<Shape> {
        let &(d, i) =
            self.index.get(name).ok_or_else(|| Error::InvalidArgument(format!("no shape {name:?} in this dataset")))?;
        let entry = &self.manifest.shapes[i];
        let rel = entry.cache.as_ref().ok_or_else(|| {
            Error::InvalidArgument(format!("shape {name:?} has no cached arrays (status {:?})", entry.status))
        })?;
        let path = self.dirs[d].join(rel);
        let (shape, _) = cache::read(&path)?;
        if shape.name != name {
            return Err(Error::parse(&path, format!("holds shape {:?}, not {name:?}", shape.name)));
        }
        Ok(shape)
    }

    /// Category, sources, settings and every shape's entry (creator, license, params, counts).
    /// Folders share the preprocessing settings but not the split: the split seed and train
    /// fraction in `settings` are the first folder's, and `names` uses each folder's own.
    pub fn manifest(&self) -> &Manifest {
        &self.manifest
    }

    /// Which of the folders (an index into `dirs`) holds shape `name`.
    pub fn folder_index(&self, name: &str) -> Option<usize> {
        self.index.get(name).map(|&(d, _)| d)
    }

    pub fn dirs(&self) -> &[PathBuf] {
        &self.dirs
    }
}
