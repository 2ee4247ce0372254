//! Mesh input from Python: read a file, or prepare arrays (e.g. from Blender) the same way.

use crate::convert::{counts_dict, index_rows, indices_array, points, points_array, rows_array, IndexRows, Points};
use crate::errors::to_py;
use metahandles::mesh::{self, PreparedMesh, RawMesh};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::path::PathBuf;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(load_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(prepare_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(read_tet_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(write_tet_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(floor_rows, m)?)?;
    Ok(())
}

/// Read a mesh file and prepare it (weld, triangulate, drop degenerate faces, normalize).
#[pyfunction]
fn load_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let prepared = py.detach(|| mesh::load(&path)).map_err(to_py)?;
    prepared_dict(py, &prepared)
}

/// Prepare a mesh given as arrays: positions (n, 3) and triangles (f, 3) or polygons (a list of
/// index lists).
#[pyfunction]
fn prepare_mesh<'py>(
    py: Python<'py>,
    positions: Points<'py>,
    faces: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let positions = points("positions", &positions)?;
    let prepared = match faces.extract::<IndexRows<'py>>() {
        // Triangles as they come from Blender: no list of polygons is built.
        Ok(a) if a.array().as_array().ncols() == 3 => {
            let triangles = index_rows::<3>("faces", &a)?;
            py.detach(|| mesh::prepare_triangles(&positions, &triangles))
        }
        _ => {
            let raw = RawMesh { positions, polygons: faces.extract::<Vec<Vec<usize>>>()? };
            py.detach(|| mesh::prepare(&raw))
        }
    }
    .map_err(to_py)?;
    prepared_dict(py, &prepared)
}

fn prepared_dict<'py>(py: Python<'py>, p: &PreparedMesh) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("vertices", points_array(py, &p.mesh.vertices))?;
    d.set_item("faces", rows_array(py, &p.mesh.faces))?;
    d.set_item("vertex_map", indices_array(py, &p.vertex_map))?;
    d.set_item("center", p.normalization.center.to_vec())?;
    d.set_item("scale", p.normalization.scale)?;
    d.set_item("report", counts_dict(py, &p.report)?)?;
    Ok(d)
}

/// Vertices (n, 3) and tets (m, 4) as numpy arrays.
type TetArrays<'py> = (Bound<'py, numpy::PyArray2<f64>>, Bound<'py, numpy::PyArray2<i64>>);

/// Read a MEDIT .mesh tet mesh (fTetWild's output): (vertices (n, 3), tets (m, 4)).
#[pyfunction]
fn read_tet_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<TetArrays<'py>> {
    let t = py.detach(|| mesh::read_medit(&path)).map_err(to_py)?;
    Ok((points_array(py, &t.vertices), rows_array(py, &t.tets)))
}

/// Write a MEDIT .mesh tet mesh.
#[pyfunction]
fn write_tet_mesh(py: Python<'_>, path: PathBuf, vertices: Points<'_>, tets: IndexRows<'_>) -> PyResult<()> {
    let t = mesh::TetMesh { vertices: points("vertices", &vertices)?, tets: index_rows::<4>("tets", &tets)? };
    py.detach(|| mesh::write_medit(&path, &t)).map_err(to_py)
}

/// The floor contacts of a mesh standing Z up (vertices (n, 3)): the indices of the vertices
/// within 1 % of its height above the lowest one.
#[pyfunction]
fn floor_rows<'py>(py: Python<'py>, vertices: Points<'py>) -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let v = points("vertices", &vertices)?;
    let rows: Vec<i64> = metahandles::floor::floor_rows(&v).into_iter().map(|i| i as i64).collect();
    Ok(numpy::PyArray1::from_vec(py, rows))
}
