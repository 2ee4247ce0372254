//! Core errors as Python exceptions: bad arguments are ValueError, unreadable or unwritable
//! files OSError, jobs too large for the machine's memory MemoryError, and the rest subclasses
//! of MetahandlesError, with the core's message.

use metahandles::Error;
use pyo3::create_exception;
use pyo3::exceptions::{PyException, PyMemoryError, PyOSError, PyValueError};
use pyo3::prelude::*;

create_exception!(metahandles, MetahandlesError, PyException, "Base class of metahandles' errors.");
create_exception!(metahandles, MeshError, MetahandlesError, "A mesh file or mesh that cannot be used.");
create_exception!(metahandles, SolveError, MetahandlesError, "Weights that cannot be determined.");
create_exception!(metahandles, ModelError, MetahandlesError, "A model file that cannot be used.");

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("MetahandlesError", py.get_type::<MetahandlesError>())?;
    m.add("MeshError", py.get_type::<MeshError>())?;
    m.add("SolveError", py.get_type::<SolveError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    Ok(())
}

pub fn to_py(e: Error) -> PyErr {
    let message = e.to_string();
    match e {
        Error::Io { source, .. } => PyOSError::new_err((source.raw_os_error().unwrap_or(0), message)),
        Error::Parse { .. } | Error::UnknownFormat { .. } | Error::InvalidMesh(_) => MeshError::new_err(message),
        Error::InvalidArgument(_) => PyValueError::new_err(message),
        Error::Solve(_) => SolveError::new_err(message),
        Error::Model { .. } => ModelError::new_err(message),
        Error::Write { .. } => PyOSError::new_err(message),
        Error::OutOfMemory(_) => PyMemoryError::new_err(message),
        Error::Network(_) | Error::NotFinite(_) => MetahandlesError::new_err(message),
    }
}
