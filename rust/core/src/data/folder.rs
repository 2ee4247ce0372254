//! Importer for a folder of meshes: either flat (every file of a mesh::Format::ALL format) or
//! ShapeNet's layout (`<id>/models/model_normalized.obj`, Y up: use `Frame::YUp`). Each mesh is
//! read by crate::mesh, turned into the dataset frame and written to meshes/<name>.obj.

use super::frame::Frame;
use super::manifest::{Manifest, Source};
use super::writer::DatasetWriter;
use crate::mesh::{read, Format};
use crate::{Error, Result};
use std::path::{Path, PathBuf};

const SHAPENET_MODEL: &str = "models/model_normalized.obj";

/// The meshes of the folder, with their shape names, sorted by name.
pub fn find_meshes(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let entries: Vec<PathBuf> =
        std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?.filter_map(|e| e.ok().map(|e| e.path())).collect();
    let shapenet: Vec<(String, PathBuf)> = entries
        .iter()
        .filter(|p| p.join(SHAPENET_MODEL).is_file())
        .map(|p| (safe_name(&file_name(p)), p.join(SHAPENET_MODEL)))
        .collect();
    let mut found = if shapenet.is_empty() {
        // A mesh name on something that is not a file (a FIFO, a device, a dangling link or a
        // loop of links) is an error, as an unreadable file is: never skipped silently.
        if let Some(odd) = entries.iter().find(|p| !p.is_file() && !p.is_dir() && Format::from_path(p).is_ok()) {
            return Err(Error::InvalidArgument(format!(
                "{} is named as a mesh but is not a regular file (a device, pipe or socket, or a link \
                 that leads to none): move it out of the folder",
                odd.display()
            )));
        }
        entries
            .into_iter()
            .filter(|p| p.is_file() && Format::from_path(p).is_ok())
            .map(|p| (safe_name(&p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()), p))
            .collect()
    } else {
        shapenet
    };
    found.sort();
    if let Some(w) = found.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(Error::InvalidArgument(format!(
            "{} and {} would both be shape {:?}: rename one",
            w[0].1.display(),
            w[1].1.display(),
            w[0].0
        )));
    }
    if found.is_empty() {
        return Err(Error::InvalidArgument(format!(
            "{} holds no mesh file ({}) and no <id>/{SHAPENET_MODEL}",
            dir.display(),
            Format::extensions()
        )));
    }
    Ok(found)
}

/// Shape names become file names: letters, digits, '-' and '_' only.
fn safe_name(name: &str) -> String {
    name.chars().map(|c| if c.is_alphanumeric() || c == '-' || c == '_' { c } else { '-' }).collect()
}

fn file_name(p: &Path) -> String {
    p.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
}

/// Imports every mesh of `dir` into `out` (pending preprocessing). A file that cannot be read,
/// or a mesh name on something that is not a file, stops the import with its error: nothing is
/// skipped silently.
pub fn import(dir: &Path, frame: Frame, category: &str, out: &Path, command: &str) -> Result<Manifest> {
    let frame_name = match frame {
        Frame::ZUp => "z-up",
        Frame::YUp => "y-up",
    };
    let source = Source {
        kind: "folder".into(),
        description: format!("{} (frame {frame_name})", dir.display()),
        command: command.into(),
    };
    let mut writer = DatasetWriter::create(out, category, source)?;
    for (name, path) in find_meshes(dir)? {
        let mut raw = read(&path)?;
        for p in &mut raw.positions {
            *p = frame.to_z_up(*p);
        }
        let comment = format!("From {} (frame {frame_name}), Z up.", path.display());
        writer.add(name, &raw, &[], &comment, path.display().to_string())?;
    }
    writer.finish()
}
