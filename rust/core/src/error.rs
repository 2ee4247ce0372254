//! The one error type of the core. Every message says what went wrong and, where it can, what
//! the user can do about it: these strings reach artists through Python exceptions.

use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("cannot open {path}: {source}")]
    Io { path: String, source: std::io::Error },

    #[error("{path}: {message}")]
    Parse { path: String, message: String },

    /// A file whose extension names no format we read; `expected` lists the ones we do.
    #[error("{path}: unknown mesh format (expected {expected})")]
    UnknownFormat { path: String, expected: String },

    #[error("invalid mesh: {0}")]
    InvalidMesh(String),

    #[error("invalid argument: {0}")]
    InvalidArgument(String),

    #[error("biharmonic solve failed: {0}")]
    Solve(String),

    /// A model file that is not one, is damaged, or does not fit the network.
    #[error("{path}: not a usable metahandles model: {message}")]
    Model { path: String, message: String },

    /// An output that could not be written; the file at `path` is as it was before.
    #[error("cannot write {path}: {reason}; the file was left as it was")]
    Write { path: String, reason: String },

    /// A job that needs more memory than this machine has free, refused before allocating.
    #[error("{0}")]
    OutOfMemory(String),

    /// An output that came out NaN or infinite, refused before it is written or returned.
    #[error("{0}")]
    NotFinite(String),

    /// A failure inside the networks' tensor code (candle).
    #[error("network computation failed: {0}")]
    Network(String),
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io { path: path.display().to_string(), source }
    }

    pub fn parse(path: &Path, message: impl Into<String>) -> Self {
        Error::Parse { path: path.display().to_string(), message: message.into() }
    }
}
