//! Orientation from Python: the rotation of an axis-aligned frame, and the frame of a mesh told
//! from its shape (by a model's shape prior when given one, else by heuristics), with the
//! category check. Same detector as the CLI's `--up/--front auto`.

use crate::convert::{index_rows, points, IndexRows, Points};
use crate::errors::to_py;
use crate::nets::Model;
use metahandles::orient::{detect, Detection, Frame, FrameRequest, Method, ShapePrior};
use ndarray::Array2;
use numpy::IntoPyArray;
use pyo3::prelude::*;
use pyo3::types::PyDict;

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(frame_rotation, m)?)?;
    m.add_function(wrap_pyfunction!(detect_frame, m)?)?;
    Ok(())
}

fn rotation_array(py: Python<'_>, frame: Frame) -> Bound<'_, numpy::PyArray2<f64>> {
    let r = frame.rotation();
    Array2::from_shape_fn((3, 3), |(i, j)| r[i][j]).into_pyarray(py)
}

/// R (3, 3) with model = R @ file for a file whose `up` and `front` axes are given ("x", "-x",
/// "y", "-y", "z", "-z"); the models' frame is Z up, front -Y.
#[pyfunction]
fn frame_rotation<'py>(py: Python<'py>, up: &str, front: &str) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let request = FrameRequest::parse(up, front).map_err(to_py)?;
    let frame = request.fixed().ok_or_else(|| {
        pyo3::exceptions::PyValueError::new_err("frame_rotation needs both axes (not auto): use detect_frame")
    })?;
    Ok(rotation_array(py, frame))
}

/// The frame of a mesh (positions (n, 3), triangles (f, 3), any units): each of `up` and
/// `front` an axis or "auto". Returns up, front, rotation (model = rotation @ file), method
/// ("given", "prior", "heuristics"), distance, category_score and looks_like_category (None
/// without a model's prior), category, and a one-line description.
#[pyfunction]
#[pyo3(signature = (positions, triangles, up="auto", front="auto", model=None))]
fn detect_frame<'py>(
    py: Python<'py>,
    positions: Points<'py>,
    triangles: IndexRows<'py>,
    up: &str,
    front: &str,
    model: Option<PyRef<'py, Model>>,
) -> PyResult<Bound<'py, PyDict>> {
    let prior: Option<&ShapePrior> = model.as_ref().and_then(|m| m.inner.prior.as_ref());
    let category = model.as_ref().map(|m| m.inner.metadata.category.clone());
    let v = points("positions", &positions)?;
    let f = index_rows::<3>("triangles", &triangles)?;
    if let Some(bad) = f.iter().flatten().find(|&&i| i >= v.len()) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "triangles refer to vertex {bad}, but there are {} positions",
            v.len()
        )));
    }
    let request = FrameRequest::parse(up, front).map_err(to_py)?;
    let d: Detection = py.detach(|| detect(&v, &f, request, prior)).map_err(to_py)?;
    let out = PyDict::new(py);
    out.set_item("up", d.frame.up.to_string())?;
    out.set_item("front", d.frame.front.to_string())?;
    out.set_item("rotation", rotation_array(py, d.frame))?;
    let method = match d.method {
        Method::Given => "given",
        Method::Prior => "prior",
        Method::Heuristics => "heuristics",
    };
    out.set_item("method", method)?;
    out.set_item("distance", d.distance)?;
    out.set_item("category_score", d.category_score)?;
    out.set_item("looks_like_category", d.looks_like_category)?;
    out.set_item("category", category)?;
    out.set_item("description", d.describe())?;
    Ok(out)
}
