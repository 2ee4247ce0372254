//! Control points, biharmonic coordinates and the whole weights pipeline, from Python.

use crate::convert::{
    counts_dict, index_rows, indices, indices_array, points, points_array, triangle_mesh, IndexRows, Indices, Points,
};
use crate::errors::to_py;
use metahandles::bihar::{biharmonic_coordinates as bihar, Elements};
use metahandles::embed::lattice::DEFAULT_RESOLUTION;
use metahandles::mesh::Mesh;
use metahandles::sampling;
use metahandles::weights::{compute_weights as compute, ControlPoints, Method, WeightOptions, DEFAULT_SAMPLE_POINTS};
use numpy::{IntoPyArray, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(control_points, m)?)?;
    m.add_function(wrap_pyfunction!(biharmonic_coordinates, m)?)?;
    m.add_function(wrap_pyfunction!(sample_surface, m)?)?;
    m.add_function(wrap_pyfunction!(compute_weights, m)?)?;
    m.add("DEFAULT_RESOLUTION", DEFAULT_RESOLUTION)?;
    Ok(())
}

/// `count` control points by farthest point sampling over the mesh's edge graph.
#[pyfunction]
fn control_points<'py>(
    py: Python<'py>,
    vertices: Points<'py>,
    faces: IndexRows<'py>,
    count: usize,
) -> PyResult<Bound<'py, numpy::PyArray1<i64>>> {
    let Mesh { vertices: v, faces: f } = triangle_mesh(&vertices, &faces)?;
    let c = py.detach(|| sampling::farthest_point_sampling(&v, &f, count)).map_err(to_py)?;
    Ok(indices_array(py, &c))
}

/// libigl's `biharmonic_coordinates(V, T, S, k=2)` for point handles: elements are tets (m, 4)
/// or triangles (m, 3); returns W (n, len(handles)).
#[pyfunction]
fn biharmonic_coordinates<'py>(
    py: Python<'py>,
    vertices: Points<'py>,
    elements: IndexRows<'py>,
    handles: Indices<'py>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let v = points("vertices", &vertices)?;
    let h = indices("handles", &handles)?;
    let w = match elements.array().as_array().ncols() {
        4 => {
            let t = index_rows::<4>("elements", &elements)?;
            py.detach(|| bihar(&v, Elements::Tets(&t), &h))
        }
        3 => {
            let t = index_rows::<3>("elements", &elements)?;
            py.detach(|| bihar(&v, Elements::Triangles(&t), &h))
        }
        k => {
            return Err(PyValueError::new_err(format!("elements must have 4 (tets) or 3 (triangles) columns, got {k}")))
        }
    }
    .map_err(to_py)?;
    Ok(w.into_pyarray(py))
}

/// `count` points uniformly by area on the surface: (points (p, 3), face (p,), barycentric (p, 3)).
#[pyfunction]
#[pyo3(signature = (vertices, faces, count, seed=0))]
fn sample_surface<'py>(
    py: Python<'py>,
    vertices: Points<'py>,
    faces: IndexRows<'py>,
    count: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let Mesh { vertices: v, faces: f } = triangle_mesh(&vertices, &faces)?;
    let s = py.detach(|| sampling::sample_surface(&v, &f, count, seed)).map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("points", points_array(py, &s.points))?;
    d.set_item("faces", indices_array(py, &s.faces))?;
    d.set_item("barycentric", points_array(py, &s.barycentric))?;
    Ok(d)
}

/// The weights pipeline on a prepared (normalized) mesh. See the .pyi stub for the arguments.
#[pyfunction]
#[pyo3(signature = (vertices, faces, *, method="lattice", control_points=None, count=50, resolution=DEFAULT_RESOLUTION, points=DEFAULT_SAMPLE_POINTS, seed=0, tet_vertices=None, tets=None, mirror_pairs=false))]
#[allow(clippy::too_many_arguments)]
fn compute_weights<'py>(
    py: Python<'py>,
    vertices: Points<'py>,
    faces: IndexRows<'py>,
    method: &str,
    control_points: Option<Indices<'py>>,
    count: usize,
    resolution: usize,
    points: usize,
    seed: u64,
    tet_vertices: Option<Points<'py>>,
    tets: Option<IndexRows<'py>>,
    mirror_pairs: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mesh = triangle_mesh(&vertices, &faces)?;
    let control = match control_points {
        Some(c) => ControlPoints::Vertices(indices("control_points", &c)?),
        None => ControlPoints::sampled(count, mirror_pairs),
    };
    let tet = match (method, tet_vertices, tets) {
        ("tet", Some(v), Some(t)) => Some((crate::convert::points("tet_vertices", &v)?, index_rows::<4>("tets", &t)?)),
        ("tet", _, _) => return Err(PyValueError::new_err("method='tet' needs tet_vertices and tets")),
        (_, None, None) => None,
        _ => return Err(PyValueError::new_err("tet_vertices and tets are only used with method='tet'")),
    };
    let method = match (method, &tet) {
        ("lattice", _) => Method::Lattice { resolution },
        ("surface", _) => Method::Surface,
        ("tet", Some((v, t))) => Method::Tet { vertices: v, tets: t },
        (other, _) => {
            return Err(PyValueError::new_err(format!("unknown method {other:?}: use 'lattice', 'tet' or 'surface'")))
        }
    };
    let options = WeightOptions { method, control_points: control, points, seed };
    let w = py.detach(|| compute(&mesh, &options)).map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("control_points", indices_array(py, &w.control_points))?;
    d.set_item("control_positions", points_array(py, &w.control_positions))?;
    d.set_item("weights", w.weights.into_pyarray(py))?;
    d.set_item("points", points_array(py, &w.points))?;
    d.set_item("point_weights", w.point_weights.into_pyarray(py))?;
    match &w.lattice {
        Some(r) => d.set_item("lattice", counts_dict(py, r)?)?,
        None => d.set_item("lattice", py.None())?,
    }
    Ok(d)
}
