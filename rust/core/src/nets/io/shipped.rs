//! The trained models that ship with metahandles, built into the library, so the CLI and the
//! Python module find them by name wherever they run, with no path to the repository.

use super::super::infer::Model;
use super::model_file;
use crate::{Error, Result};
use candle_core::Device;
use std::path::Path;

/// Each shipped model's name (its category) and file.
const SHIPPED: [(&str, &[u8]); 2] = [
    ("chair", include_bytes!("../../../../../addon/models/chair.safetensors")),
    ("table", include_bytes!("../../../../../addon/models/table.safetensors")),
];

/// The names `load_named` takes besides paths.
pub fn names() -> Vec<&'static str> {
    SHIPPED.iter().map(|(name, _)| *name).collect()
}

/// A shipped model's file, by name.
pub fn bytes(name: &str) -> Option<&'static [u8]> {
    SHIPPED.iter().find(|(n, _)| *n == name).map(|(_, b)| *b)
}

impl Model {
    /// A shipped model by name (`chair`, `table`) or a model file by path. A name wins over a
    /// file of the same name in the current folder; write `./chair` for that file.
    pub fn load_named(name_or_path: &str) -> Result<Model> {
        if let Some(b) = bytes(name_or_path) {
            let (generator, metadata) =
                model_file::load_bytes(b, Path::new(&format!("<shipped {name_or_path} model>")), &Device::Cpu)?;
            return Ok(Model { generator, metadata });
        }
        let path = Path::new(name_or_path);
        if !path.exists() {
            // an I/O error (OSError in Python), as for any missing file, naming what does exist
            let why = format!("not a shipped model ({}) and no such file", names().join(", "));
            return Err(Error::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, why)));
        }
        Model::load(path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_models_load_by_name_and_unknown_names_list_them() {
        for name in names() {
            let model = Model::load_named(name).unwrap();
            assert_eq!(model.metadata.category, name);
        }
        let err = Model::load_named("sofa").err().unwrap().to_string();
        assert!(err.contains("chair, table") && err.contains("sofa"), "{err}");
    }
}
