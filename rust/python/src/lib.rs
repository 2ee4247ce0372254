//! `metahandles._native`: the Python face of the core crate. Thin on purpose: it converts numpy
//! arrays to core types and back, releases the GIL while the core works, and maps core errors
//! to Python exceptions. All behaviour lives (and is tested) in the core.

mod convert;
mod errors;
mod mesh;
mod nets;
mod orient;
mod pull;
mod rigid;
mod weights;

use pyo3::prelude::*;

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    mesh::register(m)?;
    nets::register(m)?;
    orient::register(m)?;
    pull::register(m)?;
    rigid::register(m)?;
    weights::register(m)?;
    Ok(())
}
