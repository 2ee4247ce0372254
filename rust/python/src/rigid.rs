//! "Keep parts rigid" for Python: handle fields projected part by part onto affine maps
//! (metahandles::rigid_parts).

use crate::convert::{triangle_mesh, IndexRows, Points};
use crate::errors::to_py;
use metahandles::mesh::Mesh;
use metahandles::rigid_parts::RigidParts;
use numpy::{AllowTypeChange, IntoPyArray, PyArray3, PyArrayLike3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(rigid_part_offsets, m)?)?;
    Ok(())
}

/// Offsets (k, n, 3), one field per handle over the mesh's n vertices, with each edge-connected
/// part's field replaced by its least-squares affine part. Linear: a rig of projected fields
/// stays exact.
#[pyfunction]
fn rigid_part_offsets<'py>(
    py: Python<'py>,
    vertices: Points<'py>,
    faces: IndexRows<'py>,
    offsets: PyArrayLike3<'py, f64, AllowTypeChange>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let Mesh { vertices: v, faces: f } = triangle_mesh(&vertices, &faces)?;
    let a = offsets.as_array();
    let (k, n, three) = a.dim();
    if three != 3 || n != v.len() {
        return Err(PyValueError::new_err(format!(
            "offsets must be (k, {}, 3) for {} vertices, not {:?}",
            v.len(),
            v.len(),
            a.dim()
        )));
    }
    if !a.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err("offsets hold NaN or infinite values"));
    }
    let mut fields: Vec<Vec<[f64; 3]>> =
        (0..k).map(|j| (0..n).map(|i| [a[[j, i, 0]], a[[j, i, 1]], a[[j, i, 2]]]).collect()).collect();
    py.detach(|| -> metahandles::Result<()> {
        let parts = RigidParts::new(&v, &f)?;
        fields.iter_mut().try_for_each(|field| parts.project(field))
    })
    .map_err(to_py)?;
    let out = ndarray::Array3::from_shape_fn((k, n, 3), |(j, i, d)| fields[j][i][d]);
    Ok(out.into_pyarray(py))
}
