//! What every importer does to a dataset folder: each shape's mesh written as
//! `meshes/<name>.obj`, listed in the manifest (pending preprocessing), the manifest written last.

use super::manifest::{Manifest, ShapeEntry, Source, Status};
use super::objfile::{write_obj, Part};
use crate::mesh::RawMesh;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// The folder of a dataset's imported meshes.
pub const MESH_DIR: &str = "meshes";

pub struct DatasetWriter {
    out: PathBuf,
    manifest: Manifest,
}

impl DatasetWriter {
    /// Starts a dataset folder `out` of `category`, imported from `source`.
    pub fn create(out: &Path, category: &str, source: Source) -> Result<DatasetWriter> {
        let meshes = out.join(MESH_DIR);
        std::fs::create_dir_all(&meshes).map_err(|e| Error::io(&meshes, e))?;
        Ok(DatasetWriter { out: out.to_path_buf(), manifest: Manifest::new(category, source) })
    }

    /// Writes shape `name`'s mesh (with `comment` at the top of the file) and lists it; the
    /// entry is returned for what the importer knows besides (creator, license, size, params).
    pub fn add(
        &mut self,
        name: String,
        mesh: &RawMesh,
        parts: &[Part],
        comment: &str,
        origin: String,
    ) -> Result<&mut ShapeEntry> {
        let mesh_rel = mesh_path(&name);
        write_obj(&self.out.join(&mesh_rel), mesh, parts, comment)?;
        Ok(self.push(ShapeEntry::new(name, mesh_rel, origin, mesh.positions.len(), mesh.polygons.len())))
    }

    /// Lists a shape whose source could not be read, with why: it stays in the manifest as failed.
    pub fn add_failed(&mut self, name: String, origin: String, error: String) -> &mut ShapeEntry {
        let mut entry = ShapeEntry::new(name.clone(), mesh_path(&name), origin, 0, 0);
        entry.status = Status::Failed;
        entry.error = Some(error);
        self.push(entry)
    }

    pub fn is_empty(&self) -> bool {
        self.manifest.shapes.is_empty()
    }

    /// Writes the manifest.
    pub fn finish(self) -> Result<Manifest> {
        self.manifest.write(&self.out)?;
        Ok(self.manifest)
    }

    fn push(&mut self, entry: ShapeEntry) -> &mut ShapeEntry {
        self.manifest.shapes.push(entry);
        self.manifest.shapes.last_mut().expect("an entry was just pushed")
    }
}

fn mesh_path(name: &str) -> String {
    format!("{MESH_DIR}/{name}.obj")
}
