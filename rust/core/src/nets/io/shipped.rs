//! The trained models that ship with metahandles, built into the library, so the CLI and the
//! Python module find them by name wherever they run, with no path to the repository.

use super::model_file::{Model, ModelMetadata};
use crate::{Error, Result};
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

/// A shipped model's metadata by name, or a model file's by path, from the header alone
/// (`ModelMetadata::read_header`).
pub fn read_metadata(name_or_path: &str) -> Result<ModelMetadata> {
    match bytes(name_or_path) {
        Some(b) => ModelMetadata::from_header(b, Path::new(&format!("<shipped {name_or_path} model>"))),
        None => ModelMetadata::read_header(Path::new(name_or_path)),
    }
}

/// The file behind `name_or_path` to write a changed model over: an error for a shipped model,
/// which is built in (`what` says what the user asked for, e.g. "--record").
pub fn writable_path<'a>(name_or_path: &'a str, what: &str) -> Result<&'a Path> {
    match bytes(name_or_path) {
        Some(_) => Err(Error::InvalidArgument(format!(
            "{name_or_path} is a shipped model, built in: {what} cannot change it (write a copy with -o, or give \
             ./{name_or_path} for a file of that name)"
        ))),
        None => Ok(Path::new(name_or_path)),
    }
}

impl Model {
    /// A shipped model by name (`chair`, `table`) or a model file by path. A name wins over a
    /// file of the same name in the current folder; write `./chair` for that file.
    pub fn load_named(name_or_path: &str) -> Result<Model> {
        if let Some(b) = bytes(name_or_path) {
            return Model::load_bytes(b, Path::new(&format!("<shipped {name_or_path} model>")));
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
