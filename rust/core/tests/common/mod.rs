//! What the integration tests share: where the repository's test data is, and running the CLI.

// Every test file is its own crate and uses only part of this module.
#![allow(dead_code)]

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
