//! Preprocessing a dataset folder: for every imported shape, control points, W on the mesh (the
//! lattice method), surface samples and W_pc, in parallel, one cache file per shape. Resumable:
//! a shape whose cache file was written with the same settings from the same mesh bytes is not
//! computed again. Pruning, the face budget and the symmetry bound only change a shape's status,
//! never its cache.

use super::cache::{self, CacheInfo};
use super::manifest::{Manifest, Settings, ShapeEntry, Status};
use super::refine::refine_until;
use super::split::stable_hash;
use super::symmetry::asymmetry;
use super::Shape;
use crate::mesh;
use crate::weights::{compute_weights, ControlPoints, Method, WeightOptions};
use crate::{Error, Result};
use rayon::prelude::*;
use std::path::Path;
use std::time::Instant;

pub const CACHE_DIR: &str = "cache";

#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PreprocessReport {
    /// Shapes computed in this run.
    pub computed: usize,
    /// Shapes found in the cache.
    pub cached: usize,
    pub ready: usize,
    pub pruned: usize,
    pub too_large: usize,
    pub asymmetric: usize,
    pub failed: usize,
    /// Seconds spent on the shapes computed in this run (summed over the workers).
    pub compute_seconds: f64,
}

/// Preprocesses every shape of the folder with these settings and rewrites its manifest.
/// `on_shape` is called as each shape is done (from worker threads).
pub fn preprocess(
    dir: &Path,
    settings: &Settings,
    on_shape: &(dyn Fn(&ShapeEntry) + Sync),
) -> Result<PreprocessReport> {
    settings.check()?;
    // Held until the manifest is written: two runs with different settings would each write
    // caches and the last manifest, which then disagrees with the other's caches.
    let _lock = lock_folder(dir)?;
    let mut manifest = Manifest::read(dir)?;
    let cache_dir = dir.join(CACHE_DIR);
    std::fs::create_dir_all(&cache_dir).map_err(|e| Error::io(&cache_dir, e))?;
    let results: Vec<(ShapeEntry, bool)> = manifest
        .shapes
        .par_iter()
        .map(|entry| {
            let mut entry = entry.clone();
            let computed = process_one(dir, settings, &mut entry);
            on_shape(&entry);
            (entry, computed)
        })
        .collect();
    let mut report = PreprocessReport::default();
    for (entry, computed) in &results {
        match entry.status {
            Status::Ready => report.ready += 1,
            Status::Pruned => report.pruned += 1,
            Status::TooLarge => report.too_large += 1,
            Status::Asymmetric => report.asymmetric += 1,
            Status::Failed | Status::Pending => report.failed += 1,
        }
        if entry.cache.is_some() {
            if *computed {
                report.computed += 1;
                report.compute_seconds += entry.seconds.unwrap_or(0.0);
            } else {
                report.cached += 1;
            }
        }
    }
    manifest.shapes = results.into_iter().map(|(e, _)| e).collect();
    manifest.settings = Some(settings.clone());
    manifest.write(dir)?;
    Ok(report)
}

/// Sets the entry's status and counts; true when the weights were computed (not cached).
fn process_one(dir: &Path, settings: &Settings, entry: &mut ShapeEntry) -> bool {
    // Failed at import (no mesh was written): keep the importer's message.
    if entry.status == Status::Failed && !dir.join(&entry.mesh).exists() {
        return false;
    }
    entry.error = None;
    match process_or_fail(dir, settings, entry) {
        Ok(computed) => computed,
        Err(e) => {
            entry.status = Status::Failed;
            entry.error = Some(e.to_string());
            entry.cache = None;
            false
        }
    }
}

/// The lock file a preprocessing run holds on its folder (an advisory lock, released when the
/// process ends however it ends).
pub const LOCK_FILE: &str = ".preprocess.lock";

/// The folder's lock, or an error when another run holds it.
fn lock_folder(dir: &Path) -> Result<std::fs::File> {
    let path = dir.join(LOCK_FILE);
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::io(&path, e))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::InvalidArgument(format!(
            "another `dataset preprocess` is running on {}: wait for it to finish (two runs would leave a \
             manifest that disagrees with the caches)",
            dir.display()
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(Error::io(&path, e)),
    }
}

/// Whether the cache file at `path`, whose header matches, holds what its header says: finite
/// arrays of the settings' sizes with indices in range. A file that does not (damaged or
/// edited) is computed again instead of being reported ready and failing training later.
fn cache_holds(path: &Path, settings: &Settings) -> bool {
    cache::read(path).is_ok_and(|(shape, _)| {
        shape.control_points.len() == settings.control_points && shape.points.len() == settings.points
    })
}

fn process_or_fail(dir: &Path, settings: &Settings, entry: &mut ShapeEntry) -> Result<bool> {
    let mesh_path = dir.join(&entry.mesh);
    let bytes = crate::files::read(&mesh_path)?;
    let mesh_hash = format!("{:016x}", stable_hash(&bytes, 0));
    let cache_rel = format!("{CACHE_DIR}/{}.safetensors", entry.name);
    let cache_path = dir.join(&cache_rel);
    let key = settings.cache_key();
    let cached = cache::read_info(&cache_path)
        .ok()
        .flatten()
        .filter(|i| i.key == key && i.mesh_hash == mesh_hash && cache_holds(&cache_path, settings));
    let (info, computed) = match cached {
        Some(info) => (info, false),
        None => {
            let start = Instant::now();
            // Read again through the path, so that errors name the file.
            let prepared = mesh::load(&mesh_path)?;
            let (refined, subdivisions) = refine_until(prepared.mesh, 2 * settings.control_points);
            let faces = refined.faces.len();
            if settings.max_faces.is_some_and(|m| faces > m) {
                entry.vertices = Some(refined.vertices.len());
                entry.faces = Some(faces);
                entry.status = Status::TooLarge;
                entry.cache = None;
                return Ok(false);
            }
            let options = WeightOptions {
                method: Method::Lattice { resolution: settings.resolution },
                control_points: ControlPoints::sampled(settings.control_points, settings.mirror_pairs),
                points: settings.points,
                seed: settings.sample_seed,
            };
            let w = compute_weights(&refined, &options)?;
            let (weight_min, weight_max) =
                w.weights.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &x| (lo.min(x), hi.max(x)));
            let info = CacheInfo {
                key,
                mesh_hash,
                vertices: refined.vertices.len(),
                faces,
                weight_min,
                weight_max,
                normalization_center: prepared.normalization.center,
                normalization_scale: prepared.normalization.scale,
                asymmetry: asymmetry(&w.points),
                subdivisions,
            };
            let shape = Shape {
                floor_weights: Shape::floor_weights_of(&refined.vertices, &w.weights),
                name: entry.name.clone(),
                vertices: refined.vertices,
                faces: refined.faces,
                control_points: w.control_points,
                control_positions: w.control_positions,
                weights: w.weights,
                points: w.points,
                point_weights: w.point_weights,
                params: entry.params.clone(),
            };
            cache::write(&cache_path, &shape, &info)?;
            entry.seconds = Some(start.elapsed().as_secs_f64());
            (info, true)
        }
    };
    entry.vertices = Some(info.vertices);
    entry.faces = Some(info.faces);
    entry.weight_min = Some(info.weight_min);
    entry.weight_max = Some(info.weight_max);
    entry.normalization_center = Some(info.normalization_center);
    entry.normalization_scale = Some(info.normalization_scale);
    entry.asymmetry = Some(info.asymmetry);
    entry.subdivisions = (info.subdivisions > 0).then_some(info.subdivisions);
    entry.cache = Some(cache_rel);
    entry.status = if settings.max_faces.is_some_and(|m| info.faces > m) {
        Status::TooLarge
    } else if settings.max_asymmetry.is_some_and(|a| info.asymmetry.is_nan() || info.asymmetry > a) {
        Status::Asymmetric
    } else if settings.prune_weight_limit.is_some_and(|l| info.weight_min < -l || info.weight_max > l) {
        Status::Pruned
    } else {
        Status::Ready
    };
    Ok(computed)
}
