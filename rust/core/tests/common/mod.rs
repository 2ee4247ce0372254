//! What the integration tests share: where the repository's test data is, and running the CLI.

// Every test file is its own crate and uses only part of this module.
#![allow(dead_code)]

use metahandles::nets::{GeneratorConfig, Model, ModelMetadata};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The repository's root.
pub fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A path under tests/data.
pub fn data(rel: &str) -> PathBuf {
    repo().join("tests/data").join(rel)
}

/// A mesh under tests/data/meshes.
pub fn mesh(rel: &str) -> PathBuf {
    data("meshes").join(rel)
}

/// The `metahandles` CLI run with `args`.
pub fn cli<S: AsRef<OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_metahandles")).args(args).output().unwrap()
}

/// The CLI run with `args` in the folder `cwd`.
pub fn cli_in<S: AsRef<OsStr>>(args: &[S], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_metahandles")).args(args).current_dir(cwd).output().unwrap()
}

/// A path as the text a CLI argument list takes (the tests' paths are UTF-8).
pub fn utf8(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// An empty folder `metahandles-{name}-{pid}` in the temporary folder, cleared of an earlier run.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("metahandles-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An untrained model of 12 control points and 4 handles, saved in `dir`.
pub fn small_model(dir: &Path) -> PathBuf {
    let meta = ModelMetadata { points: 512, category: "test".into(), ..Default::default() };
    let model = Model::init(GeneratorConfig { control_points: 12, handles: 4 }, 1, meta).unwrap();
    let path = dir.join("small.safetensors");
    model.save(&path).unwrap();
    path
}
